"""Hand descriptions and kinematics: the shipped Barrett against the published DH table, the
real CAD-derived URDF, and every kind of bad hand input."""

from __future__ import annotations

import numpy as np
import pytest

import sqgrasp_rs as sg
from conftest import SHARED

# Published BH8-280 kinematics (reference/barrett-bh8-280.md), metres.
AW, A1, A2, A3, D3, DW = 0.025, 0.050, 0.070, 0.050, 0.0095, 0.076
PHI3 = np.radians(42.0)
#: The shipped hand's palm frame sits on the palm face, 3.6 mm above the proximal axes.
PALM_FACE = DW + 0.0036


def rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def tr(x=0.0, y=0.0, z=0.0):
    t = np.eye(4)
    t[:3, 3] = (x, y, z)
    return t


def dh_row(a, alpha, d, theta):
    return rx(alpha) @ tr(x=a) @ rz(theta) @ tr(z=d)


def dh_fingertip(finger, spread, proximal, distal):
    """Fingertip frame from the Craig modified DH table, in the shipped palm frame."""
    r = {1: -1.0, 2: 1.0, 3: 0.0}[finger]
    j = {1: 1.0, 2: 1.0, 3: -1.0}[finger]
    t = tr(z=-PALM_FACE)
    t = t @ dh_row(r * AW, 0.0, DW, r * spread - j * np.pi / 2)
    t = t @ dh_row(A1, np.pi / 2, 0.0, proximal)
    t = t @ dh_row(A2, 0.0, 0.0, distal + PHI3)
    return t @ dh_row(A3, -np.pi / 2, D3, 0.0)


def test_barrett_description(barrett):
    assert barrett.dof_names == ["spread", "f1", "f2", "f3"]
    assert barrett.default_dofs[0] == pytest.approx(np.radians(60))
    np.testing.assert_allclose(barrett.dof_limits[0], [0, np.pi])
    np.testing.assert_allclose(barrett.dof_limits[1], [0, np.radians(140)])
    # The spread's lower bound is 0 from f1_spread's limit over ratio -1: 0, not -0.
    assert not np.signbit(barrett.dof_limits).any()
    with pytest.raises(sg.InputError, match=r"outside its range \[0, "):
        sg.simulate_grasp(barrett, sg.sample_object("bottle"), np.eye(4), dofs=[4.0, 0, 0, 0])
    assert barrett.palm_link == "palm" and barrett.friction == 1.0
    np.testing.assert_allclose(barrett.approach, [0, 0, 1])
    joints = barrett.joints([0.5, 1.2, 0.3, 0.9])
    assert joints["f1_spread"] == pytest.approx(-0.5) and joints["f2_spread"] == pytest.approx(0.5)
    assert joints["f1_distal"] == pytest.approx(0.4) and joints["f3_proximal"] == pytest.approx(0.9)


@pytest.mark.parametrize(("spread", "flex"), [(0, 0), (60, 70), (90, 140)])
def test_barrett_forward_kinematics_matches_the_dh_table(barrett, spread, flex):
    s, f = np.radians(spread), np.radians(flex)
    rng = np.random.default_rng(spread)
    pose = np.eye(4)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    pose[:3, :3] = q * np.sign(np.linalg.det(q))
    pose[:3, 3] = rng.uniform(-0.5, 0.5, 3)
    poses = barrett.link_poses(pose, [s, f, f, f])
    for finger in (1, 2, 3):
        expected = pose @ dh_fingertip(finger, s, f, f / 3)
        got = poses[f"f{finger}_tip"]
        np.testing.assert_allclose(got[:3, 3], expected[:3, 3], atol=1e-9)
        np.testing.assert_allclose(got[:3, :3], expected[:3, :3], atol=1e-9)
    np.testing.assert_allclose(poses["palm"], pose)


