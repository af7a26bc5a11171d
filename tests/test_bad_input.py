"""Every public function, given each kind of bad argument, raises the class named by its cause:
a bad argument is an InputError (also a ValueError), whatever layer it enters through."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest
import trimesh

import sqgrasp_rs as sg


@functools.cache
def _bottle():
    return sg.sample_object("bottle")


@functools.cache
def _barrett():
    return sg.Hand.barrett()


def _pose(z=0.2):
    p = np.eye(4)
    p[:3, :3] = np.diag([1.0, -1.0, -1.0])  # palm +z pointing down
    p[2, 3] = z
    return p


NAN_POSE = _pose()
NAN_POSE[0, 3] = np.nan
SHEARED = _pose()
SHEARED[0, 1] = 0.3
POINTS = np.random.default_rng(0).normal(size=(200, 3)) * 0.05
CONTACTS = np.array([[0.05, 0, 0], [-0.05, 0, 0], [0, 0.05, 0]])
INWARD = -CONTACTS / 0.05

CASES = {
    # n = 0 / k = 0
    "plan n=0": lambda: sg.plan_grasps(_bottle(), n=0),
    "PlanOptions n=0": lambda: sg.PlanOptions(n=0),
    "PlanOptions n=-1": lambda: sg.PlanOptions(n=-1),
    "decompose n=0": lambda: sg.decompose(POINTS, n=0),
    "decompose k=0": lambda: sg.decompose(POINTS, k=0),
    "DecomposeOptions k=0": lambda: sg.DecomposeOptions(k=0),
    "FitOptions max_points=5": lambda: sg.FitOptions(max_points=5),
    "fit seed=-1": lambda: sg.fit_superquadric(POINTS, seed=-1),
    "fit (N,2) points": lambda: sg.fit_superquadric(POINTS[:, :2]),
    "ShakeOptions mass=0": lambda: sg.validate.ShakeOptions(mass=0.0),
    # spacing <= 0
    "plan spacing=0": lambda: sg.plan_grasps(_bottle(), spacing=0.0),
    "plan spacing<0": lambda: sg.plan_grasps(_bottle(), spacing=-0.01),
    "plan spacing=nan": lambda: sg.plan_grasps(_bottle(), spacing=float("nan")),
    "uniform spacing=0": lambda: sg.plan_grasps(_bottle(), strategy="uniform", spacing=0.0),
    "Superquadric.sample_surface spacing=0": lambda: sg.Superquadric(
        (0.05, 0.05, 0.05), (1, 1)
    ).sample_surface(0.0),
    # NaN and non-rigid poses
    "simulate NaN pose": lambda: sg.simulate_grasp(_barrett(), _bottle(), NAN_POSE),
    "simulate sheared pose": lambda: sg.simulate_grasp(_barrett(), _bottle(), SHEARED),
    "link_poses NaN pose": lambda: _barrett().link_poses(NAN_POSE),
    "link_poses sheared pose": lambda: _barrett().link_poses(SHEARED),
    "Superquadric sheared pose": lambda: sg.Superquadric((0.05, 0.05, 0.05), (1, 1), SHEARED),
    # friction < 0
    "plan friction<0": lambda: sg.plan_grasps(_bottle(), friction=-0.1),
    "simulate friction<0": lambda: sg.simulate_grasp(_barrett(), _bottle(), _pose(), friction=-1),
    "SimulateOptions friction<0": lambda: sg.SimulateOptions(friction=-1.0),
    "grasp_quality friction<0": lambda: sg.grasp_quality(CONTACTS, INWARD, (0, 0, 0), 0.05, -1.0),
    # cone_edges < 3
    "grasp_quality cone_edges=2": lambda: sg.grasp_quality(
        CONTACTS, INWARD, (0, 0, 0), 0.05, cone_edges=2
    ),
    "grasp_wrenches cone_edges=0": lambda: sg.grasp_wrenches(
        CONTACTS, INWARD, (0, 0, 0), 0.05, cone_edges=0
    ),
    # unknown strategy
    "plan strategy": lambda: sg.plan_grasps(_bottle(), strategy="best"),
    "PlanOptions strategy": lambda: sg.PlanOptions(strategy="random"),
    "plan level out of range": lambda: sg.plan_grasps(_bottle(), strategy="level", level=9),
    # wrong array shapes
    "simulate 3x3 pose": lambda: sg.simulate_grasp(_barrett(), _bottle(), np.eye(3)),
    "grasp_quality (K,2) points": lambda: sg.grasp_quality(
        CONTACTS[:, :2], INWARD, (0, 0, 0), 0.05
    ),
    "grasp_quality normals count": lambda: sg.grasp_quality(CONTACTS, INWARD[:2], (0, 0, 0), 0.05),
    "wrench_space_quality (W,5)": lambda: sg.wrench_space_quality(np.zeros((10, 5))),
    "inside_outside (N,2)": lambda: sg.Superquadric((0.05,) * 3, (1, 1)).inside_outside(
        np.zeros((4, 2))
    ),
    "Superquadric scale of 2": lambda: sg.Superquadric((0.05, 0.05), (1, 1)),
    "sample_surface count=0": lambda: sg.sample_surface(_bottle(), count=0),
    # seeds and thresholds
    "plan seed=-1": lambda: sg.plan_grasps(_bottle(), seed=-1),
    "plan seed=2**70": lambda: sg.plan_grasps(_bottle(), seed=2**70),
    "plan threshold=-1": lambda: sg.plan_grasps(_bottle(), threshold=-1.0),
    "plan threshold=nan": lambda: sg.plan_grasps(_bottle(), threshold=float("nan")),
    "plan screen with uniform": lambda: sg.plan_grasps(_bottle(), strategy="uniform", screen=True),
    "plan screen_threshold=1.5": lambda: sg.PlanOptions(screen=True, screen_threshold=1.5),
    "plan screen_threshold=nan": lambda: sg.PlanOptions(screen_threshold=float("nan")),
    "plan hand=b'barrett'": lambda: sg.plan_grasps(_bottle(), hand=b"barrett"),
    "plan mesh=None": lambda: sg.plan_grasps(None),
    "plan spread on a hand without one": lambda: sg.plan_grasps(
        _bottle(), sg.Hand.shipped("franka_hand"), spread=1.0
    ),
    # hands that are not an sg.Hand
    "simulate hand=None": lambda: sg.simulate_grasp(None, _bottle(), _pose()),
    "simulate hand=b'barrett'": lambda: sg.simulate_grasp(b"barrett", _bottle(), _pose()),
    "validate_grasps hand=b'barrett'": lambda: sg.validate_grasps(b"barrett", _bottle(), []),
    "plan hand=3": lambda: sg.plan_grasps(_bottle(), hand=3),
    "render hand=b'barrett'": lambda: sg.GraspPlan([]).render("x.png", _bottle(), b"barrett"),
    # counts that do not fit the core's integers
    "to_trimesh(-1)": lambda: sg.Superquadric((0.05,) * 3, (1, 1)).to_trimesh(-1),
    "to_trimesh(2**70)": lambda: sg.Superquadric((0.05,) * 3, (1, 1)).to_trimesh(2**70),
    "to_trimesh(16.5)": lambda: sg.Superquadric((0.05,) * 3, (1, 1)).to_trimesh(16.5),
    "grasp_quality cone_edges=-1": lambda: sg.grasp_quality(
        CONTACTS, INWARD, (0, 0, 0), 0.05, cone_edges=-1
    ),
    "grasp_quality cone_edges=2**70": lambda: sg.grasp_quality(
        CONTACTS, INWARD, (0, 0, 0), 0.05, cone_edges=2**70
    ),
    "grasp_wrenches cone_edges=-1": lambda: sg.grasp_wrenches(
        CONTACTS, INWARD, (0, 0, 0), 0.05, cone_edges=-1
    ),
    "epsilon_at_least cone_edges=-1": lambda: sg.epsilon_at_least(
        CONTACTS, INWARD, (0, 0, 0), 0.05, 0.1, cone_edges=-1
    ),
    "load_mesh max_faces=-1": lambda: sg.load_mesh("any.obj", max_faces=-1),
    "distinct(-1)": lambda: sg.GraspPlan([]).distinct(-1),
    # seeds outside 0..2**64
    "fit seed=2**70": lambda: sg.fit_superquadric(POINTS, seed=2**70),
    "decompose seed=-1": lambda: sg.decompose(POINTS, seed=-1),
    "decompose seed=2**70": lambda: sg.decompose(POINTS, seed=2**70),
    "PlanOptions seed=-1": lambda: sg.PlanOptions(seed=-1),
    # the spread beyond the Barrett's joint limit
    "simulate spread=100": lambda: sg.simulate_grasp(_barrett(), _bottle(), _pose(), spread=100.0),
    "plan spread=100": lambda: sg.plan_grasps(_bottle(), spread=100.0),
    # arguments of the wrong kind: not a TypeError, ValueError or AttributeError from inside
    "shake_axis seed='x'": lambda: sg.validate.shake_axis("x"),
    "shake_axis seed=-1": lambda: sg.validate.shake_axis(-1),
    "shake_axis seed=1.5": lambda: sg.validate.shake_axis(1.5),
    "simulate spread='x'": lambda: sg.simulate_grasp(_barrett(), _bottle(), _pose(), spread="x"),
    "link_poses_from_joints None": lambda: _barrett().link_poses_from_joints(np.eye(4), None),
    "link_poses_from_joints text": lambda: _barrett().link_poses_from_joints(
        np.eye(4), {"f1_spread": "x"}
    ),
    "joints('x')": lambda: _barrett().joints("x"),
    "fit options={}": lambda: sg.fit_superquadric(POINTS, options={}),
    "decompose options={}": lambda: sg.decompose(POINTS, options={}),
    "simulate options={}": lambda: sg.simulate_grasp(_barrett(), _bottle(), _pose(), options={}),
    "plan options={}": lambda: sg.plan_grasps(_bottle(), options={}),
    "validate_grasps options={}": lambda: sg.validate_grasps(_barrett(), _bottle(), [], options={}),
    "simulate obstacles=5": lambda: sg.simulate_grasp(_barrett(), _bottle(), _pose(), obstacles=5),
    "grasp_volumes(5)": lambda: sg.grasp_volumes(5),
    "fit warm_start=5": lambda: sg.fit_superquadric(POINTS, warm_start=5),
    "validate_grasps grasps=5": lambda: sg.validate_grasps(_barrett(), _bottle(), 5),
    "sample_object([])": lambda: sg.sample_object([]),
    "Superquadric.from_dict({})": lambda: sg.Superquadric.from_dict({}),
    "load_mesh(None)": lambda: sg.load_mesh(None),
    "Hand.from_urdf(5)": lambda: sg.Hand.from_urdf(5),
    "grasp_quality volume='no'": lambda: sg.grasp_quality(
        CONTACTS, INWARD, (0, 0, 0), 0.05, volume="no"
    ),
    "wrench_space_quality volume='no'": lambda: sg.wrench_space_quality(np.eye(7, 6), volume="no"),
    # an option's name misspelt: the core's InputError, not Python's TypeError
    "PlanOptions(spacng=)": lambda: sg.PlanOptions(spacng=0.02),
    "PlanOptions.replace(bogus=)": lambda: sg.PlanOptions().replace(bogus=1),
    "SimulateOptions(volum=)": lambda: sg.SimulateOptions(volum=False),
    "DecomposeOptions(nn=)": lambda: sg.DecomposeOptions(nn=2),
    "FitOptions(sed=)": lambda: sg.FitOptions(sed=1),
    "FitOptions.replace(x=)": lambda: sg.FitOptions().replace(x=1),
    "ShakeOptions(mas=)": lambda: sg.validate.ShakeOptions(mas=0.2),
    "ShakeOptions.replace(x=)": lambda: sg.validate.ShakeOptions().replace(x=1),
}


#: An options keyword of the wrong type names itself (PyO3 raised an unnamed TypeError:
#: "'str' object is not an instance of 'bool'").
WRONG_TYPE = {
    "PlanOptions screen='x'": (lambda: sg.PlanOptions(screen="x"), "screen must be True or False"),
    "PlanOptions validate=1": (lambda: sg.PlanOptions(validate=1), "validate must be True or"),
    "PlanOptions.replace preshapes": (
        lambda: sg.PlanOptions().replace(preshapes="yes"),
        "preshapes must be True or False, got 'yes'",
    ),
    "PlanOptions strategy=5": (lambda: sg.PlanOptions(strategy=5), "strategy must be a str"),
    "PlanOptions simulate=5": (
        lambda: sg.PlanOptions(simulate=5),
        "simulate must be a SimulateOptions, got int",
    ),
    "PlanOptions shake={}": (lambda: sg.PlanOptions(shake={}), "shake must be a ShakeOptions"),
    "PlanOptions spacing='a'": (lambda: sg.PlanOptions(spacing="a"), "spacing must be a real"),
    "SimulateOptions volume='no'": (
        lambda: sg.SimulateOptions(volume="no"),
        "volume must be True or False",
    ),
    "DecomposeOptions two_sided=0": (
        lambda: sg.DecomposeOptions(two_sided=0),
        "two_sided must be True or False",
    ),
    "FitOptions two_sided='x'": (lambda: sg.FitOptions(two_sided="x"), "two_sided must be True"),
    "FitOptions surface_weight='a'": (
        lambda: sg.FitOptions(surface_weight="a"),
        "surface_weight must be a real number, got 'a'",
    ),
    # a λ for a fit that has no surface term did nothing (the default fit is one-sided)
    "FitOptions surface_weight=100, one-sided": (
        lambda: sg.FitOptions(surface_weight=100.0),
        r"surface_weight 100 weighs the two-sided fit's surface term, which .* give two_sided=True",
    ),
    "DecomposeOptions surface_weight=3, then one-sided": (
        lambda: sg.DecomposeOptions(two_sided=True, surface_weight=3.0).replace(two_sided=False),
        r"surface_weight 3 weighs the two-sided fit's",
    ),
    "DecomposeOptions internal_surface_weight=10, one-sided": (
        lambda: sg.DecomposeOptions(two_sided=False, internal_surface_weight=10.0),
        r"internal_surface_weight 10 weighs the two-sided fit's surface term, .* two_sided=True",
    ),
    "PlanOptions two_sided_tree with uniform": (
        lambda: sg.PlanOptions(strategy="uniform", two_sided_tree=True),
        r"two_sided_tree=True fits the plan's tree: \"uniform\" has none",
    ),
    "PlanOptions two_sided_tree=1": (
        lambda: sg.PlanOptions(two_sided_tree=1),
        "two_sided_tree must be True or False",
    ),
    "DecomposeOptions internal_surface_weight=-1": (
        lambda: sg.DecomposeOptions(two_sided=True, internal_surface_weight=-1.0),
        "internal_surface_weight must be non-negative and finite, got -1",
    ),
    "FitOptions max_points=-1": (
        lambda: sg.FitOptions(max_points=-1),
        "max_points must be a non-negative integer",
    ),
    "ShakeOptions mass='1'": (
        lambda: sg.validate.ShakeOptions(mass="1"),
        "mass must be a real number, got '1'",
    ),
    "ShakeOptions gravity of text": (
        lambda: sg.validate.ShakeOptions(gravity=(0, 0, "x")),
        "gravity must be 3 real numbers",
    ),
    "ShakeOptions solver=5": (lambda: sg.validate.ShakeOptions(solver=5), "solver must be a dict"),
    "ShakeOptions solver key 1": (
        lambda: sg.validate.ShakeOptions(solver={1: 2}),
        "solver setting names are text",
    ),
    # numpy's True is 1 to Python, as True is, and no number either
    "PlanOptions spacing=np.True_": (
        lambda: sg.PlanOptions(spacing=np.True_),
        "spacing must be a real number, got np.True_",
    ),
    "SimulateOptions friction=np.True_": (
        lambda: sg.SimulateOptions(friction=np.True_),
        "friction must be a real number, got np.True_",
    ),
    "PlanOptions spacing=np.array(True)": (
        lambda: sg.PlanOptions(spacing=np.array(True)),
        "spacing must be a real number",
    ),
    "ShakeOptions mass=np.True_": (
        lambda: sg.validate.ShakeOptions(mass=np.True_),
        "mass must be a real number, got np.True_",
    ),
}


@pytest.mark.parametrize("case", list(WRONG_TYPE), ids=list(WRONG_TYPE))
def test_an_options_keyword_of_the_wrong_type_names_itself(case):
    call, match = WRONG_TYPE[case]
    with pytest.raises(sg.InputError, match=match):
        call()


def test_options_keywords_take_numpy_scalars_and_arrays():
    assert sg.PlanOptions(screen=np.bool_(True)).screen is True
    assert sg.FitOptions(max_points=np.int64(500)).max_points == 500
    assert sg.PlanOptions(spacing=np.float64(0.02)).spacing == 0.02
    assert sg.validate.ShakeOptions(gravity=np.array([0.0, 0.0, -9.8])).gravity == [0, 0, -9.8]


def test_messages_say_what_is_wrong():
    """Messages that contradicted themselves or leaked Rust: "12 finite joint values needed,
    got 12", "got Some(0)"; a bool seed was taken as 1, a misspelt joint name ignored."""
    barrett = _barrett()
    q = np.zeros(len(barrett.joint_names))
    q[3] = np.nan
    with pytest.raises(sg.InputError, match="joint values must be finite, got NaN for joint"):
        barrett._model.link_poses_from_joints(np.eye(4), q)
    with pytest.raises(sg.InputError, match=r"needs level=m with m >= 1, got 0$"):
        sg.PlanOptions(strategy="level", level=0)
    for given in (dict(level=3), dict(strategy="tree", level=3)):  # the level was ignored
        with pytest.raises(sg.InputError, match='level=m is for strategy "level"'):
            sg.PlanOptions(**given)
    assert sg.PlanOptions(strategy="level", level=3).replace(strategy="tree").level is None
    for call in (lambda: sg.PlanOptions(seed=True), lambda: sg.FitOptions(seed=False)):
        with pytest.raises(sg.InputError, match="seed must be an integer"):
            call()
    with pytest.raises(sg.InputError, match="'f1_proximl' is not a joint of Barrett"):
        barrett.link_poses_from_joints(np.eye(4), {"f1_proximl": 0.5})


