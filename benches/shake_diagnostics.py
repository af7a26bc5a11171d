"""Why do grasps fall out of the rapier shake test? Over a fixed set of planned grasps (tree
plans of the shipped samples and the shared meshes, up to ``--per-object`` grasps with ε ≥ 0.1
each, a seeded choice), each solver setting is run

- with no load (gravity off, no shake: the squeeze alone): a grasp lost there is the
  simulation's failure, not the grasp's;
- as the full test, at its time step and at half of it: the verdicts should not change.

Prints one Markdown row per setting: squeeze-only losses, held rate, verdict changes between
dt and dt/2, the largest slip / rotation difference between them among grasps both held, how
many of those differ by over 1 mm / 1°, and the wall time per test.

Run:  python benches/shake_diagnostics.py [--meshes DIR] [--per-object 10] [--only a,b]
                                          [--settings 'default;stabilisation 8'] [--cache DIR]
"""

from __future__ import annotations

import argparse
import time
import zlib
from pathlib import Path
from typing import Any

import numpy as np

import sqgrasp_rs as sg
from objects import DEFAULT_MESHES, objects
from sqgrasp_rs.validate import dynamic_object, validate_grasps

NO_LOAD = {"gravity": (0.0, 0.0, 0.0), "shake_amplitude": 0.0, "shake_rotation": 0.0}
DT = 1.0 / 240.0

#: name -> (time step, solver overrides); the first is the default test.
SETTINGS: dict[str, tuple[float, dict[str, Any]]] = {
    "default": (DT, {}),
    "dt/2": (DT / 2, {}),
    "dt/4": (DT / 4, {}),
    "substeps 8": (DT, {"iterations": 8}),
    "substeps 16": (DT, {"iterations": 16}),
    "pgs 2": (DT, {"pgs_iterations": 2}),
    "pgs 4": (DT, {"pgs_iterations": 4}),
    "pgs 8": (DT, {"pgs_iterations": 8}),
    "pgs 4, friction in bias pass": (DT, {"pgs_iterations": 4, "friction_in_bias_pass": True}),
    "no stabilisation pass": (DT, {"stabilization_iterations": 0}),
    "stabilisation 2": (DT, {"stabilization_iterations": 2}),
    "stabilisation 4": (DT, {"stabilization_iterations": 4}),
    "stabilisation 8": (DT, {"stabilization_iterations": 8}),
    "stabilisation 16": (DT, {"stabilization_iterations": 16}),
    "stabilisation 8, pgs 2": (DT, {"stabilization_iterations": 8, "pgs_iterations": 2}),
    "stabilisation 8, contact 120 Hz": (
        DT,
        {"stabilization_iterations": 8, "contact_frequency": 120.0},
    ),
    "no warm start": (DT, {"warmstart": 0.0}),
    "no contact recycling": (DT, {"contact_recycle_distance": 0.0}),
    "clustering (rapier's default)": (DT, {"contact_clustering": True}),
    "friction in bias pass": (DT, {"friction_in_bias_pass": True}),
    "contact 30 Hz": (DT, {"contact_frequency": 30.0}),
    "contact 120 Hz": (DT, {"contact_frequency": 120.0}),
    "contact ζ 1": (DT, {"contact_damping_ratio": 1.0}),
    "prediction 0.005": (DT, {"prediction_distance": 0.005}),
    "motor damping 0.005 s": (DT, {"motor_damping_time": 0.005}),
    "motor damping 0.1 s": (DT, {"motor_damping_time": 0.1}),
    "motor saturation 1": (DT, {"motor_saturation": 1.0}),
    "links 1000 kg/m³": (DT, {"link_density": 1000.0}),
    "links 5000 kg/m³": (DT, {"link_density": 5000.0}),
    "before 2026-12-23 (1000 kg/m³, 30 Hz)": (
        DT,
        {"link_density": 1000.0, "contact_frequency": 30.0},
    ),
}


def grasp_set(mesh_dir: Path, per_object: int, only: str, cache: Path | None):
    """[(name, mesh, dynamic object, grasps)] over the objects, planned once: with ``cache`` (a
    folder), each object's chosen grasps are kept there as a plan file and read back."""
    hand = sg.Hand.barrett()
    sets = []
    for name, mesh in objects(mesh_dir):
        if only and not any(s in name for s in only.split(",")):
            continue
        path = None if cache is None else cache / f"{name.replace('/', '_')}-{per_object}.npz"
        if path is not None and path.exists():
            stable = list(sg.load_plan(path).grasps)
        else:
            plan = sg.plan_grasps(mesh, hand, n=6, seed=0, paper=True)
            stable = [g for g in plan.grasps if g.epsilon >= 0.1]
            if len(stable) > per_object:
                # Seeded per object, so that a partly cached set picks the same grasps.
                rng = np.random.default_rng(zlib.crc32(name.encode()))
                stable = [stable[i] for i in sorted(rng.choice(len(stable), per_object, False))]
            if path is not None:
                cache.mkdir(parents=True, exist_ok=True)
                sg.GraspPlan(stable, plan.stats, plan.hand_name).save(path)
        sets.append((name, mesh, dynamic_object(mesh), stable))
        print(f"{name}: {len(stable)} grasps", flush=True)
    return sets


def run(hand, sets, timestep: float, solver: dict[str, Any], **load: Any):
    """Validations of every grasp of every object, in order, and the wall time per test."""
    out, count = [], 0
    t = time.perf_counter()
    for _, mesh, body, grasps in sets:
        out += validate_grasps(
            hand, mesh, grasps, obj=body, timestep=timestep, solver=solver, **load
        )
        count += len(grasps)
    return out, (time.perf_counter() - t) / max(count, 1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--meshes", type=Path, default=DEFAULT_MESHES)
    parser.add_argument("--per-object", type=int, default=10)
    parser.add_argument("--only", default="")
    parser.add_argument("--settings", default="", help="names separated by ';' (default all)")
    parser.add_argument("--cache", type=Path, default=None, help="folder keeping the planned set")
    args = parser.parse_args()
    hand = sg.Hand.barrett()
    sets = grasp_set(args.meshes, args.per_object, args.only, args.cache)
    n = sum(len(s[3]) for s in sets)
    print(f"{n} grasps with ε ≥ 0.1 on {len(sets)} objects\n")
    print(
        "| setting | squeeze-only lost | held | changed at dt/2 | Δslip mm | Δrot ° "
        "| over 1 mm / 1° | ms |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    names = args.settings.split(";") if args.settings else list(SETTINGS)
    for name in names:
        dt, solver = SETTINGS[name]
        control, _ = run(hand, sets, dt, solver, **NO_LOAD)
        full, seconds = run(hand, sets, dt, solver)
        half, _ = run(hand, sets, dt / 2, solver)
        lost = sum(not v.held for v in control)
        held = np.mean([v.held for v in full])
        changed = sum(a.held != b.held for a, b in zip(full, half, strict=True))
        both = [(a, b) for a, b in zip(full, half, strict=True) if a.held and b.held]
        dslip = np.array([abs(a.slip - b.slip) for a, b in both] or [0.0])
        drot = np.array([abs(a.rotation - b.rotation) for a, b in both] or [0.0])
        over = f"{int((dslip > 1e-3).sum())} / {int((drot > np.radians(1.0)).sum())}"
        print(
            f"| {name} | {lost} ({lost / n:.0%}) | {held:.0%} | {changed} ({changed / n:.0%}) "
            f"| {1e3 * dslip.max():.1f} | {np.degrees(drot.max()):.1f} | {over} "
            f"| {1e3 * seconds:.0f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
