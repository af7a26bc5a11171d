"""The planner beyond the paper: the paper preset, refinement, preshape lists, thumbs and the
core's distinct grasps."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

import sqgrasp_rs as sg


@pytest.fixture(scope="module")
def plans(barrett, bottle):
    """The paper's plan and the default one (the paper's plus refinement) on the bottle."""
    return (
        sg.plan_grasps(bottle, barrett, n=2, paper=True),
        sg.plan_grasps(bottle, barrett, n=2),
    )


def test_the_paper_preset_is_the_papers_heuristic():
    paper = sg.PlanOptions.paper()
    assert (paper.preshapes, paper.thumbs, paper.refine, paper.screen) == (False, 3, 0, False)
    default = sg.PlanOptions()
    assert default.refine == 10 and default.thumbs == 3
    assert paper.replace(refine=10) == default
    with pytest.raises(sg.InputError, match="not both"):
        sg.plan_grasps(sg.sample_object("bottle"), paper=True, options=default)
    with pytest.raises(sg.InputError):
        sg.plan_grasps(sg.sample_object("bottle"), paper="yes")
    for bad in (dict(thumbs=4), dict(refine=-1), dict(refine_translation=0.0)):
        with pytest.raises(sg.InputError):
            sg.PlanOptions(**bad)


def test_refinement_adds_only_better_grasps_to_the_papers(plans):
    paper, default = plans
    assert paper.stats.refined is None
    st = default.stats
    assert st.candidates == paper.stats.candidates
    assert "refine" in st.stage_seconds
    # Every grasp of the paper's plan is in the default plan, unchanged; the rest are the
    # refined ones (a refined grasp may start where its seed did, from another spread).
    key = lambda g: (g.start_pose.tobytes(), g.dofs.tobytes(), g.epsilon)  # noqa: E731
    mine = {key(g) for g in paper.grasps}
    assert mine <= {key(g) for g in default.grasps}
    refined = [g for g in default.grasps if key(g) not in mine]
    assert len(refined) == len(default.grasps) - len(paper.grasps) == st.refined >= 1
    # ... and exactly those carry the flag, with their seed's node and level.
    assert [g for g in default.grasps if g.refined] == refined
    assert not any(g.refined for g in paper.grasps)
    seeds = {(g.node, g.level) for g in paper.grasps}
    assert all((g.node, g.level) in seeds for g in refined)
    # Each beats its seed, so each beats the worst of the 10 seeds.
    assert min(g.epsilon for g in refined) > min(g.epsilon for g in paper.distinct(10))
    assert default.grasps[0].epsilon >= paper.grasps[0].epsilon
    top = lambda p: np.mean([g.epsilon for g in p.distinct(10)])  # noqa: E731
    assert top(default) > top(paper)


def test_a_refined_grasp_resimulates_from_its_start_pose_bit_for_bit(plans, barrett, bottle):
    """What a user holds (the 4×4 start pose and the preshape) repeats a refined grasp
    exactly, as it does a first-pass one."""
    _, default = plans
    refined = [g for g in default.grasps if g.refined]
    assert refined
    for g in refined:
        again = sg.simulate_grasp(barrett, bottle, g.start_pose, dofs=g.preshape)
        assert again.epsilon == g.epsilon
        np.testing.assert_array_equal(again.pose, g.pose)
        np.testing.assert_array_equal(again.dofs, g.dofs)


def test_hundreds_of_refinement_rounds_keep_the_poses_rigid(barrett):
    """Each round turns the seeds' start poses; the quaternion read back from a 4×4 pose is
    unit only to rounding, and unrenormalised the drift failed the rigidity check after
    about 300 rounds ("internal: a refined pose is not rigid")."""
    box = trimesh.creation.box(extents=(0.05, 0.06, 0.075))
    plan = sg.plan_grasps(box, barrett, n=1, refine=1, options=sg.PlanOptions(refine_rounds=300))
    for g in plan.grasps:
        r = g.start_pose[:3, :3]
        np.testing.assert_allclose(r.T @ r, np.eye(3), rtol=0, atol=1e-12)


def test_preshapes_close_every_candidate_from_each_of_the_hands_spreads(barrett, bottle):
    spreads = barrett.dofs[0].preshapes
    assert len(spreads) == 4 and spreads[1] == pytest.approx(np.pi / 3)
    one = sg.plan_grasps(bottle, barrett, n=1, paper=True)
    every = sg.plan_grasps(
        bottle, barrett, options=sg.PlanOptions.paper().replace(n=1, preshapes=True)
    )
    assert every.stats.candidates == 4 * one.stats.candidates
    got = {round(float(g.dofs[0]), 9) for g in every.grasps}
    assert got <= {round(s, 9) for s in spreads} and len(got) >= 3
    # A spread given explicitly wins over the list.
    fixed = sg.plan_grasps(
        bottle, barrett, options=sg.PlanOptions.paper().replace(n=1, preshapes=True, spread=0.5)
    )
    assert fixed.stats.candidates == one.stats.candidates
    assert all(g.dofs[0] == pytest.approx(0.5) for g in fixed.grasps)
    six = sg.plan_grasps(bottle, barrett, options=sg.PlanOptions.paper().replace(n=1, thumbs=6))
    assert six.stats.candidates == 2 * one.stats.candidates


def test_a_preshape_list_is_checked_against_the_limits(tmp_path):
    from sqgrasp_rs.hand import BARRETT_SPEC, BARRETT_URDF

    spec = Path(BARRETT_SPEC).read_text()
    spec = spec.replace('urdf = "barrett_bh8_280.urdf"', f'urdf = "{BARRETT_URDF}"')
    for bad, match in (("[0.0, 4.0]", "outside its range"), ('["wide"]', "list of numbers")):
        text = spec.replace(
            "preshapes = [0.0, 1.0471975511965976, 1.5707963267948966, 3.141592653589793]",
            f"preshapes = {bad}",
        )
        assert text != spec
        (tmp_path / "bad.toml").write_text(text)
        with pytest.raises(sg.HandError, match=match):
            sg.Hand.from_urdf(BARRETT_URDF, spec=tmp_path / "bad.toml")


def _distinct_reference(poses, approach, k, position, angle):
    """The rule written out plainly, for the core's implementation to be checked against."""
    a = np.asarray(approach, float) / np.linalg.norm(approach)
    chosen: list[int] = []
    for i, p in enumerate(poses):
        if len(chosen) >= k:
            break
        alike = any(
            np.linalg.norm(p[:3, 3] - poses[c][:3, 3]) <= position
            and np.arccos(np.clip((p[:3, :3] @ a) @ (poses[c][:3, :3] @ a), -1, 1)) <= angle
            for c in chosen
        )
        if not alike:
            chosen.append(i)
    return chosen


def test_core_distinct_agrees_with_the_rule_written_out():
    from scipy.spatial.transform import Rotation

    from sqgrasp_rs import _core

    rng = np.random.default_rng(3)
    for trial in range(20):
        n = int(rng.integers(1, 60))
        poses = np.tile(np.eye(4), (n, 1, 1))
        poses[:, :3, :3] = Rotation.random(n, random_state=trial).as_matrix()
        poses[:, :3, 3] = rng.uniform(-0.04, 0.04, (n, 3))
        approach = rng.normal(size=3)
        k = int(rng.integers(0, 12))
        got = _core.distinct(poses, tuple(approach), k, 0.02, np.radians(40))
        assert got == _distinct_reference(poses, approach, k, 0.02, np.radians(40))
    with pytest.raises(sg.InputError):
        _core.distinct(poses, (0.0, 0.0, 0.0), 3)
    with pytest.raises(sg.InputError):
        _core.distinct(poses, (0.0, 0.0, 1.0), -1)