def test_arguments_and_paths_by_cause(tmp_path):
    """Each was a raw OSError (a name too long), TypeError (units a list), 'no such URDF
    file' for a folder, or taken: count=True as one sample, k='2' and k=2.7, control='no'."""
    long_name = "x" * 5000
    with pytest.raises(sg.MeshError, match="cannot be read: File name too long"):
        sg.load_mesh(long_name + ".obj")
    with pytest.raises(sg.HandError, match="cannot be read: File name too long"):
        sg.Hand.from_urdf(long_name + ".urdf")
    with pytest.raises(sg.HandError, match="not a regular file"):
        sg.Hand.from_urdf(tmp_path)
    path = tmp_path / "box.obj"
    trimesh.creation.box(extents=(0.05, 0.06, 0.075)).export(path)
    with pytest.raises(sg.InputError, match="units must be 'auto' or one of"):
        sg.load_mesh(path, units=["m"])
    flat = trimesh.Trimesh([[0, 0, 0], [0.05, 0, 0], [0, 0.05, 0]], [[0, 1, 2]])
    grasp = sg.plan_grasps(_bottle(), n=1, refine=0).grasps[0]
    with pytest.raises(sg.MeshError, match="needs a solid object"):  # was Qhull's error
        grasp.to_mjcf(_barrett(), flat, tmp_path / "g.xml")
    bottle = _bottle()
    plan = sg.plan_grasps(bottle, n=1, refine=0)
    bad = {
        "count=True": lambda: sg.sample_surface(bottle, count=True),
        "k='2'": lambda: plan.export_gltf(tmp_path / "x.glb", bottle, k="2"),
        "k=2.7": lambda: plan.export_gltf(tmp_path / "x.glb", bottle, k=2.7),
        "control='no'": lambda: sg.validate_grasp(_barrett(), bottle, plan.grasps[0], control="no"),
        "to_mjcf mass='x'": lambda: plan.grasps[0].to_mjcf(
            _barrett(), bottle, tmp_path / "g.xml", "x"
        ),
        "dataset meshes=None": lambda: sg.plan_dataset(None, out=tmp_path / "ds"),
        "dataset meshes=[5]": lambda: sg.plan_dataset([5], out=tmp_path / "ds"),
        "dataset hands=5": lambda: sg.plan_dataset([path], hands=5, out=tmp_path / "ds"),
        "dataset timeout='x'": lambda: sg.plan_dataset([path], out=tmp_path / "ds", timeout="x"),
        "dataset workers=1.5": lambda: sg.plan_dataset([path], out=tmp_path / "ds", workers=1.5),
        "dataset out=5": lambda: sg.plan_dataset([path], out=5),
    }
    for name, call in bad.items():
        with pytest.raises(sg.InputError):
            call()
            pytest.fail(name)


