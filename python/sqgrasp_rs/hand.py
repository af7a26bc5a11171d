"""Hand descriptions: a URDF for links, joints, limits and geometry, plus a TOML grasp spec for
what URDF cannot say.

Grasp spec format (TOML)::

    [hand]
    name = "My hand"            # optional, defaults to the URDF robot name
    urdf = "hand.urdf"          # optional: the URDF next to the spec (or pass it to from_urdf)
    palm_link = "palm"          # the link whose frame is the hand pose (the palm frame)
    approach = [0, 0, 1]        # approach direction in the palm frame (palm first)
    thumb = [0, 1, 0]           # thumb reference direction in the palm frame (a gripper's
                                #   closing axis)
    friction = 1.0              # contact friction of the fingers (DEFAULT_FRICTION if absent)
    torsion = 0.0               # soft-finger torsional friction radius (m); 0: point contacts

    [packages]                  # optional: package:// names -> folders (relative to the spec)
    bhand_model = ".."

    [[dof]]                     # one table per degree of freedom, in order
    name = "f1"
    joints = { f1_proximal = 1.0, f1_distal = 0.333 }   # joint -> ratio
    offsets = { f1_proximal = 0.0 }   # optional: joint -> offset (q = ratio * dof + offset)
    closes = true               # advances while grasping (false: holds a preshape)
    breakaway = true            # a contact on an earlier link stops only that joint
    default = 0.0               # preshape / open value, within the DOF's range (absent: 0,
                                #   or the nearer end of the range)
    preshapes = [0.0, 1.571]    # optional, a DOF that does not close: further preshape values
                                #   the planner tries (PlanOptions.preshapes; within the limits)
    force = 20.0                # fingertip force limit in newtons (the shake test's motors;
                                #   DEFAULT_FINGER_FORCE if absent)

A key the tables do not have (``frction = 0.2``) is a :class:`HandError` that names it and the
nearest key (:data:`SPEC_KEYS`).

Joints are revolute, continuous, prismatic (limits in metres, moving along ``axis``) or fixed;
revolute and prismatic joints need a ``<limit>``. Joint limits come from the URDF; negative
ratios handle joints whose limits have the opposite sign (a mirrored finger), or a closing DOF
that decreases its joint (a gripper whose joint value is the opening).

URDF ``<mimic joint="leader" multiplier="m" offset="o"/>`` couples a follower to its leader
(q = m * q_leader + o): the follower joins every DOF that drives its leader, with ratio
m * (the leader's ratio) and offset m * (the leader's offset) + o (chains of mimics resolved).
A spec names only leader joints; naming a follower, a mimic of an unknown joint and a cycle of
mimics are errors. A joint no DOF drives, a follower of such a joint included, stays at 0.

A link without ``<collision>`` elements uses the convex hulls of its ``<visual>`` geometry
instead, with one :class:`HandWarning` per hand listing those links.

With no spec, ``Hand.from_urdf(urdf)`` infers one (:func:`infer_spec`): the palm is the URDF's
root link; every movable joint that is not a mimic is a DOF (with its mimic followers), friction
``DEFAULT_FRICTION``, no torsion, force the leader's ``<limit effort>`` (else
``DEFAULT_FINGER_FORCE``); a revolute DOF holds its rest (0, or the
nearer end of its range) and does not close; a prismatic DOF closes towards the end of its range
where the collision pieces its joints move are closer together (pieces of different moving
joints to each other; for a single moving joint, to the rest of the hand), measured by forward
kinematics at both limits, and its value is the distance from the open end (ratio +-1 and an
offset, default 0 = open). The thumb is the first prismatic DOF's axis in the palm frame, the
approach the direction from the palm origin to the centre of that DOF's moving pieces at the
open end, made perpendicular to the thumb. A hand with no prismatic joint needs a spec.

Errors name the file and the element and raise :class:`HandError`.
"""

from __future__ import annotations

import difflib
import os
import sys
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from . import _core
from ._arrays import as_float_array, as_path, as_pose, as_real, check_file
from .errors import HandError, HandWarning, InputError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = [
    "BARRETT_SPEC",
    "BARRETT_URDF",
    "SHIPPED_HANDS",
    "Hand",
    "as_hand",
    "infer_spec",
    "load_hand",
    "plan_hand",
]

HANDS_DIR = Path(__file__).resolve().parent / "hands"
#: The hands shipped with the package: hands/<name>.urdf and hands/<name>.toml.
SHIPPED_HANDS = ("barrett_bh8_280", "franka_hand", "robotiq_2f85")
#: Other names of shipped hands (the CLI's historical ``--hand barrett``).
HAND_ALIASES = {"barrett": "barrett_bh8_280"}
BARRETT_URDF = HANDS_DIR / "barrett_bh8_280.urdf"
BARRETT_SPEC = HANDS_DIR / "barrett_bh8_280.toml"
#: Fingertip force limit when a spec gives none: the Barrett's finger load limit (about 2 kg,
#: 20 N per finger; reference/barrett-bh8-280.md), the core's constant.
DEFAULT_FINGER_FORCE: float = _core.DEFAULT_FINGER_FORCE
#: Joint types of a URDF and the core's kind for each.
JOINT_KINDS = {
    "revolute": "revolute",
    "continuous": "revolute",
    "prismatic": "prismatic",
    "fixed": "fixed",
}


