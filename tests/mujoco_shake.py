"""An independent MuJoCo implementation of the shake test (the oracle of the rapier one).

The same scene built from its sources, not from the Rust core: the hand's kinematic tree from
its URDF (yourdfpy), the collision pieces of ``Hand.collision_shapes`` as MuJoCo geoms, the
object's convex pieces as mesh geoms with the mesh's own mass properties (trimesh); the same
protocol (squeeze 0.25 s without gravity, gravity 0.5 s, one 2 Hz ±2 cm stroke along x, y, z,
one ±0.25 rad turn about the seeded axis), but in the world frame: the palm is a heavy body on
three slides and a hinge whose positions and velocities are prescribed every step. The closing
joints carry position actuators with the same target, gain, damping and torque limit as the
rapier motors; joints that hold a preshape have no joint at all. MuJoCo settings of issue 15
(Newton solver, elliptic friction cones, impratio 10) with the implicitfast integrator, at
0.25 ms rather than the issue's 0.5 ms (see ``TIMESTEP``).
"""

from __future__ import annotations

from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

import mujoco
import numpy as np
import trimesh
import yourdfpy
from scipy.spatial.transform import Rotation

from sqgrasp_rs.hand import BARRETT_URDF
from sqgrasp_rs.validate import ShakeOptions

#: The oracle's own verdicts converge here: over the 32 planned grasps of the tests, 31 keep
#: their verdict at 0.125 ms (median slip change 0.2 mm), against 30 between 0.5 and 0.25 ms
#: (0.5 mm). The two flask grasps that change between 0.5 and 0.25 ms start with the thumb
#: about 3 mm inside a convex piece (V-HACD pieces stand out of the mesh), and how hard it is
#: pushed out depends on the step.
TIMESTEP = 2.5e-4
SQUEEZE_TIME, GRAVITY_TIME = 0.25, 0.5
AMPLITUDE, FREQUENCY, TURN = 0.02, 2.0, 0.25
SLIP_TOLERANCE, ROTATION_TOLERANCE = 0.02, 0.35
OVERSHOOT = 0.1
#: The hand's motor and mass settings of the rapier test, read from its options so that the
#: two scenes stay the same.
_SOLVER = ShakeOptions().solver
SATURATION, DAMPING_TIME = _SOLVER["motor_saturation"], _SOLVER["motor_damping_time"]
LINK_DENSITY = _SOLVER["link_density"]
#: The servos' damping (kv, against light finger links) integrated implicitly, as MuJoCo advises
#: for velocity-dependent actuators. With the default explicit Euler the verdicts were not
#: converged in the step: at 0.25 ms, 2 of 5 disputed squeeze-only runs changed (0 of 5 with
#: implicitfast), and over 16 planned grasps the median slip moved 0.21 mm (0.034 mm).
INTEGRATOR = "implicitfast"
#: The palm is moved by hand: heavy enough that the fingers' reactions do not move it.
PALM_MASS = 1e3
#: Contact time constant and damping ratio (MuJoCo default 0.02 s: too soft for a 20 N squeeze).
SOLREF = (0.004, 1.0)
#: Contacts are found this far before touching (rapier's prediction distance, 2 mm) but push
#: only once the surfaces touch. MuJoCo 4 sums the two geoms' margins and gaps, detects a pair
#: within margin + gap and pushes it apart to the margin: so each geom gets no margin and half
#: of this as its gap. (With a 2 mm margin on each geom, as before, the fingers held the object
#: 4 mm off its surface and started 4 mm "inside" it, and the kick of that cushion lost three
#: planned grasps under the squeeze alone.)
DETECTION_DISTANCE = 0.002
GEOM_MARGIN, GEOM_GAP = 0.0, DETECTION_DISTANCE / 2


@dataclass
class Outcome:
    held: bool
    slip: float
    rotation: float


def _pos_quat(m: np.ndarray) -> str:
    q = Rotation.from_matrix(m[:3, :3]).as_quat()  # x, y, z, w
    return f'pos="{_vec(m[:3, 3])}" quat="{_vec([q[3], q[0], q[1], q[2]])}"'


def _vec(v) -> str:
    return " ".join(repr(float(x)) for x in v)


def _axis_turn(axis: np.ndarray, angle: float) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = Rotation.from_rotvec(np.asarray(axis, float) * angle).as_matrix()
    return m


def _hand_geoms(hand, link: str, assets: list[str]) -> list[str]:
    out = []
    for k, s in enumerate(hand.collision_shapes[link]):
        common = f'{_pos_quat(s.origin)} contype="1" conaffinity="2" density="{LINK_DENSITY}"'
        if s.kind == "box":
            out.append(f'<geom type="box" size="{_vec(np.array(s.params) / 2)}" {common}/>')
        elif s.kind == "cylinder":
            r, length = s.params
            out.append(f'<geom type="cylinder" size="{_vec([r, length / 2])}" {common}/>')
        elif s.kind == "sphere":
            out.append(f'<geom type="sphere" size="{_vec(s.params[:1])}" {common}/>')
        else:
            name = f"hand_{link}_{k}"
            assets.append(f'<mesh name="{name}" vertex="{_vec(np.ravel(s.vertices))}"/>')
            out.append(f'<geom type="mesh" mesh="{name}" {common}/>')
    return out


