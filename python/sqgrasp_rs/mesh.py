"""Mesh input: loading, cleaning and unit conversion with trimesh, and even surface sampling."""

from __future__ import annotations

import io
import warnings
import weakref
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from . import _core
from ._arrays import as_count, as_path, check_file
from .errors import InputError, MeshError

__all__ = [
    "MAX_FACES",
    "MAX_SURFACE_SAMPLES",
    "SUPPORTED_FORMATS",
    "UNIT_SCALES",
    "UnitsWarning",
    "load_mesh",
    "sample_surface",
]

#: File extensions load_mesh reads (through trimesh's own loaders).
SUPPORTED_FORMATS = ("obj", "stl", "ply", "off", "glb", "gltf")

#: Metres per unit for the ``units`` argument.
UNIT_SCALES = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254}

#: Largest extent (metres) of an object a robot hand can plausibly grasp. ``units="auto"`` picks
#: the first unit of AUTO_ORDER that brings the mesh into this range.
GRASPABLE_EXTENT = _core.GRASPABLE_EXTENT
#: Bounding-box diagonals (metres) a mesh or point cloud may span: 1 µm to 1000 km; outside it
#: the units are wrong (and trimesh's areas and volumes overflow). From the core.
CLOUD_SPAN: tuple[float, float] = _core.CLOUD_SPAN
#: Default limit on the samples of one ``sample_surface`` call (see there); from the core.
MAX_SURFACE_SAMPLES: int = _core.MAX_SURFACE_SAMPLES

#: Order in which ``units="auto"`` tries units: metres, then the CAD default millimetres, then
#: centimetres and inches.
AUTO_ORDER = ("m", "mm", "cm", "in")


class UnitsWarning(UserWarning):
    """load_mesh guessed or doubted the units of a file."""


#: Default of ``max_faces`` in :func:`load_mesh`: the most triangles a loaded mesh may have,
#: counted after a scene's instances are expanded (a 2 M-face scan plans in minutes).
MAX_FACES = 4_000_000


def _scene_faces(scene: trimesh.Scene) -> int:
    """Triangles of a scene once every instance is expanded: the sum over the graph's nodes
    of their geometry's faces, counted without copying anything."""
    total = 0
    for node in scene.graph.nodes_geometry:
        geometry = scene.geometry.get(scene.graph[node][1])
        if isinstance(geometry, trimesh.Trimesh):
            total += len(geometry.faces)
    return total


def _check_faces(faces: int, max_faces: int | None, path: Path) -> None:
    if max_faces is not None and faces > max_faces:
        raise MeshError(
            f"{path}: the mesh has {faces} faces (instances expanded), more than "
            f"max_faces = {max_faces}; simplify it or pass a larger max_faces (None: no limit)"
        )


def _single_mesh(loaded: Any, path: Path, max_faces: int | None) -> trimesh.Trimesh:
    if isinstance(loaded, trimesh.Scene):
        _check_faces(_scene_faces(loaded), max_faces, path)
        meshes = [g for g in loaded.dump() if isinstance(g, trimesh.Trimesh) and len(g.faces)]
        if not meshes:
            raise MeshError(f"{path}: the file holds no triangle geometry")
        joined = trimesh.util.concatenate(meshes)
        assert isinstance(joined, trimesh.Trimesh)  # concatenating meshes gives a mesh
        return joined
    if isinstance(loaded, trimesh.Trimesh):
        _check_faces(len(loaded.faces), max_faces, path)
        return loaded
    raise MeshError(
        f"{path}: the file holds a {type(loaded).__name__}, not a surface mesh; "
        "a grasp planner needs faces"
    )


def _pick_units(extent: float, units: str, path: Path) -> tuple[str, bool]:
    if units != "auto":
        size = extent * UNIT_SCALES[units]
        lo, hi = GRASPABLE_EXTENT
        if not lo <= size <= hi:
            warnings.warn(
                f"{path}: in {units} the mesh is {size:.4g} m across, outside the graspable "
                f"range {lo}-{hi} m; check the units",
                UnitsWarning,
                stacklevel=3,
            )
        return units, False
    for candidate in AUTO_ORDER:
        size = extent * UNIT_SCALES[candidate]
        if GRASPABLE_EXTENT[0] <= size <= GRASPABLE_EXTENT[1]:
            if candidate != "m":
                warnings.warn(
                    f"{path}: the mesh is {extent:.4g} units across, too large for metres; "
                    f"assuming {candidate} ({size:.4g} m). Pass units= to be explicit.",
                    UnitsWarning,
                    stacklevel=3,
                )
            return candidate, candidate != "m"
    raise MeshError(
        f"{path}: the mesh is {extent:.4g} units across, which fits no unit in "
        f"{list(AUTO_ORDER)} for a graspable object ({GRASPABLE_EXTENT[0]}-"
        f"{GRASPABLE_EXTENT[1]} m); pass units= explicitly"
    )


