"""Grasp plans on disk: JSON and NumPy NPZ, written atomically, read back with checks.

JSON holds ``{"format", "version", "hand", "stats", "grasps": [...]}`` with one object per
grasp (its ``preshape`` optional: null or absent where unknown; its ``refined`` optional:
false where absent; its ``volume`` null where not computed; its ``quality_status`` and
``quality_reason`` optional, as in NPZ). Everything a grasp holds is kept but its quality's
wrench count, a diagnostic of the computation. NPZ holds stacked arrays over the N grasps: ``start_poses``/``poses``
(N, 4, 4), ``dofs`` (N, D), ``preshapes`` (N, D: the DOF values each grasp closed from; NaN
where unknown, and optional: plans written before it have none), ``refined`` (N,: whether
refinement found the grasp; optional, all false where absent), ``joints`` (N, J) with
``joint_names``, ``epsilon``, ``volume`` (NaN where not computed), ``force_closure``,
``quality_status`` and ``quality_reason`` (the quality's outcome, ``""`` for a grasp with no
quality, and why it is degenerate; optional: plans written before them derive the outcome from
``force_closure``), ``status``, ``node`` and ``level`` (−1 for none), contacts concatenated in
``contact_points``/``contact_normals`` (M, 3) and ``contact_links`` (M,) with grasp g's rows in
``contact_offsets[g]:contact_offsets[g+1]``, ``validated``, ``held``, ``slip``, ``rotation``,
``time_held``, ``lost_in``, ``duration``, the no-load control's ``control_tested``,
``control_held``, ``control_slip`` and ``control_rotation`` (optional, as the preshapes are),
and ``meta`` (a JSON string with format, version, hand
and stats: the fields of :class:`~sqgrasp_rs.plan_stats.PlanStats`, the rejected candidates under
``"rejected"``).
"""

from __future__ import annotations

import functools
import json
import math
import numbers
import os
import stat
import tempfile
import zipfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

import numpy as np

from . import _core
from ._arrays import as_path
from .errors import InputError, PlanError
from .plan_stats import PlanStats

PLAN_FORMAT = "sqgrasp_rs.grasp_plan"
#: The plan file format's version. 2 (2026-12-24) adds the quality's outcome and reason, a
#: null (NaN) volume where none was computed, grasps without a quality and the no-load
#: control's members; version 1 files load as before.
PLAN_VERSION = 2


#: How the temporary files of :func:`atomic_write` end (a folder's leftovers of a killed
#: writer are the files ``.*`` + this).
TEMPORARY_SUFFIX = ".tmp"


