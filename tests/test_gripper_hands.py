"""Parallel-jaw grippers and other people's URDFs: prismatic joints, <mimic> couplings, the
inferred spec, the visual-mesh fallback, the shipped Franka Hand and Robotiq 2F-85, and grasps
of a box between the pads checked against an independently posed box."""

from __future__ import annotations

import importlib.util
import re
import warnings

import numpy as np
import pytest
import trimesh

import sqgrasp_rs as sg
from conftest import HAND_PICTURE_COLOUR, SHARED, colour_share, palm_down, random_pose
from sqgrasp_rs import _core
from sqgrasp_rs.cli import main
from sqgrasp_rs.export import grasp_to_mjcf
from sqgrasp_rs.hand import HANDS_DIR, as_hand, load_hand
from sqgrasp_rs.validate import SLIP_TOLERANCE

ROOT = HANDS_DIR.parents[2]
TESTS_DATA = ROOT / "tests" / "data"
HANDS = SHARED / "data" / "hands"
PANDA = HANDS / "panda_gripper_dexurdf" / "panda_gripper_glb.urdf"
ALLEGRO = HANDS / "allegro_hand_right_dexurdf" / "allegro_hand_right.urdf"

#: The compiled core takes prismatic joints, DOF offsets and soft-finger torsion (issue 16).
PRISMATIC_CORE = hasattr(_core.HandModel, "torsion")
needs_prismatic_core = pytest.mark.skipif(
    not PRISMATIC_CORE, reason="the compiled core has no prismatic joints yet (issue 16, Rust)"
)
needs_shared_hands = pytest.mark.skipif(
    not HANDS.is_dir(), reason="../shared/data/hands is not present"
)


# ------------------------------------------------------------------ independent kinematics


def rpy(r: float, p: float, y: float) -> np.ndarray:
    """URDF fixed-axis roll, pitch, yaw: Rz(y) Ry(p) Rx(r)."""
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def frame(xyz, rot=(0.0, 0.0, 0.0)) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = rpy(*rot)
    t[:3, 3] = xyz
    return t


def slide(axis, q: float) -> np.ndarray:
    t = np.eye(4)
    t[:3, 3] = np.asarray(axis, float) / np.linalg.norm(axis) * q
    return t


# A palm and two fingers on prismatic joints, tilted origins, the second a mimic of the first
# with multiplier 2 and offset 1 cm: q2 = 2 q1 + 0.01. No TOML: the spec is inferred.
J1 = {"xyz": (0.01, 0.05, 0.02), "rpy": (0.1, -0.05, 0.2), "axis": (0.0, -1.0, 0.1)}
J2 = {"xyz": (-0.01, -0.05, 0.02), "rpy": (-0.1, 0.05, -0.2), "axis": (0.0, 1.0, 0.1)}
FINGER = '<collision><origin xyz="0 0 0.03"/><geometry><box size="0.02 0.01 0.04"/></geometry></collision>'
MIMIC_URDF = """<?xml version="1.0"?>
<robot name="mimic_toy">
  <link name="base"><collision><geometry><box size="0.06 0.14 0.02"/></geometry></collision></link>
  <link name="left">{finger}</link>
  <link name="right">{finger}</link>
  <joint name="j1" type="prismatic">
    <origin xyz="{j1[xyz]}" rpy="{j1[rpy]}"/><parent link="base"/><child link="left"/>
    <axis xyz="{j1[axis]}"/><limit lower="0" upper="0.04" effort="15" velocity="1"/>
  </joint>
  <joint name="j2" type="prismatic">
    <origin xyz="{j2[xyz]}" rpy="{j2[rpy]}"/><parent link="base"/><child link="right"/>
    <axis xyz="{j2[axis]}"/><limit lower="0" upper="0.09" effort="15" velocity="1"/>
    {mimic}
  </joint>
</robot>
"""


def _xml(values) -> str:
    return " ".join(f"{v:g}" for v in values)


