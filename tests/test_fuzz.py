"""Fuzzing the public API and the file loaders with hypothesis: whatever the input, a call
returns or raises one of the package's errors (an ``SqgraspError``); any other exception
(MemoryError included) or a crash is a failure.

Each property has a small fixed budget (derandomized, a few seconds) for the normal test
command; ``benches/fuzz_soak.py`` runs the same properties on many more random inputs."""

from __future__ import annotations

import functools
import io
import json
import os
import tempfile
import warnings
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import trimesh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import sqgrasp_rs as sg
from sqgrasp_rs.hand import BARRETT_SPEC, BARRETT_URDF
from sqgrasp_rs.plan_io import plan_arrays

#: Inputs tried per property, and calls into the package (the soak reports both).
INPUTS: Counter[str] = Counter()
CALLS: Counter[str] = Counter()
REFUSED: Counter[str] = Counter()  # calls that raised a package error
#: Inputs a property in the normal test run, derandomized so every run tries the same ones;
#: the soak (benches/fuzz_soak.py) sets SQGRASP_FUZZ_EXAMPLES and random seeds instead.
SOAK_EXAMPLES = os.environ.get("SQGRASP_FUZZ_EXAMPLES")
BUDGET = settings(
    max_examples=40 if SOAK_EXAMPLES is None else int(SOAK_EXAMPLES),
    deadline=None,
    derandomize=SOAK_EXAMPLES is None,
    database=None,
    suppress_health_check=list(HealthCheck),
)
WORK = Path(tempfile.mkdtemp(prefix="sqgrasp-fuzz-"))


def counted(test: Callable[..., None]) -> Callable[..., None]:
    """Count the inputs a property is run on (under @given)."""

    @functools.wraps(test)
    def run(*args: Any, **kwargs: Any) -> None:
        INPUTS[test.__name__] += 1
        test(*args, **kwargs)

    return run


def package_errors_only(name: str, call: Callable[[], Any]) -> Any:
    """Run ``call``: its result, or None for an SqgraspError; anything else propagates."""
    CALLS[name] += 1
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return call()
        except sg.SqgraspError as exc:
            assert str(exc), "an error without a message"
            REFUSED[name] += 1
            return None


# -- seeds: small valid files --------------------------------------------------------------


@functools.cache
def _plan() -> sg.GraspPlan:
    plan = sg.plan_grasps(sg.sample_object("bottle"), n=2)
    return sg.GraspPlan(plan.grasps[:3], plan.stats, plan.hand_name)


@functools.cache
def _plan_bytes(suffix: str) -> bytes:
    return _plan().save(WORK / f"seed{suffix}").read_bytes()


@functools.cache
def _tree_doc() -> str:
    tree = sg.decompose(sg.sample_object("bottle"), n=2, count=200)
    return json.dumps(tree.to_dict())


@functools.cache
def _mesh_bytes(ext: str) -> bytes:
    mesh = trimesh.creation.icosphere(subdivisions=1, radius=0.04)
    return mesh.export(file_type=ext) if ext != "obj" else mesh.export(file_type="obj").encode()


def _seed_bytes(kind: str) -> bytes:
    if kind in (".json", ".npz"):
        return _plan_bytes(kind)
    if kind == "tree":
        return _tree_doc().encode()
    if kind == "toml":
        return BARRETT_SPEC.read_bytes()
    data = _mesh_bytes(kind)
    return data if isinstance(data, bytes) else data.encode()


# -- mutations ---------------------------------------------------------------------------------

INTERESTING = [b"0", b"-1", b"1e308", b"nan", b"inf", b"\x00", b"\xff", b"[", b"]", b"{", b"}"]
INTERESTING += [b'"', b",", b"\n", b"999999999999", b"-2147483649", b"PK\x03\x04", b" 1 2 3"]


