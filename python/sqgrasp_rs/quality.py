"""Grasp quality: Ferrari–Canny ε and volume of the grasp wrench space (computed in Rust)."""

from __future__ import annotations

from typing import Any

import numpy as np
import trimesh

from . import _core
from ._arrays import as_flag, as_list, as_points, as_real, as_vector
from .errors import InputError

__all__ = [
    "MAX_FRICTION",
    "MAX_GWS_POINTS",
    "MAX_TORSION",
    "STABLE_EPSILON",
    "GraspQuality",
    "epsilon_at_least",
    "grasp_quality",
    "grasp_volumes",
    "grasp_wrenches",
    "object_frame",
    "wrench_space_quality",
]

#: The paper's threshold for a "stable" grasp (ε ≥ 0.1).
STABLE_EPSILON: float = _core.STABLE_EPSILON
#: Friction coefficient and friction-cone edges of the contacts unless given (the core's:
#: rubber fingertips on plastic, and GraspIt!'s eight-edge cones).
DEFAULT_FRICTION: float = _core.DEFAULT_FRICTION
DEFAULT_CONE_EDGES: int = _core.DEFAULT_CONE_EDGES
#: Most points a grasp wrench space may have (L1: one per cone edge; L∞: every sum of one edge
#: per contact) before it is refused with an ``InputError``: its 6-D hull grows fast with them.
MAX_GWS_POINTS: int = _core.MAX_GWS_POINTS
#: The largest friction coefficient (1000, far past any real pair of materials) and soft-finger
#: torsion radius (1e6 m) taken anywhere: beyond them the wrenches near overflow.
MAX_FRICTION: float = _core.MAX_FRICTION
MAX_TORSION: float = _core.MAX_TORSION
#: ε, volume and outcome of a grasp wrench space: ``status`` is ``"force_closed"`` (ε > 0),
#: ``"not_force_closed"`` (ε = 0) or ``"degenerate"`` (no 6-D hull; ``reason`` says why).
GraspQuality = _core.GraspQuality


def _contact_arrays(points: Any, normals: Any, centre: Any) -> tuple[np.ndarray, ...]:
    pts = as_points(points, "points")
    nrm = as_points(normals, "normals")
    if len(pts) != len(nrm):
        raise InputError(f"{len(pts)} contact points but {len(nrm)} normals")
    return pts, nrm, as_vector(centre, 3, "centre")


def _optional(value: Any, size: int, name: str) -> np.ndarray | None:
    return None if value is None else as_vector(value, size, name)


def grasp_quality(
    points: Any,
    normals: Any,
    centre: Any,
    max_radius: float,
    friction: float = DEFAULT_FRICTION,
    cone_edges: int = DEFAULT_CONE_EDGES,
    gws: str = "L1",
    *,
    torsion: float = 0.0,
    gravity: Any = None,
    task_wrench: Any = None,
    volume: bool = True,
) -> GraspQuality:
    """Ferrari–Canny quality of point contacts (GraspIt! conventions).

    ``points`` (K, 3) contact points and ``normals`` (K, 3) pushing **into** the object (any
    non-zero length; NaN, infinite or zero rows are an ``InputError``); each
    contact's friction cone has ``cone_edges`` edges of force n + μ(cos θ t1 + sin θ t2) (unit
    normal force), torques about ``centre`` (the object's centre of mass) divided by
    ``max_radius`` (its largest centre-to-vertex distance; see :func:`object_frame`).
    ``gws="L1"`` is the hull of the union of the edge wrenches, ``"Linf"`` of their Minkowski
    sum (either refused beyond :data:`MAX_GWS_POINTS` points, 10 000). ``torsion`` > 0 (metres) adds soft-finger
    torsional friction; ``gravity`` adds a force to every edge wrench (GraspIt!'s option);
    ``task_wrench`` (6) measures ε from the wrench that balances it. ``volume=False`` skips the
    GWS volume (``None``): ε then only needs the hull facets nearest the origin, which is
    several times faster; :func:`epsilon_at_least` answers "is ε ≥ t?" faster still.
    """
    pts, nrm, c = _contact_arrays(points, normals, centre)
    return _core.grasp_quality(
        pts,
        nrm,
        c,
        as_real(max_radius, "max_radius"),
        friction=as_real(friction, "friction"),
        cone_edges=cone_edges,  # checked by the core
        gws=str(gws),
        torsion=as_real(torsion, "torsion"),
        gravity=_optional(gravity, 3, "gravity"),
        task_wrench=_optional(task_wrench, 6, "task_wrench"),
        volume=as_flag(volume, "volume"),
    )


