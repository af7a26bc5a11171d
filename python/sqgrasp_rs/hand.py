"""Hand descriptions: a URDF for links, joints, limits and geometry, plus a TOML grasp spec for
what URDF cannot say.

Grasp spec format (TOML)::

    [hand]
    name = "My hand"            # optional, defaults to the URDF robot name
    urdf = "hand.urdf"          # optional: the URDF next to the spec (or pass it to from_urdf)
    palm_link = "palm"          # the link whose frame is the hand pose (the palm frame)
    approach = [0, 0, 1]        # approach direction in the palm frame (palm first)
    thumb = [0, 1, 0]           # thumb reference direction in the palm frame
    friction = 1.0              # contact friction of the fingers

    [packages]                  # optional: package:// names -> folders (relative to the spec)
    bhand_model = ".."

    [[dof]]                     # one table per degree of freedom, in order
    name = "f1"
    joints = { f1_proximal = 1.0, f1_distal = 0.333 }   # joint -> ratio (q = ratio * dof)
    closes = true               # advances while grasping (false: holds a preshape)
    breakaway = true            # a contact on an earlier link stops only that joint
    default = 0.0               # preshape / open value (clamped to the joint limits)
    force = 20.0                # fingertip force limit in newtons (the shake test's motors)

Joint limits come from the URDF; negative ratios handle joints whose limits have the opposite
sign (a mirrored finger). Errors name the file and the element and raise :class:`HandError`.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import _core
from ._arrays import as_float_array, as_pose
from .errors import HandError, InputError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["BARRETT_SPEC", "BARRETT_URDF", "Hand", "as_hand"]

HANDS_DIR = Path(__file__).resolve().parent / "hands"
BARRETT_URDF = HANDS_DIR / "barrett_bh8_280.urdf"
BARRETT_SPEC = HANDS_DIR / "barrett_bh8_280.toml"
#: Fingertip force limit when a spec gives none: the Barrett's finger load limit (about 2 kg,
#: 20 N per finger; reference/barrett-bh8-280.md).
DEFAULT_FINGER_FORCE = 20.0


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


@dataclass(frozen=True)
class JointSpec:
    """One URDF joint as the core's model has it: ``kind`` is revolute or fixed; ``origin``
    places the child link in the parent link's frame at angle 0; ``axis`` is in the child frame."""

    name: str
    kind: str
    parent: str
    child: str
    origin: np.ndarray
    axis: np.ndarray
    limits: tuple[float, float]


@dataclass(frozen=True)
class DofSpec:
    name: str
    joints: dict[str, float]
    closes: bool
    breakaway: bool
    default: float
    force: float = 20.0


@dataclass
class _Parsed:
    name: str
    links: list[str]
    joints: list[Any]
    shapes: dict[str, list[CollisionShape]] = field(default_factory=dict)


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


def _parse_urdf(urdf: Path, packages: dict[str, Path]) -> _Parsed:
    import yourdfpy

    if not urdf.is_file():
        raise HandError(f"{urdf}: no such URDF file")
    import xml.etree.ElementTree as ET

    try:  # yourdfpy silently "recovers" broken XML; refuse it instead
        ET.parse(urdf)
    except ET.ParseError as exc:
        raise HandError(f"{urdf}: malformed XML: {exc}") from exc
    try:
        model = yourdfpy.URDF.load(
            str(urdf), build_scene_graph=False, load_meshes=False, load_collision_meshes=False
        )
    except Exception as exc:  # lxml and yourdfpy raise many kinds
        raise HandError(f"{urdf}: malformed URDF: {exc}") from exc
    robot = model.robot
    shapes: dict[str, list[CollisionShape]] = {}
    for link in robot.links:
        pieces = []
        for k, col in enumerate(link.collisions):
            origin = np.eye(4) if col.origin is None else np.asarray(col.origin, dtype=float)
            g = col.geometry
            if g.box is not None:
                pieces.append(CollisionShape("box", origin, tuple(map(float, g.box.size))))
            elif g.cylinder is not None:
                pieces.append(
                    CollisionShape(
                        "cylinder", origin, (float(g.cylinder.radius), float(g.cylinder.length))
                    )
                )
            elif g.sphere is not None:
                pieces.append(CollisionShape("sphere", origin, (float(g.sphere.radius),)))
            elif g.mesh is not None:
                path = _resolve(g.mesh.filename, urdf, packages)
                if not path.is_file():
                    raise HandError(
                        f"{urdf}: link {link.name!r} collision {k}: mesh file {path} not found"
                    )
                import trimesh

                try:
                    mesh = trimesh.load(str(path), force="mesh", process=False)
                except Exception as exc:
                    raise HandError(
                        f"{urdf}: link {link.name!r}: cannot read {path}: {exc}"
                    ) from exc
                scale = np.ones(3) if g.mesh.scale is None else np.broadcast_to(g.mesh.scale, 3)
                hull = trimesh.Trimesh(mesh.vertices * scale, mesh.faces).convex_hull
                pieces.append(CollisionShape("mesh", origin, (), np.asarray(hull.vertices)))
        shapes[link.name] = pieces
    return _Parsed(robot.name, [link.name for link in robot.links], list(robot.joints), shapes)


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


