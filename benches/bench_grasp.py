"""Grasp simulation speed: approach + close + contacts + ε for the shipped Barrett on 15k-triangle
meshes (the YCB meshes under ../shared/data when present, else a shipped sample), from random
palm poses facing the object. Run:  python benches/bench_grasp.py [--grasps 300]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import numpy as np

import sqgrasp_rs as sg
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--grasps", type=int, default=300)
    args = parser.parse_args()
    hand = sg.Hand.barrett()
    if SHARED.is_dir():
        objects = [(p.stem, sg.load_mesh(p)) for p in sorted(SHARED.glob("*.obj"))]
    else:
        objects = [("sample:bottle", sg.sample_object("bottle"))]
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
