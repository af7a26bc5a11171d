"""Ctrl-C while the package imports its dependencies.

Some dependencies guard optional imports with ``except BaseException``, which swallows the
``KeyboardInterrupt`` of a Ctrl-C that lands inside them: the program then runs on as if nothing
happened. :func:`deferred_sigint` holds SIGINT for the length of the package's own imports
instead: a library user gets the ``KeyboardInterrupt`` as soon as the imports are done; the
``sqgrasp`` command line prints "interrupted" and exits with status 130 at once.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from types import FrameType

#: Exit status of a command stopped by Ctrl-C (128 + SIGINT), as shells report it.
INTERRUPTED_STATUS = 130


def interrupted_exit() -> None:
    """Print the one line of an interrupted command and leave at once with status 130 (no
    cleanup handler can swallow it)."""
    try:
        sys.stderr.write("interrupted\n")
        sys.stderr.flush()
    finally:
        os._exit(INTERRUPTED_STATUS)


def is_cli_process() -> bool:
    """Whether this interpreter runs the ``sqgrasp`` command (the console script or
    ``python -m sqgrasp_rs.cli``)."""
    if Path(sys.argv[0] if sys.argv else "").stem == "sqgrasp":
        return True
    argv = list(getattr(sys, "orig_argv", ()))
    return any(argv[i : i + 2] == ["-m", "sqgrasp_rs.cli"] for i in range(len(argv)))


@contextmanager
def deferred_sigint() -> Iterator[None]:
    """Hold Ctrl-C during the block: on the command line it ends the process with status 130
    right away; otherwise ``KeyboardInterrupt`` is raised when the block ends. A no-op outside
    the main thread or when SIGINT has a handler other than Python's default."""
    if (
        threading.current_thread() is not threading.main_thread()
        or signal.getsignal(signal.SIGINT) is not signal.default_int_handler
    ):
        yield
        return
    cli = is_cli_process()
    caught: list[int] = []

    def hold(signum: int, frame: FrameType | None) -> None:
        if cli:
            interrupted_exit()
        caught.append(signum)

    signal.signal(signal.SIGINT, hold)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if caught:
        raise KeyboardInterrupt
