"""The command line, run in-process."""

from __future__ import annotations

import trimesh

import sqgrasp_rs as sg
from sqgrasp_rs.cli import main


def test_demo_writes_a_picture(tmp_path, capsys):
    out = tmp_path / "demo.png"
    assert main(["demo", "--render", str(out), "--points", "2000"]) == 0
    assert out.stat().st_size > 10_000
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
    assert tree.n == 4 and picture.stat().st_size > 10_000
    assert isinstance(trimesh.load(mesh_path), trimesh.Trimesh)


def test_fit_command(tmp_path, capsys):
    mesh_path = tmp_path / "bottle.obj"
    sg.sample_object("bottle").export(mesh_path)
    assert main(["fit", str(mesh_path)]) == 0
    assert "iterations" in capsys.readouterr().out


def test_missing_file_is_a_clean_error(tmp_path, capsys):
    assert main(["fit", str(tmp_path / "nope.obj")]) == 2
    assert "no such file" in capsys.readouterr().err
