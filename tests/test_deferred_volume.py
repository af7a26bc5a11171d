"""Planned and simulated grasps compute their GWS volume when it is first read: the value is
scipy's Qhull volume of the same wrenches, it is the same however it is reached (the grasp,
its quality, the batch function, a saved plan), and ε does not depend on whether it is asked."""

from __future__ import annotations

import os
import signal
import time

import numpy as np
import pytest
from scipy.spatial import ConvexHull, QhullError

import sqgrasp_rs as sg


def _plan(mesh, hand, **kwargs):
    return sg.plan_grasps(mesh, hand, n=2, spacing=0.04, refine=2, **kwargs)


def test_a_planned_grasps_volume_is_qhulls(barrett, bottle):
    plan = _plan(bottle, barrett)
    scene = sg.grasp.make_scene(bottle)
    checked = 0
    for g in plan.grasps[:: max(1, len(plan.grasps) // 40)]:
        w = sg.grasp_wrenches(
            g.contact_points,
            g.contact_normals,
            np.asarray(scene.centre),
            scene.max_radius,
            friction=barrett.friction,
            torsion=barrett.torsion,
        )
        try:
            expected = ConvexHull(w).volume
        except QhullError:
            if len(w) < 7 or np.linalg.matrix_rank(w - w.mean(axis=0)) < 6:
                # too few or rank-deficient wrenches: a degenerate GWS
                assert g.volume == 0.0 and g.quality.status == "degenerate"
            # else Qhull's own precision failure on a nearly flat set ("QH6271 ... wide
            # merge"): the oracle has nothing to say about that grasp
            continue
        assert g.volume == pytest.approx(expected, rel=1e-9)
        checked += 1
    assert checked >= 20


def test_every_way_of_reading_it_agrees(barrett, bottle):
    first, second = _plan(bottle, barrett), _plan(bottle, barrett)
    # One plan's volumes read one by one (quality first, then the grasp), the other's in a
    # parallel batch: the same values to the bit, and kept by each grasp once computed.
    one_by_one = np.array([g.quality.volume for g in first.grasps])
    assert [g.volume for g in first.grasps] == list(one_by_one)
    batch = sg.grasp_volumes(second.grasps)
    np.testing.assert_array_equal(batch, one_by_one)
    np.testing.assert_array_equal([g.volume for g in second.grasps], batch)
    assert (batch > 0).sum() > len(batch) // 2
    # A quality whose volume is still deferred compares by its value.
    fresh = _plan(bottle, barrett).grasps[0].quality
    q = first.grasps[0].quality
    assert fresh == q == sg.GraspQuality(q.epsilon, q.volume, q.status, wrenches=q.wrenches)
    assert fresh != sg.GraspQuality(q.epsilon, 2 * q.volume, q.status, wrenches=q.wrenches)
    # simulate_grasp defers it the same way.
    g = first.grasps[0]
    again = sg.simulate_grasp(barrett, bottle, g.start_pose, dofs=g.preshape)
    assert (again.epsilon, again.volume) == (g.epsilon, g.volume)


def test_epsilon_does_not_depend_on_the_volume(barrett, bottle):
    with_volume = _plan(bottle, barrett)
    opts = sg.PlanOptions(n=2, spacing=0.04, refine=2)
    without = sg.plan_grasps(
        bottle, barrett, options=opts.replace(simulate=opts.simulate.replace(volume=False))
    )
    assert [g.epsilon for g in without.grasps] == [g.epsilon for g in with_volume.grasps]
    assert all(g.volume == 0.0 and g.quality.volume is None for g in without.grasps)
    np.testing.assert_array_equal(sg.grasp_volumes(without.grasps), 0.0)


@pytest.mark.parametrize("suffix", [".json", ".npz"])
def test_a_saved_plan_records_the_volumes(barrett, bottle, tmp_path, suffix):
    plan = _plan(bottle, barrett)
    expected = [g.volume for g in _plan(bottle, barrett).grasps]
    back = sg.load_plan(plan.save(tmp_path / f"plan{suffix}"))
    assert [g.volume for g in back.grasps] == expected
    assert [g.quality.volume for g in back.grasps] == expected


def test_grasp_volumes_wants_grasps(barrett, bottle):
    assert sg.grasp_volumes([]).shape == (0,)
    with pytest.raises(sg.InputError, match="Grasp"):
        sg.grasp_volumes([1.0])


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")
def test_a_process_forked_after_a_plan_can_save_it(barrett, bottle, tmp_path):
    """The core's thread pool does not survive a fork; the deferred volumes of a save are
    computed on threads of their own, so the child does not wait for threads it lacks."""
    plan = _plan(bottle, barrett)  # the pool is running in this process now
    expected = [g.volume for g in _plan(bottle, barrett).grasps]
    path = tmp_path / "forked.npz"
    pid = os.fork()
    if pid == 0:
        code = 1
        try:
            plan.save(path)
            code = 0
        finally:
            os._exit(code)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        time.sleep(0.05)
    else:
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        pytest.fail("the forked child did not finish saving the plan")
    assert os.waitstatus_to_exitcode(status) == 0
    assert [g.volume for g in sg.load_plan(path).grasps] == expected
