"""A short user script over the public API, type-checked with mypy --strict by test_typing.py."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

import sqgrasp_rs as sg


def best_epsilon(plan: sg.GraspPlan) -> float:
    return max((g.epsilon for g in plan.grasps), default=0.0)


def main() -> None:
    mesh = sg.sample_object("bottle")
    options: sg.PlanOptions = sg.PlanOptions(n=2, spacing=0.05)
    plan = sg.plan_grasps(mesh, options=options.replace(seed=1))
    grasp: sg.Grasp = plan.grasps[0]
    pose: npt.NDArray[np.float64] = grasp.pose
    joints: dict[str, float] = grasp.joints
    quality: sg.GraspQuality | None = grasp.quality
    eps: float = 0.0 if quality is None else quality.epsilon
    node: int | None = grasp.node
    validation: sg.Validation | None = grasp.validation
    tree = sg.decompose(mesh, n=2)
    leaf: sg.TreeNode = tree.leaves[0]
    level: int = leaf.level
    q = sg.grasp_quality(grasp.contact_points, grasp.contact_normals, (0, 0, 0), 0.1)
    held: bool | None = None if validation is None else validation.held
    opts: sg.SimulateOptions = sg.SimulateOptions(friction=0.5)
    again = sg.simulate_grasp(sg.Hand.barrett(), mesh, grasp.start_pose, options=opts)
    print(best_epsilon(plan), pose.shape, len(joints), eps, node, level, q.status, held)
    stats: sg.PlanStats = plan.stats
    screened: int | None = stats.screened_out
    stage_seconds: dict[str, float] = stats.stage_seconds
    print(again.status, opts.friction, tree.cut_error(2))
    print(stats.candidates + stats.stable, screened, sum(stage_seconds.values()), stats.reason)


if __name__ == "__main__":
    main()