def test_open_span_and_spread_geometry(barrett):
    tips = barrett.link_poses(None, [0, 0, 0, 0])
    span = np.linalg.norm(tips["f1_tip"][:3, 3] - tips["f3_tip"][:3, 3])
    assert 0.28 < span < 0.32  # "fingers fully open span about 0.3 m"
    # At 60 degrees spread the three finger bases are roughly 120 degrees apart around z.
    poses = barrett.link_poses(None, [np.radians(60), 0, 0, 0])
    angles = [np.arctan2(*poses[f"f{k}_proximal"][[1, 0], 3]) for k in (1, 2, 3)]
    ordered = sorted(angles)
    gaps = sorted(np.degrees(np.diff([*ordered, ordered[0] + 2 * np.pi])))
    assert gaps[0] > 95 and gaps[-1] < 145


JHU = SHARED / "data" / "hands" / "barrett_bh8_280_jhu"

JHU_SPEC = """
[hand]
name = "BH8-280 (JHU CAD)"
palm_link = "base_link"
[packages]
bhand_model = "{root}"
[[dof]]
name = "spread"
joints = {{ finger_1_prox_joint = -1.0, finger_2_prox_joint = 1.0 }}
closes = false
default = 1.047
[[dof]]
name = "f1"
joints = {{ finger_1_med_joint = -1.0, finger_1_dist_joint = -0.3333 }}
breakaway = true
[[dof]]
name = "f2"
joints = {{ finger_2_med_joint = -1.0, finger_2_dist_joint = -0.3333 }}
breakaway = true
[[dof]]
name = "f3"
joints = {{ finger_3_med_joint = -1.0, finger_3_dist_joint = -0.3333 }}
breakaway = true
"""


def test_the_real_cad_urdf_loads_with_a_coupling_spec(tmp_path):
    if not JHU.is_dir():
        pytest.skip("../shared/data/hands is not present")
    spec = tmp_path / "jhu.toml"
    spec.write_text(JHU_SPEC.format(root=JHU))
    hand = sg.Hand.from_urdf(JHU / "robots" / "bhand_model.URDF", spec=spec)
    assert len(hand.link_names) == 9 and len(hand.joint_names) == 8
    # package:// meshes resolved and turned into convex hulls.
    assert all(
        s.kind == "mesh" and len(s.vertices) >= 4
        for s in hand.collision_shapes["finger_1_dist_link"]
    )
    # Per-finger limit signs: the spec's negative ratios map positive DOFs onto the URDF's
    # [-2.44, 0] (med) and [-0.785, 0] (dist); the distal joint, at a third, caps the DOF.
    np.testing.assert_allclose(hand.dof_limits[1], [0, min(2.44 / 1.0, 0.785 / 0.3333)], atol=1e-9)
    joints = hand.joints([0.5, 1.0, 1.0, 1.0])
    assert joints["finger_1_prox_joint"] == pytest.approx(-0.5)
    assert joints["finger_2_prox_joint"] == pytest.approx(0.5)
    assert joints["finger_3_med_joint"] == pytest.approx(-1.0)
    assert joints["finger_3_dist_joint"] == pytest.approx(-0.3333)


URDF = """<?xml version="1.0"?>
<robot name="toy">
  <link name="palm"><collision><geometry><box size="0.1 0.1 0.02"/></geometry></collision></link>
  <link name="finger">{finger_geometry}</link>
  <joint name="j1" type="revolute">
    <origin xyz="0.05 0 0" rpy="0 0 0"/><parent link="palm"/><child link="finger"/>
    <axis xyz="0 1 0"/><limit lower="0" upper="1.5" effort="1" velocity="1"/>
  </joint>
  {extra}
</robot>
"""

SPEC = """
[hand]
palm_link = "palm"
[[dof]]
name = "close"
joints = {{ {joint} = {ratio} }}
"""


def _spec_with(hand_line="", dof_line=""):
    """The toy spec with one more line in its [hand] table and/or its [[dof]] table."""
    spec = SPEC.format(joint="j1", ratio=1.0)
    return {"spec": spec.replace("[[dof]]", f"{hand_line}\n[[dof]]") + dof_line + "\n"}


