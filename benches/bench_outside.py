"""How far decomposition nodes reach outside the object: the paper's one-sided fits
(``two_sided=False``) against the two-sided fits (the default), in one run.

For every watertight object (the shipped samples and the watertight meshes under ``--meshes``):
5000 even surface points, a tree with n = 6, every node's superquadric sampled about 3 mm apart
(``sq.sample_surface(0.003)``), and trimesh's signed distance of each sample to the mesh. A sample
is *outside* when it lies more than 5 mm outside the mesh. Reported per object and fit: the
outside share over all nodes, over the leaves, the worst node, the mean radial error of cut(n),
and the tree time (best of ``--repeat``). Run:

    python benches/bench_outside.py [--meshes DIR] [--repeat 3] [--surface-weight λ]
        [--internal-surface-weight λ] [--max-regions M]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

import sqgrasp_rs as sg
from objects import DEFAULT_MESHES, objects

# The measure: samples about 3 mm apart, outside by more than 5 mm.
SAMPLE_SPACING = 0.003
OUTSIDE_MARGIN = 0.005
TREE_POINTS = 5000
LEAVES = 6


@dataclass
class Outside:
    """Outside samples / samples, pooled over all nodes and over the leaves, and the worst node."""

    all_out: int = 0
    all_total: int = 0
    leaf_out: int = 0
    leaf_total: int = 0
    worst: float = 0.0

    def add(self, out: int, total: int, leaf: bool) -> None:
        self.all_out += out
        self.all_total += total
        if leaf:
            self.leaf_out += out
            self.leaf_total += total
        self.worst = max(self.worst, out / max(total, 1))

    @property
    def share(self) -> float:
        return self.all_out / max(self.all_total, 1)

    @property
    def leaf_share(self) -> float:
        return self.leaf_out / max(self.leaf_total, 1)


def outside_counts(mesh: trimesh.Trimesh, sq: sg.Superquadric) -> tuple[int, int]:
    """(samples more than 5 mm outside ``mesh``, samples) of the superquadric's surface."""
    samples, _ = sq.sample_surface(SAMPLE_SPACING)
    depth = trimesh.proximity.ProximityQuery(mesh).signed_distance(samples)  # positive inside
    return int(np.count_nonzero(depth < -OUTSIDE_MARGIN)), len(samples)


def measure(mesh: trimesh.Trimesh, tree: sg.DecompositionTree) -> Outside:
    result = Outside()
    for node in tree.nodes:
        out, total = outside_counts(mesh, node.superquadric)
        result.add(out, total, node.is_leaf)
    return result


def timed_tree(
    points: np.ndarray,
    two_sided: bool,
    repeat: int,
    weight: float | None = None,
    max_regions: int | None = None,
    internal_weight: float | None = None,
) -> tuple[sg.DecompositionTree, float]:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", sg.DecompositionWarning)
            tree = sg.decompose(
                points,
                n=LEAVES,
                seed=0,
                two_sided=two_sided,
                surface_weight=weight if two_sided else None,  # the paper's fit has no λ
                internal_surface_weight=internal_weight if two_sided else None,
                max_regions=max_regions,
            )
        best = min(best, time.perf_counter() - t0)
    return tree, best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--meshes", type=Path, default=DEFAULT_MESHES)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--surface-weight", type=float, default=None, help="λ (default: core's)")
    parser.add_argument(
        "--internal-surface-weight",
        type=float,
        default=None,
        help="λ of the internal nodes (default: core's; = --surface-weight: no refit)",
    )
    parser.add_argument("--only", default="", help="objects whose name contains this")
    parser.add_argument(
        "--max-regions", type=int, default=None, help="split cap (default: the core's)"
    )
    args = parser.parse_args()
    print(
        f"# {platform.machine()}, {os.cpu_count()} cores; n = {LEAVES}, {TREE_POINTS} points; "
        f"share of node surface > {1e3 * OUTSIDE_MARGIN:.0f} mm outside the mesh "
        f"(paper's fit → two-sided fit); split cap {args.max_regions or 'the core default'}"
    )
    print("| object | all nodes | leaves | worst node | cut(n) radial error | tree time |")
    print("|---|---|---|---|---|---|")
    totals = {False: Outside(), True: Outside()}
    worst: dict[bool, list[float]] = {False: [], True: []}
    errors: dict[bool, list[float]] = {False: [], True: []}
    times: dict[bool, list[float]] = {False: [], True: []}
    for name, mesh in objects(args.meshes):
        if not mesh.is_watertight or args.only not in name:
            continue
        points, _ = sg.sample_surface(mesh, count=TREE_POINTS, seed=0)
        row = {}
        for two_sided in (False, True):
            tree, seconds = timed_tree(
                points,
                two_sided,
                args.repeat,
                args.surface_weight,
                args.max_regions,
                args.internal_surface_weight,
            )
            out = measure(mesh, tree)
            row[two_sided] = (out, tree.cut_error(tree.n), seconds)
            for attr in ("all_out", "all_total", "leaf_out", "leaf_total"):
                setattr(
                    totals[two_sided], attr, getattr(totals[two_sided], attr) + getattr(out, attr)
                )
            worst[two_sided].append(out.worst)
            errors[two_sided].append(tree.cut_error(tree.n))
            times[two_sided].append(seconds)
        (a, ea, ta), (b, eb, tb) = row[False], row[True]
        print(
            f"| {name} | {100 * a.share:.1f} → {100 * b.share:.1f} % "
            f"| {100 * a.leaf_share:.1f} → {100 * b.leaf_share:.1f} % "
            f"| {100 * a.worst:.1f} → {100 * b.worst:.1f} % "
            f"| {1e3 * ea:.2f} → {1e3 * eb:.2f} mm | {1e3 * ta:.0f} → {1e3 * tb:.0f} ms |"
        )
    a, b = totals[False], totals[True]
    ratio = np.mean(errors[True]) / np.mean(errors[False])
    print(
        f"| **all (pooled)** | {100 * a.share:.1f} → {100 * b.share:.1f} % "
        f"| {100 * a.leaf_share:.1f} → {100 * b.leaf_share:.1f} % "
        f"| median {100 * np.median(worst[False]):.1f} → {100 * np.median(worst[True]):.1f} %, "
        f"max {100 * max(worst[False]):.1f} → {100 * max(worst[True]):.1f} % "
        f"| mean {1e3 * np.mean(errors[False]):.2f} → {1e3 * np.mean(errors[True]):.2f} mm "
        f"(×{ratio:.3f}) "
        f"| median {1e3 * np.median(times[False]):.0f} → {1e3 * np.median(times[True]):.0f} ms, "
        f"max {1e3 * max(times[False]):.0f} → {1e3 * max(times[True]):.0f} ms |"
    )


if __name__ == "__main__":
    main()
