"""Grasps for other tools: a glTF scene (Blender, any glTF viewer) and a MuJoCo scene (MJCF).

* :func:`export_gltf` (``plan.export_gltf``): a binary glTF (.glb) with the object (node
  ``object``) and the ``k`` best grasps, one group node ``grasp_<rank>`` per grasp holding one
  node ``grasp_<rank>/<link>`` per hand link, placed at the link's pose in the object frame
  (the link's collision pieces are the node's mesh, in the link frame).
* :func:`grasp_to_mjcf` (``grasp.to_mjcf``): an MJCF file with the hand welded to the world at
  the grasp pose, its links as nested bodies with hinge joints (slide joints for prismatic
  ones) whose reference values are the grasp's joint values (so the model's initial
  configuration *is* the grasp), force-limited position servos that squeeze the closing joints
  (a hinge's torque limit is the DOF's fingertip force times the finger's reach, a slide's
  force limit the force itself; a slide's target lies ``SQUEEZE_OVERSHOOT * PRISMATIC_LEVER``
  metres past the grasp), the preshape joints (the Barrett spread)
  held by equality constraints, and the object as a free body of convex mesh pieces with
  gravity along −z of the object frame, like the shake test (:mod:`sqgrasp_rs.validate`).

Both write atomically (a temporary file in the target's folder, renamed over it).
"""

from __future__ import annotations

import warnings
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np
import trimesh

from . import _core
from ._arrays import as_count, as_path
from .errors import HandError, InputError, MeshError, PlanError
from .hand import Hand, as_hand, plan_hand
from .mesh import check_mesh
from .plan_io import atomic_write, check_writable
from .quality import is_flat

if TYPE_CHECKING:
    from .grasp import Grasp
    from .plan import GraspPlan

__all__ = [
    "HAND_COLOUR",
    "OBJECT_COLOUR",
    "export_gltf",
    "gltf_scene",
    "grasp_to_mjcf",
    "link_geometry",
    "mjcf_string",
    "object_pieces",
]

#: Colours (RGBA, 0-255) of the object and the hand in the exports and the viewer.
OBJECT_COLOUR = (216, 178, 110, 255)
HAND_COLOUR = (106, 90, 205, 255)
#: Reflected rotor inertia added to every hand joint in MuJoCo (kg m^2): keeps the stiff,
#: light finger servos stable at MuJoCo's 2 ms step (about 140 rad/s at 20 N m/rad).
JOINT_ARMATURE = 1e-3
#: The servos' stiffness makes the fingertip force limit bind at this fraction of the squeeze.
SERVO_SATURATION = 0.5
#: Servo damping as a fraction of the critical damping of the armature.
SERVO_DAMPING = 0.5
#: Most convex pieces asked of V-HACD for the object, and its voxel count (trimesh's default
#: of 400 000 takes tens of seconds on a sample object; 50 000 about 2 s).
MAX_PIECES = 16
#: The object mass of the MuJoCo scene: the shake test's (kg).
DEFAULT_MASS: float = _core.ShakeOptions().mass
#: The shake test's gravity in the object frame (m/s²), the exported scene's by default.
DEFAULT_GRAVITY: tuple[float, ...] = tuple(_core.ShakeOptions().gravity)
VHACD_RESOLUTION = 50_000
#: MuJoCo's own defaults for a geom's torsional and rolling friction (its ``friction``
#: attribute is "sliding torsional rolling"); the exports set only the sliding coefficient.
MUJOCO_TORSIONAL_FRICTION = 0.005
MUJOCO_ROLLING_FRICTION = 0.0001


def _set_friction(geom: ET.Element, friction: float) -> None:
    geom.set(
        "friction",
        f"{friction:.17g} {MUJOCO_TORSIONAL_FRICTION:g} {MUJOCO_ROLLING_FRICTION:g}",
    )


def _atomic_write(path: Path, data: bytes) -> Path:
    """Write ``data`` atomically (see :func:`sqgrasp_rs.plan_io.atomic_write`)."""
    with atomic_write(path, "wb") as f:
        f.write(data)
    return Path(path)


