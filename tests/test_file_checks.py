"""Files read back with every field checked, and bounded: a malformed plan is a PlanError, a
malformed tree a FitError (one line each); an NPZ declaring huge members and a GLB instancing
one part thousands of times are refused before anything is expanded."""

from __future__ import annotations

import copy
import functools
import json
import pickle
import struct
import zipfile

import numpy as np
import pytest
import trimesh

import sqgrasp_rs as sg
from sqgrasp_rs.plan_io import plan_arrays


@functools.cache
def _plan() -> sg.GraspPlan:
    return sg.plan_grasps(sg.sample_object("bottle"), n=2)


@functools.cache
def _tree() -> sg.DecompositionTree:
    return sg.decompose(sg.sample_object("bottle"), n=3, count=800)


def _first(key, value):
    return lambda d: d["grasps"][0].__setitem__(key, value)


JSON_CASES = {
    "pose 3x3": _first("pose", np.eye(3).tolist()),
    "start_pose flat 16": _first("start_pose", np.eye(4).ravel().tolist()),
    "pose NaN": _first("pose", [[float("nan")] * 4] * 4),
    "pose text": _first("pose", "eye"),
    "dofs nested": _first("dofs", [[[0.1]]]),
    "contact points (K, 2)": _first("contact_points", [[0.0, 0.0]]),
    "contact links a number": _first("contact_links", 5),
    "joints a list": _first("joints", [1, 2]),
    "validation a list": _first("validation", [1]),
    "validation unknown field": _first("validation", {"x": 1}),
    "node negative": _first("node", -1),
    "node 2**80": _first("node", 2**80),
    "node text": _first("node", "a"),
    "epsilon a list": _first("epsilon", [1]),
    "status a number": _first("status", 5),
    "no status": lambda d: d["grasps"][0].pop("status"),
    "grasp a number": lambda d: d.__setitem__("grasps", [1]),
    "grasp a list": lambda d: d.__setitem__("grasps", [[1, 2]]),
    "grasps an object": lambda d: d.__setitem__("grasps", {"a": 1}),
    "stats a list": lambda d: d.__setitem__("stats", []),
    "stats missing": lambda d: d.pop("stats"),
    "stats candidates text": lambda d: d["stats"].__setitem__("candidates", "12"),
    "stats stable negative": lambda d: d["stats"].__setitem__("stable", -1),
    "stats held true": lambda d: d["stats"].__setitem__("held", True),
    "stats rejected a list": lambda d: d["stats"].__setitem__("rejected", [0, 0]),
    "stats no_contact a float": lambda d: d["stats"]["rejected"].__setitem__("no_contact", 1.5),
    "stats threshold text": lambda d: d["stats"].__setitem__("threshold", "0.1"),
    "stats strategy a number": lambda d: d["stats"].__setitem__("strategy", 3),
    "stats reason a list": lambda d: d["stats"].__setitem__("reason", ["x"]),
    "stats stage_seconds a list": lambda d: d["stats"].__setitem__("stage_seconds", [1.0]),
    "stats stage seconds negative": lambda d: d["stats"]["stage_seconds"].__setitem__("scene", -1),
    "stats threshold beyond a float": lambda d: d["stats"].__setitem__("threshold", 10**400),
    "stats seconds NaN": lambda d: d["stats"].__setitem__("seconds", float("nan")),
    "stats seconds infinite": lambda d: d["stats"].__setitem__("seconds", float("inf")),
    "stats stage seconds text": lambda d: d["stats"]["stage_seconds"].__setitem__("scene", "1"),
    "hand an object": lambda d: d.__setitem__("hand", {}),
    # fields that loaded without a word (2026-12-24 probe)
    "pose scaled by 2": _first("pose", np.diag([2.0, 2.0, 2.0, 1.0]).tolist()),
    "start_pose sheared": _first("start_pose", (np.eye(4) + np.eye(4, k=1) * 0.1).tolist()),
    "dofs NaN": lambda d: d["grasps"][0]["dofs"].__setitem__(0, float("nan")),
    "joint NaN": lambda d: d["grasps"][0]["joints"].update(
        {next(iter(d["grasps"][0]["joints"])): float("nan")}
    ),
    "contact point NaN": lambda d: d["grasps"][0]["contact_points"][0].__setitem__(0, float("nan")),
    "contact normal inf": lambda d: d["grasps"][0]["contact_normals"][0].__setitem__(
        0, float("inf")
    ),
    "volume NaN": _first("volume", float("nan")),
    "volume negative": _first("volume", -1.0),
    "force_closure text": _first("force_closure", "no"),
    "ε without force closure": _first("force_closure", False),
    "validation slip NaN": _first(
        "validation",
        {
            "held": True,
            "slip": float("nan"),
            "rotation": 0.0,
            "time_held": 1.0,
            "lost_in": None,
            "duration": 1.0,
        },
    ),
    "validation duration negative": _first(
        "validation",
        {
            "held": True,
            "slip": 0.0,
            "rotation": 0.0,
            "time_held": 1.0,
            "lost_in": None,
            "duration": -5.0,
        },
    ),
    "version 0": lambda d: d.__setitem__("version", 0),
    "version -5": lambda d: d.__setitem__("version", -5),
    "version 1.0": lambda d: d.__setitem__("version", 1.0),
    "version true": lambda d: d.__setitem__("version", True),
    "version 2**80": lambda d: d.__setitem__("version", 2**80),
    "format missing": lambda d: d.pop("format"),
}


