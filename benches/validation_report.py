"""Shake tests over the plans of the sample objects and the shared meshes: how many statically
stable grasps (ε ≥ 0.1) hold an object of 0.2 kg in the rapier shake test, and how holding
relates to ε. Every grasp also gets the no-load control (the squeeze alone, gravity off, no
shake): a grasp lost there is lost to the simulation, not to the load.

Per object: a tree plan (n = 6); every grasp with ε ≥ 0.1 is validated (at most ``--cap``, a
seeded random choice beyond that), plus as many grasps with ε < 0.1 (force-closed or not) for
the comparison. Writes a Markdown table to ``--out``.

With ``--oracle`` the ε ≥ 0.1 grasps lost without load are also squeezed in the MuJoCo harness
of the tests (``tests/mujoco_shake.py``, needs ``mujoco``): a loss that MuJoCo keeps is rapier's
alone, one it loses too is the hand squeezing the object out.

Run:  python benches/validation_report.py [--meshes DIR] [--out FILE] [--cap 60] [--oracle]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

import sqgrasp_rs as sg
from objects import DEFAULT_MESHES, objects
from sqgrasp_rs.validate import dynamic_object, validate_grasps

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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--meshes", type=Path, default=DEFAULT_MESHES)
    parser.add_argument("--out", type=Path, default=Path("validation.md"))
    parser.add_argument("--cap", type=int, default=60)
    parser.add_argument("--only", default="")
    parser.add_argument("--oracle", action="store_true", help="MuJoCo on the no-load losses")
    args = parser.parse_args()
    hand = sg.Hand.barrett()
    rng = np.random.default_rng(0)
    rows, pooled = [], []
    for name, mesh in objects(args.meshes):
        if args.only and not any(s in name for s in args.only.split(",")):
            continue
        plan = sg.plan_grasps(mesh, hand, n=6, seed=0, paper=True)
        stable = [g for g in plan.grasps if g.epsilon >= 0.1]
        weak = [g for g in plan.grasps if g.epsilon < 0.1]
        chosen = pick(stable, args.cap, rng) + pick(weak, args.cap, rng)
        t = time.perf_counter()
        body = dynamic_object(mesh)
        results = validate_grasps(hand, mesh, chosen, obj=body, control=True)
        seconds = time.perf_counter() - t
        pairs = list(zip(chosen, results, strict=True))
        stable_pairs = [(g, v) for g, v in pairs if g.epsilon >= 0.1]
        held_stable = [v.held for _, v in stable_pairs]
        held_weak = [v.held for g, v in pairs if g.epsilon < 0.1]
        lost = [g for g, v in stable_pairs if not v.control_held]
        kept_by_oracle = oracle_keeps(hand, mesh, body.hulls, lost) if args.oracle else None
        pooled += [(g.epsilon, v.held, v.control_held) for g, v in pairs]
        rows.append(
            (
                name,
                len(stable),
                len(held_stable),
                float(np.mean(held_stable)) if held_stable else float("nan"),
                len(held_weak),
                float(np.mean(held_weak)) if held_weak else float("nan"),
                len(lost),
                kept_by_oracle,
                1e3 * seconds / max(len(chosen), 1),
            )
        )
        print(*rows[-1], flush=True)
    lines = [
        "# Shake tests of planned grasps",
        "",
        f"`python benches/validation_report.py` on {platform.processor() or platform.machine()}"
        f" ({os.cpu_count()} cores); Barrett, tree plans (n = 6), 0.2 kg, μ = 1, the default "
        "shake test of `sqgrasp_rs.validate` and its no-load control (ms / test: both, wall time "
        "over both cores).",
        "",
        "| object | grasps ε ≥ 0.1 | validated | held | lost without load | of them, MuJoCo "
        "keeps | validated ε < 0.1 | held | ms / test |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name, n_stable, n_vs, h_s, n_vw, h_w, lost, kept, ms in rows:
        lines.append(
            f"| {name} | {n_stable} | {n_vs} | {h_s:.0%} | {lost} | {'—' if kept is None else kept} "
            f"| {n_vw} | {h_w:.0%} | {ms:.0f} |"
        )
    eps = np.array([e for e, _, _ in pooled])
    held = np.array([h for _, h, _ in pooled])
    control = np.array([c for _, _, c in pooled])
    lines += ["", "Held against ε (all validated grasps pooled):", ""]
    lines += ["| ε | grasps | held | held without load |", "|---|---:|---:|---:|"]
    for lo, hi, label in zip(BINS[:-1], BINS[1:], BIN_NAMES, strict=True):
        sel = (eps >= lo) & (eps < hi) if lo > 0 else eps < hi
        if sel.any():
            lines.append(
                f"| {label} | {int(sel.sum())} | {held[sel].mean():.0%} "
                f"| {control[sel].mean():.1%} |"
            )
    stable_sel = eps >= 0.1
    if stable_sel.any():
        lines += [
            "",
            f"Of the validated grasps with ε ≥ 0.1, **{held[stable_sel].mean():.0%}** held "
            f"({int(held[stable_sel].sum())} of {int(stable_sel.sum())}); of those below, "
            f"{held[~stable_sel].mean():.0%}. Lost under the squeeze alone (the no-load "
            f"control): {int((~control[stable_sel]).sum())} of {int(stable_sel.sum())} "
            f"({(~control[stable_sel]).mean():.1%}) with ε ≥ 0.1.",
        ]
        if args.oracle:
            alone = sum(kept for *_, kept, _ in rows)
            lines[-1] += (
                f" Of those, the MuJoCo harness keeps {alone}: the losses that are rapier's alone "
                f"are {alone} of {int(stable_sel.sum())} ({alone / stable_sel.sum():.1%})."
            )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
