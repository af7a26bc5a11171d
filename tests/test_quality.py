"""ε and volume against scipy's Qhull on the same wrenches, analytic cases, bad input."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy.spatial import ConvexHull, QhullError

import sqgrasp_rs as sg
from conftest import random_rotation


def numpy_wrenches(points, normals, centre, max_radius, mu, edges=8, torsion=0.0, gravity=None):
    """The GraspIt! edge wrenches, written independently of the core (same tangent phase rule:
    t1 along the lever arm projected on the tangent plane, else along the direction to the
    farthest other contact, else a fixed axis). ``gravity`` is added to every edge force;
    ``torsion`` γ pairs each edge with ±γμ·n of torque (the linearised soft finger)."""
    g = np.zeros(3) if gravity is None else np.asarray(gravity, dtype=float)
    out = []
    for i, (p, n) in enumerate(zip(points, normals, strict=True)):
        n = n / np.linalg.norm(n)
        arm = p - centre
        refs = [arm]
        if len(points) > 1:
            d = np.linalg.norm(points - p, axis=1)
            d[i] = -1.0
            refs.append(points[int(np.argmax(d))] - p)
        t1 = None
        for r in refs:
            t = r - n * (n @ r)
            if np.linalg.norm(t) > 1e-9 * max(np.linalg.norm(r), 1e-300):
                t1 = t
                break
        if t1 is None:
            axis = np.array([1.0, 0, 0]) if abs(n[0]) < 0.9 else np.array([0, 1.0, 0])
            t1 = axis - n * (n @ axis)
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(n, t1)
        for k in range(edges):
            th = 2 * np.pi * k / edges
            f = n + mu * (np.cos(th) * t1 + np.sin(th) * t2) + g
            torque = np.cross(arm, f) / max_radius
            if torsion > 0:
                for sign in (-1.0, 1.0):
                    out.append(np.r_[f, torque + n * (sign * torsion * mu / max_radius)])
            else:
                out.append(np.r_[f, torque])
    return np.array(out)


def qhull_depth(wrenches, x=None):
    """The smallest slack of ``x`` (default the origin) below the facets of Qhull's hull."""
    hull = ConvexHull(wrenches)
    x = np.zeros(6) if x is None else np.asarray(x)
    slack = -(hull.equations[:, :6] @ x + hull.equations[:, -1])
    return max(float(slack.min()), 0.0)