@pytest.mark.parametrize("case", list(JSON_CASES), ids=list(JSON_CASES))
def test_malformed_plan_json_is_a_plan_error(case, tmp_path):
    doc = copy.deepcopy(_plan().to_dict())
    JSON_CASES[case](doc)
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(sg.PlanError) as err:
        sg.load_plan(path)
    assert str(err.value).startswith(str(path)) and "\n" not in str(err.value)


def _npz_members():
    p = _plan()
    return plan_arrays(p.grasps, p.hand_name, p.stats)


NPZ_CASES = {
    "poses (N, 3, 3)": lambda a: a.__setitem__("poses", np.zeros((len(a["epsilon"]), 3, 3))),
    "poses one short": lambda a: a.__setitem__("poses", a["poses"][:-1]),
    "dofs one short": lambda a: a.__setitem__("dofs", a["dofs"][:-1]),
    "held one short": lambda a: a.__setitem__("held", a["held"][:-1]),
    "epsilon text": lambda a: a.__setitem__("epsilon", a["status"]),
    "node float": lambda a: a.__setitem__("node", a["epsilon"]),
    "joints without a column": lambda a: a.__setitem__("joints", a["joints"][:, :-1]),
    "contact offsets reversed": lambda a: a.__setitem__(
        "contact_offsets", a["contact_offsets"][::-1].copy()
    ),
    "contact offsets beyond the contacts": lambda a: a.__setitem__(
        "contact_offsets", a["contact_offsets"] * 1000
    ),
    "contact normals one short": lambda a: a.__setitem__(
        "contact_normals", a["contact_normals"][:-1]
    ),
    "meta not JSON": lambda a: a.__setitem__("meta", np.array("{")),
    "meta a list": lambda a: a.__setitem__("meta", np.array("[1]")),
    "member missing": lambda a: a.pop("level"),
    "poses scaled by 2": lambda a: a["poses"][0].__setitem__(
        (slice(0, 3), slice(0, 3)), 2 * a["poses"][0][:3, :3]
    ),
    "dofs NaN": lambda a: a["dofs"].__setitem__((0, 0), np.nan),
    "ε without force closure": lambda a: a["force_closure"].__setitem__(0, False),
}


@pytest.mark.parametrize("case", list(NPZ_CASES), ids=list(NPZ_CASES))
def test_malformed_plan_npz_is_a_plan_error(case, tmp_path):
    members = dict(_npz_members())
    NPZ_CASES[case](members)
    path = tmp_path / "plan.npz"
    np.savez(path, **members)
    with pytest.raises(sg.PlanError) as err:
        sg.load_plan(path)
    assert str(err.value).startswith(str(path)) and "\n" not in str(err.value)