def _spec_dofs(entries: Any, source: str) -> list[DofSpec]:
    """The [[dof]] tables of a grasp spec, checked."""
    if not isinstance(entries, list) or not all(isinstance(d, dict) for d in entries):
        raise HandError(f"{source}: dof must be an array of tables ([[dof]])")
    dofs = []
    for k, d in enumerate(entries):
        where = f"{source}: dof {k} ({d.get('name', '?')!r})"
        if not isinstance(d.get("name"), str) or not isinstance(d.get("joints"), dict):
            raise HandError(f"{where}: needs a name and a joints table")
        for joint, ratio in d["joints"].items():
            if not isinstance(ratio, (int, float)) or ratio == 0 or not np.isfinite(ratio):
                raise HandError(f"{where}: joint {joint!r} ratio must be a non-zero number")
        force = _spec_number(d, "force", DEFAULT_FINGER_FORCE, where)
        if not (np.isfinite(force) and force > 0):
            raise HandError(f"{where}: force must be a positive number of newtons")
        dofs.append(
            DofSpec(
                name=d["name"],
                joints={str(j): float(r) for j, r in d["joints"].items()},
                closes=_spec_flag(d, "closes", True, where),
                breakaway=_spec_flag(d, "breakaway", False, where),
                default=_spec_number(d, "default", 0.0, where),
                force=force,
            )
        )
    if not dofs:
        raise HandError(f"{source}: the spec declares no [[dof]]")
    return dofs


