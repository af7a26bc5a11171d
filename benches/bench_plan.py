"""Planner benchmark: time and yield of the "tree", "greedy" and "uniform" strategies (n = 6,
Barrett) over the shipped sample objects and the shared meshes.
Yield = stable grasps (ε ≥ 0.1) per 100 simulated candidates.
Run:  python benches/bench_plan.py [--meshes DIR]
"""

from __future__ import annotations

import argparse
import os
import platform
from pathlib import Path

import numpy as np

import sqgrasp_rs as sg
from objects import DEFAULT_MESHES, objects


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--meshes", type=Path, default=DEFAULT_MESHES)
    args = parser.parse_args()
    hand = sg.Hand.barrett()
    print(f"# {platform.machine()}, {os.cpu_count()} cores; Barrett, n = 6, spacing 25.4 mm")
    print(
        "| object | faces | tree time | tree cand. | tree yield | best ε | greedy time | uniform time | uniform yield |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    ratios = []
    for name, mesh in objects(args.meshes):
        tree = sg.plan_grasps(mesh, hand, strategy="tree")
        greedy = sg.plan_grasps(mesh, hand, strategy="greedy")
        uniform = sg.plan_grasps(mesh, hand, strategy="uniform")

        def yld(p):
            return 100.0 * p.stats["stable"] / max(1, p.stats["simulated"])

        best = tree.grasps[0].epsilon if tree.grasps else 0.0
        if yld(uniform) > 0:
            ratios.append(yld(tree) / yld(uniform))
        print(
            f"| {name} | {len(mesh.faces)} | {tree.stats['seconds']:.2f} s | {tree.stats['candidates']} | "
            f"{yld(tree):.1f} | {best:.3f} | {greedy.stats['seconds']:.2f} s | "
            f"{uniform.stats['seconds']:.2f} s | {yld(uniform):.1f} |"
        )
    if ratios:
        print(
            f"\nyield tree / uniform: mean {np.mean(ratios):.2f}, min {np.min(ratios):.2f}, max {np.max(ratios):.2f}"
        )


if __name__ == "__main__":
    main()
