"""The planner end to end on shipped sample objects (and the shared meshes when present)."""

from __future__ import annotations

import functools
import json
import re
import warnings
from pathlib import Path

import numpy as np
import pytest
import trimesh

import sqgrasp_rs as sg
from conftest import HAND_PICTURE_COLOUR, colour_share


@pytest.fixture(scope="module")
def bottle_plan(barrett):
    return sg.plan_grasps(sg.sample_object("bottle"), barrett, n=4, seed=0)


def test_plan_finds_stable_grasps_with_their_tree_origin(bottle_plan):
    plan = bottle_plan
    assert plan.grasps and plan.grasps[0].epsilon >= 0.1
    eps = [g.epsilon for g in plan.grasps]
    assert eps == sorted(eps, reverse=True)
    st = plan.stats
    assert st.simulated == st.candidates > 0
    # Refinement adds one grasp per improved seed, outside the counts of the candidates' pass.
    assert 1 <= st.refined <= 10 and st.refine_simulated > 0
    assert st.touched + st.refined == len(plan.grasps)
    assert st.touched + st.start_collision + st.no_contact == st.simulated
    # The candidates' pass counts its own stable grasps; refined ones come on top.
    assert st.stable == sum(g.epsilon >= st.threshold for g in plan.grasps if not g.refined)
    assert all(g.node is not None and 1 <= g.level <= 4 for g in plan.grasps)
    assert {"decompose", "candidates", "simulate"} <= set(st.stage_seconds)


def test_returned_grasps_resimulate_to_the_same_epsilon(barrett, bottle_plan):
    mesh = sg.sample_object("bottle")
    assert len(bottle_plan.grasps) > 100
    closes = np.array([d.closes for d in barrett.dofs])
    for g in bottle_plan.grasps:
        # A refined grasp may close from another spread: each carries its preshape, whose
        # spread is the one it holds.
        assert g.preshape is not None and len(g.preshape) == len(g.dofs)
        np.testing.assert_array_equal(g.preshape[~closes], g.dofs[~closes])
        again = sg.simulate_grasp(barrett, mesh, g.start_pose, dofs=g.preshape)
        assert again.epsilon == pytest.approx(g.epsilon, rel=1e-9, abs=1e-12)
        np.testing.assert_allclose(again.pose, g.pose)


def test_no_returned_grasp_has_a_link_inside_the_object(barrett, bottle_plan):
    from test_grasp import posed_link_meshes

    mesh = sg.sample_object("bottle")
    probe = trimesh.proximity.ProximityQuery(mesh)
    rng = np.random.default_rng(0)
    picked = rng.choice(len(bottle_plan.grasps), size=12, replace=False)
    for g in [*bottle_plan.distinct(8), *(bottle_plan.grasps[i] for i in picked)]:
        for link, meshes in posed_link_meshes(barrett, g).items():
            for m in meshes:
                pts = np.vstack([m.vertices, trimesh.sample.sample_surface(m, 300, seed=1)[0]])
                depth = probe.signed_distance(pts)  # positive inside
                assert depth.max() < sg.grasp.CONTACT_THRESHOLD, f"{link}: {depth.max():.2e} m"


def test_distinct_grasps_differ(bottle_plan):
    best = bottle_plan.distinct(3)
    assert len(best) == 3
    for i, a in enumerate(best):
        for b in best[:i]:
            far = np.linalg.norm(a.pose[:3, 3] - b.pose[:3, 3]) > sg.plan.DISTINCT_POSITION
            turned = (
                np.arccos(np.clip(a.pose[:3, 2] @ b.pose[:3, 2], -1, 1)) > sg.plan.DISTINCT_ANGLE
            )
            assert far or turned
    # More than the plan holds is every distinct grasp (10**21 was "k must be a non-negative
    # integer", after `sqgrasp plan --top` had planned).
    every = bottle_plan.distinct(len(bottle_plan.grasps))
    assert bottle_plan.distinct(10**21) == every and every[:3] == best