@pytest.mark.parametrize("content", [b"garbage", b"", b"\x93NUMPY not a zip", b"PK\x03\x04 cut"])
def test_a_file_that_is_no_npz_archive_says_so(content, tmp_path):
    """Bytes that are no zip get a PlanError naming what the file is not (numpy's own message
    would call them pickled data); a truncated zip is a PlanError too."""
    path = tmp_path / "plan.npz"
    path.write_bytes(content)
    with pytest.raises(sg.PlanError) as err:
        sg.load_plan(path)
    assert str(err.value).startswith(str(path)) and "pickle" not in str(err.value)
    if not content.startswith(b"PK"):
        assert "not an NPZ archive" in str(err.value)


def test_an_unreadable_npz_is_not_called_a_non_archive(tmp_path):
    """A path that cannot be read (here a folder) is a PlanError saying so, not 'not an NPZ
    archive'."""
    (tmp_path / "plan.npz").mkdir()
    with pytest.raises(sg.PlanError, match="cannot read") as err:
        sg.load_plan(tmp_path / "plan.npz")
    assert "not an NPZ archive" not in str(err.value)


def test_valid_files_still_load(tmp_path):
    plan = _plan()
    for name in ("plan.json", "plan.npz"):
        back = sg.load_plan(plan.save(tmp_path / name))
        assert len(back.grasps) == len(plan.grasps)
        assert np.array_equal(back.grasps[0].pose, plan.grasps[0].pose)
        assert back.stats == plan.stats


def test_plan_stats_keep_every_field_through_a_file(tmp_path):
    """Every field of PlanStats set (the optional counts too) survives JSON and NPZ; a plan
    file written before a field existed loads with that field's default."""
    stats = sg.PlanStats(
        strategy="greedy",
        threshold=0.05,
        candidates=40,
        simulated=30,
        touched=20,
        start_collision=4,
        no_contact=6,
        force_closed=15,
        stable=9,
        screened_out=10,
        refine_simulated=77,
        refined=2,
        levels_planned=3,
        validated=22,
        held=18,
        stable_held=8,
        stage_seconds={"scene": 0.01, "simulate": 0.5},
        seconds=0.75,
        reason=None,
    )
    plan = sg.GraspPlan(_plan().grasps[:2], stats, _plan().hand_name)
    for name in ("all.json", "all.npz"):
        assert sg.load_plan(plan.save(tmp_path / name)).stats == stats
    doc = plan.to_dict()
    assert doc["stats"]["rejected"] == {"start_collision": 4, "no_contact": 6}
    for key in ("screened_out", "refined", "seconds", "stage_seconds"):
        doc["stats"].pop(key)
    path = tmp_path / "older.json"
    path.write_text(json.dumps(doc))
    old = sg.load_plan(path).stats
    assert old.screened_out is None and old.refined is None and old.seconds is None
    assert old.stage_seconds == {} and old.held == 18 and old.strategy == "greedy"


def test_a_plan_takes_only_plan_stats():
    with pytest.raises(sg.InputError, match="PlanStats"):
        sg.GraspPlan([], {"candidates": 1})
    assert sg.GraspPlan([]).stats == sg.PlanStats()


def test_a_grasp_is_checked_where_it_is_made_so_every_saved_plan_loads(tmp_path):
    """Grasp, replace, GraspQuality and Validation refuse what load_plan refuses: a grasp
    made or replaced with a NaN pose or the wrong number of DOFs was saved to a file that
    then would not load."""
    g = _plan().grasps[0]
    nan_pose = np.full((4, 4), np.nan)
    bad = {
        "replace NaN pose": lambda: g.replace(pose=nan_pose),
        "replace scaled pose": lambda: g.replace(pose=np.diag([2.0, 2.0, 2.0, 1.0])),
        "replace 2 dofs": lambda: g.replace(dofs=np.zeros(2)),
        "replace NaN dofs": lambda: g.replace(dofs=np.full(len(g.dofs), np.nan)),
        "replace NaN joints": lambda: g.replace(joints={k: np.nan for k in g.joints}),
        "quality negative volume": lambda: sg.GraspQuality(0.5, -1.0, "force_closed"),
        "quality ε not force-closed": lambda: sg.GraspQuality(0.5, 1.0, "not_force_closed"),
        "validation NaN slip": lambda: sg.Validation(True, np.nan, 0.0, 1.0, None, 1.0),
        "validation negative time": lambda: sg.Validation(True, 0.0, 0.0, -1.0, None, 1.0),
    }
    for name, make in bad.items():
        with pytest.raises(sg.InputError):
            make()
            pytest.fail(name)
    path = sg.GraspPlan([g.replace(dofs=g.dofs + 0.0)]).save(tmp_path / "ok.json")
    assert sg.load_plan(path).grasps[0].epsilon == g.epsilon


