"""Decomposition trees from Python: API, persistence, pictures, real meshes, bad input."""

from __future__ import annotations

import time
import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import sqgrasp_rs as sg
from conftest import drawn_hues


@pytest.fixture(scope="module")
def flask_tree():
    mesh = sg.sample_object("flask")
    return mesh, sg.decompose(mesh, n=6, seed=0)


def test_tree_structure_and_cuts(flask_tree):
    _, tree = flask_tree
    assert len(tree) == 11 and tree.n == 6 and len(tree.leaves) == 6
    assert tree.root.parent is None and tree.root.level == 1 and tree.root.depth == 0
    assert all(leaf.is_leaf for leaf in tree.leaves)
    for node in tree:
        if node.children:
            a, b = (tree[c] for c in node.children)
            joined = np.sort(np.concatenate([a.point_indices, b.point_indices]))
            assert np.array_equal(joined, node.point_indices)
            assert a.parent == node.id and b.parent == node.id
    for m in range(1, 7):
        cut = tree.cut(m)
        assert len(cut) == m
        covered = np.sort(np.concatenate([node.point_indices for node in cut]))
        assert np.array_equal(covered, np.arange(len(tree.points)))
    assert tree.cut_error(6) < tree.cut_error(1)
    with pytest.raises(sg.InputError):
        tree.cut(7)


def test_fit_error_is_the_mean_radial_distance(flask_tree):
    _, tree = flask_tree
    for node in tree:
        d = node.superquadric.radial_distance(tree.points[node.point_indices])
        assert node.fit_error == pytest.approx(d.mean(), rel=1e-9)


def test_json_round_trip(flask_tree, tmp_path):
    _, tree = flask_tree
    path = tree.save(tmp_path / "tree.json")
    back = sg.DecompositionTree.load(path)
    assert len(back) == len(tree) and np.array_equal(back.points, tree.points)
    for a, b in zip(tree, back, strict=True):
        assert a.superquadric == b.superquadric
        assert np.array_equal(a.point_indices, b.point_indices)
        assert (a.parent, a.children, a.level, a.depth, a.fit_error) == (
            b.parent,
            b.children,
            b.level,
            b.depth,
            b.fit_error,
        )
    (tmp_path / "bad.json").write_text('{"format": "something else"}')
    with pytest.raises(sg.FitError):
        sg.DecompositionTree.load(tmp_path / "bad.json")
    with pytest.raises(sg.FitError):
        sg.DecompositionTree.load(tmp_path / "missing.json")
    with pytest.raises(sg.InputError, match="saved as JSON only"):  # it wrote JSON as .npz
        tree.save(tmp_path / "tree.NPZ")
    assert not (tmp_path / "tree.NPZ").exists()


def test_a_tree_of_core_superquadrics_saves_and_reads_as_the_packages(flask_tree, tmp_path):
    """Nodes built with the core's superquadric class (not the package's) become the
    package's in the tree, with the same parameters: the tree saves, loads and lists them."""
    _, tree = flask_tree
    nodes = [
        sg.TreeNode(
            n.id,
            sg._core.Superquadric(n.superquadric.scale, n.superquadric.shape, n.superquadric.pose),
            n.parent,
            n.children,
            n.point_indices,
            n.fit_error,
            n.depth,
            n.level,
        )
        for n in tree
    ]
    assert not any(isinstance(n.superquadric, sg.Superquadric) for n in nodes)
    core_built = sg.DecompositionTree(nodes, tree.points)
    assert all(type(n.superquadric) is sg.Superquadric for n in core_built)
    assert [n.superquadric for n in core_built] == [n.superquadric for n in tree]
    assert all(type(sq) is sg.Superquadric for sq in core_built.superquadrics())
    back = sg.DecompositionTree.load(core_built.save(tmp_path / "core.json"))
    for a, b in zip(tree, back, strict=True):
        assert a.superquadric == b.superquadric


def test_render_is_headless(flask_tree, tmp_path):
    mesh, tree = flask_tree
    out = tree.render(tmp_path / "tree.png", mesh=mesh)
    assert drawn_hues(out) >= 4  # the superquadrics, each in its own colour