@pytest.mark.parametrize("suffix", [".json", ".npz"])
def test_save_and_load(bottle_plan, tmp_path, suffix):
    path = bottle_plan.save(tmp_path / f"plan{suffix}")
    back = sg.load_plan(path)
    assert len(back.grasps) == len(bottle_plan.grasps)
    assert back.stats == bottle_plan.stats and back.hand_name == bottle_plan.hand_name
    for a, b in zip(bottle_plan.grasps, back.grasps, strict=True):
        np.testing.assert_array_equal(a.pose, b.pose)
        np.testing.assert_array_equal(a.start_pose, b.start_pose)
        np.testing.assert_array_equal(a.dofs, b.dofs)
        np.testing.assert_array_equal(a.preshape, b.preshape)
        assert a.refined == b.refined
        np.testing.assert_array_equal(a.contact_points, b.contact_points)
        np.testing.assert_array_equal(a.contact_normals, b.contact_normals)
        assert a.joints == b.joints
        assert (a.epsilon, a.volume, a.node, a.level, a.contact_links, a.status) == (
            b.epsilon,
            b.volume,
            b.node,
            b.level,
            b.contact_links,
            b.status,
        )
    assert sum(g.refined for g in back.grasps) == bottle_plan.stats.refined > 0
    # A plan written before grasps carried their preshape and refined flag still loads,
    # without the one and with every flag false.
    if suffix == ".json":
        doc = json.loads(path.read_text())
        for g in doc["grasps"]:
            del g["preshape"], g["refined"]
        path.write_text(json.dumps(doc))
    else:
        with np.load(path) as z:
            members = {k: z[k] for k in z.files if k not in ("preshapes", "refined")}
        np.savez(path, **members)
    old = sg.load_plan(path).grasps
    assert all(g.preshape is None and not g.refined for g in old)
    # A flag that is not a boolean is a malformed plan.
    if suffix == ".json":
        doc["grasps"][0]["refined"] = "yes"
        path.write_text(json.dumps(doc))
    else:
        np.savez(path, **members, refined=np.zeros(len(old) + 1, bool))
    with pytest.raises(sg.PlanError, match="refined"):
        sg.load_plan(path)
    (tmp_path / "bad.json").write_text("{}")
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    for bad in ("bad.json", "bad.npz", "missing.json"):
        with pytest.raises(sg.PlanError):
            sg.load_plan(tmp_path / bad)


def test_a_plans_tree_is_the_papers_unless_two_sided_is_asked(barrett):
    """`decompose` fits two-sided by default, a plan's tree one-sided (PLAN_TREE_TWO_SIDED:
    plans on two-sided trees were no better); ``two_sided_tree=True`` plans on the default
    tree, and the paper's preset has it off until it is asked for."""
    mesh = sg.sample_object("bottle")

    def fits(tree):
        return [node.superquadric for node in tree]

    one_sided = fits(sg.decompose(mesh, n=2, seed=0, two_sided=False))
    two_sided = fits(sg.decompose(mesh, n=2, seed=0))
    assert two_sided == fits(sg.decompose(mesh, n=2, seed=0, two_sided=True)) != one_sided
    plain = sg.plan_grasps(mesh, barrett, n=2, refine=0, spacing=0.05)
    asked = sg.plan_grasps(mesh, barrett, n=2, refine=0, spacing=0.05, two_sided_tree=True)
    assert fits(plain.tree) == one_sided and fits(asked.tree) == two_sided
    assert not sg.PlanOptions().two_sided_tree and not sg.PlanOptions.paper().two_sided_tree
    assert sg.PlanOptions.paper().replace(two_sided_tree=True).two_sided_tree