def _fields(g: sg.Grasp) -> dict:
    """The constructor's arguments that rebuild ``g``."""
    return dict(
        start_pose=g.start_pose,
        pose=g.pose,
        dofs=g.dofs,
        joints=g.joints,
        contact_points=g.contact_points,
        contact_normals=g.contact_normals,
        contact_links=g.contact_links,
        status=g.status,
        quality=g.quality,
        preshape=g.preshape,
    )


def test_a_grasp_takes_lists_and_refuses_what_is_not_real():
    """Grasp(...) and replace take any array-like of real numbers (PyO3 raised a TypeError for a
    list); complex values (numpy dropped the imaginary part), text and wrong dimensions are
    InputErrors naming the field."""
    g = _plan().grasps[0]
    as_lists = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in _fields(g).items()}
    rebuilt = sg.Grasp(**as_lists)
    np.testing.assert_array_equal(rebuilt.pose, g.pose)
    np.testing.assert_array_equal(rebuilt.contact_points, g.contact_points)
    np.testing.assert_array_equal(rebuilt.preshape, g.preshape)
    moved = g.replace(pose=np.eye(4, dtype=int).tolist(), dofs=[0] * len(g.dofs))
    np.testing.assert_array_equal(moved.pose, np.eye(4))
    assert moved.dofs.tolist() == [0.0] * len(g.dofs)
    bad = {
        "pose": (g.pose + 0j, "pose must be numeric.*complex"),
        "dofs": (["a"] * len(g.dofs), "dofs must be numeric"),
        "contact_points": (g.contact_points.ravel(), r"contact_points must be a 2-D array"),
        "start_pose": (None, "start_pose must be numeric, got None"),
    }
    for field, (value, message) in bad.items():
        with pytest.raises(sg.InputError, match=message):
            sg.Grasp(**{**_fields(g), field: value})
    with pytest.raises(sg.InputError, match=r"pose must be numeric.*complex"):
        g.replace(pose=g.pose.astype(complex))


def test_grasps_compare_by_value_and_replace_names_its_errors(tmp_path):
    """A grasp had no equality (a pickled or reloaded one was never == the original), and
    replace(joints={k: "x"}), joints=[1, 2] or validation=5 were PyO3's unnamed TypeErrors."""
    plan = _plan()
    g = plan.grasps[0]
    assert pickle.loads(pickle.dumps(g)) == g and g.replace() == g
    assert hash(pickle.loads(pickle.dumps(g))) == hash(g)  # still usable in sets and as keys
    assert len({g, g.replace(), plan.grasps[1]}) == 2
    points, _ = sg.sample_surface(sg.sample_object("bottle"), 200)
    report = sg.fit_superquadric(points).fit_info
    assert hash(pickle.loads(pickle.dumps(report))) == hash(report)
    assert g != plan.grasps[1] and g.replace(dofs=g.dofs + 1e-3) != g
    # a plan file keeps every field but the quality's wrench count (a diagnostic)
    again = sg.load_plan(plan.save(tmp_path / "p.json")).grasps[0]
    assert again != g and again.quality.wrenches == 0 and again.epsilon == g.epsilon
    bad = {
        "joint of text": (dict(joints={k: "x" for k in g.joints}), "joints must map joint names"),
        "joints a list": (dict(joints=[1, 2]), "joints must map joint names"),
        "no joints": (dict(joints={}), "at least one joint"),
        "validation 5": (dict(validation=5), "validation must be a sg.Validation, got 5"),
    }
    for name, (given, message) in bad.items():
        with pytest.raises(sg.InputError, match=message):
            g.replace(**given)
            pytest.fail(name)


