"""The ``sqgrasp`` command line."""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import time
import traceback
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ._core import DEFAULT_TREE_SAMPLES, DecomposeOptions, PlanOptions, ShakeOptions
from ._interrupt import INTERRUPTED_STATUS, interrupted_exit
from .dataset import DEFAULT_TIMEOUT
from .errors import InputError, SqgraspError
from .hand import SHIPPED_HANDS
from .plan_io import check_writable
from .render import picture_path

if TYPE_CHECKING:
    from .hand import Hand
    from .plan import GraspPlan

__all__ = ["main"]

#: What --hand takes (sqgrasp_rs.hand.load_hand).
HAND_HELP = (
    f"a shipped hand ({', '.join(SHIPPED_HANDS)}; barrett), a URDF (with --spec, or its "
    "spec inferred) or a grasp spec (TOML)"
)
#: What --validate-best does.
VALIDATE_BEST_HELP = "shake-test only the K best distinct grasps (without --validate too)"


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


def _decompose(args: argparse.Namespace) -> int:
    from .decompose import decompose
    from .mesh import load_mesh
    from .samples import sample_object

    mesh = sample_object(args.object) if args.mesh is None else load_mesh(args.mesh, args.units)
    source = mesh.metadata.get("sqgrasp", {}).get("source", args.mesh)
    t0 = time.perf_counter()
    tree = decompose(
        mesh,
        n=args.n,
        k=args.k,
        seed=args.seed,
        count=args.points,
        two_sided=not args.one_sided,
    )
    seconds = time.perf_counter() - t0
    print(f"object  {source}  ({len(mesh.faces)} faces, extents {mesh.extents.round(4)} m)")
    fits = "one-sided (the paper's)" if args.one_sided else "two-sided"
    print(
        f"tree    {len(tree)} nodes, {tree.n} leaves, from {tree.split_regions} split regions, "
        f"{len(tree.points)} points, {fits} fits, {seconds:.3f} s"
    )
    print("level  superquadrics  mean radial error")
    for m in range(1, tree.n + 1):
        print(f"{m:5d}  {m:13d}  {1e3 * tree.cut_error(m):8.2f} mm")
    for w in tree.warnings:
        print(f"note    {w}")
    if args.out:
        print(f"saved   {tree.save(args.out)}")
    if args.render:
        print(f"picture {tree.render(args.render, mesh=mesh)}")
    return 0


def _plan(args: argparse.Namespace) -> int:
    from .mesh import load_mesh
    from .plan import plan_grasps
    from .samples import sample_object

    hand = _load_hand(args)  # before the mesh: a bad --hand fails at once
    mesh = sample_object(args.object) if args.mesh is None else load_mesh(args.mesh, args.units)
    source = mesh.metadata.get("sqgrasp", {}).get("source", args.mesh)
    print(f"object   {source}  ({len(mesh.faces)} faces, extents {mesh.extents.round(4)} m)")
    print(f"hand     {hand.name}; planning ({args.strategy}, n = {args.n}) ...", flush=True)
    bar = _ProgressBar()
    plan = plan_grasps(
        mesh,
        hand,
        n=args.n,
        strategy=args.strategy,
        seed=args.seed,
        level=args.level,
        validate=args.validate,
        validate_best=args.validate_best,
        mass=args.mass,
        progress=bar,
        screen=args.screen,
        screen_threshold=getattr(args, "screen_threshold", None),
        paper=getattr(args, "paper", False),
        refine=getattr(args, "refine", None),
        preshapes=getattr(args, "preshapes", None) or None,
        two_sided_tree=getattr(args, "two_sided_tree", None) or None,
    )
    bar.close()
    st = plan.stats
    extra = "" if st.screened_out is None else f" ({st.screened_out} screened out)"
    if st.refined:
        extra += f", {st.refined} refined"
    print(
        f"plan     {st.candidates} candidates{extra}, {st.touched} touched, "
        f"{st.force_closed} force-closed, {st.stable} with eps >= {st.threshold}, "
        f"{st.seconds or 0.0:.2f} s"
    )
    validated = st.validated is not None
    if validated:
        print(_shake_line(plan, args.mass))
    print("rank  eps     volume     level  node  contacts" + ("  held  slip" if validated else ""))
    for k, g in enumerate(plan.distinct(args.top), 1):
        lvl = "-" if g.level is None else str(g.level)
        node = "-" if g.node is None else str(g.node)
        line = f"{k:4d}  {g.epsilon:.3f}  {g.volume:.3e}  {lvl:>5}  {node:>4}  {len(g.contact_points):8d}"
        if g.validation is not None:
            held = "yes" if g.validation.held else "no"
            line += f"  {held:>4}  {1e3 * g.validation.slip:.1f} mm"
        elif validated:  # beyond --validate-best's K
            line += f"  {'-':>4}  {'-':>5}"
        print(line)
    if args.out:
        print(f"saved    {plan.save(args.out)}")
    if getattr(args, "grasp_render", None):
        print(f"picture  {plan.render(args.grasp_render, mesh, hand)}")
    return 0