def mimic_urdf(tmp_path, mimic='<mimic joint="j1" multiplier="2" offset="0.01"/>', extra=""):
    text = MIMIC_URDF.format(
        finger=FINGER,
        j1={k: _xml(v) for k, v in J1.items()},
        j2={k: _xml(v) for k, v in J2.items()},
        mimic=mimic,
    )
    path = tmp_path / "mimic_toy.urdf"
    path.write_text(text.replace("</robot>", extra + "</robot>"))
    return path


def test_a_mimic_or_a_mimic_cycle_of_an_unknown_joint_names_the_joint(tmp_path):
    with pytest.raises(sg.HandError, match=r"'j2' mimics joint 'nope'"):
        sg.Hand.from_urdf(mimic_urdf(tmp_path, '<mimic joint="nope"/>'))
    cycle = tmp_path / "cycle"
    cycle.mkdir()
    urdf = mimic_urdf(cycle, '<mimic joint="j1"/>')
    j1_axis = f'<axis xyz="{_xml(J1["axis"])}"/>'
    urdf.write_text(urdf.read_text().replace(j1_axis, j1_axis + '<mimic joint="j2"/>'))
    with pytest.raises(sg.HandError, match=r"'j1': a cycle of <mimic> joints \(j1 -> j2 -> j1\)"):
        sg.Hand.from_urdf(urdf)
    with pytest.raises(sg.HandError, match="multiplier"):
        sg.Hand.from_urdf(mimic_urdf(tmp_path, '<mimic joint="j1" multiplier="0"/>'))


def test_a_kinematic_loop_without_a_spec_is_a_hand_error_not_a_hang(tmp_path):
    """A joint whose child is its own parent, or two joints that are each other's parent,
    leave links the root cannot reach; inferring a spec used to walk them for ever."""

    def joint(name, parent, child):
        return (
            f'<joint name="{name}" type="prismatic"><parent link="{parent}"/>'
            f'<child link="{child}"/><axis xyz="0 1 0"/><limit lower="0" upper="0.04"/></joint>'
        )

    cases = {
        "self": (["palm", "f"], joint("j", "f", "f")),
        "pair": (["palm", "f", "g"], joint("j1", "f", "g") + joint("j2", "g", "f")),
    }
    for name, (links, joints) in cases.items():
        urdf = tmp_path / f"{name}.urdf"
        links_xml = "".join(f'<link name="{link}"/>' for link in links)
        urdf.write_text(f'<robot name="{name}">{links_xml}{joints}</robot>')
        with pytest.raises(sg.HandError, match="the joints form a loop: link 'f'"):
            sg.Hand.from_urdf(urdf)


def test_an_axis_of_two_values_is_a_hand_error_with_or_without_a_spec(tmp_path):
    urdf = mimic_urdf(tmp_path, "")
    j1_axis = f'<axis xyz="{_xml(J1["axis"])}"/>'
    urdf.write_text(urdf.read_text().replace(j1_axis, '<axis xyz="0 1"/>'))
    spec = tmp_path / "toy.toml"
    spec.write_text('[hand]\npalm_link = "base"\n[[dof]]\nname = "g"\njoints = { j1 = 1.0 }\n')
    for with_spec in (None, spec):
        with pytest.raises(sg.HandError, match=r"joint 'j1': <axis xyz> needs three finite"):
            sg.Hand.from_urdf(urdf, spec=with_spec)


def test_a_spec_naming_a_mimic_follower_is_refused(tmp_path):
    spec = tmp_path / "toy.toml"
    spec.write_text('[hand]\npalm_link = "base"\n[[dof]]\nname = "g"\njoints = { j2 = 1.0 }\n')
    with pytest.raises(sg.HandError, match=r"'j2', a <mimic> of 'j1'"):
        sg.Hand.from_urdf(mimic_urdf(tmp_path), spec=spec)


def test_a_hand_without_a_prismatic_joint_needs_a_spec(tmp_path):
    urdf = mimic_urdf(tmp_path, "")
    urdf.write_text(urdf.read_text().replace('type="prismatic"', 'type="revolute"'))
    with pytest.raises(sg.HandError, match="needs a grasp spec"):
        sg.Hand.from_urdf(urdf)