def _as_read_back(g: sg.Grasp) -> sg.Grasp:
    """``g`` as a plan file gives it back: its quality without the wrench count."""
    q = g.quality
    quality = None if q is None else sg.GraspQuality(q.epsilon, q.volume, q.status, q.reason)
    return sg.Grasp(
        **{**_fields(g), "quality": quality},
        node=g.node,
        level=g.level,
        validation=g.validation,
        refined=g.refined,
    )


@pytest.mark.parametrize("suffix", [".json", ".npz"])
def test_a_plan_file_keeps_every_kind_of_grasp(suffix, tmp_path):
    """NPZ plans dropped the no-load control's verdict, slip and rotation; both formats read a
    degenerate quality back as 'not_force_closed' without its reason, a grasp with no quality
    (a start in collision) with a made-up one, and a volume never computed as 0."""
    hand, bottle = sg.Hand.barrett(), sg.sample_object("bottle")
    planned = _plan().grasps[:2]
    controls = sg.validate_grasps(hand, bottle, planned, control=True, mass=0.2)
    below = np.eye(4)
    below[2, 3] = -0.1
    kinds = {
        "controlled": [g.replace(validation=v) for g, v in zip(planned, controls, strict=True)],
        "degenerate": [
            sg.simulate_grasp(hand, trimesh.creation.icosphere(3, 0.01), below, spread=0.0)
        ],
        "no quality": [sg.simulate_grasp(hand, trimesh.creation.icosphere(3, 0.04), np.eye(4))],
        "no volume": [
            sg.simulate_grasp(
                hand, bottle, planned[0].start_pose, options=sg.SimulateOptions(volume=False)
            )
        ],
    }
    assert kinds["controlled"][0].validation.control_held is not None
    assert kinds["degenerate"][0].quality.status == "degenerate"
    assert kinds["no quality"][0].quality is None
    assert kinds["no volume"][0].quality.volume is None
    grasps = [g for group in kinds.values() for g in group]
    again = sg.load_plan(sg.GraspPlan(grasps).save(tmp_path / f"p{suffix}")).grasps
    for name, group in kinds.items():
        for g in group:
            assert again[grasps.index(g)] == _as_read_back(g), name


def test_a_grasp_entry_error_names_the_field_not_a_python_repr(tmp_path):
    doc = copy.deepcopy(_plan().to_dict())
    del doc["grasps"][0]["epsilon"]
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(sg.PlanError, match=r"malformed grasp entry: no field 'epsilon'$"):
        sg.load_plan(path)


def test_a_plan_takes_grasps_of_one_hand_only():
    barrett = _plan().grasps[0]
    franka = sg.plan_grasps(sg.sample_object("bottle"), sg.Hand.shipped("franka_hand"), n=1)
    with pytest.raises(sg.InputError, match="2 hands"):  # NPZ: numpy's inhomogeneous shape
        sg.GraspPlan([barrett, franka.grasps[0]])
    with pytest.raises(sg.InputError, match=r"grasps\[1\] must be a Grasp, got int"):
        sg.GraspPlan([barrett, 5])
    with pytest.raises(sg.InputError, match="list of Grasp, got NoneType"):
        sg.GraspPlan(None)
    with pytest.raises(sg.InputError, match="hand_name must be a str"):
        sg.GraspPlan([barrett], hand_name=5)
    assert sg.GraspPlan((barrett,)).grasps == [barrett]


def test_a_version_1_plan_still_loads_and_a_partial_control_is_refused(tmp_path):
    """Version 2 added the quality's outcome and reason, null volumes and the no-load control;
    a file without them (version 1) reads as before. An NPZ with some of the control's members
    but not all lost them silently."""
    doc = copy.deepcopy(_plan().to_dict())
    assert doc["version"] == 2
    doc["version"] = 1
    for g in doc["grasps"]:
        del g["quality_status"], g["quality_reason"]
    old = tmp_path / "v1.json"
    old.write_text(json.dumps(doc))
    assert [g.epsilon for g in sg.load_plan(old).grasps] == [g.epsilon for g in _plan().grasps]
    members = plan_arrays(_plan().grasps, "Barrett BH8-280", _plan().stats)
    del members["control_slip"]
    path = tmp_path / "partial.npz"
    np.savez(path, **members)
    with pytest.raises(sg.PlanError, match="the no-load control needs all of"):
        sg.load_plan(path)


