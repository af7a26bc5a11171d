"""Saves survive kill -9 and a full disk: plan NPZ and JSON, tree JSON and PNG pictures are
written to a temporary file renamed over the target, so the old file stays intact and loads.

The test runs this file as a script in a child process (fresh, no core threads started): the
child forks a writer per time offset into a large save and kills it with SIGKILL, then looks at
the target; and it writes under a tiny RLIMIT_FSIZE (a full disk). It prints one JSON line per
trial for the test to check."""

from __future__ import annotations

import hashlib
import json
import os
import resource
import signal
import stat
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

import sqgrasp_rs as sg
from sqgrasp_rs.plan_io import TEMPORARY_SUFFIX

HERE = Path(__file__).resolve()
PYTHON_DIR = Path(sg.__file__).resolve().parents[1]
#: Timed kills per kind: evenly over the length of one save, and a little beyond (one more
#: kill follows as soon as the save's temporary file appears).
OFFSETS = 5
#: The largest file a process may write in the full-disk trials (every new file is larger).
FULL_DISK = 4096


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _big_objects(source: Path) -> dict[str, tuple[object, object]]:
    """(old, new) objects per kind, the new one large (a real plan's grasps replicated)."""
    plan = sg.load_plan(source)
    tree = sg.decompose(sg.sample_object("bottle"), n=3, count=800)
    with warnings.catch_warnings():  # each point thirty times: the tree of the 800, large
        warnings.simplefilter("ignore", sg.DecompositionWarning)
        big_tree = sg.decompose(np.tile(tree.points, (30, 1)), n=3)
    return {
        "plan.npz": (plan, sg.GraspPlan(plan.grasps * 12, plan.stats, plan.hand_name)),
        "plan.json": (plan, sg.GraspPlan(plan.grasps * 3, plan.stats, plan.hand_name)),
        "tree.json": (tree, big_tree),
        "picture.png": (tree, big_tree),
    }


def _write(kind: str, obj, path: Path) -> None:
    if kind == "picture.png":
        obj.render(path, levels=1)
    else:
        obj.save(path)


def _state(kind: str, path: Path, old: str, new_len: int) -> str:
    """'old' (intact), 'new' (complete) or what else was found."""
    if _digest(path) == old:
        return "old"
    try:
        if kind.startswith("plan"):
            return "new" if len(sg.load_plan(path).grasps) == new_len else "other plan"
        if kind == "tree.json":
            return "new" if len(sg.DecompositionTree.load(path).points) == new_len else "other"
        return "new" if path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" else "not a PNG"
    except sg.SqgraspError as exc:
        return f"broken: {exc}"


def _temporaries(folder: Path) -> list[Path]:
    return [p for p in folder.iterdir() if p.name.endswith(".tmp")]


def _wait_for_temporary(folder: Path, deadline: float) -> None:
    while not _temporaries(folder) and time.monotonic() < deadline:
        time.sleep(2e-4)


def _child(source: Path, folder: Path) -> None:
    for kind, (old_obj, new_obj) in _big_objects(source).items():
        target = folder / kind
        _write(kind, old_obj, target)
        old = _digest(target)
        new_len = len(getattr(new_obj, "grasps", None) or getattr(new_obj, "points", []))
        t = time.perf_counter()
        _write(kind, new_obj, folder / f"timing-{kind}")
        seconds = time.perf_counter() - t
        # Evenly timed kills, then one as soon as the temporary file shows (on a loaded
        # machine the timed ones can all land before the write begins).
        for k in range(OFFSETS + 1):
            _write(kind, old_obj, target)  # the old file again, whatever the last trial left
            old = _digest(target)
            pid = os.fork()
            if pid == 0:
                _write(kind, new_obj, target)
                os._exit(0)
            if k < OFFSETS:
                time.sleep(seconds * 1.2 * k / (OFFSETS - 1))
            else:
                _wait_for_temporary(folder, deadline=time.monotonic() + 10 * seconds + 10)
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            left = _temporaries(folder)
            state = _state(kind, target, old, new_len)
            print(json.dumps({"kind": kind, "trial": "kill", "state": state, "tmp": len(left)}))
            for p in left:
                p.unlink()
        _write(kind, old_obj, target)
        old = _digest(target)
        _full_disk(kind, new_obj, target, old, new_len)


