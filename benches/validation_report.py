"""Shake tests over the plans of the sample objects and the shared meshes: how many statically
stable grasps (ε ≥ 0.1) hold an object of 0.2 kg in the rapier shake test, and how holding
relates to ε. Every grasp also gets the no-load control (the squeeze alone, gravity off, no
shake): a grasp lost there is lost to the squeeze, not to the load: to the simulation's creep,
or to the fingers' own torques pushing the object out.

Per object: a tree plan (n = 6) with the paper's heuristic (``paper=True``, as in the issue's
measurement) or, with ``--planner default``, the default planner (refinement included); every
grasp with ε ≥ 0.1 is validated (at most ``--cap``, a seeded random choice beyond that), plus
as many grasps with ε < 0.1 (force-closed or not) for the comparison. Writes a Markdown table
to ``--out``.

With ``--all`` every ε ≥ 0.1 grasp of each plan, not only the sample, is also squeezed without
load: the cap weights an object with few such grasps (the P-51's 43) as much as one with
hundreds, so the pooled rate over all of them is the planner's own. With ``--oracle`` the
ε ≥ 0.1 grasps lost without load are also squeezed in the MuJoCo harness of the tests
(``tests/mujoco_shake.py``, needs ``mujoco``): a loss that MuJoCo keeps is rapier's alone, one
it loses too is the hand squeezing the object out.

Run:  python benches/validation_report.py [--meshes DIR] [--out FILE] [--cap 60] [--oracle]
                                           [--planner paper|default] [--all]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import sqgrasp_rs as sg
from objects import DEFAULT_MESHES, objects
from sqgrasp_rs.validate import ShakeOptions, dynamic_object, validate_grasps

PLANNERS = {
    "paper": "the paper's heuristic, `paper=True`",
    "default": "the default planner, refinement included",
}
BINS = (0.0, 1e-12, 0.05, 0.1, 0.2, 0.3, np.inf)
BIN_NAMES = (
    "0 (no force closure)",
    "(0, 0.05)",
    "[0.05, 0.1)",
    "[0.1, 0.2)",
    "[0.2, 0.3)",
    "≥ 0.3",
)


def pick(grasps: list[sg.Grasp], cap: int, rng: np.random.Generator) -> list[sg.Grasp]:
    if len(grasps) <= cap:
        return grasps
    return [grasps[i] for i in sorted(rng.choice(len(grasps), cap, replace=False))]


def oracle_keeps(hand: sg.Hand, mesh, hulls, grasps: list[sg.Grasp]) -> int:
    """How many of ``grasps`` the MuJoCo harness keeps under the squeeze alone."""
    tests = str(Path(__file__).resolve().parent.parent / "tests")
    if tests not in sys.path:
        sys.path.insert(0, tests)
    import mujoco_shake

    axis = sg.validate.shake_axis(0)
    return sum(mujoco_shake.shake(hand, mesh, hulls, g, axis, load=False).held for g in grasps)


@dataclass
class Row:
    """One object's line of the report."""

    name: str
    stable: int  # grasps with ε ≥ 0.1 in the plan
    validated: int  # of them, validated
    held: float
    weak_validated: int
    weak_held: float
    lost: int  # validated ε ≥ 0.1 grasps lost without load
    kept_by_oracle: int | None
    ms_per_test: float
    lost_all: int | None = None  # with --all: every ε ≥ 0.1 grasp squeezed alone
    kept_all: int | None = None


def report_object(name, mesh, hand, rng, args) -> tuple[Row, list[tuple[float, bool, bool]]]:
    """Validates one object's sample; returns its row and (ε, held, held without load) per
    validated grasp."""
    plan = sg.plan_grasps(mesh, hand, n=6, seed=0, paper=args.planner == "paper")
    stable = [g for g in plan.grasps if g.epsilon >= sg.STABLE_EPSILON]
    weak = [g for g in plan.grasps if g.epsilon < sg.STABLE_EPSILON]
    chosen = pick(stable, args.cap, rng) + pick(weak, args.cap, rng)
    t = time.perf_counter()
    body = dynamic_object(mesh)
    results = validate_grasps(hand, mesh, chosen, obj=body, control=True)
    seconds = time.perf_counter() - t
    pairs = list(zip(chosen, results, strict=True))
    held_stable = [v.held for g, v in pairs if g.epsilon >= sg.STABLE_EPSILON]
    held_weak = [v.held for g, v in pairs if g.epsilon < sg.STABLE_EPSILON]
    lost = [g for g, v in pairs if g.epsilon >= sg.STABLE_EPSILON and not v.control_held]
    row = Row(
        name,
        len(stable),
        len(held_stable),
        float(np.mean(held_stable)) if held_stable else float("nan"),
        len(held_weak),
        float(np.mean(held_weak)) if held_weak else float("nan"),
        len(lost),
        oracle_keeps(hand, mesh, body.hulls, lost) if args.oracle else None,
        1e3 * seconds / max(len(chosen), 1),
    )
    if args.all:
        no_load = ShakeOptions().no_load()
        squeezed = validate_grasps(hand, mesh, stable, obj=body, options=no_load)
        lost_all = [g for g, v in zip(stable, squeezed, strict=True) if not v.held]
        row.lost_all = len(lost_all)
        row.kept_all = oracle_keeps(hand, mesh, body.hulls, lost_all) if args.oracle else None
    return row, [(g.epsilon, v.held, v.control_held) for g, v in pairs]


