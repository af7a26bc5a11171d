"""Grasp datasets: plan every (mesh, hand) pair of a collection into Parquet tables.

``plan_dataset`` runs :func:`sqgrasp_rs.plan_grasps` once per mesh and hand, on a pool of
worker processes (``backend="local"``) or as Ray tasks (``backend="ray"``), and writes under
``out``::

    grasps.parquet     one row per grasp (GRASP_COLUMNS)
    objects.parquet    one row per (mesh, hand): status ok / failed / timeout (OBJECT_COLUMNS)
    plans/KEY.npz      each planned object's GraspPlan (GraspPlan.save's NPZ schema)
    parts/KEY.*.parquet  the per-object results the two tables are compacted from

``KEY`` is ``<mesh sha256, 16 hex>-<hand>-<options hash>``: an entry is identified by the mesh
file's content, the hand and the planning options, not by its path (a file with the bytes of
an earlier one of the batch is planned once, under the first path: a warning and
``DatasetResult.same_files`` say which). Each entry is committed by
renaming its object part into place after its plan and grasp part (every file is written to a
temporary name in its folder, flushed and renamed), so a killed batch leaves whole entries or
none; a rerun with the same ``out`` skips the committed ones and plans the rest. The two tables
are rewritten (also by rename) from the parts of the batch's entries at the end of every run.
"""

from __future__ import annotations

import contextlib
import hashlib
import inspect
import json
import os
import socket
import sys
import tempfile
import threading
import time
import warnings
from collections import Counter, deque
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import asdict, dataclass, field
from multiprocessing import connection, get_context
from pathlib import Path
from typing import Any

import numpy as np

from ._arrays import as_count, as_list, as_path, as_real
from .errors import InputError, SqgraspError
from .hand import HAND_ALIASES, SHIPPED_HANDS, is_shipped_name
from .mesh import check_units
from .plan_io import TEMPORARY_SUFFIX, atomic_write

__all__ = [
    "GRASP_COLUMNS",
    "OBJECT_COLUMNS",
    "DatasetEntry",
    "DatasetProgress",
    "DatasetResult",
    "plan_dataset",
]

#: Backends of plan_dataset.
BACKENDS = ("local", "ray")
#: Default per-object time limit (seconds): a 15k-triangle tree plan takes under 2 s.
DEFAULT_TIMEOUT = 600.0
#: Longest single wait for the workers (seconds): a longer time limit is waited out in turns
#: (the system's wait refuses a timeout of 1e300 s).
MAX_WAIT = 3600.0
#: A worker that dies this many times in a row before taking a task means the pool cannot start.
MAX_START_FAILURES = 3
#: How often a worker checks that the batch that started it is still alive (seconds).
PARENT_POLL = 0.5
#: Ray's switch (ray_constants.ENABLE_RAY_CLUSTERS_ENV_VAR) that, off, makes a locally started
#: Ray use 127.0.0.1 as its node address, so that none of its servers listens on the network.
RAY_LOCAL_ONLY_ENV = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"
#: plan_grasps arguments plan_dataset sets itself or cannot write into a dataset's options.
UNSUPPORTED_OPTIONS = ("mesh", "hand", "progress", "options")
#: plan_grasps options added after datasets were first written: left out of an entry's options
#: (and so of its key) while unset, so that a dataset planned before keeps its entries.
ADDED_OPTIONS = ("validate_best",)

#: The grasps table: one row per grasp, best ε first within each object and hand.
GRASP_COLUMNS = {
    "object_id": "the mesh's path relative to the batch's common folder, without suffix "
    "(with it where two ids would be the same)",
    "path": "the mesh file as given",
    "mesh_sha256": "SHA-256 of the mesh file's bytes (hex)",
    "hand": "the hand as given: a shipped hand's name or the grasp spec's (or URDF's) path",
    "options": "hash of the planning options (objects.options_json has them)",
    "rank": "1 for the best ε of the object, 2 for the next, ...",
    "pose": "palm pose after the approach, 4x4 row-major (16 float64), object frame, metres",
    "start_pose": "palm pose the approach started from, as pose (where a re-simulation starts)",
    "preshape": "DOF values the hand closed from (objects.dof_names order)",
    "refined": "whether the planner's refinement found the grasp (near a best grasp)",
    "dofs": "DOF values after closing (objects.dof_names order)",
    "joints": "joint values after closing (objects.joint_names order)",
    "epsilon": "Ferrari-Canny ε (L1); > 0 means force closure",
    "volume": "volume of the grasp wrench space",
    "level": "cut of the tree the grasp came from (null: uniform strategy)",
    "node": "tree node id (null: uniform strategy)",
    "contacts": "number of contacts",
    "held": "shake test: object kept (null unless validate=True; beyond validate_best too)",
    "slip": "shake test: largest slip of the centre of mass in the palm frame (m)",
    "rotation": "shake test: largest rotation relative to the palm (rad)",
}

#: The objects table: one row per (mesh, hand) of the batch.
OBJECT_COLUMNS = {
    "object_id": "as in the grasps table",
    "path": "as in the grasps table",
    "mesh_sha256": "null when the file could not be read",
    "hand": "as in the grasps table",
    "hand_name": "the hand's own name",
    "options": "hash of the planning options",
    "options_json": "the planning options (JSON)",
    "status": "ok, failed or timeout",
    "error": "why it failed (null when ok)",
    "notes": "warnings raised while planning (units guessed, ...)",
    "faces": "triangles of the loaded mesh",
    "grasps": "grasps in the grasps table",
    "candidates": "candidates generated",
    "simulated": "candidates simulated on the mesh",
    "force_closed": "grasps with ε > 0",
    "stable": "grasps with ε ≥ threshold",
    "best_epsilon": "largest ε (null without grasps)",
    "seconds": "wall time of the object in its worker (load, plan, NPZ), or until it was killed",
    "plan_seconds": "plan_grasps' own seconds",
    "peak_rss_mb": "peak resident memory of the worker process so far (MiB)",
    "worker": "host:pid of the worker",
    "timeout": "the time limit the object ran under (s; null: none)",
    "plan_file": "the plan's NPZ, relative to out (null when not planned)",
    "dof_names": "names of the dofs column's entries",
    "joint_names": "names of the joints column's entries",
    "finished": "when the entry was committed (UTC)",
}


