"""The command line, run in-process."""

from __future__ import annotations

import trimesh

import sqgrasp_rs as sg
from conftest import drawn_hues
from sqgrasp_rs.cli import main


def test_demo_writes_a_picture(tmp_path, capsys):
    out = tmp_path / "demo.png"
    assert main(["demo", "--render", str(out), "--points", "2000"]) == 0
    assert drawn_hues(out) >= 4
    assert "mean radial error" in capsys.readouterr().out


def test_decompose_command_saves_and_renders(tmp_path, capsys):
    mesh_path = tmp_path / "hourglass.stl"
    sg.sample_object("hourglass").export(mesh_path)
    tree_path, picture = tmp_path / "tree.json", tmp_path / "tree.png"
    argv = [
        "decompose",
        str(mesh_path),
        "--n",
        "4",
        "--out",
        str(tree_path),
        "--render",
        str(picture),
    ]
    assert main(argv) == 0
    tree = sg.DecompositionTree.load(tree_path)
    assert tree.n == 4 and drawn_hues(picture) >= 4
    assert isinstance(trimesh.load(mesh_path), trimesh.Trimesh)
    # The default tree is two-sided; --one-sided is the paper's.
    argv = ["decompose", str(mesh_path), "--n", "4", "--one-sided", "--out", str(tree_path)]
    capsys.readouterr()
    assert main(argv) == 0
    assert "one-sided (the paper's) fits" in capsys.readouterr().out
    paper = sg.DecompositionTree.load(tree_path)
    fits, points = [node.superquadric for node in paper], paper.points
    assert fits == [node.superquadric for node in sg.decompose(points, n=4, two_sided=False)]


def test_fit_command(tmp_path, capsys):
    mesh_path = tmp_path / "bottle.obj"
    sg.sample_object("bottle").export(mesh_path)
    assert main(["fit", str(mesh_path)]) == 0
    assert "iterations" in capsys.readouterr().out


def test_missing_file_is_a_clean_error(tmp_path, capsys):
    assert main(["fit", str(tmp_path / "nope.obj")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_hand_names_urdfs_and_specs(tmp_path, capsys):
    from sqgrasp_rs.cli import _load_hand, _parser
    from sqgrasp_rs.hand import HANDS_DIR

    def hand(*extra):
        return _load_hand(_parser().parse_args(["plan", "m.obj", *extra]))

    assert hand().name == "Barrett BH8-280"  # the default
    assert hand("--hand", "barrett_bh8_280").name == "Barrett BH8-280"
    urdf, spec = HANDS_DIR / "barrett_bh8_280.urdf", HANDS_DIR / "barrett_bh8_280.toml"
    assert hand("--hand", str(urdf), "--spec", str(spec)).dof_names[0] == "spread"
    assert hand("--hand", str(spec)).name == "Barrett BH8-280"
    # A bad name: one line naming the shipped hands, before the mesh is read.
    assert main(["plan", str(tmp_path / "missing.obj"), "--hand", "franka"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "franka_hand, robotiq_2f85" in err and "missing.obj" not in err
    # A URDF with no spec and no prismatic joint cannot infer one.
    assert main(["plan", str(tmp_path / "missing.obj"), "--hand", str(urdf)]) == 2
    assert "needs a grasp spec" in capsys.readouterr().err


def test_hand_option_takes_shipped_grippers():
    from sqgrasp_rs.cli import _load_hand, _parser

    args = _parser().parse_args(["export", "p.json", "--mesh", "m.obj", "--hand", "robotiq_2f85"])
    assert _load_hand(args).name == "Robotiq 2F-85"
    args = _parser().parse_args(["view", "m.obj", "--hand", "franka_hand"])
    assert _load_hand(args, "Robotiq 2F-85").name == "Franka Hand"  # --hand wins over the plan's
    args = _parser().parse_args(["view", "m.obj"])
    assert _load_hand(args, "Robotiq 2F-85").name == "Robotiq 2F-85"
    assert _load_hand(args, "").name == "Barrett BH8-280"


def test_plan_command_refines_unless_paper(tmp_path, capsys):
    mesh_path = tmp_path / "bottle.obj"
    sg.sample_object("bottle").export(mesh_path)
    out = tmp_path / "plan.json"
    assert main(["plan", str(mesh_path), "--n", "2", "--refine", "3", "--out", str(out)]) == 0
    assert "refined" in capsys.readouterr().out
    refined = sg.load_plan(out).stats.refined
    assert 1 <= refined <= 3
    assert main(["plan", str(mesh_path), "--n", "2", "--paper", "--out", str(out)]) == 0
    assert "refined" not in capsys.readouterr().out
    assert sg.load_plan(out).stats.refined is None