def test_a_mesh_in_the_wrong_units_is_refused_before_the_tree():
    """A mesh 1e5 times too large was a FitError from the decomposition (the planner's own
    size check came after it); it is the planner's MeshError, with the size readable."""
    for scale, across in ((1e5, r"\d\.\d\de4 m across"), (1e-4, r"\d\.\d\de-5 m across")):
        mesh = _bottle().copy()
        mesh.apply_scale(scale)
        for strategy in ("tree", "uniform"):
            with pytest.raises(sg.MeshError, match=across + ".*check its units"):
                sg.plan_grasps(mesh, n=2, strategy=strategy)


def test_pictures_and_trees_by_cause(tmp_path):
    """A picture named .svg got PNG bytes; levels=0 or 100 were clamped to 1 or n; a mesh given
    as a path or None was an AttributeError, k=0 a PlanError (export_gltf's is an InputError);
    DecompositionTree.load(5) and radial_distance(signed="no") were TypeErrors."""
    bottle = _bottle()
    plan = sg.plan_grasps(bottle, n=2, refine=0)
    tree = plan.tree
    bad = {
        "svg": (lambda: plan.render(tmp_path / "x.svg", bottle), "pictures are PNG"),
        "jpg": (lambda: tree.render(tmp_path / "x.jpg"), "must end in .png"),
        "levels=0": (lambda: tree.render(tmp_path / "x.png", levels=0), "levels must be 1 to n"),
        "levels=100": (lambda: tree.render(tmp_path / "x.png", levels=100), "1 to n = 2, got"),
        "mesh a path": (
            lambda: tree.render(tmp_path / "x.png", mesh="b.obj"),
            "mesh must be a trimesh.Trimesh, got str",
        ),
        "mesh None": (lambda: plan.render(tmp_path / "x.png", None), "got NoneType"),
        "k=0": (lambda: plan.render(tmp_path / "x.png", bottle, k=0), "k must be at least 1"),
        "load(5)": (lambda: sg.DecompositionTree.load(5), "path must be a file path"),
        "signed='no'": (
            lambda: tree.root.superquadric.radial_distance([[0, 0, 0]], signed="no"),
            "signed must be True or False",
        ),
    }
    for name, (call, message) in bad.items():
        with pytest.raises(sg.InputError, match=message):
            call()
            pytest.fail(name)
    assert not list(tmp_path.iterdir())


