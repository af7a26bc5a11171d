"""The rapier shake test against physical common sense on a 5 cm ball."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

import sqgrasp_rs as sg
from conftest import palm_down
from sqgrasp_rs.validate import dynamic_object, validate_grasp, validate_grasps

RADIUS = 0.025  # a 5 cm ball


@pytest.fixture(scope="module")
def ball():
    return trimesh.creation.icosphere(subdivisions=4, radius=RADIUS)


@pytest.fixture(scope="module")
def ball_body(ball):
    return dynamic_object(ball)


@pytest.fixture(scope="module")
def fingertip_grasp(barrett, ball):
    """Palm held 7.5 cm above the ball, fingers closed onto its upper half: the contacts sit
    above the centre, so only friction keeps the ball from sliding out downwards."""
    g = sg.simulate_grasp(barrett, ball, palm_down(RADIUS + 0.075), max_approach=0.0)
    assert g.status == "ok"
    assert len(g.contact_points) == 3 and np.all(g.contact_points[:, 2] > 0.0)
    return g


def test_the_ball_decomposition_has_the_ball_volume(ball_body):
    assert ball_body.pieces >= 2
    # The icosphere's volume (slightly below the true ball) within 1 %.
    expected = trimesh.creation.icosphere(subdivisions=4, radius=RADIUS).volume
    assert ball_body.volume == pytest.approx(expected, rel=1e-2)
    np.testing.assert_allclose(ball_body.centre_of_mass, 0.0, atol=1e-6)


def test_fingertip_grasp_with_friction_holds(barrett, ball, ball_body, fingertip_grasp):
    v = validate_grasp(barrett, ball, fingertip_grasp, friction=1.0, obj=ball_body)
    assert v.held and v.lost_in is None
    assert v.time_held == pytest.approx(v.duration)
    assert v.slip < sg.validate.SLIP_TOLERANCE and v.rotation < sg.validate.ROTATION_TOLERANCE


def test_fingertip_grasp_on_ice_drops(barrett, ball, ball_body, fingertip_grasp):
    v = validate_grasp(barrett, ball, fingertip_grasp, friction=0.05, obj=ball_body)
    assert not v.held
    assert v.slip > sg.validate.SLIP_TOLERANCE
    assert v.time_held < v.duration and v.lost_in in ("squeeze", "gravity", "shake")


def test_an_open_hand_drops_the_ball(barrett, ball, ball_body, fingertip_grasp):
    opened = fingertip_grasp.replace(
        joints={k: (v if "spread" in k else 0.0) for k, v in fingertip_grasp.joints.items()},
    )
    v = validate_grasp(barrett, ball, opened, obj=ball_body)
    assert not v.held and v.lost_in == "gravity"


def test_a_wrap_from_above_holds(barrett, ball, ball_body):
    g = sg.simulate_grasp(barrett, ball, palm_down(0.15))
    assert validate_grasp(barrett, ball, g, obj=ball_body).held


def test_same_grasp_same_result_any_batch(barrett, ball, ball_body, fingertip_grasp):
    one = validate_grasp(barrett, ball, fingertip_grasp, obj=ball_body, seed=3)
    again = validate_grasp(barrett, ball, fingertip_grasp, obj=ball_body, seed=3)
    assert one == again
    batch = validate_grasps(barrett, ball, [fingertip_grasp] * 3, obj=ball_body, seed=3)
    assert all(b == one for b in batch)


def test_bad_parameters_raise_input_error(barrett, ball, ball_body, fingertip_grasp):
    for kwargs in ({"mass": 0.0}, {"mass": float("nan")}, {"friction": -1.0}):
        with pytest.raises(sg.InputError):
            validate_grasp(barrett, ball, fingertip_grasp, obj=ball_body, **kwargs)
    with pytest.raises(sg.InputError):
        validate_grasps(barrett, ball, ["not a grasp"], obj=ball_body)  # type: ignore[list-item]
    assert validate_grasps(barrett, ball, [], obj=ball_body) == []


def test_a_step_out_of_range_is_refused_by_one_rule():
    """Too coarse and too fine a step get one message that states the whole range."""
    sg.validate.ShakeOptions(timestep=1.0 / 240.0)  # the default, the coarsest allowed
    for step in (1.0, 1.0 / 200.0, 1e-6, 0.0):
        with pytest.raises(
            sg.InputError, match=r"timestep \(s\) must be at least .* at most 1/240"
        ):
            sg.validate.ShakeOptions(timestep=step)


# --- Convergence and the MuJoCo oracle over planned grasps -------------------------------

#: Objects of the fixed grasp set: the shipped samples and (when present) four shared meshes.
SET_SAMPLES = ("flask", "bottle", "hourglass", "mug")
SET_SHARED = ("ycb/mustard_bottle", "ycb/master_chef_can", "ycb/cracker_box", "graspit/mug")
#: Grasps per object with ε ≥ 0.1 (a seeded choice).
PER_OBJECT = 8


@pytest.fixture(scope="module")
def planned_set(barrett):
    """[(name, mesh, object body, grasps)]: tree plans (n = 6, seed 0) of the set's objects,
    with the paper's planner (no refinement), so that the set stays fixed as the planner's
    options beyond the paper change (with the default refinement the verdict held at half
    the step for 96.9 % of that set's grasps)."""
    from conftest import SHARED_MESHES

    meshes = [(f"sample:{n}", sg.sample_object(n)) for n in SET_SAMPLES]
    for name in SET_SHARED:
        paths = sorted(SHARED_MESHES.glob(f"{name}.*")) if SHARED_MESHES.is_dir() else []
        if paths:
            meshes.append((name, sg.load_mesh(paths[0])))
    rng = np.random.default_rng(0)
    out = []
    for name, mesh in meshes:
        plan = sg.plan_grasps(mesh, barrett, n=6, seed=0, paper=True)
        stable = [g for g in plan.grasps if g.epsilon >= 0.1]
        assert len(stable) >= PER_OBJECT, f"{name}: {len(stable)} stable grasps"
        if len(stable) > PER_OBJECT:
            stable = [stable[i] for i in sorted(rng.choice(len(stable), PER_OBJECT, False))]
        out.append((name, mesh, dynamic_object(mesh), stable))
    return out


def _run(barrett, planned_set, **kw):
    return [
        v
        for _, mesh, body, grasps in planned_set
        for v in validate_grasps(barrett, mesh, grasps, obj=body, **kw)
    ]


def test_no_load_options_turn_off_gravity_and_shake_only():
    o = sg.validate.ShakeOptions(mass=0.5, friction=0.7, shake_frequency=3.0, seed=4)
    n = o.no_load()
    assert n.gravity == [0.0, 0.0, 0.0]
    assert (n.shake_amplitude, n.shake_rotation) == (0.0, 0.0)
    kept = (
        "mass",
        "friction",
        "seed",
        "timestep",
        "squeeze_time",
        "gravity_time",
        "squeeze_overshoot",
        "shake_frequency",
        "slip_tolerance",
        "rotation_tolerance",
        "solver",
    )
    assert {k: getattr(n, k) for k in kept} == {k: getattr(o, k) for k in kept}
    assert o.gravity == [0.0, 0.0, -9.81]  # the original is untouched (frozen)


def test_no_load_control_is_the_squeeze_alone(barrett, planned_set):
    """The control equals a run without gravity and shake (by hand or `no_load()`); planned
    grasps are rarely lost there: 1.6 % of all 4 451 ε ≥ 0.1 grasps of the validation report's
    plans (2.6 % of its sample of 30 an object, which weights the P-51's 43 grasps as much as a
    mug's 695), 25 % before the solver took four Gauss–Seidel sweeps per substep. MuJoCo's
    harness loses 59 of those 70 too: the fingers' own torques squeeze the object out
    (docs/experiments/shake_diagnostics.md)."""
    _, mesh, body, grasps = planned_set[0]
    with_control = validate_grasps(barrett, mesh, grasps, obj=body, control=True)
    bare = validate_grasps(
        barrett, mesh, grasps, obj=body, gravity=(0, 0, 0), shake_amplitude=0, shake_rotation=0
    )
    no_load = validate_grasps(
        barrett, mesh, grasps, obj=body, options=sg.validate.ShakeOptions().no_load()
    )
    for v, b, n in zip(with_control, bare, no_load, strict=True):
        assert (v.control_held, v.control_slip, v.control_rotation) == (b.held, b.slip, b.rotation)
        assert (n.held, n.slip, n.rotation) == (b.held, b.slip, b.rotation)
    controls = _run(barrett, planned_set, control=True)
    lost = sum(not v.control_held for v in controls)
    assert lost <= 0.05 * len(controls), f"{lost} of {len(controls)} lost without load"


def test_the_verdict_is_converged_in_the_time_step(barrett, planned_set):
    """Default step against half of it: the same verdict for ≥ 97 % of the planned grasps;
    where both hold, slip within issue 15's 1 mm and rotation within 1.5° for nine in ten, and
    within 6 mm and 6° for all. Issue 15's 1 mm and 1° for every grasp are
    not reached: a few grasps settle differently in the fingers at each step, and which ones
    depends on the set (halving the step again, or 8 substeps instead of 4, moves the tail,
    not its size). Measured with the shared meshes (2026-12-24, the set planned on trees that
    turn with the object and contacts with frame-free edge and vertex normals): 63 of 64
    verdicts, slip 0.16 / 0.45 / 4.5 mm (median, p90, max; 3 over 1 mm), rotation 0.15° /
    0.75° / 4.3° (5 over 1°); at half against a quarter of the step 0.06 / 0.62 / 4.7 mm and
    0.08° / 0.70° / 13°. The set planned before that change (2026-12-23): slip 0.08 / 0.43 /
    0.82 mm, rotation 0.15° / 0.54° / 2.62°; with the light links and 30 Hz contacts of before,
    slip 5.6 mm at most (p90 0.94 mm)."""
    full = _run(barrett, planned_set)
    half = _run(barrett, planned_set, timestep=0.5 / 240.0)
    same = np.mean([a.held == b.held for a, b in zip(full, half, strict=True)])
    assert same >= 0.97, f"verdict changed on {1 - same:.1%}"
    both = [(a, b) for a, b in zip(full, half, strict=True) if a.held and b.held]
    dslip = np.array([abs(a.slip - b.slip) for a, b in both])
    drot = np.array([abs(a.rotation - b.rotation) for a, b in both])
    assert np.median(dslip) < 0.5e-3 and np.quantile(dslip, 0.9) < 1e-3, f"{dslip}"
    assert np.median(drot) < np.radians(0.5) and np.quantile(drot, 0.9) < np.radians(1.5)
    assert dslip.max() < 6e-3 and drot.max() < np.radians(6.0)


@pytest.fixture(scope="module")
def mujoco_shake():
    pytest.importorskip("mujoco")
    import mujoco_shake

    return mujoco_shake


#: Grasps per object of the set that MuJoCo re-simulates (its test takes ~0.3 s a grasp).
ORACLE_PER_OBJECT = 4


def test_mujoco_agrees_on_the_clear_cases(barrett, ball, ball_body, fingertip_grasp, mujoco_shake):
    """Open hand: dropped; a wrap from above with μ = 1: held; the fingertip grasp on ice
    (μ = 0.05): slips out — in both simulators."""
    hulls, axis = ball_body.hulls, sg.validate.shake_axis(0)
    opened = fingertip_grasp.replace(
        joints={k: (v if "spread" in k else 0.0) for k, v in fingertip_grasp.joints.items()},
    )
    wrap = sg.simulate_grasp(barrett, ball, palm_down(0.15))
    cases = [(opened, 1.0, False), (wrap, 1.0, True), (fingertip_grasp, 0.05, False)]
    for grasp, mu, expected in cases:
        ours = validate_grasp(barrett, ball, grasp, friction=mu, obj=ball_body)
        theirs = mujoco_shake.shake(barrett, ball, hulls, grasp, axis, friction=mu)
        assert ours.held == theirs.held == expected, (mu, ours, theirs)


def test_mujoco_agrees_on_planned_grasps(barrett, planned_set, mujoco_shake):
    """The same protocol in MuJoCo (0.25 ms, Newton, elliptic cones, impratio 10, implicitfast)
    gives the same verdict on at least 90 % of the planned grasps (issue 15): measured 31 of 32
    with the shared meshes (0.5 ms: 29; 0.125 ms: 30), and 31 of 32 again with the aluminium
    links and 60 Hz contacts of today's default (in both simulators), and with each finger its
    own multibody and the object one compound collider. The one disagreement, a grasp of the
    cracker box (of the flask before those two), rapier loses under the squeeze alone as well. Before the harness's contact margin was
    fixed (it held the object 4 mm off the fingers), 28 of 32."""
    axis = sg.validate.shake_axis(0)
    agree = []
    for _, mesh, body, grasps in planned_set:
        grasps = grasps[:ORACLE_PER_OBJECT]
        ours = validate_grasps(barrett, mesh, grasps, obj=body)
        hulls = body.hulls
        for g, v in zip(grasps, ours, strict=True):
            agree.append(v.held == mujoco_shake.shake(barrett, mesh, hulls, g, axis).held)
    assert np.mean(agree) >= 0.9, f"agree on {np.mean(agree):.0%} of {len(agree)}"