def _check_span(vertices: np.ndarray, source: str, file_units: bool) -> None:
    """A MeshError unless the mesh spans a size this package handles, by the core's rule
    (``_core.span_problem``): in metres, or with ``file_units`` in a file's units, which one of
    :data:`UNIT_SCALES` must bring into :data:`CLOUD_SPAN`. A point (span 0) is left to the
    area check."""
    span = _core.cloud_diagonal(vertices)
    if span == 0:
        return
    if not file_units:
        problem = _core.span_problem(span)
        if problem is not None:
            raise MeshError(f"{source}: {problem}")
    elif all(_core.span_problem(span * scale) for scale in UNIT_SCALES.values()):
        lo, hi = CLOUD_SPAN
        raise MeshError(
            f"{source}: the mesh is {span:.3g} units across, which fits no unit in "
            f"{sorted(UNIT_SCALES)} as {lo:g} to {hi:g} m"
        )


def check_mesh(
    mesh: trimesh.Trimesh, source: str = "the mesh", outward: bool = True, file_units: bool = False
) -> None:
    """MeshError unless ``mesh`` is a usable triangle mesh: faces, (N, 3) vertices, face
    indices in range, finite coordinates spanning :data:`CLOUD_SPAN` (with ``file_units``, a
    span some unit of :data:`UNIT_SCALES` brings there), and with ``outward`` wound
    as :func:`load_mesh` leaves a mesh (see :func:`_winding_problem`): faces wound against
    their neighbours, or a watertight body inside out, give normals that point into the
    object, so approaches come from inside and contacts push the wrong way. A mesh made in code
    is turned with ``mesh.invert()`` or repaired with ``trimesh.repair.fix_normals(mesh,
    multibody=True)``, as :func:`load_mesh` does."""
    vertices, faces = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    if len(faces) == 0 or len(vertices) == 0:
        raise MeshError(f"{source}: the mesh has no faces")
    if vertices.ndim != 2 or vertices.shape[1] != 3 or faces.ndim != 2 or faces.shape[1] != 3:
        raise MeshError(
            f"{source}: malformed mesh: vertices {vertices.shape} and faces {faces.shape} "
            "must be (N, 3) and (M, 3)"
        )
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise MeshError(
            f"{source}: malformed mesh: faces refer to vertices {faces.min()}..{faces.max()}, "
            f"but there are {len(vertices)}"
        )
    if not np.all(np.isfinite(vertices)):
        bad = int(np.count_nonzero(~np.all(np.isfinite(vertices), axis=1)))
        raise MeshError(f"{source}: {bad} vertices have NaN or infinite coordinates")
    _check_span(vertices, source, file_units)
    problem = _winding_problem(mesh) if outward else None
    if problem is not None:
        raise MeshError(f"{source}: {problem}")


#: Winding verdicts of recent meshes: id -> (the mesh, weakly; its data hash; the verdict).
_WINDING_VERDICTS: dict[int, tuple[weakref.ref, int, str | None]] = {}
#: Meshes whose verdicts are kept (a plan checks its mesh twice, a batch of simulations often).
_WINDING_VERDICTS_KEPT = 16
_REPAIR = "sg.load_mesh repairs it, or trimesh.repair.fix_normals(mesh, multibody=True)"


def _winding_problem(mesh: trimesh.Trimesh) -> str | None:
    """What is wrong with the winding of ``mesh``, or None: faces wound against their
    neighbours where :func:`load_mesh`'s repair (trimesh's ``fix_normals`` on every body)
    would turn them, or a watertight body inside out that is no cavity of another. Open meshes
    wound consistently are taken as they are (their inside is not defined), and so are meshes
    the repair cannot make consistent either (non-orientable patches). The verdict is kept
    for the mesh until its data change (trimesh's hash of them)."""
    key, data = id(mesh), hash(mesh)
    kept = _WINDING_VERDICTS.get(key)
    if kept is not None and kept[0]() is mesh and kept[1] == data:
        return kept[2]
    if mesh.is_winding_consistent:
        verdict = _inside_out_body(mesh) if mesh.is_watertight else None
    else:
        verdict = _inconsistent_winding(mesh)
    if len(_WINDING_VERDICTS) >= _WINDING_VERDICTS_KEPT:
        _WINDING_VERDICTS.clear()
    _WINDING_VERDICTS[key] = (weakref.ref(mesh), data, verdict)
    return verdict


