"""Scaling benchmark: surface sampling against the sample count, the collision scene and a whole
plan against the face count. Near-linear means 4x the input costs about 4x (not 10x) the time.

Sampling: ``sg.sample_surface(flask, count)`` (4 draws per sample), split into the numpy draws
and the core's farthest-point subset. Scenes and plans: a YCB mesh (or the sample bottle)
subdivided to each face count, the Barrett, default options.
Run:  python benches/bench_scaling.py [--counts 1e5,3e5,1e6] [--faces 5e5,2e6] [--plan]
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np
import trimesh

import sqgrasp_rs as sg
from objects import DEFAULT_MESHES
from sqgrasp_rs import _core


def sampling(count: int) -> tuple[float, float]:
    mesh = sg.sample_object("flask")
    points, _ = trimesh.sample.sample_surface(mesh, 4 * count, seed=1)
    points = np.ascontiguousarray(points)
    t_fps = time.perf_counter()
    _core.farthest_point_sample(points, count, 0)
    done = time.perf_counter()
    sg.sample_surface(mesh, count=count)
    return time.perf_counter() - done, done - t_fps


def subdivided(faces: int) -> trimesh.Trimesh:
    path = DEFAULT_MESHES / "ycb" / "mustard_bottle.ply"
    mesh = sg.load_mesh(path) if path.exists() else sg.sample_object("bottle")
    while len(mesh.faces) * 4 <= faces:
        mesh = mesh.subdivide()
    if len(mesh.faces) < faces:  # split the largest faces until the count is reached
        extra = faces - len(mesh.faces)
        order = np.argsort(-mesh.area_faces)[: extra // 3]
        mesh = mesh.subdivide(face_index=order)
    return mesh


def scene_seconds(mesh: trimesh.Trimesh) -> float:
    v = np.ascontiguousarray(mesh.vertices)
    f = np.ascontiguousarray(mesh.faces, dtype=np.int64)
    t = time.perf_counter()
    _core.Scene(v, f, bool(mesh.is_watertight))
    return time.perf_counter() - t


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--counts", default="1e5,3e5,1e6")
    parser.add_argument("--faces", default="5e5,2e6")
    parser.add_argument("--plan", action="store_true", help="also time a default plan per mesh")
    args = parser.parse_args()
    print(f"# {platform.machine()}, {_cpus()} cores")
    print("| samples | sample_surface | of it: farthest-point subset |\n|---|---|---|")
    for c in (int(float(x)) for x in args.counts.split(",")):
        whole, fps = sampling(c)
        print(f"| {c:,} | {whole:.2f} s | {fps:.2f} s |", flush=True)
    print("\n| faces | scene build | plan | plan stages |\n|---|---|---|---|")
    for n in (int(float(x)) for x in args.faces.split(",")):
        mesh = subdivided(n)
        scene = scene_seconds(mesh)
        plan, stages = "", ""
        if args.plan:
            t = time.perf_counter()
            result = sg.plan_grasps(mesh)
            plan = f"{time.perf_counter() - t:.1f} s"
            stages = ", ".join(f"{k} {v:.1f}" for k, v in result.stats.stage_seconds.items())
        print(f"| {len(mesh.faces):,} | {scene:.2f} s | {plan} | {stages} |", flush=True)


def _cpus() -> int:
    import os

    return len(os.sched_getaffinity(0))


if __name__ == "__main__":
    main()