def _full_disk(kind: str, new_obj, target: Path, old: str, new_len: int) -> None:
    pid = os.fork()
    if pid == 0:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails (EFBIG)
        resource.setrlimit(resource.RLIMIT_FSIZE, (FULL_DISK, FULL_DISK))
        try:
            _write(kind, new_obj, target)
            os._exit(3)
        except OSError:
            os._exit(0)
        except BaseException:
            os._exit(4)
    _, status = os.waitpid(pid, 0)
    state = _state(kind, target, old, new_len)
    tmp = len(_temporaries(target.parent))
    code = os.waitstatus_to_exitcode(status)
    print(json.dumps({"kind": kind, "trial": "full", "state": state, "tmp": tmp, "code": code}))


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(PYTHON_DIR), env.get("PYTHONPATH", "")])
    return env


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")
def test_kill_and_full_disk_leave_the_old_file(tmp_path):
    source = sg.plan_grasps(sg.sample_object("bottle"), n=2).save(tmp_path / "source.npz")
    folder = tmp_path / "out"
    folder.mkdir()
    run = subprocess.run(
        [sys.executable, str(HERE), str(source), str(folder)],
        env=_env(),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stderr
    trials = [json.loads(line) for line in run.stdout.splitlines()]
    kinds = {"plan.npz", "plan.json", "tree.json", "picture.png"}
    for kind in kinds:
        kills = [t for t in trials if t["kind"] == kind and t["trial"] == "kill"]
        assert len(kills) == OFFSETS + 1
        assert all(t["state"] in ("old", "new") for t in kills), kills
        # Some kills landed inside the write (a temporary file was left behind) ...
        assert any(t["tmp"] for t in kills), kills
        # ... and the old file was intact after every one of those.
        assert all(t["state"] == "old" for t in kills if t["tmp"]), kills
        (full,) = [t for t in trials if t["kind"] == kind and t["trial"] == "full"]
        assert full == {"kind": kind, "trial": "full", "state": "old", "tmp": 0, "code": 0}


def test_cli_on_a_full_disk_keeps_the_old_plan(tmp_path):
    mesh = tmp_path / "bottle.obj"
    sg.sample_object("bottle").export(mesh)
    old = sg.plan_grasps(sg.sample_object("bottle"), n=2)
    target = sg.GraspPlan([], old.stats, old.hand_name).save(tmp_path / "p.json")
    before = _digest(target)

    def full_disk() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (FULL_DISK, FULL_DISK))

    run = subprocess.run(
        [sys.executable, "-m", "sqgrasp_rs.cli", "plan", str(mesh), "--n", "2", "--out", target],
        env=_env(),
        capture_output=True,
        text=True,
        timeout=300,
        preexec_fn=full_disk,
    )
    assert run.returncode == 2
    (line,) = [s for s in run.stderr.splitlines() if s.startswith("sqgrasp: error:")]
    assert "File too large" in line and "Traceback" not in run.stderr
    assert _digest(target) == before and sg.load_plan(target).grasps == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bottle.obj", "p.json"]


#: A child with a known umask saves a plan, a tree and a dataset part from several threads at
#: once, then prints the modes; os.umask is disabled once the package is imported.
UMASK_CHILD = r"""
import os, sys, threading
from pathlib import Path
os.umask(0o027)
import pyarrow as pa
import pyarrow.parquet as pq
import sqgrasp_rs as sg
from sqgrasp_rs.plan_io import atomic_write
def refuse(mask):
    raise AssertionError("a write changed the umask")
os.umask = refuse
out = Path(sys.argv[1])
mesh = sg.sample_object("bottle")
plan = sg.plan_grasps(mesh, n=2)
tree = sg.decompose(mesh, n=2)
def parquet(path):
    with atomic_write(path, "wb") as f:
        pq.write_table(pa.table({"a": [1, 2]}), f)
jobs = [lambda k=k: plan.save(out / f"p{k}.npz") for k in range(4)]
jobs += [lambda k=k: tree.save(out / f"t{k}.json") for k in range(4)]
jobs += [lambda k=k: parquet(out / f"d{k}.parquet") for k in range(4)]
threads = [threading.Thread(target=j) for j in jobs]
for t in threads: t.start()
for t in threads: t.join()
print(" ".join(f"{p.name}:{p.stat().st_mode & 0o777:o}" for p in sorted(out.iterdir())))
"""