def _toy(tmp_path, finger_geometry="", extra="", joint="j1", ratio="1.0", spec=None):
    urdf = tmp_path / "toy.urdf"
    urdf.write_text(URDF.format(finger_geometry=finger_geometry, extra=extra))
    toml = tmp_path / "toy.toml"
    toml.write_text(spec if spec is not None else SPEC.format(joint=joint, ratio=ratio))
    return urdf, toml


def test_a_spec_without_a_grasp_frame_takes_the_cores_defaults(tmp_path):
    """approach, thumb, friction, torsion and force left out of the spec are the core's
    defaults (palm +z, thumb +y, μ = DEFAULT_FRICTION, point contacts, DEFAULT_FINGER_FORCE);
    a direction given at any length is kept as a unit vector."""
    hand = sg.Hand.from_urdf(*_toy(tmp_path))
    np.testing.assert_array_equal(hand.approach, [0, 0, 1])
    np.testing.assert_array_equal(hand.thumb, [0, 1, 0])
    assert hand.friction == sg.quality.DEFAULT_FRICTION == 1.0 and hand.torsion == 0.0
    assert hand.dofs[0].force == sg.hand.DEFAULT_FINGER_FORCE == 20.0
    spec = _spec_with(hand_line="approach = [3, 0, 0]\nthumb = [0, 0, 0.5]\nfriction = 0.4")
    hand = sg.Hand.from_urdf(*_toy(tmp_path, **spec))
    np.testing.assert_array_equal(hand.approach, [1, 0, 0])
    np.testing.assert_array_equal(hand.thumb, [0, 0, 1])
    assert hand.friction == 0.4 and hand._model.friction == 0.4
    # entries whose squares overflow (their norm is inf; normalised as they stood they were
    # the zero vector, and every candidate pose then failed the rigidity check)
    spec = _spec_with(hand_line="approach = [0, 1e200, 1e200]\nthumb = [1e308, 0, 0]")
    hand = sg.Hand.from_urdf(*_toy(tmp_path, **spec))
    np.testing.assert_allclose(hand.approach, [0, 2**-0.5, 2**-0.5], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(hand.thumb, [1, 0, 0])


def test_a_toy_hand_loads(tmp_path):
    hand = sg.Hand.from_urdf(*_toy(tmp_path))
    poses = hand.link_poses(None, [1.0])
    np.testing.assert_allclose(poses["finger"][:3, 3], [0.05, 0, 0])
    assert poses["finger"][0, 2] == pytest.approx(np.sin(1.0))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"joint": "j9"}, "j9"),
        ({"ratio": "0.0"}, "ratio"),
        ({"ratio": "1e-300"}, r"ratio 1e-300; a ratio.s size must be within 1e-6 to 1e6"),
        ({"ratio": "-1e300"}, "ratio -1e300"),
        (
            {
                "finger_geometry": '<collision><geometry><mesh filename="missing.stl"/></geometry></collision>'
            },
            "missing.stl",
        ),
        (
            {
                "extra": '<link name="other"/><joint name="j2" type="fixed"><parent link="finger"/>'
                '<child link="palm"/></joint>'
            },
            "palm",
        ),
        ({"spec": "[hand\npalm_link = 1"}, "TOML"),
        ({"spec": "[hand]\npalm_link = 'nope'\n[[dof]]\nname='a'\njoints={j1=1.0}"}, "nope"),
        (_spec_with(dof_line='closes = "x"'), "closes must be true"),
        (_spec_with(dof_line="breakaway = 1"), "breakaway must be"),
        # Range checks are the core's (one place for them), reached through the spec.
        ({"ratio": "inf"}, "ratio"),
        ({"ratio": '"a"'}, "ratio must be a number"),
        (_spec_with(dof_line="force = 0.0"), "force 0 must be"),
        (_spec_with(dof_line="offsets = { j1 = inf }"), "offset"),
        (_spec_with(hand_line="friction = -1"), "friction must be a coefficient from 0 to 1000"),
        (_spec_with(hand_line="torsion = nan"), "torsion must be a radius from 0 to 1e6 m"),
        (_spec_with(hand_line="approach = [0, 0, 0]"), "approach direction"),
        (_spec_with(hand_line="approach = [1e-10, 0, 0]"), "approach direction"),
        (_spec_with(hand_line="thumb = [0, 0, -2]"), "not parallel to the approach"),
        (_spec_with(hand_line="thumb = [1, 2]"), "thumb must be 3 numbers"),
        (_spec_with(hand_line="approach = [true, false, false]"), "approach must be 3 numbers"),
        (
            _spec_with(dof_line='[[dof]]\nname = "close"\njoints = { j1 = 1.0 }'),
            r"dof 1: its name \"close\" is empty or names an earlier dof",
        ),
        (
            {"spec": '[hand]\npalm_link = "palm"\n[[dof]]\nname = " "\njoints = { j1 = 1.0 }\n'},
            "is empty or names an earlier dof",
        ),
        # A default outside the DOF's range was clamped into it (10 on a 0..pi spread: pi).
        (_spec_with(dof_line="default = 10.0"), r"dof close: default 10 lies outside its range"),
        # Misspelt keys were ignored: the default stood in for what the author meant.
        (
            _spec_with(hand_line="frction = 0.2"),
            r"unknown key 'frction' in \[hand\] \(did you mean 'friction'",
        ),
        (
            _spec_with(dof_line="defualt = 0.5"),
            r"dof 0 .*unknown key 'defualt' in \[\[dof\]\] \(did you mean 'default'",
        ),
        (
            {
                "spec": '[hnd]\n[hand]\npalm_link = "palm"\n[[dof]]\nname = "a"\njoints = { j1 = 1.0 }\n'
            },
            r"unknown key 'hnd' in the spec \(did you mean 'hand'",
        ),
    ],
    ids=[
        "unknown-joint",
        "zero-ratio",
        "tiny-ratio",
        "huge-ratio",
        "missing-mesh",
        "joint-loop",
        "bad-toml",
        "bad-palm",
        "closes-not-a-flag",
        "breakaway-not-a-flag",
        "infinite-ratio",
        "ratio-not-a-number",
        "zero-force",
        "infinite-offset",
        "negative-friction",
        "nan-torsion",
        "zero-approach",
        "tiny-approach",
        "thumb-along-the-approach",
        "thumb-of-two",
        "approach-of-flags",
        "duplicate-dof-name",
        "blank-dof-name",
        "default-out-of-range",
        "misspelt-hand-key",
        "misspelt-dof-key",
        "misspelt-table",
    ],
)
def test_bad_hand_input_raises_hand_error(tmp_path, kwargs, match):
    urdf, toml = _toy(tmp_path, **kwargs)
    with pytest.raises(sg.HandError, match=match) as err:
        sg.Hand.from_urdf(urdf, spec=toml)
    assert "toy" in str(err.value)