def test_tree_ids_and_arguments_by_cause(tmp_path):
    """tree[2.0], tree[None] and tree["a"] were TypeErrors, tree[10**20] an OverflowError;
    to_mjcf("barrett", ...) an AttributeError; simulate_grasp(scene="x") a TypeError;
    object_pieces(mesh, -1) vhacd's TypeError."""
    bottle = _bottle()
    plan = sg.plan_grasps(bottle, n=2, refine=0)
    tree = plan.tree
    for bad in (2.0, None, "a", True):
        with pytest.raises(sg.InputError, match="node ids are integers"):
            tree[bad]
    for beyond in (10**20, len(tree), -len(tree) - 1):
        with pytest.raises(IndexError, match="out of range"):  # as for any sequence
            tree[beyond]
    assert tree[-1].id == tree.root.id and [n.id for n in tree] == list(range(len(tree)))
    errors = [node.fit_error for node in tree.nodes]
    assert tree[np.argmin(errors)].fit_error == min(errors)  # numpy's integers are ids too
    assert tree[np.int32(1)].id == 1
    path = plan.grasps[0].to_mjcf("barrett", bottle, tmp_path / "g.xml")  # a shipped name
    assert path.read_text().startswith("<mujoco")
    with pytest.raises(sg.InputError, match=r"hand must be an sg\.Hand"):
        plan.grasps[0].to_mjcf(5, bottle, tmp_path / "h.xml")
    with pytest.raises(sg.InputError, match=r"scene must come from sg\.grasp\.make_scene"):
        sg.simulate_grasp(_barrett(), bottle, plan.grasps[0].start_pose, scene="x")
    for pieces in (-1, 0, "x"):
        with pytest.raises(sg.InputError, match="max_pieces"):
            sg.export.object_pieces(bottle, pieces)


