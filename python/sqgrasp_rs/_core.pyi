"""Type stubs of the Rust extension module (checked against the build with mypy.stubtest)."""

from collections.abc import Callable
from typing import final

import numpy as np
import numpy.typing as npt
from typing_extensions import Self, disjoint_base

__all__ = [
    "CLOUD_SPAN",
    "CONTACT_THRESHOLD",
    "DEFAULT_CONE_EDGES",
    "DEFAULT_FINGER_FORCE",
    "DEFAULT_FRICTION",
    "DEFAULT_SPACING",
    "DEFAULT_SURFACE_SAMPLES",
    "DEFAULT_TREE_SAMPLES",
    "DEGENERATE_RATIO",
    "DISTINCT_ANGLE",
    "DISTINCT_POSITION",
    "DRAWS_PER_SAMPLE",
    "GRASPABLE_EXTENT",
    "MAX_FRICTION",
    "MAX_GWS_POINTS",
    "MAX_SURFACE_SAMPLES",
    "MAX_TORSION",
    "PRISMATIC_LEVER",
    "STABLE_EPSILON",
    "STRATEGIES",
    "DecomposeOptions",
    "DecompositionTree",
    "DynamicObject",
    "FitError",
    "FitOptions",
    "FitReport",
    "Grasp",
    "GraspQuality",
    "HandError",
    "HandModel",
    "InputError",
    "MeshError",
    "PlanError",
    "PlanOptions",
    "PlanStats",
    "Scene",
    "ShakeOptions",
    "SimulateOptions",
    "SqgraspError",
    "Superquadric",
    "TreeNode",
    "Validation",
    "__version__",
    "check_sample_budget",
    "check_seed",
    "cloud_diagonal",
    "decompose",
    "distinct",
    "epsilon_at_least",
    "even_surface_samples",
    "farthest_point_sample",
    "fit_superquadric",
    "grasp_quality",
    "grasp_volumes",
    "grasp_wrenches",
    "is_flat",
    "plan",
    "screen_candidates",
    "shake_axis",
    "simulate_grasps",
    "span_problem",
    "superquadric_candidates",
    "validate_grasps",
    "wrench_space_quality",
]

__version__: str
CONTACT_THRESHOLD: float
CLOUD_SPAN: tuple[float, float]
DEFAULT_CONE_EDGES: int
MAX_GWS_POINTS: int
MAX_FRICTION: float
MAX_TORSION: float
DEFAULT_FINGER_FORCE: float
DEGENERATE_RATIO: float
DEFAULT_SURFACE_SAMPLES: int
DEFAULT_TREE_SAMPLES: int
DRAWS_PER_SAMPLE: int
DEFAULT_FRICTION: float
DISTINCT_ANGLE: float
DISTINCT_POSITION: float
GRASPABLE_EXTENT: tuple[float, float]
MAX_SURFACE_SAMPLES: int
DEFAULT_SPACING: float
PRISMATIC_LEVER: float
STABLE_EPSILON: float
STRATEGIES: tuple[str, ...]

class SqgraspError(Exception): ...
class InputError(SqgraspError, ValueError): ...
class MeshError(SqgraspError): ...
class FitError(SqgraspError): ...
class HandError(SqgraspError): ...
class PlanError(SqgraspError): ...