def test_same_seed_same_tree():
    mesh = sg.sample_object("bottle")
    a = sg.decompose(mesh, seed=3)
    b = sg.decompose(mesh, seed=3)
    assert all(x.superquadric == y.superquadric for x, y in zip(a, b, strict=True))


QUARTER_TURN = np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])
#: A turn about no world axis: the box along the world axes changes size under it.
OBLIQUE_TURN = Rotation.from_rotvec([0.3, -0.5, 0.9]).as_matrix()


@pytest.mark.parametrize(
    ("name", "rot"),
    [("hourglass", QUARTER_TURN), ("mug", QUARTER_TURN), ("mug", OBLIQUE_TURN)],
    ids=["hourglass-quarter", "mug-quarter", "mug-oblique"],
)
def test_rigid_motion_moves_the_tree(name, rot):
    """The tree of a moved cloud is the moved tree: the same regions and each superquadric
    carried by the motion, frame included (the paper's one-sided fits). Before 2026-12-24 the
    mug's tree changed under both turns (6 and 7 of 11 regions): the split halves were ordered
    by the eigen solver's sign of the principal axis, the relative error was taken over the box
    along the world axes, and the fits stepped the centre along the world axes."""
    tree, moved, motion = _tree_and_moved_tree(name, rot, two_sided=False)
    assert moved.cut_error(6) == pytest.approx(tree.cut_error(6), rel=1e-9)
    for a, b in zip(tree, moved, strict=True):
        assert np.allclose(b.superquadric.pose, motion @ a.superquadric.pose, atol=1e-9)
        assert np.allclose(b.superquadric.scale, a.superquadric.scale, rtol=1e-9)


@pytest.mark.parametrize(
    ("name", "rot"),
    [("hourglass", QUARTER_TURN), ("mug", QUARTER_TURN), ("mug", OBLIQUE_TURN)],
    ids=["hourglass-quarter", "mug-quarter", "mug-oblique"],
)
def test_rigid_motion_moves_the_two_sided_tree(name, rot):
    """The default two-sided tree moves with the cloud too: the same regions, the leaves
    carried by the motion. Its free-space grid lies along the cloud's principal axes; along the
    world axes (before 2026-12-25) the hourglass kept 3 of its 11 regions under the quarter
    turn. The internal nodes' heavy refits (λ = 100) are the one part that rounding moves: a
    relative change of 1e-14 in the points moves the mug's root by 0.3 % (shape and size), so
    they are held to 5 % of their fit error, size and shape."""
    tree, moved, motion = _tree_and_moved_tree(name, rot, two_sided=True)
    assert moved.cut_error(6) == pytest.approx(tree.cut_error(6), rel=1e-9)
    for a, b in zip(tree, moved, strict=True):
        sa, sb = a.superquadric, b.superquadric
        if a.is_leaf:
            assert np.allclose(sb.pose, motion @ sa.pose, atol=1e-9)
            assert np.allclose(sb.scale, sa.scale, rtol=1e-9)
        else:
            assert b.fit_error == pytest.approx(a.fit_error, rel=0.05)
            assert np.allclose(sb.scale, sa.scale, rtol=0.05)
            assert np.allclose(sb.shape, sa.shape, atol=0.05)


def _tree_and_moved_tree(name, rot, two_sided):
    """The trees of a sample's cloud and of the cloud turned by ``rot`` and shifted, with the
    same regions and children, and the motion."""
    mesh = sg.sample_object(name)
    points, _ = sg.sample_surface(mesh, count=3000, seed=0)
    tree = sg.decompose(points, two_sided=two_sided)
    moved = sg.decompose(points @ rot.T + [0.3, -0.2, 0.1], two_sided=two_sided)
    motion = np.eye(4)
    motion[:3, :3], motion[:3, 3] = rot, [0.3, -0.2, 0.1]
    assert len(moved) == len(tree)
    for a, b in zip(tree, moved, strict=True):
        assert np.array_equal(a.point_indices, b.point_indices)
        assert a.children == b.children
    return tree, moved, motion