def test_a_file_of_two_hands_and_bad_load_arguments_by_cause(tmp_path):
    """A file whose grasps name two hands' joints was the caller's InputError, without the
    path; load_plan(None) and load_plan(5) raised pathlib's TypeError, and max_bytes of 1.5 or
    True was taken as 1."""
    doc = copy.deepcopy(_plan().to_dict())
    doc["grasps"][1]["joints"] = {"finger_joint1": 0.01, "finger_joint2": 0.01}
    path = tmp_path / "two hands.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(sg.PlanError, match=r"two hands.json: malformed grasp plan: .*2 hands"):
        sg.load_plan(path)
    for given in (None, 5, b"p.json"):
        with pytest.raises(sg.InputError, match="path must be a file path"):
            sg.load_plan(given)
    for given in ("x", None, float("nan"), 1.5, True, 0):
        with pytest.raises(sg.InputError, match="max_bytes must be a whole number of bytes"):
            sg.load_plan(path, max_bytes=given)


def test_result_constructors_name_a_wrong_field():
    """Grasp(...), GraspQuality(...) and Validation(...) raised PyO3's unnamed TypeError or
    OverflowError for a wrong type (node=-1, status=5, refined="yes"), and Grasp(joints={})
    was taken although replace(joints={}) is refused."""
    g = _plan().grasps[0]
    fields = {**_fields(g), "validation": None}
    for field, value, message in [
        ("node", -1, "node must be a whole number >= 0 or None, got -1"),
        ("level", True, "level must be a whole number >= 1 or None .*, got True"),
        ("level", 0, "level must be a whole number >= 1 or None .*, got 0"),
        ("contact_normals", np.zeros((len(g.contact_links), 3)), "got a zero one in row 0"),
        ("preshape", np.zeros(len(g.dofs) - 1), "preshape has 3 values and dofs 4"),
        ("contact_links", "abc", "contact_links must be a list of link names, got 'abc'"),
        ("status", 5, "status must be text, got 5"),
        ("quality", 5, "quality must be a sg.GraspQuality or None, got 5"),
        ("validation", {}, "validation must be a sg.Validation or None"),
        ("refined", "yes", "refined must be True or False, got 'yes'"),
        ("joints", {}, "joints must name at least one joint"),
    ]:
        with pytest.raises(sg.InputError, match=message):
            sg.Grasp(**{**fields, field: value})
    quality = dict(epsilon=0.1, volume=None, status="force_closed")
    for field, value, message in [
        ("epsilon", "x", "epsilon must be a real number, got 'x'"),
        ("volume", "x", "volume must be a real number or None"),
        ("status", 3, "status must be text, got 3"),
        ("wrenches", -1, "wrenches must be a whole number >= 0, got -1"),
        ("epsilon", np.array(True), "epsilon must be a real number, got array\\(True\\)"),
    ]:
        with pytest.raises(sg.InputError, match=message):
            sg.GraspQuality(**{**quality, field: value})
    shaken = dict(held=True, slip=0.0, rotation=0.0, time_held=1.0, lost_in=None, duration=1.0)
    for field, value, message in [
        ("held", 1, "held must be True or False, got 1"),
        ("lost_in", 5, "lost_in must be a phase's name or None, got 5"),
        ("slip", "x", "slip must be a real number"),
        ("control_held", "x", "control_held must be True or False"),
    ]:
        with pytest.raises(sg.InputError, match=message):
            sg.Validation(**{**shaken, field: value})
    assert sg.Validation(**shaken).held and sg.GraspQuality(**quality).epsilon == 0.1


