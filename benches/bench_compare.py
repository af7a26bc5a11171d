"""Does the tree earn its keep? The default tree plan, the paper's tree plan and the uniform
baseline (approach along the mesh's own normals) at equal candidate count and at equal wall
time, over the shipped samples and the shared meshes (Barrett, n = 6).

Per plan: ε10 = mean ε of the 10 best distinct grasps (a missing grasp counts 0), the time, and
held = how many of those 10 hold in the shake test (default protocol, 0.2 kg). Plans:
- tree: the default planner (see sg.PlanOptions());
- paper: the paper's heuristic exactly (sg.PlanOptions.paper());
- uniform: the baseline with the paper's heuristic at the default spacing (25.4 mm);
- uniform =count: its spacing set so that it simulates as many candidates as the default
  tree plan (its refinement's simulations included);
- uniform =time: its spacing set so that it takes as long as the default tree plan;
- uniform+ =time: the baseline with the default planner's refinement and preshapes, at equal
  time (what the tree itself adds beyond those).
Spacing for equal time: time grows as 1 / spacing^2; two corrections from the default spacing.

With --variants: the tree plan's options instead (screening, every preshape, six thumbs);
with --budgets: refinement budgets (seeds × rounds); with --screens: the screen's threshold on
the superquadric; with --trees: the default plan on its one-sided tree and on a two-sided one;
mean ε10, best ε, time and the share screened out of each.

Run:  python benches/bench_compare.py [--meshes DIR] [--only NAME,...]
          [--variants | --budgets | --screens | --trees]
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import warnings
from pathlib import Path

import numpy as np

import sqgrasp_rs as sg
from objects import DEFAULT_MESHES, objects

TOP = 10


def eps10(plan: sg.GraspPlan) -> float:
    """Mean ε of the 10 best distinct grasps, a missing grasp counting 0."""
    return float(sum(g.epsilon for g in plan.distinct(TOP))) / TOP


def held(plan: sg.GraspPlan, mesh, hand: sg.Hand) -> int:
    """How many of the 10 best distinct grasps hold in the shake test."""
    grasps = plan.distinct(TOP)
    if not grasps:
        return 0
    return sum(v.held for v in sg.validate_grasps(hand, mesh, grasps))


def total_simulated(plan: sg.GraspPlan) -> int:
    return plan.stats.simulated + (plan.stats.refine_simulated or 0)


def uniform_at_count(mesh, hand, count: int, options: sg.PlanOptions) -> sg.GraspPlan:
    """The uniform plan whose spacing gives about ``count`` simulations (3 thumbs a sample)."""
    spacing = math.sqrt(float(mesh.area) * 3 / max(count, 24))
    return sg.plan_grasps(mesh, hand, options=options.replace(spacing=spacing))


def uniform_at_time(mesh, hand, seconds: float, options: sg.PlanOptions) -> sg.GraspPlan:
    """The uniform plan whose spacing makes it take about ``seconds``."""
    spacing = options.spacing
    for _ in range(3):
        plan = sg.plan_grasps(mesh, hand, options=options.replace(spacing=spacing))
        ratio = plan.stats.seconds / seconds
        if abs(ratio - 1) < 0.15:
            break
        spacing *= math.sqrt(ratio)
    return plan


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--meshes", type=Path, default=DEFAULT_MESHES)
    parser.add_argument("--only", default="", help="comma-separated parts of object names")
    sweeps = {"variants": variants, "budgets": budgets, "screens": screens, "trees": trees}
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--variants", action="store_true", help="compare the tree's options")
    which.add_argument("--budgets", action="store_true", help="compare refinement budgets")
    which.add_argument("--screens", action="store_true", help="compare screening thresholds")
    which.add_argument("--trees", action="store_true", help="one-sided against two-sided trees")
    args = parser.parse_args()
    only = [s for s in args.only.split(",") if s]
    for flag, make in sweeps.items():
        if getattr(args, flag):
            sweep(args.meshes, only, make())
            return
    hand = sg.Hand.barrett()
    paper = sg.PlanOptions.paper()
    uniform = paper.replace(strategy="uniform")
    uniform_plus = sg.PlanOptions(strategy="uniform")
    print(f"# {platform.machine()}, {os.cpu_count()} cores; Barrett, n = 6; ε10 / seconds / held")
    columns = ["tree", "paper", "uniform", "uniform =count", "uniform =time", "uniform+ =time"]
    print("| object | " + " | ".join(columns) + " |")
    print("|---|" + "---|" * len(columns))
    rows: list[list[float]] = []
    held_counts: dict[str, list[int]] = {c: [] for c in columns}
    warnings.simplefilter("ignore", sg.DecompositionWarning)
    for name, mesh in objects(args.meshes):
        if only and not any(o in name for o in only):
            continue
        tree = sg.plan_grasps(mesh, hand)
        t = tree.stats.seconds
        plans = {
            "tree": tree,
            "paper": sg.plan_grasps(mesh, hand, options=paper),
            "uniform": sg.plan_grasps(mesh, hand, options=uniform),
            "uniform =count": uniform_at_count(mesh, hand, total_simulated(tree), uniform),
            "uniform =time": uniform_at_time(mesh, hand, t, uniform),
            "uniform+ =time": uniform_at_time(mesh, hand, t, uniform_plus),
        }
        cells = []
        row = []
        for c in columns:
            p = plans[c]
            h = held(p, mesh, hand)
            held_counts[c].append(h)
            row.append(eps10(p))
            cells.append(f"{eps10(p):.3f} / {p.stats.seconds:.1f} s / {h}")
        rows.append(row)
        print(f"| {name} | " + " | ".join(cells) + " |", flush=True)
    if not rows:
        return
    e = np.array(rows)
    print(
        f"\nover {len(rows)} objects: mean ε10 "
        + ", ".join(f"{c} {e[:, k].mean():.3f}" for k, c in enumerate(columns))
    )
    base = e[:, columns.index("uniform =time")]
    for c in ("tree", "paper"):
        x = e[:, columns.index(c)]
        ok = base > 0
        print(
            f"{c} / uniform =time: ratio of means {x.mean() / base.mean():.2f}, per object mean "
            f"{(x[ok] / base[ok]).mean():.2f}, better on {int((x > base).sum())} of {len(x)}"
        )
    plus = e[:, columns.index("uniform+ =time")]
    x = e[:, 0]
    print(
        f"tree / uniform+ =time (same refinement): ratio of means {x.mean() / plus.mean():.2f}, "
        f"better on {int((x > plus).sum())} of {len(x)}"
    )
    print(
        "held of the 10 best: "
        + ", ".join(f"{c} {100 * sum(h) / (TOP * len(h)):.0f} %" for c, h in held_counts.items())
    )


def variants() -> dict[str, sg.PlanOptions]:
    """The tree plan's options beyond the paper, and the paper's screened."""
    default = sg.PlanOptions()
    return {
        "tree (default)": default,
        "screened": default.replace(screen=True),
        "screened, every preshape": default.replace(screen=True, preshapes=True),
        "screened, every preshape, 6 thumbs": default.replace(
            screen=True, preshapes=True, thumbs=6
        ),
        "paper, screened": sg.PlanOptions.paper().replace(screen=True),
    }


def trees() -> dict[str, sg.PlanOptions]:
    """The default plan on its one-sided tree and on a two-sided one (decompose's default)."""
    default = sg.PlanOptions()
    return {
        "one-sided tree (default)": default,
        "two-sided tree": default.replace(two_sided_tree=True),
    }


def budgets() -> dict[str, sg.PlanOptions]:
    """Refinement budgets: seeds × rounds."""
    default = sg.PlanOptions()
    return {
        f"{k} × {r}": default.replace(refine=k, refine_rounds=r)
        for k, r in ((5, 3), (10, 3), (10, 5), (20, 3), (20, 5), (40, 8), (80, 12))
    }


def screens() -> dict[str, sg.PlanOptions]:
    """The screen's threshold: ε a candidate must reach on its superquadric."""
    default = sg.PlanOptions()
    out = {"not screened (default)": default}
    for t in (0.1, 0.05, 0.02, 0.0):
        out[f"screened, ε ≥ {t:g} on the superquadric"] = default.replace(
            screen=True, screen_threshold=t
        )
    return out


def best_epsilon(plan: sg.GraspPlan) -> float:
    best = plan.distinct(1)
    return best[0].epsilon if best else 0.0


def screened_share(plan: sg.GraspPlan) -> float:
    """Share of the candidates the screen dropped (0 without a screen)."""
    dropped = plan.stats.screened_out or 0
    return dropped / max(1, dropped + plan.stats.simulated)


def sweep(meshes: Path, only: list[str], options: dict[str, sg.PlanOptions]) -> None:
    """Mean ε10, best ε, time and screened share of each of ``options`` over the objects."""
    hand = sg.Hand.barrett()
    found: dict[str, list[tuple[float, float, float, float]]] = {k: [] for k in options}
    warnings.simplefilter("ignore", sg.DecompositionWarning)
    for name, mesh in objects(meshes):
        if only and not any(o in name for o in only):
            continue
        cells = []
        for label, opts in options.items():
            plan = sg.plan_grasps(mesh, hand, options=opts)
            row = (eps10(plan), best_epsilon(plan), plan.stats.seconds, screened_share(plan))
            found[label].append(row)
            cells.append(f"{row[0]:.3f} / {row[2]:.1f} s")
        print(f"| {name} | " + " | ".join(cells) + " |", flush=True)
    print(
        "\n| variant | mean ε10 | mean best ε | mean time | screened out |\n|---|---|---|---|---|"
    )
    for label, rows in found.items():
        e, b, t, share = np.array(rows).mean(axis=0)
        print(f"| {label} | {e:.3f} | {b:.3f} | {t:.1f} s | {100 * share:.0f} % |")


if __name__ == "__main__":
    main()