def test_spec_offsets_and_torsion_are_checked(tmp_path):
    base = (
        '[hand]\npalm_link = "base"\n{hand}\n[[dof]]\nname = "g"\njoints = {{ j1 = 1.0 }}\n{dof}\n'
    )
    cases = [
        ("", "offsets = { j9 = 0.1 }", "offsets names joint 'j9'"),
        ("", 'offsets = { j1 = "a" }', "offset must be a number"),
        ("", "offsets = 3", "offsets must be a table"),
        ("torsion = -0.01", "", "torsion must be a radius from 0 to 1e6 m"),
    ]
    for hand, dof, match in cases:
        spec = tmp_path / "toy.toml"
        spec.write_text(base.format(hand=hand, dof=dof))
        with pytest.raises(sg.HandError, match=match):
            sg.Hand.from_urdf(mimic_urdf(tmp_path), spec=spec)


@needs_prismatic_core
def test_a_mimic_urdf_without_a_spec_closes_with_the_mimic_ratio(tmp_path):
    hand = sg.Hand.from_urdf(mimic_urdf(tmp_path))
    assert "inferred" in hand.source and hand.palm_link == "base"
    (dof,) = hand.dofs
    # The fingers come together as j1 grows: the DOF is j1 itself (ratio 1, offset 0).
    assert dof.closes and dof.joints == {"j1": 1.0, "j2": 2.0}
    assert dof.offsets == {"j1": 0.0, "j2": pytest.approx(0.01)} and dof.force == 15.0
    # q2 = 2 q1 + 0.01 <= 0.09 caps j1 at 0.04 (its own limit too).
    np.testing.assert_allclose(hand.dof_limits[0], [0.0, 0.04], atol=1e-12)
    rng = np.random.default_rng(3)
    for q in (0.0, 0.013, 0.04):
        joints = hand.joints([q])
        assert joints["j1"] == pytest.approx(q) and joints["j2"] == pytest.approx(2 * q + 0.01)
        pose = random_pose(rng)
        poses = hand.link_poses(pose, [q])
        left = pose @ frame(J1["xyz"], J1["rpy"]) @ slide(J1["axis"], q)
        right = pose @ frame(J2["xyz"], J2["rpy"]) @ slide(J2["axis"], 2 * q + 0.01)
        np.testing.assert_allclose(poses["left"], left, atol=1e-9)
        np.testing.assert_allclose(poses["right"], right, atol=1e-9)
        np.testing.assert_allclose(poses["base"], pose, atol=1e-12)
    # Closing on nothing (a ball far below the open fingers) runs the coupled joints to j1's
    # limit, j2 following the mimic ratio: 2 x 0.04 + 0.01.
    ball = trimesh.creation.icosphere(radius=0.02)
    grasp = sg.simulate_grasp(hand, ball, palm_down(0.5), max_approach=0.0)
    assert grasp.status == "no_contact"
    assert grasp.joints["j1"] == pytest.approx(0.04)
    assert grasp.joints["j2"] == pytest.approx(0.09)


@needs_prismatic_core
def test_mimic_chains_resolve(tmp_path):
    # j3 mimics j2 (x -1, offset 0.02), which mimics j1 (x 2, offset 0.01).
    extra = (
        '<link name="third"/><joint name="j3" type="prismatic"><parent link="base"/>'
        '<child link="third"/><axis xyz="1 0 0"/><limit lower="-1" upper="1"/>'
        '<mimic joint="j2" multiplier="-1" offset="0.02"/></joint>\n'
    )
    hand = sg.Hand.from_urdf(mimic_urdf(tmp_path, extra=extra))
    joints = hand.joints([0.02])
    assert joints["j3"] == pytest.approx(-(2 * 0.02 + 0.01) + 0.02)
    np.testing.assert_allclose(hand.link_poses(None, [0.02])["third"][:3, 3], [-0.03, 0, 0])


# ------------------------------------------------------------------------ shipped hands