@st.composite
def mutated(draw: st.DrawFn, seed: bytes) -> bytes:
    """``seed`` with a few byte-level edits: flips, overwrites, deletions, insertions of
    interesting tokens, duplicated spans and truncation."""
    b = bytearray(seed)
    for _ in range(draw(st.integers(1, 6))):
        if not b:
            break
        i = draw(st.integers(0, len(b) - 1))
        op = draw(st.sampled_from(["flip", "byte", "delete", "insert", "dup", "truncate"]))
        if op == "flip":
            b[i] ^= 1 << draw(st.integers(0, 7))
        elif op == "byte":
            b[i] = draw(st.integers(0, 255))
        elif op == "delete":
            del b[i : i + draw(st.integers(1, 64))]
        elif op == "insert":
            b[i:i] = draw(st.sampled_from(INTERESTING))
        elif op == "dup":
            b[i:i] = b[i : i + draw(st.integers(1, 256))]
        else:
            del b[i:]
    return bytes(b)


JSON_VALUES = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(2**70), 2**70)
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=8),
    lambda inner: (
        st.lists(inner, max_size=5) | st.dictionaries(st.text(max_size=6), inner, max_size=5)
    ),
    max_leaves=12,
)


@st.composite
def mutated_document(draw: st.DrawFn, doc: Any) -> Any:
    """A JSON document with a few values (at any depth) replaced, dropped or added."""
    doc = json.loads(json.dumps(doc))
    for _ in range(draw(st.integers(1, 3))):
        node, path = doc, []
        while isinstance(node, (dict, list)) and node and draw(st.booleans()):
            key = draw(
                st.sampled_from(sorted(node) if isinstance(node, dict) else range(len(node)))
            )
            path.append((node, key))
            node = node[key]
        if not path:
            return draw(JSON_VALUES)
        parent, key = path[-1]
        op = draw(st.sampled_from(["replace", "drop", "add"]))
        if op == "replace" or (op == "drop" and isinstance(parent, list)):
            parent[key] = draw(JSON_VALUES)
        elif op == "drop":
            del parent[key]
        elif isinstance(parent, dict):
            parent[draw(st.text(max_size=6))] = draw(JSON_VALUES)
        else:
            parent.append(draw(JSON_VALUES))
    return doc


def _write(name: str, data: bytes) -> Path:
    path = WORK / name
    path.write_bytes(data)
    return path


# -- plans -------------------------------------------------------------------------------------


@BUDGET
@given(st.sampled_from([".json", ".npz"]), st.data())
@counted
def test_load_plan_of_mutated_bytes(suffix, data):
    path = _write(f"plan{suffix}", data.draw(mutated(_seed_bytes(suffix))))
    package_errors_only("load_plan bytes", lambda: sg.load_plan(path))


@BUDGET
@given(st.data())
@counted
def test_load_plan_of_a_mutated_document(data):
    doc = data.draw(mutated_document(_plan().to_dict()))
    path = _write("doc.json", json.dumps(doc).encode())
    package_errors_only("load_plan document", lambda: sg.load_plan(path))


MEMBER_ARRAYS = hnp.arrays(
    dtype=st.sampled_from([np.float64, np.int64, np.bool_, np.dtype("<U4"), np.uint8]),
    shape=hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=5),
)


@BUDGET
@given(st.data())
@counted
def test_load_plan_npz_with_replaced_members(data):
    p = _plan()
    members = plan_arrays(p.grasps, p.hand_name, p.stats)
    for _ in range(data.draw(st.integers(1, 3))):
        key = data.draw(st.sampled_from(sorted(members)))
        if data.draw(st.booleans()):
            members[key] = data.draw(MEMBER_ARRAYS)
        else:
            members.pop(key)
    buffer = io.BytesIO()
    np.savez(buffer, **members)
    path = _write("members.npz", buffer.getvalue())
    package_errors_only("load_plan members", lambda: sg.load_plan(path))


# -- trees, meshes, hands ---------------------------------------------------------------------


@BUDGET
@given(st.booleans(), st.data())
@counted
def test_tree_load_of_mutated_files(structural, data):
    if structural:
        raw = json.dumps(data.draw(mutated_document(json.loads(_tree_doc())))).encode()
    else:
        raw = data.draw(mutated(_seed_bytes("tree")))
    path = _write("tree.json", raw)
    package_errors_only("tree load", lambda: sg.DecompositionTree.load(path))


@BUDGET
@given(st.sampled_from(["obj", "ply", "stl", "off"]), st.data())
@counted
def test_load_mesh_of_mutated_bytes(ext, data):
    path = _write(f"mesh.{ext}", data.draw(mutated(_seed_bytes(ext))))
    package_errors_only("load_mesh", lambda: sg.load_mesh(path))


