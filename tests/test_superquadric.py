"""The Superquadric model and the fit, from Python, against analytic truth."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from scipy.special import beta

import sqgrasp_rs as sg
from conftest import random_pose, surface_error


def test_properties_and_dtype_normalisation():
    sq = sg.Superquadric([1, 2, 3], (1, 1))
    assert sq.scale.dtype == np.float64 and sq.scale.tolist() == [1.0, 2.0, 3.0]
    assert sq.shape.tolist() == [1.0, 1.0]
    assert np.array_equal(sq.pose, np.eye(4))
    assert isinstance(sq, sg.Superquadric)


@pytest.mark.parametrize(
    ("scale", "shape", "pose"),
    [
        ([1, 2], [1, 1], None),
        ([1, 2, -3], [1, 1], None),
        ([1, 2, np.nan], [1, 1], None),
        ([1, 2, 3], [1, 2.5], None),
        ([1, 2, 3], [1, 1], np.diag([2.0, 1, 1, 1])),
        ([1, 2, 3], [1, 1], np.eye(3)),
        ([1, 2, 3], ["a", 1], None),
    ],
)
def test_bad_parameters_raise_input_error(scale, shape, pose):
    with pytest.raises(sg.InputError):
        sg.Superquadric(scale, shape, pose)


def test_sphere_distance_normals_and_inside_outside_are_exact():
    pose = np.eye(4)
    pose[:3, 3] = [0.1, -0.2, 0.05]
    sq = sg.Superquadric([0.04] * 3, [1, 1], pose)
    rng = np.random.default_rng(0)
    d = rng.normal(size=(200, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    r = rng.uniform(0.01, 0.2, size=200)
    pts = pose[:3, 3] + d * r[:, None]
    np.testing.assert_allclose(sq.radial_distance(pts, signed=True), r - 0.04, atol=1e-12)
    np.testing.assert_allclose(sq.radial_distance(pts), np.abs(r - 0.04), atol=1e-12)
    np.testing.assert_allclose(sq.inside_outside(pts), (r / 0.04) ** 2, rtol=1e-12)
    np.testing.assert_allclose(sq.normals(pts), d, atol=1e-12)
    np.testing.assert_allclose(sq.project(pts), pose[:3, 3] + 0.04 * d, atol=1e-12)


def test_volume_closed_form_and_mesh():
    rng = np.random.default_rng(1)
    for _ in range(5):
        a = rng.uniform(0.02, 0.2, 3)
        e = rng.uniform(0.2, 1.9, 2)
        sq = sg.Superquadric(a, e, random_pose(rng))
        expected = (
            2 * np.prod(a) * e[0] * e[1] * beta(e[0] / 2 + 1, e[0]) * beta(e[1] / 2, e[1] / 2)
        )
        assert sq.volume() == pytest.approx(expected, rel=1e-10)
        mesh = sq.to_trimesh(128)
        assert mesh.is_watertight and mesh.is_winding_consistent
        assert mesh.volume == pytest.approx(sq.volume(), rel=0.01)


def test_surface_samples_are_even_on_the_surface_and_outward():
    sq = sg.Superquadric([0.06, 0.04, 0.1], [0.3, 0.7], random_pose(np.random.default_rng(3)))
    pts, nrm = sq.sample_surface(0.0254 / 2)
    np.testing.assert_allclose(sq.inside_outside(pts), 1.0, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(nrm, axis=1), 1.0, atol=1e-12)
    assert np.all(sq.inside_outside(pts + 1e-5 * nrm) > 1.0)
    from scipy.spatial import cKDTree

    dist, _ = cKDTree(pts).query(pts, k=2)
    ratio = dist[:, 1] / (0.0254 / 2)
    assert ratio.min() >= 0.7 and np.median(ratio) == pytest.approx(1.0, abs=0.15)
    with pytest.raises(sg.InputError):
        sq.sample_surface(0.0)


def test_pickle_and_dict_round_trip():
    sq = sg.Superquadric([0.03, 0.04, 0.05], [0.4, 1.2], random_pose(np.random.default_rng(4)))
    assert pickle.loads(pickle.dumps(sq)) == sq
    assert sg.Superquadric.from_dict(sq.to_dict()) == sq


def _noisy_cloud(truth, n, sigma, rng):
    dense = truth.to_trimesh(96).vertices
    pick = dense[rng.integers(0, len(dense), n)]
    return pick + rng.normal(scale=sigma, size=pick.shape)


def test_fit_recovers_known_superquadrics():
    rng = np.random.default_rng(12)
    errors = []
    for _ in range(10):
        truth = sg.Superquadric(
            rng.uniform(0.02, 0.3, 3), rng.uniform(0.1, 1.9, 2), random_pose(rng)
        )
        cloud = _noisy_cloud(truth, 1000, 0.01 * truth.scale.mean(), rng)
        fit = sg.fit_superquadric(cloud, seed=0)
        errors.append(surface_error(fit, truth))
        assert fit.fit_info is not None and fit.fit_info.points_used == 1000
        assert fit.fit_info.start.startswith("principal_axis_")
    assert max(errors) < 0.02 and np.median(errors) < 0.002


def test_fit_is_equivariant_under_rigid_motion():
    rng = np.random.default_rng(5)
    truth = sg.Superquadric([0.08, 0.05, 0.03], [0.5, 1.4], random_pose(rng))
    cloud = _noisy_cloud(truth, 800, 0.0005, rng)
    fit = sg.fit_superquadric(cloud)
    motion = random_pose(rng, 1.0)
    moved = cloud @ motion[:3, :3].T + motion[:3, 3]
    refit = sg.fit_superquadric(moved)
    expected = sg.Superquadric(fit.scale, fit.shape, motion @ fit.pose)
    assert surface_error(refit, expected) < 1e-3
    # Not just the same surface: the same parameters, frame included (its axes' signs were the
    # eigen solver's, and the LM steps moved the centre along the world axes, so a turned cloud
    # could end in another frame or another basin).
    assert np.allclose(refit.pose, motion @ fit.pose, atol=1e-9)
    assert np.allclose(refit.scale, fit.scale, rtol=1e-9) and np.allclose(refit.shape, fit.shape)


def test_fit_half_cloud_with_cut_plane():
    rng = np.random.default_rng(6)
    truth = sg.Superquadric([0.1, 0.04, 0.06], [0.3, 1.0], random_pose(rng))
    dense = truth.to_trimesh(96).vertices
    centre = dense.mean(axis=0)
    normal = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    half = dense[(dense - centre) @ normal > 0]
    fit = sg.fit_superquadric(half, cut_plane=(centre, normal))
    assert fit.fit_info.mean_radial_error / truth.scale.mean() < 0.01
    # The whole true surface, not only the half the fit saw.
    assert surface_error(fit, truth) < 0.01


def test_fit_is_deterministic():
    rng = np.random.default_rng(7)
    truth = sg.Superquadric([0.1, 0.04, 0.06], [0.3, 1.0], random_pose(rng))
    cloud = _noisy_cloud(truth, 3000, 0.001, rng)
    assert sg.fit_superquadric(cloud, seed=3) == sg.fit_superquadric(cloud, seed=3)


@pytest.mark.parametrize(
    "points",
    [
        np.zeros((5, 3)),
        np.ones((50, 3)),
        np.column_stack([np.arange(40.0), 2 * np.arange(40.0), np.zeros(40)]),
        np.column_stack([np.arange(40.0) % 7, np.arange(40.0) // 7, np.ones(40)]),
        np.array([[np.nan, 0, 0]] + [[i, i * i, i**3] for i in range(20)], dtype=float),
    ],
    ids=["few", "identical", "collinear", "coplanar", "nan"],
)
def test_fit_rejects_clouds_it_cannot_fit(points):
    with pytest.raises(sg.FitError):
        sg.fit_superquadric(points)


def test_fit_is_invariant_under_scale_across_the_range_a_cloud_may_span():
    """Coordinates are metres and every tolerance of the fit is relative: a cloud scaled by s
    fits the superquadric scaled by s, for s from 1e-4 (a 0.1 mm object) to 1e4."""
    rng = np.random.default_rng(11)
    truth = sg.Superquadric([0.1, 0.04, 0.06], [0.5, 0.8], random_pose(rng))
    cloud = _noisy_cloud(truth, 1500, 0.001, rng)
    reference = sg.fit_superquadric(cloud, seed=1)
    for s in (1e-4, 1e-2, 1e2, 1e4):
        fit = sg.fit_superquadric(cloud * s, seed=1)
        np.testing.assert_allclose(np.asarray(fit.scale) / s, reference.scale, rtol=1e-6)
        np.testing.assert_allclose(fit.shape, reference.shape, atol=1e-6)
        np.testing.assert_allclose(fit.centre / s, reference.centre, atol=1e-7)


@pytest.mark.parametrize("s", [1e300, 1e7, 1e-7, 1e-200])
def test_a_cloud_beyond_the_range_says_how_far_it_spans(s):
    """1e300 was reported collinear (its covariance overflowed) and 1e-200 identical (its
    squared extent underflowed); past 1e15 or below 1e-12 the fit went wrong silently."""
    rng = np.random.default_rng(12)
    cloud = rng.normal(size=(200, 3)) * [0.05, 0.03, 0.02] * s
    mantissa, exponent = f"{np.linalg.norm(np.ptp(cloud / s, axis=0)) * s:.2e}".split("e")
    shown = f"{mantissa}e{int(exponent)}"  # as Rust writes it: 3.44e6, 1.21e-200
    with pytest.raises(sg.FitError, match=f"the points are {shown} m across .* 1e-6 to 1e6 m"):
        sg.fit_superquadric(cloud)
    with pytest.raises(sg.FitError, match="m across"):
        sg.decompose(cloud, n=2)


def _closed_form_f(scale, shape, local):
    """F in log space (numpy's logaddexp; a coordinate 0 is log 0 = -inf), so that no power
    underflows: the reference for extreme sizes and exponents."""
    e1, e2 = shape
    with np.errstate(divide="ignore"):
        logs = np.log(np.abs(local) / np.asarray(scale))
    ln_g = np.logaddexp(2 / e2 * logs[:, 0], 2 / e2 * logs[:, 1])
    return np.exp(np.logaddexp(e2 / e1 * ln_g, 2 / e1 * logs[:, 2]))


def test_inside_outside_is_exact_across_the_sizes_and_ratios_a_superquadric_may_have():
    """Sizes of 1e40 or 1e-20 beside 1 gave F several hundred times too large (a coordinate
    near an axis was clamped at 1e-12 of the mean size, which passed the smallest size); they
    are refused now, and within the range F matches the closed form."""
    rng = np.random.default_rng(13)
    extremes = [(1, 1, 1), (1e6, 1, 1), (1, 1e-6, 1), (1e6, 1e6, 1), (1e-9, 1e-3, 1e-3)]
    extremes += [(1e9, 1e9, 1e3), (1e-12, 1e-12, 1e-6)]
    for scale in extremes:
        for shape in [(0.01, 0.01), (0.1, 0.1), (1, 1), (2, 2), (0.3, 1.7), (2, 0.01)]:
            local = rng.uniform(-1.5, 1.5, size=(300, 3)) * scale
            for k in range(3):  # points on each coordinate plane (the clamped coordinates)
                local[30 * k : 30 * (k + 1), k] = 0.0
            got = sg.Superquadric(list(scale), list(shape)).inside_outside(local)
            np.testing.assert_allclose(got, _closed_form_f(scale, shape, local), rtol=1e-7)
    for scale, message in [
        ([1e40, 1, 1], "sizes must lie within 1e-12 to 1e9 m"),
        ([1e-20, 1, 1], "sizes must lie within"),
        ([1e7, 1, 1], "at most 1e6 times its smallest"),
    ]:
        with pytest.raises(sg.InputError, match=message):
            sg.Superquadric(scale, [1, 1])


@pytest.mark.parametrize(
    "points",
    [
        np.zeros((20, 2)),
        np.array([["a", "b", "c"]] * 20),
        "not points",
        [["1", "2", "3"]] * 20,
        np.ones((20, 3)) * (1 + 1j),
        None,
    ],
    ids=["shape", "strings", "str", "numeric text", "complex", "None"],
)
def test_fit_rejects_malformed_arguments(points):
    with pytest.raises(sg.InputError):
        sg.fit_superquadric(points)


def test_a_centre_too_far_for_the_digits_of_its_points_is_refused():
    """A 5 cm superquadric centred 1e300 m away was taken, and its 259 samples were one point;
    up to 1e8 of its size away its samples stay distinct points on its surface."""
    pose = np.eye(4)
    pose[0, 3] = 1e300
    with pytest.raises(sg.InputError, match="centre may lie at most 1e8 times its largest size"):
        sg.Superquadric([0.05, 0.03, 0.02], [1.0, 1.0], pose)
    pose[0, 3] = 0.99e8 * 0.05
    far = sg.Superquadric([0.05, 0.03, 0.02], [1.0, 1.0], pose)
    points, _ = far.sample_surface(0.01)
    assert len(np.unique(points, axis=0)) == len(points) > 20
    assert np.allclose(far.inside_outside(points), 1.0, atol=1e-3)


def test_a_bad_count_argument_is_named():
    """The count arguments named nothing: "expected a non-negative integer, got -1"."""
    sq = sg.Superquadric([0.05] * 3, [1.0, 1.0])
    for value in (-1, 2.5, None, True):
        with pytest.raises(sg.InputError, match="segments must be a non-negative integer"):
            sq.tessellate(value)
    with pytest.raises(sg.InputError, match="cone_edges must be a non-negative integer"):
        sg.grasp_quality(np.eye(3), -np.eye(3), np.zeros(3), 0.1, cone_edges=-2)