class Hand:
    """A robot hand: kinematics in the Rust core, geometry and names here.

    ``Hand.barrett()`` is the shipped BH8-280; ``Hand.from_urdf(urdf, spec=toml)`` loads any hand.
    """

    def __init__(
        self,
        parsed: _Parsed,
        dofs: list[DofSpec],
        palm_link: str,
        approach: np.ndarray,
        thumb: np.ndarray,
        friction: float,
        source: str,
    ):
        self.name = parsed.name
        self.link_names = list(parsed.links)
        self.joint_names = [j.name for j in parsed.joints]
        self.dofs = list(dofs)
        self.palm_link = palm_link
        self.approach = approach
        self.thumb = thumb
        self.friction = friction
        self.collision_shapes = parsed.shapes
        self.source = source
        link_index = {name: i for i, name in enumerate(self.link_names)}
        joint_index = {name: i for i, name in enumerate(self.joint_names)}
        kinds, links, origins, axes, limits = [], [], [], [], []
        for j in parsed.joints:
            if j.type in ("revolute", "continuous"):
                kinds.append("revolute")
            elif j.type == "fixed":
                kinds.append("fixed")
            else:
                raise HandError(f"{source}: joint {j.name!r} has unsupported type {j.type!r}")
            if j.parent not in link_index or j.child not in link_index:
                raise HandError(f"{source}: joint {j.name!r} links an unknown link")
            links.append((link_index[j.parent], link_index[j.child]))
            origins.append(np.eye(4) if j.origin is None else np.asarray(j.origin, dtype=float))
            axes.append(np.asarray([0, 0, 1] if j.axis is None else j.axis, dtype=float))
            if j.type == "continuous":
                limits.append((-np.pi, np.pi))
            elif j.type == "fixed":
                limits.append((0.0, 0.0))
            elif j.limit is None or j.limit.lower is None or j.limit.upper is None:
                raise HandError(f"{source}: revolute joint {j.name!r} has no <limit>")
            else:
                limits.append((float(j.limit.lower), float(j.limit.upper)))
        #: The kinematic tree, joint by joint (for exports that rebuild the hand elsewhere).
        self.joint_specs = [
            JointSpec(j.name, kind, j.parent, j.child, origin, axis, lim)
            for j, kind, origin, axis, lim in zip(
                parsed.joints, kinds, origins, axes, limits, strict=True
            )
        ]
        dof_joints = []
        for d in dofs:
            pairs = []
            for joint, ratio in d.joints.items():
                if joint not in joint_index:
                    raise HandError(
                        f"{source}: dof {d.name!r} names joint {joint!r}, which the URDF does "
                        f"not have (joints: {', '.join(self.joint_names)})"
                    )
                pairs.append((joint_index[joint], float(ratio)))
            dof_joints.append(pairs)
        if palm_link not in link_index:
            raise HandError(f"{source}: palm_link {palm_link!r} is not a link of the URDF")
        try:
            self._model = self._build_model(
                link_index[palm_link], kinds, links, origins, axes, limits, dof_joints
            )
        except HandError as exc:
            raise HandError(f"{source}: {exc}") from None

    def _build_model(self, palm, kinds, links, origins, axes, limits, dof_joints):
        return _core.HandModel(
            self.name,
            self.link_names,
            palm,
            self.joint_names,
            kinds,
            links,
            np.asarray(origins, dtype=float).reshape(-1, 4, 4),
            np.asarray(axes, dtype=float).reshape(-1, 3),
            np.asarray(limits, dtype=float).reshape(-1, 2),
            [d.name for d in self.dofs],
            dof_joints,
            [d.closes for d in self.dofs],
            [d.breakaway for d in self.dofs],
            [d.default for d in self.dofs],
            [d.force for d in self.dofs],
            [
                (
                    self.link_names.index(link),
                    shape.kind,
                    np.ascontiguousarray(shape.origin, dtype=float),
                    list(shape.params),
                    None if shape.vertices is None else np.ascontiguousarray(shape.vertices, float),
                )
                for link, shapes in self.collision_shapes.items()
                for shape in shapes
            ],
            approach=tuple(float(x) for x in self.approach),
            thumb=tuple(float(x) for x in self.thumb),
            friction=float(self.friction),
        )

    # -- construction ----------------------------------------------------------------------
    @classmethod
    def barrett(cls) -> Hand:
        """The shipped Barrett BH8-280 (written by the project from the published numbers)."""
        return cls.from_urdf(BARRETT_URDF, spec=BARRETT_SPEC)

    @classmethod
    def from_urdf(cls, urdf: str | Path | None = None, spec: str | Path | None = None) -> Hand:
        """Load a hand from a URDF and its TOML grasp spec (format in the module doc)."""
        if spec is None:
            raise HandError("a grasp spec (TOML) is needed: URDF cannot say which joints close")
        spec_path = Path(spec)
        data = _read_spec(spec_path)
        source = f"{spec_path}"
        hand = data.get("hand")
        if not isinstance(hand, dict):
            raise HandError(f"{spec_path}: missing [hand] table")
        base = spec_path.parent
        if urdf is None:
            if not isinstance(hand.get("urdf"), str):
                raise HandError(f"{spec_path}: [hand] has no urdf (a file name) and none was given")
            urdf = base / hand["urdf"]
        packages = data.get("packages", {})
        if not isinstance(packages, dict) or not all(isinstance(v, str) for v in packages.values()):
            raise HandError(f"{source}: [packages] must map package names to folders")
        parsed = _parse_urdf(Path(urdf), {k: (base / v).resolve() for k, v in packages.items()})
        if "name" in hand:
            parsed.name = str(hand["name"])

        def vector(key: str, default: list[float]) -> np.ndarray:
            try:
                v = np.asarray(hand.get(key, default), dtype=float).reshape(3)
            except (TypeError, ValueError) as exc:
                raise HandError(f"{source}: [hand].{key} must be 3 numbers") from exc
            if not np.all(np.isfinite(v)) or np.linalg.norm(v) == 0:
                raise HandError(f"{source}: [hand].{key} must be a non-zero finite vector")
            return v / np.linalg.norm(v)

        dofs = _spec_dofs(data.get("dof", []), source)
        friction = _spec_number(hand, "friction", 1.0, f"{source}: [hand]")
        if not (np.isfinite(friction) and friction >= 0):
            raise HandError(f"{source}: [hand].friction must be a non-negative number")
        return cls(
            parsed,
            dofs,
            str(hand.get("palm_link", parsed.links[0] if parsed.links else "")),
            vector("approach", [0.0, 0.0, 1.0]),
            vector("thumb", [0.0, 1.0, 0.0]),
            friction,
            source,
        )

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
        v = self.default_dofs if dofs is None else as_float_array(dofs, "dofs", HandError)
        v = np.ascontiguousarray(v, dtype=float).reshape(-1)
        if v.size != len(self.dofs):
            raise HandError(f"{v.size} dof values for {len(self.dofs)} dofs {self.dof_names}")
        return v

    def joints(self, dofs: Any = None) -> dict[str, float]:
        """Joint name -> angle for DOF values (in :attr:`dof_names` order)."""
        q = self._model.joint_values(self._dofs(dofs))
        return dict(zip(self.joint_names, q.tolist(), strict=True))

    def link_poses(self, pose: Any = None, dofs: Any = None) -> dict[str, np.ndarray]:
        """Link name -> 4x4 pose in the object frame for the palm at ``pose`` and DOF values."""
        pose = np.eye(4) if pose is None else as_pose(pose)
        poses = self._model.link_poses(pose, self._dofs(dofs))
        return dict(zip(self.link_names, poses, strict=True))

    def link_poses_from_joints(self, pose: Any, joints: dict[str, float]) -> dict[str, np.ndarray]:
        """Link name -> 4x4 pose for the palm at ``pose`` and joint angles by name (missing
        joints at 0), e.g. ``grasp.joints`` after a breakaway."""
        q = np.array([float(joints.get(name, 0.0)) for name in self.joint_names])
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
    """``hand`` checked to be an :class:`Hand`; ``None`` is the shipped Barrett where
    ``default`` (and an :class:`InputError` otherwise, like any other value)."""
    if hand is None and default:
        return Hand.barrett()
    if not isinstance(hand, Hand):
        what = "an sg.Hand (or None for the Barrett)" if default else "an sg.Hand"
        raise InputError(
            f"hand must be {what}, got {hand!r}; load one with sg.Hand.barrett() or "
            "sg.Hand.from_urdf(...)"
        )
    return hand