TOML_VALUES = ["-1", "1e308", "nan", "inf", '"x"', "[]", "[1, 2]", "{}", "true", '"palm"', "0"]


@st.composite
def mutated_toml(draw: st.DrawFn) -> bytes:
    lines = BARRETT_SPEC.read_text().splitlines()
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(lines) - 1))
        op = draw(st.sampled_from(["value", "delete", "dup"]))
        if op == "value" and "=" in lines[i]:
            key = lines[i].split("=", 1)[0]
            lines[i] = f"{key}= {draw(st.sampled_from(TOML_VALUES))}"
        elif op == "delete":
            del lines[i]
        else:
            lines.insert(i, lines[i])
    text = "\n".join(lines).encode()
    return draw(mutated(text)) if draw(st.booleans()) else text


@BUDGET
@given(mutated_toml())
@counted
def test_hand_from_a_mutated_spec(raw):
    path = _write("hand.toml", raw)
    package_errors_only("Hand.from_urdf", lambda: sg.Hand.from_urdf(BARRETT_URDF, spec=path))


# -- numbers ---------------------------------------------------------------------------------

#: Array elements: any float64, or an integer a float64 holds exactly (hypothesis refuses to
#: put one that rounds, such as 2**53 + 1, into a float array).
REALS = st.floats(allow_nan=True, allow_infinity=True, width=64) | st.integers(-(2**53), 2**53)
ODD = st.none() | st.text(max_size=3) | st.booleans() | st.lists(st.floats(), max_size=3)


def mostly(valid: st.SearchStrategy[Any], invalid: st.SearchStrategy[Any]) -> Any:
    """``valid`` seven times in eight, so that most calls get past their first check."""
    return st.integers(0, 7).flatmap(lambda k: invalid if k == 0 else valid)


def _cloud(rows: st.SearchStrategy[int], cols: st.SearchStrategy[int]) -> Any:
    """Point arrays: mostly finite coordinates within 0.2 m, otherwise any float64."""

    def arrays(shape: tuple[int, int]) -> Any:
        return mostly(
            hnp.arrays(np.float64, shape, elements=st.floats(-0.2, 0.2), fill=st.nothing()),
            hnp.arrays(np.float64, shape, elements=REALS),
        )

    return st.tuples(rows, cols).flatmap(arrays)


@st.composite
def contacts(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray]:
    """Contact points and normals: mostly K of each, the normals pointing at the centre."""
    k = draw(st.integers(0, 8))
    points = draw(_cloud(st.just(k), mostly(st.just(3), st.sampled_from([2, 4]))))
    if draw(st.integers(0, 3)) and points.shape[1:] == (3,):
        norms = np.linalg.norm(points, axis=1, keepdims=True)
        normals = -points / np.where(norms > 0, norms, 1.0)
    else:
        normals = draw(_cloud(st.integers(0, 8), mostly(st.just(3), st.just(2))))
    return points, normals


