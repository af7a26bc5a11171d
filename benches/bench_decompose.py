"""Time per decomposition tree (n = 6, 5000 surface points; the default two-sided fits, or the
paper's with ``--one-sided``) over the shipped sample objects and the shared meshes, with the
error of each cut. Run:  python benches/bench_decompose.py [--meshes DIR] [--one-sided]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
import warnings
from pathlib import Path

import sqgrasp_rs as sg
from objects import DEFAULT_MESHES, objects


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--meshes", type=Path, default=DEFAULT_MESHES)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--one-sided", action="store_true", help="the paper's one-sided fits")
    args = parser.parse_args()
    fits = "one-sided (the paper's)" if args.one_sided else "two-sided (the default)"
    print(
        f"# {platform.machine()}, {os.cpu_count()} cores; n = 6, 5000 points, {fits} fits, "
        f"best of {args.repeat}"
    )
    print("| object | split regions | tree time | cut(1) error | cut(3) error | cut(6) error |")
    print("|---|---|---|---|---|---|")
    times = []
    for name, mesh in objects(args.meshes):
        points, _ = sg.sample_surface(mesh, count=5000, seed=0)
        best = float("inf")
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", sg.DecompositionWarning)
                tree = sg.decompose(points, n=6, seed=0, two_sided=not args.one_sided)
            best = min(best, time.perf_counter() - t0)
        times.append(best)
        errs = [1e3 * tree.cut_error(m) for m in (1, 3, 6)]
        print(
            f"| {name} | {tree.split_regions} | {1e3 * best:.0f} ms | "
            + " | ".join(f"{e:.2f} mm" for e in errs)
            + " |"
        )
    times.sort()
    print(
        f"\nmedian {1e3 * times[len(times) // 2]:.0f} ms, worst {1e3 * times[-1]:.0f} ms per tree"
    )


if __name__ == "__main__":
    main()