def test_saved_files_take_the_umask_without_touching_it(tmp_path):
    """Files come out with the mode open() would give them (0o666 less the umask), whichever
    thread writes them, and no write changes the process's umask (which would race with the
    others)."""
    run = subprocess.run(
        [sys.executable, "-c", UMASK_CHILD, str(tmp_path)],
        env=_env(),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    modes = dict(item.split(":") for item in run.stdout.split())
    assert len(modes) == 12 and set(modes.values()) == {"640"}, modes


def _savers():
    tree = sg.decompose(sg.sample_object("bottle"), n=1, count=500)
    plan = sg.GraspPlan([], hand_name="Barrett BH8-280")
    return {
        "tree": (lambda path: tree.save(path), ".json", sg.InputError),
        "plan JSON": (lambda path: plan.save(path), ".json", sg.PlanError),
        "plan NPZ": (lambda path: plan.save(path), ".npz", sg.PlanError),
        "picture": (lambda path: tree.render(path, levels=1), ".png", sg.InputError),
    }


def test_a_save_keeps_the_files_mode_and_writes_through_a_link(tmp_path):
    """Saving over a private (0o600) file left it 0o644, and saving to a symbolic link
    replaced the link with a file."""
    for name, (save, suffix, _) in _savers().items():
        private = tmp_path / f"private {name}{suffix}"
        private.write_text("old")
        private.chmod(0o600)
        save(private)
        assert private.stat().st_mode & 0o777 == 0o600, name
        real, link = tmp_path / f"real {name}{suffix}", tmp_path / f"link {name}{suffix}"
        real.write_text("old")
        link.symlink_to(real.name)  # relative, as links often are
        save(link)
        assert link.is_symlink() and link.resolve() == real.resolve(), name
        assert real.read_bytes() != b"old", name


def test_a_folder_a_missing_folder_or_no_path_is_the_savers_error(tmp_path):
    """They were IsADirectoryError, FileNotFoundError and pathlib's TypeError."""
    for name, (save, suffix, error) in _savers().items():
        with pytest.raises(error, match="is a folder, not a file"):
            save(tmp_path)
        with pytest.raises(error, match="does not exist"):
            save(tmp_path / "missing" / f"x{suffix}")
        with pytest.raises(sg.InputError, match="must be a file path, got int"):
            save(5)
        assert sorted(p.name for p in tmp_path.iterdir()) == [], name  # nothing left behind


def test_a_pipe_a_link_loop_or_an_unwritable_place_is_refused_and_left_alone(tmp_path):
    """A save renamed its file over a named pipe (or a device: as root, `--out /dev/null`
    would have replaced /dev/null) and over a link that points at itself; a place where no
    file can be made (/proc) raised the raw FileNotFoundError of the temporary file."""
    for name, (save, suffix, error) in _savers().items():
        pipe = tmp_path / f"pipe {name}{suffix}"
        os.mkfifo(pipe)
        with pytest.raises(error, match="not a regular file"):
            save(pipe)
        assert stat.S_ISFIFO(os.lstat(pipe).st_mode), name
        loop = tmp_path / f"loop {name}{suffix}"
        loop.symlink_to(loop.name)
        with pytest.raises(error, match="cannot be written"):
            save(loop)
        assert os.readlink(loop) == loop.name, name
        if Path("/proc/self").is_dir():
            with pytest.raises(error, match="cannot write in /proc"):
                save(Path("/proc") / f"x{suffix}")
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(TEMPORARY_SUFFIX)]


if __name__ == "__main__":
    _child(Path(sys.argv[1]), Path(sys.argv[2]))