def _check_mesh(mesh: Any) -> trimesh.Trimesh:
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise MeshError("the export needs the object as a non-empty trimesh.Trimesh")
    check_mesh(mesh, "the object mesh")
    return mesh


def check_grasp(hand: Hand, grasp: Grasp) -> None:
    """HandError unless ``grasp`` has a value for every joint of ``hand``."""
    as_hand(hand, default=False)
    missing = sorted(set(hand.joint_names) - set(grasp.joints))
    if missing:
        raise HandError(
            f"the grasp has no values for joints {missing} of hand {hand.name!r}: was it "
            "planned with another hand?"
        )


def join(meshes: Sequence[trimesh.Trimesh]) -> trimesh.Trimesh:
    """One trimesh of several (an empty one of none)."""
    if not meshes:
        return trimesh.Trimesh()
    out = trimesh.util.concatenate(list(meshes))
    assert isinstance(out, trimesh.Trimesh)
    return out


def link_geometry(hand: Hand) -> dict[str, trimesh.Trimesh | None]:
    """Link name -> its collision pieces as one trimesh in the link frame (None: no pieces)."""
    out: dict[str, trimesh.Trimesh | None] = {}
    for link in hand.link_names:
        pieces = [shape.to_trimesh() for shape in hand.collision_shapes.get(link, [])]
        out[link] = join(pieces) if pieces else None
    return out


def _material(name: str, colour: Sequence[int]) -> Any:
    from trimesh.visual.material import PBRMaterial

    return trimesh.visual.TextureVisuals(
        material=PBRMaterial(
            name=name, baseColorFactor=list(colour), metallicFactor=0.0, roughnessFactor=0.8
        )
    )


def gltf_scene(
    plan: GraspPlan, mesh: trimesh.Trimesh, k: int = 10, hand: Hand | None = None
) -> trimesh.Scene:
    """The scene :func:`export_gltf` writes: node ``object``, and per grasp of rank r (1 = the
    best ε) a node ``grasp_<r>`` holding ``grasp_<r>/<link>`` for every link of the hand."""
    mesh = _check_mesh(mesh)
    k = as_count(k, "k")
    if k < 1:
        raise InputError(f"k must be at least 1, got {k}")
    if not plan.grasps:
        raise PlanError("the plan holds no grasp to export")
    hand = plan_hand(hand, plan.hand_name)
    scene = trimesh.Scene()
    obj = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    obj.visual = _material("object", OBJECT_COLOUR)
    scene.geometry["object"] = obj
    base = scene.graph.base_frame
    scene.graph.update(frame_from=base, frame_to="object", matrix=np.eye(4), geometry="object")
    geometry = link_geometry(hand)
    for link, geom in geometry.items():
        if geom is not None:
            geom.visual = _material("hand", HAND_COLOUR)
            scene.geometry[f"hand/{link}"] = geom
    for rank, g in enumerate(plan.grasps[:k], 1):
        check_grasp(hand, g)
        group = f"grasp_{rank}"
        scene.graph.update(frame_from=base, frame_to=group, matrix=np.eye(4))
        poses = hand.link_poses_from_joints(g.pose, g.joints)
        for link in hand.link_names:
            has_mesh = geometry[link] is not None
            scene.graph.update(
                frame_from=group,
                frame_to=f"{group}/{link}",
                matrix=poses[link],
                geometry=f"hand/{link}" if has_mesh else None,
            )
    return scene


def export_gltf(
    plan: GraspPlan,
    path: str | Path,
    mesh: trimesh.Trimesh,
    k: int = 10,
    hand: Hand | None = None,
) -> Path:
    """Write the object and the ``k`` best grasps' posed hands as a binary glTF (see
    :func:`gltf_scene` for the node names). ``hand`` defaults to the plan's shipped hand
    (else the Barrett)."""
    path = as_path(path, "path")
    if path.suffix.lower() != ".glb":
        raise InputError(f"{path}: the glTF export writes binary glTF; name the file *.glb")
    check_writable(path)  # before the scene is built
    data = gltf_scene(plan, mesh, k, hand).export(file_type="glb")
    return _atomic_write(path, data)