@st.composite
def rigid_poses(draw: st.DrawFn) -> np.ndarray:
    q = np.array(draw(st.lists(st.floats(-1, 1), min_size=4, max_size=4)))
    if np.linalg.norm(q) < 1e-3:
        q = np.array([1.0, 0, 0, 0])
    w, x, y, z = q / np.linalg.norm(q)
    pose = np.eye(4)
    pose[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    pose[:3, 3] = draw(st.lists(st.floats(-0.3, 0.3), min_size=3, max_size=3))
    return pose


ANY_POSE = mostly(
    rigid_poses(), hnp.arrays(np.float64, st.sampled_from([(4, 4), (3, 3), (16,)]), elements=REALS)
)


@BUDGET
@given(
    contacts(),
    mostly(st.floats(0.01, 1.0), REALS | ODD),
    mostly(st.floats(0.0, 2.0), REALS | ODD),
    mostly(st.integers(3, 64), st.integers(-(2**40), 2**40) | ODD),
    mostly(st.sampled_from(["L1", "Linf"]), st.sampled_from(["L2", ""]) | ODD),
    mostly(st.floats(0.0, 0.05), REALS),
)
@counted
def test_grasp_quality(contact, radius, friction, edges, gws, torsion):
    points, normals = contact

    def call():
        return sg.grasp_quality(
            points, normals, (0, 0, 0), radius, friction, edges, gws, torsion=torsion
        )

    package_errors_only("grasp_quality", call)


@BUDGET
@given(
    mostly(st.lists(st.floats(0.005, 0.2), min_size=3, max_size=3), st.lists(REALS) | ODD),
    mostly(st.lists(st.floats(0.01, 2.0), min_size=2, max_size=2), st.lists(REALS) | ODD),
    st.none() | ANY_POSE,
    _cloud(st.integers(0, 6), mostly(st.just(3), st.just(2))),
    mostly(st.floats(0.01, 1.0), REALS | ODD),
    mostly(st.integers(4, 80), st.integers(-(2**70), 2**70) | ODD),
)
@counted
def test_superquadric_methods(scale, shape, pose, points, spacing, segments):
    sq = package_errors_only("Superquadric", lambda: sg.Superquadric(scale, shape, pose))
    if sq is None:
        return
    for method in ("inside_outside", "radial_distance", "normals", "project"):
        package_errors_only(f"Superquadric.{method}", lambda m=method: getattr(sq, m)(points))
    # Spacing bounded below by the size keeps the sample count small (the core caps it).
    if isinstance(spacing, float) and spacing >= float(np.max(sq.scale)) / 20:
        package_errors_only("Superquadric.sample_surface", lambda: sq.sample_surface(spacing))
    if not isinstance(segments, int) or segments <= 256:
        package_errors_only("Superquadric.to_trimesh", lambda: sq.to_trimesh(segments))


OPTION_VALUES = st.integers(-(2**70), 2**70) | st.floats() | st.booleans() | st.none()
OPTION_FIELDS = {
    sg.PlanOptions: ["n", "level", "spacing", "standoff", "threshold", "spread", "seed"],
    sg.DecomposeOptions: [
        "n",
        "k",
        "seed",
        "split_threshold",
        "min_region_points",
        "two_sided",
        "surface_weight",
        "internal_surface_weight",
    ],
    sg.SimulateOptions: ["friction", "contact_threshold", "max_approach"],
    sg.validate.ShakeOptions: ["mass", "timestep", "gravity_time", "shake_amplitude"],
}


@BUDGET
@given(st.sampled_from(sorted(OPTION_FIELDS, key=lambda c: c.__name__)), st.data())
@counted
def test_option_constructors(cls, data):
    fields = data.draw(st.lists(st.sampled_from(OPTION_FIELDS[cls]), max_size=3, unique=True))
    values = {f: data.draw(OPTION_VALUES) for f in fields}
    package_errors_only(f"{cls.__name__}", lambda: cls(**values))


@BUDGET
@given(
    _cloud(mostly(st.integers(11, 60), st.integers(0, 10)), mostly(st.just(3), st.just(2))),
    st.integers(0, 2**64 - 1),
)
@counted
def test_fit_superquadric(points, seed):
    package_errors_only("fit_superquadric", lambda: sg.fit_superquadric(points, seed=seed))


@BUDGET
@given(ANY_POSE)
@counted
def test_simulate_grasp_poses(pose):
    hand, mesh = _hand_and_mesh()
    package_errors_only("simulate_grasp", lambda: sg.simulate_grasp(hand, mesh, pose))


@functools.cache
def _hand_and_mesh() -> tuple[sg.Hand, trimesh.Trimesh]:
    return sg.Hand.barrett(), sg.sample_object("bottle")


#: Calls whose generated inputs are mostly valid: each must have returned a value, or the
#: property only ever tested refusals.
MOSTLY_VALID = ("grasp_quality", "fit_superquadric", "simulate_grasp", "Superquadric")


def test_the_properties_reached_past_the_checks():
    """Runs after the properties above (file order): the mostly-valid inputs got answers, not
    only refusals."""
    ran = [name for name in MOSTLY_VALID if CALLS[name]]
    if not ran:
        pytest.skip("the properties did not run in this session")
    for name in ran:
        assert CALLS[name] > REFUSED[name], (name, CALLS[name], REFUSED[name])