def random_grasp(rng, count):
    centre = rng.uniform(-0.05, 0.05, 3)
    d = rng.normal(size=(count, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    radius = rng.uniform(0.02, 0.1)
    points = centre + d * radius * rng.uniform(0.7, 1.0, (count, 1))
    normals = -d + 0.4 * rng.normal(size=(count, 3))
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    return points, normals, centre, radius


def test_five_hundred_random_sets_match_qhull():
    rng = np.random.default_rng(2026)
    counts = {"force_closed": 0, "not_force_closed": 0, "degenerate": 0}
    for _ in range(500):
        points, normals, centre, radius = random_grasp(rng, int(rng.integers(2, 13)))
        mu = float(rng.uniform(0.2, 1.5))
        w = sg.grasp_wrenches(points, normals, centre, radius, friction=mu)
        np.testing.assert_allclose(
            w, numpy_wrenches(points, normals, centre, radius, mu), rtol=1e-12, atol=1e-12
        )
        q = sg.grasp_quality(points, normals, centre, radius, friction=mu)
        fast = sg.grasp_quality(points, normals, centre, radius, friction=mu, volume=False)
        assert fast.volume is None and fast.status == q.status
        assert fast.epsilon == pytest.approx(q.epsilon, rel=1e-12, abs=1e-15)
        counts[q.status] += 1
        try:
            hull = ConvexHull(w)
        except QhullError:
            assert q.status == "degenerate"
            continue
        slack = -hull.equations[:, -1]
        expected_eps = slack.min() if slack.min() > 0 else 0.0
        assert q.epsilon == pytest.approx(expected_eps, rel=1e-9, abs=1e-12)
        assert q.volume == pytest.approx(hull.volume, rel=1e-9)
        if abs(expected_eps) > 1e-12:  # the origin on a facet to rounding: either answer
            assert q.force_closure == (expected_eps > 0)
    assert counts["force_closed"] > 50 and counts["not_force_closed"] > 50


def test_three_equator_contacts_are_force_closed():
    a = 2 * np.pi * np.arange(3) / 3
    points = 0.04 * np.c_[np.cos(a), np.sin(a), np.zeros(3)]
    q = sg.grasp_quality(points, -points / 0.04, np.zeros(3), 0.04, friction=1.0)
    assert q.force_closure and q.status == "force_closed"
    hull = ConvexHull(sg.grasp_wrenches(points, -points / 0.04, np.zeros(3), 0.04))
    assert q.epsilon == pytest.approx((-hull.equations[:, -1]).min(), rel=1e-9)
    rot = random_rotation(np.random.default_rng(1))
    shift = np.array([0.3, -0.1, 0.2])
    moved = sg.grasp_quality(points @ rot.T + shift, (-points / 0.04) @ rot.T, shift, 0.04)
    assert moved.epsilon == pytest.approx(q.epsilon, rel=1e-9)


def test_antipodal_frictionless_is_not_force_closed():
    points = np.array([[0.05, 0, 0], [-0.05, 0, 0]])
    q = sg.grasp_quality(points, -points / 0.05, np.zeros(3), 0.05, friction=0.0)
    assert not q.force_closure and q.epsilon == 0.0
    assert q.status == "degenerate" and q.reason


def test_raw_wrenches_close_at_any_scale():
    """Force closure does not depend on units: wrenches scaled by 1e-15 were "not force-closed"
    with ε 0 (an absolute 1e-12 tolerance); ε and the volume scale as they must."""
    wrenches = np.random.default_rng(0).normal(size=(100, 6))
    base = sg.wrench_space_quality(wrenches)
    assert base.force_closure
    for s in (1e-15, 1e-6, 1e6, 1e15):
        q = sg.wrench_space_quality(wrenches * s)
        assert q.status == "force_closed"
        assert q.epsilon == pytest.approx(s * base.epsilon, rel=1e-12)
        assert q.volume == pytest.approx(s**6 * base.volume, rel=1e-9)


def test_normals_of_any_size_are_directions_and_friction_is_bounded():
    """Normals scaled by 1e300 or 1e-300 overflowed or underflowed their norm and read as
    "degenerate"; friction 1e100 gave an infinite volume (which plan files then refused to
    load) and 1e200 a flat wrench space: friction beyond MAX_FRICTION (1000) and torsion
    beyond MAX_TORSION (1e6 m) are refused."""
    a = 2 * np.pi * np.arange(4) / 4
    points = 0.05 * np.c_[np.cos(a), np.sin(a), 0.01 * np.arange(4)]
    normals = -points / np.linalg.norm(points, axis=1, keepdims=True)
    base = sg.grasp_quality(points, normals, np.zeros(3), 0.05)
    assert base.force_closure
    for s in (1e300, 1e-300):
        q = sg.grasp_quality(points, normals * s, np.zeros(3), 0.05)
        assert q.status == "force_closed" and q.epsilon == pytest.approx(base.epsilon, rel=1e-12)
    assert (sg.quality.MAX_FRICTION, sg.quality.MAX_TORSION) == (1e3, 1e6)
    assert sg.grasp_quality(points, normals, np.zeros(3), 0.05, friction=1e3).force_closure
    for options, message in [
        (dict(friction=1000.5), "friction must be a coefficient from 0 to 1000, got 1000.5"),
        (dict(friction=1e100), "friction must be a coefficient from 0 to 1000, got 1e100"),
        (dict(torsion=2e6), r"torsion must be a radius from 0 to 1e6 m, got 2000000"),
    ]:
        with pytest.raises(sg.InputError, match=message):
            sg.grasp_quality(points, normals, np.zeros(3), 0.05, **options)
    with pytest.raises(sg.InputError, match="friction must be a coefficient from 0 to 1000"):
        sg.SimulateOptions(friction=1e100)


def test_options_and_outcomes():
    a = 2 * np.pi * np.arange(4) / 4
    points = 0.05 * np.c_[np.cos(a), np.sin(a), np.zeros(4)]
    normals = -points / 0.05
    base = sg.grasp_quality(points, normals, np.zeros(3), 0.05)
    soft = sg.grasp_quality(points, normals, np.zeros(3), 0.05, torsion=0.01)
    assert soft.epsilon >= base.epsilon
    linf = sg.grasp_quality(points, normals, np.zeros(3), 0.05, gws="Linf")
    assert linf.epsilon > base.epsilon
    with pytest.raises(sg.InputError, match="L-infinity"):
        many = 0.05 * np.c_[np.cos(np.arange(12)), np.sin(np.arange(12)), np.zeros(12)]
        sg.grasp_quality(many, -many / 0.05, np.zeros(3), 0.05, gws="Linf")
    # L1 has the same cap: 3000 contacts took over a minute; at the cap ε still answers
    cap = sg.quality.MAX_GWS_POINTS // sg.quality.DEFAULT_CONE_EDGES
    for count, refused in ((cap + 1, True), (cap, False)):
        t = np.arange(count) * 2.399963  # a golden-angle spiral over the sphere
        z = 1 - 2 * (np.arange(count) + 0.5) / count
        ring = np.c_[np.sqrt(1 - z**2) * np.cos(t), np.sqrt(1 - z**2) * np.sin(t), z]
        if refused:
            with pytest.raises(sg.InputError, match=f"has {8 * count} points, more than 10000"):
                sg.grasp_quality(0.05 * ring, -ring, np.zeros(3), 0.05)
        else:
            assert sg.epsilon_at_least(0.05 * ring, -ring, np.zeros(3), 0.05, 0.5)
    pulled = sg.grasp_quality(points, normals, np.zeros(3), 0.05, task_wrench=[0, 0, 0.3, 0, 0, 0])
    assert pulled.epsilon < base.epsilon
    gravity = sg.grasp_quality(points, normals, np.zeros(3), 0.05, gravity=[0, 0, -0.2])
    assert gravity.epsilon != base.epsilon


def test_torsion_gravity_task_and_linf_match_qhull_on_independent_wrenches():
    """Each option against Qhull on wrenches built here: soft fingers and gravity change the
    edge wrenches, a task wrench moves the point whose depth is ε (to −task), and the L∞ space
    is the Minkowski sum of the contacts' wrench sets."""
    import itertools

    rng = np.random.default_rng(31)
    checked = 0
    for _ in range(60):
        if checked == 12:
            break
        points, normals, centre, radius = random_grasp(rng, int(rng.integers(3, 5)))
        args = (points, normals, centre, radius)
        mu = float(rng.uniform(0.4, 1.2))
        kw = {"friction": mu, "cone_edges": 4}
        if not sg.grasp_quality(*args, **kw).force_closure:
            continue
        checked += 1
        torsion, gravity = float(rng.uniform(0.005, 0.03)), rng.normal(0, 0.2, 3)
        task = rng.normal(0, 0.05, 6)
        plain = numpy_wrenches(*args, mu, 4)
        cases = {
            "torsion": ({"torsion": torsion}, numpy_wrenches(*args, mu, 4, torsion=torsion), None),
            "gravity": ({"gravity": gravity}, numpy_wrenches(*args, mu, 4, gravity=gravity), None),
            "task": ({"task_wrench": task}, plain, -task),
        }
        per_contact = plain.reshape(len(points), 4, 6)
        linf = np.array([sum(c) for c in itertools.product(*per_contact)])
        cases["linf"] = ({"gws": "Linf"}, linf, None)
        for name, (extra, wrenches, x) in cases.items():
            q = sg.grasp_quality(*args, **kw, **extra)
            assert q.epsilon == pytest.approx(qhull_depth(wrenches, x), rel=1e-9, abs=1e-12), name
            if name != "task":
                np.testing.assert_allclose(
                    sg.grasp_wrenches(*args, **kw, **extra), wrenches, rtol=1e-12, atol=1e-12
                )
    assert checked == 12


@pytest.mark.parametrize(
    "kwargs",
    [
        {"points": np.zeros((3, 2))},
        {"normals": np.zeros((2, 3))},
        {"centre": [0, 0]},
        {"max_radius": 0.0},
        {"friction": -1.0},
        {"cone_edges": 2},
        {"gws": "L2"},
        {"points": [["a", "b", "c"]] * 3},
    ],
)
def test_bad_arguments_raise_input_error(kwargs):
    args = {
        "points": np.eye(3) * 0.05,
        "normals": -np.eye(3),
        "centre": np.zeros(3),
        "max_radius": 0.05,
    }
    args.update(kwargs)
    with pytest.raises(sg.InputError):
        sg.grasp_quality(**args)


def test_degenerate_input_is_an_outcome_malformed_input_an_error():
    """Wrenches that span nothing are a degenerate grasp; a NaN, infinite or zero normal, a
    NaN wrench and a NaN threshold are malformed arguments (they were 'degenerate', ε 0, and
    False)."""
    q = sg.wrench_space_quality(np.zeros((3, 6)))
    assert q.status == "degenerate" and not q.force_closure
    points, centre = [[0.05, 0, 0], [-0.05, 0, 0]], np.zeros(3)
    for bad in ([np.nan, 0, 0], [np.inf, 0, 0], [0, 0, 0]):
        normals = [[-1, 0, 0], bad]
        with pytest.raises(sg.InputError, match="normals must be finite and non-zero"):
            sg.grasp_quality(points, normals, centre, 0.05)
        with pytest.raises(sg.InputError, match="normals must be finite and non-zero"):
            sg.epsilon_at_least(points, normals, centre, 0.05, 0.1)
    with pytest.raises(sg.InputError, match=r"NaN or infinite values \(row 1\)"):
        sg.wrench_space_quality([[1, 0, 0, 0, 0, 0], [np.nan] * 6])
    with pytest.raises(sg.InputError, match="threshold must be a number"):
        sg.epsilon_at_least(points, [[-1, 0, 0], [1, 0, 0]], centre, 0.05, np.nan)


def test_object_frame():
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.05)
    sphere.apply_translation([0.1, 0.2, 0.3])
    centre, radius = sg.object_frame(sphere)
    np.testing.assert_allclose(centre, [0.1, 0.2, 0.3], atol=1e-9)
    assert radius == pytest.approx(0.05)
    cup = trimesh.creation.cylinder(radius=0.03, height=0.1)
    cup.update_faces(cup.face_normals[:, 2] < 0.5)  # open the top
    cup.remove_unreferenced_vertices()
    assert not cup.is_watertight
    centre, _ = sg.object_frame(cup)
    np.testing.assert_allclose(centre, [0, 0, 0], atol=1e-6)


def _contact_set(rng, kind):
    """A random contact set: general, coplanar (points and normals in one plane), two contacts,
    or with repeated contacts; 2–16 contacts, 4–16 cone edges (at most 64 wrenches, so that
    Qhull stays quick), μ 0.1–1.5."""
    count = 2 if kind == 2 else int(rng.integers(2, 17))
    points, normals, centre, radius = random_grasp(rng, count)
    if kind == 1:
        points[:, 2] = centre[2]
        normals[:, 2] = 0.0
        normals /= np.linalg.norm(normals, axis=1)[:, None]
    if kind == 3:
        repeat = rng.integers(0, count, max(1, count // 2))
        points = np.vstack([points, points[repeat]])
        normals = np.vstack([normals, normals[repeat]])
    edges = int(rng.integers(4, max(4, min(16, 64 // len(points))) + 1))
    return points, normals, centre, radius, edges, float(rng.uniform(0.1, 1.5))


def test_two_thousand_random_sets_match_qhull_and_the_threshold_form():
    """ε (with and without the volume) equal to Qhull's to 1e-9, the volume equal, and
    ``epsilon_at_least`` equal to ε ≥ t at ε itself, just above it and at random thresholds."""
    rng = np.random.default_rng(14)
    counts = {"force_closed": 0, "not_force_closed": 0, "degenerate": 0}
    for trial in range(2000):
        points, normals, centre, radius, edges, mu = _contact_set(rng, trial % 4)
        args = (points, normals, centre, radius)
        kw = {"friction": mu, "cone_edges": edges}
        w = sg.grasp_wrenches(*args, **kw)
        q = sg.grasp_quality(*args, **kw)
        fast = sg.grasp_quality(*args, **kw, volume=False)
        assert fast.status == q.status and fast.volume is None
        counts[q.status] += 1
        try:
            hull = ConvexHull(w)
        except QhullError:
            # Qhull finds no 6-D hull: ours is degenerate or flat to rounding.
            assert q.status == "degenerate" or q.epsilon <= 1e-9, trial
        else:
            slack = -hull.equations[:, -1]
            expected = slack.min() if slack.min() > 1e-12 else 0.0
            assert abs(q.epsilon - expected) <= 1e-9, trial
            assert abs(fast.epsilon - expected) <= 1e-9, trial
            if q.status == "degenerate":
                assert hull.volume <= 1e-9, trial
            else:
                assert q.volume == pytest.approx(hull.volume, rel=1e-9, abs=1e-12), trial
        eps = fast.epsilon
        above = np.nextafter(eps, np.inf)
        for t in (eps, above, float(rng.uniform(0.0, 1.5 * eps + 0.05)), sg.STABLE_EPSILON):
            assert sg.epsilon_at_least(*args, t, **kw) == (eps >= t), (trial, eps, t)
    assert min(counts.values()) > 100, counts