@pytest.mark.parametrize("repeats", [3, 10])
def test_a_repeated_point_counts_once(repeats):
    """A cloud with every point repeated (shuffled) gives the tree of its distinct points, each
    node covering every copy; it failed with "only 7 distinct points" (at 10 copies a cut made
    a half of 70 points at 7 places) and the k-nearest-neighbour graph split into parts."""
    points, _ = sg.sample_surface(sg.sample_object("bottle"), count=1000, seed=0)
    order = np.random.default_rng(1).permutation(repeats * len(points))
    cloud = np.repeat(points, repeats, axis=0)[order]  # cloud[j] is points[order[j] // repeats]
    source = order // repeats
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", sg.DecompositionWarning)
        tree = sg.decompose(cloud)
        alone = sg.decompose(cloud[first := np.sort(np.unique(source, return_index=True)[1])])
    told = f"{(repeats - 1) * len(points)} of the {repeats * len(points)} points repeat others"
    assert any(told in str(w.message) for w in caught)
    # alone, the truth: the tree of the distinct points, in the order of their first copies
    assert len(tree) == len(alone)
    for a, b in zip(alone, tree, strict=True):
        assert a.superquadric == b.superquadric and a.fit_error == b.fit_error
        covered = np.flatnonzero(np.isin(source, source[first][a.point_indices]))
        assert np.array_equal(b.point_indices, covered)


def test_bad_input():
    with pytest.raises(sg.FitError):
        sg.decompose(np.zeros((5, 3)))
    with pytest.raises(sg.InputError):
        sg.decompose(sg.sample_object("flask"), n=0)
    with pytest.raises(sg.FitError):
        sg.decompose(np.c_[np.random.default_rng(0).random((300, 2)), np.zeros(300)])
    sphere = sg.Superquadric([0.05] * 3, [1, 1]).sample_surface(0.02)[0]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", sg.DecompositionWarning)
        small = sg.decompose(sphere)
    assert any("fewer than the 6 leaves" in str(w.message) for w in caught)
    assert small.n < 6 and len(small) == 2 * small.n - 1


def test_arguments_decompose_would_ignore_or_misread_are_refused():
    """max_regions below n was raised to n in silence, count with points was ignored, and a
    path or None was a FitError (points a superquadric cannot fit) rather than a wrong
    argument."""
    points, _ = sg.sample_surface(sg.sample_object("bottle"), count=500, seed=0)
    with pytest.raises(sg.InputError, match=r"max_regions must be at least n = 6 .* got 5"):
        sg.decompose(points, max_regions=5)
    with pytest.raises(sg.InputError, match="max_regions must be at least n = 8"):
        sg.DecomposeOptions(n=6, max_regions=7).replace(n=8)
    assert sg.decompose(points, n=3, max_regions=3).split_regions == 3
    with pytest.raises(sg.InputError, match="count is the samples of a mesh"):
        sg.decompose(points, count=100)
    with pytest.raises(sg.InputError, match=r"load it with sg\.load_mesh"):
        sg.decompose("bottle.obj")
    with pytest.raises(sg.InputError, match="mesh_or_points"):
        sg.decompose(None)


def test_shared_meshes_finer_cuts_fit_better(shared_meshes, capsys):
    rows = []
    for path in shared_meshes:
        mesh = sg.load_mesh(path)
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", sg.DecompositionWarning)
            tree = sg.decompose(mesh, n=6, seed=0)
        seconds = time.perf_counter() - t0
        e1, e6 = tree.cut_error(1), tree.cut_error(6)
        rows.append(
            f"{path.name}: cut(1) {1e3 * e1:.2f} mm, cut(6) {1e3 * e6:.2f} mm, {seconds:.2f} s"
        )
        assert len(tree) == 11
        assert e6 < e1, rows[-1]
    with capsys.disabled():
        print("\n" + "\n".join(rows))


