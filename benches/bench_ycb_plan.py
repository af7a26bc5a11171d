"""Default tree plans on the 15k-triangle YCB meshes (the issue-13 target: ≤ 2 s each on the
2-core VM): wall time of `sg.plan_grasps(mesh)` with the Barrett (median and fastest of
--repeat plans), the grasps it returns, the best ε, and the time `sg.grasp_volumes` then takes
to compute every returned grasp's deferred GWS volume (what saving the plan costs on top).
Run:  python benches/bench_ycb_plan.py [--meshes DIR] [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from pathlib import Path

import sqgrasp_rs as sg

YCB = Path(__file__).resolve().parents[2] / "shared" / "data" / "meshes" / "ycb"
NAMES = ("banana.obj", "cracker_box.obj", "master_chef_can.obj", "mustard_bottle.ply")
NAMES += ("power_drill.obj",)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--meshes", type=Path, default=YCB)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    hand = sg.Hand.barrett()
    print(f"# {platform.machine()}, {os.cpu_count()} cores; Barrett, default tree plan")
    print("| object | faces | plan (median) | plan (fastest) | grasps | best ε | all volumes |")
    print("|---|---|---|---|---|---|---|")
    for name in NAMES:
        path = args.meshes / name
        if not path.exists():
            print(f"| {name} | missing | | | | | |")
            continue
        mesh = sg.load_mesh(path)
        times = []
        for _ in range(max(1, args.repeat)):
            t = time.perf_counter()
            plan = sg.plan_grasps(mesh, hand)
            times.append(time.perf_counter() - t)
        t = time.perf_counter()
        sg.grasp_volumes(plan.grasps)
        volumes = time.perf_counter() - t
        best = max((g.epsilon for g in plan.grasps), default=0.0)
        print(
            f"| {path.stem} | {len(mesh.faces)} | {statistics.median(times):.2f} s "
            f"| {min(times):.2f} s | {len(plan.grasps)} | {best:.3f} | {volumes:.2f} s |",
            flush=True,
        )


if __name__ == "__main__":
    main()