def _shake_line(plan: GraspPlan, mass: float) -> str:
    """The plan's shake tests in a line: held of tested, and of the tested stable grasps."""
    st = plan.stats
    stable_tested = sum(g.validation is not None and g.epsilon >= st.threshold for g in plan.grasps)
    return (
        f"shake    {st.held} of {st.validated} grasps held ({mass} kg); "
        f"{st.stable_held} of {stable_tested} with eps >= {st.threshold}, "
        f"{st.stage_seconds.get('validate', 0.0):.2f} s"
    )


def _load_hand(args: argparse.Namespace, hand_name: str = "") -> Hand:
    """The hand of ``--hand`` (a shipped name, a URDF, a grasp spec) and ``--spec``; without
    ``--hand``, the shipped hand named ``hand_name`` (a saved plan's), else the Barrett."""
    from .hand import load_hand, plan_hand

    if args.hand is None:
        return plan_hand(None, hand_name)
    return load_hand(args.hand, getattr(args, "spec", None))


def _view(args: argparse.Namespace) -> int:
    from .decompose import DecompositionTree
    from .mesh import load_mesh
    from .plan import load_plan
    from .viewer import Viewer

    mesh = load_mesh(args.mesh, args.units)
    plan = None if args.plan is None else load_plan(args.plan)
    tree = None if args.tree is None else DecompositionTree.load(args.tree)
    hand = _load_hand(args, "" if plan is None else plan.hand_name)
    viewer = Viewer(mesh, plan, tree, hand, port=args.port)
    if args.screenshot:
        try:
            print(f"picture  {viewer.screenshot(args.screenshot)}")
        finally:
            viewer.close()
        return 0
    print(f"viewer   {viewer.url}  (Ctrl+C stops it)", flush=True)
    viewer.wait()
    return 0


def _export(args: argparse.Namespace) -> int:
    from .errors import InputError
    from .mesh import load_mesh
    from .plan import load_plan

    if args.glb is None and args.mjcf is None:
        raise InputError("nothing to write: give --glb OUT.glb and/or --mjcf OUT.xml")
    plan = load_plan(args.plan)
    hand = _load_hand(args, plan.hand_name)
    mesh = load_mesh(args.mesh, args.units)
    if args.glb is not None:
        print(f"glTF     {plan.export_gltf(args.glb, mesh, k=args.k, hand=hand)}")
    if args.mjcf is not None:
        if not plan.grasps:
            raise InputError(f"{args.plan}: the plan has no grasps to write as MJCF")
        if not 1 <= args.grasp <= len(plan.grasps):
            raise InputError(f"--grasp must be in 1..{len(plan.grasps)}, got {args.grasp}")
        grasp = plan.grasps[args.grasp - 1]
        print(f"MJCF     {grasp.to_mjcf(hand, mesh, args.mjcf, mass=args.mass)}")
    return 0


def _batch(args: argparse.Namespace) -> int:
    from .dataset import plan_dataset

    names = ("n", "strategy", "level", "spacing", "threshold", "screen_threshold", "seed")
    options = {
        k: getattr(args, k)
        for k in (*names, "mass", "validate_best")
        if getattr(args, k) is not None
    }
    options.update({k: True for k in ("screen", "validate") if getattr(args, k)})
    source = args.meshes[0] if len(args.meshes) == 1 else args.meshes
    bar = _BatchBar()
    result = plan_dataset(
        source,
        hands=args.hand or ["barrett"],
        out=args.out,
        backend=args.backend,
        workers=args.workers,
        timeout=args.timeout,
        address=args.address,
        num_cpus=args.num_cpus,
        threads=args.threads,
        units=args.units,
        retry_failed=args.retry_failed,
        progress=bar,
        **options,
    )
    bar.close()
    print(result.summary())
    return 0