def test_same_tree_with_one_or_two_threads(tmp_path):
    """RAYON_NUM_THREADS fixes the pool size at start-up, so each count runs in its own process."""
    import json
    import os
    import subprocess
    import sys

    script = (
        "import sys, sqgrasp_rs as sg\n"
        "tree = sg.decompose(sg.sample_object('hourglass'), n=6, seed=2)\n"
        "fit = sg.fit_superquadric(tree.points, seed=2)\n"
        "two = sg.fit_superquadric(tree.points[:2000], seed=2, two_sided=True)\n"
        "tree.save(sys.argv[1])\n"
        "sg.decompose(tree.points, n=6, seed=2, two_sided=True).save(sys.argv[1] + '.two')\n"
        "open(sys.argv[1] + '.fit', 'w').write(repr((fit.to_dict(), two.to_dict())))\n"
    )
    outputs = []
    for threads in ("1", "2"):
        out = tmp_path / f"tree{threads}.json"
        env = dict(os.environ, RAYON_NUM_THREADS=threads)
        subprocess.run([sys.executable, "-c", script, str(out)], check=True, env=env)
        outputs.append(
            (
                json.loads(out.read_text()),
                (tmp_path / f"tree{threads}.json.fit").read_text(),
                json.loads((tmp_path / f"tree{threads}.json.two").read_text()),
            )
        )
    assert outputs[0] == outputs[1]


def _outside_share(mesh, nodes) -> float:
    """Share of the nodes' surface samples (4 mm apart) more than 5 mm outside ``mesh``."""
    import trimesh

    query = trimesh.proximity.ProximityQuery(mesh)
    out = total = 0
    for node in nodes:
        samples, _ = node.superquadric.sample_surface(0.004)
        out += int(np.count_nonzero(query.signed_distance(samples) < -0.005))  # + inside
        total += len(samples)
    return out / total


def test_two_sided_fits_stay_on_the_flask():
    """The paper's one-sided fits let nodes reach into empty space (the diamond below the
    flask); the two-sided fit at least halves the share of node surface outside. Both split
    into 24 regions (the default cap until 2026-12-20): 0.30 → 0.04 (0.15 with the internal
    nodes at the leaves' weight). With the default 12 the one-sided tree reaches out less
    (0.20), and the two-sided fit's leaves alone would gain less (0.17; 0.06 with the
    internal nodes' refit)."""
    mesh = sg.sample_object("flask")
    points, _ = sg.sample_surface(mesh, count=5000, seed=0)
    paper = sg.decompose(points, n=6, seed=0, two_sided=False, max_regions=24)
    two = sg.decompose(points, n=6, seed=0, two_sided=True, max_regions=24)
    a, b = _outside_share(mesh, paper), _outside_share(mesh, two)
    assert a > 0.01, f"the paper's fit is expected to overshoot here ({a:.3f})"
    assert b <= 0.5 * a, f"outside share: paper {a:.3f}, two-sided {b:.3f}"


def test_two_sided_internal_nodes_are_refitted_heavier_and_the_leaves_kept():
    """A two-sided tree's internal nodes are refitted at ``internal_surface_weight`` (100)
    once merged: on the flask their surface outside the mesh falls from 0.26 to 0.07 of it
    (trimesh's signed distance), while the leaves and the tree's shape are those of the tree
    whose internal nodes keep their merge fits (the weight equal to the leaves')."""
    mesh = sg.sample_object("flask")
    points, _ = sg.sample_surface(mesh, count=5000, seed=0)
    heavier = sg.decompose(points, n=6, seed=0, two_sided=True)
    merged = sg.decompose(points, n=6, seed=0, two_sided=True, internal_surface_weight=1.0)
    assert sg.DecomposeOptions(two_sided=True).internal_surface_weight > 1.0
    leaves = [node.superquadric.to_dict() for node in heavier if node.is_leaf]
    assert leaves == [node.superquadric.to_dict() for node in merged if node.is_leaf]
    assert [(a.children, list(a.point_indices)) for a in heavier] == [
        (b.children, list(b.point_indices)) for b in merged
    ]
    a = _outside_share(mesh, [node for node in merged if not node.is_leaf])
    b = _outside_share(mesh, [node for node in heavier if not node.is_leaf])
    assert a > 0.05, f"the merges are expected to reach past the flask here ({a:.3f})"
    assert b <= 0.5 * a, f"internal nodes' outside share: {a:.3f} → {b:.3f}"