@pytest.mark.parametrize("suffix", [".json", ".npz"])
def test_an_empty_plan_saves_and_loads(suffix, tmp_path):
    """A plan in which every candidate collided has no grasps; its NPZ arrays are (0, 0)
    (the NPZ save raised numpy's reshape error)."""
    path = sg.GraspPlan([], hand_name="Barrett BH8-280").save(tmp_path / f"empty{suffix}")
    back = sg.load_plan(path)
    assert back.grasps == [] and back.hand_name == "Barrett BH8-280"


TREE_CASES = {
    "nodes a number": lambda d: d.__setitem__("nodes", 5),
    "node a list": lambda d: d.__setitem__("nodes", [[1]]),
    "one child": lambda d: d["nodes"][-1].__setitem__("children", [0]),
    "child 2**70": lambda d: d["nodes"][-1].__setitem__("children", [0, 2**70]),
    "scale of 2": lambda d: d["nodes"][0]["superquadric"].__setitem__("scale", [1, 2]),
    "superquadric a list": lambda d: d["nodes"][0].__setitem__("superquadric", [1]),
    "point index beyond the cloud": lambda d: d["nodes"][0].__setitem__("point_indices", [10**9]),
    "points (N, 2)": lambda d: d.__setitem__("points", [[1, 2]]),
    "warnings a number": lambda d: d.__setitem__("warnings", 5),
    "id text": lambda d: d["nodes"][0].__setitem__("id", "x"),
    "version 99": lambda d: d.__setitem__("version", 99),
    # read before as given, or an "internal" message
    "a node merged twice": lambda d: d["nodes"][-1].__setitem__("children", [0, 0]),
    "a child after its parent": lambda d: d["nodes"][3].__setitem__("children", [0, 4]),
    "fit error NaN": lambda d: d["nodes"][0].__setitem__("fit_error", float("nan")),
    "fit error negative": lambda d: d["nodes"][0].__setitem__("fit_error", -1.0),
    "a point in two leaves": lambda d: d["nodes"][0]["point_indices"].append(
        d["nodes"][1]["point_indices"][0]
    ),
    "a fractional point index": lambda d: d["nodes"][0]["point_indices"].__setitem__(0, 1.5),
    "warnings a str": lambda d: d.__setitem__("warnings", "abc"),
    "n not the nodes'": lambda d: d.__setitem__("n", 7),
    "version 0": lambda d: d.__setitem__("version", 0),
    "version True": lambda d: d.__setitem__("version", True),
    "id 0.5": lambda d: d["nodes"][0].__setitem__("id", 0.5),  # int() read it as 0
    "level 1.5": lambda d: d["nodes"][0].__setitem__("level", 1.5),
    "children of three": lambda d: d["nodes"][-1].__setitem__("children", [0, 1, 2]),
    "points of text": lambda d: d.__setitem__("points", [["1", "2", "3"]] * 800),
}


@pytest.mark.parametrize("case", list(TREE_CASES), ids=list(TREE_CASES))
def test_malformed_tree_json_is_a_fit_error(case, tmp_path):
    doc = copy.deepcopy(_tree().to_dict())
    TREE_CASES[case](doc)
    path = tmp_path / "tree.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(sg.FitError) as err:
        sg.DecompositionTree.load(path)
    assert "\n" not in str(err.value) and "internal" not in str(err.value)


@pytest.mark.parametrize("suffix", [".json", ".npz"])
def test_deep_nesting_and_binary_garbage(suffix, tmp_path):
    deep = tmp_path / f"deep{suffix}"
    deep.write_text("[" * 100_000 + "]" * 100_000)
    garbage = tmp_path / f"garbage{suffix}"
    garbage.write_bytes(bytes(range(256)) * 64)
    for path in (deep, garbage):
        with pytest.raises(sg.PlanError):
            sg.load_plan(path)
        if suffix == ".json":
            with pytest.raises(sg.FitError):
                sg.DecompositionTree.load(path)


# -- sizes -----------------------------------------------------------------------------------