def test_a_level_beyond_the_trees_leaves_names_the_level(barrett):
    """A tree with fewer leaves than n (the cloud allows no more) and a level between them:
    the core said "cut size must be in 1..=3, got 5", naming neither the level nor why."""
    from sqgrasp_rs.grasp import make_scene

    sphere = sg.Superquadric([0.05] * 3, [1, 1])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sg.DecompositionWarning)
        tree = sg.decompose(sphere.sample_surface(0.02)[0], n=6)
    assert tree.n < 5
    opts = sg.PlanOptions(n=6, strategy="level", level=5)
    with pytest.raises(sg.InputError, match=f"level=5 is beyond the tree's {tree.n} leaves"):
        sg._core.plan(barrett._model, make_scene(sphere.to_trimesh()), opts, tree=tree)


def test_validated_plan_records_the_shake_test(barrett, tmp_path):
    mesh = sg.sample_object("bottle")
    calls = []
    plan = sg.plan_grasps(
        mesh,
        barrett,
        n=2,
        strategy="level",
        level=1,
        validate=True,
        progress=lambda stage, done, total: calls.append((stage, done, total)),
    )
    st = plan.stats
    assert st.validated == len(plan.grasps) > 0
    assert all(g.validation is not None for g in plan.grasps)
    assert st.held == sum(g.validation.held for g in plan.grasps)
    stable = sum(g.epsilon >= st.threshold for g in plan.grasps)  # refined ones included
    assert st.stable_held == sum(
        g.validation.held and g.epsilon >= st.threshold for g in plan.grasps
    )
    assert st.stable_held <= min(stable, st.held)
    assert "validate" in st.stage_seconds
    assert calls[-1][0] == "validate" and calls[-1][1] == calls[-1][2] == len(plan.grasps)
    assert any(stage == "simulate" for stage, _, _ in calls)
    # The same grasp validated again on its own gives the same verdict.
    g = plan.grasps[0]
    assert sg.validate_grasp(barrett, mesh, g) == g.validation
    for suffix in (".json", ".npz"):
        back = sg.load_plan(plan.save(tmp_path / f"v{suffix}"))
        assert [b.validation for b in back.grasps] == [g.validation for g in plan.grasps]


def test_validate_best_tests_exactly_the_best_distinct_grasps(barrett, tmp_path, capsys):
    """validate_best=k shake-tests the grasps plan.distinct(k) returns, each with the verdict
    a separate test of it gives, and no other grasp; the counts are over those k."""
    mesh = sg.sample_object("bottle")
    plan = sg.plan_grasps(mesh, barrett, n=2, validate=True, validate_best=4)
    best = plan.distinct(4)
    assert len(best) == 4 < len(plan.grasps)
    tested = [g for g in plan.grasps if g.validation is not None]
    assert {id(g) for g in tested} == {id(g) for g in best}
    assert [v.held for v in sg.validate_grasps(barrett, mesh, best)] == [
        g.validation.held for g in best
    ]
    st = plan.stats
    assert st.validated == 4 and st.held == sum(g.validation.held for g in best)
    assert st.stable_held == sum(g.validation.held and g.epsilon >= st.threshold for g in best)
    assert sg.PlanOptions(validate_best=4).validate_best == 4
    assert sg.PlanOptions().validate_best is None and "validate_best=None" in repr(sg.PlanOptions())
    with pytest.raises(sg.InputError, match="validate_best"):
        sg.PlanOptions(validate_best=0)
    for bad in (-2, True, 1.5):
        with pytest.raises(sg.InputError, match="validate_best"):
            sg.PlanOptions(validate_best=bad)
    # On its own (without validate=True) it tests the same k grasps.
    alone = sg.plan_grasps(mesh, barrett, n=2, validate_best=4)
    assert [g.validation for g in alone.grasps] == [g.validation for g in plan.grasps]
    from sqgrasp_rs.cli import main

    mesh_path = tmp_path / "bottle.obj"
    mesh.export(mesh_path)
    assert main(["plan", str(mesh_path), "--n", "2", "--validate-best", "2", "--top", "4"]) == 0
    out = capsys.readouterr().out
    assert "of 2 grasps held" in out and re.search(r"of 2 with eps >= ", out)
    rows = [line.split() for line in out.splitlines() if re.match(r"\s+[34]\s", line)]
    assert len(rows) == 2 and all(r[-2:] == ["-", "-"] for r in rows)  # beyond K: not tested


