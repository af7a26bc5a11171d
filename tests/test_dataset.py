"""Grasp datasets (sg.plan_dataset, sqgrasp batch): failures become rows, a killed batch resumes
to the rows of an uninterrupted one, the Ray backend gives the local backend's rows.

Plans use coarse options (uniform strategy, 6 cm spacing: about a second per shipped sample) so
that the batches stay fast; the truth for a good object's rows is plan_grasps run here."""

from __future__ import annotations

import importlib.util
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import trimesh

import sqgrasp_rs as sg
from sqgrasp_rs.cli import main

pq = pytest.importorskip("pyarrow.parquet")
pd = pytest.importorskip("pandas")

#: Coarse plan options for fast batches.
FAST = {"strategy": "uniform", "spacing": 0.06, "seed": 0}
FAST_ARGS = ["--strategy", "uniform", "--spacing", "0.06", "--seed", "0"]
#: The giant: a 5 × 5 × 5 grid of 30 cm cubes filling 2.4 m (the largest graspable extent),
#: 56 000 candidates with these options: 9.4 s of planning on both cores of a fast day's 2-core
#: VM, against 0.2–0.25 s for each sample. (The flask scaled to 2.4 m, the giant before, took
#: a minute when this test was written and 2.5 s on 2026-12-23, inside the limit.)
GIANT_GRID, GIANT_CUBE, GIANT_EXTENT = 5, 0.3, 2.4
#: Per-object limit for the batch with the giant: far above a sample, far below the giant.
GIANT_TIMEOUT = 4.0
SAMPLE_FILES = {"flask": "flask.stl", "bottle": "bottle.obj", "hourglass": "hourglass.ply"}
SAMPLE_FILES["mug"] = "mug.stl"
#: Columns of the grasps table that hold planning results (all of them: none is a timing).
GRASP_KEYS = ["object_id", "hand", "rank"]
#: Columns of the grasps table that hold arrays (compared apart, with numpy).
LIST_COLUMNS = ["pose", "start_pose", "preshape", "dofs", "joints"]


def write_samples(folder: Path) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, file in SAMPLE_FILES.items():
        sg.sample_object(name).export(folder / file)
        paths.append(folder / file)
    return paths


def write_list(path: Path, entries: list[Path | str]) -> Path:
    path.write_text("# meshes of the test batch\n" + "\n".join(map(str, entries)) + "\n")
    return path


def read(out: Path, table: str):
    return pq.read_table(out / f"{table}.parquet").to_pandas()


def giant_object() -> trimesh.Trimesh:
    pitch = (GIANT_EXTENT - GIANT_CUBE) / (GIANT_GRID - 1)
    cube = trimesh.creation.box([GIANT_CUBE] * 3)
    cells = np.stack(np.meshgrid(*[np.arange(GIANT_GRID)] * 3, indexing="ij"), -1).reshape(-1, 3)
    return trimesh.util.concatenate([cube.copy().apply_translation(c * pitch) for c in cells])


@pytest.fixture(scope="module")
def samples(tmp_path_factory) -> list[Path]:
    return write_samples(tmp_path_factory.mktemp("samples"))