def _inside_out_body(mesh: trimesh.Trimesh) -> str | None:
    """For a watertight, consistently wound mesh: a body of negative volume that lies inside
    no other body's box (a cavity wound inward lies inside its shell), or None."""
    if mesh.body_count == 1:
        if mesh.volume >= 0:
            return None
        return (
            f"inside out (watertight with volume {mesh.volume:.3g} m³): its faces wind "
            "inward; mesh.invert() turns it, sg.load_mesh repairs it"
        )
    faces = np.arange(len(mesh.faces))
    bodies = trimesh.graph.connected_components(mesh.face_adjacency, nodes=faces)
    triangles, crosses = mesh.triangles, mesh.triangles_cross
    volumes = [
        trimesh.triangles.mass_properties(
            triangles[b], crosses=crosses[b], skip_inertia=True
        ).volume
        for b in bodies
    ]
    boxes = [
        (triangles[b].reshape(-1, 3).min(0), triangles[b].reshape(-1, 3).max(0)) for b in bodies
    ]
    for k, volume in enumerate(volumes):
        if volume >= 0:
            continue
        low, high = boxes[k]
        if any(
            volumes[j] > 0 and np.all(boxes[j][0] <= low) and np.all(high <= boxes[j][1])
            for j in range(len(bodies))
        ):
            continue  # a cavity of body j
        return (
            f"a body inside out: {len(bodies[k])} of its {len(mesh.faces)} faces enclose a "
            f"volume of {volume:.3g} m³ outside every other body, so their normals point "
            f"into it; {_REPAIR}"
        )
    return None


def _inconsistent_winding(mesh: trimesh.Trimesh) -> str | None:
    """For a mesh wound inconsistently: what the repair would turn (on a copy), or None when
    it cannot make the winding consistent either."""
    repaired = mesh.copy()
    trimesh.repair.fix_normals(repaired, multibody=True)
    if not repaired.is_winding_consistent:
        return None
    if not mesh.is_watertight:
        return (
            "wound inconsistently: faces on either side of an edge point opposite ways, so "
            f"some normals point into the object; {_REPAIR}"
        )
    turned = int(np.count_nonzero(np.any(repaired.faces != np.asarray(mesh.faces), axis=1)))
    return (
        f"wound inconsistently: the repair turns {turned} of its {len(mesh.faces)} faces, "
        f"whose normals point into the object; {_REPAIR}"
    )


def clean_mesh(mesh: trimesh.Trimesh, source: str = "<mesh>") -> dict[str, Any]:
    """Clean ``mesh`` in place: merge duplicate vertices (texture seams), drop degenerate and
    duplicate faces and unused vertices, orient faces consistently (outward where watertight).
    Returns what it did. Raises MeshError for NaN coordinates or a mesh with no area."""
    check_mesh(mesh, source, outward=False, file_units=True)  # the winding is repaired below
    n_vertices, n_faces = len(mesh.vertices), len(mesh.faces)
    mesh.merge_vertices(merge_tex=True, merge_norm=True)
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.update_faces(mesh.unique_faces())
    mesh.remove_unreferenced_vertices()
    if len(mesh.faces) == 0 or not mesh.area > 0.0:
        raise MeshError(f"{source}: the mesh has zero surface area (every face is degenerate)")
    trimesh.repair.fix_normals(mesh, multibody=True)
    return {
        "merged_vertices": n_vertices - len(mesh.vertices),
        "dropped_faces": n_faces - len(mesh.faces),
    }


#: A UTF-8 byte-order mark, which some Windows tools write at the start of text files.
UTF8_BOM = b"\xef\xbb\xbf"
#: The formats that may be text (trimesh reads a BOM into the first line: an OBJ then lost its
#: first vertex and failed with "index out of bounds").
TEXT_FORMATS = ("obj", "off", "ply", "gltf")


def _load_file(path: Path, ext: str) -> Any:
    """trimesh's load of ``path``, past a UTF-8 byte-order mark if a text format starts with
    one (read from memory then, with the file's folder resolving what it refers to)."""
    if ext in TEXT_FORMATS:
        with open(path, "rb") as f:
            marked = f.read(len(UTF8_BOM)) == UTF8_BOM
        if marked:
            body = io.BytesIO(path.read_bytes()[len(UTF8_BOM) :])
            resolver = trimesh.resolvers.FilePathResolver(str(path))
            return trimesh.load(body, file_type=ext, process=False, resolver=resolver)
    return trimesh.load(str(path), file_type=ext, process=False)


def check_units(units: Any) -> None:
    """An InputError unless ``units`` is ``"auto"`` or a key of :data:`UNIT_SCALES` (the
    ``units`` of :func:`load_mesh` and of datasets, checked before anything is read)."""
    if not (isinstance(units, str) and (units == "auto" or units in UNIT_SCALES)):
        raise InputError(f"units must be 'auto' or one of {sorted(UNIT_SCALES)}, got {units!r}")