def test_validate_best_matches_distinct_with_a_tilted_approach(tmp_path):
    """The k tested grasps are plan.distinct(k)'s also where poses sit at the distinct rule's
    threshold (a Barrett whose approach axis is tilted, the mug, k = 60: the pose's 4x4 round
    trip once tipped two of them)."""
    hands = Path(sg.__file__).parent / "hands"
    spec = (hands / "barrett_bh8_280.toml").read_text()
    old = "approach = [0.0, 0.0, 1.0]"
    assert old in spec
    (tmp_path / "tilted.toml").write_text(spec.replace(old, "approach = [0.0, 0.6, 1.0]"))
    hand = sg.Hand.from_urdf(hands / "barrett_bh8_280.urdf", spec=tmp_path / "tilted.toml")
    plan = sg.plan_grasps(sg.sample_object("mug"), hand, n=2, validate_best=60)
    best = plan.distinct(60)
    assert len(best) == 60
    assert [id(g) for g in plan.grasps if g.validation is not None] == [
        id(g) for g in plan.grasps if any(g is b for b in best)
    ]


def test_strategies(barrett):
    mesh = sg.sample_object("hourglass")
    greedy = sg.plan_grasps(mesh, barrett, n=4, strategy="greedy")
    level = sg.plan_grasps(mesh, barrett, n=4, strategy="level", level=2)
    uniform = sg.plan_grasps(mesh, barrett, strategy="uniform")
    assert greedy.stats.levels_planned >= 1 and greedy.grasps[0].epsilon >= 0.1
    assert {g.level for g in level.grasps} == {2}
    assert uniform.grasps and all(g.node is None for g in uniform.grasps)


def test_table_keeps_every_link_above_it(barrett):
    mesh = sg.sample_object("bottle")  # stands on z = 0
    table = sg.Plane(point=(0, 0, 0), normal=(0, 0, 1))
    plan = sg.plan_grasps(mesh, barrett, n=2, obstacles=(table,))
    assert plan.grasps
    for g in plan.grasps:
        poses = _poses_from_joints(barrett, g)
        for link, shapes in barrett.collision_shapes.items():
            for s in shapes:
                if s.kind != "box":
                    continue
                corners = (
                    np.array(np.meshgrid(*[[-v / 2, v / 2] for v in s.params])).reshape(3, -1).T
                )
                world = (poses[link] @ s.origin)[:3, :3] @ corners.T + (poses[link] @ s.origin)[
                    :3, 3:4
                ]
                assert world[2].min() > -sg.grasp.CONTACT_THRESHOLD, link


@functools.cache
def _barrett_urdf():
    import yourdfpy

    return yourdfpy.URDF.load(str(sg.hand.BARRETT_URDF), build_scene_graph=True, load_meshes=False)


def _poses_from_joints(hand, grasp):
    """Link poses of a grasp composed by yourdfpy from its joint values (independent FK)."""
    urdf = _barrett_urdf()
    urdf.update_cfg(
        {n: float(v) for n, v in grasp.joints.items() if n in urdf.actuated_joint_names}
    )
    return {link: grasp.pose @ urdf.get_transform(link, "palm") for link in hand.link_names}


@pytest.mark.parametrize(
    ("make", "kwargs", "error"),
    [
        (lambda: trimesh.creation.box(extents=(100.0, 100.0, 100.0)), {}, sg.MeshError),
        (lambda: trimesh.Trimesh(), {}, sg.MeshError),
        (lambda: sg.sample_object("bottle"), {"n": 0}, sg.InputError),
        (lambda: sg.sample_object("bottle"), {"spacing": 0.0}, sg.InputError),
        (lambda: sg.sample_object("bottle"), {"strategy": "best"}, sg.InputError),
        (lambda: sg.sample_object("bottle"), {"strategy": "level", "level": 9}, sg.InputError),
        (
            lambda: sg.sample_object("bottle"),
            {"strategy": "uniform", "screen": True},
            sg.InputError,
        ),
    ],
    ids=["100m", "empty", "n0", "spacing0", "strategy", "level", "screen_uniform"],
)
def test_bad_input_raises_by_cause(make, kwargs, error):
    """A mis-scaled or empty mesh is a MeshError, a bad argument an InputError."""
    with pytest.raises(error):
        sg.plan_grasps(make(), **kwargs)