# -- MuJoCo -------------------------------------------------------------------------------


def object_pieces(mesh: trimesh.Trimesh, max_pieces: int = MAX_PIECES) -> list[trimesh.Trimesh]:
    """Convex pieces of the object for a physics engine: trimesh's V-HACD decomposition when
    the optional ``vhacdx`` package is installed and the mesh is watertight, else the convex
    hull of the whole mesh (with a warning: concavities are filled)."""
    mesh = _check_mesh(mesh)
    if as_count(max_pieces, "max_pieces") < 1:
        raise InputError(f"max_pieces must be at least 1, got {max_pieces}")
    if mesh.is_watertight:
        try:
            parts = trimesh.decomposition.convex_decomposition(
                mesh, maxConvexHulls=int(max_pieces), resolution=VHACD_RESOLUTION
            )
        except ImportError:
            parts = []
        pieces = [trimesh.Trimesh(**p).convex_hull for p in parts]
        pieces = [p for p in pieces if p.volume > 0]
        if pieces:
            return pieces
    warnings.warn(
        "no convex decomposition (pip install vhacdx, and a watertight mesh): the object is "
        "its convex hull in the MuJoCo scene",
        stacklevel=2,
    )
    return [mesh.convex_hull]


def _num(values: Any) -> str:
    return " ".join(f"{float(v):.17g}" for v in np.ravel(values))