def test_shipped_names_and_bad_names():
    assert sg.Hand.shipped_names() == ["barrett_bh8_280", "franka_hand", "robotiq_2f85"]
    assert sg.Hand.shipped("barrett").name == sg.Hand.barrett().name == "Barrett BH8-280"
    for call in (sg.Hand.shipped, load_hand, as_hand):
        with pytest.raises(sg.HandError, match="barrett_bh8_280, franka_hand, robotiq_2f85"):
            call("franka")
    with pytest.raises(sg.HandError, match="a spec goes with a URDF"):
        load_hand(HANDS_DIR / "franka_hand.toml", spec=HANDS_DIR / "franka_hand.toml")
    # A spec beside a shipped name said the name was no shipped hand; None was a TypeError.
    with pytest.raises(sg.HandError, match="'barrett' is a shipped hand with its own spec"):
        load_hand("barrett", spec=HANDS_DIR / "franka_hand.toml")
    for given in (None, 5):
        with pytest.raises(sg.InputError, match="hand must be a shipped hand's name or a file"):
            load_hand(given)


def test_the_generator_script_reproduces_the_shipped_grippers():
    spec = importlib.util.spec_from_file_location(
        "make", ROOT / "scripts" / "make_gripper_hands.py"
    )
    make = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(make)
    files = make.files()
    assert sorted(p.name for p in files) == [
        "franka_hand.toml",
        "franka_hand.urdf",
        "robotiq_2f85.toml",
        "robotiq_2f85.urdf",
    ]
    for path, text in files.items():
        assert path.read_bytes() == text.encode("utf-8"), f"{path.name}: run the script again"


def test_the_package_data_includes_the_shipped_hands():
    text = (ROOT / "pyproject.toml").read_text()
    assert re.search(r'include = \[\{ path = "python/sqgrasp_rs/hands/\*"', text)


# The shipped grippers: the DOF is the closing travel per finger (0 = open); the finger joint
# values at a DOF value, and the pad faces' y in the palm frame (stroke / 2 - dof).
GRIPPERS = {
    "franka_hand": {
        "joints": ("finger_joint1", "finger_joint2"),
        "stroke": 0.080,
        "fingers": ("left_finger", "right_finger"),
        "q": lambda d: 0.04 - d,
    },
    "robotiq_2f85": {
        "joints": ("left_pad_joint", "right_pad_joint"),
        "stroke": 0.085,
        "fingers": ("left_pad", "right_pad"),
        "q": lambda d: d,
    },
}


@needs_prismatic_core
@pytest.mark.parametrize("name", sorted(GRIPPERS))
def test_shipped_gripper_kinematics(name):
    g = GRIPPERS[name]
    hand = sg.Hand.shipped(name)
    assert hand.dof_names == ["grip"] and hand.default_dofs.tolist() == [0.0]
    np.testing.assert_allclose(hand.dof_limits[0], [0.0, g["stroke"] / 2], atol=1e-12)
    np.testing.assert_allclose(hand.thumb, [0, 1, 0])
    np.testing.assert_allclose(hand.approach, [0, 0, 1])
    for d in (0.0, 0.01, g["stroke"] / 2):
        joints = hand.joints([d])
        assert joints[g["joints"][0]] == pytest.approx(g["q"](d))
        assert joints[g["joints"][1]] == pytest.approx(g["q"](d))
        poses = hand.link_poses(None, [d])
        # The pads' inner faces (the finger vertices nearest y = 0) lie stroke / 2 - d either
        # side of the palm's y = 0.
        faces = []
        for link in g["fingers"]:
            ys = np.concatenate([m.vertices[:, 1] for m in _link_pieces(hand, link, poses)])
            faces.append(ys[np.argmin(np.abs(ys))])
        half = g["stroke"] / 2 - d
        np.testing.assert_allclose(sorted(faces), [-half, half], atol=1e-9)


def _link_pieces(hand, link, poses):
    out = []
    for shape in hand.collision_shapes[link]:
        m = shape.to_trimesh()
        m.apply_transform(poses[link])
        out.append(m)
    return out