def test_shared_meshes_have_a_stable_grasp(shared_meshes, barrett, capsys):
    rows = []
    for path in shared_meshes:
        mesh = sg.load_mesh(path)
        plan = sg.plan_grasps(mesh, barrett, n=6, strategy="greedy")
        best = plan.grasps[0].epsilon if plan.grasps else 0.0
        rows.append(
            f"{path.name}: best eps {best:.3f}, {plan.stats.candidates} candidates, {plan.stats.seconds:.1f} s"
        )
        assert best >= 0.1, rows[-1]
    with capsys.disabled():
        print("\n" + "\n".join(rows))


def test_render_best_grasps(bottle_plan, barrett, tmp_path):
    out = bottle_plan.render(tmp_path / "grasps.png", sg.sample_object("bottle"), barrett, k=2)
    assert colour_share(out, HAND_PICTURE_COLOUR) > 0.01


def test_plan_command(tmp_path, capsys):
    from sqgrasp_rs.cli import main

    mesh_path = tmp_path / "bottle.stl"
    sg.sample_object("bottle").export(mesh_path)
    out, picture = tmp_path / "plan.json", tmp_path / "grasps.png"
    argv = [
        "plan",
        str(mesh_path),
        "--n",
        "2",
        "--strategy",
        "greedy",
        "--out",
        str(out),
        "--render",
        str(picture),
    ]
    assert main(argv) == 0
    assert sg.load_plan(out).grasps and colour_share(picture, HAND_PICTURE_COLOUR) > 0.01
    assert "eps" in capsys.readouterr().out
    npz = tmp_path / "plan.npz"
    argv = ["plan", str(mesh_path), "--n", "1", "--strategy", "greedy", "--validate"]
    assert main([*argv, "--out", str(npz)]) == 0
    captured = capsys.readouterr()
    assert "held" in captured.out and "validate" in captured.err
    assert all(g.validation is not None for g in sg.load_plan(npz).grasps)
    assert main(["plan", str(mesh_path), "--n", "2", "--screen"]) == 0
    default_bar = capsys.readouterr().out
    assert "screened out" in default_bar
    argv = ["plan", str(mesh_path), "--n", "2", "--screen", "--screen-threshold", "0.1"]
    assert main(argv) == 0
    screened = lambda out: int(re.search(r"\((\d+) screened out\)", out).group(1))  # noqa: E731
    assert screened(capsys.readouterr().out) > screened(default_bar)


def test_a_hand_that_cannot_reach_around_the_object_gives_a_reason(barrett):
    crate = trimesh.creation.box(extents=(1.6, 1.6, 1.6))
    plan = sg.plan_grasps(crate, barrett, n=1, spacing=0.5)
    assert plan.stats.stable == 0
    assert "reach around" in plan.stats.reason


def test_screening_keeps_only_candidates_stable_on_their_superquadric(barrett):
    mesh = sg.sample_object("bottle")
    # Without refinement, whose seeds depend on what survives the screen.
    plain = sg.plan_grasps(mesh, barrett, n=2, refine=0)
    # The paper's bar: stable (ε ≥ threshold) on the superquadric.
    screened = sg.plan_grasps(mesh, barrett, n=2, screen=True, screen_threshold=0.1, refine=0)
    st = screened.stats
    assert st.candidates == plain.stats.candidates
    assert 0 < st.simulated < st.candidates
    assert st.simulated + st.screened_out == st.candidates
    assert "screen" in st.stage_seconds
    # Screening only removes candidates: each remaining grasp is the unscreened plan's grasp.
    by_start = {g.start_pose.tobytes(): g.epsilon for g in plain.grasps}
    assert all(by_start[g.start_pose.tobytes()] == g.epsilon for g in screened.grasps)
    # Each survivor, simulated from scratch on its node's superquadric, is stable there (torques
    # about the object's centre, as on the mesh).
    tree = screened.tree
    assert tree is not None
    for g in screened.distinct(6):
        shape = tree[g.node].superquadric.to_trimesh(48)
        assert _epsilon_on(barrett, shape, g.start_pose, mesh) >= 0.1
    # The screen yields more stable grasps per simulation on the mesh.
    yield_of = lambda p: p.stats.stable / p.stats.simulated  # noqa: E731
    assert yield_of(screened) > yield_of(plain)


