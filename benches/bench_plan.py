"""Planner benchmark: time and yield of the "tree", "greedy" and "uniform" strategies (n = 6,
Barrett, the paper's heuristic: paper=True) over the shipped sample objects and the shared
meshes.
Yield = stable grasps (ε ≥ 0.1) per 100 candidates simulated on the mesh; "screened" is the
tree plan with screen=True (only candidates stable on their own superquadric reach the mesh).
"outside" is the tree plan's time outside its timed stages (decompose, candidates, screen,
simulate, validate): the scene, the crossings of the Python/Rust boundary, building the
results, ranking.
The tree-versus-baseline comparison at equal count and equal time is benches/bench_compare.py.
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
        "| object | faces | tree time | outside | tree cand. | tree yield | best ε "
        "| screened time | screened sim. | screened yield | screened best ε "
        "| greedy time | uniform time | uniform yield |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    shared: list[tuple[float, float, float]] = []  # (tree, screened, uniform) yields
    for name, mesh in objects(args.meshes):
        tree = sg.plan_grasps(mesh, hand, strategy="tree", paper=True)
        screened = sg.plan_grasps(mesh, hand, strategy="tree", screen=True, paper=True)
        greedy = sg.plan_grasps(mesh, hand, strategy="greedy", paper=True)
        uniform = sg.plan_grasps(mesh, hand, strategy="uniform", paper=True)
        if not name.startswith("sample:"):
            shared.append((yld(tree), yld(screened), yld(uniform)))
        print(
            f"| {name} | {len(mesh.faces)} | {tree.stats.seconds:.2f} s "
            f"| {1e3 * outside(tree):.0f} ms "
            f"| {tree.stats.candidates} | {yld(tree):.1f} | {best(tree):.3f} "
            f"| {screened.stats.seconds:.2f} s | {screened.stats.simulated} "
            f"| {yld(screened):.1f} | {best(screened):.3f} "
            f"| {greedy.stats.seconds:.2f} s | {uniform.stats.seconds:.2f} s "
            f"| {yld(uniform):.1f} |"
        )
    if shared:
        t, s, u = np.array(shared).T
        ok = u > 0
        print(
            f"\nover the {len(shared)} shared meshes: mean yield tree {t.mean():.1f}, "
            f"screened {s.mean():.1f}, uniform {u.mean():.1f} stable per 100 simulated"
        )
        for label, y in (("tree", t), ("screened tree", s)):
            r = y[ok] / u[ok]
            print(
                f"yield {label} / uniform: ratio of means {y.mean() / u.mean():.2f}; "
                f"per object mean {r.mean():.2f}, min {r.min():.2f}, max {r.max():.2f}"
            )


def yld(plan: sg.GraspPlan) -> float:
    """Stable grasps per 100 candidates simulated on the mesh."""
    return 100.0 * plan.stats.stable / max(1, plan.stats.simulated)


def outside(plan: sg.GraspPlan) -> float:
    """Seconds of the plan outside its timed stages."""
    return plan.stats.seconds - sum(plan.stats.stage_seconds.values())


def best(plan: sg.GraspPlan) -> float:
    return plan.grasps[0].epsilon if plan.grasps else 0.0


if __name__ == "__main__":
    main()
