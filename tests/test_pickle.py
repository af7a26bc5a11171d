"""Results, options, hands and trees pickle: to a worker process and back, every float kept."""

from __future__ import annotations

import copy
import copyreg
import inspect
import multiprocessing
import pickle

import numpy as np
import pytest

import sqgrasp_rs as sg

#: Every field a grasp's constructor takes, in its order (what a pickle must carry).
GRASP_FIELDS = tuple(inspect.signature(sg.Grasp).parameters)


def assert_same_grasp(a: sg.Grasp, b: sg.Grasp) -> None:
    assert "refined" in GRASP_FIELDS and "start_pose" in GRASP_FIELDS
    for name in GRASP_FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, np.ndarray):
            assert x.dtype == y.dtype and np.array_equal(x, y), name
        else:
            assert x == y, name
    assert a.epsilon == b.epsilon and a.volume == b.volume


def assert_same_node(a, b) -> None:
    """Every field a tree node's constructor takes, the superquadric's floats included."""
    fields = ("id", "parent", "children", "fit_error", "depth", "level")
    assert [getattr(a, f) for f in fields] == [getattr(b, f) for f in fields]
    assert np.array_equal(a.point_indices, b.point_indices)
    assert a.superquadric.to_dict() == b.superquadric.to_dict()


@pytest.fixture(scope="module")
def mug():
    return sg.sample_object("mug")


@pytest.fixture(scope="module")
def validated_plan(barrett, mug):
    """A small plan with shake tests and their no-load controls on some grasps."""
    plan = sg.plan_grasps(mug, barrett, n=2, seed=0)
    grasps = plan.grasps[:4]
    checked = sg.validate_grasps(barrett, mug, grasps, control=True)
    grasps = [g.replace(validation=v) for g, v in zip(grasps, checked, strict=True)]
    return plan, grasps + plan.grasps[4:]


def test_a_grasp_pickles_and_copies_with_every_field(validated_plan):
    _, grasps = validated_plan
    assert grasps[0].validation.control_held is not None
    assert any(g.preshape is not None for g in grasps)
    for g in grasps:
        for again in (pickle.loads(pickle.dumps(g)), copy.deepcopy(g), copy.copy(g)):
            assert_same_grasp(g, again)
        assert pickle.loads(pickle.dumps(g.quality)) == g.quality
    v = grasps[0].validation
    assert pickle.loads(pickle.dumps(v)) == v


def test_a_pickled_grasp_goes_through_the_constructors_checks(validated_plan):
    """The pickle rebuilds through the constructor: a corrupted field is refused with the
    package's error, not loaded."""
    _, grasps = validated_plan
    blob = pickle.dumps(grasps[0]).replace(b"\x8c\x02ok", b"\x8c\x02no")
    with pytest.raises(sg.InputError, match="status"):
        pickle.loads(blob)


def test_a_deferred_volume_pickles_as_computed(barrett, mug):
    plan = sg.plan_grasps(mug, barrett, n=2, seed=0)
    fresh = sg.plan_grasps(mug, barrett, n=2, seed=0)
    g = next(g for g in plan.grasps if g.quality.force_closure)
    again = pickle.loads(pickle.dumps(g))  # before anything read the volume
    assert again.volume == fresh.grasps[plan.grasps.index(g)].volume > 0.0


def test_a_pickled_hand_simulates_bit_for_bit(barrett, mug, validated_plan):
    plan, _ = validated_plan
    hand = pickle.loads(pickle.dumps(barrett))
    assert hand.name == barrett.name and hand.dof_names == barrett.dof_names
    starts = [g.start_pose for g in plan.grasps[:20]]
    for start in starts:
        assert_same_grasp(
            sg.simulate_grasp(hand, mug, start), sg.simulate_grasp(barrett, mug, start)
        )


def test_a_tree_pickles_with_every_node(mug):
    tree = sg.decompose(mug, n=4, seed=1)
    again = pickle.loads(pickle.dumps(tree))
    assert type(again) is type(tree) and len(again) == len(tree)
    assert np.array_equal(again.points, tree.points)
    for a, b in zip(tree.nodes, again.nodes, strict=True):
        assert_same_node(a, b)


def test_a_fit_and_a_node_pickle_on_their_own(mug):
    """A fitted superquadric (its FitReport) and a tree node could not be pickled or copied:
    'cannot pickle sqgrasp_rs._core.FitReport', so a worker process could not return a fit."""
    points, _ = sg.sample_surface(mug, 600, seed=2)
    fit = sg.fit_superquadric(points, seed=0)
    for again in (pickle.loads(pickle.dumps(fit)), copy.deepcopy(fit), copy.copy(fit)):
        assert type(again) is type(fit) and again == fit
        assert again.fit_info == fit.fit_info and again.fit_info.cost == fit.fit_info.cost
        assert again.fit_info.start_costs == fit.fit_info.start_costs
    node = sg.decompose(mug, n=3, seed=1).root
    assert_same_node(pickle.loads(pickle.dumps(node)), node)
    with pytest.raises(sg.InputError, match="mean_radial_error"):
        type(fit.fit_info)(float("nan"), 0.0, 1, "x", [], 11)


