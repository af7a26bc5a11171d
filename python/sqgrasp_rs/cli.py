"""The ``sqgrasp`` command line."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .errors import SqgraspError

__all__ = ["main"]


def _fit(args: argparse.Namespace) -> int:
    from .mesh import load_mesh, sample_surface
    from .render import render_panels
    from .samples import sample_object
    from .superquadric import fit_superquadric

    mesh = sample_object(args.object) if args.mesh is None else load_mesh(args.mesh, args.units)
    source = mesh.metadata.get("sqgrasp", {}).get("source", args.mesh)
    t0 = time.perf_counter()
    points, _ = sample_surface(mesh, count=args.points, seed=args.seed)
    t1 = time.perf_counter()
    sq = fit_superquadric(points, seed=args.seed)
    t2 = time.perf_counter()
    info = sq.fit_info
    assert info is not None
    print(f"object        {source}  ({len(mesh.faces)} faces, {mesh.extents.round(4)} m)")
    print(f"samples       {len(points)} points in {1e3 * (t1 - t0):.1f} ms")
    print(f"superquadric  {sq}")
    print(
        f"fit           {1e3 * (t2 - t1):.1f} ms, {info.iterations} iterations, start "
        f"{info.start}, mean radial error {1e3 * info.mean_radial_error:.2f} mm"
    )
    if args.render:
        out = render_panels(
            [
                ("object", [(mesh, "#BBBBBB", 1.0)]),
                ("superquadric", [(sq.to_trimesh(), "#0072B2", 1.0)]),
            ],
            args.render,
        )
        print(f"picture       {out}")
    return 0


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="sqgrasp", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    fit = sub.add_parser("fit", help="fit one superquadric to a mesh")
    fit.add_argument("mesh", type=Path)
    fit.add_argument("--units", default="auto")
    fit.add_argument("--points", type=int, default=2000)
    fit.add_argument("--seed", type=int, default=0)
    fit.add_argument("--render", type=Path, help="write a PNG of the mesh and the fit")
    fit.set_defaults(run=_fit, object=None)

    demo = sub.add_parser("demo", help="run on a sample object shipped with the package")
    demo.add_argument("--object", default="flask", help="flask, bottle, hourglass or mug")
    demo.add_argument("--points", type=int, default=2000)
    demo.add_argument("--seed", type=int, default=0)
    demo.add_argument("--render", type=Path, default=Path("sqgrasp_demo.png"))
    demo.set_defaults(run=_fit, mesh=None, units="m")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        return int(args.run(args))
    except SqgraspError as exc:
        print(f"sqgrasp: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