def test_malformed_xml(tmp_path):
    urdf = tmp_path / "toy.urdf"
    urdf.write_text("<robot name='x'><link name='a'></robot>")
    toml = tmp_path / "toy.toml"
    toml.write_text(SPEC.format(joint="j1", ratio=1))
    with pytest.raises(sg.HandError, match=r"toy\.urdf"):
        sg.Hand.from_urdf(urdf, spec=toml)


def test_urdf_structure_yourdfpy_would_misread(tmp_path):
    """Two joints of one name read as "a cycle of <mimic> joints (j1 -> j1)", a root other
    than <robot> as "malformed URDF: 'name'", an empty <geometry> as "list index out of
    range"."""
    twin = (
        '<link name="f2"/><joint name="j1" type="revolute"><parent link="palm"/>'
        '<child link="f2"/><axis xyz="0 1 0"/><limit lower="0" upper="1" effort="1" '
        'velocity="1"/></joint>'
    )
    orphan = '<link name="f2"/><joint name="j2" type="fixed"><child link="f2"/></joint>'
    cases = {
        "two <joint>s are named 'j1'": dict(extra=twin),
        "two <link>s are named 'palm'": dict(extra='<link name="palm"/>'),
        r"joint 'j2' has no <parent link=\.\.\.>": dict(extra=orphan),
        "link 'finger' has a <geometry> with 0 shapes": dict(
            finger_geometry="<collision><geometry></geometry></collision>"
        ),
    }
    for message, kwargs in cases.items():
        with pytest.raises(sg.HandError, match=message):
            sg.Hand.from_urdf(*_toy(tmp_path, **kwargs))
    urdf, toml = _toy(tmp_path)
    urdf.write_text("<foo/>")
    with pytest.raises(sg.HandError, match="the root element is <foo>, not <robot>"):
        sg.Hand.from_urdf(urdf, spec=toml)