def test_decompose_options_replace_overlays_a_copy_and_checks_it():
    base = sg.DecomposeOptions(n=4, seed=2, two_sided=False)
    changed = base.replace(k=5)
    assert changed == sg.DecomposeOptions(n=4, seed=2, two_sided=False, k=5) != base
    assert base.k == sg.DecomposeOptions().k  # the original is unchanged
    assert "two_sided=False" in repr(changed) and "internal_surface_weight=" in repr(changed)
    with pytest.raises(sg.InputError, match="k"):
        base.replace(k=0)


def _node_fields(node) -> dict:
    names = ("id", "superquadric", "parent", "children", "point_indices", "fit_error")
    return {k: getattr(node, k) for k in (*names, "depth", "level")}


def test_trees_and_nodes_made_by_hand_are_checked_by_field():
    """The constructors pickling uses (and a reader of its own files would): wrong values were
    PyO3's OverflowError, TypeError ("'ndarray' object is not an instance of 'ndarray'") or
    ValueError, a text for the nodes an AttributeError; a root missing a point, extra points,
    split_regions 0, a NaN fit error, level 0 or children (0, 0) were taken."""
    tree = sg.decompose(sg.sample_object("bottle"), n=3, count=600, seed=0)
    leaf, root = tree.nodes[0], tree.root
    TreeNode = type(leaf)
    assert TreeNode(**_node_fields(leaf)) == leaf and hash(TreeNode(**_node_fields(leaf))) == hash(
        leaf
    )
    assert leaf != root and leaf != "leaf" and leaf.__eq__("leaf") is NotImplemented
    assert TreeNode(**{**_node_fields(root), "children": list(root.children)}) == root
    bad_nodes = {
        "id": (-1, "id must be a whole number"),
        "point_indices": (np.arange(10) * 1.5, "point_indices must be whole numbers"),
        "children": ((1, 2, 3), "children must be two node ids or None"),
        "fit_error": (float("nan"), "fit error NaN must be finite"),
        "level": (0, "level 0"),
        "superquadric": ("sphere", "superquadric must be a sg.Superquadric"),
        "depth": (True, "depth must be a whole number"),
    }
    for name, (value, message) in bad_nodes.items():
        error = sg.FitError if name in ("fit_error", "level") else sg.InputError
        with pytest.raises(error, match=message):
            TreeNode(**{**_node_fields(leaf), name: value})
    with pytest.raises(sg.FitError, match=r"children \(0, 0\) must be two distinct"):
        TreeNode(**{**_node_fields(root), "children": (0, 0)})
    Tree = type(tree)
    pts = tree.points
    for args, error, message in (
        (("abc", pts), sg.InputError, "nodes must be a list of sg.TreeNode"),
        ((tree.nodes, pts, [1]), sg.InputError, "warnings must be a list of messages"),
        ((tree.nodes, pts, [], -1), sg.InputError, "split_regions must be a whole number"),
        ((tree.nodes, pts, [], 0), sg.FitError, "split_regions 0 is fewer than the tree's 3"),
        ((tree.nodes, pts[:-1]), sg.FitError, "but the cloud has"),
        ((tree.nodes, np.vstack([pts, pts[:1]])), sg.FitError, "the root covers 600 of"),
    ):
        with pytest.raises(error, match=message):
            Tree(*args)
    assert Tree(tree.nodes, pts, [], 3).split_regions == 3
    report = sg.fit_superquadric(pts, seed=0).fit_info
    FitReport, fields = type(report), report.__reduce__()[1]
    assert FitReport(*fields) == report
    for at, value, message in (
        (2, -1, "iterations must be a whole number"),
        (3, 5, "start must be a start's name"),
        (4, [1, 2], "start_costs must be a list of"),
        (4, [(fields[3], float("nan"))], "has cost NaN; a cost is >= 0"),
        (3, "warm_7", '"warm_7" is not among the starts tried'),
        (3, "best", 'start "best" is not a start\'s name'),
        (4, [("axis", 0.1)], 'start "axis" is not a start\'s name'),
    ):
        with pytest.raises(sg.InputError, match=message):
            FitReport(*fields[:at], value, *fields[at + 1 :])