@dataclass(frozen=True)
class DatasetEntry:
    """One (mesh, hand) pair of a batch."""

    object_id: str
    path: str
    mesh_sha256: str | None
    hand: str
    hand_key: str
    options: str

    @property
    def key(self) -> str:
        """Identity of the entry's files: content hash, hand and options (not the path)."""
        if self.mesh_sha256 is None:
            tag = "path" + hashlib.sha256(self.path.encode()).hexdigest()[:12]
        else:
            tag = self.mesh_sha256[:16]
        return f"{tag}-{self.hand_key}-{self.options}"


@dataclass
class DatasetProgress:
    """What ``progress`` receives: ``kind`` is "start" (an entry went to a worker), "done"
    (an entry was committed) or "skip" (an entry was already committed by an earlier run)."""

    kind: str
    entry: DatasetEntry
    done: int
    total: int
    grasps: int
    failed: int
    elapsed: float
    planned: int
    status: str | None = None
    worker: int | None = None


@dataclass
class DatasetResult:
    """What a batch did; the tables are ``grasps_path`` and ``objects_path``."""

    out: Path
    entries: int
    planned: int
    skipped: int
    ok: int
    failed: int
    timeout: int
    grasps: int
    seconds: float
    grasps_path: Path
    objects_path: Path
    failures: list[tuple[str, str, str]] = field(default_factory=list)
    #: (path, path planned instead) of each mesh file with the same bytes as an earlier one
    #: of the batch: it has no rows of its own.
    same_files: list[tuple[str, str]] = field(default_factory=list)

    def summary(self) -> str:
        rate = 60.0 * self.planned / self.seconds if self.seconds > 0 else 0.0
        lines = [
            f"batch    {self.entries} entries: {self.ok} ok, {self.failed} failed, "
            f"{self.timeout} timed out; {self.planned} planned now, {self.skipped} already done",
            f"grasps   {self.grasps} in {self.grasps_path}",
            f"objects  {self.objects_path}",
            f"time     {self.seconds:.1f} s"
            + (f" ({rate:.1f} objects / min planned)" if self.planned else " (nothing to plan)"),
        ]
        lines += [f"failed   {oid} [{hand}]: {err}" for oid, hand, err in self.failures]
        lines += [
            f"same     {path}: the bytes of {kept}, planned once" for path, kept in self.same_files
        ]
        return "\n".join(lines)