def _hand_xml(hand, urdf, joints: dict[str, float], closing: dict, assets: list[str]) -> str:
    """The links below the palm as nested bodies; closing joints are hinges, the rest welded at
    their grasp angle into the child's frame."""
    children: dict[str, list] = {}
    for j in urdf.robot.joints:
        children.setdefault(j.parent, []).append(j)

    def body(link: str) -> str:
        parts = _hand_geoms(hand, link, assets)
        for j in children.get(link, []):
            origin = np.eye(4) if j.origin is None else np.asarray(j.origin, float)
            axis = np.array([1.0, 0, 0] if j.axis is None else j.axis, float)
            inner = ""
            if j.name in closing:
                lo, hi = j.limit.lower, j.limit.upper
                inner = (
                    f'<joint name="{j.name}" type="hinge" axis="{_vec(axis)}" '
                    f'range="{_vec([lo, hi])}" limited="true"/>'
                )
            elif j.type != "fixed":
                origin = origin @ _axis_turn(axis, joints[j.name])
            parts.append(
                f"<body name={quoteattr(j.child)} {_pos_quat(origin)}>{inner}{body(j.child)}</body>"
            )
        return "".join(parts)

    return body(hand.palm_link)


def _object_xml(mesh: trimesh.Trimesh, hulls: list[np.ndarray], mass: float, assets) -> str:
    pieces = [trimesh.Trimesh(h).convex_hull for h in hulls]
    solid = mesh if mesh.is_volume else trimesh.util.concatenate(pieces)
    com = solid.center_mass
    inertia = solid.moment_inertia * (mass / solid.mass)  # about the centre of mass
    geoms = []
    for k, h in enumerate(hulls):
        assets.append(f'<mesh name="piece{k}" vertex="{_vec(np.ravel(h))}"/>')
        geoms.append(f'<geom type="mesh" mesh="piece{k}" contype="2" conaffinity="1"/>')
    full = _vec([inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2],
                 inertia[1, 2]])  # fmt: skip
    return (
        f'<body name="object"><freejoint/><inertial pos="{_vec(com)}" mass="{float(mass)!r}" '
        f'fullinertia="{full}"/>{"".join(geoms)}</body>'
    )


def build(hand, mesh, hulls, pose, joints, axis, friction, mass, urdf_path=BARRETT_URDF):
    """The MuJoCo model and data of one grasp (palm at ``pose``, object frame = world)."""
    urdf = yourdfpy.URDF.load(
        str(urdf_path), build_scene_graph=False, load_meshes=False, load_collision_meshes=False
    )
    closing = {}
    for d in hand.dofs:
        if d.closes:
            closing.update({name: np.sign(r) for name, r in d.joints.items()})
    assets: list[str] = []
    fingers = _hand_xml(hand, urdf, joints, closing, assets)
    obj = _object_xml(mesh, hulls, mass, assets)
    r_palm = pose[:3, :3]
    slides = "".join(
        f'<joint name="palm_{k}" type="slide" axis="{_vec(r_palm.T @ np.eye(3)[k])}"/>'
        for k in range(3)
    )
    hinge = f'<joint name="palm_turn" type="hinge" axis="{_vec(r_palm.T @ axis)}"/>'
    actuators = "".join(
        f'<position joint="{name}" kp="1" kv="0" forcelimited="true" forcerange="-1 1"/>'
        for name in closing
    )
    xml = f"""<mujoco><compiler angle="radian" autolimits="true"/>
<option timestep="{TIMESTEP}" integrator="{INTEGRATOR}" solver="Newton" cone="elliptic"
impratio="10" gravity="0 0 0"/>
<default><geom friction="{float(friction)!r} 0.005 0.0001" condim="3" solref="{SOLREF[0]} {SOLREF[1]}"
margin="{GEOM_MARGIN}" gap="{GEOM_GAP}"/></default>
<asset>{"".join(assets)}</asset>
<worldbody>
<body name="palm" {_pos_quat(pose)} gravcomp="1">{slides}{hinge}
<inertial pos="0 0 0" mass="{PALM_MASS}" diaginertia="10 10 10"/>{fingers}</body>
{obj}
</worldbody>
<actuator>{actuators}</actuator>
</mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    for name in closing:
        data.qpos[model.joint(name).qposadr[0]] = joints[name]
    mujoco.mj_forward(model, data)
    _set_motors(model, data, hand, joints, closing)
    return model, data


def _reach(model, data, joint_id: int) -> float:
    """Largest distance from the joint's axis of a corner of any geom the joint moves."""
    anchor, axis = data.xanchor[joint_id], data.xaxis[joint_id]
    body = model.jnt_bodyid[joint_id]
    moved = {b for b in range(model.nbody) if _descends(model, b, body)}
    reach = 1e-3
    for g in range(model.ngeom):
        if model.geom_bodyid[g] not in moved:
            continue
        size, rot, centre = model.geom_size[g], data.geom_xmat[g].reshape(3, 3), data.geom_xpos[g]
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
            local = np.array(np.meshgrid(*[[-s, s] for s in size])).reshape(3, -1).T
        elif model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH:
            a, n = (
                model.mesh_vertadr[model.geom_dataid[g]],
                model.mesh_vertnum[model.geom_dataid[g]],
            )
            local = model.mesh_vert[a : a + n]
        else:
            local = np.array([[s1, s2, s3] for s1 in (-1, 1) for s2 in (-1, 1) for s3 in (-1, 1)])
            local = local * np.array([size[0], size[0], size[1] or size[0]])
        points = centre + local @ rot.T
        r = points - anchor
        reach = max(reach, float(np.max(np.linalg.norm(r - np.outer(r @ axis, axis), axis=1))))
    return reach