def dash(value) -> str:
    return "—" if value is None else str(value)


def object_table(rows: list[Row], args) -> list[str]:
    header = (
        "| object | grasps ε ≥ 0.1 | validated | held | lost without load | of them, MuJoCo "
        "keeps | validated ε < 0.1 | held | ms / test |"
    )
    rule = "|---|---:|---:|---:|---:|---:|---:|---:|---:|"
    if args.all:
        header += " all ε ≥ 0.1: lost without load | of them, MuJoCo keeps |"
        rule += "---:|---:|"
    lines = [header, rule]
    for r in rows:
        line = (
            f"| {r.name} | {r.stable} | {r.validated} | {r.held:.0%} | {r.lost} "
            f"| {dash(r.kept_by_oracle)} | {r.weak_validated} | {r.weak_held:.0%} "
            f"| {r.ms_per_test:.0f} |"
        )
        if args.all:
            line += f" {r.lost_all} | {dash(r.kept_all)} |"
        lines.append(line)
    return lines


def columns(pooled: list[tuple[float, bool, bool]]) -> tuple[np.ndarray, ...]:
    """ε, held and held without load of the validated grasps, as arrays."""
    return tuple(np.array(column) for column in zip(*pooled, strict=True))


def epsilon_bins(pooled: list[tuple[float, bool, bool]]) -> list[str]:
    eps, held, control = columns(pooled)
    lines = ["Held against ε (all validated grasps pooled):", ""]
    lines += ["| ε | grasps | held | held without load |", "|---|---:|---:|---:|"]
    for lo, hi, label in zip(BINS[:-1], BINS[1:], BIN_NAMES, strict=True):
        sel = (eps >= lo) & (eps < hi) if lo > 0 else eps < hi
        if sel.any():
            lines.append(
                f"| {label} | {int(sel.sum())} | {held[sel].mean():.0%} "
                f"| {control[sel].mean():.1%} |"
            )
    return lines


def summary(rows: list[Row], pooled: list[tuple[float, bool, bool]], args) -> str:
    eps, held, control = columns(pooled)
    stable = eps >= sg.STABLE_EPSILON
    n = int(stable.sum())
    text = (
        f"Of the validated grasps with ε ≥ 0.1, **{held[stable].mean():.0%}** held "
        f"({int(held[stable].sum())} of {n}); of those below, {held[~stable].mean():.0%}. "
        f"Lost under the squeeze alone (the no-load control): {int((~control[stable]).sum())} "
        f"of {n} ({(~control[stable]).mean():.1%}) with ε ≥ 0.1."
    )
    if args.oracle:
        text += " Of those, " + rapiers_alone(sum(r.kept_by_oracle for r in rows), n)
    if args.all:
        total = sum(r.stable for r in rows)
        lost = sum(r.lost_all for r in rows)
        per_object = np.mean([r.lost_all / r.stable for r in rows if r.stable])
        text += (
            f" Over **every** ε ≥ 0.1 grasp of the plans (`--all`), the squeeze alone loses "
            f"{lost} of {total} (**{lost / total:.1%}**; the mean of the objects' rates "
            f"{per_object:.1%})."
        )
        if args.oracle:
            text += " Of them, " + rapiers_alone(sum(r.kept_all for r in rows), total)
    return text


def rapiers_alone(kept: int, total: int) -> str:
    """The sentence on the losses MuJoCo keeps, out of ``total`` ε ≥ 0.1 grasps."""
    return (
        f"the MuJoCo harness keeps {kept}: the losses that are rapier's alone are {kept} of "
        f"{total} ({kept / total:.1%})."
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--meshes", type=Path, default=DEFAULT_MESHES)
    parser.add_argument("--out", type=Path, default=Path("validation.md"))
    parser.add_argument("--cap", type=int, default=60)
    parser.add_argument("--only", default="")
    parser.add_argument("--oracle", action="store_true", help="MuJoCo on the no-load losses")
    parser.add_argument("--planner", choices=("paper", "default"), default="paper")
    parser.add_argument(
        "--all", action="store_true", help="also squeeze every ε ≥ 0.1 grasp without load"
    )
    args = parser.parse_args()
    hand = sg.Hand.barrett()
    rng = np.random.default_rng(0)
    rows, pooled = [], []
    for name, mesh in objects(args.meshes):
        if args.only and not any(s in name for s in args.only.split(",")):
            continue
        row, validated = report_object(name, mesh, hand, rng, args)
        rows.append(row)
        pooled += validated
        print(row, flush=True)
    lines = [
        "# Shake tests of planned grasps",
        "",
        f"`python benches/validation_report.py --planner {args.planner}"
        f"{' --all' if args.all else ''}` on {platform.processor() or platform.machine()}"
        f" ({os.cpu_count()} cores); Barrett, tree plans (n = 6, {PLANNERS[args.planner]}), "
        "0.2 kg, μ = 1, the default shake test of `sqgrasp_rs.validate` and its no-load "
        "control (ms / test: both, wall time over both cores).",
        "",
        *object_table(rows, args),
        "",
        *epsilon_bins(pooled),
        "",
        summary(rows, pooled, args),
    ]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