def load_mesh(
    path: str | Path, units: str = "auto", max_faces: int | None = MAX_FACES
) -> trimesh.Trimesh:
    """Load a mesh file (OBJ, STL, PLY, OFF, GLB/GLTF) as one clean ``trimesh.Trimesh`` in metres.

    Scenes are flattened into one mesh; duplicate vertices merged; degenerate faces dropped.
    ``units`` is one of ``"m"``, ``"cm"``, ``"mm"``, ``"in"`` or ``"auto"``, which keeps metres
    when the object's size is plausible and otherwise tries mm, cm, in — warning with
    :class:`UnitsWarning` when it converts. What was done is recorded in
    ``mesh.metadata["sqgrasp"]`` (units, scale, watertight, bodies, ...).

    ``max_faces`` (default :data:`MAX_FACES`, 4 M; ``None``: no limit) bounds the triangles,
    counted in a scene after its instances are expanded but before anything is copied, so a
    small file that instances one part many times is refused at once instead of filling the
    memory.

    Raises :class:`MeshError` for a missing, empty, corrupt or unsupported file, NaN
    coordinates, a mesh without area or with more than ``max_faces`` faces.
    """
    if max_faces is not None:
        max_faces = as_count(max_faces, "max_faces")
    check_units(units)
    path = as_path(path, "path")
    check_file(path, MeshError)
    ext = path.suffix.lower().lstrip(".")
    if ext not in SUPPORTED_FORMATS:
        raise MeshError(
            f"{path}: unsupported format {ext or '(no extension)'!r}; "
            f"use one of {', '.join(SUPPORTED_FORMATS)}"
        )
    if path.stat().st_size == 0:
        raise MeshError(f"{path}: the file is empty")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            loaded = _load_file(path, ext)
    except Exception as exc:  # trimesh raises many kinds of error on corrupt files
        raise MeshError(f"{path}: cannot be read as {ext.upper()}: {exc}") from exc
    mesh = _single_mesh(loaded, path, max_faces)
    report = clean_mesh(mesh, str(path))
    extent = float(np.max(mesh.extents))
    unit, guessed = _pick_units(extent, units, path)
    scale = UNIT_SCALES[unit]
    if scale != 1.0:
        mesh.apply_scale(scale)
    _check_span(np.asarray(mesh.vertices), str(path), file_units=False)  # units= given
    mesh.metadata["sqgrasp"] = {
        "source": str(path),
        "units": unit,
        "units_guessed": guessed,
        "scale": scale,
        "watertight": bool(mesh.is_watertight),
        "bodies": int(mesh.body_count),
        **report,
    }
    return mesh


def sample_surface(
    mesh: trimesh.Trimesh,
    count: int = _core.DEFAULT_SURFACE_SAMPLES,
    seed: int = 0,
    oversample: int = _core.DRAWS_PER_SAMPLE,
    max_samples: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """``count`` surface points spread evenly over ``mesh`` and their outward face normals.

    Draws ``oversample`` × ``count`` area-weighted random points (numpy's generator, from
    ``seed``), then keeps an even farthest-point subset of ``count``; the core makes the points
    and the subset. Same seed, same points.
    ``count`` may not exceed ``max_samples`` (default ``sg.MAX_SURFACE_SAMPLES``, a million:
    about 4.5 s), nor the draws 4 × ``max_samples``; raise it to ask for more knowingly.
    """
    if not isinstance(mesh, trimesh.Trimesh):
        raise InputError(f"mesh must be a trimesh.Trimesh, got {type(mesh).__name__}")
    check_mesh(mesh)
    _core.check_sample_budget(count, oversample, max_samples)
    seed = _core.check_seed(seed)
    areas = np.asarray(mesh.area_faces, dtype=np.float64)
    total = float(areas.sum()) if len(areas) else 0.0
    if not np.isfinite(total) or total <= 0.0:
        raise MeshError("the mesh has no surface area to sample")
    rng = np.random.default_rng(seed)
    draws = int(count) * int(oversample)
    # The weighted face choice of numpy's Generator.choice (cumulative shares, one uniform per
    # draw, searchsorted right), done in the core with the points.
    face_cdf = np.cumsum(areas / total)
    face_cdf /= face_cdf[-1]
    w = rng.random(draws)
    u = rng.random(draws)
    v = rng.random(draws)
    faces, points = _core.even_surface_samples(
        np.ascontiguousarray(mesh.vertices, dtype=np.float64),
        np.ascontiguousarray(mesh.faces, dtype=np.int64),
        face_cdf,
        w,
        u,
        v,
        int(count),
    )
    normals = np.asarray(mesh.face_normals)[faces]
    return points, np.ascontiguousarray(normals)
