"""The command line as a user meets it, in a child process: outputs checked before planning,
one-line errors (exit status 2, the traceback only with --debug), Ctrl-C at any moment gives
"interrupted" and status 130."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

import sqgrasp_rs as sg
from sqgrasp_rs.cli import main

PYTHON_DIR = Path(sg.__file__).resolve().parents[1]
#: A progress-bar line ("simulate  [####....] 3/7"), which the bar prints on a pipe.
PROGRESS = re.compile(r"^\S+\s+\[[#.]+\] \d+/\d+$")
#: The -X importtime line of a trimesh submodule: the package is inside its imports.
IN_TRIMESH = re.compile(r"^import time:.*\|\s+trimesh\.")


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(PYTHON_DIR), env.get("PYTHONPATH", "")])
    return env


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "sqgrasp_rs.cli", *args],
        cwd=cwd,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=300,
    )


@pytest.fixture(scope="module")
def bottle(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("cli") / "bottle.obj"
    sg.sample_object("bottle").export(path)
    return path


def test_missing_output_directory_fails_before_planning(bottle, tmp_path, capsys):
    out = tmp_path / "nope" / "plan.json"
    assert main(["plan", str(bottle), "--out", str(out)]) == 2
    printed = capsys.readouterr()
    assert printed.out == ""  # nothing was loaded or planned
    assert printed.err.splitlines() == [
        f"sqgrasp: error: {out}: the directory {tmp_path / 'nope'} does not exist"
    ]


def test_exporting_an_empty_plan_as_mjcf_says_it_is_empty(bottle, tmp_path, capsys):
    """It said "--grasp must be in 1..0, got 1"."""
    plan = sg.GraspPlan([], hand_name="Barrett BH8-280").save(tmp_path / "empty.json")
    argv = ["export", str(plan), "--mesh", str(bottle), "--mjcf", str(tmp_path / "g.xml")]
    assert main(argv) == 2
    assert "the plan has no grasps to write as MJCF" in capsys.readouterr().err


def test_every_output_is_checked(bottle, tmp_path):
    a_file = tmp_path / "file"
    a_file.write_text("x")
    bad = [
        ["plan", str(bottle), "--render", str(a_file / "p.png")],  # parent is a file
        ["plan", str(bottle), "--out", str(tmp_path)],  # a directory
        ["decompose", str(bottle), "--render", str(tmp_path / "no" / "t.png")],
        ["fit", str(bottle), "--render", str(tmp_path / "no" / "f.png")],
        ["demo", "--render", str(tmp_path / "no" / "d.png")],
        ["batch", str(bottle), "--out", str(a_file)],
        ["decompose", str(bottle), "--render", str(tmp_path / "t.svg")],  # pictures are PNG
        ["plan", str(bottle), "--render", str(tmp_path / "g.jpg")],
    ]
    for argv in bad:
        assert main(argv) == 2, argv


def test_unwritable_directory_fails_before_planning(bottle, tmp_path, capsys, monkeypatch):
    # Root writes through any mode bits, so the refusal of the directory is simulated where
    # the check creates its probe file.
    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr("sqgrasp_rs.plan_io.tempfile.mkstemp", refuse)
    out = tmp_path / "plan.npz"
    assert main(["plan", str(bottle), "--out", str(out)]) == 2
    printed = capsys.readouterr()
    assert printed.out == ""
    assert printed.err.splitlines() == [
        f"sqgrasp: error: {out}: cannot write in {tmp_path}: Permission denied"
    ]


def test_user_error_is_one_line_and_debug_shows_the_traceback(bottle, tmp_path, capsys):
    spec = tmp_path / "hand.toml"
    spec.write_bytes(bytes(range(128, 256)) * 8)  # a binary file, not TOML
    run = _cli("plan", str(bottle), "--hand", str(spec), cwd=tmp_path)
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sqgrasp: error: ")
    assert "not UTF-8" in lines[0] and "Traceback" not in run.stderr
    assert main(["plan", str(bottle), "--hand", str(spec), "--debug"]) == 2
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err and "HandError" in err
    assert err.strip().splitlines()[-1] == lines[0]


def test_out_npz_in_capitals_is_written_where_reported(bottle, tmp_path, capsys):
    out, picture = tmp_path / "plan.NPZ", tmp_path / "grasps"
    argv = ["plan", str(bottle), "--n", "2", "--out", str(out), "--render", str(picture)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert f"saved    {out}\n" in printed and f"picture  {picture}\n" in printed
    assert sorted(p.name for p in tmp_path.iterdir()) == ["grasps", "plan.NPZ"]
    assert zipfile.is_zipfile(out) and picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(sg.load_plan(out).grasps) > 0


def test_top_zero_lists_no_grasp_and_plan_takes_no_sampling_options(bottle, capsys):
    assert main(["plan", str(bottle), "--n", "2", "--top", "0"]) == 0
    out = capsys.readouterr().out
    assert out.rstrip().splitlines()[-1].startswith("rank  eps")  # the header, no rows
    for argv in (["--top", "-1"], ["--points", "100"], ["--k", "3"]):
        with pytest.raises(SystemExit) as exit_:
            main(["plan", str(bottle), *argv])
        assert exit_.value.code == 2


def _interrupt_when(argv: list[str], cwd: Path, ready, python_flags=()) -> tuple[int, str, float]:
    """Start the command, wait until ``ready(stdout_line_or_stderr_line)`` is true for a line,
    send SIGINT; return (status, stderr without progress/importtime lines, seconds to exit)."""
    child = subprocess.Popen(
        [sys.executable, *python_flags, "-m", "sqgrasp_rs.cli", *argv],
        cwd=cwd,
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    assert child.stdout is not None
    seen = []
    for line in child.stdout:
        seen.append(line)
        if ready(line):
            break
    else:
        raise AssertionError("the child ended before the moment to interrupt it:\n" + "".join(seen))
    t = time.monotonic()
    child.send_signal(signal.SIGINT)
    rest, _ = child.communicate(timeout=60)
    seconds = time.monotonic() - t
    lines = [
        s
        for s in rest.splitlines()
        if s.strip() and not s.startswith("import time:") and not PROGRESS.match(s)
    ]
    return child.returncode, "\n".join(lines), seconds


def test_ctrl_c_during_the_imports(bottle, tmp_path):
    # -X importtime prints a line as each module is imported: interrupt inside trimesh's
    # imports, where its `except BaseException` used to swallow the KeyboardInterrupt.
    status, err, _ = _interrupt_when(
        ["plan", str(bottle), "--out", "plan.json"],
        tmp_path,
        IN_TRIMESH.match,
        python_flags=("-X", "importtime"),
    )
    assert (status, err) == (130, "interrupted")
    assert not (tmp_path / "plan.json").exists()


def test_ctrl_c_while_planning(bottle, tmp_path):
    # Inside the core's plan: the exit is fast where the call releases the GIL (the watcher
    # leaves within a second); a call holding the GIL ends first, hence the generous bound.
    status, err, seconds = _interrupt_when(
        ["plan", str(bottle), "--n", "6", "--out", "plan.json"],
        tmp_path,
        lambda line: "planning" in line,
    )
    assert (status, err) == (130, "interrupted")
    assert seconds < 20.0
    assert not (tmp_path / "plan.json").exists()


#: The -X importtime line of the package itself: every import is done.
PACKAGE_IMPORTED = re.compile(r"^import time:.*\|\s*sqgrasp_rs$")


def test_ctrl_c_inside_a_long_core_call(bottle, tmp_path):
    # Sampling a million points (the most allowed) runs for seconds in the core (3–7 s on the
    # 2-core VM; 150 000 took 0.7 s on a fast day, and finished before the Ctrl-C), which does
    # not look at signals;
    # the watcher thread leaves with 130 a second after the Ctrl-C.
    def a_second_after_the_imports(line: str) -> bool:
        if PACKAGE_IMPORTED.match(line):
            time.sleep(1.0)
            return True
        return False

    status, err, seconds = _interrupt_when(
        ["decompose", str(bottle), "--points", "1000000", "--out", "tree.json"],
        tmp_path,
        a_second_after_the_imports,
        python_flags=("-X", "importtime"),
    )
    assert (status, err) == (130, "interrupted")
    assert seconds < 20.0
    assert not (tmp_path / "tree.json").exists()


def test_ctrl_c_while_a_library_imports_is_a_keyboard_interrupt(tmp_path):
    child = subprocess.Popen(
        [sys.executable, "-X", "importtime", "-c", "import sqgrasp_rs; print('went on')"],
        cwd=tmp_path,
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert child.stderr is not None
    for line in child.stderr:
        if IN_TRIMESH.match(line):
            break
    child.send_signal(signal.SIGINT)
    out, err = child.communicate(timeout=60)
    assert "went on" not in out
    assert child.returncode == -signal.SIGINT and "KeyboardInterrupt" in err


def test_a_warning_is_one_line_like_an_error(tmp_path):
    """A warning printed Python's two lines: the package's source file and line, then the
    `warnings.warn(...)` code line. Now one line, as errors are; --debug keeps Python's."""
    mesh = sg.sample_object("bottle")
    mesh.apply_scale(1000.0)  # millimetres, which load_mesh guesses with a UnitsWarning
    path = tmp_path / "bottle_mm.stl"
    mesh.export(path)
    run = _cli("decompose", str(path), "--n", "2", "--points", "800", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sqgrasp: warning: UnitsWarning: "), lines
    assert "assuming mm" in lines[0]
    debug = _cli("decompose", str(path), "--n", "2", "--points", "800", "--debug", cwd=tmp_path)
    assert "warnings.warn" in debug.stderr or ".py:" in debug.stderr