def test_a_count_given_as_text_shows_it_quoted():
    """n='3' read "got 3", as if the 3 were refused."""
    for call in (
        lambda: sg.PlanOptions(n="3"),
        lambda: sg.DecomposeOptions(k="8"),
        lambda: sg.PlanOptions().replace(thumbs="3"),
    ):
        with pytest.raises(sg.InputError, match=r"must be a non-negative integer, got '\d'$"):
            call()
    with pytest.raises(sg.InputError, match=r"got True$"):
        sg.PlanOptions(n=True)


def test_a_misspelt_option_names_the_nearest_one():
    """The message of an unknown option suggests the option within two edits and lists them
    all; a name far from every option gets no suggestion."""
    with pytest.raises(sg.InputError, match=r'no option "spacng"; did you mean spacing\?'):
        sg.PlanOptions(spacng=0.02)
    with pytest.raises(sg.InputError, match="did you mean mass") as err:
        sg.validate.ShakeOptions(mas=0.2)
    assert "rotation_tolerance" in str(err.value)
    with pytest.raises(sg.InputError) as err:
        sg.SimulateOptions(colour="red")
    assert "did you mean" not in str(err.value) and "self_collision" in str(err.value)


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_bad_argument_is_an_input_error(case):
    with pytest.raises(sg.InputError) as err:
        CASES[case]()
    assert isinstance(err.value, ValueError)
    assert str(err.value) and "\n" not in str(err.value)