def plan_dataset(
    meshes: str | os.PathLike[str] | Iterable[str | os.PathLike[str]],
    hands: str | Sequence[str] = "barrett",
    *,
    out: str | os.PathLike[str],
    backend: str = "local",
    workers: int | None = None,
    timeout: float | None = DEFAULT_TIMEOUT,
    address: str | None = None,
    num_cpus: int = 1,
    threads: int | None = None,
    units: str = "auto",
    retry_failed: bool = False,
    progress: Callable[[DatasetProgress], None] | None = None,
    **plan_options: Any,
) -> DatasetResult:
    """Plan grasps for every mesh and hand into Parquet tables under ``out`` (module doc).

    ``meshes``: a folder (its mesh files, recursively), a text file listing one path per line
    (relative to the list; ``#`` comments), one mesh file, or an iterable of mesh files and
    folders. ``hands``: a shipped hand's name (``sg.Hand.shipped_names()``, or ``"barrett"``),
    a grasp spec TOML path or a URDF path (its spec inferred; ``sg.hand.load_hand``), or
    several.
    ``plan_options`` go to :func:`sqgrasp_rs.plan_grasps` (``n``, ``strategy``, ``spacing``,
    ``seed``, ``validate``, ...; obstacles only as ``sg.Plane``) and ``units`` to
    :func:`sqgrasp_rs.load_mesh`.

    ``backend="local"``: ``workers`` processes (default: the CPU count) with ``threads`` core
    threads each (default: CPUs / workers). ``backend="ray"``: one Ray task per entry with
    ``num_cpus`` CPUs (and as many core threads), at most ``workers`` at once (default: as
    many as the cluster has room for), on the cluster at ``address`` ("auto" or host:port), or
    on a local Ray started (bound to 127.0.0.1) and stopped here when none is given and none is
    running; every node must see the mesh paths and have sqgrasp_rs installed.

    ``hands`` that name one hand twice (``"barrett"`` and ``"barrett_bh8_280"``, or one file by
    two paths) plan it once, under the name given first. ``out`` is the dataset folder (made
    if missing; not a file, not ""). The arguments, ``units`` and every hand (loaded once
    here) are checked before anything is written: an InputError or HandError.

    ``timeout``: seconds per object, any number > 0 (1e300 too); None, 0 or inf: no limit;
    NaN and negatives are an InputError. A mesh that fails to load or plan, crashes its
    worker or runs past ``timeout`` seconds (the worker is killed) becomes an objects row with
    status "failed" or "timeout" and the reason; the batch goes on.

    A rerun with the same ``out`` skips committed entries, except those without a content hash
    (unreadable files), timeouts when ``timeout`` is now larger, and every failure with
    ``retry_failed=True``. Two batches must not share ``out`` at once. ``progress`` gets a
    :class:`DatasetProgress` per start, commit and skip.
    """
    t0 = time.perf_counter()
    if backend not in BACKENDS:
        raise InputError(f"backend must be one of {BACKENDS}, got {backend!r}")
    for name, value in (("workers", workers), ("threads", threads), ("num_cpus", num_cpus)):
        if value is not None and as_count(value, name) < 1:
            raise InputError(f"{name} must be at least 1, got {value}")
    timeout = _time_limit(timeout)
    _require_pyarrow()
    check_units(units)
    options, options_json, opt_hash = _canonical_options(plan_options, units)
    out = _out_folder(out)
    paths, hand_keys = _collect(meshes), _hand_keys(hands)
    _check_hands(hand_keys)
    store = _Store(out)
    with store.locked():
        entries, same_files = _entries(paths, hand_keys, opt_hash)
        todo = [e for e in entries if not store.is_done(e, timeout, retry_failed)]
        for e, damage in store.damaged:
            warnings.warn(
                f"{e.path} [{e.hand}]: the committed entry {e.key} is damaged ({damage}); "
                "planning it again",
                stacklevel=2,
            )
        tracker = _Tracker(entries, progress, t0)
        todo_keys = {e.key for e in todo}
        for e in entries:
            if e.key not in todo_keys:
                tracker.skip(e, store.grasp_count(e))
        base = {"options": options, "units": units, "options_json": options_json}
        tasks = [dict(base, entry=asdict(e), key=e.key, timeout=timeout) for e in todo]

        def commit(task: dict[str, Any], result: dict[str, Any]) -> None:
            entry = DatasetEntry(**task["entry"])
            store.commit(entry, task, result)
            tracker.done(entry, result)

        if tasks and backend == "local":
            n = min(int(workers or os.cpu_count() or 1), len(tasks))
            per = int(threads) if threads else max(1, (os.cpu_count() or 1) // n)
            _LocalPool(n, per).run(tasks, timeout, tracker.start, commit)
        elif tasks:
            _run_ray(tasks, workers, num_cpus, address, timeout, tracker.start, commit)
        counts = store.compact(entries)
    return DatasetResult(
        out=out,
        entries=len(entries),
        planned=len(todo),
        skipped=len(entries) - len(todo),
        seconds=time.perf_counter() - t0,
        grasps_path=store.grasps_path,
        objects_path=store.objects_path,
        same_files=same_files,
        **counts,
    )


def _time_limit(timeout: Any) -> float | None:
    """``timeout`` as plan_dataset's per-object limit: seconds > 0, or None for no limit (None,
    0 or inf); an InputError for NaN, a negative or anything but a number."""
    if timeout is None:
        return None
    seconds = as_real(timeout, "timeout")
    if not seconds >= 0:
        raise InputError(f"timeout must be seconds >= 0 (0 or inf: no limit), got {seconds}")
    return None if seconds in (0.0, float("inf")) else seconds


def _out_folder(out: Any) -> Path:
    """``out`` as the dataset folder: an InputError for "", an existing file, or a path
    through a file."""
    if isinstance(out, (str, os.PathLike)) and not os.fspath(out):
        raise InputError('out must name a folder, got ""')
    path = as_path(out, "out")
    existing = path
    try:
        while not existing.exists():
            existing = existing.parent
        is_folder = existing.is_dir()
    except OSError as exc:
        raise InputError(f"{str(path)[:200]}: cannot be used as out: {exc.strerror}") from None
    if not is_folder:
        what = "exists" if existing == path else f"{existing} exists"
        raise InputError(f"{path}: {what} and is not a directory")
    return path


def _require_pyarrow() -> None:
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        raise InputError(
            "plan_dataset writes Parquet with pyarrow: pip install 'sqgrasp_rs[dataset]'"
        ) from None


# ----------------------------------------------------------------------------- inputs


def _collect(meshes: Any) -> list[Path]:
    """The mesh paths of a folder, list file, single file or iterable, in a stable order."""
    from .mesh import SUPPORTED_FORMATS

    def folder(path: Path) -> list[Path]:
        found = (p for p in path.rglob("*") if p.suffix.lower().lstrip(".") in SUPPORTED_FORMATS)
        return sorted(p for p in found if p.is_file())

    if isinstance(meshes, (str, os.PathLike)):
        source = Path(meshes)
        if not source.exists():
            raise InputError(f"{source}: no such folder or file")
        if source.is_dir():
            paths = folder(source)
        elif source.suffix.lower().lstrip(".") in SUPPORTED_FORMATS:
            paths = [source]
        else:
            paths = _read_list(source)
    else:  # folders in the iterable are expanded; anything else is taken as a mesh file
        items = as_list(meshes, "meshes")
        bad = next((m for m in items if not isinstance(m, (str, os.PathLike))), None)
        if bad is not None:
            raise InputError(f"meshes must be paths, got {type(bad).__name__}")
        paths = [q for p in map(Path, items) for q in (folder(p) if p.is_dir() else [p])]
    if not paths:
        raise InputError(f"no mesh files in {meshes}")
    unique = list(dict.fromkeys(Path(os.path.abspath(p)) for p in paths))
    return unique


def _read_list(path: Path) -> list[Path]:
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read the list of meshes: {exc}") from exc
    names = [line.strip() for line in lines]
    return [path.parent / n for n in names if n and not n.startswith("#")]


def _object_ids(paths: list[Path]) -> list[str]:
    """Paths relative to their common folder, without suffix; with it for every path whose id
    would be another's, until none is (x.obj beside x.stl is "x.obj", and then x.obj.stl is
    "x.obj.stl"): unique, fixed by the paths alone, and bare wherever nothing clashes."""
    root = Path(os.path.commonpath([p.parent for p in paths]))
    rel = [p.relative_to(root) for p in paths]
    whole = [r.as_posix() for r in rel]  # unique: the paths are
    ids = [r.with_suffix("").as_posix() for r in rel]
    while True:
        counts = Counter(ids)
        clashing = [i for i, oid in enumerate(ids) if counts[oid] > 1 and oid != whole[i]]
        if not clashing:
            return ids
        for i in clashing:
            ids[i] = whole[i]


def _file_sha256(path: Path) -> str | None:
    digest = hashlib.sha256()
    try:
        with open(path, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                digest.update(block)
    except OSError:
        return None
    return digest.hexdigest()


def _hand_keys(hands: str | Sequence[str]) -> list[tuple[str, str]]:
    """(hand as given, file-name-safe key with the spec's content hash) of each distinct hand,
    in the order given: a hand named again (an alias of a shipped hand, a file by another
    path, or a copy of a file: the same key) is left out."""
    names = [hands] if isinstance(hands, (str, os.PathLike)) else as_list(hands, "hands")
    bad = next((h for h in names if not isinstance(h, (str, os.PathLike))), None)
    if bad is not None:
        raise InputError(f"hands must be names or paths, got {type(bad).__name__}")
    if not names:
        raise InputError("hands must name at least one hand")
    keys: dict[str, tuple[str, str]] = {}
    for name in map(str, names):
        identity = HAND_ALIASES.get(name, name) if is_shipped_name(name) else None
        identity = identity or os.path.realpath(name)
        keys.setdefault(identity, (name, _hand_key(name)))
    unique: dict[str, tuple[str, str]] = {}
    for name, key in keys.values():
        unique.setdefault(key, (name, key))
    return list(unique.values())


def _hand_key(name: str) -> str:
    if is_shipped_name(name):
        return name
    digest = _file_sha256(Path(name))
    if digest is None:
        raise InputError(
            f"hand {name!r}: neither a shipped hand ({', '.join(SHIPPED_HANDS)}, or "
            "barrett) nor a readable grasp spec or URDF"
        )
    stem = "".join(c if c.isalnum() else "_" for c in Path(name).stem)
    return f"{stem}{digest[:8]}"


def _check_hands(hand_keys: list[tuple[str, str]]) -> None:
    """Load every hand once, with the workers' loader (a HandError for a bad one), so that a
    batch does not start with a hand no worker can load."""
    for name, _ in hand_keys:
        _hand(name)


def _canonical_options(plan_options: dict[str, Any], units: str) -> tuple[dict, str, str]:
    """The plan options completed with plan_grasps' defaults, as JSON, and their hash."""
    from . import __version__
    from .grasp import Plane
    from .plan import base_options, plan_grasps

    for name in UNSUPPORTED_OPTIONS:
        if name in plan_options:
            raise InputError(f"plan_dataset does not take the plan option {name!r}")
    signature = inspect.signature(plan_grasps)
    try:
        bound = signature.bind(None, **plan_options)
    except TypeError as exc:
        raise InputError(f"plan_dataset: {exc}") from None
    bound.apply_defaults()
    options = {k: v for k, v in bound.arguments.items() if k not in UNSUPPORTED_OPTIONS}
    # Fields left at None take the core's defaults (PlanOptions, or PlanOptions.paper() with
    # paper=True), so that giving a default explicitly names the same entry; the core also
    # checks them here, before any work.
    base = base_options(options.pop("paper", False))
    given = {k: v for k, v in options.items() if k != "obstacles" and v is not None}
    resolved = base.replace(**given)
    for k in options:
        if k != "obstacles":
            options[k] = getattr(resolved, k)
    for k in ADDED_OPTIONS:  # unset, they change no plan: the keys of earlier datasets stand
        if options.get(k) is None:
            options.pop(k, None)
    obstacles = tuple(options.get("obstacles", ()))
    if not all(isinstance(o, Plane) for o in obstacles):
        raise InputError("plan_dataset takes obstacles only as sg.Plane (they go into its files)")
    options["obstacles"] = [asdict(o) for o in obstacles]
    try:
        text = json.dumps({"plan": options, "units": units, "version": __version__}, sort_keys=True)
    except (TypeError, ValueError) as exc:
        raise InputError(f"plan options must be plain numbers and strings: {exc}") from None
    return options, text, hashlib.sha256(text.encode()).hexdigest()[:10]


def _entries(
    paths: list[Path], hands: list[tuple[str, str]], options: str
) -> tuple[list[DatasetEntry], list[tuple[str, str]]]:
    """The batch's entries, and (path, first path) for each file whose bytes an earlier path
    of the batch holds: identical files are planned once, under the first path, and each one
    left out is said in a warning and in :attr:`DatasetResult.same_files`."""
    ids = _object_ids(paths)
    hashes = [_file_sha256(p) for p in paths]
    entries: list[DatasetEntry] = []
    first: dict[str, str] = {}
    same: list[tuple[str, str]] = []
    for oid, path, digest in zip(ids, paths, hashes, strict=True):
        if digest is not None and digest in first:
            same.append((str(path), first[digest]))
            warnings.warn(
                f"{path}: the same bytes as {first[digest]}, planned once under that path",
                stacklevel=3,
            )
            continue
        if digest is not None:
            first[digest] = str(path)
        entries += [DatasetEntry(oid, str(path), digest, h, k, options) for h, k in hands]
    return entries, same


# ----------------------------------------------------------------------------- the worker side

_HANDS: dict[str, Any] = {}


def _hand(name: str) -> Any:
    from .hand import load_hand

    if name not in _HANDS:
        _HANDS[name] = load_hand(name)
    return _HANDS[name]


def plan_entry(task: dict[str, Any]) -> dict[str, Any]:
    """Plan one entry (in a worker): load, plan, and return the rows, the NPZ bytes and the
    statistics; any exception becomes a "failed" result with its type and message."""
    t0 = time.perf_counter()
    notes: list[str] = []
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            result = _plan_rows(task)
        notes = list(dict.fromkeys(str(w.message) for w in caught))
    except (KeyboardInterrupt, SystemExit):
        raise
    except BaseException as exc:  # every error of one object (a core panic too) is its row
        kind = "" if isinstance(exc, SqgraspError) else f"{type(exc).__name__}: "
        result = {"status": "failed", "error": f"{kind}{exc}" or type(exc).__name__}
    result["notes"] = notes
    result["seconds"] = time.perf_counter() - t0
    result["peak_rss_mb"] = _peak_rss_mb()
    result["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    return result


def _peak_rss_mb() -> float:
    """Peak resident memory of this process (MiB): Linux's VmHWM, which starts anew at exec
    (ru_maxrss keeps the high-water mark of the process that spawned this one)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except (OSError, ValueError, IndexError):
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _plan_rows(task: dict[str, Any]) -> dict[str, Any]:
    from . import _core
    from .grasp import Plane
    from .mesh import load_mesh
    from .plan import plan_grasps

    options = dict(task["options"])
    options["obstacles"] = tuple(Plane(**o) for o in options["obstacles"])
    mesh = load_mesh(task["entry"]["path"], task["units"])
    hand = _hand(task["entry"]["hand"])
    plan = plan_grasps(mesh, hand, **options)
    gs = plan.grasps
    joint_names = list(gs[0].joints) if gs else []
    vals = [g.validation for g in gs]
    columns = {
        "pose": np.array([g.pose.reshape(16) for g in gs], float).reshape(len(gs), 16),
        "start_pose": np.array([g.start_pose.reshape(16) for g in gs], float).reshape(len(gs), 16),
        "preshape": [None if g.preshape is None else np.asarray(g.preshape, float) for g in gs],
        "refined": [bool(g.refined) for g in gs],
        "dofs": np.array([g.dofs for g in gs], float).reshape(len(gs), len(hand.dof_names)),
        "joints": np.array([[g.joints[k] for k in joint_names] for g in gs], float).reshape(
            len(gs), len(joint_names)
        ),
        "epsilon": np.array([g.epsilon for g in gs], float),
        "volume": _core.grasp_volumes(list(gs)),
        "level": [g.level for g in gs],
        "node": [g.node for g in gs],
        "contacts": np.array([len(g.contact_points) for g in gs], np.int32),
        "held": [None if v is None else bool(v.held) for v in vals],
        "slip": [None if v is None else float(v.slip) for v in vals],
        "rotation": [None if v is None else float(v.rotation) for v in vals],
    }
    with tempfile.TemporaryDirectory(prefix="sqgrasp-") as tmp:
        npz = plan.save(Path(tmp) / "plan.npz").read_bytes()
    st = plan.stats
    return {
        "status": "ok",
        "error": None,
        "hand_name": hand.name,
        "dof_names": list(hand.dof_names),
        "joint_names": joint_names,
        "faces": len(mesh.faces),
        "columns": columns,
        "npz": npz,
        "stats": {k: getattr(st, k) for k in ("candidates", "simulated", "stable", "seconds")},
    }


def _watch_parent(parent: int) -> None:
    """End this worker when the batch that started it is gone (killed parents leave no
    workers behind)."""
    while os.getppid() == parent:
        time.sleep(PARENT_POLL)
    os._exit(1)


def _worker_main(conn: Any, threads: int, parent: int) -> None:
    os.environ["RAYON_NUM_THREADS"] = str(threads)  # read when the core first goes parallel
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()
    conn.send(("ready", os.getpid()))
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        if task is None:
            return
        conn.send(("done", plan_entry(task)))


# ----------------------------------------------------------------------------- local backend


@dataclass
class _Worker:
    process: Any
    conn: Any
    ready: bool = False
    task: dict[str, Any] | None = None
    started: float = 0.0


class _LocalPool:
    """Worker processes (spawned), one task at a time each; a worker that dies or runs past
    its time limit is replaced and its task becomes a failed / timeout result."""

    def __init__(self, workers: int, threads: int) -> None:
        self.ctx = get_context("spawn")
        self.threads = threads
        self.workers = [self._spawn() for _ in range(workers)]
        self.start_failures = 0

    def _spawn(self) -> _Worker:
        mine, theirs = self.ctx.Pipe()
        p = self.ctx.Process(
            target=_worker_main, args=(theirs, self.threads, os.getpid()), daemon=True
        )
        p.start()
        theirs.close()
        return _Worker(p, mine)

    def run(self, tasks: list[dict], timeout: float | None, on_start, on_done) -> None:
        pending = deque(tasks)
        try:
            while pending or any(w.task is not None for w in self.workers):
                for w in self.workers:
                    if w.ready and w.task is None and pending:
                        w.task, w.started = pending.popleft(), time.monotonic()
                        w.conn.send(w.task)
                        on_start(w.task, w.process.pid)
                self._wait(timeout, on_done)
        finally:
            self.close()

    def _wait(self, timeout: float | None, on_done) -> None:
        busy = [w for w in self.workers if w.task is not None]
        wait_for = _wait_time([w.started for w in busy], timeout)
        handles = [w.conn for w in self.workers] + [w.process.sentinel for w in self.workers]
        ready = set(connection.wait(handles, timeout=wait_for))
        for i, w in enumerate(self.workers):
            if w.conn in ready:
                try:
                    message = w.conn.recv()
                except (EOFError, OSError):
                    message = None
                if message is not None and message[0] == "ready":
                    w.ready, self.start_failures = True, 0
                    continue
                if message is not None:
                    task, w.task = w.task, None
                    on_done(task, message[1])
                    continue
            if w.conn in ready or w.process.sentinel in ready:
                self.workers[i] = self._replace(w, on_done, self._death(w))
            elif w.task is not None and timeout is not None:
                if time.monotonic() - w.started >= timeout:
                    self.workers[i] = self._replace(w, on_done, None, timeout)

    def _death(self, w: _Worker) -> str:
        w.process.join(5.0)
        code = w.process.exitcode
        if code is not None and code < 0:
            import signal

            return f"the worker process was killed by {signal.Signals(-code).name}"
        return f"the worker process exited with code {code}"

    def _replace(self, w: _Worker, on_done, reason: str | None, timeout: float = 0.0) -> _Worker:
        w.process.kill()
        w.process.join()
        w.conn.close()
        if w.task is not None:
            result: dict[str, Any] = {"seconds": time.monotonic() - w.started}
            result["worker"] = f"{socket.gethostname()}:{w.process.pid}"
            if reason is None:
                result.update(status="timeout", error=f"ran past the {timeout:g} s time limit")
            else:
                result.update(status="failed", error=f"worker crashed: {reason}")
            on_done(w.task, result)
        elif not w.ready:
            self.start_failures += 1
            if self.start_failures >= MAX_START_FAILURES:
                raise SqgraspError(
                    "plan_dataset: worker processes die as they start (their errors are on "
                    "stderr; a script that calls plan_dataset needs if __name__ == '__main__')"
                )
        return self._spawn()

    def close(self) -> None:
        for w in self.workers:
            with contextlib.suppress(OSError, ValueError):
                w.conn.send(None)
        for w in self.workers:
            w.process.join(2.0)
            if w.process.is_alive():
                w.process.kill()
                w.process.join()
            w.conn.close()


# ----------------------------------------------------------------------------- Ray backend


def _ray_task(task: dict[str, Any], threads: int) -> dict[str, Any]:
    os.environ["RAYON_NUM_THREADS"] = str(threads)
    return plan_entry(task)


def _import_ray() -> Any:
    """Ray, set (when this imports it first) to give a Ray started here the loopback address:
    on Linux Ray otherwise binds its servers to the machine's network address."""
    if "ray" not in sys.modules:
        os.environ.setdefault(RAY_LOCAL_ONLY_ENV, "0")
    try:
        import ray
    except ImportError:
        raise InputError("the ray backend needs Ray: pip install 'sqgrasp_rs[ray]'") from None
    return ray


def _run_ray(tasks, workers, num_cpus, address, timeout, on_start, on_done) -> None:
    ray = _import_ray()
    started = False
    if not ray.is_initialized():
        if address:
            ray.init(address=address, log_to_driver=False)
        else:  # a one-machine Ray: every server on 127.0.0.1 (see _import_ray)
            ray.init(
                num_cpus=workers or os.cpu_count(),
                include_dashboard=False,
                _node_ip_address="127.0.0.1",
                log_to_driver=False,
            )
            started = True
    try:
        _ray_loop(ray, tasks, workers, int(num_cpus), timeout, on_start, on_done)
    finally:
        if started:
            ray.shutdown()


def _ray_loop(ray, tasks, workers, num_cpus, timeout, on_start, on_done) -> None:
    """At most as many tasks in flight as the cluster has slots, so each task's clock starts
    when it can run (its worker's start included)."""
    remote = ray.remote(num_cpus=num_cpus, max_retries=0)(_ray_task)
    slots = max(1, int(ray.cluster_resources().get("CPU", 1) // num_cpus))
    slots = min(slots, workers) if workers else slots
    pending = deque(tasks)
    running: dict[Any, tuple[dict[str, Any], float]] = {}
    while pending or running:
        while pending and len(running) < slots:
            task = pending.popleft()
            running[remote.remote(task, num_cpus)] = (task, time.monotonic())
            on_start(task, None)
        wait_for = _wait_time([t for _, t in running.values()], timeout)
        done, _ = ray.wait(list(running), num_returns=1, timeout=wait_for)
        for ref in done:
            task, t = running.pop(ref)
            try:
                result = ray.get(ref)
            except ray.exceptions.RayError as exc:
                result = {"status": "failed", "error": f"worker crashed: {_first_line(exc)}"}
                result["seconds"] = time.monotonic() - t
            on_done(task, result)
        for ref, (task, t) in list(running.items()):
            if timeout is not None and time.monotonic() - t >= timeout:
                ray.cancel(ref, force=True)
                del running[ref]
                seconds = time.monotonic() - t
                error = f"ran past the {timeout:g} s time limit"
                on_done(task, {"status": "timeout", "error": error, "seconds": seconds})


def _wait_time(started: list[float], timeout: float | None) -> float | None:
    """How long to wait for the tasks that started at ``started`` (monotonic clock) before
    the first runs past ``timeout``; at most MAX_WAIT (None: no limit, nothing running)."""
    if timeout is None or not started:
        return None
    return min(MAX_WAIT, max(0.0, min(started) + timeout - time.monotonic()))


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


# ----------------------------------------------------------------------------- progress


class _Tracker:
    def __init__(self, entries: list[DatasetEntry], progress, t0: float) -> None:
        self.total, self.progress, self.t0 = len(entries), progress, t0
        self.finished = self.grasps = self.failed = self.planned = 0

    def _emit(self, kind: str, entry: DatasetEntry, status=None, worker=None) -> None:
        if self.progress is not None:
            self.progress(
                DatasetProgress(
                    kind,
                    entry,
                    self.finished,
                    self.total,
                    self.grasps,
                    self.failed,
                    time.perf_counter() - self.t0,
                    self.planned,
                    status,
                    worker,
                )
            )

    def skip(self, entry: DatasetEntry, grasps: int) -> None:
        self.finished += 1
        self.grasps += grasps
        self._emit("skip", entry)

    def start(self, task: dict[str, Any], worker: int | None) -> None:
        self._emit("start", DatasetEntry(**task["entry"]), worker=worker)

    def done(self, entry: DatasetEntry, result: dict[str, Any]) -> None:
        self.finished += 1
        self.planned += 1
        self.grasps += len(result.get("columns", {}).get("epsilon", ()))
        self.failed += result["status"] != "ok"
        self._emit("done", entry, result["status"])


# ----------------------------------------------------------------------------- files


def _schemas() -> tuple[Any, Any]:
    import pyarrow as pa

    f64, i32, text = pa.float64(), pa.int32(), pa.string()
    grasps = pa.schema(
        [
            ("object_id", text),
            ("path", text),
            ("mesh_sha256", text),
            ("hand", text),
            ("options", text),
            ("rank", i32),
            ("pose", pa.list_(f64, 16)),
            ("start_pose", pa.list_(f64, 16)),
            ("preshape", pa.list_(f64)),
            ("refined", pa.bool_()),
            ("dofs", pa.list_(f64)),
            ("joints", pa.list_(f64)),
            ("epsilon", f64),
            ("volume", f64),
            ("level", i32),
            ("node", i32),
            ("contacts", i32),
            ("held", pa.bool_()),
            ("slip", f64),
            ("rotation", f64),
        ]
    )
    ints = ("faces", "grasps", "candidates", "simulated", "force_closed", "stable")
    objects = pa.schema(
        [(k, text) for k in ("object_id", "path", "mesh_sha256", "hand", "hand_name")]
        + [(k, text) for k in ("options", "options_json", "status", "error")]
        + [("notes", pa.list_(text))]
        + [(k, i32) for k in ints]
        + [(k, f64) for k in ("best_epsilon", "seconds", "plan_seconds", "peak_rss_mb")]
        + [("worker", text), ("timeout", f64), ("plan_file", text)]
        + [("dof_names", pa.list_(text)), ("joint_names", pa.list_(text))]
        + [("finished", pa.timestamp("ms", tz="UTC"))]
    )
    assert list(grasps.names) == list(GRASP_COLUMNS)
    assert list(objects.names) == list(OBJECT_COLUMNS)
    return grasps, objects


class _Store:
    """The files of a dataset folder: per-entry parts, plans and the compacted tables."""

    def __init__(self, out: Path) -> None:
        self.out = out
        self.parts = out / "parts"
        self.plans = out / "plans"
        self.grasps_path = out / "grasps.parquet"
        self.objects_path = out / "objects.parquet"
        self.grasp_schema, self.object_schema = _schemas()
        self._rows: dict[str, dict[str, Any] | None] = {}
        self._grasps: dict[str, Any] = {}
        #: Committed entries :meth:`is_done` found damaged (planned again), and why.
        self.damaged: list[tuple[DatasetEntry, str]] = []

    @contextlib.contextmanager
    def locked(self) -> Iterator[None]:
        """Hold ``out/.lock`` (released by the system when this process ends in any way)."""
        try:
            self.out.mkdir(parents=True, exist_ok=True)
            lock = open(self.out / ".lock", "a")  # closed by the with below
        except OSError as exc:
            raise InputError(f"{self.out}: cannot write there: {exc.strerror or exc}") from None
        with lock as f:
            try:
                import fcntl

                fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except ImportError:  # no advisory locks here (Windows): trust the user
                pass
            except OSError:
                raise InputError(f"{self.out}: another batch is writing there") from None
            for d in (self.parts, self.plans):  # leftovers of a killed run (never committed)
                # (".tmp-*": the temporary names of releases before 2026-12-20)
                for pattern in (f".*{TEMPORARY_SUFFIX}", ".tmp-*"):
                    for tmp in d.glob(pattern) if d.is_dir() else ():
                        tmp.unlink(missing_ok=True)
            yield

    def _object_part(self, e: DatasetEntry) -> Path:
        return self.parts / f"{e.key}.object.parquet"

    def _grasp_part(self, e: DatasetEntry) -> Path:
        return self.parts / f"{e.key}.grasps.parquet"

    def _read_object(self, e: DatasetEntry) -> dict[str, Any] | None:
        import pyarrow.parquet as pq

        if e.key not in self._rows:
            try:
                row = pq.read_table(self._object_part(e)).to_pylist()[0]
            except Exception:  # none yet, or unreadable: not committed work, plan it (again)
                row = None
            self._rows[e.key] = row
        return self._rows[e.key]

    def is_done(self, e: DatasetEntry, timeout: float | None, retry_failed: bool) -> bool:
        row = self._read_object(e)
        if row is None or e.mesh_sha256 is None:
            return False
        if row["status"] == "ok":
            damage = self._damage(e, row)
            if damage is not None:
                self.damaged.append((e, damage))
            return damage is None
        if row["status"] == "timeout" and (timeout is None or timeout > row["timeout"]):
            return False
        return not retry_failed

    def _damage(self, e: DatasetEntry, row: dict[str, Any]) -> str | None:
        """What is wrong with an ok entry's grasp part or plan file, or None: the part is
        read whole (and kept for :meth:`compact`) and must hold the object row's grasps; the
        plan must be a whole NPZ (its ZIP directory readable)."""
        import zipfile

        import pyarrow.parquet as pq

        try:
            table = pq.read_table(self._grasp_part(e), schema=self.grasp_schema)
        except Exception as exc:  # missing, truncated, garbage, another schema
            return f"its grasps part cannot be read: {type(exc).__name__}: {str(exc)[:120]}"
        if table.num_rows != row["grasps"]:
            return f"its grasps part holds {table.num_rows} grasps, its object row {row['grasps']}"
        plan = self.out / row["plan_file"] if row["plan_file"] else None
        if plan is None or not plan.is_file() or not zipfile.is_zipfile(plan):
            return f"its plan file {row['plan_file']} is missing or not a whole NPZ"
        self._grasps[e.key] = table
        return None

    def _grasps_of(self, e: DatasetEntry) -> Any:
        """The grasp part of a committed ok entry (read once, by :meth:`_damage` or here)."""
        import pyarrow.parquet as pq

        if e.key not in self._grasps:
            self._grasps[e.key] = pq.read_table(self._grasp_part(e), schema=self.grasp_schema)
        return self._grasps[e.key]

    def grasp_count(self, e: DatasetEntry) -> int:
        row = self._read_object(e)
        return int(row["grasps"] or 0) if row else 0

    def commit(self, e: DatasetEntry, task: dict[str, Any], result: dict[str, Any]) -> None:
        """Write the entry's plan and grasp part, then its object part (the commit)."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        ok = result["status"] == "ok"
        plan_file = self.plans / f"{e.key}.npz"
        for folder in (self.plans, self.parts):
            folder.mkdir(parents=True, exist_ok=True)
        if ok:
            with atomic_write(plan_file, "wb") as f:
                f.write(result["npz"])
            table = self._grasp_table(e, result["columns"])
            with atomic_write(self._grasp_part(e), "wb") as f:
                pq.write_table(table, f)
            self._grasps[e.key] = table
        else:  # a retried entry that fails now keeps no grasps of an earlier run
            self._grasp_part(e).unlink(missing_ok=True)
            plan_file.unlink(missing_ok=True)
            self._grasps.pop(e.key, None)
        row = _object_row(e, task, result, plan_file.relative_to(self.out) if ok else None)
        table = pa.Table.from_pylist([row], schema=self.object_schema)
        with atomic_write(self._object_part(e), "wb") as f:
            pq.write_table(table, f)
        self._rows[e.key] = table.to_pylist()[0]

    def _grasp_table(self, e: DatasetEntry, c: dict[str, Any]) -> Any:
        import pyarrow as pa

        n = len(c["epsilon"])
        data = {
            "object_id": [e.object_id] * n,
            "path": [e.path] * n,
            "mesh_sha256": [e.mesh_sha256] * n,
            "hand": [e.hand] * n,
            "options": [e.options] * n,
            "rank": np.arange(1, n + 1, dtype=np.int32),
            "pose": list(np.asarray(c["pose"], float).reshape(n, 16)),
            "start_pose": list(np.asarray(c["start_pose"], float).reshape(n, 16)),
            "preshape": list(c["preshape"]),
            "refined": list(c["refined"]),
            "dofs": list(np.asarray(c["dofs"], float)),
            "joints": list(np.asarray(c["joints"], float)),
            **{k: c[k] for k in ("epsilon", "volume", "level", "node", "contacts")},
            **{k: c[k] for k in ("held", "slip", "rotation")},
        }
        return pa.table(data, schema=self.grasp_schema)

    def compact(self, entries: list[DatasetEntry]) -> dict[str, Any]:
        """Rewrite grasps.parquet and objects.parquet from the parts of ``entries`` (sorted by
        object and hand; object id and path as in this batch)."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        objects, grasps = [], []
        for e in sorted(entries, key=lambda e: (e.object_id, e.hand)):
            row = self._read_object(e)
            if row is None:
                continue
            row.update(object_id=e.object_id, path=e.path)
            objects.append(row)
            if row["status"] == "ok":
                t = self._grasps_of(e)
                n = t.num_rows
                t = t.set_column(0, "object_id", pa.array([e.object_id] * n, pa.string()))
                grasps.append(t.set_column(1, "path", pa.array([e.path] * n, pa.string())))
        g = pa.concat_tables(grasps) if grasps else self.grasp_schema.empty_table()
        o = pa.Table.from_pylist(objects, schema=self.object_schema)
        for path, table in ((self.grasps_path, g), (self.objects_path, o)):
            with atomic_write(path, "wb") as f:
                pq.write_table(table, f)
        status = [r["status"] for r in objects]
        return {
            "ok": status.count("ok"),
            "failed": status.count("failed"),
            "timeout": status.count("timeout"),
            "grasps": g.num_rows,
            "failures": [(r["object_id"], r["hand"], r["error"]) for r in objects if r["error"]],
        }


def _object_row(
    e: DatasetEntry, task: dict[str, Any], r: dict[str, Any], plan_file: Path | None
) -> dict[str, Any]:
    import datetime

    eps = r.get("columns", {}).get("epsilon", np.zeros(0))
    stats = r.get("stats", {})
    return {
        "object_id": e.object_id,
        "path": e.path,
        "mesh_sha256": e.mesh_sha256,
        "hand": e.hand,
        "hand_name": r.get("hand_name"),
        "options": e.options,
        "options_json": task["options_json"],
        "status": r["status"],
        "error": r.get("error"),
        "notes": r.get("notes", []),
        "faces": r.get("faces"),
        "grasps": len(eps) if r["status"] == "ok" else None,
        "candidates": stats.get("candidates"),
        "simulated": stats.get("simulated"),
        "force_closed": int(np.count_nonzero(eps > 0)) if r["status"] == "ok" else None,
        "stable": stats.get("stable"),
        "best_epsilon": float(eps.max()) if len(eps) else None,
        "seconds": r.get("seconds"),
        "plan_seconds": stats.get("seconds"),
        "peak_rss_mb": r.get("peak_rss_mb"),
        "worker": r.get("worker"),
        "timeout": task["timeout"],
        "plan_file": None if plan_file is None else plan_file.as_posix(),
        "dof_names": r.get("dof_names"),
        "joint_names": r.get("joint_names"),
        "finished": datetime.datetime.now(datetime.timezone.utc),
    }