def test_failures_become_rows_and_the_batch_goes_on(tmp_path, samples, capsys):
    bad = tmp_path / "bad"
    bad.mkdir()
    stl = samples[0].read_bytes()
    (bad / "corrupt.stl").write_bytes(stl[: len(stl) // 2])  # a truncated binary STL
    cloud = trimesh.PointCloud(np.random.default_rng(0).uniform(0, 0.1, (200, 3)))
    cloud.export(bad / "points.ply")  # vertices, no faces: not a mesh
    giant_object().export(bad / "giant.stl")
    listed = [*samples, bad / "corrupt.stl", bad / "points.ply", bad / "giant.stl"]
    listed.append(bad / "missing.obj")
    mesh_list = write_list(tmp_path / "meshes.txt", listed)
    out = tmp_path / "out"
    argv = ["batch", str(mesh_list), "--out", str(out), "--workers", "2"]
    argv += ["--timeout", str(GIANT_TIMEOUT), *FAST_ARGS]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "8 entries: 4 ok, 3 failed, 1 timed out" in printed
    objects = read(out, "objects").set_index("object_id")
    assert len(objects) == 8
    ids = {p: objects.index[objects["path"] == str(p)][0] for p in listed}
    reasons = {
        bad / "corrupt.stl": ("failed", "no triangle geometry"),
        bad / "points.ply": ("failed", "not a surface mesh"),
        bad / "giant.stl": ("timeout", "time limit"),
        bad / "missing.obj": ("failed", "no such file"),
    }
    for path, (want, words) in reasons.items():
        row = objects.loc[ids[path]]
        assert row["status"] == want and words in row["error"], (path, row["error"])
        assert ids[path] in printed  # the summary names every failure
    assert objects.mesh_sha256.isna().sum() == 1  # the missing file has no content hash
    assert objects.loc[ids[bad / "missing.obj"]].isna()["mesh_sha256"]
    grasps = read(out, "grasps")
    for path in samples:
        check_object_rows(out, objects.loc[ids[path]], grasps[grasps.object_id == ids[path]], path)
    assert set(grasps.object_id) == {ids[p] for p in samples}


def check_object_rows(out: Path, row, rows, path: Path) -> None:
    """The rows of one good object against plan_grasps run here and against its NPZ."""
    plan = sg.plan_grasps(sg.load_mesh(path), **FAST)
    assert row["status"] == "ok" and pd.isna(row["error"])
    assert row["grasps"] == len(rows) == len(plan.grasps) > 0
    assert row["mesh_sha256"] == sg.dataset._file_sha256(path)
    assert list(rows["rank"]) == list(range(1, len(rows) + 1))
    np.testing.assert_array_equal(rows["epsilon"], [g.epsilon for g in plan.grasps])
    np.testing.assert_array_equal(rows["volume"], [g.volume for g in plan.grasps])
    poses = np.stack(rows["pose"].to_numpy()).reshape(-1, 4, 4)
    np.testing.assert_array_equal(poses, [g.pose for g in plan.grasps])
    np.testing.assert_array_equal(np.stack(rows["dofs"].to_numpy()), [g.dofs for g in plan.grasps])
    starts = np.stack(rows["start_pose"].to_numpy()).reshape(-1, 4, 4)
    np.testing.assert_array_equal(starts, [g.start_pose for g in plan.grasps])
    assert list(rows["refined"]) == [g.refined for g in plan.grasps]
    preshapes = np.stack(rows["preshape"].to_numpy())
    np.testing.assert_array_equal(preshapes, [g.preshape for g in plan.grasps])
    # The two columns are where a grasp starts: re-simulating from them gives the row again.
    first = sg.simulate_grasp(sg.Hand.barrett(), sg.load_mesh(path), starts[0], dofs=preshapes[0])
    np.testing.assert_allclose(first.pose, poses[0])
    assert first.epsilon == pytest.approx(rows["epsilon"].iloc[0], rel=1e-6)
    joints = [[g.joints[k] for k in row["joint_names"]] for g in plan.grasps]
    np.testing.assert_array_equal(np.stack(rows["joints"].to_numpy()), joints)
    assert list(row["dof_names"]) == sg.Hand.barrett().dof_names
    assert rows["level"].isna().all() and rows["held"].isna().all()  # uniform, not validated
    saved = sg.load_plan(out / row["plan_file"])
    np.testing.assert_array_equal([g.epsilon for g in saved.grasps], rows["epsilon"])
    assert row["best_epsilon"] == rows["epsilon"].max()


def test_a_crashed_worker_is_a_failed_row(tmp_path, samples):
    def kill_flask(p):
        if p.kind == "start" and p.entry.object_id == "flask":
            os.kill(p.worker, signal.SIGKILL)

    out = tmp_path / "out"
    result = sg.plan_dataset(samples, out=out, workers=1, progress=kill_flask, **FAST)
    assert (result.ok, result.failed, result.planned) == (3, 1, 4)
    objects = read(out, "objects").set_index("object_id")
    assert objects.loc["flask", "status"] == "failed"
    assert "worker crashed" in objects.loc["flask", "error"]
    assert "SIGKILL" in objects.loc["flask", "error"]
    assert (objects.drop("flask")["status"] == "ok").all()
    again = sg.plan_dataset(samples, out=out, workers=1, **FAST)  # failures stay failures ...
    assert (again.planned, again.failed) == (0, 1)
    retried = sg.plan_dataset(samples, out=out, workers=1, retry_failed=True, **FAST)
    assert (retried.planned, retried.ok, retried.failed) == (1, 4, 0)  # ... unless retried


def committed(out: Path) -> list[Path]:
    parts = out / "parts"
    return sorted(parts.glob("*.object.parquet")) if parts.is_dir() else []


def outlives(pid: int, seconds: float) -> bool:
    """Whether process ``pid`` is still running (not gone, not a zombie) after ``seconds``."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            return False
        if state == "Z":
            return False
        time.sleep(0.1)
    return True


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads process states in /proc")
def test_killed_batch_resumes_to_the_rows_of_an_uninterrupted_one(tmp_path, samples):
    mesh_list = write_list(tmp_path / "meshes.txt", samples)
    out, reference = tmp_path / "out", tmp_path / "reference"
    cmd = [sys.executable, "-m", "sqgrasp_rs.cli", "batch", str(mesh_list), "--out", str(out)]
    cmd += ["--workers", "1", *FAST_ARGS]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    batch = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 300
    while not committed(out) and batch.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    batch.send_signal(signal.SIGKILL)  # the parent only: its worker must not outlive it
    batch.communicate(timeout=60)
    done_before = committed(out)
    assert 1 <= len(done_before) < len(samples), "the batch was not killed part-way"
    assert not (out / "objects.parquet").exists()
    worker = int(pq.read_table(done_before[0]).column("worker")[0].as_py().rsplit(":", 1)[1])
    assert outlives(worker, 30.0) is False  # the orphaned worker ends by itself
    rerun = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
    assert rerun.returncode == 0, rerun.stderr
    left = len(samples) - len(done_before)
    assert f"{left} planned now, {len(done_before)} already done" in rerun.stdout
    sg.plan_dataset(mesh_list, out=reference, workers=2, **FAST)
    got, want = read(out, "grasps"), read(reference, "grasps")
    assert not got.duplicated(GRASP_KEYS).any() and len(got) == len(want)
    assert got.drop(columns=LIST_COLUMNS).equals(want.drop(columns=LIST_COLUMNS))
    for column in LIST_COLUMNS:
        np.testing.assert_array_equal(np.stack(got[column]), np.stack(want[column]))
    objects = read(out, "objects")
    assert sorted(objects.object_id) == sorted(read(reference, "objects").object_id)
    assert (objects.status == "ok").all()
    stamps = {p: p.stat().st_mtime_ns for p in committed(out)}
    finished = sg.plan_dataset(mesh_list, out=out, workers=1, **FAST)
    assert (finished.planned, finished.skipped, finished.grasps) == (0, 4, len(want))
    assert {p: p.stat().st_mtime_ns for p in committed(out)} == stamps
    assert read(out, "grasps").equals(got)


def test_every_hand_is_planned_and_options_are_part_of_an_entry(tmp_path, samples):
    spec = Path(sg.hand.__file__).parent / "hands" / "barrett_bh8_280.toml"
    both = sg.plan_dataset(samples[1], hands=["barrett", str(spec)], out=tmp_path / "two", **FAST)
    assert (both.entries, both.ok) == (2, 2)
    grasps = read(tmp_path / "two", "grasps")
    by_hand = [g.drop(columns=["hand", *LIST_COLUMNS]) for _, g in grasps.groupby("hand")]
    assert len(by_hand) == 2 and by_hand[0].reset_index(drop=True).equals(
        by_hand[1].reset_index(drop=True)
    )  # the shipped spec is the Barrett: the same grasps under both names
    if importlib.util.find_spec("duckdb"):  # the tables' other readers, where installed
        import duckdb

        sql = f"select count(*) from '{tmp_path / 'two' / 'grasps.parquet'}'"
        assert duckdb.sql(sql).fetchall() == [(len(grasps),)]
    if importlib.util.find_spec("polars"):
        import polars

        assert polars.read_parquet(tmp_path / "two" / "objects.parquet").height == 2
    out = tmp_path / "out"
    first = sg.plan_dataset(samples[:1], out=out, workers=1, **FAST)
    other = sg.plan_dataset(samples[:1], out=out, workers=1, **dict(FAST, spacing=0.07))
    assert first.planned == other.planned == 1  # other options: planned again ...
    same = sg.plan_dataset(samples[:1], out=out, workers=1, **dict(FAST, n=6))
    assert same.planned == 0  # ... the defaults written out: the same entry
    objects = read(out, "objects")
    assert len(objects) == 1 and '"spacing": 0.06' in objects.options_json[0]
    with pytest.raises(sg.InputError, match="no_such_option"):
        sg.plan_dataset(samples, out=out, no_such_option=1)
    with pytest.raises(sg.InputError, match="backend"):
        sg.plan_dataset(samples, out=out, backend="spark")
    with pytest.raises(sg.InputError, match="no such folder"):
        sg.plan_dataset(tmp_path / "nowhere", out=out)


def test_ray_backend_gives_the_rows_of_the_local_backend(tmp_path, samples, monkeypatch):
    # Ray started here serves on 127.0.0.1 only (set before Ray is imported).
    monkeypatch.setenv(sg.dataset.RAY_LOCAL_ONLY_ENV, "0")
    ray = pytest.importorskip("ray")
    chosen = samples[:3]
    local = sg.plan_dataset(chosen, out=tmp_path / "local", workers=2, n=2, spacing=0.06)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        assert ray.util.get_node_ip_address() == "127.0.0.1"
        remote = sg.plan_dataset(
            chosen, out=tmp_path / "ray", backend="ray", timeout=300, n=2, spacing=0.06
        )
    finally:
        ray.shutdown()
    assert (remote.ok, remote.grasps) == (3, local.grasps) and local.grasps > 0
    got, want = read(tmp_path / "ray", "grasps"), read(tmp_path / "local", "grasps")
    assert got.drop(columns=LIST_COLUMNS).equals(want.drop(columns=LIST_COLUMNS))
    for column in LIST_COLUMNS:
        np.testing.assert_array_equal(np.stack(got[column]), np.stack(want[column]))
    assert got.level.notna().all()  # tree plans: every grasp knows its level and node


def test_a_resumed_batch_clears_the_temporary_files_of_a_killed_one(tmp_path):
    """A killed batch leaves temporary files beside its parts and plans (the names of this
    release's atomic writes and of the releases before); taking the output folder removes
    them and nothing else."""
    from sqgrasp_rs.dataset import _Store

    store = _Store(tmp_path)
    for folder in (store.parts, store.plans):
        folder.mkdir(parents=True)
        (folder / ".a.grasps.parquet.x1y2.tmp").write_bytes(b"partial")
        (folder / ".tmp-k3j4.npz").write_bytes(b"partial")
        (folder / "kept.parquet").write_bytes(b"committed")
    with store.locked():
        pass
    for folder in (store.parts, store.plans):
        assert sorted(p.name for p in folder.iterdir()) == ["kept.parquet"]


def test_an_option_added_later_stays_out_of_the_key_while_unset():
    """validate_best, unset, leaves an entry's options (and key) as they were before it
    existed; set, it is part of them."""
    from sqgrasp_rs.dataset import _canonical_options

    _, plain, plain_hash = _canonical_options({}, "auto")
    _, none, none_hash = _canonical_options({"validate_best": None}, "auto")
    _, three, three_hash = _canonical_options({"validate_best": 3}, "auto")
    assert plain == none and plain_hash == none_hash and "validate_best" not in plain
    assert '"validate_best": 3' in three and three_hash != plain_hash


def test_a_time_limit_of_inf_or_1e300_is_no_overflow_and_nan_or_negative_is_refused(
    tmp_path, samples, capsys
):
    """inf (and 0) mean no limit, 1e300 s is a limit no object reaches; they raised an
    OverflowError from the workers' wait once the pool had started. NaN and -5 meant no limit
    on the command line; now they are refused before anything is written."""
    one = samples[1:2]
    argv = ["batch", str(one[0]), "--workers", "1", *FAST_ARGS]
    assert main([*argv, "--out", str(tmp_path / "inf"), "--timeout", "inf"]) == 0
    assert "1 entries: 1 ok" in capsys.readouterr().out
    assert read(tmp_path / "inf", "objects").timeout.isna().all()  # no limit
    huge = sg.plan_dataset(one, out=tmp_path / "huge", workers=1, timeout=1e300, **FAST)
    assert huge.ok == 1 and list(read(tmp_path / "huge", "objects").timeout) == [1e300]
    zero = sg.plan_dataset(one, out=tmp_path / "zero", workers=1, timeout=0, **FAST)
    assert zero.ok == 1 and read(tmp_path / "zero", "objects").timeout.isna().all()
    for bad in ("nan", "-5"):
        assert main([*argv, "--out", str(tmp_path / bad), "--timeout", bad]) == 2
        assert "timeout must be seconds >= 0" in capsys.readouterr().err
        with pytest.raises(sg.InputError, match="timeout must be"):
            sg.plan_dataset(one, out=tmp_path / bad, timeout=float(bad))
        assert not (tmp_path / bad).exists()


def test_object_ids_are_unique_when_suffixes_make_names_alike(tmp_path):
    """x.obj and x.stl clash as "x" and take their suffixes; x.obj.stl was then "x.obj" too
    (two meshes, one id in the tables). Ids stay bare where nothing clashes, and a rerun
    gives the same ones."""
    files = {"x.obj": "bottle", "x.stl": "mug", "x.obj.stl": "flask", "y.ply": "hourglass"}
    dup = tmp_path / "dup"
    dup.mkdir()
    for file, name in files.items():
        sg.sample_object(name).export(dup / file)
    out = tmp_path / "out"
    result = sg.plan_dataset(dup, out=out, workers=2, **FAST)
    assert (result.entries, result.ok) == (4, 4)
    objects = read(out, "objects")
    ids = dict(zip(objects.path, objects.object_id, strict=True))
    want = {"x.obj": "x.obj", "x.stl": "x.stl", "x.obj.stl": "x.obj.stl", "y.ply": "y"}
    assert ids == {str(dup / file): oid for file, oid in want.items()}
    assert set(read(out, "grasps").object_id) == set(want.values())
    again = sg.plan_dataset(dup, out=out, workers=2, **FAST)
    assert again.planned == 0 and read(out, "objects").equals(objects)


def test_units_and_hands_are_checked_before_anything_is_written(tmp_path, samples, capsys):
    """A bad units and a hand file that is no hand made every entry a failed row (committed,
    and the command line exited 0); now they are refused at once and nothing is written."""
    malformed = tmp_path / "badhand.toml"
    malformed.write_text("[[[ not toml")
    notes = tmp_path / "notes.txt"
    notes.write_text("not a hand")
    out = tmp_path / "out"
    with pytest.raises(sg.InputError, match="units must be 'auto' or one of"):
        sg.plan_dataset(samples, out=out, units="furlong")
    with pytest.raises(sg.HandError, match="malformed TOML"):
        sg.plan_dataset(samples, hands=["barrett", str(malformed)], out=out)
    with pytest.raises(sg.HandError, match="not a shipped hand"):
        sg.plan_dataset(samples, hands=str(notes), out=out)
    assert main(["batch", str(samples[0]), "--out", str(out), "--units", "furlong"]) == 2
    assert "units must be" in capsys.readouterr().err
    assert not out.exists()


def test_out_must_be_a_folder_and_not_empty(tmp_path, samples, capsys, monkeypatch):
    """An existing file as out (or a folder under one) raised FileExistsError or
    NotADirectoryError from the API, and out="" wrote into the current folder."""
    a_file = tmp_path / "afile"
    a_file.write_text("x")
    monkeypatch.chdir(tmp_path)
    cases = {
        a_file: f"{a_file}: exists and is not a directory",
        a_file / "sub": f"{a_file / 'sub'}: {a_file} exists and is not a directory",
        "": 'out must name a folder, got ""',
    }
    for out, message in cases.items():
        with pytest.raises(sg.InputError) as raised:
            sg.plan_dataset(samples, out=out)
        assert str(raised.value) == message
        assert main(["batch", str(samples[0]), "--out", str(out)]) == 2
        assert capsys.readouterr().err == f"sqgrasp: error: {message}\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_a_hand_named_twice_is_planned_once_under_its_first_name(tmp_path, samples):
    """ "barrett" and "barrett_bh8_280" are one shipped hand: it was planned twice. Two
    copies of one spec in two folders share their entries' key: they were planned twice too,
    and both rows and every grasp written twice."""
    out = tmp_path / "out"
    hands = ["barrett", "barrett_bh8_280", "barrett"]
    result = sg.plan_dataset(samples[1], hands=hands, out=out, workers=1, **FAST)
    assert (result.entries, result.ok) == (1, 1)
    assert list(read(out, "objects").hand) == ["barrett"]
    shipped = Path(sg.hand.__file__).parent / "hands"
    copies = []
    for folder in ("ha", "hb"):
        (tmp_path / folder).mkdir()
        for name in ("franka_hand.toml", "franka_hand.urdf"):
            (tmp_path / folder / name).write_bytes((shipped / name).read_bytes())
        copies.append(str(tmp_path / folder / "franka_hand.toml"))
    result = sg.plan_dataset(samples[1], hands=copies, out=tmp_path / "copies", workers=1, **FAST)
    assert (result.entries, result.ok) == (1, 1)
    assert list(read(tmp_path / "copies", "objects").hand) == [copies[0]]
    grasps = read(tmp_path / "copies", "grasps")
    assert not grasps.duplicated(GRASP_KEYS).any() and len(grasps) == result.grasps


def _same_tables(a: Path, b: Path) -> None:
    got, want = read(a, "grasps"), read(b, "grasps")
    assert got.drop(columns=LIST_COLUMNS).equals(want.drop(columns=LIST_COLUMNS))
    for column in LIST_COLUMNS:
        np.testing.assert_array_equal(np.stack(got[column]), np.stack(want[column]))
    keep = ["object_id", "path", "status", "grasps", "best_epsilon", "plan_file"]
    assert read(a, "objects")[keep].equals(read(b, "objects")[keep])


def test_a_damaged_committed_entry_is_planned_again(tmp_path, samples):
    """A committed entry whose grasps part is garbage or gone, or whose plan file is gone,
    is planned again with a warning. It was taken as done: garbage stopped every rerun with
    pyarrow's ArrowInvalid in the compaction, a deleted part with FileNotFoundError, and a
    deleted plan left objects.plan_file naming nothing; retry_failed could not mend them."""
    out, reference = tmp_path / "out", tmp_path / "reference"
    sg.plan_dataset(samples, out=out, workers=1, **FAST)
    sg.plan_dataset(samples, out=reference, workers=1, **FAST)
    objects = read(out, "objects")
    garbage, gone = (
        out / "parts" / f"{Path(f).stem}.grasps.parquet" for f in objects.plan_file[:2]
    )
    no_plan = out / objects.plan_file[2]
    garbage.write_bytes(b"garbage")
    gone.unlink()
    no_plan.unlink()
    with pytest.warns(UserWarning, match="damaged") as caught:
        again = sg.plan_dataset(samples, out=out, workers=1, **FAST)
    damaged = sorted(str(w.message).split(" [")[0] for w in caught)
    assert damaged == sorted(objects.path[:3])
    assert {w.filename for w in caught} == {__file__}  # the caller's line, not the package's
    assert (again.planned, again.skipped, again.ok) == (3, len(samples) - 3, len(samples))
    assert garbage.stat().st_size > 7 and gone.is_file() and no_plan.is_file()
    _same_tables(out, reference)


def test_a_file_with_the_bytes_of_another_is_planned_once_and_said(tmp_path, samples):
    """A second path holding the same bytes is planned once, under the first path, and the
    result and a warning say so (it had no row and no word)."""
    folder = tmp_path / "meshes"
    (folder / "a").mkdir(parents=True)
    (folder / "b").mkdir()
    first, second = folder / "a" / samples[1].name, folder / "b" / samples[1].name
    first.write_bytes(samples[1].read_bytes())
    second.write_bytes(samples[1].read_bytes())
    (folder / "a" / samples[0].name).write_bytes(samples[0].read_bytes())
    with pytest.warns(UserWarning, match="the same bytes as") as caught:
        result = sg.plan_dataset(folder, out=tmp_path / "out", workers=1, **FAST)
    assert len(caught) == 1 and str(second) in str(caught[0].message)
    assert result.same_files == [(str(second), str(first))]
    assert result.entries == 2 and f"same     {second}: the bytes of {first}" in result.summary()
    assert sorted(read(tmp_path / "out", "objects").path) == sorted(
        [str(first), str(folder / "a" / samples[0].name)]
    )
