"""The planner (paper §III–IV): candidates on the decomposition tree, simulated on the mesh in
parallel in the Rust core, ranked by ε."""

from __future__ import annotations

import json
import time
import warnings
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from . import _core
from .decompose import DecompositionTree, DecompositionWarning, decompose
from .errors import PlanError
from .grasp import CONTACT_THRESHOLD, Grasp, make_scene
from .hand import Hand
from .mesh import GRASPABLE_EXTENT, sample_surface
from .quality import GraspQuality, object_frame

__all__ = ["STRATEGIES", "GraspPlan", "load_plan", "plan_grasps"]

#: Planning strategies (see plan_grasps).
STRATEGIES = ("tree", "greedy", "level", "uniform")
#: GraspIt!'s primitive planner starts candidates this far off the primitive surface.
DEFAULT_STANDOFF = 0.08
#: Two grasps look alike when their palms are closer than this (metres) ...
DISTINCT_POSITION = 0.02
#: ... and their approach directions differ by less than this (radians, 20 degrees).
DISTINCT_ANGLE = np.radians(20.0)
PLAN_FORMAT = "sqgrasp_rs.grasp_plan"


@dataclass
class GraspPlan:
    """Grasps that touched the object, best ε first, with where in the tree each came from."""

    grasps: list[Grasp]
    stats: dict[str, Any]
    hand_name: str = ""
    tree: DecompositionTree | None = field(default=None, repr=False)

    def distinct(
        self, k: int, position: float = DISTINCT_POSITION, angle: float = DISTINCT_ANGLE
    ) -> list[Grasp]:
        """The ``k`` best grasps that are visually distinguishable: a grasp is skipped when a
        better one has its palm within ``position`` metres and its approach axis within
        ``angle`` radians."""
        chosen: list[Grasp] = []
        for g in self.grasps:
            p, a = g.pose[:3, 3], g.pose[:3, 2]
            if all(
                np.linalg.norm(p - c.pose[:3, 3]) > position
                or np.arccos(np.clip(a @ c.pose[:3, 2], -1, 1)) > angle
                for c in chosen
            ):
                chosen.append(g)
                if len(chosen) >= k:
                    break
        return chosen

    def render(
        self, path: str | Path, mesh: trimesh.Trimesh, hand: Hand | None = None, k: int = 3
    ) -> Path:
        """PNG of the ``k`` best distinct grasps, the posed hand on the object, one panel each,
        titled with the level and ε (like the paper's Fig. 3). Headless."""
        from .render import render_panels

        hand = Hand.barrett() if hand is None else hand
        panels = []
        for g in self.distinct(k):
            items = [(mesh, "#BBBBBB", 1.0)]
            items += [(m, "#0072B2", 1.0) for m in hand.link_meshes(g.pose, g.joints)]
            level = "uniform" if g.level is None else f"level {g.level}"
            panels.append((f"{level}, eps {g.epsilon:.3f}", items))
        if not panels:
            raise PlanError("the plan holds no grasp to draw")
        return render_panels(panels, path, elevation=25.0, azimuth=-50.0)

    def to_dict(self) -> dict[str, Any]:
        return {
            "format": PLAN_FORMAT,
            "version": 1,
            "hand": self.hand_name,
            "stats": self.stats,
            "grasps": [_grasp_to_dict(g) for g in self.grasps],
        }

    def save(self, path: str | Path) -> Path:
        """JSON: per grasp the start and final 4x4 poses, DOFs, joint values, contacts
        (points, normals into the object, links), ε, volume, status, node, level."""
        path = Path(path)
        path.write_text(json.dumps(self.to_dict()))
        return path


def _grasp_to_dict(g: Grasp) -> dict[str, Any]:
    return {
        "start_pose": g.start_pose.tolist(),
        "pose": g.pose.tolist(),
        "dofs": g.dofs.tolist(),
        "joints": g.joints,
        "contact_points": g.contact_points.tolist(),
        "contact_normals": g.contact_normals.tolist(),
        "contact_links": g.contact_links,
        "status": g.status,
        "epsilon": g.epsilon,
        "volume": g.volume,
        "force_closure": bool(g.quality and g.quality.force_closure),
        "node": g.node,
        "level": g.level,
    }