def _descends(model, b: int, ancestor: int) -> bool:
    while b > 0:
        if b == ancestor:
            return True
        b = model.body_parentid[b]
    return False


def _set_motors(model, data, hand, joints, closing):
    force = {name: d.force for d in hand.dofs if d.closes for name in d.joints}
    for a, name in enumerate(closing):
        j = model.joint(name).id
        torque = force[name] * _reach(model, data, j)
        kp = torque / (SATURATION * OVERSHOOT)
        lo, hi = model.jnt_range[j]
        model.actuator_gainprm[a, 0] = kp
        model.actuator_biasprm[a, 1:3] = (-kp, -DAMPING_TIME * kp)
        model.actuator_forcerange[a] = (-torque, torque)
        model.actuator_ctrlrange[a] = (lo, hi)
        data.ctrl[a] = np.clip(joints[name] + OVERSHOOT * closing[name], lo, hi)


def _palm_motion(t: float) -> tuple[np.ndarray, np.ndarray]:
    """Slide positions (3) + hinge angle, and their rates, ``t`` s into the shake."""
    q, v = np.zeros(4), np.zeros(4)
    w = 2 * np.pi * FREQUENCY
    cycle = min(int(t * FREQUENCY), 3)
    phase = w * (t - cycle / FREQUENCY)
    size = TURN if cycle == 3 else AMPLITUDE
    q[cycle] = size * (1 - np.cos(phase))
    v[cycle] = size * w * np.sin(phase)
    return q, v


def shake(hand, mesh, hulls, grasp, axis, *, friction=1.0, mass=0.2, load=True) -> Outcome:
    """The MuJoCo shake test of one grasp (``load=False``: the squeeze alone)."""
    pose = np.asarray(grasp.pose, float)
    model, data = build(hand, mesh, hulls, pose, grasp.joints, np.asarray(axis), friction, mass)
    palm_q = [model.joint(f"palm_{k}").qposadr[0] for k in range(3)]
    palm_q.append(model.joint("palm_turn").qposadr[0])
    palm_v = [model.joint(f"palm_{k}").dofadr[0] for k in range(3)]
    palm_v.append(model.joint("palm_turn").dofadr[0])
    palm_id, obj_id = model.body("palm").id, model.body("object").id
    duration = SQUEEZE_TIME + GRAVITY_TIME + 4 / FREQUENCY

    def in_palm():
        rp, ro = data.xmat[palm_id].reshape(3, 3), data.xmat[obj_id].reshape(3, 3)
        return rp.T @ (data.xipos[obj_id] - data.xpos[palm_id]), rp.T @ ro

    c0, r0 = in_palm()
    slip = rotation = 0.0
    held = True
    shake_start = SQUEEZE_TIME + GRAVITY_TIME
    for step in range(int(np.ceil(duration / TIMESTEP))):
        t = step * TIMESTEP  # the start of this step
        gravity_on = load and t >= SQUEEZE_TIME
        model.opt.gravity[:] = (0.0, 0.0, -9.81) if gravity_on else (0.0, 0.0, 0.0)
        if load and t >= shake_start:
            # Positions at the start of the step, rates at its middle.
            data.qpos[palm_q] = _palm_motion(t - shake_start)[0]
            data.qvel[palm_v] = _palm_motion(t + 0.5 * TIMESTEP - shake_start)[1]
        else:
            data.qpos[palm_q], data.qvel[palm_v] = 0.0, 0.0
        mujoco.mj_step(model, data)
        c, r = in_palm()
        s = float(np.linalg.norm(c - c0))
        a = float(Rotation.from_matrix(r @ r0.T).magnitude())
        slip, rotation = max(slip, s), max(rotation, a)
        if s > SLIP_TOLERANCE or a > ROTATION_TOLERANCE:
            held = False
            if s > 5 * SLIP_TOLERANCE:
                break
    return Outcome(held, slip, rotation)
