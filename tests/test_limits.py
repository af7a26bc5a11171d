"""Resource limits and the near-linear samplers: a limit gives a clear InputError before any
work, raising it allows the request, and the fast farthest-point sampler picks exactly what
the textbook algorithm picks."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
import trimesh

import sqgrasp_rs as sg
from sqgrasp_rs import _core


def brute_force_farthest_points(points: np.ndarray, count: int, first: int) -> list[int]:
    """The textbook O(n·k) farthest-point sampling, ties to the lower index."""
    dist = np.full(len(points), np.inf)
    picks = [first]
    for _ in range(count - 1):
        dist = np.minimum(dist, np.linalg.norm(points - points[picks[-1]], axis=1))
        dist[picks[-1]] = 0.0
        picks.append(int(np.argmax(dist)))
    return picks


@pytest.mark.parametrize("first", [0, 1234])
def test_farthest_point_sample_matches_the_textbook_algorithm(first: int) -> None:
    # 3000 × 400 is above the core's dense-scan size: this is the k-d tree path.
    pts, _ = trimesh.sample.sample_surface(sg.sample_object("mug"), 3000, seed=3)
    got = _core.farthest_point_sample(np.ascontiguousarray(pts), 400, first)
    assert got.tolist() == brute_force_farthest_points(pts, 400, first)


def test_farthest_point_sample_breaks_ties_like_the_textbook_algorithm() -> None:
    # A lattice has many exactly equal distances; both paths must take the lower index.
    g = np.arange(20, dtype=np.float64)
    lattice = np.stack(np.meshgrid(g, g, g[:8], indexing="ij"), axis=-1).reshape(-1, 3)
    for first, count in [(0, 500), (1733, 400)]:
        got = _core.farthest_point_sample(lattice, count, first)
        assert got.tolist() == brute_force_farthest_points(lattice, count, first)


def test_farthest_point_sample_is_rigid_motion_invariant() -> None:
    pts, _ = trimesh.sample.sample_surface(sg.sample_object("flask"), 20000, seed=1)
    rot = trimesh.transformations.random_rotation_matrix(np.random.default_rng(2).random(3))
    moved = pts @ rot[:3, :3].T + np.array([0.3, -1.0, 2.0])
    a = _core.farthest_point_sample(np.ascontiguousarray(pts), 3000, 7)
    b = _core.farthest_point_sample(np.ascontiguousarray(moved), 3000, 7)
    assert (a[:2000] == b[:2000]).all()  # rounding may reorder near-ties late in the run


def test_sample_count_over_the_limit_is_refused_and_the_limit_can_be_raised() -> None:
    mesh = sg.sample_object("flask")
    assert sg.MAX_SURFACE_SAMPLES == 1_000_000
    with pytest.raises(sg.InputError, match="max_samples"):
        sg.sample_surface(mesh, count=10**7)
    with pytest.raises(sg.InputError, match="max_samples = 100"):
        sg.sample_surface(mesh, count=101, max_samples=100)
    points, normals = sg.sample_surface(mesh, count=100, max_samples=100)
    assert points.shape == normals.shape == (100, 3)
    with pytest.raises(sg.InputError, match="draws"):
        sg.sample_surface(mesh, count=100, oversample=5, max_samples=100)


@pytest.mark.parametrize(
    ("count", "oversample", "max_samples"),
    [(-1, 4, None), (0, 4, None), (10, 0, None), (10, 4, 0), (2**70, 4, None), (10, 2**70, None)],
)
def test_bad_sample_requests_are_input_errors(count, oversample, max_samples) -> None:
    with pytest.raises(sg.InputError):
        sg.sample_surface(
            sg.sample_object("flask"), count, oversample=oversample, max_samples=max_samples
        )


def test_a_sample_count_that_is_not_an_integer_is_an_input_error() -> None:
    with pytest.raises(sg.InputError, match="integer"):
        sg.sample_surface(sg.sample_object("flask"), count="many")


def test_the_uniform_baseline_is_bounded_too() -> None:
    """A spacing of 0.1 mm asks for millions of approach points: refused before sampling."""
    with pytest.raises(sg.InputError, match=r"spacing 0\.0001 m"):
        sg.plan_grasps(sg.sample_object("flask"), strategy="uniform", spacing=1e-4)


@pytest.mark.parametrize("method", ["inside_outside", "radial_distance", "normals", "project"])
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_superquadric_queries_reject_non_finite_points(method: str, bad: float) -> None:
    sq = sg.Superquadric(np.array([0.05, 0.04, 0.1]), np.array([0.5, 1.0]))
    points = np.array([[0.01, 0.0, 0.0], [bad, 0.0, 0.0]])
    with pytest.raises(sg.InputError, match="row 1"):
        getattr(sq, method)(points)


def test_plan_stats_time_the_scene_build() -> None:
    plan = sg.plan_grasps(sg.sample_object("flask"), strategy="greedy")
    stages = plan.stats.stage_seconds
    assert next(iter(stages)) == "scene" and stages["scene"] >= 0.0


def test_a_fine_mesh_plans_like_its_coarse_original() -> None:
    """Above 20k vertices the scene thins the vertices before its outer hull: the bound must
    stay an outer bound, so grasps of a finely subdivided box touch the box's faces."""
    box = trimesh.creation.box((0.06, 0.08, 0.1))
    fine = box.subdivide_to_size(0.0015)
    assert len(fine.vertices) > 20_000
    grasps = sg.plan_grasps(fine, strategy="greedy").grasps
    stable = [g for g in grasps if g.epsilon > 0]
    assert stable
    for g in stable[:10]:
        _, distance, _ = trimesh.proximity.closest_point(box, np.asarray(g.contact_points))
        assert distance.max() < 1e-3


def test_farthest_point_sample_is_the_same_on_one_thread() -> None:
    """Above 65k points the k-d tree builds its halves in parallel: the same picks either way."""
    code = (
        "import numpy as np, trimesh, sqgrasp_rs as sg\n"
        "pts, _ = trimesh.sample.sample_surface(sg.sample_object('mug'), 200000, seed=5)\n"
        "idx = sg._core.farthest_point_sample(np.ascontiguousarray(pts), 3000, 11)\n"
        "print(' '.join(map(str, idx)))\n"
    )
    env = dict(os.environ, RAYON_NUM_THREADS="1")
    one = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    ).stdout.split()
    pts, _ = trimesh.sample.sample_surface(sg.sample_object("mug"), 200000, seed=5)
    many = _core.farthest_point_sample(np.ascontiguousarray(pts), 3000, 11)
    assert [int(i) for i in one] == many.tolist()