def load_plan(path: str | Path) -> GraspPlan:
    """Read a plan written by :meth:`GraspPlan.save`."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise PlanError(f"{path}: cannot read a grasp plan: {exc}") from exc
    if data.get("format") != PLAN_FORMAT:
        raise PlanError(f"{path}: not a grasp plan")
    grasps = []
    for d in data["grasps"]:
        q = GraspQuality(
            epsilon=d["epsilon"],
            volume=d["volume"],
            force_closure=d["force_closure"],
            status="force_closed" if d["force_closure"] else "not_force_closed",
            reason=None,
            wrenches=0,
        )
        grasps.append(
            Grasp(
                start_pose=np.asarray(d["start_pose"]),
                pose=np.asarray(d["pose"]),
                dofs=np.asarray(d["dofs"]),
                joints=dict(d["joints"]),
                contact_points=np.asarray(d["contact_points"]).reshape(-1, 3),
                contact_normals=np.asarray(d["contact_normals"]).reshape(-1, 3),
                contact_links=list(d["contact_links"]),
                status=d["status"],
                quality=q,
                node=d["node"],
                level=d["level"],
            )
        )
    return GraspPlan(grasps, data["stats"], data.get("hand", ""))


def _check(mesh: Any, n: int, spacing: float, strategy: str, level: int | None) -> None:
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise PlanError("plan_grasps needs a non-empty trimesh.Trimesh (see sg.load_mesh)")
    extent = float(np.max(mesh.extents))
    if not GRASPABLE_EXTENT[0] <= extent <= GRASPABLE_EXTENT[1]:
        raise PlanError(
            f"the object is {extent:.4g} m across, outside the graspable range "
            f"{GRASPABLE_EXTENT[0]}-{GRASPABLE_EXTENT[1]} m: check its units (sg.load_mesh "
            "converts mm, cm and inches)"
        )
    if int(n) < 1:
        raise PlanError(f"n must be at least 1, got {n}")
    if not (np.isfinite(spacing) and spacing > 0):
        raise PlanError(f"spacing must be positive, got {spacing}")
    if strategy not in STRATEGIES:
        raise PlanError(f"strategy must be one of {STRATEGIES}, got {strategy!r}")
    if strategy == "level" and (level is None or not 1 <= int(level) <= int(n)):
        raise PlanError(f'strategy "level" needs level=m with 1 <= m <= n, got {level}')


def _no_grasp_reason(summary: dict[str, Any], mesh: trimesh.Trimesh, hand: Hand) -> str:
    """Why a plan holds no stable grasp, in words a user can act on."""
    if summary["candidates"] == 0:
        return "no candidate could be generated (spacing larger than the superquadrics?)"
    if summary["touched"] == 0:
        return (
            f"every candidate collided at its start pose or closed on nothing "
            f"({summary['rejected']})"
        )
    span = max(
        np.linalg.norm(p[:3, 3]) for p in hand.link_poses(None, np.zeros(len(hand.dofs))).values()
    )
    size = float(np.max(mesh.extents))
    if size > 2 * span:
        return (
            f"the object ({size:.2f} m) is much larger than the open hand ({2 * span:.2f} m): "
            "the fingers cannot reach around it"
        )
    return f"no grasp reached eps >= {summary['threshold']} (best touched grasps are kept)"


def plan_grasps(
    mesh: trimesh.Trimesh,
    hand: Hand | None = None,
    n: int = 6,
    strategy: str = "tree",
    spacing: float = 0.0254,
    threshold: float = 0.1,
    friction: float = 1.0,
    obstacles: tuple[Any, ...] = (),
    seed: int = 0,
    *,
    level: int | None = None,
    standoff: float = DEFAULT_STANDOFF,
    spread: float | None = None,
) -> GraspPlan:
    """Plan grasps on ``mesh`` (metres) with ``hand`` (default: the shipped Barrett).

    Strategies: ``"tree"`` plans on all 2n − 1 nodes of the decomposition tree; ``"greedy"``
    goes top-down and stops at the first level holding a grasp with ε ≥ ``threshold``;
    ``"level"`` plans on the single level ``level=m``; ``"uniform"`` approaches along the
    mesh's own normals at the same spacing (no tree). Every candidate is simulated on the
    original mesh (approach, close, contacts, ε) in parallel in the core.
    """
    _check(mesh, n, spacing, strategy, level)
    hand = Hand.barrett() if hand is None else hand
    timings: dict[str, float] = {}
    t_start = time.perf_counter()
    scene = make_scene(mesh, obstacles)
    centre, radius = object_frame(mesh)
    preshape = np.array(hand.default_dofs)
    if spread is not None and "spread" in hand.dof_names:
        preshape[hand.dof_names.index("spread")] = float(spread)
    tree = None
    batches: list[tuple[np.ndarray, int | None, int | None]] = []
    t0 = time.perf_counter()
    if strategy == "uniform":
        area = float(mesh.area)
        count = max(8, round(area / spacing**2))
        pts, nrm = sample_surface(mesh, count=count, seed=seed)
        axes = np.linalg.eigh(np.cov((pts - pts.mean(0)).T))[1].T.copy()
        poses = _core.surface_candidates(
            pts, nrm, axes, standoff, tuple(hand.approach), tuple(hand.thumb)
        )
        batches.append((poses, None, None))
        timings["candidates"] = time.perf_counter() - t0
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DecompositionWarning)
            tree = decompose(mesh, n=n, seed=seed)
        timings["decompose"] = time.perf_counter() - t0
    stats: Counter[str] = Counter()
    grasps: list[Grasp] = []

    def run(node_ids: list[int]) -> None:
        assert tree is not None
        t = time.perf_counter()
        sets = _core.superquadric_candidates(
            [tree[i].superquadric for i in node_ids],
            float(spacing),
            float(standoff),
            tuple(hand.approach),
            tuple(hand.thumb),
        )
        timings["candidates"] = timings.get("candidates", 0.0) + time.perf_counter() - t
        for i, poses in zip(node_ids, sets, strict=True):
            batches.append((poses, i, tree[i].level))

    if tree is not None:
        if strategy == "tree":
            run([node.id for node in tree])
        elif strategy == "level":
            run([node.id for node in tree.cut(int(level))])  # type: ignore[arg-type]
    t_sim = 0.0

    def simulate(poses: np.ndarray, node: int | None, lvl: int | None) -> None:
        nonlocal t_sim
        if len(poses) == 0:
            return
        t = time.perf_counter()
        outs = _core.simulate_grasps(
            hand._model,
            scene,
            np.ascontiguousarray(poses),
            np.ascontiguousarray(preshape, dtype=np.float64),
            tuple(hand.approach),
            tuple(centre),
            float(radius),
            friction=float(friction),
            threshold=CONTACT_THRESHOLD,
        )
        t_sim += time.perf_counter() - t
        stats["candidates"] += len(poses)
        stats["simulated"] += len(poses)
        for out in outs:
            stats[out["status"]] += 1
            if out["status"] != "ok":
                continue
            g = Grasp.from_core(out, hand, node, lvl)
            assert g.quality is not None
            stats["force_closed"] += int(g.quality.force_closure)
            stats["stable"] += int(g.epsilon >= threshold)
            grasps.append(g)

    if strategy == "greedy":
        assert tree is not None
        seen: set[int] = set()
        for m in range(1, tree.n + 1):
            new = [node.id for node in tree.cut(m) if node.id not in seen]
            seen.update(new)
            batches.clear()
            run(new)
            for poses, node, lvl in batches:
                simulate(poses, node, lvl)
            stats["levels_planned"] = m
            if any(g.epsilon >= threshold for g in grasps):
                break
    else:
        for poses, node, lvl in batches:
            simulate(poses, node, lvl)
    timings["simulate"] = t_sim
    grasps.sort(key=lambda g: -g.epsilon)
    summary: dict[str, Any] = {
        "candidates": stats["candidates"],
        "simulated": stats["simulated"],
        "touched": stats["ok"],
        "rejected": {
            "start_collision": stats["start_collision"],
            "no_contact": stats["no_contact"],
        },
        "force_closed": stats["force_closed"],
        "stable": stats["stable"],
        "threshold": threshold,
        "strategy": strategy,
        "seconds": time.perf_counter() - t_start,
        "stage_seconds": timings,
    }
    if "levels_planned" in stats:
        summary["levels_planned"] = stats["levels_planned"]
    if not stats["stable"]:
        summary["reason"] = _no_grasp_reason(summary, mesh, hand)
    return GraspPlan(grasps, summary, hand.name, tree)