@needs_prismatic_core
@pytest.mark.parametrize("name", sorted(GRIPPERS))
def test_the_shipped_gripper_urdfs_infer_their_specs(name):
    """With no spec the shipped URDF closes the same way its spec says."""
    shipped = sg.Hand.shipped(name)
    inferred = sg.Hand.from_urdf(HANDS_DIR / f"{name}.urdf")
    assert inferred.palm_link == "palm"
    np.testing.assert_allclose(inferred.approach, [0, 0, 1], atol=1e-12)
    assert abs(inferred.thumb[1]) == pytest.approx(1.0)
    for d in (0.0, 0.02):
        assert inferred.joints([d]) == pytest.approx(shipped.joints([d]))


# ------------------------------------------------------------------- other people's URDFs


@needs_shared_hands
def test_the_panda_gripper_infers_its_closing():
    from sqgrasp_rs.hand import _parse_urdf, infer_spec

    dofs, palm, approach, thumb = infer_spec(_parse_urdf(PANDA, {}), str(PANDA))
    (dof,) = dofs
    assert palm == "panda_hand" and dof.closes
    # Joint value = opening: closing decreases it, from the open end 0.04.
    assert dof.joints == {"panda_finger_joint1": -1.0}
    assert dof.offsets == {"panda_finger_joint1": 0.04} and dof.force == 100.0
    np.testing.assert_allclose(approach, [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(np.abs(thumb), [0, 1, 0], atol=1e-12)


@needs_shared_hands
@needs_prismatic_core
def test_the_panda_gripper_loads_without_a_spec():
    hand = sg.Hand.from_urdf(PANDA)
    assert hand.dof_names == ["panda_finger_joint1"]
    lo, hi = hand.dof_limits[0]
    assert (lo, hi) == pytest.approx((0.0, 0.04))

    def gap(d):
        poses = hand.link_poses(None, [d])
        return np.linalg.norm(poses["panda_leftfinger"][:3, 3] - poses["panda_rightfinger"][:3, 3])

    # Open (DOF 0): the fingers 80 mm apart; closed: together.
    assert gap(lo) == pytest.approx(0.08) and gap(hi) == pytest.approx(0.0, abs=1e-12)
    joints = hand.joints([0.015])
    assert joints["panda_finger_joint1"] == pytest.approx(0.025)
    assert joints["panda_finger_joint2"] == pytest.approx(0.025)


@needs_shared_hands
def test_the_allegro_hand_loads_with_a_short_spec():
    hand = sg.Hand.from_urdf(ALLEGRO, spec=TESTS_DATA / "allegro_hand_right.toml")
    assert hand.dof_names == ["spread", "thumb_opposition", "index", "middle", "ring", "thumb"]
    assert len(hand.joint_names) == 22 and len(hand.link_names) == 23
    assert [d.closes for d in hand.dofs] == [False, False, True, True, True, True]
    assert hand.default_dofs[1] == pytest.approx(1.2)
    joints = hand.joints(None)
    assert joints["joint_12.0"] == pytest.approx(1.2) and joints["joint_13.0"] == pytest.approx(0.6)
    rng = np.random.default_rng(5)
    tips = ("link_3.0_tip", "link_15.0_tip")
    dist = []
    for close in (0.0, 0.6):
        dofs = hand.default_dofs.copy()
        dofs[2:] = close
        poses = hand.link_poses(random_pose(rng), dofs)
        assert all(np.all(np.isfinite(p)) for p in poses.values())
        dist.append(np.linalg.norm(poses[tips[0]][:3, 3] - poses[tips[1]][:3, 3]))
    # Closing brings the index tip and the thumb tip together (26 cm -> 8 cm).
    assert dist[0] > 0.2 and dist[1] < 0.1
    # The fingertip's collision mesh is a convex hull of its mesh file.
    assert hand.collision_shapes["link_3.0_tip"][0].kind == "mesh"


@needs_shared_hands
@pytest.mark.parametrize("object_name", ["master_chef_can.obj", "mustard_bottle.ply"])
def test_the_allegro_plans_a_force_closed_grasp_on_the_can_and_the_mustard(object_name):
    path = SHARED / "data" / "meshes" / "ycb" / object_name
    if not path.is_file():
        pytest.skip(f"{path} is not present")
    hand = sg.Hand.from_urdf(ALLEGRO, spec=TESTS_DATA / "allegro_hand_right.toml")
    mesh = sg.load_mesh(path)
    plan = sg.plan_grasps(mesh, hand, seed=0)
    best = plan.grasps[0]
    assert best.epsilon > 0, plan.stats
    # Its contacts lie on the mesh, and more than one finger touches.
    points = np.asarray(best.contact_points).reshape(-1, 3)
    _, distance, _ = trimesh.proximity.closest_point(mesh, points)
    assert np.max(distance) < 1e-3
    assert len(set(best.contact_links)) >= 2


@needs_shared_hands
def test_links_without_collision_fall_back_to_their_visual_hulls(tmp_path):
    text = PANDA.read_text()
    text = re.sub(r"<collision>.*?</collision>", "", text, flags=re.S)
    text = text.replace('filename="meshes/', f'filename="{PANDA.parent}/meshes/')
    urdf = tmp_path / "panda_visual_only.urdf"
    urdf.write_text(text)
    from sqgrasp_rs.hand import _parse_urdf

    with pytest.warns(
        sg.HandWarning, match="panda_hand, panda_leftfinger, panda_rightfinger"
    ) as rec:
        parsed = _parse_urdf(urdf, {})
    assert len(rec) == 1
    for link in ("panda_hand", "panda_leftfinger", "panda_rightfinger"):
        (piece,) = parsed.shapes[link]
        assert piece.kind == "mesh" and len(piece.vertices) >= 4
    # The finger's hull spans the finger mesh: 21 mm wide, 54 mm long.
    finger = parsed.shapes["panda_leftfinger"][0].to_trimesh()
    np.testing.assert_allclose(finger.extents[[0, 2]], [0.021, 0.054], atol=1e-3)
    assert parsed.visual_links == ["panda_hand", "panda_leftfinger", "panda_rightfinger"]
    if PRISMATIC_CORE:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            hand = sg.Hand.from_urdf(urdf)
        assert sum(issubclass(w.category, sg.HandWarning) for w in caught) == 1
        meshes = hand.link_meshes(np.eye(4), hand.joints([0.0]))
        assert len(meshes) == 3 and all(m.is_convex for m in meshes)


# -------------------------------------------------------------------------- grasping a box


def _box_grasp(name: str, width: float, shift: float = 0.0):
    """The gripper from above on a box ``width`` wide along the closing axis (world y), 5 cm
    along x and 10 cm tall, the palm face 1 cm above its top, ``shift`` off centre in y."""
    hand = sg.Hand.shipped(name)
    box = trimesh.creation.box(extents=(0.05, width, 0.10))
    start = palm_down(0.06, y=shift)
    return box, sg.simulate_grasp(hand, box, start)


@needs_prismatic_core
@pytest.mark.parametrize("shift", [0.0, 0.004])
@pytest.mark.parametrize("name", sorted(GRIPPERS))
def test_a_gripper_grasps_a_5cm_box_between_its_pads(name, shift):
    g = GRIPPERS[name]
    box, grasp = _box_grasp(name, 0.05, shift)
    assert grasp.status == "ok", grasp.status
    links = set(grasp.contact_links)
    assert set(g["fingers"]) <= links, links
    # Every contact lies on the box's faces (the box posed on its own, not by the planner).
    _, dist, _ = trimesh.proximity.closest_point(box, np.asarray(grasp.contact_points))
    assert dist.max() < 5e-4
    pads = [k for k, link in enumerate(grasp.contact_links) if link in g["fingers"]]
    assert len(pads) >= 2
    # Pad contacts are on the two faces the jaws close on (y = +-25 mm), pushing along y.
    ys = np.asarray(grasp.contact_points)[pads, 1]
    np.testing.assert_allclose(np.abs(ys), 0.025, atol=5e-4)
    normals = np.asarray(grasp.contact_normals)[pads]
    np.testing.assert_allclose(np.abs(normals[:, 1]), 1.0, atol=1e-3)
    q1, q2 = (grasp.joints[j] for j in g["joints"])
    assert abs(q1 - q2) < 5e-4
    # The jaws stopped on the box: each pad face 25 mm from the jaws' centre line.
    assert q1 == pytest.approx(g["q"](g["stroke"] / 2 - 0.025), abs=5e-4)
    assert grasp.epsilon > 0


@needs_prismatic_core
@pytest.mark.parametrize("name", sorted(GRIPPERS))
def test_a_box_wider_than_the_stroke_gives_no_grasp(name):
    stroke = GRIPPERS[name]["stroke"]
    hand = sg.Hand.shipped(name)
    side = stroke + 0.02
    box = trimesh.creation.box(extents=(side, side, side))
    # From above (the fingertips 1 cm over the top) the open jaws land on the top face and
    # cannot close: no force closure.
    above = sg.simulate_grasp(hand, box, palm_down(side / 2 + 0.09))
    assert above.status == "ok" and above.epsilon == 0, (above.status, above.contact_links)
    points = np.asarray(above.contact_points).reshape(-1, 3)
    assert len(points) > 0
    np.testing.assert_allclose(points[:, 2], side / 2, atol=5e-4)
    assert np.all(np.asarray(above.contact_normals)[:, 2] < -0.99)
    # Lower, the open jaws cut into the box.
    inside = sg.simulate_grasp(hand, box, palm_down(side / 2 + 0.01))
    assert inside.status == "start_collision"
    plan = sg.plan_grasps(box, hand, n=1, seed=0)
    assert plan.stats.force_closed == 0, plan.stats
    # No candidate fits the opening, and the plan says so.
    assert plan.stats.candidates == 0
    assert "no candidate fits the gripper" in plan.stats.reason, plan.stats.reason


# ------------------------------------------------------------ every stage with a gripper


@needs_prismatic_core
@pytest.mark.parametrize("name", sorted(GRIPPERS))
def test_a_gripper_grasp_holds_in_the_shake_test_and_in_mujoco(tmp_path, name):
    g = GRIPPERS[name]
    hand = sg.Hand.shipped(name)
    box, grasp = _box_grasp(name, 0.05)
    assert sg.validate_grasp(hand, box, grasp, mass=0.2, seed=0).held
    mujoco = pytest.importorskip("mujoco")
    model = mujoco.MjModel.from_xml_path(str(grasp.to_mjcf(hand, box, tmp_path / "g.xml")))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for joint in g["joints"]:  # slide joints starting at the grasp
        assert model.joint(joint).type[0] == mujoco.mjtJoint.mjJNT_SLIDE
        assert abs(data.joint(joint).qpos[0] - grasp.joints[joint]) < 1e-12
    for link, pose in hand.link_poses_from_joints(grasp.pose, grasp.joints).items():
        assert np.abs(data.body(link).xpos - pose[:3, 3]).max() < 1e-9
    # The slide motors' force limit is the DOF's force itself.
    assert model.actuator(g["joints"][0]).forcerange[1] == pytest.approx(hand.dofs[0].force)

    def slip(path):
        model = mujoco.MjModel.from_xml_path(str(path))
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        start = data.body("object").xpos.copy()
        while data.time < 0.5:
            mujoco.mj_step(model, data)
        return float(np.linalg.norm(data.body("object").xpos - start))

    assert slip(tmp_path / "g.xml") < SLIP_TOLERANCE
    # Control: the pads' grip (2 x force x mu) below the weight drops the box.
    slippery = grasp_to_mjcf(grasp, hand, box, tmp_path / "slippery.xml", friction=0.005)
    assert slip(slippery) > 0.1


@needs_prismatic_core
def test_a_gripper_plan_saves_loads_renders_and_exports_with_its_own_hand(tmp_path, capsys):
    box = trimesh.creation.box(extents=(0.05, 0.05, 0.10))
    mesh_path = tmp_path / "box.stl"
    box.export(mesh_path)
    out = tmp_path / "plan.json"
    argv = ["plan", str(mesh_path), "--hand", "franka_hand", "--n", "1", "--out", str(out)]
    assert main(argv) == 0
    assert "Franka Hand" in capsys.readouterr().out
    plan = sg.load_plan(out)
    assert plan.hand_name == "Franka Hand" and plan.stats.force_closed > 0
    # Without a hand the saved plan's shipped hand is used (not the Barrett).
    picture = plan.render(tmp_path / "plan.png", box, k=1)
    assert colour_share(picture, HAND_PICTURE_COLOUR) > 0.005
    assert (
        main(["export", str(out), "--mesh", str(mesh_path), "--glb", str(tmp_path / "p.glb")]) == 0
    )
    scene = trimesh.load(tmp_path / "p.glb")
    assert any("left_finger" in n for n in scene.graph.nodes)
    with pytest.raises(sg.HandError, match="of hand 'Barrett BH8-280': was it planned with"):
        plan.export_gltf(tmp_path / "b.glb", box, hand=sg.Hand.barrett())  # by its joints


def test_dataset_hand_keys_take_shipped_names_and_urdfs(tmp_path):
    from sqgrasp_rs.dataset import _hand_keys

    urdf = tmp_path / "g.urdf"
    urdf.write_text((HANDS_DIR / "franka_hand.urdf").read_text())
    keys = _hand_keys(["franka_hand", "barrett", "robotiq_2f85", str(urdf)])
    assert keys[:3] == [("franka_hand",) * 2, ("barrett",) * 2, ("robotiq_2f85",) * 2]
    assert keys[3][0] == str(urdf) and keys[3][1].startswith("g")
    with pytest.raises(sg.InputError, match="neither a shipped hand"):
        _hand_keys(["franka"])


def _gripper(name: str) -> sg.Hand:
    return sg.Hand.from_urdf(PANDA) if name == "panda_urdf" else sg.Hand.shipped(name)


@needs_prismatic_core
@pytest.mark.parametrize("name", [*sorted(GRIPPERS), "panda_urdf"])
def test_grippers_plan_held_grasps_on_the_shared_meshes_they_fit(name, shared_meshes):
    """Every shared mesh whose smallest width fits the 80 mm stroke: the default tree plan has
    a force-closed grasp that holds in the shake test (one of its five best)."""
    if name == "panda_urdf" and not PANDA.is_file():
        pytest.skip("../shared/data/hands is not present")
    hand = _gripper(name)
    fitting = 0
    for path in shared_meshes:
        mesh = sg.load_mesh(path)
        if np.min(mesh.bounding_box_oriented.extents) > 0.08:
            continue
        fitting += 1
        closed = [g for g in sg.plan_grasps(mesh, hand, seed=0).grasps if g.epsilon > 0][:5]
        assert closed, f"{path.name}: no force-closed grasp"
        held = (sg.validate_grasp(hand, mesh, g, mass=0.2, seed=0).held for g in closed)
        assert any(held), f"{path.name}: none of the 5 best held"
    assert fitting >= 3  # banana, cracker box, mustard bottle


@needs_prismatic_core
def test_distinct_compares_the_hands_own_approach_axis():
    import dataclasses

    box = trimesh.creation.box(extents=(0.05, 0.06, 0.10))
    plan = sg.plan_grasps(box, sg.Hand.shipped("franka_hand"), n=1, seed=0)
    np.testing.assert_allclose(plan.approach, [0.0, 0.0, 1.0])
    assert len(plan.grasps) > 6
    picks = []
    for approach in ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0]):
        other = dataclasses.replace(plan, approach=np.array(approach))
        picks.append(len(other.distinct(len(plan.grasps))))
        chosen = other.distinct(6)
        # The greedy rule by hand: a grasp is kept unless a kept one has its palm as near and
        # its posed approach axis as close.
        want: list = []
        for g in plan.grasps:
            a = g.pose[:3, :3] @ approach
            near = [
                np.linalg.norm(g.pose[:3, 3] - c.pose[:3, 3]) <= sg.plan.DISTINCT_POSITION
                and np.arccos(np.clip(a @ (c.pose[:3, :3] @ approach), -1, 1))
                <= sg.plan.DISTINCT_ANGLE
                for c in want
            ]
            if not any(near):
                want.append(g)
            if len(want) == 6:
                break
        assert [id(g) for g in chosen] == [id(g) for g in want]
    # The axis matters: turned about the true approach (the thumbs of one candidate point),
    # grasps are one under the hand's own axis and several under the wrong one.
    assert picks[0] < picks[1], picks
