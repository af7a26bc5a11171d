"""Dynamic validation: a rapier shake test for planned grasps (computed in Rust).

A static ε says the contacts could resist wrenches; the shake test checks that the fingers
keep hold of an object with mass while the hand moves. The palm is the fixed root of the
hand's multibody at the grasp pose; the finger links are dynamic on its revolute joints, driven
by force-limited position motors that squeeze ``SQUEEZE_OVERSHOOT`` radians past the grasp's
joint angles (the torque limit is each DOF's fingertip ``force`` from the hand spec, 20 N for
the Barrett, times the finger's reach; joints that hold a preshape, like the Barrett's
non-backdrivable spread, are rigid); the object is dynamic, with a convex decomposition of the
mesh (V-HACD, pieces hulled from the original triangles), its mass spread uniformly over the
mesh volume. The simulation runs in the palm's frame, the hand's motion entering as the
inertial forces of that frame (see the Rust docs of ``validate``).

Phases (time step 1/240 s):

1. squeeze, 0.25 s, no gravity;
2. gravity on (``gravity``, object frame, default −9.81 m/s² along z), 0.5 s, palm still;
3. shake: the palm strokes 4 cm out and back (±2 cm about the middle) along the object-frame
   x, y and z axes in turn, one 2 Hz cycle each starting and ending at rest, then turns 0.5 rad
   out and back (±0.25 rad) about a random axis through the palm origin (the axis drawn from
   ``seed``), one cycle. 2.75 s in all.

The object is **held** when its centre of mass stays within ``slip_tolerance`` (2 cm) of
where it started in the palm frame and its rotation relative to the palm within
``rotation_tolerance`` (0.35 rad, 20°) for the whole test. Obstacles are not part of the test
(the hand is lifting the object away from them).

Every option has a range, checked in the core where the options are built (``InputError``):
a mass of 0.1 g to 1 t, gravity up to 1000 m/s², a step from 1/240 s down to 10 µs, each phase
up to 60 s, at most a million steps a test (the default test takes 660); beyond them rapier's
arithmetic overflows or a test runs for hours. Ctrl-C stops a test within a few milliseconds.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import trimesh

from . import _core
from ._arrays import as_flag, as_list, as_options, as_vector
from .errors import InputError
from .grasp import Grasp, make_scene
from .hand import Hand, as_hand

__all__ = [
    "PRISMATIC_LEVER",
    "ROTATION_TOLERANCE",
    "SLIP_TOLERANCE",
    "ShakeOptions",
    "Validation",
    "dynamic_object",
    "shake_axis",
    "validate_grasp",
    "validate_grasps",
]

#: The shake test's protocol and solver, with the core's defaults (see the module doc).
ShakeOptions = _core.ShakeOptions
#: Held means the object's centre of mass moved less than this in the palm frame (m) ...
SLIP_TOLERANCE: float = ShakeOptions().slip_tolerance
#: ... and it turned less than this relative to the palm (rad).
ROTATION_TOLERANCE: float = ShakeOptions().rotation_tolerance
#: The closing motors aim this far past the grasp's joint angles (rad).
SQUEEZE_OVERSHOOT: float = ShakeOptions().squeeze_overshoot
#: A prismatic (gripper) joint's motor aims ``SQUEEZE_OVERSHOOT * PRISMATIC_LEVER`` metres past
#: its grasp value: the overshoot angle taken on a 5 cm lever (the core's constant).
PRISMATIC_LEVER: float = _core.PRISMATIC_LEVER


#: Result of a shake test: held, slip (m), rotation (rad), time_held (s), lost_in ("squeeze",
#: "gravity", "shake" or None), duration (s), and with ``control=True`` the no-load control
#: (the same grasp squeezed as long without gravity or shake): control_held, control_slip (m),
#: control_rotation (rad) — a grasp lost there is lost to the simulation, not to the load.
Validation = _core.Validation


def dynamic_object(mesh: trimesh.Trimesh, scene: _core.Scene | None = None) -> _core.DynamicObject:
    """The shake-test body of ``mesh`` (convex decomposition + mass properties); build it once
    per object and pass it to :func:`validate_grasps` as ``obj``."""
    return _core.DynamicObject(make_scene(mesh) if scene is None else scene)


def validate_grasps(
    hand: Hand,
    mesh: trimesh.Trimesh,
    grasps: Sequence[Grasp],
    mass: float | None = None,
    friction: float | None = None,
    seed: int | None = None,
    *,
    obj: _core.DynamicObject | None = None,
    options: ShakeOptions | None = None,
    control: bool = False,
    **fields: Any,
) -> list[Validation]:
    """Shake tests of many grasps, run in parallel in the core (one rapier world each).

    The protocol is :class:`ShakeOptions` (``options``, with ``mass``, ``friction`` (default:
    the hand's), ``seed`` and any other field given as a keyword laid over it: ``timestep``,
    ``gravity``, ``squeeze_time``, ``gravity_time``, ``squeeze_overshoot``,
    ``shake_amplitude``, ``shake_frequency``, ``shake_rotation``, ``slip_tolerance``,
    ``rotation_tolerance``, and ``solver``, a dict overriding rapier settings by name —
    ``iterations``, ``pgs_iterations``, ``stabilization_iterations``, ``contact_frequency``,
    ``contact_damping_ratio``, ``warmstart``, ``prediction_distance``,
    ``contact_recycle_distance``, ``contact_clustering``, ``friction_in_bias_pass``,
    ``motor_damping_time``, ``link_density``, ``motor_saturation``).
    ``control=True`` also runs the no-load control of every grasp (twice the time; see
    :class:`Validation`). ``obj`` (from :func:`dynamic_object`) saves rebuilding the body."""
    hand = as_hand(hand, default=False)
    grasps = as_list(grasps, "grasps")
    if not all(isinstance(g, Grasp) for g in grasps):
        raise InputError("validate_grasps needs sg.Grasp objects (from simulate_grasp or a plan)")
    given = {"mass": mass, "friction": friction, "seed": seed, **fields}
    given = {k: v for k, v in given.items() if v is not None}
    if "gravity" in given:
        given["gravity"] = tuple(as_vector(given["gravity"], 3, "gravity"))
    try:
        opts = as_options(options, ShakeOptions).replace(**given)
    except TypeError as exc:
        raise InputError(f"validate_grasps: {exc}") from None
    if not grasps:
        return []
    obj = dynamic_object(mesh) if obj is None else obj
    poses = np.ascontiguousarray(np.stack([g.pose for g in grasps]), dtype=np.float64)
    try:
        joints = np.ascontiguousarray(
            [[g.joints[name] for name in hand.joint_names] for g in grasps], dtype=np.float64
        )
    except KeyError as exc:
        raise InputError(f"a grasp has no value for joint {exc} of {hand.name!r}") from None
    return _core.validate_grasps(
        hand._model, obj, poses, joints, opts, control=as_flag(control, "control")
    )


def shake_axis(seed: int | None = None) -> np.ndarray:
    """The axis (object frame, unit) of the rotational shake the test draws from ``seed``
    (default: the test's own, ``ShakeOptions().seed``)."""
    return np.asarray(_core.shake_axis(ShakeOptions().seed if seed is None else seed))


def validate_grasp(
    hand: Hand,
    mesh: trimesh.Trimesh,
    grasp: Grasp,
    mass: float | None = None,
    friction: float | None = None,
    seed: int | None = None,
    **options: Any,
) -> Validation:
    """Shake test of one grasp (see the module doc): is the object, of ``mass`` kg, held?
    ``friction`` defaults to the hand's."""
    (result,) = validate_grasps(hand, mesh, [grasp], mass, friction, seed, **options)
    return result