def test_screen_threshold_sets_the_epsilon_a_candidate_must_reach_on_its_superquadric(barrett):
    mesh = sg.sample_object("bottle")
    options = sg.PlanOptions(n=2, screen=True, refine=0)
    plans = {
        t: sg.plan_grasps(mesh, barrett, options=options.replace(screen_threshold=t))
        for t in (0.0, 0.02, 0.1)
    }
    # The default bar is the calibrated 0.02, below the plan's threshold.
    assert options.screen_threshold == 0.02 < options.threshold
    default = sg.plan_grasps(mesh, barrett, options=options)
    assert [g.epsilon for g in default.grasps] == [g.epsilon for g in plans[0.02].grasps]
    # The keyword of plan_grasps is the option.
    keyword = sg.plan_grasps(mesh, barrett, n=2, screen=True, refine=0, screen_threshold=0.1)
    assert [g.epsilon for g in keyword.grasps] == [g.epsilon for g in plans[0.1].grasps]
    dropped = [plans[t].stats.screened_out for t in (0.0, 0.02, 0.1)]
    assert dropped[0] <= dropped[1] < dropped[2], dropped
    # A lower bar keeps a superset; what it adds reaches the lower bar but not the higher one.
    starts = lambda p: {g.start_pose.tobytes(): g for g in p.grasps}  # noqa: E731
    low, high = starts(plans[0.02]), starts(plans[0.1])
    assert set(high) <= set(low)
    added = [g for key, g in low.items() if key not in high]
    assert added
    tree = plans[0.02].tree
    assert tree is not None
    for g in added[:6]:
        shape = tree[g.node].superquadric.to_trimesh(48)
        assert 0.02 <= _epsilon_on(barrett, shape, g.start_pose, mesh) < 0.1


def test_screen_mask_matches_simulation_on_the_superquadric(barrett):
    from sqgrasp_rs import _core
    from sqgrasp_rs.grasp import make_scene

    mesh = sg.sample_object("flask")
    tree = sg.decompose(mesh, n=2, seed=0, two_sided=False)  # a plan's tree
    node = tree[1]
    (poses,) = _core.superquadric_candidates(barrett._model, [node.superquadric], 0.0254, 0.08)
    poses = poses[::5][:24]
    keep = _core.screen_candidates(
        barrett._model, make_scene(mesh, ()), node.superquadric, np.ascontiguousarray(poses), 0.1
    )
    shape = node.superquadric.to_trimesh(48)
    truth = [_epsilon_on(barrett, shape, pose, mesh) >= 0.1 for pose in poses]
    assert keep.tolist() == truth
    assert 0 < sum(truth) < len(truth)


def _epsilon_on(hand, shape, pose, mesh):
    """ε of a grasp simulated on ``shape``, with torques about the centre of ``mesh``."""
    g = sg.simulate_grasp(hand, shape, pose)
    if g.status != "ok":
        return 0.0
    centre, radius = sg.object_frame(mesh)
    q = sg.grasp_quality(g.contact_points, g.contact_normals, centre, radius, volume=False)
    return q.epsilon


