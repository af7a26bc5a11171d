"""Fit benchmark: sqgrasp_rs against a hand-written scipy fitter on the same cost and points.

The scipy fitter is what a user would write: ``scipy.optimize.least_squares`` (trust region
reflective, bounded ε, numeric Jacobian) on the same radial residual with the same volume factor
and the same three principal-axis starts. Run:  python benches/bench_fit.py [--trials 40]
"""

from __future__ import annotations

import os

# One BLAS thread: idle OpenBLAS workers spinning after scipy calls would otherwise steal the
# cores from the Rust fit, and scipy's fitter gains nothing from them at this size.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import platform
import time

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

import sqgrasp_rs as sg


def random_pose(rng):
    pose = np.eye(4)
    pose[:3, :3] = Rotation.random(random_state=rng.integers(1 << 31)).as_matrix()
    pose[:3, 3] = rng.uniform(-0.5, 0.5, 3)
    return pose


def surface_error(fit, truth):
    on_truth, on_fit = truth.to_trimesh(64).vertices, fit.to_trimesh(64).vertices
    return (
        0.5
        * (fit.radial_distance(on_truth).mean() + truth.radial_distance(on_fit).mean())
        / (truth.scale.mean())
    )


def residual(x, pts):
    e1, e2 = x[0], x[1]
    a = np.exp(x[2:5])
    rot = Rotation.from_rotvec(x[5:8]).as_matrix()
    q = (pts - x[8:11]) @ rot
    q = np.where(np.abs(q) < 1e-12, 1e-12, q)
    lx, ly, lz = (np.log(np.abs(q[:, i])) - np.log(a[i]) for i in range(3))
    ln_g = np.logaddexp(2 / e2 * lx, 2 / e2 * ly)
    ln_f = np.logaddexp(e2 / e1 * ln_g, 2 / e1 * lz)
    d = np.linalg.norm(q, axis=1) * (1 - np.exp(-0.5 * e1 * ln_f))
    return d * np.prod(a) ** 0.25


def scipy_fit(pts):
    centre = pts.mean(axis=0)
    _, vecs = np.linalg.eigh(np.cov((pts - centre).T))
    vecs = vecs[:, ::-1]
    best = None
    for k in range(3):
        z, x_axis = vecs[:, k], vecs[:, (k + 1) % 3]
        frame = np.column_stack([x_axis, np.cross(z, x_axis), z])
        if np.linalg.det(frame) < 0:
            frame[:, 0] *= -1
        local = (pts - centre) @ frame
        half = np.maximum((local.max(0) - local.min(0)) / 2, 1e-4)
        x0 = np.concatenate(
            [[1.0, 1.0], np.log(half), Rotation.from_matrix(frame).as_rotvec(), centre]
        )
        lo = np.full(11, -np.inf)
        hi = np.full(11, np.inf)
        lo[:2], hi[:2] = 0.1, 1.9
        res = least_squares(residual, x0, args=(pts,), bounds=(lo, hi), method="trf")
        if best is None or res.cost < best.cost:
            best = res
    x = best.x
    pose = np.eye(4)
    pose[:3, :3] = Rotation.from_rotvec(x[5:8]).as_matrix()
    pose[:3, 3] = x[8:11]
    return sg.Superquadric(np.exp(x[2:5]), x[:2], pose)


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--trials", type=int, default=40)
    parser.add_argument("--points", type=int, default=1000)
    parser.add_argument("--repeat", type=int, default=3, help="time each fit as the best of N")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    rows = {"sqgrasp_rs": ([], []), "scipy least_squares": ([], [])}
    for _ in range(args.trials):
        truth = sg.Superquadric(
            rng.uniform(0.02, 0.3, 3), rng.uniform(0.1, 1.9, 2), random_pose(rng)
        )
        dense = truth.to_trimesh(96).vertices
        pts = dense[rng.integers(0, len(dense), args.points)]
        pts = pts + rng.normal(scale=0.01 * truth.scale.mean(), size=pts.shape)
        for name, fitter in (
            ("sqgrasp_rs", sg.fit_superquadric),
            ("scipy least_squares", scipy_fit),
        ):
            best = np.inf
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                fit = fitter(pts)
                best = min(best, time.perf_counter() - t0)
            rows[name][0].append(best)
            rows[name][1].append(surface_error(fit, truth))
    print(
        f"# {args.trials} random superquadrics, {args.points} points, noise 1 % of mean size, "
        f"best of {args.repeat} runs per fit"
    )
    print(
        f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores, {platform.python_version()}"
    )
    print("| fitter | median time | median error | worst error | fits > 2 % |")
    print("|---|---|---|---|---|")
    for name, (times, errors) in rows.items():
        errors = np.asarray(errors)
        print(
            f"| {name} | {1e3 * np.median(times):.2f} ms | {100 * np.median(errors):.3f} % | "
            f"{100 * errors.max():.3f} % | {int((errors > 0.02).sum())} / {len(errors)} |"
        )
    speedup = np.median(rows["scipy least_squares"][0]) / np.median(rows["sqgrasp_rs"][0])
    print(f"\nspeed-up (median time): {speedup:.0f}x")


if __name__ == "__main__":
    main()