@dataclass(frozen=True)
class CollisionShape:
    """One collision piece of a link, in the link frame: ``kind`` is box (size), cylinder
    (radius, length along z), sphere (radius) or mesh (vertices of its convex hull)."""

    kind: str
    origin: np.ndarray
    params: tuple[float, ...] = ()
    vertices: np.ndarray | None = None

    def to_trimesh(self) -> Any:
        """The piece as a trimesh in its link's frame (its ``origin`` applied)."""
        import trimesh

        if self.kind == "box":
            m = trimesh.creation.box(extents=self.params)
        elif self.kind == "cylinder":
            m = trimesh.creation.cylinder(radius=self.params[0], height=self.params[1])
        elif self.kind == "sphere":
            m = trimesh.creation.icosphere(radius=self.params[0], subdivisions=2)
        else:
            m = trimesh.Trimesh(self.vertices).convex_hull
        m.apply_transform(self.origin)
        return m

    @property
    def centre(self) -> np.ndarray:
        """The piece's centre in its link's frame (a mesh piece: its vertices' mean)."""
        local = np.zeros(3) if self.vertices is None else np.mean(self.vertices, axis=0)
        return self.origin[:3, :3] @ local + self.origin[:3, 3]


@dataclass(frozen=True)
class JointSpec:
    """One URDF joint as the core's model has it: ``kind`` is revolute, prismatic or fixed;
    ``origin`` places the child link in the parent link's frame at joint value 0; ``axis`` (in
    the child frame) is the rotation axis or, for a prismatic joint, the direction of travel
    (limits in metres); ``mimic`` is the URDF ``<mimic>`` (leader, multiplier, offset)."""

    name: str
    kind: str
    parent: str
    child: str
    origin: np.ndarray
    axis: np.ndarray
    limits: tuple[float, float]
    effort: float | None = None
    mimic: tuple[str, float, float] | None = None


@dataclass(frozen=True)
class DofSpec:
    """One DOF: joint -> ratio and joint -> offset (q = ratio * dof + offset; missing offsets
    are 0). In :attr:`Hand.dofs` the joints include the mimic followers."""

    name: str
    joints: dict[str, float]
    closes: bool
    breakaway: bool
    #: The preshape / open value, within the DOF's range; ``None``: its rest (0, or the
    #: nearer end of its range), as :attr:`Hand.default_dofs` shows once the hand is built.
    default: float | None
    force: float = DEFAULT_FINGER_FORCE
    offsets: dict[str, float] = field(default_factory=dict)
    #: Further preshape values the planner tries (a DOF that does not close; the core checks
    #: them against the limits).
    preshapes: tuple[float, ...] = ()


@dataclass
class _Parsed:
    name: str
    links: list[str]
    joints: list[Any]
    shapes: dict[str, list[CollisionShape]] = field(default_factory=dict)
    #: Links whose pieces are the hulls of their visual geometry (no <collision>).
    visual_links: list[str] = field(default_factory=list)