class _BatchBar:
    """Objects done, grasps found, throughput and ETA of a batch (plan_dataset's progress
    hook): a live line on a terminal, one line per finished object otherwise."""

    WIDTH = 24

    def __init__(self) -> None:
        self.live = sys.stderr.isatty()
        self.drawn = False

    def __call__(self, p) -> None:  # p: sqgrasp_rs.dataset.DatasetProgress
        if p.kind == "start":
            return
        rate = p.planned / p.elapsed if p.elapsed > 0 and p.planned else 0.0
        left = p.total - p.done
        eta = f"{left / rate / 60:.1f} min" if rate > 0 else "-"
        filled = round(self.WIDTH * p.done / max(p.total, 1))
        bar = "#" * filled + "." * (self.WIDTH - filled)
        text = (
            f"objects [{bar}] {p.done}/{p.total}  {p.grasps} grasps  {p.failed} failed  "
            f"{60 * rate:.1f} obj/min  ETA {eta}"
        )
        if self.live:
            sys.stderr.write("\r" + text)
        elif p.kind == "done":
            sys.stderr.write(f"{text}  | {p.entry.object_id} [{p.entry.hand}]: {p.status}\n")
        sys.stderr.flush()
        self.drawn = True

    def close(self) -> None:
        if self.live and self.drawn:
            sys.stderr.write("\n")
            sys.stderr.flush()