def test_same_plan_with_one_or_two_threads(tmp_path):
    """RAYON_NUM_THREADS fixes the pool size at start-up, so each count runs in its own process."""
    import json
    import os
    import subprocess
    import sys

    script = (
        "import sys, sqgrasp_rs as sg\n"
        "plan = sg.plan_grasps(sg.sample_object('mug'), n=3, seed=1, screen=sys.argv[2] == '1')\n"
        "plan.save(sys.argv[1])\n"
    )
    for screen in ("0", "1"):
        saved = []
        for threads in ("1", "2"):
            out = tmp_path / f"plan{screen}{threads}.json"
            env = dict(os.environ, RAYON_NUM_THREADS=threads)
            subprocess.run([sys.executable, "-c", script, str(out), screen], check=True, env=env)
            doc = json.loads(out.read_text())
            doc["stats"].pop("seconds")
            doc["stats"].pop("stage_seconds")
            saved.append(doc)
        assert saved[0]["grasps"] and saved[0] == saved[1]


def test_plan_uses_the_hands_friction(tmp_path):
    """A hand spec with friction 0.5: the plan scores with it, and every planned grasp
    re-simulated with simulate_grasp's defaults gives the same ε bit for bit."""
    from sqgrasp_rs.hand import BARRETT_SPEC, BARRETT_URDF

    spec = Path(BARRETT_SPEC).read_text().replace("friction = 1.0", "friction = 0.5")
    spec = spec.replace('urdf = "barrett_bh8_280.urdf"', f'urdf = "{BARRETT_URDF}"')
    (tmp_path / "half.toml").write_text(spec)
    hand = sg.Hand.from_urdf(BARRETT_URDF, spec=tmp_path / "half.toml")
    assert hand.friction == 0.5
    mesh = sg.sample_object("bottle")
    # Without refinement, whose moves differ with the friction.
    plan = sg.plan_grasps(mesh, hand, n=2, spacing=0.04, refine=0)
    full = sg.plan_grasps(mesh, sg.Hand.barrett(), n=2, spacing=0.04, refine=0)
    assert plan.grasps and len(plan.grasps) == len(full.grasps)
    # Less friction, smaller friction cones: no grasp gains.
    by_start = {g.start_pose.tobytes(): g.epsilon for g in full.grasps}
    assert all(g.epsilon <= by_start[g.start_pose.tobytes()] + 1e-12 for g in plan.grasps)
    assert sum(g.epsilon for g in plan.grasps) < sum(g.epsilon for g in full.grasps)
    scene = sg.grasp.make_scene(mesh)
    for g in plan.grasps:
        again = sg.simulate_grasp(hand, mesh, g.start_pose, scene=scene)
        assert again.epsilon == g.epsilon


def test_options_carry_the_core_defaults():
    opts = sg.PlanOptions()
    assert (opts.n, opts.strategy, opts.spacing, opts.threshold) == (6, "tree", 0.0254, 0.1)
    assert opts.friction is None  # the hand's
    assert sg.PlanOptions(n=3).replace(spacing=0.05) == sg.PlanOptions(n=3, spacing=0.05)
    assert sg.SimulateOptions().contact_threshold == sg.grasp.CONTACT_THRESHOLD
    plan = sg.plan_grasps(
        sg.sample_object("mug"), options=sg.PlanOptions(n=2, spacing=0.05), seed=1
    )
    assert plan.stats.strategy == "tree" and plan.tree is not None and plan.tree.n == 2


def test_save_is_atomic_and_keeps_the_usual_mode(bottle_plan, tmp_path, monkeypatch):
    import os

    path = bottle_plan.save(tmp_path / "plan.json")
    umask = os.umask(0)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask
    before = path.read_bytes()

    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr("sqgrasp_rs.plan_io.json.dump", broken)
    with pytest.raises(OSError):
        bottle_plan.save(path)
    assert path.read_bytes() == before  # the good file survives a failed save
    assert [p.name for p in tmp_path.iterdir()] == ["plan.json"]  # no temporary left
    with pytest.raises(sg.PlanError, match="does not exist"):
        bottle_plan.save(tmp_path / "missing" / "plan.npz")
