"""Every hand on the YCB meshes: the grasp simulation per grasp (approach + closing + contacts +
ε, from random palm poses facing the object; the closing alone is a part of it) and a full
default tree plan per mesh (time, candidates, force-closed grasps, best ε, and how many of the
five best force-closed grasps hold in the shake test).

Hands: the three shipped ones, and with ../shared/data/hands the Panda gripper URDF (no spec)
and the Allegro (the spec in tests/data). Run:  python benches/bench_hands.py [--grasps 200]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import numpy as np

import sqgrasp_rs as sg
from bench_grasp import facing_poses
from sqgrasp_rs.grasp import make_scene

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "data"
YCB = SHARED / "meshes" / "ycb"
HANDS = SHARED / "hands"


def hands() -> list[tuple[str, sg.Hand]]:
    out = [(name, sg.Hand.shipped(name)) for name in sg.Hand.shipped_names()]
    panda = HANDS / "panda_gripper_dexurdf" / "panda_gripper_glb.urdf"
    allegro = HANDS / "allegro_hand_right_dexurdf" / "allegro_hand_right.urdf"
    if panda.is_file():
        out.append(("panda URDF (no spec)", sg.Hand.from_urdf(panda)))
    if allegro.is_file():
        spec = ROOT / "tests" / "data" / "allegro_hand_right.toml"
        out.append(("allegro (tests/data spec)", sg.Hand.from_urdf(allegro, spec=spec)))
    return out


def per_grasp(hand: sg.Hand, mesh, count: int) -> float:
    """Seconds per simulated grasp from `count` random facing poses."""
    scene = make_scene(mesh)
    poses = facing_poses(mesh, count, np.random.default_rng(0))
    t0 = time.perf_counter()
    for pose in poses:
        sg.simulate_grasp(hand, mesh, pose, scene=scene)
    return (time.perf_counter() - t0) / count


def held_of_best(hand: sg.Hand, mesh, plan: sg.GraspPlan) -> str:
    closed = [g for g in plan.grasps if g.epsilon > 0][:5]
    held = sum(sg.validate_grasp(hand, mesh, g, seed=0).held for g in closed)
    return f"{held}/{len(closed)}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--grasps", type=int, default=200)
    args = parser.parse_args()
    if not YCB.is_dir():
        raise SystemExit(f"{YCB} is not present: this benchmark needs the shared YCB meshes")
    meshes = [
        (p.stem, sg.load_mesh(p)) for p in sorted(YCB.iterdir()) if p.suffix in (".obj", ".ply")
    ]
    print(f"# {platform.machine()}, {os.cpu_count()} cores; {args.grasps} random poses per mesh")
    print(
        "| hand | mesh | faces | per grasp | plan | candidates | force-closed | best ε | held (5 best) |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for label, hand in hands():
        for name, mesh in meshes:
            dt = per_grasp(hand, mesh, args.grasps)
            t0 = time.perf_counter()
            plan = sg.plan_grasps(mesh, hand, seed=0)
            seconds = time.perf_counter() - t0
            best = plan.grasps[0].epsilon if plan.grasps else 0.0
            print(
                f"| {label} | {name} | {len(mesh.faces)} | {1e3 * dt:.2f} ms | {seconds:.1f} s "
                f"| {plan.stats.candidates} | {plan.stats.force_closed} | {best:.3f} "
                f"| {held_of_best(hand, mesh, plan)} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
