"""glTF and MuJoCo exports: the .glb read back by trimesh, the MJCF loaded and stepped by
MuJoCo (an independent simulator)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

import sqgrasp_rs as sg
from sqgrasp_rs.cli import main
from sqgrasp_rs.export import grasp_to_mjcf
from sqgrasp_rs.validate import ROTATION_TOLERANCE, SLIP_TOLERANCE


@pytest.fixture(scope="module")
def bottle() -> trimesh.Trimesh:
    return sg.sample_object("bottle")


@pytest.fixture(scope="module")
def hand() -> sg.Hand:
    return sg.Hand.barrett()


@pytest.fixture(scope="module")
def plan(bottle, hand) -> sg.GraspPlan:
    plan = sg.plan_grasps(bottle, hand, n=2, spacing=0.05, seed=0)
    assert len(plan.grasps) >= 4
    return plan


def test_glb_holds_the_object_and_one_node_per_link_of_each_hand(tmp_path, plan, bottle, hand):
    k = 3
    path = plan.export_gltf(tmp_path / "grasps.glb", bottle, k=k)
    assert [p.name for p in tmp_path.iterdir()] == ["grasps.glb"]  # no temporary file left
    scene = trimesh.load(path)
    assert isinstance(scene, trimesh.Scene)
    nodes = set(scene.graph.nodes) - {scene.graph.base_frame}
    expected = {"object"} | {f"grasp_{r}" for r in range(1, k + 1)}
    expected |= {f"grasp_{r}/{link}" for r in range(1, k + 1) for link in hand.link_names}
    assert nodes == expected
    transform, name = scene.graph.get("object")
    assert np.array_equal(transform, np.eye(4))
    obj = scene.geometry[name]
    assert np.allclose(obj.vertices, bottle.vertices, atol=1e-6)  # float32 buffers
    assert np.array_equal(obj.faces, bottle.faces)
    for r, g in enumerate(plan.grasps[:k], 1):
        poses = hand.link_poses_from_joints(g.pose, g.joints)
        # The palm frame is the grasp pose itself.
        assert np.abs(scene.graph.get(f"grasp_{r}/{hand.palm_link}")[0] - g.pose).max() < 1e-9
        drawn = []
        for link in hand.link_names:
            transform, geom = scene.graph.get(f"grasp_{r}/{link}")
            assert np.abs(transform - poses[link]).max() < 1e-9
            if geom is not None:
                drawn.append(scene.geometry[geom].copy().apply_transform(transform))
        # Geometry and node poses together put every collision piece where the hand has it.
        expect = trimesh.util.concatenate(hand.link_meshes(g.pose, g.joints))
        got = trimesh.util.concatenate(drawn)
        assert np.allclose(got.vertices, expect.vertices, atol=1e-6)


def test_glb_checks_its_input(tmp_path, plan, bottle):
    with pytest.raises(sg.InputError, match="glb"):
        plan.export_gltf(tmp_path / "grasps.gltf", bottle)
    with pytest.raises(sg.InputError, match="k must be"):
        plan.export_gltf(tmp_path / "grasps.glb", bottle, k=0)
    with pytest.raises(sg.PlanError):
        sg.GraspPlan([], hand_name=plan.hand_name).export_gltf(tmp_path / "grasps.glb", bottle)
    with pytest.raises(sg.InputError, match="does not exist"):
        plan.export_gltf(tmp_path / "missing" / "grasps.glb", bottle)
    # a hand without the grasps' joints is a HandError wherever the plan is drawn (the
    # viewer's too): the picture said "'f1_distal' is not a joint of Franka Hand"
    franka = sg.Hand.shipped("franka_hand")
    for use in (
        lambda: plan.export_gltf(tmp_path / "g.glb", bottle, hand=franka),
        lambda: plan.render(tmp_path / "g.png", bottle, hand=franka),
    ):
        with pytest.raises(sg.HandError, match="planned with another hand"):
            use()
    # the joints decide, not the name: the Barrett by another name draws a Barrett plan
    renamed = sg.GraspPlan(plan.grasps, hand_name="another name for the Barrett")
    assert renamed.export_gltf(tmp_path / "g.glb", bottle, k=1).is_file()
    # Writing over an existing file replaces it whole.
    (tmp_path / "old.glb").write_bytes(b"old")
    plan.export_gltf(tmp_path / "old.glb", bottle, k=1)
    assert isinstance(trimesh.load(tmp_path / "old.glb"), trimesh.Scene)


def _rotation_angle(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.arccos(np.clip((np.trace(a.T @ b) - 1) / 2, -1.0, 1.0)))


def _load(path):
    mujoco = pytest.importorskip("mujoco")
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return mujoco, model, data


def test_mjcf_starts_at_the_grasp(tmp_path, plan, bottle, hand):
    g = plan.grasps[0]
    _, model, data = _load(g.to_mjcf(hand, bottle, tmp_path / "grasp.xml"))
    hinges = [j.name for j in hand.joint_specs if j.kind != "fixed"]
    assert model.njnt == len(hinges) + 1  # and the object's free joint
    for name in hinges:
        assert abs(data.joint(name).qpos[0] - g.joints[name]) < 1e-12
    for link, pose in hand.link_poses_from_joints(g.pose, g.joints).items():
        assert np.abs(data.body(link).xpos - pose[:3, 3]).max() < 1e-9
        assert np.abs(data.body(link).xmat.reshape(3, 3) - pose[:3, :3]).max() < 1e-9
    assert np.abs(data.body("object").xpos).max() < 1e-12  # the object frame is the world
    assert abs(model.body("object").mass[0] - 0.2) < 1e-12


def _step(path, seconds: float):
    mujoco, model, data = _load(path)
    start, turn = data.body("object").xpos.copy(), data.body("object").xmat.reshape(3, 3).copy()
    while data.time < seconds:
        mujoco.mj_step(model, data)
    obj = model.body("object").id
    touching = sum(
        obj in (model.geom_bodyid[c.geom1], model.geom_bodyid[c.geom2])
        for c in data.contact[: data.ncon]
    )
    slip = float(np.linalg.norm(data.body("object").xpos - start))
    return slip, _rotation_angle(turn, data.body("object").xmat.reshape(3, 3)), touching


def test_mjcf_holds_a_grasp_that_passes_the_shake_test(tmp_path, plan, bottle, hand):
    best = plan.grasps[:6]
    held = [g for g, v in zip(best, sg.validate_grasps(hand, bottle, best), strict=True) if v.held]
    assert held, "no shake-tested grasp among the best six"
    g = held[0]
    slip, rotation, touching = _step(g.to_mjcf(hand, bottle, tmp_path / "held.xml"), 0.5)
    assert slip < SLIP_TOLERANCE and rotation < ROTATION_TOLERANCE and touching >= 3
    # Control: with slippery fingers the same scene drops the object (gravity acts).
    path = grasp_to_mjcf(g, hand, bottle, tmp_path / "slippery.xml", friction=0.05)
    slip, _, _ = _step(path, 0.5)
    assert slip > 0.1


def test_mjcf_checks_its_input(tmp_path, plan, bottle, hand):
    g = plan.grasps[0]
    with pytest.raises(sg.InputError, match="mass"):
        g.to_mjcf(hand, bottle, tmp_path / "a.xml", mass=0.0)
    # NaN, negative or infinite friction and NaN gravity were written into the scene
    bad = {
        "friction NaN": (
            dict(friction=float("nan")),
            "friction must be a coefficient from 0 to 1000",
        ),
        "friction -1": (dict(friction=-1.0), "friction must be a coefficient from 0 to 1000"),
        "friction text": (dict(friction="x"), "friction must be a real number"),
        "gravity NaN": (dict(gravity=[0, 0, float("nan")]), "gravity's magnitude"),
        "gravity of 2": (dict(gravity=[0, 0]), "gravity must be 3 real numbers"),
        "gravity text": (dict(gravity="x"), "gravity must be 3 real numbers"),
    }
    for name, (given, message) in bad.items():
        with pytest.raises(sg.InputError, match=message):
            sg.export.mjcf_string(g, hand, bottle, **given)
            pytest.fail(name)
    with pytest.raises(sg.InputError, match="friction"):
        sg.export.grasp_to_mjcf(g, hand, bottle, tmp_path / "a.xml", friction=float("inf"))
    with pytest.raises(sg.MeshError):
        g.to_mjcf(hand, trimesh.Trimesh(), tmp_path / "a.xml")
    other = g.replace(joints={"elbow": 0.0})
    with pytest.raises(sg.HandError, match="another hand"):
        other.to_mjcf(hand, bottle, tmp_path / "a.xml")
    assert not list(tmp_path.iterdir())


def test_an_export_that_cannot_be_written_fails_before_its_scene_is_built(
    tmp_path, plan, bottle, hand, monkeypatch
):
    """A folder that does not exist was found only after the scene was built (0.4 s)."""

    def built(*args, **kwargs):
        raise AssertionError("the scene was built for a file that cannot be written")

    monkeypatch.setattr(sg.export, "mjcf_string", built)
    monkeypatch.setattr(sg.export, "gltf_scene", built)
    with pytest.raises(sg.InputError, match="does not exist"):
        plan.grasps[0].to_mjcf(hand, bottle, tmp_path / "missing" / "a.xml")
    with pytest.raises(sg.InputError, match="does not exist"):
        plan.export_gltf(tmp_path / "missing" / "a.glb", bottle)


def test_export_command(tmp_path, plan, bottle, capsys):
    plan_path, mesh_path = plan.save(tmp_path / "plan.npz"), tmp_path / "bottle.stl"
    bottle.export(mesh_path)
    glb, xml = tmp_path / "out.glb", tmp_path / "out.xml"
    argv = ["export", str(plan_path), "--mesh", str(mesh_path), "--glb", str(glb), "--k", "2"]
    assert main([*argv, "--mjcf", str(xml), "--grasp", "2"]) == 0
    scene = trimesh.load(glb)
    assert "grasp_2/palm" in scene.graph.nodes and "grasp_3/palm" not in scene.graph.nodes
    _, _, data = _load(xml)
    g = plan.grasps[1]
    assert abs(data.joint("f1_proximal").qpos[0] - g.joints["f1_proximal"]) < 1e-12
    assert main(["export", str(plan_path), "--mesh", str(mesh_path)]) == 2
    assert "nothing to write" in capsys.readouterr().err