def _options_far_from_defaults() -> list:
    """Each options class with most of its fields away from the defaults (and the presets)."""
    shake_fields = dict(
        seed=7,
        gravity=(0.0, -4.0, -5.0),
        solver={"pgs_iterations": 2, "contact_clustering": True, "contact_frequency": 45.5},
        mass=0.35,
        timestep=1.0 / 480.0,
        slip_tolerance=0.02,
    )
    shake = sg.validate.ShakeOptions(friction=0.6, **shake_fields)
    simulate = sg.SimulateOptions(
        contact_threshold=2e-4, max_approach=0.5, friction=0.7, volume=True, self_collision=False
    )
    return [
        sg.SimulateOptions(),
        simulate,
        sg.validate.ShakeOptions(),
        shake,
        sg.FitOptions(),
        sg.FitOptions(
            seed=3, max_points=500, max_iterations=40, two_sided=True, surface_weight=0.3
        ),
        sg.DecomposeOptions(),
        sg.DecomposeOptions(two_sided=True, surface_weight=0.5, internal_surface_weight=30.5),
        sg.DecomposeOptions(
            n=4, k=5, seed=9, max_regions=10, two_sided=False, split_threshold=0.02
        ),
        sg.PlanOptions(),
        sg.PlanOptions.paper(),
        sg.PlanOptions(
            n=3,
            strategy="level",
            level=2,
            spacing=0.02,
            spread=0.5,
            thumbs=6,
            refine=4,
            refine_rotation=0.1,
            seed=2**63 + 5,
            simulate=simulate,
            shake=sg.validate.ShakeOptions(**shake_fields),
            friction=0.8,
            mass=0.3,
        ),
    ]


@pytest.mark.parametrize("options", _options_far_from_defaults(), ids=repr)
def test_options_pickle_and_copy_with_every_field(options):
    cls = type(options)
    _, keywords = options.__getnewargs_ex__()
    parameters = inspect.signature(cls).parameters.values()
    # Every option by name; the catch-all **unknown only refuses misspelt ones.
    assert set(keywords) == {p.name for p in parameters if p.kind is not p.VAR_KEYWORD}
    for again in (pickle.loads(pickle.dumps(options)), copy.copy(options), copy.deepcopy(options)):
        assert type(again) is cls and again == options and repr(again) == repr(options)
        for name in keywords:
            assert getattr(again, name) == getattr(options, name), name


def test_pickled_options_go_through_the_constructors_checks():
    """A pickle of options is a call of the constructor with their keywords, so a bad value in
    one is refused with the package's error, not loaded."""
    options = sg.PlanOptions(n=3, spacing=0.02)
    rebuild, (cls, args, keywords), *_ = options.__reduce_ex__(pickle.HIGHEST_PROTOCOL)
    assert rebuild is copyreg.__newobj_ex__ and cls is sg.PlanOptions and args == ()
    assert keywords["spacing"] == 0.02
    with pytest.raises(sg.InputError, match="spacing"):
        rebuild(cls, args, {**keywords, "spacing": -1.0})


def test_the_shake_solver_settings_read_back_as_solver_takes_them():
    default = sg.validate.ShakeOptions()
    assert sg.validate.ShakeOptions(solver=default.solver) == default
    changed = default.replace(solver={"iterations": 6, "warmstart": 0.5})
    assert changed.solver == {**default.solver, "iterations": 6, "warmstart": 0.5}
    assert changed != default


def _plan_in_worker(hand: sg.Hand, mesh, options: sg.PlanOptions) -> sg.GraspPlan:
    return sg.plan_grasps(mesh, hand, options=options)


def test_a_worker_process_plans_what_this_one_plans(barrett, mug):
    """A spawned worker gets the hand, mesh and options by pickle and sends the plan back the
    same way: the same grasps, bit for bit, and the same tree."""
    options = sg.PlanOptions(n=2, seed=0)
    here = sg.plan_grasps(mug, barrett, options=options)
    with multiprocessing.get_context("spawn").Pool(1) as pool:
        there = pool.apply(_plan_in_worker, (barrett, mug, options))
    assert len(there.grasps) == len(here.grasps) > 0
    for a, b in zip(here.grasps, there.grasps, strict=True):
        assert_same_grasp(a, b)
    assert there.stats.candidates == here.stats.candidates
    assert there.tree.to_dict() == here.tree.to_dict()