@disjoint_base
class Superquadric:
    def __new__(
        cls,
        scale: npt.NDArray[np.float64],
        shape: npt.NDArray[np.float64],
        pose: npt.NDArray[np.float64] | None = None,
    ) -> Self: ...
    @property
    def scale(self) -> npt.NDArray[np.float64]: ...
    @property
    def shape(self) -> npt.NDArray[np.float64]: ...
    @property
    def pose(self) -> npt.NDArray[np.float64]: ...
    def inside_outside(self, points: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]: ...
    def radial_distance(
        self, points: npt.NDArray[np.float64], signed: bool = False
    ) -> npt.NDArray[np.float64]: ...
    def normals(self, points: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]: ...
    def project(self, points: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]: ...
    def volume(self) -> float: ...
    def sample_surface(
        self, spacing: float = ...
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    def tessellate(
        self, segments: int = 64
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]: ...
    def __getnewargs__(
        self,
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...

@final
class HandModel:
    def __new__(
        cls,
        name: str,
        link_names: list[str],
        palm: int,
        joint_names: list[str],
        joint_kinds: list[str],
        joint_links: list[tuple[int, int]],
        joint_origins: npt.NDArray[np.float64],
        joint_axes: npt.NDArray[np.float64],
        joint_limits: npt.NDArray[np.float64],
        dof_names: list[str],
        dof_joints: list[list[tuple[int, float]]],
        dof_closes: list[bool],
        dof_breakaway: list[bool],
        dof_defaults: list[float | None],
        dof_forces: list[float],
        pieces: list[
            tuple[int, str, npt.NDArray[np.float64], list[float], npt.NDArray[np.float64] | None]
        ],
        approach: tuple[float, float, float] | None = None,
        thumb: tuple[float, float, float] | None = None,
        friction: float | None = None,
        dof_offsets: list[list[float]] | None = None,
        torsion: float | None = None,
        dof_preshapes: list[list[float]] | None = None,
    ) -> HandModel: ...
    @property
    def approach(self) -> list[float]: ...
    @property
    def thumb(self) -> list[float]: ...
    @property
    def friction(self) -> float: ...
    @property
    def torsion(self) -> float: ...
    @property
    def default_dofs(self) -> npt.NDArray[np.float64]: ...
    @property
    def dof_limits(self) -> npt.NDArray[np.float64]: ...
    def joint_values(self, dofs: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]: ...
    def rest_joints(self) -> npt.NDArray[np.float64]: ...
    def link_poses(
        self, pose: npt.NDArray[np.float64], dofs: npt.NDArray[np.float64]
    ) -> npt.NDArray[np.float64]: ...
    def link_poses_from_joints(
        self, pose: npt.NDArray[np.float64], joints: npt.NDArray[np.float64]
    ) -> npt.NDArray[np.float64]: ...

@final
class FitOptions:
    def __new__(
        cls,
        *,
        seed: int | None = None,
        volume_factor: bool | None = None,
        max_points: int | None = None,
        screen_points: int | None = None,
        screen_iterations: int | None = None,
        max_iterations: int | None = None,
        two_sided: bool | None = None,
        surface_weight: float | None = None,
    ) -> FitOptions: ...
    def replace(
        self,
        *,
        seed: int | None = None,
        volume_factor: bool | None = None,
        max_points: int | None = None,
        screen_points: int | None = None,
        screen_iterations: int | None = None,
        max_iterations: int | None = None,
        two_sided: bool | None = None,
        surface_weight: float | None = None,
    ) -> FitOptions: ...
    @property
    def seed(self) -> int: ...
    @property
    def volume_factor(self) -> bool: ...
    @property
    def max_points(self) -> int: ...
    @property
    def screen_points(self) -> int: ...
    @property
    def screen_iterations(self) -> int: ...
    @property
    def max_iterations(self) -> int: ...
    @property
    def two_sided(self) -> bool: ...
    @property
    def surface_weight(self) -> float: ...
    def __eq__(self, other: object, /) -> bool: ...
    def __getnewargs_ex__(self) -> tuple[tuple[()], dict[str, object]]: ...

@final
class FitReport:
    def __new__(
        cls,
        mean_radial_error: float,
        cost: float,
        iterations: int,
        start: str,
        start_costs: list[tuple[str, float]],
        points_used: int,
    ) -> FitReport: ...
    @property
    def mean_radial_error(self) -> float: ...
    @property
    def cost(self) -> float: ...
    @property
    def iterations(self) -> int: ...
    @property
    def start(self) -> str: ...
    @property
    def start_costs(self) -> list[tuple[str, float]]: ...
    @property
    def points_used(self) -> int: ...

def fit_superquadric(
    points: npt.NDArray[np.float64],
    options: FitOptions | None = None,
    cut_point: npt.NDArray[np.float64] | None = None,
    cut_normal: npt.NDArray[np.float64] | None = None,
    warm_starts: list[Superquadric] = ...,
) -> tuple[Superquadric, FitReport]: ...
def check_sample_budget(count: int, oversample: int, max_samples: int | None = None) -> None: ...
def check_seed(seed: int) -> int: ...
def farthest_point_sample(
    points: npt.NDArray[np.float64], count: int, first: int = 0
) -> npt.NDArray[np.int64]: ...
def is_flat(points: npt.NDArray[np.float64]) -> bool: ...
def cloud_diagonal(points: npt.NDArray[np.float64]) -> float: ...
def span_problem(diagonal: float) -> str | None: ...
def even_surface_samples(
    vertices: npt.NDArray[np.float64],
    triangles: npt.NDArray[np.int64],
    face_cdf: npt.NDArray[np.float64],
    w: npt.NDArray[np.float64],
    u: npt.NDArray[np.float64],
    v: npt.NDArray[np.float64],
    count: int,
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]]: ...

@final
class DecomposeOptions:
    def __new__(
        cls,
        *,
        n: int | None = None,
        k: int | None = None,
        seed: int | None = None,
        split_threshold: float | None = None,
        min_region_points: int | None = None,
        max_regions: int | None = None,
        region_fit_points: int | None = None,
        two_sided: bool | None = None,
        surface_weight: float | None = None,
        internal_surface_weight: float | None = None,
    ) -> DecomposeOptions: ...
    def replace(
        self,
        *,
        n: int | None = None,
        k: int | None = None,
        seed: int | None = None,
        split_threshold: float | None = None,
        min_region_points: int | None = None,
        max_regions: int | None = None,
        region_fit_points: int | None = None,
        two_sided: bool | None = None,
        surface_weight: float | None = None,
        internal_surface_weight: float | None = None,
    ) -> DecomposeOptions: ...
    @property
    def n(self) -> int: ...
    @property
    def k(self) -> int: ...
    @property
    def seed(self) -> int: ...
    @property
    def split_threshold(self) -> float: ...
    @property
    def min_region_points(self) -> int: ...
    @property
    def max_regions(self) -> int | None: ...
    @property
    def region_fit_points(self) -> int: ...
    @property
    def two_sided(self) -> bool: ...
    @property
    def surface_weight(self) -> float: ...
    @property
    def internal_surface_weight(self) -> float: ...
    def __eq__(self, other: object, /) -> bool: ...
    def __getnewargs_ex__(self) -> tuple[tuple[()], dict[str, object]]: ...

@final
class TreeNode:
    def __new__(
        cls,
        id: int,
        superquadric: Superquadric,
        parent: int | None,
        children: tuple[int, int] | None,
        point_indices: npt.ArrayLike,
        fit_error: float,
        depth: int,
        level: int,
    ) -> TreeNode: ...
    def __eq__(self, other: object, /) -> bool: ...
    def __hash__(self) -> int: ...
    @property
    def id(self) -> int: ...
    @property
    def superquadric(self) -> Superquadric: ...
    @property
    def parent(self) -> int | None: ...
    @property
    def children(self) -> tuple[int, int] | None: ...
    @property
    def point_indices(self) -> npt.NDArray[np.int64]: ...
    @property
    def fit_error(self) -> float: ...
    @property
    def depth(self) -> int: ...
    @property
    def level(self) -> int: ...
    @property
    def is_leaf(self) -> bool: ...

@disjoint_base
class DecompositionTree:
    def __new__(
        cls,
        nodes: list[TreeNode],
        points: npt.ArrayLike,
        warnings: list[str] | None = None,
        split_regions: int | None = None,
    ) -> Self: ...
    @property
    def nodes(self) -> list[TreeNode]: ...
    @property
    def n(self) -> int: ...
    @property
    def root(self) -> TreeNode: ...
    @property
    def leaves(self) -> list[TreeNode]: ...
    @property
    def points(self) -> npt.NDArray[np.float64]: ...
    @property
    def warnings(self) -> list[str]: ...
    @property
    def split_regions(self) -> int | None: ...
    def cut(self, m: int) -> list[TreeNode]: ...
    def cut_error(self, m: int) -> float: ...
    def __len__(self) -> int: ...
    def __getitem__(self, id: int, /) -> TreeNode: ...

def decompose(
    points: npt.NDArray[np.float64], options: DecomposeOptions | None = None
) -> DecompositionTree: ...

@final
class GraspQuality:
    def __new__(
        cls,
        epsilon: float,
        volume: float | None,
        status: str,
        reason: str | None = None,
        wrenches: int = 0,
    ) -> GraspQuality: ...
    @property
    def epsilon(self) -> float: ...
    @property
    def volume(self) -> float | None: ...
    @property
    def force_closure(self) -> bool: ...
    @property
    def status(self) -> str: ...
    @property
    def reason(self) -> str | None: ...
    @property
    def wrenches(self) -> int: ...
    @property
    def stable(self) -> bool: ...
    def __eq__(self, other: object, /) -> bool: ...
    def __reduce__(self) -> tuple[type[GraspQuality], tuple[object, ...]]: ...

@final
class Validation:
    def __new__(
        cls,
        held: bool,
        slip: float,
        rotation: float,
        time_held: float,
        lost_in: str | None,
        duration: float,
        control_held: bool | None = None,
        control_slip: float | None = None,
        control_rotation: float | None = None,
    ) -> Validation: ...
    @property
    def held(self) -> bool: ...
    @property
    def slip(self) -> float: ...
    @property
    def rotation(self) -> float: ...
    @property
    def time_held(self) -> float: ...
    @property
    def lost_in(self) -> str | None: ...
    @property
    def duration(self) -> float: ...
    @property
    def control_held(self) -> bool | None: ...
    @property
    def control_slip(self) -> float | None: ...
    @property
    def control_rotation(self) -> float | None: ...
    def to_dict(self) -> dict[str, bool | float | str | None]: ...
    def __eq__(self, other: object, /) -> bool: ...
    def __reduce__(self) -> tuple[type[Validation], tuple[object, ...]]: ...

@final
class Grasp:
    def __new__(
        cls,
        start_pose: npt.ArrayLike,
        pose: npt.ArrayLike,
        dofs: npt.ArrayLike,
        joints: dict[str, float] | list[tuple[str, float]],
        contact_points: npt.ArrayLike,
        contact_normals: npt.ArrayLike,
        contact_links: list[str],
        status: str,
        quality: GraspQuality | None = None,
        node: int | None = None,
        level: int | None = None,
        validation: Validation | None = None,
        preshape: npt.ArrayLike | None = None,
        refined: bool = False,
    ) -> Grasp: ...
    @property
    def start_pose(self) -> npt.NDArray[np.float64]: ...
    @property
    def pose(self) -> npt.NDArray[np.float64]: ...
    @property
    def preshape(self) -> npt.NDArray[np.float64] | None: ...
    @property
    def refined(self) -> bool: ...
    @property
    def dofs(self) -> npt.NDArray[np.float64]: ...
    @property
    def joints(self) -> dict[str, float]: ...
    @property
    def contact_points(self) -> npt.NDArray[np.float64]: ...
    @property
    def contact_normals(self) -> npt.NDArray[np.float64]: ...
    @property
    def contact_links(self) -> list[str]: ...
    @property
    def status(self) -> str: ...
    @property
    def quality(self) -> GraspQuality | None: ...
    @property
    def epsilon(self) -> float: ...
    @property
    def volume(self) -> float: ...
    @property
    def node(self) -> int | None: ...
    @property
    def level(self) -> int | None: ...
    @property
    def validation(self) -> Validation | None: ...
    def replace(
        self,
        *,
        pose: npt.ArrayLike | None = None,
        dofs: npt.ArrayLike | None = None,
        joints: dict[str, float] | list[tuple[str, float]] | None = None,
        validation: Validation | None = None,
    ) -> Grasp: ...
    def to_mjcf(self, hand: object, mesh: object, path: object, mass: float = 0.2) -> object: ...
    def __reduce__(self) -> tuple[type[Grasp], tuple[object, ...]]: ...

@final
class SimulateOptions:
    def __new__(
        cls,
        *,
        contact_threshold: float | None = None,
        max_approach: float | None = None,
        friction: float | None = None,
        volume: bool | None = None,
        self_collision: bool | None = None,
    ) -> SimulateOptions: ...
    def replace(
        self,
        *,
        contact_threshold: float | None = None,
        max_approach: float | None = None,
        friction: float | None = None,
        volume: bool | None = None,
        self_collision: bool | None = None,
    ) -> SimulateOptions: ...
    @property
    def contact_threshold(self) -> float: ...
    @property
    def max_approach(self) -> float: ...
    @property
    def friction(self) -> float | None: ...
    @property
    def volume(self) -> bool: ...
    @property
    def self_collision(self) -> bool: ...
    def __eq__(self, other: object, /) -> bool: ...
    def __getnewargs_ex__(self) -> tuple[tuple[()], dict[str, object]]: ...

@final
class PlanOptions:
    def __new__(
        cls,
        *,
        n: int | None = None,
        strategy: str | None = None,
        level: int | None = None,
        two_sided_tree: bool | None = None,
        spacing: float | None = None,
        standoff: float | None = None,
        threshold: float | None = None,
        spread: float | None = None,
        screen: bool | None = None,
        screen_threshold: float | None = None,
        validate: bool | None = None,
        validate_best: int | None = None,
        seed: int | None = None,
        preshapes: bool | None = None,
        thumbs: int | None = None,
        refine: int | None = None,
        refine_rounds: int | None = None,
        refine_translation: float | None = None,
        refine_rotation: float | None = None,
        friction: float | None = None,
        self_collision: bool | None = None,
        mass: float | None = None,
        simulate: SimulateOptions | None = None,
        shake: ShakeOptions | None = None,
    ) -> PlanOptions: ...
    def replace(
        self,
        *,
        n: int | None = None,
        strategy: str | None = None,
        level: int | None = None,
        two_sided_tree: bool | None = None,
        spacing: float | None = None,
        standoff: float | None = None,
        threshold: float | None = None,
        spread: float | None = None,
        screen: bool | None = None,
        screen_threshold: float | None = None,
        validate: bool | None = None,
        validate_best: int | None = None,
        seed: int | None = None,
        preshapes: bool | None = None,
        thumbs: int | None = None,
        refine: int | None = None,
        refine_rounds: int | None = None,
        refine_translation: float | None = None,
        refine_rotation: float | None = None,
        friction: float | None = None,
        self_collision: bool | None = None,
        mass: float | None = None,
        simulate: SimulateOptions | None = None,
        shake: ShakeOptions | None = None,
    ) -> PlanOptions: ...
    @staticmethod
    def paper() -> PlanOptions: ...
    @property
    def two_sided_tree(self) -> bool: ...
    @property
    def preshapes(self) -> bool: ...
    @property
    def thumbs(self) -> int: ...
    @property
    def refine(self) -> int: ...
    @property
    def refine_rounds(self) -> int: ...
    @property
    def refine_translation(self) -> float: ...
    @property
    def refine_rotation(self) -> float: ...
    @property
    def n(self) -> int: ...
    @property
    def strategy(self) -> str: ...
    @property
    def level(self) -> int | None: ...
    @property
    def spacing(self) -> float: ...
    @property
    def standoff(self) -> float: ...
    @property
    def threshold(self) -> float: ...
    @property
    def spread(self) -> float | None: ...
    @property
    def screen(self) -> bool: ...
    @property
    def screen_threshold(self) -> float: ...
    @property
    def validate(self) -> bool: ...
    @property
    def validate_best(self) -> int | None: ...
    @property
    def seed(self) -> int: ...
    @property
    def friction(self) -> float | None: ...
    @property
    def self_collision(self) -> bool: ...
    @property
    def mass(self) -> float: ...
    @property
    def simulate(self) -> SimulateOptions: ...
    @property
    def shake(self) -> ShakeOptions: ...
    def __eq__(self, other: object, /) -> bool: ...
    def __getnewargs_ex__(self) -> tuple[tuple[()], dict[str, object]]: ...

@final
class PlanStats:
    @property
    def candidates(self) -> int: ...
    @property
    def simulated(self) -> int: ...
    @property
    def touched(self) -> int: ...
    @property
    def force_closed(self) -> int: ...
    @property
    def stable(self) -> int: ...
    @property
    def reason(self) -> str | None: ...
    def to_dict(self) -> dict[str, object]: ...

def plan(
    hand: HandModel,
    scene: Scene,
    options: PlanOptions | None = None,
    tree: DecompositionTree | None = None,
    points: npt.NDArray[np.float64] | None = None,
    normals: npt.NDArray[np.float64] | None = None,
    progress: Callable[[str, int, int], object] | None = None,
) -> tuple[list[Grasp], PlanStats]: ...
def distinct(
    poses: npt.NDArray[np.float64],
    approach: tuple[float, float, float],
    k: int,
    position: float | None = None,
    angle: float | None = None,
) -> list[int]: ...
def grasp_quality(
    points: npt.NDArray[np.float64],
    normals: npt.NDArray[np.float64],
    centre: npt.NDArray[np.float64],
    max_radius: float,
    friction: float = ...,  # DEFAULT_FRICTION
    cone_edges: int = ...,  # DEFAULT_CONE_EDGES
    gws: str = "L1",
    torsion: float = 0.0,
    gravity: npt.NDArray[np.float64] | None = None,
    task_wrench: npt.NDArray[np.float64] | None = None,
    volume: bool = True,
) -> GraspQuality: ...
def epsilon_at_least(
    points: npt.NDArray[np.float64],
    normals: npt.NDArray[np.float64],
    centre: npt.NDArray[np.float64],
    max_radius: float,
    threshold: float,
    friction: float = ...,  # DEFAULT_FRICTION
    cone_edges: int = ...,  # DEFAULT_CONE_EDGES
    gws: str = "L1",
    torsion: float = 0.0,
    gravity: npt.NDArray[np.float64] | None = None,
    task_wrench: npt.NDArray[np.float64] | None = None,
) -> bool: ...
def grasp_volumes(grasps: list[Grasp]) -> npt.NDArray[np.float64]: ...
def grasp_wrenches(
    points: npt.NDArray[np.float64],
    normals: npt.NDArray[np.float64],
    centre: npt.NDArray[np.float64],
    max_radius: float,
    friction: float = ...,  # DEFAULT_FRICTION
    cone_edges: int = ...,  # DEFAULT_CONE_EDGES
    gws: str = "L1",
    torsion: float = 0.0,
    gravity: npt.NDArray[np.float64] | None = None,
) -> npt.NDArray[np.float64]: ...
def wrench_space_quality(
    wrenches: npt.NDArray[np.float64],
    task_wrench: npt.NDArray[np.float64] | None = None,
    volume: bool = True,
) -> GraspQuality: ...

@final
class Scene:
    def __new__(
        cls,
        vertices: npt.NDArray[np.float64],
        faces: npt.NDArray[np.int64],
        closed: bool,
        planes: list[tuple[tuple[float, float, float], tuple[float, float, float]]] = ...,
        meshes: list[tuple[npt.NDArray[np.float64], npt.NDArray[np.int64], bool]] = ...,
        centre: tuple[float, float, float] | None = None,
        max_radius: float | None = None,
    ) -> Scene: ...
    def check_graspable(self) -> None: ...
    @property
    def centre(self) -> list[float]: ...
    @property
    def max_radius(self) -> float: ...

def screen_candidates(
    hand: HandModel,
    scene: Scene,
    superquadric: Superquadric,
    poses: npt.NDArray[np.float64],
    stable: float,
    dofs: npt.NDArray[np.float64] | None = None,
    options: SimulateOptions | None = None,
) -> npt.NDArray[np.bool_]: ...
def simulate_grasps(
    hand: HandModel,
    scene: Scene,
    poses: npt.NDArray[np.float64],
    dofs: npt.NDArray[np.float64] | None = None,
    options: SimulateOptions | None = None,
) -> list[Grasp]: ...
def superquadric_candidates(
    hand: HandModel,
    superquadrics: list[Superquadric],
    spacing: float = ...,
    standoff: float = ...,
) -> list[npt.NDArray[np.float64]]: ...

@final
class DynamicObject:
    def __new__(cls, scene: Scene) -> DynamicObject: ...
    @property
    def pieces(self) -> int: ...
    @property
    def volume(self) -> float: ...
    @property
    def centre_of_mass(self) -> list[float]: ...
    @property
    def hulls(self) -> list[npt.NDArray[np.float64]]: ...

def shake_axis(seed: int) -> list[float]: ...

@final
class ShakeOptions:
    def __new__(
        cls,
        *,
        friction: float | None = None,
        seed: int | None = None,
        gravity: tuple[float, float, float] | None = None,
        solver: dict[str, float | int | bool] | None = None,
        mass: float | None = None,
        timestep: float | None = None,
        squeeze_time: float | None = None,
        gravity_time: float | None = None,
        squeeze_overshoot: float | None = None,
        shake_amplitude: float | None = None,
        shake_frequency: float | None = None,
        shake_rotation: float | None = None,
        slip_tolerance: float | None = None,
        rotation_tolerance: float | None = None,
    ) -> ShakeOptions: ...
    def replace(
        self,
        *,
        friction: float | None = None,
        seed: int | None = None,
        gravity: tuple[float, float, float] | None = None,
        solver: dict[str, float | int | bool] | None = None,
        mass: float | None = None,
        timestep: float | None = None,
        squeeze_time: float | None = None,
        gravity_time: float | None = None,
        squeeze_overshoot: float | None = None,
        shake_amplitude: float | None = None,
        shake_frequency: float | None = None,
        shake_rotation: float | None = None,
        slip_tolerance: float | None = None,
        rotation_tolerance: float | None = None,
    ) -> ShakeOptions: ...
    def no_load(self) -> ShakeOptions: ...
    @property
    def friction(self) -> float | None: ...
    @property
    def seed(self) -> int: ...
    @property
    def gravity(self) -> list[float]: ...
    @property
    def mass(self) -> float: ...
    @property
    def timestep(self) -> float: ...
    @property
    def squeeze_time(self) -> float: ...
    @property
    def gravity_time(self) -> float: ...
    @property
    def squeeze_overshoot(self) -> float: ...
    @property
    def shake_amplitude(self) -> float: ...
    @property
    def shake_frequency(self) -> float: ...
    @property
    def shake_rotation(self) -> float: ...
    @property
    def slip_tolerance(self) -> float: ...
    @property
    def rotation_tolerance(self) -> float: ...
    @property
    def solver(self) -> dict[str, float | int | bool]: ...
    def __eq__(self, other: object, /) -> bool: ...
    def __getnewargs_ex__(self) -> tuple[tuple[()], dict[str, object]]: ...

def validate_grasps(
    hand: HandModel,
    object: DynamicObject,
    poses: npt.NDArray[np.float64],
    joints: npt.NDArray[np.float64],
    options: ShakeOptions | None = None,
    control: bool = False,
) -> list[Validation]: ...