def test_hand_none_is_the_barrett():
    plan = sg.plan_grasps(_bottle(), hand=None, n=2)
    assert plan.hand_name == _barrett().name and plan.grasps


def test_distinct_zero_is_empty():
    plan = sg.plan_grasps(_bottle(), n=2)
    assert plan.distinct(0) == [] and len(plan.distinct(1)) == 1


def _triangle():
    return trimesh.Trimesh([[0, 0, 0], [0.05, 0, 0], [0, 0.05, 0]], [[0, 1, 2]], process=False)


def test_an_empty_mesh_is_called_empty_not_flat():
    """An empty mesh has no vertices, so it also passes the coplanarity test; the plan names
    what is wrong with it, for every strategy."""
    for strategy in ("tree", "uniform"):
        with pytest.raises(sg.MeshError, match="no faces"):
            sg.plan_grasps(trimesh.Trimesh(), strategy=strategy)


def _box_with(vertices=None, faces=None) -> trimesh.Trimesh:
    box = trimesh.creation.box(extents=(0.05, 0.06, 0.075))
    v = box.vertices if vertices is None else vertices(box.vertices.copy())
    f = box.faces if faces is None else faces(box.faces.copy())
    return trimesh.Trimesh(v, f, process=False)


def _nan_first(v):
    v[0] = np.nan
    return v


