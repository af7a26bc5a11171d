"""Ctrl-C reaches the long core calls: SIGINT to a child in the middle of each one stops it with
KeyboardInterrupt, long before the call would have finished (each takes 8 s to minutes
uninterrupted), and the child never reaches the line after the call."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest

SETUP = {
    "scene build on 1.3 M faces": (
        "import numpy as np, trimesh\n"
        "m = trimesh.creation.icosphere(subdivisions=8, radius=0.05)\n"
        "v = np.ascontiguousarray(m.vertices)\n"
        "f = np.ascontiguousarray(m.faces, dtype=np.int64)\n",
        "sg._core.Scene(v, f, True)",
    ),
    "sampling a million points": (
        "m = sg.sample_object('flask')\n",
        "sg.sample_surface(m, count=10**6)",
    ),
    "superquadric surface samples": (
        "import numpy as np\n"
        "s = sg.Superquadric(np.array([0.05, 0.05, 0.1]), np.array([1.0, 1.0]))\n",
        "for _ in range(50): s.sample_surface(1e-3)",
    ),
    "a plan at 4 mm spacing": (
        "m = sg.sample_object('flask')\nh = sg.Hand.barrett()\n",
        "sg.plan_grasps(m, h, spacing=0.004)",
    ),
    "a shake-test batch": (
        "m = sg.sample_object('flask')\nh = sg.Hand.barrett()\n"
        "p = sg.plan_grasps(m, h, strategy='greedy')\n"
        "batch = [g for g in p.grasps if g.epsilon > 0][:4] * 100\n",
        "sg.validate_grasps(h, m, batch)",
    ),
    "one shake test at a 10 µs step": (
        "m = sg.sample_object('flask')\nh = sg.Hand.barrett()\n"
        "p = sg.plan_grasps(m, h, strategy='greedy')\n"
        "g = max(p.grasps, key=lambda g: g.epsilon)\n",
        "sg.validate_grasp(h, m, g, timestep=1e-5)",
    ),
}

#: Generous: the point is that the call stops, not how fast this machine is.
EXIT_BOUND = 10.0


@pytest.mark.parametrize("case", sorted(SETUP))
def test_sigint_interrupts_a_long_core_call(case: str) -> None:
    setup, call = SETUP[case]
    code = (
        "import sqgrasp_rs as sg\n"
        f"{setup}"
        "print('ready', flush=True)\n"
        f"{call}\n"
        "print('finished', flush=True)\n"
    )
    child = subprocess.Popen(
        [sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        assert child.stdout is not None
        assert child.stdout.readline().strip() == "ready"
        time.sleep(1.0)
        sent = time.monotonic()
        child.send_signal(signal.SIGINT)
        out, err = child.communicate(timeout=60)
        elapsed = time.monotonic() - sent
    finally:
        if child.poll() is None:
            child.kill()
            child.communicate()
    assert "finished" not in out, f"{case} ran to completion: the interrupt was lost"
    assert child.returncode != 0
    assert err.strip().splitlines()[-1] == "KeyboardInterrupt", err[-2000:]
    assert elapsed < EXIT_BOUND, f"{case} took {elapsed:.1f} s to stop"


def test_a_call_after_an_interrupt_runs_normally() -> None:
    """The cancellation is cleared once the interrupted call has returned."""
    code = (
        "import signal, threading, os, numpy as np, sqgrasp_rs as sg\n"
        "m = sg.sample_object('flask')\n"
        "threading.Timer(1.0, lambda: os.kill(os.getpid(), signal.SIGINT)).start()\n"
        "try:\n"
        "    sg.sample_surface(m, count=10**6)\n"
        "except KeyboardInterrupt:\n"
        "    print('interrupted', flush=True)\n"
        "p, n = sg.sample_surface(m, count=2000)\n"
        "print(len(p), flush=True)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True
    ).stdout.split()
    assert out == ["interrupted", "2000"]