@functools.cache
def process_umask() -> int:
    """The process's umask, read once: from ``/proc/self/status`` where there is one, else by
    setting and restoring it. Setting it on every write would race with other threads, which
    would create files with the passing mask or read it as theirs. A program that changes its
    umask after its first save keeps the first one for the files saved here."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _write_target(path: str | Path, error: type[Exception]) -> tuple[Path, int]:
    """Where a save to ``path`` lands and the mode it gets: through a symbolic link to the
    file it names (the link stays), with an existing file's mode (else what open() gives).
    ``error`` for a path that is no path, a folder, something else that is not a regular file
    (a device, a pipe, a socket: renaming over it would replace it), a loop of links, or in a
    folder that does not exist."""
    if not isinstance(path, (str, os.PathLike)):
        raise error(f"the path to write must be a file path, got {type(path).__name__}")
    given = Path(path)
    target = Path(os.path.realpath(given)) if given.is_symlink() else given
    try:
        existing: os.stat_result | None = os.stat(target)
    except FileNotFoundError:
        existing = None  # a new file (or a link to one not made yet)
    except OSError as exc:  # a loop of links, a name too long, a folder not searchable ...
        raise error(f"{given}: cannot be written: {exc.strerror}") from None
    if existing is not None and stat.S_ISDIR(existing.st_mode):
        raise error(f"{given}: is a folder, not a file")
    if existing is not None and not stat.S_ISREG(existing.st_mode):
        raise error(f"{given}: is not a regular file (a device, pipe or socket); not replaced")
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise error(f"{given}: the directory {folder} does not exist")
    if existing is not None:
        return target, stat.S_IMODE(existing.st_mode)
    return target, 0o666 & ~process_umask()


def check_writable(path: str | Path, error: type[Exception] = InputError) -> None:
    """``error`` unless :func:`atomic_write` could write ``path``: its checks, and a file made
    and removed in its folder (for callers that check their outputs before long work)."""
    target, _ = _write_target(path, error)
    fd, probe = _temporary_beside(target, ".sqgrasp-probe.", "", error)
    os.close(fd)
    os.unlink(probe)


def _temporary_beside(
    path: Path, prefix: str, suffix: str, error: type[Exception]
) -> tuple[int, str]:
    """A new file in ``path``'s folder (``tempfile.mkstemp``), or ``error`` saying why none can
    be made there (read-only, ``/proc``)."""
    try:
        return tempfile.mkstemp(prefix=prefix, suffix=suffix, dir=path.parent)
    except OSError as exc:
        raise error(f"{path}: cannot write in {path.parent}: {exc.strerror or exc}") from None


@contextmanager
def atomic_write(
    path: str | Path, mode: str = "w", error: type[Exception] = InputError
) -> Iterator[IO[Any]]:
    """Open a temporary file beside ``path`` for writing; on success it is flushed, synced and
    renamed over ``path``, so an existing file survives any interruption intact (its mode is
    kept; a symbolic link is written through). ``error`` (the caller's class) for a path that
    cannot be written: not a path, a folder or another file that is not a regular one, a
    missing folder, a folder where no file can be made (read-only, ``/proc``); errors while
    writing (a full disk) are the ``OSError`` they are."""
    path, file_mode = _write_target(path, error)
    fd, tmp = _temporary_beside(path, f".{path.name}.", TEMPORARY_SUFFIX, error)
    try:
        # mkstemp makes the file private; give it the mode open() would, or the old file's.
        os.chmod(tmp, file_mode)
        with os.fdopen(fd, mode) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _grasp_to_dict(g: _core.Grasp) -> dict[str, Any]:
    v = g.validation
    return {
        "start_pose": g.start_pose.tolist(),
        "pose": g.pose.tolist(),
        "dofs": g.dofs.tolist(),
        "preshape": None if g.preshape is None else g.preshape.tolist(),
        "refined": g.refined,
        "joints": g.joints,
        "contact_points": g.contact_points.tolist(),
        "contact_normals": g.contact_normals.tolist(),
        "contact_links": g.contact_links,
        "status": g.status,
        "epsilon": g.epsilon,
        "volume": None if g.quality is None else g.quality.volume,
        "force_closure": bool(g.quality and g.quality.force_closure),
        "quality_status": None if g.quality is None else g.quality.status,
        "quality_reason": None if g.quality is None else g.quality.reason,
        "node": g.node,
        "level": g.level,
        "validation": None if v is None else v.to_dict(),
    }


def _pose(d: dict[str, Any], key: str) -> np.ndarray:
    pose = np.asarray(d[key], dtype=np.float64)
    # The sum is finite iff every entry is (short of overflow, which no pose reaches).
    if pose.shape != (4, 4) or not math.isfinite(pose.sum()):
        raise PlanError(f"{key} must be a finite 4x4 matrix, got shape {pose.shape}")
    return pose


def _rows(d: dict[str, Any], key: str, width: int | None) -> np.ndarray:
    """A float array of shape (K, width), or a flat one for ``width=None``."""
    a = np.asarray(d[key], dtype=np.float64)
    if a.size == 0:
        return a.reshape((0,) if width is None else (0, width))
    if (width is None and a.ndim != 1) or (width is not None and a.shape[1:] != (width,)):
        raise PlanError(f"{key} has shape {a.shape}")
    return a


def _index(value: Any, key: str) -> int | None:
    """A node id or level: None or an integer >= 0."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise PlanError(f"{key} must be an integer >= 0 or null, got {value!r}")
    return int(value)


def _grasp_from_dict(d: dict[str, Any]) -> _core.Grasp:
    if not isinstance(d, dict):
        raise PlanError(f"a grasp must be an object, got {type(d).__name__}")
    quality = _quality(d)
    v = d.get("validation")
    if v is not None and not isinstance(v, dict):
        raise PlanError(f"validation must be an object or null, got {type(v).__name__}")
    links, joints = d["contact_links"], d["joints"]
    if not isinstance(links, list) or not all(isinstance(k, str) for k in links):
        raise PlanError("contact_links must be a list of link names")
    if not isinstance(joints, dict):
        raise PlanError("joints must map joint names to angles")
    return _core.Grasp(
        _pose(d, "start_pose"),
        _pose(d, "pose"),
        _rows(d, "dofs", None),
        joints,
        _rows(d, "contact_points", 3),
        _rows(d, "contact_normals", 3),
        links,
        str(d["status"]),
        quality,
        _index(d["node"], "node"),
        _index(d["level"], "level"),
        None if v is None else _core.Validation(**v),
        _preshape(d),
        _refined(d),
    )


def _quality(d: dict[str, Any]) -> _core.GraspQuality | None:
    """A grasp's quality: None for a grasp that has none; the outcome from ``quality_status``
    where the file has it, else (plans that predate it) from ``force_closure``."""
    closed = d["force_closure"]
    if not isinstance(closed, bool | np.bool_):
        raise PlanError(f"force_closure must be true or false, got {closed!r}")
    outcome = d.get("quality_status", _NO_FIELD)
    if outcome is None:
        return None
    if outcome is _NO_FIELD:
        outcome = "force_closed" if closed else "not_force_closed"
    elif not isinstance(outcome, str) or bool(closed) != (outcome == "force_closed"):
        raise PlanError(f"quality_status {outcome!r} does not match force_closure {closed!r}")
    reason = d.get("quality_reason")
    if reason is not None and not isinstance(reason, str):
        raise PlanError(f"quality_reason must be text or null, got {type(reason).__name__}")
    volume = d["volume"]
    return _core.GraspQuality(
        float(d["epsilon"]), None if volume is None else float(volume), outcome, reason
    )


#: Marks a field a file does not have (``None`` is a value of some fields).
_NO_FIELD = object()


def _refined(d: dict[str, Any]) -> bool:
    """Whether refinement found a grasp: false when absent (plans that predate the field)."""
    refined = d.get("refined", False)
    if not isinstance(refined, bool | np.bool_):
        raise PlanError(f"refined must be true or false, got {refined!r}")
    return bool(refined)


def _preshape(d: dict[str, Any]) -> np.ndarray | None:
    """A grasp's preshape: None when absent, null or (from an NPZ) all NaN."""
    if d.get("preshape") is None:
        return None
    p = _rows(d, "preshape", None)
    return None if p.size and np.isnan(p).all() else p


def _meta(hand: str, stats: PlanStats) -> dict[str, Any]:
    return {
        "format": PLAN_FORMAT,
        "version": PLAN_VERSION,
        "hand": hand,
        "stats": stats.to_dict(),
    }


def plan_arrays(grasps: list[_core.Grasp], hand: str, stats: PlanStats) -> dict[str, Any]:
    """The NPZ members of a plan (see the module doc)."""
    gs = grasps
    names = list(gs[0].joints) if gs else []
    width = len(gs[0].dofs) if gs else 0  # an empty plan's arrays are (0, 0)
    offsets = np.cumsum([0] + [len(g.contact_links) for g in gs])
    vals = [g.validation for g in gs]

    def stack(rows: list[np.ndarray], shape: tuple[int, ...]) -> np.ndarray:
        return np.concatenate(rows) if rows else np.zeros((0, *shape))

    def per(key: Callable[[Any], Any], dtype: Any) -> np.ndarray:
        return np.array([key(x) for x in vals], dtype=dtype)

    return {
        "meta": np.array(json.dumps(_meta(hand, stats))),
        "start_poses": np.array([g.start_pose for g in gs], float).reshape(-1, 4, 4),
        "poses": np.array([g.pose for g in gs], float).reshape(-1, 4, 4),
        "dofs": np.array([g.dofs for g in gs], float).reshape(len(gs), width),
        _OPTIONAL_PRESHAPES: np.array(
            [np.full(len(g.dofs), np.nan) if g.preshape is None else g.preshape for g in gs],
            float,
        ).reshape(len(gs), width),
        _OPTIONAL_REFINED: np.array([g.refined for g in gs], bool),
        "joint_names": np.array(names, dtype=str),
        "joints": np.array([[g.joints[n] for n in names] for g in gs], float).reshape(
            len(gs), len(names)
        ),
        "epsilon": np.array([g.epsilon for g in gs], float),
        "volume": _volumes(gs),
        "force_closure": np.array([bool(g.quality and g.quality.force_closure) for g in gs]),
        _OPTIONAL_QUALITY[0]: np.array(
            ["" if g.quality is None else g.quality.status for g in gs], str
        ),
        _OPTIONAL_QUALITY[1]: np.array([(g.quality and g.quality.reason) or "" for g in gs], str),
        "status": np.array([g.status for g in gs], dtype=str),
        "node": np.array([-1 if g.node is None else g.node for g in gs], int),
        "level": np.array([-1 if g.level is None else g.level for g in gs], int),
        "contact_offsets": offsets.astype(int),
        "contact_points": stack([g.contact_points for g in gs], (3,)),
        "contact_normals": stack([g.contact_normals for g in gs], (3,)),
        "contact_links": np.array([k for g in gs for k in g.contact_links], dtype=str),
        "validated": np.array([v is not None for v in vals], bool),
        "held": per(lambda v: bool(v and v.held), bool),
        "slip": per(lambda v: np.nan if v is None else v.slip, float),
        "rotation": per(lambda v: np.nan if v is None else v.rotation, float),
        "time_held": per(lambda v: np.nan if v is None else v.time_held, float),
        "lost_in": per(lambda v: "" if v is None else (v.lost_in or ""), str),
        "duration": per(lambda v: np.nan if v is None else v.duration, float),
        _OPTIONAL_CONTROL[0]: per(lambda v: v is not None and v.control_held is not None, bool),
        _OPTIONAL_CONTROL[1]: per(lambda v: bool(v and v.control_held), bool),
        _OPTIONAL_CONTROL[2]: per(lambda v: _or_nan(v and v.control_slip), float),
        _OPTIONAL_CONTROL[3]: per(lambda v: _or_nan(v and v.control_rotation), float),
    }


def _or_nan(value: float | None) -> float:
    return np.nan if value is None else value


def _volumes(grasps: list[_core.Grasp]) -> np.ndarray:
    """The grasps' GWS volumes, NaN where not computed (the deferred ones in parallel)."""
    _core.grasp_volumes(grasps)
    return np.array([_or_nan(g.quality and g.quality.volume) for g in grasps], float)


def plan_document(grasps: list[_core.Grasp], hand: str, stats: PlanStats) -> dict[str, Any]:
    """The JSON document of a plan (see the module doc)."""
    _core.grasp_volumes(grasps)  # the deferred volumes, in parallel
    return {**_meta(hand, stats), "grasps": [_grasp_to_dict(g) for g in grasps]}


def save_plan(path: str | Path, grasps: list[_core.Grasp], hand: str, stats: PlanStats) -> Path:
    """Write a plan atomically: NPZ for a ``.npz`` suffix (any case), JSON otherwise."""
    path = as_path(path, "path")
    if path.suffix.lower() == ".npz":
        with atomic_write(path, "wb", PlanError) as f:
            np.savez_compressed(f, **plan_arrays(grasps, hand, stats))
    else:
        with atomic_write(path, "w", PlanError) as f:
            json.dump(plan_document(grasps, hand, stats), f)
    return path


#: Default of ``max_bytes`` in :func:`read_plan`: the most bytes a plan file may hold (a JSON
#: file's size; the declared, uncompressed sizes of an NPZ's members together), 1 GiB.
MAX_PLAN_BYTES = 2**30

#: NPZ members of a plan: their number of dimensions and the dtype kinds they may have.
_MEMBERS = {
    "meta": (0, "U"),
    "start_poses": (3, "f"),
    "poses": (3, "f"),
    "dofs": (2, "f"),
    "joint_names": (1, "U"),
    "joints": (2, "f"),
    "epsilon": (1, "f"),
    "volume": (1, "f"),
    "force_closure": (1, "b"),
    "status": (1, "U"),
    "node": (1, "iu"),
    "level": (1, "iu"),
    "contact_offsets": (1, "iu"),
    "contact_points": (2, "f"),
    "contact_normals": (2, "f"),
    "contact_links": (1, "U"),
    "validated": (1, "b"),
    "held": (1, "b"),
    "slip": (1, "f"),
    "rotation": (1, "f"),
    "time_held": (1, "f"),
    "lost_in": (1, "U"),
    "duration": (1, "f"),
}
#: The NPZ member of the preshapes, optional (plans written before it lack it).
_OPTIONAL_PRESHAPES = "preshapes"
#: The NPZ member of the refined flags, optional (plans written before it lack it).
_OPTIONAL_REFINED = "refined"
#: The NPZ members of the quality's outcome and reason, optional (as the preshapes are).
_OPTIONAL_QUALITY = ("quality_status", "quality_reason")
#: The NPZ members of the no-load control: whether it ran, its verdict, slip and rotation;
#: optional (as the preshapes are).
_OPTIONAL_CONTROL = ("control_tested", "control_held", "control_slip", "control_rotation")
#: Members with one row per grasp (the first dimension is the grasp count).
_PER_GRASP = [k for k in _MEMBERS if k not in ("meta", "joint_names") and "contact" not in k]


def check_npz_sizes(z: Any, max_bytes: int) -> None:
    """PlanError unless the members' declared sizes (zip directory and .npy headers) add up to
    at most ``max_bytes``, each header matching its data: checked before anything is
    decompressed, so that a small archive declaring huge members (a zip bomb) is refused."""
    total = 0
    for info in z.zip.infolist():
        total += info.file_size
        if total > max_bytes:
            raise PlanError(
                f"the members declare more than {max_bytes} bytes (max_bytes); "
                "pass a larger max_bytes to read a plan this big"
            )
        with z.zip.open(info) as f:
            major, minor = np.lib.format.read_magic(f)
            if (major, minor) == (1, 0):
                shape, _, dtype = np.lib.format.read_array_header_1_0(f)
            else:
                shape, _, dtype = np.lib.format.read_array_header_2_0(f)
            data = info.file_size - f.tell()
        if int(np.prod(shape, dtype=object)) * dtype.itemsize > data:
            raise PlanError(f"member {info.filename!r} declares shape {shape}, beyond its data")


def _check_members(a: dict[str, np.ndarray]) -> int:
    """PlanError unless every member has its dimensions, dtype and length; the grasp count."""
    for k, (ndim, kinds) in _MEMBERS.items():
        if a[k].ndim != ndim:
            raise PlanError(f"member {k!r} has {a[k].ndim} dimensions, expected {ndim}")
        if a[k].size and a[k].dtype.kind not in kinds:
            raise PlanError(f"member {k!r} has dtype {a[k].dtype}")
    n = len(a["epsilon"])
    wrong = [k for k in _PER_GRASP if len(a[k]) != n]
    if wrong:
        raise PlanError(f"members {wrong} do not have one row per grasp ({n})")
    for k in ("start_poses", "poses"):
        if a[k].shape[1:] != (4, 4):
            raise PlanError(f"member {k!r} has shape {a[k].shape}, expected ({n}, 4, 4)")
    if a["joints"].shape[1] != len(a["joint_names"]):
        raise PlanError("joints do not match joint_names")
    off = a["contact_offsets"]
    m = len(a["contact_links"])
    if (
        len(off) != n + 1
        or off[0] != 0
        or off[-1] != m
        or np.any(np.diff(off) < 0)
        or a["contact_points"].shape != (m, 3)
        or a["contact_normals"].shape != (m, 3)
    ):
        raise PlanError("contact offsets, points, normals and links do not match")
    return n


def _optional_member(z: Any, name: str, shape: tuple[int, ...], kind: str) -> np.ndarray | None:
    """An optional NPZ member (None where the plan predates it), checked for its shape and
    dtype kind."""
    if name not in z.files:
        return None
    m = z[name]
    if m.shape != shape or (m.size and m.dtype.kind != kind):
        raise PlanError(
            f"member {name!r} has shape {m.shape} and dtype {m.dtype}; "
            f"expected shape {shape} of dtype kind {kind!r}"
        )
    return m


def _dicts_from_npz(z: Any) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """The meta dict and one dict per grasp; each member is read once (linear in the plan)."""
    missing = [k for k in _MEMBERS if k not in z.files]
    if missing:
        raise PlanError(f"missing members {missing}")
    a = {k: z[k] for k in _MEMBERS}
    n = _check_members(a)
    preshapes = _optional_member(z, _OPTIONAL_PRESHAPES, a["dofs"].shape, "f")
    refined = _optional_member(z, _OPTIONAL_REFINED, (n,), "b")
    if refined is None:
        refined = np.zeros(n, bool)
    quality = [_optional_member(z, k, (n,), "U") for k in _OPTIONAL_QUALITY]
    members = [
        _optional_member(z, k, (n,), kind)
        for k, kind in zip(_OPTIONAL_CONTROL, "bbff", strict=True)
    ]
    control = [c for c in members if c is not None]
    if control and len(control) < len(members):
        raise PlanError(f"the no-load control needs all of {list(_OPTIONAL_CONTROL)}, or none")
    meta = json.loads(str(a["meta"]))
    names = [str(x) for x in a["joint_names"]]
    off = a["contact_offsets"].astype(int)
    arrays = ("meta", "joint_names", "start_poses", "poses", "dofs", "contact_points")
    lists = {k: a[k].tolist() for k in _MEMBERS if k not in (*arrays, "contact_normals")}
    out = []
    for g in range(n):
        lo, hi = off[g], off[g + 1]
        validation = None
        if lists["validated"][g]:
            validation = {
                "held": bool(lists["held"][g]),
                "slip": lists["slip"][g],
                "rotation": lists["rotation"][g],
                "time_held": lists["time_held"][g],
                "lost_in": str(lists["lost_in"][g]) or None,
                "duration": lists["duration"][g],
            }
            if control and control[0][g]:
                validation["control_held"] = bool(control[1][g])
                validation["control_slip"] = float(control[2][g])
                validation["control_rotation"] = float(control[3][g])
        out.append(
            {
                "start_pose": a["start_poses"][g],
                "pose": a["poses"][g],
                "dofs": a["dofs"][g],
                "preshape": None if preshapes is None else preshapes[g],
                "refined": bool(refined[g]),
                "joints": dict(zip(names, lists["joints"][g], strict=True)),
                "contact_points": a["contact_points"][lo:hi],
                "contact_normals": a["contact_normals"][lo:hi],
                "contact_links": lists["contact_links"][lo:hi],
                "status": lists["status"][g],
                "epsilon": lists["epsilon"][g],
                "volume": None if math.isnan(lists["volume"][g]) else lists["volume"][g],
                "force_closure": lists["force_closure"][g],
                **_npz_quality(quality, g),
                "node": None if lists["node"][g] < 0 else lists["node"][g],
                "level": None if lists["level"][g] < 0 else lists["level"][g],
                "validation": validation,
            }
        )
    return meta, out


def _npz_quality(members: list[np.ndarray | None], g: int) -> dict[str, Any]:
    """Grasp g's ``quality_status`` and ``quality_reason`` fields (none where the plan
    predates them; ``""`` is None)."""
    status, reason = members
    if status is None:
        return {}
    return {
        "quality_status": str(status[g]) or None,
        "quality_reason": None if reason is None else str(reason[g]) or None,
    }


def _read_document(path: Path, max_bytes: int) -> tuple[Any, Any]:
    """(meta or JSON document, grasp dicts) of a plan file, sizes checked first."""
    if path.suffix.lower() == ".npz":
        with open(path, "rb") as f:  # an unreadable file fails here, as what it is
            is_zip = zipfile.is_zipfile(f)
        if not is_zip:
            # np.load would take it for a pickle and say so, which misleads.
            raise PlanError("the file is not an NPZ archive (a zip of arrays)")
        with np.load(path, allow_pickle=False) as z:
            check_npz_sizes(z, max_bytes)
            return _dicts_from_npz(z)
    size = path.stat().st_size
    if size > max_bytes:
        raise PlanError(f"the file holds {size} bytes, more than max_bytes = {max_bytes}")
    data = json.loads(path.read_bytes())
    return data, data.get("grasps", []) if isinstance(data, dict) else []


def read_plan(
    path: str | Path, max_bytes: int = MAX_PLAN_BYTES
) -> tuple[list[_core.Grasp], PlanStats, str]:
    """(grasps, stats, hand name) of a plan file written by :func:`save_plan`; a
    :class:`PlanError` for anything that is not a well-formed plan, or one larger than
    ``max_bytes`` (see :data:`MAX_PLAN_BYTES`)."""
    path = as_path(path, "path")
    if isinstance(max_bytes, bool) or not isinstance(max_bytes, numbers.Integral) or max_bytes < 1:
        raise InputError(f"max_bytes must be a whole number of bytes >= 1, got {max_bytes!r}")
    try:
        data, grasp_dicts = _read_document(path, int(max_bytes))
    except PlanError as exc:
        raise PlanError(f"{path}: malformed grasp plan: {exc}") from None
    except MemoryError:
        raise PlanError(f"{path}: the plan does not fit in memory") from None
    except Exception as exc:  # OSError, ValueError, zipfile.BadZipFile, RecursionError, ...
        raise PlanError(f"{path}: cannot read a grasp plan: {exc}") from exc
    if not isinstance(data, dict) or data.get("format") != PLAN_FORMAT:
        raise PlanError(f"{path}: not a grasp plan")
    version = data.get("version")
    if (
        isinstance(version, bool)
        or not isinstance(version, int)
        or not 1 <= version <= PLAN_VERSION
    ):
        raise PlanError(f"{path}: plan format version {version!r} is not supported")
    if not isinstance(grasp_dicts, list):
        raise PlanError(f"{path}: malformed grasp plan (grasps)")
    try:
        stats = PlanStats.from_dict(data.get("stats"))
    except PlanError as exc:
        raise PlanError(f"{path}: malformed grasp plan: {exc}") from None
    if not isinstance(data.get("hand", ""), str):
        raise PlanError(f"{path}: malformed grasp plan (the hand's name)")
    try:
        grasps = [_grasp_from_dict(d) for d in grasp_dicts]
    except KeyError as exc:
        raise PlanError(f"{path}: malformed grasp entry: no field {exc}") from None
    except Exception as exc:  # PlanError, InputError, TypeError, ValueError, OverflowError...
        raise PlanError(f"{path}: malformed grasp entry: {exc}") from None
    return grasps, stats, str(data.get("hand", ""))