class _ProgressBar:
    """A one-line text bar on stderr for long planning stages (plan_grasps' progress hook)."""

    WIDTH = 30

    def __init__(self) -> None:
        self.live = sys.stderr.isatty()
        self.drawn = False

    def __call__(self, stage: str, done: int, total: int) -> None:
        filled = round(self.WIDTH * done / max(total, 1))
        bar = "#" * filled + "." * (self.WIDTH - filled)
        text = f"{stage:9s} [{bar}] {done}/{total}"
        if self.live:
            sys.stderr.write("\r" + text)
        elif done == total:
            sys.stderr.write(text + "\n")
        sys.stderr.flush()
        self.drawn = True

    def close(self) -> None:
        if self.live and self.drawn:
            sys.stderr.write("\n")
            sys.stderr.flush()


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="sqgrasp", description=__doc__)
    parser.add_argument("--debug", action="store_true", help="show the traceback of an error")
    # Also accepted after the subcommand; SUPPRESS keeps a top-level --debug.
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument(
        "--debug",
        action="store_true",
        default=argparse.SUPPRESS,
        help="show the traceback of an error",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    _fit_parser(sub, common)
    _decompose_parser(sub, common)
    _plan_parser(sub, common)
    _view_parser(sub, common)
    _export_parser(sub, common)
    _batch_parser(sub, common)
    _demo_parser(sub, common)
    return parser


def _fit_parser(sub: Any, common: argparse.ArgumentParser) -> None:
    fit = sub.add_parser("fit", help="fit one superquadric to a mesh", parents=[common])
    fit.add_argument("mesh", type=Path)
    fit.add_argument("--units", default="auto")
    fit.add_argument("--points", type=int, default=2000)
    fit.add_argument("--seed", type=int, default=0)
    fit.add_argument("--render", type=Path, help="write a PNG of the mesh and the fit")
    fit.set_defaults(run=_fit, object=None)


def _decompose_parser(sub: Any, common: argparse.ArgumentParser) -> None:
    dec = sub.add_parser(
        "decompose", help="split-merge a mesh into a tree of superquadrics", parents=[common]
    )
    dec.add_argument("mesh", type=Path)
    _tree_options(dec)
    dec.add_argument("--out", type=Path, help="write the tree as JSON")
    dec.add_argument("--render", type=Path, help="write a PNG of the mesh and the cuts 1..n")
    dec.set_defaults(run=_decompose, object=None)


def _plan_parser(sub: Any, common: argparse.ArgumentParser) -> None:
    plan = sub.add_parser("plan", help="plan grasps on a mesh", parents=[common])
    plan.add_argument("mesh", type=Path)
    _tree_options(plan, sampling=False)
    _hand_options(plan)
    plan.add_argument(
        "--strategy", default=PlanOptions().strategy, help="tree, greedy, level or uniform"
    )
    plan.add_argument("--level", type=int, default=None, help="the level for --strategy level")
    plan.add_argument("--top", type=_count, default=3, help="distinct grasps to list (0: none)")
    plan.add_argument("--out", type=Path, help="write the plan (.json, or .npz for NumPy)")
    plan.add_argument("--validate", action="store_true", help="shake-test every grasp")
    plan.add_argument("--validate-best", type=int, metavar="K", help=VALIDATE_BEST_HELP)
    plan.add_argument(
        "--mass", type=float, default=ShakeOptions().mass, help="object mass for --validate (kg)"
    )
    plan.add_argument("--render", dest="grasp_render", type=Path, help="PNG of the best grasps")
    plan.add_argument(
        "--screen",
        action="store_true",
        help="simulate on the mesh only candidates that reach --screen-threshold on their "
        "superquadric",
    )
    plan.add_argument(
        "--screen-threshold",
        type=float,
        help=f"eps a screened candidate must reach on its superquadric "
        f"(default {PlanOptions().screen_threshold})",
    )
    plan.add_argument(
        "--paper", action="store_true", help="the paper's heuristic exactly (no refinement)"
    )
    plan.add_argument(
        "--refine", type=_count, default=None, help="distinct best grasps refined (0: none)"
    )
    plan.add_argument(
        "--preshapes", action="store_true", help="close every candidate from each preshape"
    )
    plan.add_argument(
        "--two-sided-tree",
        action="store_true",
        help="plan on a tree of two-sided fits (default: the paper's one-sided fits)",
    )
    plan.set_defaults(run=_plan, object=None)


def _view_parser(sub: Any, common: argparse.ArgumentParser) -> None:
    view = sub.add_parser(
        "view", help="interactive 3-D viewer in the browser (viser)", parents=[common]
    )
    view.add_argument("mesh", type=Path)
    view.add_argument("plan", type=Path, nargs="?", help="a saved plan (.json or .npz)")
    view.add_argument("--tree", type=Path, help="a saved decomposition tree (JSON)")
    view.add_argument("--port", type=int, default=8080, help="port on 127.0.0.1 (0: any free)")
    _hand_options(view, planned=True)
    view.add_argument("--units", default="auto", help="m, cm, mm, in or auto")
    view.add_argument(
        "--screenshot", type=Path, help="write a PNG from a headless Chromium and exit"
    )
    view.set_defaults(run=_view)


def _export_parser(sub: Any, common: argparse.ArgumentParser) -> None:
    export = sub.add_parser(
        "export", help="write a plan as glTF (.glb) or a grasp as MJCF", parents=[common]
    )
    export.add_argument("plan", type=Path, help="a saved plan (.json or .npz)")
    export.add_argument("--mesh", type=Path, required=True, help="the object the plan is for")
    export.add_argument("--glb", type=Path, help="write the object and the k best grasps")
    export.add_argument("--k", type=int, default=10, help="grasps in the glTF scene")
    export.add_argument("--mjcf", type=Path, help="write a MuJoCo scene of one grasp")
    export.add_argument("--grasp", type=int, default=1, help="rank of the MJCF grasp (1: best)")
    export.add_argument(
        "--mass", type=float, default=ShakeOptions().mass, help="object mass in the MJCF (kg)"
    )
    _hand_options(export, planned=True)
    export.add_argument("--units", default="auto", help="m, cm, mm, in or auto")
    export.set_defaults(run=_export)


def _demo_parser(sub: Any, common: argparse.ArgumentParser) -> None:
    demo = sub.add_parser(
        "demo", help="run on a sample object shipped with the package", parents=[common]
    )
    demo.add_argument("--object", default="flask", help="flask, bottle, hourglass or mug")
    _tree_options(demo)
    demo.add_argument("--out", type=Path, help="write the tree as JSON")
    demo.add_argument("--render", type=Path, default=Path("sqgrasp_demo.png"))
    demo.add_argument("--no-plan", action="store_true", help="only decompose")
    demo.set_defaults(run=_demo, mesh=None, units="m")


def _demo(args: argparse.Namespace) -> int:
    _decompose(args)
    if args.no_plan:
        return 0
    args.hand, args.strategy, args.level, args.top, args.out = "barrett", "tree", None, 3, None
    args.spec = None
    args.validate, args.mass, args.screen = False, ShakeOptions().mass, False
    args.validate_best = None
    args.grasp_render = _demo_picture(args.render)
    return _plan(args)


def _batch_parser(sub: Any, common: argparse.ArgumentParser) -> None:
    batch = sub.add_parser(
        "batch",
        help="plan every mesh of a folder or list into Parquet tables (a dataset)",
        parents=[common],
    )
    batch.add_argument(
        "meshes", nargs="+", help="a folder or a list file (one path a line); or meshes, folders"
    )
    batch.add_argument("--out", required=True, help="the dataset folder")
    batch.add_argument(
        "--hand",
        action="append",
        help=f"{HAND_HELP}; repeat for several (a URDF alone: its spec is inferred)",
    )
    batch.add_argument("--backend", default="local", help="local (processes) or ray")
    batch.add_argument("--address", default=None, help="Ray cluster address (auto, host:port)")
    batch.add_argument("--workers", type=int, default=None, help="processes (default: CPUs)")
    batch.add_argument("--threads", type=int, default=None, help="core threads per process")
    batch.add_argument("--num-cpus", type=int, default=1, help="CPUs per Ray task")
    batch.add_argument(
        "--timeout", type=float, default=DEFAULT_TIMEOUT, help="seconds per object (0, inf: none)"
    )
    batch.add_argument("--retry-failed", action="store_true", help="plan failed objects again")
    batch.add_argument("--units", default="auto", help="m, cm, mm, in or auto")
    # Planning options: unset ones take plan_grasps' defaults.
    batch.add_argument("--n", type=int, help="leaves of the tree (2n - 1 nodes)")
    batch.add_argument("--strategy", help="tree, greedy, level or uniform")
    batch.add_argument("--level", type=int, help="the level for --strategy level")
    batch.add_argument("--spacing", type=float, help="approach point spacing (m)")
    batch.add_argument("--threshold", type=float, help="eps of a stable grasp")
    batch.add_argument("--seed", type=int)
    batch.add_argument("--screen", action="store_true", help="screen on the superquadrics")
    batch.add_argument(
        "--screen-threshold", type=float, help="eps a screened candidate must reach there"
    )
    batch.add_argument("--validate", action="store_true", help="shake-test every grasp")
    batch.add_argument("--validate-best", type=int, metavar="K", help=VALIDATE_BEST_HELP)
    batch.add_argument("--mass", type=float, help="object mass for --validate (kg)")
    batch.set_defaults(run=_batch)


def _hand_options(parser: argparse.ArgumentParser, planned: bool = False) -> None:
    """--hand and --spec; where ``planned`` (a saved plan's hand) the default is the plan's."""
    default = "the plan's shipped hand, else barrett" if planned else "barrett"
    parser.add_argument(
        "--hand", default=None if planned else "barrett", help=f"{HAND_HELP} (default: {default})"
    )
    parser.add_argument(
        "--spec", type=Path, help="the grasp spec (TOML) of a --hand URDF (default: inferred)"
    )


def _tree_options(parser: argparse.ArgumentParser, sampling: bool = True) -> None:
    """Options of the tree; ``sampling=False`` leaves out --k, --points and --one-sided (the
    planner samples and merges with the decomposition's defaults, and has --two-sided-tree)."""
    parser.add_argument("--units", default="auto", help="m, cm, mm, in or auto")
    defaults = DecomposeOptions()
    parser.add_argument(
        "--n", type=int, default=defaults.n, help="leaves of the tree (2n - 1 nodes)"
    )
    if sampling:
        parser.add_argument(
            "--k", type=int, default=defaults.k, help="nearest neighbours for merging"
        )
        parser.add_argument(
            "--points", type=int, default=DEFAULT_TREE_SAMPLES, help="surface samples"
        )
        parser.add_argument(
            "--one-sided",
            action="store_true",
            help="the paper's one-sided fits (default: two-sided, which stay on the object)",
        )
    parser.add_argument("--seed", type=int, default=defaults.seed)


def _count(text: str) -> int:
    """An argparse type: an integer >= 0."""
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be 0 or more, got {value}")
    return value


#: Options naming files a command writes, checked before any work starts.
OUTPUT_FILES = ("out", "render", "grasp_render", "glb", "mjcf", "screenshot")
#: The outputs that are PNG pictures.
PICTURE_FILES = ("render", "grasp_render")


def _demo_picture(render: Path) -> Path:
    """The grasp picture ``sqgrasp demo`` writes beside its tree picture."""
    return render.with_name(render.stem + "_grasps.png")


def check_outputs(args: argparse.Namespace) -> None:
    """Check every output of the command before it starts (a plan is not lost at its end)."""
    if args.command == "batch":  # plan_dataset checks its out folder before any work
        return
    paths = [getattr(args, k) for k in OUTPUT_FILES if getattr(args, k, None) is not None]
    if args.command == "demo" and not args.no_plan:
        paths.append(_demo_picture(args.render))
    for path in paths:
        check_writable(path, InputError)
    for name in PICTURE_FILES:
        if getattr(args, name, None) is not None:
            picture_path(getattr(args, name))


class _CtrlC:
    """Ctrl-C on the command line: the first raises KeyboardInterrupt in the main thread
    (which prints "interrupted" and exits with 130). A watcher thread prints it and leaves at
    once if the main thread has not taken the signal within ``GRACE`` seconds (it is inside a
    long native call), or has not finished within ``CLEANUP`` seconds more (a dependency
    swallowed the exception); a second Ctrl-C leaves at once too."""

    GRACE = 1.0
    CLEANUP = 10.0

    def __init__(self) -> None:
        self.done = threading.Event()
        self.count = 0

    def handler(self, signum: int, frame: Any) -> None:
        self.count += 1
        if self.count > 1:
            interrupted_exit()
        raise KeyboardInterrupt

    def watch(self, fd: int) -> None:
        try:
            while data := os.read(fd, 64):
                if signal.SIGINT not in data or self.done.wait(self.GRACE):
                    continue
                if self.count == 0 or not self.done.wait(self.CLEANUP):
                    interrupted_exit()
        finally:
            os.close(fd)

    def __enter__(self) -> _CtrlC:
        self.previous = signal.signal(signal.SIGINT, self.handler)
        self.rfd, self.wfd = os.pipe()
        os.set_blocking(self.wfd, False)
        self.previous_fd = signal.set_wakeup_fd(self.wfd, warn_on_full_buffer=False)
        threading.Thread(target=self.watch, args=(self.rfd,), daemon=True).start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.done.set()
        signal.set_wakeup_fd(self.previous_fd)
        signal.signal(signal.SIGINT, self.previous)
        os.close(self.wfd)  # the watcher reads the end of the pipe and stops


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text or type(exc).__name__


def _show_warning(message: Any, category: type[Warning], *_: Any, **__: Any) -> None:
    """A warning as the command line shows it: one line on stderr, like its errors (Python's
    own format adds the package's source file, line and code)."""
    print(f"sqgrasp: warning: {category.__name__}: {_one_line(message)}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """Run the command line; the exit status: 0 done, 2 a user error (one line on stderr, the
    traceback with --debug), 130 interrupted by Ctrl-C. Warnings are one line each too (in
    Python's own format with --debug)."""
    in_main = threading.current_thread() is threading.main_thread()
    guard = _CtrlC() if in_main else None
    try:
        if guard is not None:
            guard.__enter__()
        args = _parser().parse_args(argv)
        try:
            with warnings.catch_warnings():
                if not getattr(args, "debug", False):
                    warnings.showwarning = _show_warning
                check_outputs(args)
                return int(args.run(args))
        except (SqgraspError, OSError) as exc:
            if getattr(args, "debug", False):
                traceback.print_exc()
            print(f"sqgrasp: error: {_one_line(exc)}", file=sys.stderr)
            return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return INTERRUPTED_STATUS
    finally:
        if guard is not None:
            guard.__exit__()


if __name__ == "__main__":
    sys.exit(main())
