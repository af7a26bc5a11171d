"""sqgrasp_rs: grasp planning via superquadric decomposition trees, with a Rust core.

>>> import sqgrasp_rs as sg
>>> mesh = sg.load_mesh("mug.obj")                      # trimesh.Trimesh in metres
>>> pts, nrm = sg.sample_surface(mesh, count=4000, seed=0)
>>> sq = sg.fit_superquadric(pts, seed=0)               # sg.Superquadric
>>> tree = sg.decompose(mesh, n=6, seed=0)              # sg.DecompositionTree, 2n - 1 nodes
>>> plan = sg.plan_grasps(mesh, validate=True)          # sg.GraspPlan, shake-tested grasps
"""

from ._interrupt import deferred_sigint as _deferred_sigint

# A Ctrl-C during the dependencies' imports is held, not swallowed (see _interrupt).
with _deferred_sigint():
    from . import samples
    from ._core import __version__
    from .dataset import DatasetResult, plan_dataset
    from .decompose import (
        DecomposeOptions,
        DecompositionTree,
        DecompositionWarning,
        TreeNode,
        decompose,
    )
    from .errors import (
        FitError,
        HandError,
        HandWarning,
        InputError,
        MeshError,
        PlanError,
        SqgraspError,
    )
    from .grasp import Grasp, Plane, SimulateOptions, simulate_grasp
    from .hand import Hand
    from .mesh import (
        MAX_SURFACE_SAMPLES,
        SUPPORTED_FORMATS,
        UnitsWarning,
        load_mesh,
        sample_surface,
    )
    from .plan import GraspPlan, PlanOptions, PlanStats, load_plan, plan_grasps
    from .quality import (
        STABLE_EPSILON,
        GraspQuality,
        epsilon_at_least,
        grasp_quality,
        grasp_volumes,
        grasp_wrenches,
        object_frame,
        wrench_space_quality,
    )
    from .samples import sample_object
    from .superquadric import FitInfo, FitOptions, FitReport, Superquadric, fit_superquadric
    from .validate import Validation, validate_grasp, validate_grasps
    from .viewer import view

__all__ = [
    "MAX_SURFACE_SAMPLES",
    "STABLE_EPSILON",
    "SUPPORTED_FORMATS",
    "DatasetResult",
    "DecomposeOptions",
    "DecompositionTree",
    "DecompositionWarning",
    "FitError",
    "FitInfo",
    "FitOptions",
    "FitReport",
    "Grasp",
    "GraspPlan",
    "GraspQuality",
    "Hand",
    "HandError",
    "HandWarning",
    "InputError",
    "MeshError",
    "PlanError",
    "PlanOptions",
    "PlanStats",
    "Plane",
    "SimulateOptions",
    "SqgraspError",
    "Superquadric",
    "TreeNode",
    "UnitsWarning",
    "Validation",
    "__version__",
    "decompose",
    "epsilon_at_least",
    "fit_superquadric",
    "grasp_quality",
    "grasp_volumes",
    "grasp_wrenches",
    "load_mesh",
    "load_plan",
    "object_frame",
    "plan_dataset",
    "plan_grasps",
    "sample_object",
    "sample_surface",
    "samples",
    "simulate_grasp",
    "validate_grasp",
    "validate_grasps",
    "view",
    "wrench_space_quality",
]
