"""Grasp simulation speed: approach + close + contacts + ε for the shipped Barrett on 15k-triangle
meshes (the YCB meshes under ../shared/data when present, else a shipped sample), from random
palm poses facing the object, or with --planned from the planner's own start poses (the paper's
candidates on every node of a default tree, n = 6, seed 0, at the default spacing and standoff;
a seeded choice of --grasps), the fastest of --passes passes over them on one thread.
Run:  python benches/bench_grasp.py [--grasps 300] [--planned [--passes 5]]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
import warnings
from pathlib import Path

import numpy as np

# One core: the batch call below would otherwise simulate on every core (set before the import).
os.environ.setdefault("RAYON_NUM_THREADS", "1")

import sqgrasp_rs as sg
from sqgrasp_rs import _core
from sqgrasp_rs.grasp import make_scene

SHARED = Path(__file__).resolve().parents[2] / "shared" / "data" / "meshes" / "ycb"


def facing_poses(mesh, count, rng):
    """Palm poses 8 cm outside the bounding sphere, approach axis towards the centre."""
    centre = mesh.bounding_sphere.primitive.center
    radius = mesh.bounding_sphere.primitive.radius + 0.08
    poses = []
    for _ in range(count):
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        z = -d
        x = np.cross(z, rng.normal(size=3))
        x /= np.linalg.norm(x)
        pose = np.eye(4)
        pose[:3, :3] = np.column_stack([x, np.cross(z, x), z])
        pose[:3, 3] = centre + d * radius
        poses.append(pose)
    return poses


def planned_poses(mesh, hand, count):
    """The paper's candidates on every node of a plan's default tree (n = 6, seed 0, the
    paper's one-sided fits) at the default spacing and standoff, a seeded choice of at most
    ``count``."""
    opts = sg.PlanOptions()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sg.DecompositionWarning)
        tree = sg.decompose(mesh, n=opts.n, seed=opts.seed, two_sided=opts.two_sided_tree)
    sets = _core.superquadric_candidates(
        hand._model, [node.superquadric for node in tree.nodes], opts.spacing, opts.standoff
    )
    poses = np.concatenate([p for p in sets if len(p)])
    pick = np.random.default_rng(0).choice(len(poses), min(count, len(poses)), replace=False)
    return poses[np.sort(pick)]


def planned(objects, hand, count: int, passes: int) -> None:
    """Per-grasp cost from the planner's start poses: one batch call per pass, as the planner
    simulates, the fastest pass."""
    print(f"# planned start poses: at most {count} per object, fastest of {passes} passes")
    print("| object | triangles | poses | per grasp | ok | force-closed |")
    print("|---|---|---|---|---|---|")
    dofs = np.ascontiguousarray(hand.default_dofs, dtype=np.float64)
    for name, mesh in objects:
        scene = make_scene(mesh)
        poses = planned_poses(mesh, hand, count)
        best = np.inf
        for _ in range(passes):
            t0 = time.perf_counter()
            grasps = _core.simulate_grasps(hand._model, scene, poses, dofs, sg.SimulateOptions())
            best = min(best, (time.perf_counter() - t0) / len(poses))
        ok = sum(g.status == "ok" for g in grasps)
        closed = sum(g.quality is not None and g.quality.force_closure for g in grasps)
        print(
            f"| {name} | {len(mesh.faces)} | {len(poses)} | {1e3 * best:.3f} ms | {ok} | {closed} |"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--grasps", type=int, default=300)
    parser.add_argument("--planned", action="store_true", help="the planner's start poses")
    parser.add_argument("--passes", type=int, default=5, help="passes with --planned")
    args = parser.parse_args()
    hand = sg.Hand.barrett()
    if SHARED.is_dir():
        objects = [(p.stem, sg.load_mesh(p)) for p in sorted(SHARED.glob("*.obj"))]
    else:
        objects = [("sample:bottle", sg.sample_object("bottle"))]
    if args.planned:
        print(f"# {platform.machine()}, {os.cpu_count()} cores, one thread; Barrett")
        planned(objects, hand, args.grasps, args.passes)
        return
    print(
        f"# {platform.machine()}, {os.cpu_count()} cores; Barrett, {args.grasps} random poses per object"
    )
    print("| object | triangles | per grasp | grasps / s | ok | force-closed |")
    print("|---|---|---|---|---|---|")
    rng = np.random.default_rng(0)
    for name, mesh in objects:
        scene = make_scene(mesh)
        poses = facing_poses(mesh, args.grasps, rng)
        t0 = time.perf_counter()
        grasps = [sg.simulate_grasp(hand, mesh, p, scene=scene) for p in poses]
        dt = (time.perf_counter() - t0) / len(poses)
        ok = sum(g.status == "ok" for g in grasps)
        closed = sum(g.quality is not None and g.quality.force_closure for g in grasps)
        print(
            f"| {name} | {len(mesh.faces)} | {1e3 * dt:.2f} ms | {1 / dt:.0f} | {ok} | {closed} |"
        )


if __name__ == "__main__":
    main()