def _beyond(f):
    f[0, 0] = 99
    return f


def _four_turned(f):
    f[:4] = f[:4, ::-1]
    return f


def _two_boxes(turn_second: bool, inside: bool = False) -> trimesh.Trimesh:
    small = trimesh.creation.box(extents=(0.02, 0.02, 0.02))
    small.apply_translation((0.0, 0.0, 0.0) if inside else (0.1, 0.0, 0.0))
    faces = np.vstack([_box_with().faces, small.faces[:, ::-1] if turn_second else small.faces])
    vertices = np.vstack([_box_with().vertices, small.vertices])
    faces[12:] += 8
    return trimesh.Trimesh(vertices, faces, process=False)


def _open_box_four_turned() -> trimesh.Trimesh:
    box = _box_with(faces=_four_turned)
    return trimesh.Trimesh(box.vertices, box.faces[:-1], process=False)


BAD_MESHES = {
    "inside out": (lambda: _box_with(faces=lambda f: f[:, ::-1]), "inside out"),
    # watertight, 4 of 12 faces turned: contacts there pushed outward (a plan's ε was 0.69
    # where the box's is 0.66) and the uniform strategy approached from inside
    "wound inconsistently": (
        lambda: _box_with(faces=_four_turned),
        "wound inconsistently: the repair turns 4 of its 12 faces",
    ),
    "open, wound inconsistently": (_open_box_four_turned, "faces on either side of an edge"),
    # the total volume is positive, so only the body's own says it is inside out
    "a body inside out": (lambda: _two_boxes(True), "a body inside out: 12 of its 24 faces"),
    "NaN vertex": (lambda: _box_with(vertices=_nan_first), "NaN or infinite"),
    "face beyond the vertices": (lambda: _box_with(faces=_beyond), "faces refer to vertices"),
    # trimesh's areas and volumes overflowed ("zero surface area", numpy warnings, NaN centres)
    "1e201 across": (lambda: _box_with(vertices=lambda v: v * 1e202), r"1\.08e201 m across"),
    "1e-199 across": (lambda: _box_with(vertices=lambda v: v * 1e-198), r"1\.08e-199 m across"),
}
MESH_ENTRIES = {
    "plan_grasps": lambda m, hand: sg.plan_grasps(m, hand, n=1),
    "simulate_grasp": lambda m, hand: sg.simulate_grasp(hand, m, np.eye(4)),
    "sample_surface": lambda m, hand: sg.sample_surface(m, count=100),
    "decompose": lambda m, hand: sg.decompose(m, n=1),
}


@pytest.mark.parametrize("entry", list(MESH_ENTRIES))
@pytest.mark.parametrize("mesh", list(BAD_MESHES))
def test_a_malformed_or_inside_out_mesh_is_a_mesh_error_wherever_it_enters(mesh, entry, barrett):
    """A mesh made in code skips load_mesh's repairs; each entry point checks it the same way
    (one check, sg.mesh.check_mesh). An inside-out box planned 32 grasps, none force-closed,
    and sampled inward normals; a face beyond the vertices was trimesh's IndexError; a NaN
    vertex was 'points contain NaN', an InputError."""
    make, match = BAD_MESHES[mesh]
    with pytest.raises(sg.MeshError, match=match):
        MESH_ENTRIES[entry](make(), barrett)


def test_a_wound_mesh_passes_and_the_repair_the_message_names_mends_it(barrett, tmp_path):
    """A consistently wound mesh of two outward bodies, or an open one, is accepted; a mesh
    wound inconsistently, repaired as the message says (or through load_mesh), simulates as
    the box it is: the same contacts, ε and normals into the object."""
    sg.sample_surface(_two_boxes(False), count=50)
    sg.sample_surface(_two_boxes(True, inside=True), count=50)  # a shell round a cavity
    sg.sample_surface(trimesh.Trimesh(_box_with().vertices, _box_with().faces[:-1]), count=50)
    box, bad = _box_with(), _box_with(faces=_four_turned)
    pose = sg.plan_grasps(box, barrett, strategy="uniform", refine=0).grasps[0].start_pose
    truth = sg.simulate_grasp(barrett, box, pose)
    trimesh.repair.fix_normals(bad, multibody=True)
    path = tmp_path / "bad.obj"
    _box_with(faces=_four_turned).export(path)
    for mended in (bad, sg.load_mesh(path)):
        g = sg.simulate_grasp(barrett, mended, pose)
        assert g.epsilon == pytest.approx(truth.epsilon, rel=1e-9)
        assert np.allclose(g.contact_normals, truth.contact_normals)


