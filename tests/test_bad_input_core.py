"""Bad arguments whose check belongs in the Rust core (option structs' checks, #[pyfunction]
argument conversion, the core's sample caps): each must raise the package's InputError with a
one-line message. Calls that today allocate without bound run in a child process under a
memory limit, so that a failure is a failed test rather than a dead test run."""

from __future__ import annotations

import functools
import os
import resource
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import sqgrasp_rs as sg

NAN, INF = float("nan"), float("inf")
PYTHON_DIR = Path(sg.__file__).resolve().parents[1]


@functools.cache
def _sphere() -> sg.Superquadric:
    return sg.Superquadric((0.05, 0.05, 0.05), (1.0, 1.0))


CASES = {
    # Superquadric methods on points that are not finite (they return finite values today)
    **{
        f"Superquadric.{m} {label} point": (
            lambda m=m, p=p: getattr(_sphere(), m)(np.array([[p, 0.0, 0.0]]))
        )
        for m in ("inside_outside", "radial_distance", "normals", "project")
        for label, p in (("NaN", NAN), ("inf", INF))
    },
    # integers the bindings take as unsigned (OverflowError today)
    "Superquadric.tessellate(-1)": lambda: _sphere().tessellate(-1),
    "FitOptions max_points=-1": lambda: sg.FitOptions(max_points=-1),
    "FitOptions max_points=2**70": lambda: sg.FitOptions(max_points=2**70),
    # numbers of the wrong type (TypeError today)
    "PlanOptions spacing='a'": lambda: sg.PlanOptions(spacing="a"),
    "DecomposeOptions split_threshold='a'": lambda: sg.DecomposeOptions(split_threshold="a"),
    "SimulateOptions friction='a'": lambda: sg.SimulateOptions(friction="a"),
    "ShakeOptions solver=5": lambda: sg.validate.ShakeOptions(solver=5),
    # a plan's shake test takes the plan's friction, so a friction of its own is refused
    "PlanOptions shake friction": lambda: sg.PlanOptions(
        shake=sg.validate.ShakeOptions(friction=0.5)
    ),
    # the shake mass in PlanOptions (ShakeOptions refuses it; PlanOptions accepts it today)
    "PlanOptions mass=-1": lambda: sg.PlanOptions(mass=-1.0),
    "PlanOptions mass=NaN": lambda: sg.PlanOptions(mass=NAN),
    "PlanOptions mass=inf": lambda: sg.PlanOptions(mass=INF),
    # shake-test values that made rapier panic (NaN motor constraints) or ran without end
    **{
        f"ShakeOptions {k}={v!r}": (lambda k=k, v=v: sg.validate.ShakeOptions(**{k: v}))
        for k, v in (
            ("mass", 1e200),
            ("mass", 1e-200),
            ("gravity", (0.0, 0.0, 1e300)),
            ("shake_amplitude", 1e300),
            ("shake_rotation", 1e300),
            ("shake_frequency", 1e-9),
            ("timestep", 1e-7),
            ("squeeze_time", 1e4),
            ("gravity_time", 1e300),
            ("solver", {"contact_damping_ratio": 1e300}),
            ("solver", {"link_density": 1e-300}),
        )
    },
    "ShakeOptions over a million steps": lambda: sg.validate.ShakeOptions(
        timestep=1e-5, squeeze_time=30.0
    ),
    "PlanOptions mass=1e200": lambda: sg.PlanOptions(mass=1e200),
    # thresholds (already checked in the core: regression cases)
    "PlanOptions threshold=-1": lambda: sg.PlanOptions(threshold=-1.0),
    "PlanOptions threshold=2": lambda: sg.PlanOptions(threshold=2.0),
    "PlanOptions threshold=NaN": lambda: sg.PlanOptions(threshold=NAN),
    # sample_surface's arguments (numpy errors today)
    "sample_surface seed=-1": lambda: sg.sample_surface(sg.sample_object("bottle"), seed=-1),
    "sample_surface count=2**70": lambda: sg.sample_surface(
        sg.sample_object("bottle"), count=2**70
    ),
}


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_bad_argument_is_an_input_error(case):
    with pytest.raises(sg.InputError) as err:
        CASES[case]()
    assert str(err.value) and "\n" not in str(err.value)


def test_spread_beyond_the_joint_limit_is_refused_when_planning():
    # PlanOptions cannot know the hand; the plan checks the spread against its joint limit.
    with pytest.raises(sg.InputError, match="spread = 100 is outside its range"):
        sg.plan_grasps(sg.sample_object("bottle"), spread=100.0)


#: Calls that must hit a sample cap (an InputError) instead of allocating gigabytes,
#: aborting the interpreter (sample_surface at 10**7 today) or running for minutes.
CAPPED = {
    "sample_surface count=10**7": "sg.sample_surface(sg.sample_object('bottle'), count=10**7)",
    "uniform plan spacing=1e-4": (
        "sg.plan_grasps(sg.sample_object('bottle'), strategy='uniform', spacing=1e-4)"
    ),
    "Superquadric.sample_surface(1e-5)": (
        "sg.Superquadric((0.05, 0.05, 0.05), (1, 1)).sample_surface(1e-5)"
    ),
}


def _memory_limit() -> None:
    limit = 4 * 2**30  # 4 GiB of address space: a cap check needs far less
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))


@pytest.mark.parametrize("case", list(CAPPED), ids=list(CAPPED))
def test_huge_sample_counts_hit_the_cap(case):
    script = textwrap.dedent(
        f"""
        import sqgrasp_rs as sg
        try:
            {CAPPED[case]}
        except sg.InputError as exc:
            print("InputError:", exc)
        """
    )
    env = dict(os.environ, PYTHONPATH=str(PYTHON_DIR), RAYON_NUM_THREADS="2")
    try:
        run = subprocess.run(
            [sys.executable, "-c", script],
            env=env,
            capture_output=True,
            text=True,
            timeout=120,
            preexec_fn=_memory_limit,
        )
    except subprocess.TimeoutExpired:
        pytest.fail(f"{case}: still running after 120 s (no sample cap)")
    assert run.returncode == 0, run.stderr[-2000:]
    lines = run.stdout.splitlines()
    assert len(lines) == 1 and lines[0].startswith("InputError: "), run.stdout + run.stderr