def _declare_size(path, member, size):
    """Rewrite the uncompressed size the zip's local header and central directory declare
    for ``member`` (a small file that says it holds a huge member)."""
    data = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as zf:
        offset = zf.getinfo(member).header_offset
    assert data[offset : offset + 4] == b"PK\x03\x04"
    struct.pack_into("<I", data, offset + 22, size)
    at = data.find(b"PK\x01\x02")
    while at >= 0:
        name_len = struct.unpack_from("<H", data, at + 28)[0]
        if data[at + 46 : at + 46 + name_len] == member.encode():
            struct.pack_into("<I", data, at + 24, size)
        at = data.find(b"PK\x01\x02", at + 4)
    path.write_bytes(bytes(data))


def test_npz_declaring_huge_members_is_refused_before_reading(tmp_path):
    path = tmp_path / "bomb.npz"
    np.savez(path, **_npz_members())
    _declare_size(path, "poses.npy", 0xF000_0000)  # 3.75 GiB in a file of kilobytes
    with pytest.raises(sg.PlanError, match="declare more than 1073741824 bytes"):
        sg.load_plan(path)  # refused from the zip directory: nothing was decompressed


def test_npy_header_declaring_a_huge_shape_is_refused(tmp_path):
    members = dict(_npz_members())
    path = tmp_path / "header.npz"
    np.savez(path, **members)
    # Same zip, its poses member replaced by a header claiming 10**9 poses over 128 bytes.
    head = np.lib.format.header_data_from_array_1_0(members["poses"])
    head["shape"] = (10**9, 4, 4)
    with zipfile.ZipFile(path) as zf:
        items = {i.filename: zf.read(i) for i in zf.infolist()}
    with zipfile.ZipFile(path, "w") as zf:
        for name, data in items.items():
            if name == "poses.npy":
                with zf.open(name, "w") as f:
                    np.lib.format.write_array_header_1_0(f, head)
                    f.write(bytes(128))
            else:
                zf.writestr(name, data)
    with pytest.raises(sg.PlanError, match="beyond its data"):
        sg.load_plan(path)


def test_max_bytes_is_overridable(tmp_path):
    path = _plan().save(tmp_path / "plan.npz")
    json_path = _plan().save(tmp_path / "plan.json")
    for p in (path, json_path):
        with pytest.raises(sg.PlanError, match="max_bytes"):
            sg.load_plan(p, max_bytes=1000)
        assert len(sg.load_plan(p, max_bytes=10**9).grasps) == len(_plan().grasps)


def _instanced_balls(path, count):
    """A GLB holding one ball (1280 faces) instanced ``count`` times."""
    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.005)
    scene = trimesh.Scene()
    scene.add_geometry(ball, geom_name="ball", node_name="ball0")
    rng = np.random.default_rng(0)
    for i in range(1, count):
        pose = np.eye(4)
        pose[:3, 3] = rng.uniform(-0.1, 0.1, 3)
        scene.graph.update(
            frame_to=f"ball{i}", frame_from=scene.graph.base_frame, matrix=pose, geometry="ball"
        )
    path.write_bytes(scene.export(file_type="glb"))
    return path, len(ball.faces) * count


def test_instanced_scene_beyond_max_faces_is_refused_before_expanding(tmp_path):
    path, faces = _instanced_balls(tmp_path / "balls.glb", 3200)
    assert faces > sg.mesh.MAX_FACES and path.stat().st_size < 1_000_000
    with pytest.raises(sg.MeshError, match=f"{faces} faces .* max_faces = {sg.mesh.MAX_FACES}"):
        sg.load_mesh(path)


def test_max_faces_is_overridable(tmp_path):
    path, faces = _instanced_balls(tmp_path / "balls.glb", 20)
    with pytest.raises(sg.MeshError, match="max_faces = 10000"):
        sg.load_mesh(path, max_faces=10_000)
    assert len(sg.load_mesh(path, max_faces=faces).faces) == faces
    assert len(sg.load_mesh(path, max_faces=None).faces) == faces
    stl = tmp_path / "ball.stl"
    trimesh.creation.icosphere(subdivisions=3, radius=0.05).export(stl)
    with pytest.raises(sg.MeshError, match="1280 faces"):
        sg.load_mesh(stl, max_faces=1000)