def epsilon_at_least(
    points: Any,
    normals: Any,
    centre: Any,
    max_radius: float,
    threshold: float,
    friction: float = DEFAULT_FRICTION,
    cone_edges: int = DEFAULT_CONE_EDGES,
    gws: str = "L1",
    *,
    torsion: float = 0.0,
    gravity: Any = None,
    task_wrench: Any = None,
) -> bool:
    """Whether the grasp's ε is at least ``threshold`` (same arguments as :func:`grasp_quality`).

    Exactly ``grasp_quality(..., volume=False).epsilon >= threshold`` on every input (degenerate
    sets have ε = 0), but usually much faster: the search for the nearest GWS facet stops as soon
    as its lower bound (an inner polytope) or upper bound (support values) clears the threshold.
    Use it to screen grasps, e.g. ``epsilon_at_least(..., STABLE_EPSILON)``.
    """
    pts, nrm, c = _contact_arrays(points, normals, centre)
    return bool(
        _core.epsilon_at_least(
            pts,
            nrm,
            c,
            as_real(max_radius, "max_radius"),
            as_real(threshold, "threshold"),
            friction=as_real(friction, "friction"),
            cone_edges=cone_edges,  # checked by the core
            gws=str(gws),
            torsion=as_real(torsion, "torsion"),
            gravity=_optional(gravity, 3, "gravity"),
            task_wrench=_optional(task_wrench, 6, "task_wrench"),
        )
    )


def grasp_wrenches(
    points: Any,
    normals: Any,
    centre: Any,
    max_radius: float,
    friction: float = DEFAULT_FRICTION,
    cone_edges: int = DEFAULT_CONE_EDGES,
    gws: str = "L1",
    *,
    torsion: float = 0.0,
    gravity: Any = None,
) -> np.ndarray:
    """The (W, 6) wrenches (force, torque / max_radius) whose convex hull is the GWS."""
    pts, nrm, c = _contact_arrays(points, normals, centre)
    return _core.grasp_wrenches(
        pts,
        nrm,
        c,
        as_real(max_radius, "max_radius"),
        friction=as_real(friction, "friction"),
        cone_edges=cone_edges,  # checked by the core
        gws=str(gws),
        torsion=as_real(torsion, "torsion"),
        gravity=_optional(gravity, 3, "gravity"),
    )


def grasp_volumes(grasps: Any) -> np.ndarray:
    """The GWS volume of each grasp, as an (N,) array (0 where it was not computed).

    Grasps from :func:`plan_grasps` and :func:`simulate_grasp` compute their volume when it is
    first read, since the volume needs the whole 6-D hull where ε needs only its facets nearest
    the origin; this computes many at once, in parallel, and each grasp keeps its value.
    """
    gs = as_list(grasps, "grasps")
    if not all(isinstance(g, _core.Grasp) for g in gs):
        raise InputError("grasp_volumes needs Grasp objects")
    return _core.grasp_volumes(gs)


def wrench_space_quality(
    wrenches: Any, task_wrench: Any = None, volume: bool = True
) -> GraspQuality:
    """ε and volume of the convex hull of arbitrary (W, 6) wrenches."""
    from ._arrays import as_float_array

    w = as_float_array(wrenches, "wrenches")
    if w.ndim != 2 or w.shape[1] != 6:
        raise InputError(f"wrenches must have shape (W, 6), got {w.shape}")
    task = _optional(task_wrench, 6, "task_wrench")
    return _core.wrench_space_quality(w, task, volume=as_flag(volume, "volume"))


def object_frame(mesh: trimesh.Trimesh) -> tuple[np.ndarray, float]:
    """The torque reference of a mesh: (centre of mass, max radius).

    The centre of mass is the volume centroid when the mesh is watertight with positive volume;
    otherwise (open or non-manifold meshes such as a wine glass) the volume centroid of its
    convex hull, which is what a solid of the same outline would have; for a flat mesh (no hull)
    the mean of its vertices. The max radius is the largest distance from that centre to a
    vertex (GraspIt!'s convention).
    """
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise InputError("object_frame needs a non-empty trimesh.Trimesh")
    if mesh.is_watertight and mesh.volume > 0:
        centre = np.asarray(mesh.center_mass, dtype=np.float64)
    elif is_flat(mesh):
        centre = np.asarray(mesh.vertices.mean(axis=0), dtype=np.float64)
    else:
        hull = mesh.convex_hull
        centre = np.asarray(
            hull.center_mass if hull.volume > 0 else mesh.vertices.mean(axis=0), dtype=np.float64
        )
    radius = float(np.max(np.linalg.norm(mesh.vertices - centre, axis=1)))
    return centre, radius


def is_flat(mesh: trimesh.Trimesh) -> bool:
    """Whether all the vertices lie in a plane (or on a line): the mesh encloses no volume and
    has no 3-D convex hull. The core's coplanarity test (``_core.is_flat``), the one a
    decomposition's fit applies to the mesh's samples."""
    return _core.is_flat(np.ascontiguousarray(mesh.vertices, dtype=np.float64))