def test_a_mesh_turned_after_a_check_is_checked_again():
    """The winding verdict is kept for a mesh only while its faces stay as they were."""
    box = _box_with()
    sg.sample_surface(box, count=50)
    box.faces[:4] = box.faces[:4, ::-1]
    with pytest.raises(sg.MeshError, match="wound inconsistently"):
        sg.sample_surface(box, count=50)
    box.faces[:4] = box.faces[:4, ::-1]
    sg.sample_surface(box, count=50)


def test_an_inside_out_box_turned_plans_and_a_nan_obstacle_is_refused(barrett):
    inside_out = _box_with(faces=lambda f: f[:, ::-1])
    assert inside_out.is_watertight and inside_out.volume < 0
    inside_out.invert()  # as the message says
    assert inside_out.volume > 0 and sg.plan_grasps(inside_out, barrett, n=1).grasps
    # an obstacle with a NaN vertex made every grasp a start collision
    obstacle = _box_with(vertices=lambda v: _nan_first(v + 5.0))
    with pytest.raises(sg.MeshError, match="obstacle 0: 1 vertices have NaN"):
        sg.simulate_grasp(barrett, _box_with(), np.eye(4), obstacles=[obstacle])


def test_single_triangle_mesh(tmp_path):
    path = tmp_path / "triangle.obj"
    _triangle().export(path)
    mesh = sg.load_mesh(path)
    with pytest.raises(sg.MeshError, match="flat"):
        sg.plan_grasps(mesh, n=2)
    centre, radius = sg.object_frame(mesh)  # the vertex mean, no hull needed
    assert np.allclose(centre, [0.05 / 3, 0.05 / 3, 0]) and radius > 0
    plan = sg.plan_grasps(mesh, strategy="uniform")  # the documented way to plan on a sheet
    assert plan.stats.candidates > 0


def test_flatness_is_the_cores_one_test_on_any_plane():
    """A mesh is flat exactly when the core's coplanarity test says so: a box squeezed to a
    thickness below DEGENERATE_RATIO of its width (by the singular values of its centred
    vertices, computed here) is flat in any orientation, and one just above it is not; a
    plan on the flat one is a MeshError."""
    from scipy.spatial.transform import Rotation

    from sqgrasp_rs.quality import is_flat

    ratio = sg._core.DEGENERATE_RATIO
    for seed, factor in enumerate((0.3, 3.0) * 3):
        box = trimesh.creation.box((0.1, 0.08, 0.1 * ratio * factor))
        box.apply_transform(
            trimesh.transformations.compose_matrix(
                angles=Rotation.random(random_state=seed).as_euler("xyz"),
                translate=[0.2, -0.1, 0.05],
            )
        )
        s = np.linalg.svd(box.vertices - box.vertices.mean(axis=0), compute_uv=False)
        assert (s[2] <= ratio * s[0]) == (factor < 1) == is_flat(box), (seed, factor, s)
        if factor < 1:
            with pytest.raises(sg.MeshError, match="flat"):
                sg.plan_grasps(box, n=2)
    assert is_flat(_triangle()) and not is_flat(trimesh.creation.icosphere(1))


def test_fewer_leaves_than_asked_is_a_visible_warning(monkeypatch):
    real = sg.plan.decompose
    # A tree of 2 leaves standing for a cloud that allows fewer leaves than asked (n = 3):
    # the real case (n = 10000 on 5000 samples) takes half a minute.
    monkeypatch.setattr(
        sg.plan,
        "decompose",
        lambda mesh, n, seed, two_sided: real(mesh, n=2, seed=seed, two_sided=two_sided),
    )
    with pytest.warns(sg.DecompositionWarning, match="2 leaves, fewer than n = 3"):
        plan = sg.plan_grasps(_bottle(), n=3)
    assert plan.tree is not None and plan.tree.n == 2


@pytest.mark.parametrize(
    ("call", "error"),
    [
        (lambda: sg.load_mesh(Path("/nonexistent/mesh.obj")), sg.MeshError),
        (
            lambda: sg.simulate_grasp(_barrett(), __import__("trimesh").Trimesh(), _pose()),
            sg.MeshError,
        ),
        (lambda: sg.fit_superquadric(np.zeros((50, 3))), sg.FitError),
        (lambda: sg.Hand.from_urdf("/nonexistent.urdf", spec="/nonexistent.toml"), sg.HandError),
    ],
    ids=["missing mesh file", "empty mesh", "identical points", "missing hand files"],
)
def test_bad_files_and_unfittable_data_by_cause(call, error):
    with pytest.raises(error):
        call()
