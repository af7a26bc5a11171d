"""Superquadrics: the model (evaluated in Rust) and the multi-start fit."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from . import _core
from ._arrays import as_flag, as_list, as_options, as_points, as_pose, as_real, as_vector
from .errors import InputError

__all__ = ["FitInfo", "FitOptions", "FitReport", "Superquadric", "fit_superquadric"]


#: Options of :func:`fit_superquadric`, with the core's defaults.
FitOptions = _core.FitOptions
#: How a fit went: ``mean_radial_error`` (m, over all the input points), ``cost``,
#: ``iterations``, ``start`` (``principal_axis_k``: the k-th principal axis as local z,
#: ``cut_plane_k``: the same centred on the cut plane, ``warm_i``: the i-th warm start),
#: ``start_costs``, ``points_used``.
FitReport = _core.FitReport
#: The earlier name of :data:`FitReport`.
FitInfo = FitReport


class Superquadric(_core.Superquadric):
    """A superquadric (convex superellipsoid) in the object frame.

    ``scale`` = (a1, a2, a3) in metres, ``shape`` = (e1, e2) in [0.01, 2], ``pose`` a 4x4 rigid
    transform from the superquadric's local frame to the object frame. Every method takes and
    returns numpy arrays and runs in the Rust core.
    """

    fit_info: FitReport | None = None

    def __new__(cls, scale: Any, shape: Any, pose: Any = None) -> Superquadric:
        return super().__new__(
            cls,
            as_vector(scale, 3, "scale"),
            as_vector(shape, 2, "shape"),
            None if pose is None else as_pose(pose),
        )

    @classmethod
    def _wrap(cls, core: _core.Superquadric) -> Superquadric:
        return cls(core.scale, core.shape, core.pose)

    @property
    def centre(self) -> np.ndarray:
        """Centre of the superquadric in the object frame."""
        return self.pose[:3, 3].copy()

    def inside_outside(self, points: Any) -> np.ndarray:
        """F per point: < 1 inside, 1 on the surface, > 1 outside."""
        return super().inside_outside(as_points(points))

    def radial_distance(self, points: Any, signed: bool = False) -> np.ndarray:
        """Distance to the surface along the ray from the centre (signed: positive outside)."""
        return super().radial_distance(as_points(points), as_flag(signed, "signed"))

    def normals(self, points: Any) -> np.ndarray:
        """Outward unit normals of the level sets of F through the points."""
        return super().normals(as_points(points))

    def project(self, points: Any) -> np.ndarray:
        """Surface points on the rays from the centre through the points."""
        return super().project(as_points(points))

    def sample_surface(
        self, spacing: float = _core.DEFAULT_SPACING
    ) -> tuple[np.ndarray, np.ndarray]:
        """Surface points about ``spacing`` metres apart (default: the planner's candidate
        spacing, one inch) and their outward normals."""
        return super().sample_surface(as_real(spacing, "spacing"))

    def to_trimesh(self, segments: int = 64) -> Any:
        """A closed, outward-oriented ``trimesh.Trimesh`` of the surface."""
        import trimesh

        vertices, faces = self.tessellate(segments)  # checked by the core
        return trimesh.Trimesh(vertices=vertices, faces=faces, process=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready parameters."""
        return {
            "scale": self.scale.tolist(),
            "shape": self.shape.tolist(),
            "pose": self.pose.tolist(),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Superquadric:
        try:
            return cls(data["scale"], data["shape"], data["pose"])
        except (KeyError, TypeError) as exc:
            got = sorted(data) if isinstance(data, dict) else type(data).__name__
            raise InputError(f"a superquadric needs scale, shape and pose, got {got}") from exc

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, _core.Superquadric):
            return NotImplemented
        return bool(
            np.array_equal(self.scale, other.scale)
            and np.array_equal(self.shape, other.shape)
            and np.array_equal(self.pose, other.pose)
        )

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        s, e, c = self.scale, self.shape, self.centre
        return (
            f"Superquadric(scale=({s[0]:.4g}, {s[1]:.4g}, {s[2]:.4g}), "
            f"shape=({e[0]:.3g}, {e[1]:.3g}), centre=({c[0]:.4g}, {c[1]:.4g}, {c[2]:.4g}))"
        )


def fit_superquadric(
    points: Any,
    seed: int | None = None,
    volume_factor: bool | None = None,
    *,
    options: FitOptions | None = None,
    max_points: int | None = None,
    screen_points: int | None = None,
    max_iterations: int | None = None,
    cut_plane: tuple[Any, Any] | None = None,
    warm_start: _core.Superquadric | Sequence[_core.Superquadric] | None = None,
    two_sided: bool | None = None,
) -> Superquadric:
    """Fit one superquadric to an (N, 3) point cloud (metres) by bounded Levenberg–Marquardt on
    the radial Euclidean distance.

    Every principal axis of the cloud is tried as the local z axis (a wrong z is a local minimum
    LM cannot leave); ``cut_plane=(point, normal)`` adds starts centred on the plane for clouds
    that are one side of a cut; ``warm_start`` (a superquadric or a sequence of them) adds a
    start from each. The knobs are :class:`FitOptions` fields (``options``, with the keywords
    laid over it; ``None`` keeps the core's default): starts are screened on an even subsample
    of ``screen_points`` (200) and the best are refined on an even subsample of at most
    ``max_points`` (1000), ``max_iterations`` (100); ``volume_factor`` (on) multiplies
    residuals by (a1·a2·a3)^(1/4), which stops huge flat fits on partial clouds;
    ``two_sided=True`` refines on the radial distance plus a term that charges superquadric
    surface lying outside the cloud and farther than one point spacing from every point (the
    paper's fit is one-sided: surface where there are no points costs nothing).

    Returns a :class:`Superquadric` whose ``fit_info`` (a :class:`FitReport`) holds the
    diagnostics. Raises :class:`FitError` for clouds that cannot carry a 3-D shape (fewer than
    11 points, NaN, identical, collinear or coplanar points), :class:`InputError` for a bad
    argument.
    """
    pts = as_points(points)
    cut_point = cut_normal = None
    if cut_plane is not None:
        try:
            point, normal = cut_plane
        except (TypeError, ValueError) as exc:
            raise InputError("cut_plane must be a (point, normal) pair") from exc
        cut_point = as_vector(point, 3, "cut_plane point")
        cut_normal = as_vector(normal, 3, "cut_plane normal")
    if warm_start is None:
        warm = []
    elif isinstance(warm_start, _core.Superquadric):
        warm = [warm_start]
    else:
        warm = as_list(warm_start, "warm_start")
    if not all(isinstance(w, _core.Superquadric) for w in warm):
        raise InputError("warm_start must be a Superquadric or a sequence of them")
    given = dict(
        seed=seed,
        volume_factor=volume_factor,
        max_points=max_points,
        screen_points=screen_points,
        max_iterations=max_iterations,
        two_sided=two_sided,
    )
    fields = {k: v for k, v in given.items() if v is not None}
    base = as_options(options, FitOptions)
    opts = base.replace(**fields) if fields else base
    core, report = _core.fit_superquadric(
        pts, opts, cut_point=cut_point, cut_normal=cut_normal, warm_starts=warm
    )
    sq = Superquadric._wrap(core)
    sq.fit_info = report
    return sq