def test_wrong_dof_count(barrett):
    # A malformed argument, as for simulate_grasp's dofs: not a fault of the hand.
    with pytest.raises(sg.InputError, match="2 dof values for 4 dofs"):
        barrett.link_poses(None, [0.0, 0.0])
    with pytest.raises(sg.InputError):
        barrett.joints("x")


def test_values_outside_their_range_are_refused_not_clamped(barrett, tmp_path):
    """hand.joints and hand.link_poses clamped DOF values silently (a spread of 5 rad posed
    the fingers at 3.14) and link_poses_from_joints took any angle; all three refuse by name,
    as simulate_grasp does, and the ends of each range, rounding included, still pass."""
    upper = barrett.dof_limits[1, 1]
    with pytest.raises(sg.InputError, match=r"dof f1 = 5 is outside its range \[0, 2\.44"):
        barrett.joints([1.0, 5.0, 0.0, 0.0])
    with pytest.raises(sg.InputError, match="dof f3 = -1 is outside its range"):
        barrett.link_poses(None, [1.0, 0.0, 0.0, -1.0])
    with pytest.raises(sg.InputError, match=r"joint f1_proximal = 3 is outside its limits"):
        barrett.link_poses_from_joints(np.eye(4), {"f1_proximal": 3.0})
    at_limit = [1.0, upper + 1e-12, upper, upper]
    assert barrett.joints(at_limit)["f1_proximal"] == upper
    by_joints = barrett.link_poses_from_joints(np.eye(4), barrett.joints(at_limit))
    by_dofs = barrett.link_poses(None, at_limit)
    for link, pose in by_dofs.items():
        np.testing.assert_allclose(by_joints[link], pose, atol=1e-12)
    # a missing joint whose limits exclude 0 sits at its nearer limit (0 would be refused)
    urdf, toml = _toy(tmp_path)
    urdf.write_text(urdf.read_text().replace('lower="0" upper="1.5"', 'lower="0.2" upper="1.5"'))
    toy = sg.Hand.from_urdf(urdf, spec=toml)
    np.testing.assert_allclose(
        toy.link_poses_from_joints(np.eye(4), {})["finger"], toy.link_poses(None, [0.2])["finger"]
    )


def test_prismatic_joints_need_limits(tmp_path):
    urdf, toml = _toy(tmp_path)
    text = urdf.read_text().replace('type="revolute"', 'type="prismatic"')
    urdf.write_text(text.replace('<limit lower="0" upper="1.5" effort="1" velocity="1"/>', ""))
    with pytest.raises(sg.HandError, match="prismatic joint 'j1' has no <limit>"):
        sg.Hand.from_urdf(urdf, spec=toml)


def test_a_dof_without_a_default_rests_at_zero_or_the_nearer_end(tmp_path):
    """joint = dof - 0.5 on a 0..1.5 joint: the DOF's range is 0.5..2, which 0 is not in."""
    offset = "offsets = { j1 = -0.5 }"
    for dof_line, rest in [(offset, 0.5), (offset + "\ndefault = 1.25", 1.25), ("", 0.0)]:
        urdf, toml = _toy(tmp_path, **_spec_with(dof_line=dof_line))
        hand = sg.Hand.from_urdf(urdf, spec=toml)
        assert hand.default_dofs.tolist() == [rest], dof_line
    urdf, toml = _toy(tmp_path, **_spec_with(dof_line=offset + "\ndefault = 0.2"))
    with pytest.raises(sg.HandError, match=r"default 0.2 lies outside its range \[0.5, 2\]"):
        sg.Hand.from_urdf(urdf, spec=toml)
