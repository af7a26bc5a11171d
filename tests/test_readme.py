"""The README's API tour runs as written against the installed package.

Its code blocks use a few names a reader supplies (a mesh file, a palm pose, contact points, a
hand's files); the test provides them before the block that first uses each, then runs the
blocks in order in one namespace, as a reader pasting them would."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np
import pytest

import sqgrasp_rs as sg
from conftest import palm_down

README = Path(__file__).resolve().parents[1] / "README.md"
HANDS = Path(sg.__file__).parent / "hands"
#: Text changed before running, each required to be in the tour: the shake tests of every
#: returned grasp take about a minute on a six-leaf tree's plan, so the tour's validated plan
#: is planned on a one-node tree (the same call otherwise).
SHORTER = (("sg.plan_grasps(mesh, validate=True)", "sg.plan_grasps(mesh, validate=True, n=1)"),)


def tour_blocks() -> list[str]:
    """The Python code blocks of the README's "API tour" section, in order."""
    text = README.read_text(encoding="utf-8")
    start = text.index("## API tour")
    end = text.index("\n## ", start + 1)
    blocks = re.findall(r"```python\n(.*?)```", text[start:end], flags=re.S)
    for old, new in SHORTER:
        assert sum(old in b for b in blocks) == 1, f"the tour no longer has {old!r}"
        blocks = [b.replace(old, new) for b in blocks]
    return blocks


def reader_files(folder: Path) -> None:
    """The files the tour names: a mug mesh and a hand's URDF and spec (and a gripper's URDF
    without one), copied from what the package ships."""
    sg.sample_object("mug").export(folder / "mug.obj")
    shutil.copy(HANDS / "barrett_bh8_280.urdf", folder / "hand.urdf")
    shutil.copy(HANDS / "barrett_bh8_280.toml", folder / "hand.toml")
    shutil.copy(HANDS / "franka_hand.urdf", folder / "gripper.urdf")


def reader_names(ns: dict, block: str) -> None:
    """Defines, before a block, the names it uses that no earlier block defined."""
    if "contact_points" in block and "contact_points" not in ns:
        grasp = sg.simulate_grasp(sg.Hand.barrett(), ns["mesh"], palm_down(0.2))
        assert len(grasp.contact_points) >= 2, "the reader's grasp must touch the mug"
        ns["contact_points"], ns["contact_normals"] = grasp.contact_points, grasp.contact_normals
    if re.search(r"\bpose\b", block) and "pose" not in ns:
        ns["pose"] = palm_down(0.2)
    if "plan.grasps" in block and "plan" not in ns:
        ns["plan"] = sg.plan_grasps(ns["mesh"], n=2, refine=0)


def test_the_api_tour_runs(tmp_path, monkeypatch):
    blocks = tour_blocks()
    assert len(blocks) >= 4, "the tour's code blocks were not found"
    reader_files(tmp_path)
    monkeypatch.chdir(tmp_path)
    ns: dict = {}
    for i, block in enumerate(blocks):
        reader_names(ns, block)
        try:
            exec(compile(block, f"README API tour, block {i + 1}", "exec"), ns)
        except Exception as exc:  # name the block and line in the failure
            pytest.fail(f"README API tour block {i + 1}: {type(exc).__name__}: {exc}")
    # What the tour says it made, checked on what it made.
    assert isinstance(ns["tree"], sg.DecompositionTree) and ns["tree"].n == 6
    assert isinstance(ns["plan"], sg.GraspPlan) and ns["plan"].grasps
    assert all(g.validation is not None for g in ns["plan"].grasps)
    assert ns["hand"].dof_names == ["spread", "f1", "f2", "f3"]  # as the tour's comment says
    assert ns["custom"].dof_names == ns["hand"].dof_names  # the Barrett's files, loaded again
    assert len(ns["gripper"].dof_names) == 1 and ns["franka"].name
    assert (tmp_path / "tree.json").is_file() and (tmp_path / "grasps.npz").is_file()
    assert np.isfinite(ns["q"].epsilon)
