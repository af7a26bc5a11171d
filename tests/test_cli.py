"""The command line, run in-process."""

from __future__ import annotations

from sqgrasp_rs.cli import main


def test_demo_writes_a_picture(tmp_path, capsys):
    out = tmp_path / "demo.png"
    assert main(["demo", "--render", str(out), "--points", "600"]) == 0
    assert out.stat().st_size > 10_000
    assert "superquadric" in capsys.readouterr().out


def test_missing_file_is_a_clean_error(tmp_path, capsys):
    assert main(["fit", str(tmp_path / "nope.obj")]) == 2
    assert "no such file" in capsys.readouterr().err