def _read_spec(spec: str | Path) -> dict[str, Any]:
    path = Path(spec)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise HandError(f"{path}: cannot read the grasp spec: {exc}") from exc
    except UnicodeDecodeError as exc:
        raise HandError(f"{path}: the grasp spec is not UTF-8 text (TOML): {exc}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise HandError(f"{path}: malformed TOML: {exc}") from exc


def _triple(v: Any) -> tuple[float, float, float]:
    """A palm-frame direction as the core takes it: three floats (the core checks the
    direction itself; its length is the conversion's to check)."""
    values = np.asarray(v, dtype=float).ravel()
    if values.shape != (3,):
        raise HandError(f"a palm-frame direction needs 3 numbers, got {values.size}")
    return (float(values[0]), float(values[1]), float(values[2]))


def _resolve(filename: str, urdf: Path, packages: dict[str, Path]) -> Path:
    if filename.startswith("package://"):
        package, _, rest = filename[len("package://") :].partition("/")
        if package not in packages:
            raise HandError(
                f"{urdf}: mesh {filename!r} uses package {package!r}; map it under [packages] "
                "in the grasp spec"
            )
        return packages[package] / rest
    if filename.startswith("file://"):
        filename = filename[len("file://") :]
    path = Path(filename)
    return path if path.is_absolute() else urdf.parent / path


def _mesh_hull(g: Any, urdf: Path, packages: dict[str, Path], where: str) -> np.ndarray:
    """Vertices of the convex hull of a URDF mesh geometry (its scale applied)."""
    import trimesh

    path = _resolve(g.mesh.filename, urdf, packages)
    if not path.is_file():
        raise HandError(f"{urdf}: {where}: mesh file {path} not found")
    try:
        mesh = trimesh.load(str(path), force="mesh", process=False)
        if not isinstance(mesh, trimesh.Trimesh):
            raise TypeError(f"it holds a {type(mesh).__name__}, not a triangle mesh")
        scale = np.ones(3) if g.mesh.scale is None else np.broadcast_to(g.mesh.scale, 3)
        hull = trimesh.Trimesh(mesh.vertices * scale, mesh.faces).convex_hull
    except Exception as exc:
        raise HandError(f"{urdf}: {where}: cannot read {path}: {exc}") from exc
    return np.asarray(hull.vertices)


def _pieces(link: Any, elements: list[Any], urdf: Path, packages: dict[str, Path], what: str):
    """The collision pieces of a link's <collision> (or <visual>) elements."""
    pieces = []
    for k, el in enumerate(elements):
        origin = np.eye(4) if el.origin is None else np.asarray(el.origin, dtype=float)
        g = el.geometry
        if g.box is not None:
            pieces.append(CollisionShape("box", origin, tuple(map(float, g.box.size))))
        elif g.cylinder is not None:
            params = (float(g.cylinder.radius), float(g.cylinder.length))
            pieces.append(CollisionShape("cylinder", origin, params))
        elif g.sphere is not None:
            pieces.append(CollisionShape("sphere", origin, (float(g.sphere.radius),)))
        elif g.mesh is not None:
            vertices = _mesh_hull(g, urdf, packages, f"link {link.name!r} {what} {k}")
            pieces.append(CollisionShape("mesh", origin, (), vertices))
    return pieces


def _check_urdf_structure(robot: Any, urdf: Path) -> None:
    """HandError for what yourdfpy would misread: a root that is not ``<robot>``, a link or
    joint without a name or with another's (yourdfpy keeps the last, so two joints of one
    name read as a cycle of mimics), a joint without its parent and child, a ``<geometry>``
    without a shape."""
    if robot.tag != "robot":
        raise HandError(f"{urdf}: malformed URDF: the root element is <{robot.tag}>, not <robot>")
    for kind in ("link", "joint"):
        seen: set[str] = set()
        for element in robot.findall(kind):
            name = element.get("name")
            if not name:
                raise HandError(f"{urdf}: malformed URDF: a <{kind}> has no name")
            if name in seen:
                raise HandError(f"{urdf}: malformed URDF: two <{kind}>s are named {name!r}")
            seen.add(name)
    for joint in robot.findall("joint"):
        for end in ("parent", "child"):
            element = joint.find(end)
            if element is None or not element.get("link"):
                raise HandError(
                    f"{urdf}: malformed URDF: joint {joint.get('name')!r} has no <{end} link=...>"
                )
    for link in robot.findall("link"):
        for geometry in link.iter("geometry"):
            if len(geometry) != 1:
                raise HandError(
                    f"{urdf}: malformed URDF: link {link.get('name')!r} has a <geometry> with "
                    f"{len(geometry)} shapes (one of box, cylinder, sphere, mesh)"
                )


def _parse_urdf(urdf: Path, packages: dict[str, Path]) -> _Parsed:
    import yourdfpy

    check_file(urdf, HandError, missing="no such URDF file")
    import xml.etree.ElementTree as ET

    try:  # yourdfpy silently "recovers" broken XML; refuse it instead
        tree = ET.parse(urdf)
    except ET.ParseError as exc:
        raise HandError(f"{urdf}: malformed XML: {exc}") from exc
    _check_urdf_structure(tree.getroot(), urdf)
    try:
        model = yourdfpy.URDF.load(
            str(urdf), build_scene_graph=False, load_meshes=False, load_collision_meshes=False
        )
    except Exception as exc:  # lxml and yourdfpy raise many kinds
        raise HandError(f"{urdf}: malformed URDF: {exc}") from exc
    robot = model.robot
    shapes: dict[str, list[CollisionShape]] = {}
    visual_links = []
    for link in robot.links:
        shapes[link.name] = _pieces(link, link.collisions, urdf, packages, "collision")
        if not link.collisions and link.visuals:
            shapes[link.name] = _pieces(link, link.visuals, urdf, packages, "visual")
            visual_links.append(link.name)
    if visual_links:
        warnings.warn(
            HandWarning(
                f"{urdf}: links without <collision> use the convex hulls of their visual "
                f"geometry: {', '.join(visual_links)}"
            ),
            stacklevel=4,
        )
    return _Parsed(
        robot.name, [link.name for link in robot.links], list(robot.joints), shapes, visual_links
    )


def _joint_specs(parsed: _Parsed, source: str) -> list[JointSpec]:
    """The URDF joints checked and converted (kinds, origins, axes, limits, mimics)."""
    links = set(parsed.links)
    specs = []
    for j in parsed.joints:
        if j.type not in JOINT_KINDS:
            raise HandError(f"{source}: joint {j.name!r} has unsupported type {j.type!r}")
        if j.parent not in links or j.child not in links:
            raise HandError(f"{source}: joint {j.name!r} links an unknown link")
        if j.type == "continuous":
            limits = (-np.pi, np.pi)
        elif j.type == "fixed":
            limits = (0.0, 0.0)
        elif j.limit is None or j.limit.lower is None or j.limit.upper is None:
            raise HandError(f"{source}: {j.type} joint {j.name!r} has no <limit>")
        else:
            limits = (float(j.limit.lower), float(j.limit.upper))
        effort = None if j.limit is None or j.limit.effort is None else float(j.limit.effort)
        mimic = None
        if j.mimic is not None:
            m = 1.0 if j.mimic.multiplier is None else float(j.mimic.multiplier)
            o = 0.0 if j.mimic.offset is None else float(j.mimic.offset)
            if not (np.isfinite(m) and np.isfinite(o) and m != 0):
                raise HandError(f"{source}: joint {j.name!r}: <mimic> needs a non-zero multiplier")
            mimic = (str(j.mimic.joint), m, o)
        axis = np.asarray([0, 0, 1] if j.axis is None else j.axis, dtype=float).ravel()
        if axis.shape != (3,) or not (np.all(np.isfinite(axis)) and np.any(axis != 0)):
            raise HandError(
                f"{source}: joint {j.name!r}: <axis xyz> needs three finite values, not all "
                f"zero, got {axis.tolist()}"
            )
        axis = axis / np.max(np.abs(axis))  # a unit's worth: 1e200 entries overflow a norm
        specs.append(
            JointSpec(
                j.name,
                JOINT_KINDS[j.type],
                j.parent,
                j.child,
                np.eye(4) if j.origin is None else np.asarray(j.origin, dtype=float),
                axis,
                limits,
                effort,
                mimic,
            )
        )
    return specs


def _resolve_mimics(specs: list[JointSpec], source: str) -> dict[str, tuple[str, float, float]]:
    """Follower -> (leader at the end of its mimic chain, multiplier, offset)."""
    direct = {s.name: s.mimic for s in specs if s.mimic is not None}
    names = {s.name for s in specs}
    resolved = {}
    for follower, (leader, _, _) in direct.items():
        if leader not in names:
            raise HandError(
                f"{source}: joint {follower!r} mimics joint {leader!r}, which the URDF does not have"
            )
    for follower in direct:
        chain, here, m, o = [follower], follower, 1.0, 0.0
        while here in direct:
            leader, mm, oo = direct[here]
            # q_follower = m * q_here + o and q_here = mm * q_leader + oo
            m, o, here = m * mm, m * oo + o, leader
            if here in chain:
                raise HandError(
                    f"{source}: joint {follower!r}: a cycle of <mimic> joints "
                    f"({' -> '.join([*chain, here])})"
                )
            chain.append(here)
        resolved[follower] = (here, m, o)
    return resolved


def _couple(dofs: list[DofSpec], mimics: dict[str, Any], source: str) -> list[DofSpec]:
    """The DOFs with every mimic follower added to the DOF of its leader."""
    out = []
    for d in dofs:
        for joint in d.joints:
            if joint in mimics:
                raise HandError(
                    f"{source}: dof {d.name!r} names joint {joint!r}, a <mimic> of "
                    f"{mimics[joint][0]!r} in the URDF: name the leader only"
                )
        joints, offsets = dict(d.joints), {j: d.offsets.get(j, 0.0) for j in d.joints}
        for follower, (leader, m, o) in mimics.items():
            if leader in d.joints:
                joints[follower] = m * d.joints[leader]
                offsets[follower] = m * offsets[leader] + o
        out.append(replace(d, joints=joints, offsets=offsets))
    return out


def _spec_number(table: dict[str, Any], key: str, default: float, where: str) -> float:
    value = table.get(key, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise HandError(f"{where}: {key} must be a number, got {value!r}")
    return float(value)


def _spec_flag(table: dict[str, Any], key: str, default: bool, where: str) -> bool:
    value = table.get(key, default)
    if not isinstance(value, bool):
        raise HandError(f"{where}: {key} must be true or false, got {value!r}")
    return value


def _spec_offsets(d: dict[str, Any], where: str) -> dict[str, float]:
    offsets = d.get("offsets", {})
    if not isinstance(offsets, dict):
        raise HandError(f"{where}: offsets must be a table of joint = offset")
    for joint, value in offsets.items():
        if joint not in d["joints"]:
            raise HandError(f"{where}: offsets names joint {joint!r}, which is not in its joints")
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise HandError(f"{where}: joint {joint!r} offset must be a number, got {value!r}")
    return {str(j): float(v) for j, v in offsets.items()}


def _spec_preshapes(d: dict[str, Any], where: str) -> tuple[float, ...]:
    values = d.get("preshapes", [])
    if not isinstance(values, list) or not all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for v in values
    ):
        raise HandError(f"{where}: preshapes must be a list of numbers")
    return tuple(float(v) for v in values)


#: The keys a grasp spec's tables may hold (anything else, e.g. a misspelt ``frction``, is a
#: HandError that names it, not a default silently kept).
SPEC_KEYS = {
    "": ("hand", "packages", "dof"),
    "[hand]": ("name", "urdf", "palm_link", "approach", "thumb", "friction", "torsion"),
    "[[dof]]": (
        "name",
        "joints",
        "offsets",
        "closes",
        "breakaway",
        "default",
        "preshapes",
        "force",
    ),
}


def _check_keys(table: dict[str, Any], kind: str, where: str) -> None:
    """HandError naming the first key of ``table`` a spec's ``kind`` of table does not have."""
    known = SPEC_KEYS[kind]
    for key in table:
        if key not in known:
            close = difflib.get_close_matches(str(key), known, n=1)
            hint = f"did you mean {close[0]!r}? " if close else ""
            raise HandError(
                f"{where}: unknown key {key!r} in {kind or 'the spec'} ({hint}keys: "
                f"{', '.join(known)})"
            )


def _spec_dofs(entries: Any, source: str) -> list[DofSpec]:
    """The [[dof]] tables of a grasp spec, checked."""
    if not isinstance(entries, list) or not all(isinstance(d, dict) for d in entries):
        raise HandError(f"{source}: dof must be an array of tables ([[dof]])")
    dofs = []
    for k, d in enumerate(entries):
        where = f"{source}: dof {k} ({d.get('name', '?')!r})"
        if not isinstance(d.get("name"), str) or not isinstance(d.get("joints"), dict):
            raise HandError(f"{where}: needs a name and a joints table")
        _check_keys(d, "[[dof]]", where)
        for joint, ratio in d["joints"].items():
            if isinstance(ratio, bool) or not isinstance(ratio, (int, float)):
                raise HandError(f"{where}: joint {joint!r} ratio must be a number, got {ratio!r}")
        dofs.append(
            DofSpec(
                name=d["name"],
                joints={str(j): float(r) for j, r in d["joints"].items()},
                closes=_spec_flag(d, "closes", True, where),
                breakaway=_spec_flag(d, "breakaway", False, where),
                default=_spec_number(d, "default", 0.0, where) if "default" in d else None,
                force=_spec_number(d, "force", DEFAULT_FINGER_FORCE, where),
                offsets=_spec_offsets(d, where),
                preshapes=_spec_preshapes(d, where),
            )
        )
    if not dofs:
        raise HandError(f"{source}: the spec declares no [[dof]]")
    return dofs


# ---------------------------------------------------------------------------- spec inference


def _motion(spec: JointSpec, q: float) -> np.ndarray:
    """The child frame's motion at joint value ``q`` (after the joint's origin)."""
    t = np.eye(4)
    if spec.kind == "fixed" or q == 0:
        return t
    axis = spec.axis / np.linalg.norm(spec.axis)
    if spec.kind == "prismatic":
        t[:3, 3] = axis * q
        return t
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    t[:3, :3] = np.eye(3) + np.sin(q) * k + (1 - np.cos(q)) * (k @ k)
    return t


def _forward(specs: list[JointSpec], root: str, q: dict[str, float]) -> dict[str, np.ndarray]:
    """Link -> pose in the root's frame for joint values ``q`` (missing: 0)."""
    poses = {root: np.eye(4)}
    pending = list(specs)
    while pending:
        ready = [s for s in pending if s.parent in poses]
        if not ready:
            break
        for s in ready:
            poses[s.child] = poses[s.parent] @ s.origin @ _motion(s, q.get(s.name, 0.0))
            pending.remove(s)
    return poses


def _subtree_links(specs: list[JointSpec], joint: JointSpec) -> set[str]:
    out, stack = set(), [joint.child]
    while stack:
        link = stack.pop()
        out.add(link)
        stack.extend(s.child for s in specs if s.parent == link)
    return out


def _centres(parsed: _Parsed, poses: dict[str, np.ndarray], links: set[str]) -> np.ndarray:
    """Centres of the links' collision pieces (a link without pieces: its origin)."""
    out = []
    for link in sorted(links):
        local = [s.centre for s in parsed.shapes.get(link, [])] or [np.zeros(3)]
        out += [poses[link][:3, :3] @ c + poses[link][:3, 3] for c in local]
    return np.asarray(out, dtype=float).reshape(-1, 3)


def _spread(parsed, specs, root, groups, mimics, leader, value) -> tuple[float, np.ndarray]:
    """Mean distance between the pieces moved by different joints of a DOF (one joint: from
    its pieces to the rest of the hand) with the leader at ``value``, and the moved centroid."""
    q = {leader: value}
    q.update({f: m * value + o for f, (lead, m, o) in mimics.items() if lead == leader})
    poses = _forward(specs, root, q)
    sets = [_centres(parsed, poses, links) for links in groups]
    if len(sets) == 1:
        moved = set().union(*groups)
        sets.append(_centres(parsed, poses, set(poses) - moved))
        moving = sets[0]
    else:
        moving = np.vstack(sets)
    pairs = [
        np.linalg.norm(a[:, None] - b[None], axis=2).mean()
        for i, a in enumerate(sets)
        for b in sets[i + 1 :]
        if len(a) and len(b)
    ]
    return float(np.mean(pairs)) if pairs else 0.0, moving.mean(axis=0)


def _closing_dof(parsed, specs, root, mimics, joint: JointSpec, source: str):
    """(DofSpec, thumb, approach) of a prismatic leader joint (the rule in the module doc)."""
    followers = [s for s in specs if mimics.get(s.name, ("",))[0] == joint.name]
    groups = [_subtree_links(specs, s) for s in (joint, *followers)]
    lo, hi = joint.limits
    at_lo, _ = _spread(parsed, specs, root, groups, mimics, joint.name, lo)
    at_hi, _ = _spread(parsed, specs, root, groups, mimics, joint.name, hi)
    if not abs(at_hi - at_lo) > 1e-9:
        raise HandError(
            f"{source}: needs a grasp spec: moving prismatic joint {joint.name!r} does not bring "
            "its links closer together at either limit"
        )
    ratio, offset, open_q = (1.0, lo, lo) if at_hi < at_lo else (-1.0, hi, hi)
    _, centroid = _spread(parsed, specs, root, groups, mimics, joint.name, open_q)
    frame = _forward(specs, root, {})[joint.child]
    thumb = frame[:3, :3] @ (joint.axis / np.linalg.norm(joint.axis))
    approach = centroid - np.dot(centroid, thumb) * thumb
    if np.linalg.norm(approach) < 1e-6:
        raise HandError(
            f"{source}: needs a grasp spec: the fingers of {joint.name!r} sit on the palm "
            "origin's closing line, so the approach direction cannot be inferred"
        )
    dof = DofSpec(
        joint.name,
        {joint.name: ratio},
        closes=True,
        breakaway=False,
        default=0.0,
        force=joint.effort or DEFAULT_FINGER_FORCE,
        offsets={joint.name: offset},
    )
    return dof, thumb, approach / np.linalg.norm(approach)


def infer_spec(parsed: _Parsed, source: str) -> tuple[list[DofSpec], str, np.ndarray, np.ndarray]:
    """(dofs, palm link, approach, thumb) of a URDF without a spec (rule: the module doc)."""
    specs = _joint_specs(parsed, source)
    mimics = _resolve_mimics(specs, source)
    children = {s.child for s in specs}
    roots = [link for link in parsed.links if link not in children]
    if len(roots) != 1:
        raise HandError(f"{source}: the URDF has {len(roots)} root links, not one")
    unreached = sorted(set(parsed.links) - set(_forward(specs, roots[0], {})))
    if unreached:
        raise HandError(
            f"{source}: the joints form a loop: link {unreached[0]!r} cannot be reached from "
            f"the root link {roots[0]!r}"
        )
    movable = [s for s in specs if s.kind != "fixed" and s.name not in mimics]
    if not any(s.kind == "prismatic" for s in movable):
        raise HandError(
            f"{source}: needs a grasp spec: with no prismatic joint the closing cannot be "
            "inferred (write a TOML spec; its format is in the sqgrasp_rs.hand docs)"
        )
    dofs, axes = [], None
    for s in movable:
        if s.kind == "prismatic":
            dof, thumb, approach = _closing_dof(parsed, specs, roots[0], mimics, s, source)
            dofs.append(dof)
            axes = (thumb, approach) if axes is None else axes
        else:
            force = s.effort or DEFAULT_FINGER_FORCE
            dofs.append(DofSpec(s.name, {s.name: 1.0}, False, False, None, force))  # its rest
    assert axes is not None
    return dofs, roots[0], axes[1], axes[0]


class Hand:
    """A robot hand: kinematics in the Rust core, geometry and names here.

    ``Hand.shipped(name)`` is a shipped hand (``Hand.shipped_names()``; ``Hand.barrett()`` the
    BH8-280); ``Hand.from_urdf(urdf, spec=toml)`` loads any hand, ``Hand.from_urdf(urdf)`` a
    gripper whose spec can be inferred (module doc).
    """

    def __init__(
        self,
        parsed: _Parsed,
        dofs: list[DofSpec],
        palm_link: str,
        source: str,
        approach: np.ndarray | None = None,
        thumb: np.ndarray | None = None,
        friction: float | None = None,
        torsion: float | None = None,
    ):
        """The hand of a parsed URDF and its DOFs; the grasp frame's values left at ``None``
        take the core's defaults, and the core checks them all (a :class:`HandError`)."""
        self.name = parsed.name
        self.link_names = list(parsed.links)
        self.joint_names = [j.name for j in parsed.joints]
        self.palm_link = palm_link
        self.collision_shapes = parsed.shapes
        self.source = source
        #: The kinematic tree, joint by joint (for exports that rebuild the hand elsewhere).
        self.joint_specs = _joint_specs(parsed, source)
        #: The DOFs, each with its mimic followers among its joints.
        self.dofs = _couple(list(dofs), _resolve_mimics(self.joint_specs, source), source)
        link_index = {name: i for i, name in enumerate(self.link_names)}
        joint_index = {name: i for i, name in enumerate(self.joint_names)}
        for d in self.dofs:
            for joint in d.joints:
                if joint not in joint_index:
                    raise HandError(
                        f"{source}: dof {d.name!r} names joint {joint!r}, which the URDF does "
                        f"not have (joints: {', '.join(self.joint_names)})"
                    )
        if palm_link not in link_index:
            raise HandError(f"{source}: palm_link {palm_link!r} is not a link of the URDF")
        # As given, so that a pickled hand rebuilds the very same model.
        self._frame_given = (approach, thumb, friction, torsion)
        try:
            self._model = self._build_model(link_index, joint_index, self._frame_given)
        except HandError as exc:
            raise HandError(f"{source}: {exc}") from None
        # The grasp frame as the core holds it: the spec's values (directions made unit
        # length), or the core's defaults.
        #: Palm-frame approach direction (unit).
        self.approach: np.ndarray = np.array(self._model.approach)
        #: Palm-frame thumb reference direction (unit).
        self.thumb: np.ndarray = np.array(self._model.thumb)
        #: Contact friction of the fingers.
        self.friction: float = self._model.friction
        #: Soft-finger torsional friction radius (m).
        self.torsion: float = self._model.torsion

    def __getstate__(self) -> dict[str, Any]:
        """Pickles the hand's description; the core's model is built again from it on loading
        (so a hand crosses to worker processes as its files did not need to)."""
        state = self.__dict__.copy()
        del state["_model"]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._model = self._build_model(
            {name: i for i, name in enumerate(self.link_names)},
            {name: i for i, name in enumerate(self.joint_names)},
            self._frame_given,
        )

    def _build_model(
        self, link_index: dict[str, int], joint_index: dict[str, int], frame: tuple[Any, ...]
    ) -> Any:
        """The core's model of this hand; ``frame`` is (approach, thumb, friction, torsion),
        each ``None`` for the core's default."""
        approach, thumb, friction, torsion = frame
        specs = self.joint_specs
        return _core.HandModel(
            self.name,
            self.link_names,
            link_index[self.palm_link],
            self.joint_names,
            [s.kind for s in specs],
            [(link_index[s.parent], link_index[s.child]) for s in specs],
            np.asarray([s.origin for s in specs], dtype=float).reshape(-1, 4, 4),
            np.asarray([s.axis for s in specs], dtype=float).reshape(-1, 3),
            np.asarray([s.limits for s in specs], dtype=float).reshape(-1, 2),
            [d.name for d in self.dofs],
            [[(joint_index[j], float(r)) for j, r in d.joints.items()] for d in self.dofs],
            [d.closes for d in self.dofs],
            [d.breakaway for d in self.dofs],
            [d.default for d in self.dofs],
            [d.force for d in self.dofs],
            [
                (
                    link_index[link],
                    shape.kind,
                    np.ascontiguousarray(shape.origin, dtype=float),
                    list(shape.params),
                    None if shape.vertices is None else np.ascontiguousarray(shape.vertices, float),
                )
                for link, shapes in self.collision_shapes.items()
                for shape in shapes
            ],
            approach=None if approach is None else _triple(approach),
            thumb=None if thumb is None else _triple(thumb),
            friction=friction,
            dof_offsets=[[d.offsets.get(j, 0.0) for j in d.joints] for d in self.dofs],
            torsion=torsion,
            dof_preshapes=[list(d.preshapes) for d in self.dofs],
        )

    # -- construction ----------------------------------------------------------------------
    @classmethod
    def barrett(cls) -> Hand:
        """The shipped Barrett BH8-280 (written by the project from the published numbers)."""
        return cls.shipped("barrett_bh8_280")

    @staticmethod
    def shipped_names() -> list[str]:
        """Names of the hands shipped with the package (for :meth:`shipped`)."""
        return list(SHIPPED_HANDS)

    @classmethod
    def shipped(cls, name: str) -> Hand:
        """A shipped hand by name (:meth:`shipped_names`; ``"barrett"`` is the BH8-280)."""
        key = HAND_ALIASES.get(name, name) if isinstance(name, str) else None
        if key not in SHIPPED_HANDS:
            raise HandError(
                f"no shipped hand {name!r}; the shipped hands are {', '.join(SHIPPED_HANDS)} "
                "('barrett' is barrett_bh8_280)"
            )
        return cls.from_urdf(HANDS_DIR / f"{key}.urdf", spec=HANDS_DIR / f"{key}.toml")

    @classmethod
    def from_urdf(cls, urdf: str | Path | None = None, spec: str | Path | None = None) -> Hand:
        """Load a hand from a URDF and its TOML grasp spec (format in the module doc); without
        a spec the spec is inferred from the URDF (grippers with prismatic joints; the rule is
        in the module doc)."""
        if spec is None:
            if urdf is None:
                raise HandError("from_urdf needs a URDF, a grasp spec (TOML) or both")
            return cls._inferred(as_path(urdf, "urdf"))
        spec_path = as_path(spec, "spec")
        data = _read_spec(spec_path)
        source = f"{spec_path}"
        hand = data.get("hand")
        if not isinstance(hand, dict):
            raise HandError(f"{spec_path}: missing [hand] table")
        _check_keys(data, "", source)
        _check_keys(hand, "[hand]", source)
        base = spec_path.parent
        if urdf is None:
            if not isinstance(hand.get("urdf"), str):
                raise HandError(f"{spec_path}: [hand] has no urdf (a file name) and none was given")
            urdf = base / hand["urdf"]
        packages = data.get("packages", {})
        if not isinstance(packages, dict) or not all(isinstance(v, str) for v in packages.values()):
            raise HandError(f"{source}: [packages] must map package names to folders")
        parsed = _parse_urdf(
            as_path(urdf, "urdf"), {k: (base / v).resolve() for k, v in packages.items()}
        )
        if "name" in hand:
            parsed.name = str(hand["name"])

        def vector(key: str) -> np.ndarray | None:
            """The spec's direction as given (the core checks it and makes it unit length)."""
            if key not in hand:
                return None
            given = hand[key]
            if isinstance(given, list) and any(isinstance(v, bool) for v in given):
                raise HandError(f"{source}: [hand].{key} must be 3 numbers, got {given!r}")
            try:
                return np.asarray(hand[key], dtype=float).reshape(3)
            except (TypeError, ValueError) as exc:
                raise HandError(f"{source}: [hand].{key} must be 3 numbers") from exc

        def number(key: str) -> float | None:
            return _spec_number(hand, key, 0.0, f"{source}: [hand]") if key in hand else None

        return cls(
            parsed,
            _spec_dofs(data.get("dof", []), source),
            str(hand.get("palm_link", parsed.links[0] if parsed.links else "")),
            source,
            approach=vector("approach"),
            thumb=vector("thumb"),
            friction=number("friction"),
            torsion=number("torsion"),
        )

    @classmethod
    def _inferred(cls, urdf: Path) -> Hand:
        """A hand from a URDF alone, its spec inferred (:func:`infer_spec`)."""
        parsed = _parse_urdf(urdf, {})
        dofs, palm, approach, thumb = infer_spec(parsed, str(urdf))
        closing = ", ".join(d.name for d in dofs if d.closes)
        source = f"{urdf} (no spec; palm {palm}, closing {closing} inferred)"
        return cls(parsed, dofs, palm, source, approach=approach, thumb=thumb)

    # -- kinematics ----------------------------------------------------------------------------
    @property
    def dof_names(self) -> list[str]:
        return [d.name for d in self.dofs]

    @property
    def default_dofs(self) -> np.ndarray:
        return self._model.default_dofs

    @property
    def dof_limits(self) -> np.ndarray:
        """(D, 2) range of each DOF allowed by its joints' limits."""
        return self._model.dof_limits

    def _dofs(self, dofs: Any) -> np.ndarray:
        v = self.default_dofs if dofs is None else as_float_array(dofs, "dofs")
        v = np.ascontiguousarray(v, dtype=float).reshape(-1)
        if v.size != len(self.dofs):
            raise InputError(f"{v.size} dof values for {len(self.dofs)} dofs {self.dof_names}")
        return v

    def joints(self, dofs: Any = None) -> dict[str, float]:
        """Joint name -> angle for DOF values (in :attr:`dof_names` order, each within its
        range, :attr:`dof_limits`: an ``InputError`` otherwise)."""
        q = self._model.joint_values(self._dofs(dofs))
        return dict(zip(self.joint_names, q.tolist(), strict=True))

    def link_poses(self, pose: Any = None, dofs: Any = None) -> dict[str, np.ndarray]:
        """Link name -> 4x4 pose in the object frame for the palm at ``pose`` and DOF values
        (each within its range, as for :meth:`joints`)."""
        pose = np.eye(4) if pose is None else as_pose(pose)
        poses = self._model.link_poses(pose, self._dofs(dofs))
        return dict(zip(self.link_names, poses, strict=True))

    def link_poses_from_joints(self, pose: Any, joints: dict[str, float]) -> dict[str, np.ndarray]:
        """Link name -> 4x4 pose for the palm at ``pose`` and joint angles by name, e.g.
        ``grasp.joints`` after a breakaway. A missing joint is at 0, or at its nearer limit when
        0 lies outside them; a value outside its joint's limits is an ``InputError``."""
        if not isinstance(joints, Mapping):
            raise InputError(f"joints must map joint names to angles, got {type(joints).__name__}")
        unknown = sorted(set(joints) - set(self.joint_names), key=str)
        if unknown:
            raise InputError(
                f"{unknown[0]!r} is not a joint of {self.name} (joints: "
                f"{', '.join(self.joint_names)})"
            )
        rest = self._model.rest_joints()  # the core's rest values, in URDF joint order
        q = np.array(
            [
                as_real(joints[name], f"joint {name!r}") if name in joints else rest[i]
                for i, name in enumerate(self.joint_names)
            ]
        )
        poses = self._model.link_poses_from_joints(as_pose(pose), q)
        return dict(zip(self.link_names, poses, strict=True))

    def link_meshes(self, pose: Any, joints: dict[str, float]) -> list[Any]:
        """The collision pieces as posed trimesh meshes (for pictures and checks)."""
        poses = self.link_poses_from_joints(pose, joints)
        out = []
        for link, shapes in self.collision_shapes.items():
            for shape in shapes:
                m = shape.to_trimesh()
                m.apply_transform(poses[link])
                out.append(m)
        return out

    def __repr__(self) -> str:
        return f"Hand({self.name!r}, dofs={self.dof_names}, links={len(self.link_names)})"


def as_hand(hand: Any, default: bool = True) -> Hand:
    """``hand`` checked to be an :class:`Hand`, or the shipped hand of that name (a string,
    :meth:`Hand.shipped`); ``None`` is the shipped Barrett where ``default`` (and an
    :class:`InputError` otherwise, like any other value)."""
    if hand is None and default:
        return Hand.barrett()
    if isinstance(hand, str):
        return Hand.shipped(hand)
    if not isinstance(hand, Hand):
        what = "an sg.Hand (or None for the Barrett)" if default else "an sg.Hand"
        raise InputError(
            f"hand must be {what} or a shipped hand's name, got {hand!r}; load one with "
            "sg.Hand.shipped(name) or sg.Hand.from_urdf(...)"
        )
    return hand


def plan_hand(hand: Any, hand_name: str = "") -> Hand:
    """:func:`as_hand`, except that ``None`` is the shipped hand named ``hand_name`` (a plan's
    ``hand_name``) when there is one (else the Barrett)."""
    if hand is None and hand_name:
        for key in SHIPPED_HANDS:
            spec = _read_spec(HANDS_DIR / f"{key}.toml").get("hand", {})
            if spec.get("name") == hand_name:
                return Hand.shipped(key)
    return as_hand(hand)


def is_shipped_name(name: Any) -> bool:
    """Whether ``name`` names a shipped hand (or an alias of one)."""
    return isinstance(name, str) and (name in SHIPPED_HANDS or name in HAND_ALIASES)


def load_hand(hand: str | Path, spec: str | Path | None = None) -> Hand:
    """The hand a command line names: a shipped hand's name (or ``barrett``), a URDF path
    (with an optional grasp spec, else the inferred spec) or a grasp spec path (``.toml``)."""
    if not isinstance(hand, (str, os.PathLike)):
        raise InputError(f"hand must be a shipped hand's name or a file path, got {hand!r}")
    if is_shipped_name(hand):
        if spec is None:
            return Hand.shipped(str(hand))
        raise HandError(
            f"hand {str(hand)!r} is a shipped hand with its own spec; a spec ({spec}) goes with "
            "a URDF hand only"
        )
    path = Path(hand)
    suffix = path.suffix.lower()
    if suffix == ".urdf":
        return Hand.from_urdf(path, spec=spec)
    if suffix == ".toml" and spec is None:
        return Hand.from_urdf(spec=path)
    if suffix == ".toml":
        raise HandError(f"hand {str(hand)!r} is a grasp spec; a spec goes with a URDF hand only")
    raise HandError(
        f"hand {str(hand)!r}: not a shipped hand ({', '.join(SHIPPED_HANDS)}, or barrett), "
        "a .urdf or a grasp spec .toml"
    )