def _quat(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix."""
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(rotation).as_quat()
    return np.array([w, x, y, z])


def _place(element: ET.Element, transform: np.ndarray) -> None:
    element.set("pos", _num(transform[:3, 3]))
    element.set("quat", _num(_quat(transform[:3, :3])))


def _geom(
    body: ET.Element, asset: ET.Element, name: str, shape: Any, colour: str, friction: float
) -> None:
    g = ET.SubElement(body, "geom", name=name, rgba=colour, contype="1", conaffinity="2")
    _set_friction(g, friction)
    if shape.kind == "box":
        g.set("type", "box")
        g.set("size", _num(np.asarray(shape.params) / 2))
    elif shape.kind == "cylinder":
        g.set("type", "cylinder")
        g.set("size", _num([shape.params[0], shape.params[1] / 2]))
    elif shape.kind == "sphere":
        g.set("type", "sphere")
        g.set("size", _num(shape.params[:1]))
    else:
        ET.SubElement(asset, "mesh", name=name, vertex=_num(shape.vertices))
        g.set("type", "mesh")
        g.set("mesh", name)
    _place(g, np.asarray(shape.origin, dtype=float))


def _reach(hand: Hand, poses: dict[str, np.ndarray], joint: Any, below: set[str]) -> float:
    """Largest distance from the joint's axis line to a collision vertex of the links it moves."""
    frame = poses[joint.child]
    axis = frame[:3, :3] @ (joint.axis / np.linalg.norm(joint.axis))
    reach = 0.0
    for link in below:
        for shape in hand.collision_shapes.get(link, []):
            m = shape.to_trimesh()
            m.apply_transform(poses[link])
            d = m.vertices - frame[:3, 3]
            reach = max(reach, float(np.max(np.linalg.norm(np.cross(d, axis), axis=1))))
    return reach


def _subtree(children: dict[str, list[tuple[Any, str]]], link: str) -> set[str]:
    out, stack = set(), [link]
    while stack:
        here = stack.pop()
        out.add(here)
        stack.extend(child for _, child in children.get(here, []))
    return out


def _hand_tree(hand: Hand) -> dict[str, list[tuple[Any, str]]]:
    """Link -> [(joint, next link)] walking the URDF joints outwards from the palm (a joint
    may be walked child to parent when the palm is not the URDF root)."""
    edges: dict[str, list[tuple[Any, str]]] = {}
    for j in hand.joint_specs:
        edges.setdefault(j.parent, []).append((j, j.child))
        edges.setdefault(j.child, []).append((j, j.parent))
    tree: dict[str, list[tuple[Any, str]]] = {}
    seen, stack = {hand.palm_link}, [hand.palm_link]
    while stack:
        link = stack.pop()
        for joint, other in edges.get(link, []):
            if other not in seen:
                seen.add(other)
                tree.setdefault(link, []).append((joint, other))
                stack.append(other)
    return tree


def _overshoot(kind: str) -> float:
    """How far a closing joint's servo aims past the grasp: an angle, or for a slide a length."""
    from .validate import PRISMATIC_LEVER, SQUEEZE_OVERSHOOT

    return SQUEEZE_OVERSHOOT * (PRISMATIC_LEVER if kind == "prismatic" else 1.0)


def _armature(kind: str) -> float:
    """The joint's reflected inertia: :data:`JOINT_ARMATURE`, for a slide the same rotor seen
    through the 5 cm lever of its overshoot (kg)."""
    from .validate import PRISMATIC_LEVER

    return JOINT_ARMATURE / (PRISMATIC_LEVER**2 if kind == "prismatic" else 1.0)


def _servo(hand: Hand, grasp: Grasp) -> dict[str, tuple[float, float]]:
    """Closing joint -> (servo target, fingertip force); preshape joints are not in it."""
    kinds = {j.name: j.kind for j in hand.joint_specs}
    out = {}
    for dof in hand.dofs:
        if not dof.closes:
            continue
        for joint, ratio in dof.joints.items():
            target = grasp.joints[joint] + np.sign(ratio) * _overshoot(kinds[joint])
            out[joint] = (target, dof.force)
    return out


def _hand_bodies(
    hand: Hand,
    grasp: Grasp,
    friction: float,
    world: ET.Element,
    asset: ET.Element,
    act: ET.Element,
    eq: ET.Element,
) -> None:
    poses = hand.link_poses_from_joints(grasp.pose, grasp.joints)
    tree = _hand_tree(hand)
    servo = _servo(hand, grasp)
    colour = _num(np.asarray(HAND_COLOUR) / 255)

    def body(parent: ET.Element, link: str, via: Any) -> None:
        el = ET.SubElement(parent, "body", name=link)
        _place(el, poses[link] if via is None else np.linalg.inv(poses[via[1]]) @ poses[link])
        if via is not None and via[0].kind != "fixed":
            joint = via[0]
            # The axis line in this body's frame; walked parent-ward it turns the other way.
            direction = 1.0 if joint.child == link else -1.0
            frame = poses[joint.child]
            axis = frame[:3, :3] @ joint.axis
            inv = np.linalg.inv(poses[link])
            kind = "slide" if joint.kind == "prismatic" else "hinge"
            j = ET.SubElement(el, "joint", name=joint.name, type=kind)
            j.set("pos", _num((inv @ np.append(frame[:3, 3], 1.0))[:3]))
            j.set("axis", _num(direction * (inv[:3, :3] @ axis)))
            j.set("ref", f"{grasp.joints[joint.name]:.17g}")
            j.set("range", _num(joint.limits))
            j.set("armature", f"{_armature(joint.kind):.17g}")
            _joint_drive(joint, link)
        for k, shape in enumerate(hand.collision_shapes.get(link, [])):
            _geom(el, asset, f"{link}/{k}", shape, colour, friction)
        for joint, child in tree.get(link, []):
            body(el, child, (joint, link))

    def _joint_drive(joint: Any, link: str) -> None:
        q = grasp.joints[joint.name]
        if joint.name not in servo:
            ET.SubElement(eq, "joint", joint1=joint.name, polycoef=_num([q, 0, 0, 0, 0]))
            return
        target, force = servo[joint.name]
        if joint.kind == "prismatic":  # a slide's motor force is the fingertip force
            limit = force
        else:  # a hinge's torque: the fingertip force at the finger's reach
            limit = force * max(_reach(hand, poses, joint, _subtree(tree, link)), 1e-3)
        kp = limit / (SERVO_SATURATION * _overshoot(joint.kind))
        kv = SERVO_DAMPING * 2 * np.sqrt(kp * _armature(joint.kind))
        ET.SubElement(
            act,
            "general",
            name=joint.name,
            joint=joint.name,
            gaintype="fixed",
            biastype="affine",
            gainprm=_num([kp]),
            biasprm=_num([kp * target, -kp, -kv]),
            ctrllimited="true",
            ctrlrange="-1 1",
            forcelimited="true",
            forcerange=_num([-limit, limit]),
        )

    body(world, hand.palm_link, None)


def _object_body(
    mesh: trimesh.Trimesh, world: ET.Element, asset: ET.Element, mass: float, friction: float
) -> None:
    solid = mesh if mesh.is_watertight and mesh.volume > 0 else mesh.convex_hull
    el = ET.SubElement(world, "body", name="object")
    ET.SubElement(el, "freejoint", name="object")
    inertia = np.asarray(solid.moment_inertia) * (mass / solid.mass)
    ET.SubElement(
        el,
        "inertial",
        pos=_num(solid.center_mass),
        mass=f"{mass:.17g}",
        fullinertia=_num(inertia[[0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2]]),
    )
    colour = _num(np.asarray(OBJECT_COLOUR) / 255)
    for k, piece in enumerate(object_pieces(mesh)):
        name = f"object/{k}"
        ET.SubElement(asset, "mesh", name=name, vertex=_num(piece.vertices))
        g = ET.SubElement(el, "geom", name=name, type="mesh", mesh=name, rgba=colour)
        g.set("contype", "2")
        g.set("conaffinity", "1")
        _set_friction(g, friction)
        g.set("mass", "0")


def mjcf_string(
    grasp: Grasp,
    hand: Hand,
    mesh: trimesh.Trimesh,
    mass: float = DEFAULT_MASS,
    friction: float | None = None,
    gravity: Sequence[float] = DEFAULT_GRAVITY,
) -> str:
    """The MJCF text :func:`grasp_to_mjcf` writes."""
    hand = as_hand(hand, default=False)
    mesh = _check_mesh(mesh)
    if is_flat(mesh):
        raise MeshError(
            "a MuJoCo scene needs a solid object (its mass and inertia); the mesh is flat"
        )
    check_grasp(hand, grasp)
    # The scene is the shake test's, so its object and contacts take the shake test's ranges
    # (mass 0.1 g to 1 t, friction finite and >= 0, gravity up to 1000 m/s²), checked there.
    protocol = _core.ShakeOptions(mass=mass, friction=friction, gravity=cast(Any, gravity))
    if "object" in hand.link_names:
        raise HandError("the hand has a link named 'object', the name of the object's body")
    mass, gravity = protocol.mass, protocol.gravity
    mu = hand.friction if protocol.friction is None else protocol.friction
    root = ET.Element("mujoco", model=f"{hand.name} grasp")
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    ET.SubElement(
        root,
        "option",
        timestep="0.002",
        gravity=_num(gravity),
        integrator="implicitfast",
        cone="elliptic",
        impratio="10",
    )
    asset = ET.SubElement(root, "asset")
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "light", pos="0 0 1.5", dir="0 0 -1", directional="true")
    act, eq = ET.Element("actuator"), ET.Element("equality")
    _hand_bodies(hand, grasp, mu, world, asset, act, eq)
    _object_body(mesh, world, asset, float(mass), mu)
    for extra in (act, eq):
        if len(extra):
            root.append(extra)
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"


def grasp_to_mjcf(
    grasp: Grasp,
    hand: Hand,
    mesh: trimesh.Trimesh,
    path: str | Path,
    mass: float = DEFAULT_MASS,
    friction: float | None = None,
) -> Path:
    """Write a MuJoCo scene of ``grasp`` (see the module doc): load it with
    ``mujoco.MjModel.from_xml_path(path)``; its initial configuration is the grasp, and
    ``ctrl = 0`` keeps the fingers squeezing. ``friction`` defaults to the hand's."""
    path = as_path(path, "path")
    check_writable(path)  # before the scene is built (0.4 s on a sample)
    text = mjcf_string(grasp, hand, mesh, mass, friction)
    return _atomic_write(path, text.encode())
