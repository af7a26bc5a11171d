"""Simulating one grasp on the original mesh (computed in Rust): approach, close, contacts, ε."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import trimesh

from . import _core
from ._arrays import as_list, as_options, as_pose, as_real, as_vector
from .errors import InputError
from .hand import Hand, as_hand
from .mesh import check_mesh
from .quality import object_frame

__all__ = [
    "CONTACT_THRESHOLD",
    "STATUSES",
    "Grasp",
    "Plane",
    "SimulateOptions",
    "make_scene",
    "simulate_grasp",
]

#: GraspIt!'s contact threshold at the time of the paper (0.1 mm): closer bodies touch.
CONTACT_THRESHOLD: float = _core.CONTACT_THRESHOLD
#: One simulated grasp (poses 4x4 in the object frame, normals into the object; see its fields).
Grasp = _core.Grasp
#: How one grasp is simulated, with the core's defaults (GraspIt!'s autoGrasp).
SimulateOptions = _core.SimulateOptions

#: What ``Grasp.status`` can be.
STATUSES = {
    "ok": "the hand closed on the object and touches it",
    "start_collision": "the hand overlaps the object or an obstacle at the start pose",
    "no_contact": "the fingers closed without touching the object",
}


@dataclass(frozen=True)
class Plane:
    """An obstacle plane through ``point``; its ``normal`` side is free space (a table top)."""

    point: tuple[float, float, float] = (0.0, 0.0, 0.0)
    normal: tuple[float, float, float] = (0.0, 0.0, 1.0)


def _obstacle_mesh(mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray, bool]:
    """An obstacle mesh as the core takes it: vertices, faces and whether it is closed (a
    watertight, consistently wound mesh, solid on the side its faces point away from; each
    body by its own winding). An open mesh is a sheet."""
    closed = bool(mesh.is_watertight and mesh.is_winding_consistent)
    return np.asarray(mesh.vertices, float), np.asarray(mesh.faces, np.int64), closed


def make_scene(mesh: trimesh.Trimesh, obstacles: Sequence[Any] = ()) -> _core.Scene:
    """The collision scene of a mesh and its obstacles, with the mesh's torque reference
    (:func:`object_frame`); build it once and reuse it for many grasps. Obstacles are
    planes (:class:`Plane`, the normal side free) and meshes. A closed (watertight,
    consistently wound) mesh is solid on the side its faces point away from: wound outward a
    block a hand may not start in, wound inward an enclosure (a bin, a room) free inside; an
    :class:`InputError` if one holds the object (a winding the wrong way round). An open mesh
    is a sheet."""
    if not isinstance(mesh, trimesh.Trimesh):
        raise InputError(f"the object must be a trimesh.Trimesh, got {type(mesh).__name__}")
    check_mesh(mesh, "the object mesh")
    planes, meshes = [], []
    for k, ob in enumerate(as_list(obstacles, "obstacles")):
        if isinstance(ob, Plane):
            planes.append(
                (
                    tuple(as_vector(ob.point, 3, "plane point")),
                    tuple(as_vector(ob.normal, 3, "plane normal")),
                )
            )
        elif isinstance(ob, trimesh.Trimesh):
            check_mesh(ob, f"obstacle {k}", outward=False)  # wound either way (turned below)
            meshes.append(_obstacle_mesh(ob))
        else:
            raise InputError(
                f"obstacles must be sg.Plane or trimesh.Trimesh, got {type(ob).__name__}"
            )
    centre, radius = object_frame(mesh)
    return _core.Scene(
        np.ascontiguousarray(mesh.vertices, dtype=np.float64),
        np.ascontiguousarray(mesh.faces, dtype=np.int64),
        bool(mesh.is_watertight and mesh.is_winding_consistent),
        planes,
        meshes,
        centre=tuple(centre),
        max_radius=radius,
    )


def simulate_grasp(
    hand: Hand,
    mesh: trimesh.Trimesh,
    pose: Any,
    spread: float | None = None,
    obstacles: Sequence[Any] = (),
    friction: float | None = None,
    *,
    dofs: Any = None,
    options: SimulateOptions | None = None,
    threshold: float | None = None,
    max_approach: float | None = None,
    scene: _core.Scene | None = None,
    self_collision: bool | None = None,
) -> Grasp:
    """Simulate one grasp of ``hand`` on ``mesh`` from the palm pose ``pose`` (4x4, palm +z
    towards the object): approach palm first until the first contact, close every closing DOF
    (coupled joints, breakaway, limits, obstacles), collect the contacts and score them (ε,
    volume). ``spread`` overrides the preshape of a DOF named "spread"; ``dofs`` gives the
    whole preshape. The simulation knobs are :class:`SimulateOptions` fields (``options``, and
    the keywords ``friction``, ``threshold`` (the contact threshold, m), ``max_approach`` (m)
    and ``self_collision`` laid over it; ``None`` keeps the core's default, friction the
    hand's). With ``self_collision`` a closing finger also stops on the rest of the hand
    (pieces that already touch when it starts closing, like neighbours at a joint, are exempt).
    ``scene`` (from :func:`sqgrasp_rs.grasp.make_scene`) saves rebuilding the mesh's collision
    structures.
    """
    hand = as_hand(hand, default=False)
    start = as_pose(pose)
    preshape = np.array(
        hand.default_dofs if dofs is None else as_vector(dofs, len(hand.dofs), "dofs")
    )
    if spread is not None:
        if "spread" not in hand.dof_names:
            raise InputError(f"hand {hand.name!r} has no 'spread' dof")
        preshape[hand.dof_names.index("spread")] = as_real(spread, "spread")
    given = dict(
        friction=friction,
        contact_threshold=threshold,
        max_approach=max_approach,
        self_collision=self_collision,
    )
    given = {k: v for k, v in given.items() if v is not None}
    base = as_options(options, SimulateOptions)
    opts = base.replace(**given) if given else base
    if scene is not None and not isinstance(scene, _core.Scene):
        raise InputError(f"scene must come from sg.grasp.make_scene, got {type(scene).__name__}")
    scene = make_scene(mesh, obstacles) if scene is None else scene
    # One candidate through the same batch path the planner uses.
    (grasp,) = _core.simulate_grasps(
        hand._model,
        scene,
        start[None],
        np.ascontiguousarray(preshape, dtype=np.float64),
        opts,
    )
    return grasp
