"""The paper's experiments (Goldfeder et al. 2007, §IV), reproducible in one command, with the
paper's planner exactly (paper=True: no refinement):

(a) Fig. 3: per object the 3 best distinct grasps of the tree planner (n = 6), their level and ε:
    a table and one PNG;
(b) Fig. 4: the multi-level tree against the best single level (strategy "level" for m = 1..n,
    keeping the level with the best grasp, which needs a priori knowledge): ε of the k-th best
    distinct grasp for k = 1..10 and the run time of each: a table and a plot;
(c) yield: stable grasps (ε ≥ 0.1) per 100 simulated candidates, tree (and tree with screen=True)
    against the uniform baseline.

Run:  python benches/paper_experiments.py [--meshes DIR] [--out DIR] [--only flask,mug]
      [--hand barrett|franka_hand|robotiq_2f85|HAND.urdf|SPEC.toml] [--spec SPEC.toml]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import numpy as np

import sqgrasp_rs as sg
from objects import DEFAULT_MESHES, objects
from sqgrasp_rs.hand import load_hand
from sqgrasp_rs.render import render_panels

K_BEST = 10


def kth_best(plan: sg.GraspPlan, k: int = K_BEST) -> list[float]:
    eps = [g.epsilon for g in plan.distinct(k)]
    return eps + [0.0] * (k - len(eps))


def fig3(name: str, mesh, hand, tree: sg.GraspPlan) -> tuple[str, list]:
    """(a) The 3 best distinct grasps of the tree plan: a table row and four picture panels."""
    best = tree.distinct(3)
    row = f"| {name} | " + " | ".join(f"level {g.level}, ε {g.epsilon:.3f}" for g in best) + " |"
    panels = [(name, [(mesh, "#BBBBBB", 1.0)])]
    for g in best:
        items = [(mesh, "#BBBBBB", 1.0)]
        items += [(m, "#0072B2", 1.0) for m in hand.link_meshes(g.pose, g.joints)]
        panels.append((f"level {g.level}, ε {g.epsilon:.3f}", items))
    panels += [("", [(mesh, "#FFFFFF", 0.0)])] * (3 - len(best))
    return row, panels


def fig4(name: str, mesh, hand, n: int, tree: sg.GraspPlan, t_tree: float) -> tuple[str, tuple]:
    """(b) The tree against every single level, keeping the level with the best grasp: a table
    row and the two k-th best curves."""
    levels = []
    for m in range(1, n + 1):
        t0 = time.perf_counter()
        plan = sg.plan_grasps(mesh, hand, n=n, strategy="level", level=m, paper=True)
        levels.append((kth_best(plan), time.perf_counter() - t0, m))
    single, t_single, m_best = max(levels, key=lambda x: (x[0][0], -x[2]))
    multi = kth_best(tree)
    row = (
        f"| {name} | {m_best} | "
        + " | ".join(f"{a:.3f} / {b:.3f}" for a, b in zip(multi, single, strict=True))
        + f" | {t_tree:.1f} s / {t_single:.1f} s |"
    )
    return row, (multi, single)


def yield_row(name: str, mesh, hand, n: int, tree: sg.GraspPlan) -> str:
    """(c) Stable grasps per 100 simulated: tree, screened tree and the uniform baseline."""
    uniform = sg.plan_grasps(mesh, hand, strategy="uniform", paper=True)
    screened = sg.plan_grasps(mesh, hand, n=n, strategy="tree", screen=True, paper=True)

    def yld(p: sg.GraspPlan) -> float:
        return 100.0 * p.stats.stable / max(1, p.stats.simulated)

    return (
        f"| {name} | {yld(tree):.1f} ({tree.stats.simulated}) | "
        f"{yld(screened):.1f} ({screened.stats.simulated}) | "
        f"{yld(uniform):.1f} ({uniform.stats.simulated}) |"
    )


def report(header: str, fig3_rows: list[str], fig4_rows: list[str], yield_rows: list[str]) -> str:
    lines = [
        header,
        "",
        "## (a) Fig. 3: the 3 best distinct grasps",
        "",
        "| object | 1st | 2nd | 3rd |",
        "|---|---|---|---|",
        *fig3_rows,
        "",
        "## (b) Fig. 4: ε of the k-th best distinct grasp, tree / best single level",
        "",
        "| object | best level | "
        + " | ".join(f"k={k}" for k in range(1, K_BEST + 1))
        + " | time tree / level |",
        "|---|---|" + "---|" * K_BEST + "---|",
        *fig4_rows,
        "",
        "## (c) yield: stable grasps per 100 simulated (candidates)",
        "",
        "| object | tree | screened tree | uniform |",
        "|---|---|---|---|",
        *yield_rows,
    ]
    return "\n".join(lines) + "\n"


def plot_fig4(curves: dict[str, tuple], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = min(5, len(curves))
    rows = -(-len(curves) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(2.6 * cols, 2.4 * rows), squeeze=False)
    for ax in axes.flat[len(curves) :]:
        ax.set_axis_off()
    for ax, (name, (multi, single)) in zip(axes.flat, curves.items(), strict=False):
        k = np.arange(1, K_BEST + 1)
        ax.plot(k, multi, "o-", label="tree")
        ax.plot(k, single, "s--", label="best level")
        ax.set_title(name, fontsize=8)
        ax.set_xlabel("k-th best grasp", fontsize=7)
        ax.set_ylim(bottom=0)
    axes[0][0].set_ylabel("ε")
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--meshes", type=Path, default=DEFAULT_MESHES)
    parser.add_argument("--out", type=Path, default=Path("paper_experiments"))
    parser.add_argument("--n", type=int, default=6)
    parser.add_argument("--only", default="", help="comma-separated name fragments to keep")
    parser.add_argument("--hand", default="barrett", help="a shipped hand, a URDF or a spec")
    parser.add_argument("--spec", type=Path, default=None, help="the grasp spec of a URDF")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    hand = load_hand(args.hand, args.spec)
    keep = [s for s in args.only.split(",") if s]
    fig3_panels, fig3_rows, fig4_rows, yield_rows = [], [], [], []
    curves = {}
    for name, mesh in objects(args.meshes):
        if keep and not any(s in name for s in keep):
            continue
        t0 = time.perf_counter()
        tree = sg.plan_grasps(mesh, hand, n=args.n, strategy="tree", paper=True)
        t_tree = time.perf_counter() - t0
        row, panels = fig3(name, mesh, hand, tree)
        fig3_rows.append(row)
        fig3_panels += panels
        row, curves[name] = fig4(name, mesh, hand, args.n, tree, t_tree)
        fig4_rows.append(row)
        yield_rows.append(yield_row(name, mesh, hand, args.n, tree))
        print(f"done {name}", flush=True)
    header = f"# {platform.machine()}, {os.cpu_count()} cores; {hand.name}, n = {args.n}"
    text = report(header, fig3_rows, fig4_rows, yield_rows)
    (args.out / "paper_experiments.md").write_text(text)
    print(text)
    if fig3_panels:
        render_panels(
            fig3_panels,
            args.out / "fig3_best_grasps.png",
            columns=4,
            shared_bounds=False,
            panel_size=2.6,
        )
    if curves:
        plot_fig4(curves, args.out / "fig4_tree_vs_level.png")


if __name__ == "__main__":
    main()
