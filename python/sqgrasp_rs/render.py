"""Headless pictures (matplotlib, Agg backend): meshes and superquadrics side by side."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from ._arrays import as_path
from .errors import InputError
from .mesh import check_mesh
from .plan_io import atomic_write

__all__ = ["PALETTE", "render_panels", "shaded_colors"]

#: Colours given to superquadrics in order (colour-blind-safe Okabe–Ito palette).
PALETTE = (
    "#0072B2",
    "#E69F00",
    "#009E73",
    "#CC79A7",
    "#56B4E9",
    "#D55E00",
    "#F0E442",
    "#999999",
)

#: Light direction for the flat shading (towards the viewer, from the upper left).
LIGHT = np.array([-0.4, -0.6, 0.7]) / np.linalg.norm([-0.4, -0.6, 0.7])


def shaded_colors(normals: np.ndarray, color: str, alpha: float = 1.0) -> np.ndarray:
    """RGBA per face: the base colour scaled by a Lambert term with some ambient light."""
    from matplotlib.colors import to_rgb

    base = np.asarray(to_rgb(color))
    lambert = np.clip(normals @ LIGHT, 0.0, 1.0)
    shade = 0.35 + 0.65 * lambert
    rgb = np.clip(base[None, :] * shade[:, None], 0.0, 1.0)
    return np.column_stack([rgb, np.full(len(rgb), alpha)])


def picture_path(path: Any) -> Path:
    """``path`` as a picture's file: an InputError for a suffix other than ``.png`` (the
    pictures are PNG: ``x.svg`` got PNG bytes); a name without a suffix is written as given."""
    out = as_path(path, "path")
    if out.suffix.lower() not in ("", ".png"):
        raise InputError(f"pictures are PNG: the path must end in .png, got {str(out)!r}")
    return out


def check_picture_mesh(mesh: Any) -> trimesh.Trimesh:
    """``mesh`` if a picture can draw it: an InputError unless a ``trimesh.Trimesh`` (a path or
    None was an AttributeError deep in the drawing), a MeshError unless a usable one."""
    if not isinstance(mesh, trimesh.Trimesh):
        raise InputError(f"mesh must be a trimesh.Trimesh, got {type(mesh).__name__}")
    check_mesh(mesh, "the picture's mesh", outward=False)
    return mesh


def render_panels(
    panels: Sequence[tuple[str, Sequence[tuple[Any, str, float]]]],
    path: str | Path,
    *,
    elevation: float = 20.0,
    azimuth: float = -60.0,
    panel_size: float = 3.2,
    columns: int | None = None,
    shared_bounds: bool = True,
) -> Path:
    """Draw one 3-D panel per ``(title, [(trimesh or (N, 3) points, colour, alpha), ...])`` in a
    row (or rows of ``columns``) and save a PNG at ``path`` (atomically; ``.png`` or no suffix).
    With ``shared_bounds`` all panels share the bounds of everything drawn, so sizes compare;
    otherwise each panel fits its own."""
    out = picture_path(path)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    def bounds(item: Any) -> np.ndarray:
        if isinstance(item, np.ndarray):
            return np.array([item.min(axis=0), item.max(axis=0)])
        return np.asarray(item.bounds)

    drawn = [bounds(m) for _, items in panels for (m, _, _) in items]
    if not drawn:
        raise ValueError("nothing to draw")
    cols = len(panels) if columns is None else max(1, min(int(columns), len(panels)))
    rows = -(-len(panels) // cols)

    def frame(boxes: list[np.ndarray]) -> tuple[np.ndarray, float]:
        lo = np.min([b[0] for b in boxes], axis=0)
        hi = np.max([b[1] for b in boxes], axis=0)
        return (lo + hi) / 2, float(np.max(hi - lo)) / 2 * 1.05

    centre, half = frame(drawn)
    fig = plt.figure(figsize=(panel_size * cols, (panel_size + 0.3) * rows))
    for k, (title, items) in enumerate(panels):
        ax = fig.add_subplot(rows, cols, k + 1, projection="3d")
        if not shared_bounds:
            centre, half = frame([bounds(m) for (m, _, _) in items])
        for mesh, color, alpha in items:
            if isinstance(mesh, np.ndarray):  # a point cloud
                ax.scatter(*mesh.T, s=0.5, c=color, alpha=alpha, depthshade=False)
                continue
            tris = np.asarray(mesh.triangles)
            coll = Poly3DCollection(tris, linewidths=0.0)
            coll.set_facecolor(shaded_colors(np.asarray(mesh.face_normals), color, alpha))
            ax.add_collection3d(coll)
        for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre, strict=True):
            setter(c - half, c + half)
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=elevation, azim=azimuth)
        ax.set_axis_off()
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    try:
        # A PNG whatever the suffix, at exactly ``path`` (savefig would append ".png" to a
        # name without one), written atomically.
        with atomic_write(out, "wb") as f:
            fig.savefig(f, dpi=110, format="png")
    finally:
        plt.close(fig)
    return out
