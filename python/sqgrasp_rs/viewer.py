"""An interactive 3-D viewer in the browser, on viser (``pip install 'sqgrasp_rs[view]'``).

``sg.view(mesh, plan, tree, hand)`` serves a page on http://127.0.0.1:PORT with the object,
the decomposition tree (a slider picks the cut level; each superquadric keeps the colour it
has in ``tree.render``), the ranked grasps in a dropdown (ε, volume, level, node, contacts,
shake-test result, with a button that runs the shake test), the selected grasp's hand posed
from its collision pieces, its contacts and friction cones, and toggles for the object, the
tree, the contacts and the other grasps as faint ghosts. viser ships its web client in the
wheel: the page works offline.
"""

from __future__ import annotations

import numbers
import socket
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import trimesh

from ._arrays import as_count, as_flag, as_path
from .decompose import DecompositionTree, node_superquadric
from .errors import InputError, MeshError
from .export import HAND_COLOUR, OBJECT_COLOUR, check_grasp, join, link_geometry
from .grasp import SimulateOptions
from .hand import Hand, plan_hand
from .mesh import check_mesh

if TYPE_CHECKING:
    from .grasp import Grasp
    from .plan import GraspPlan

__all__ = ["CONTACT_COLOUR", "DEFAULT_PORT", "Viewer", "view"]

#: The highest TCP port number.
MAX_PORT = 65535
#: The port ``sqgrasp view`` serves on unless told otherwise (0: any free port).
DEFAULT_PORT = 8080
#: Colour of the contacts and friction cones (RGB).
CONTACT_COLOUR = (214, 39, 40)
#: Opacity of the other grasps' hands, the superquadrics and the friction cones.
GHOST_OPACITY = 0.15
TREE_OPACITY = 0.6
CONE_OPACITY = 0.45
#: Contact spheres and friction cones as fractions of the object's largest extent.
CONTACT_RADIUS = 0.015
CONE_HEIGHT = 0.12
#: The camera starts this many scene sizes (object and best hand) from the scene's centre.
CAMERA_DISTANCE = 1.3
#: Grasps listed in the dropdown, and how many of them are drawn as ghosts.
LISTED = 100
GHOSTS = 10


def _rgb(colour: Any) -> tuple[int, int, int]:
    if isinstance(colour, str):
        from matplotlib.colors import to_rgb

        return tuple(round(255 * c) for c in to_rgb(colour))  # type: ignore[return-value]
    return (int(colour[0]), int(colour[1]), int(colour[2]))


def friction_cones(grasp: Grasp, friction: float, height: float) -> trimesh.Trimesh:
    """The contacts' friction cones as one mesh: apex at each contact, opening out of the
    object along −normal, half-angle atan(μ), ``height`` long."""
    cones = []
    for point, normal in zip(grasp.contact_points, grasp.contact_normals, strict=True):
        n = np.asarray(normal, float) / np.linalg.norm(normal)
        cone = trimesh.creation.cone(radius=max(friction, 1e-3) * height, height=height)
        # trimesh's cone has its base at z = 0 and its apex at z = height: turn local +z onto
        # the normal so the base lies outside, then move the apex onto the contact.
        pose = trimesh.geometry.align_vectors([0.0, 0.0, 1.0], n)
        pose[:3, 3] = np.asarray(point, float) - pose[:3, :3] @ [0.0, 0.0, height]
        cone.apply_transform(pose)
        cones.append(cone)
    return join(cones)


def grasp_label(rank: int, g: Grasp) -> str:
    level = "-" if g.level is None else str(g.level)
    node = "-" if g.node is None else str(g.node)
    return f"{rank}. ε {g.epsilon:.3f}, level {level}, node {node}"


def grasp_summary(rank: int, g: Grasp) -> str:
    """Markdown with the grasp's numbers (the viewer's info panel)."""
    if g.validation is None:
        shake = "not run"
    elif g.validation.held:
        shake = f"held (slip {1e3 * g.validation.slip:.1f} mm)"
    else:
        shake = f"lost in {g.validation.lost_in} after {g.validation.time_held:.2f} s"
    level = "uniform" if g.level is None else str(g.level)
    node = "-" if g.node is None else str(g.node)
    return (
        f"**Grasp {rank}**  \n"
        f"ε {g.epsilon:.4f}, volume {g.volume:.3e}  \n"
        f"level {level}, node {node}, {len(g.contact_points)} contacts  \n"
        f"shake test: {shake}"
    )


def _check_kind(value: Any, kind: type, name: str) -> None:
    """An InputError unless ``value`` is None or a ``kind``."""
    if value is not None and not isinstance(value, kind):
        raise InputError(f"{name} must be a sg.{kind.__name__} or None, got {type(value).__name__}")


def _servable_port(host: Any, port: Any) -> int:
    """``port`` checked, and an InputError unless a server can listen on ``host`` there: viser
    retries a failed bind on the next port for ever, so an address of another machine or one
    that does not resolve would never return."""
    port = as_count(port, "port")
    if port > MAX_PORT:
        raise InputError(f"port must be 0 (any free port) to {MAX_PORT}, got {port}")
    if not isinstance(host, str):
        raise InputError(f"host must be a str (an address of this machine), got {host!r}")
    try:
        family = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)[0][0]
        with socket.socket(family, socket.SOCK_STREAM) as probe:
            probe.bind((host, 0))  # this machine has the address (the port viser checks)
    except (OSError, UnicodeError) as exc:
        raise InputError(f"cannot serve on host {host!r}: {exc}") from None
    return port


class Viewer:
    """A running viewer: ``url``, the viser ``server`` and the GUI handles (``grasp_dropdown``,
    ``level_slider``, ``show_object``, ``show_tree``, ``show_contacts``, ``show_ghosts``).
    ``select(i)`` shows the i-th listed grasp (0 = the best); ``close()`` stops the server."""

    def __init__(
        self,
        mesh: trimesh.Trimesh,
        plan: GraspPlan | None = None,
        tree: DecompositionTree | None = None,
        hand: Hand | None = None,
        *,
        host: str = "127.0.0.1",
        port: int = DEFAULT_PORT,
        friction: float | None = None,
        listed: int = LISTED,
    ) -> None:
        try:
            import viser
        except ImportError as exc:
            raise ImportError(
                "the viewer needs viser: pip install 'sqgrasp_rs[view]' (or pip install viser)"
            ) from exc
        if not isinstance(mesh, trimesh.Trimesh):
            raise MeshError("the viewer needs the object as a non-empty trimesh.Trimesh")
        check_mesh(mesh, "the viewer's mesh", outward=False)  # shown as it is wound
        listed = as_count(listed, "listed")
        from .plan import GraspPlan  # not at the top: plan imports this module's users

        _check_kind(plan, GraspPlan, "plan")
        _check_kind(tree, DecompositionTree, "tree")
        self.mesh = mesh
        self.plan = plan
        self.tree = tree if tree is not None or plan is None else plan.tree
        self.hand = plan_hand(hand, "" if plan is None else plan.hand_name)
        # the core's friction rule (finite, >= 0), as for a simulation
        given = None if friction is None else SimulateOptions(friction=friction).friction
        self.friction = self.hand.friction if given is None else given
        self.grasps: list[Grasp] = [] if plan is None else list(plan.grasps[:listed])
        for g in self.grasps:
            check_grasp(self.hand, g)
        self.size = float(np.max(mesh.extents))
        self.server = viser.ViserServer(host=host, port=_servable_port(host, port), verbose=False)
        try:
            self._build()
        except BaseException:
            self.server.stop()
            raise

    def _build(self) -> None:
        self.server.scene.set_up_direction("+z")
        # No shadow maps: they cost a second pass per frame, heavy on software WebGL.
        self.server.scene.configure_default_lights(cast_shadow=False)
        self._place_camera()
        self._selected = 0
        self.show_object = self.server.gui.add_checkbox("Object", True)
        self._object = self._add_mesh("/object", self.mesh, OBJECT_COLOUR)
        self.show_object.on_update(
            lambda _: setattr(self._object, "visible", self.show_object.value)
        )
        self._contacts: list[Any] = []
        self._tree_nodes: dict[int, Any] = {}
        if self.tree is not None:
            self._add_tree(self.tree)
        if self.grasps:
            self._add_grasps()

    # -- building ------------------------------------------------------------------------------
    @property
    def url(self) -> str:
        return f"http://{self.server.get_host()}:{self.server.get_port()}"

    @property
    def port(self) -> int:
        return int(self.server.get_port())

    def _place_camera(self) -> None:
        """Look at the object and the best grasp's hand from the front right, above."""
        shown = [self.mesh]
        if self.grasps:
            shown += self.hand.link_meshes(self.grasps[0].pose, self.grasps[0].joints)
        lo = np.min([m.bounds[0] for m in shown], axis=0)
        hi = np.max([m.bounds[1] for m in shown], axis=0)
        centre, size = (lo + hi) / 2, float(np.max(hi - lo))
        direction = np.array([1.0, -1.3, 0.8]) / np.linalg.norm([1.0, -1.3, 0.8])
        cam = self.server.initial_camera
        cam.look_at = tuple(centre)
        cam.position = tuple(centre + CAMERA_DISTANCE * size * direction)
        cam.up = (0.0, 0.0, 1.0)
        cam.near = 0.01 * size

    def _add_mesh(self, name: str, mesh: trimesh.Trimesh, colour: Any, **kw: Any) -> Any:
        return self.server.scene.add_mesh_simple(
            name,
            np.asarray(mesh.vertices, np.float32),
            np.asarray(mesh.faces, np.uint32),
            color=_rgb(colour),
            **kw,
        )

    def _add_tree(self, tree: DecompositionTree) -> None:
        gui = self.server.gui
        with gui.add_folder("Decomposition tree"):
            self.show_tree = gui.add_checkbox("Superquadrics", self.plan is None)
            # viser's slider needs min < max: a one-leaf tree gets a fixed one.
            self.level_slider = gui.add_slider(
                "Cut level", 1, max(tree.n, 2), 1, min(tree.n, 3), disabled=tree.n < 2
            )
        colours = tree.node_colours()
        for node in tree.nodes:
            self._tree_nodes[node.id] = self._add_mesh(
                f"/tree/node_{node.id}",
                node_superquadric(node).to_trimesh(48),
                colours[node.id],
                opacity=TREE_OPACITY,
                visible=False,
            )
        self.show_tree.on_update(lambda _: self._show_level())
        self.level_slider.on_update(lambda _: self._show_level())
        self._show_level()

    def _show_level(self) -> None:
        assert self.tree is not None
        shown = {n.id for n in self.tree.cut(min(int(self.level_slider.value), self.tree.n))}
        for node_id, handle in self._tree_nodes.items():
            handle.visible = bool(self.show_tree.value) and node_id in shown

    def _add_grasps(self) -> None:
        gui = self.server.gui
        labels = [grasp_label(r, g) for r, g in enumerate(self.grasps, 1)]
        with gui.add_folder("Grasps"):
            self.grasp_dropdown = gui.add_dropdown("Grasp", labels, initial_value=labels[0])
            self.info = gui.add_markdown(grasp_summary(1, self.grasps[0]))
            self.shake_button = gui.add_button("Run the shake test")
            self.show_contacts = gui.add_checkbox("Contacts and cones", True)
            self.show_ghosts = gui.add_checkbox("Other grasps (ghosts)", False)
        self._labels = labels
        self._links: dict[str, Any] = {}
        for link, geom in link_geometry(self.hand).items():
            if geom is not None:
                self._links[link] = self._add_mesh(f"/hand/{link}", geom, HAND_COLOUR)
        self._ghosts = []
        for r, g in enumerate(self.grasps[:GHOSTS], 1):
            ghost = join(self.hand.link_meshes(g.pose, g.joints))
            self._ghosts.append(
                self._add_mesh(
                    f"/ghosts/grasp_{r}", ghost, HAND_COLOUR, opacity=GHOST_OPACITY, visible=False
                )
            )
        self.grasp_dropdown.on_update(lambda _: self._show(labels.index(self.grasp_dropdown.value)))
        self.shake_button.on_click(lambda _: self.run_shake_test())
        self.show_contacts.on_update(lambda _: self._draw_contacts())
        self.show_ghosts.on_update(lambda _: self._draw_ghosts())
        self._show(0)

    # -- interaction ---------------------------------------------------------------------------
    def select(self, index: int) -> None:
        """Show the ``index``-th listed grasp (0 = the best ε); the dropdown follows."""
        if not self.grasps:
            raise InputError("the viewer has no plan: no grasp to select")
        last = len(self.grasps) - 1
        if isinstance(index, bool) or not isinstance(index, numbers.Integral):
            raise InputError(f"grasp index must be a whole number in 0..{last}, got {index!r}")
        index = int(index)
        if not 0 <= index <= last:
            raise InputError(f"grasp index must be in 0..{last}, got {index}")
        if self.grasp_dropdown.value != self._labels[index]:
            # Its callback shows the grasp (viser's stubs call the property read-only).
            self.grasp_dropdown.value = self._labels[index]  # type: ignore[misc]
        else:
            self._show(index)

    def _show(self, index: int) -> None:
        from viser.transforms import SO3

        self._selected = index
        g = self.grasps[index]
        with self.server.atomic():
            poses = self.hand.link_poses_from_joints(g.pose, g.joints)
            for link, handle in self._links.items():
                handle.position = tuple(poses[link][:3, 3])
                handle.wxyz = tuple(SO3.from_matrix(poses[link][:3, :3]).wxyz)
            self.info.content = grasp_summary(self._selected + 1, g)
            self._draw_contacts()
            self._draw_ghosts()

    @property
    def selected(self) -> int:
        return self._selected

    def _draw_contacts(self) -> None:
        for handle in self._contacts:
            handle.remove()
        self._contacts = []
        g = self.grasps[self._selected]
        if len(g.contact_points) == 0 or not self.show_contacts.value:
            return
        balls = [
            trimesh.creation.icosphere(
                subdivisions=2, radius=CONTACT_RADIUS * self.size
            ).apply_translation(p)
            for p in g.contact_points
        ]
        cones = friction_cones(g, self.friction, CONE_HEIGHT * self.size)
        self._contacts = [
            self._add_mesh("/contacts/points", join(balls), CONTACT_COLOUR),
            self._add_mesh(
                "/contacts/cones", cones, CONTACT_COLOUR, opacity=CONE_OPACITY, side="double"
            ),
        ]

    def _draw_ghosts(self) -> None:
        for r, handle in enumerate(self._ghosts):
            handle.visible = bool(self.show_ghosts.value) and r != self._selected

    def run_shake_test(self) -> None:
        """Shake-test the selected grasp (sg.validate_grasp) and show the result."""
        from .validate import validate_grasp

        g = self.grasps[self._selected]
        self.info.content = grasp_summary(self._selected + 1, g) + "  \n(shake test running)"
        v = validate_grasp(self.hand, self.mesh, g, friction=self.friction)
        g = self.grasps[self._selected] = g.replace(validation=v)
        self.info.content = grasp_summary(self._selected + 1, g)

    # -- life ----------------------------------------------------------------------------------
    def screenshot(self, path: str | Path, width: int = 1200, height: int = 800) -> Path:
        """Open the page in a headless Chromium, wait until the object is drawn, and write a
        PNG of the whole page (needs ``chromium`` on the PATH)."""
        from ._browser import HeadlessChromium
        from .export import _atomic_write

        path = as_path(path, "path")
        with HeadlessChromium(width, height) as browser:
            png = wait_for_drawing(browser, self, OBJECT_COLOUR)
        return _atomic_write(path, png)

    def wait(self) -> None:
        """Serve until Ctrl+C, then stop."""
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            pass
        finally:
            self.close()

    def close(self) -> None:
        self.server.stop()

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def colour_mask(image: np.ndarray, colour: Any, hue_tolerance: float = 12.0) -> np.ndarray:
    """Pixels (H, W) of an RGB(A) image whose hue is within ``hue_tolerance`` degrees of
    ``colour``'s and that are clearly coloured (shading changes brightness, not hue)."""
    from matplotlib.colors import rgb_to_hsv

    hsv = rgb_to_hsv(np.asarray(image)[..., :3] / 255.0)
    target = rgb_to_hsv(np.asarray(_rgb(colour), float) / 255.0)
    dh = np.abs(hsv[..., 0] - target[0])
    dh = np.minimum(dh, 1.0 - dh) * 360.0
    return (dh < hue_tolerance) & (hsv[..., 1] > 0.5 * target[1]) & (hsv[..., 2] > 0.15)


def read_png(data: bytes) -> np.ndarray:
    from io import BytesIO

    from PIL import Image

    return np.asarray(Image.open(BytesIO(data)).convert("RGB"))


#: The drawing counts as done when this share of the page has the colour asked for.
DRAWN_FRACTION = 0.002


def wait_for_drawing(
    browser: Any, viewer: Viewer, colour: Any, timeout: float = 120.0, settle: float = 2.0
) -> bytes:
    """Open the viewer in ``browser`` and poll screenshots until ``colour`` covers
    :data:`DRAWN_FRACTION` of the page, then wait ``settle`` seconds for the rest of the
    scene and return a final screenshot (PNG) with viser's notifications closed."""
    deadline = time.monotonic() + timeout
    browser.open(viewer.url, timeout)
    while True:
        png = browser.screenshot(timeout=max(1.0, deadline - time.monotonic()))
        if colour_mask(read_png(png), colour).mean() > DRAWN_FRACTION:
            break
        if time.monotonic() > deadline:
            raise TimeoutError(f"the viewer at {viewer.url} drew nothing in {timeout} s")
        time.sleep(0.5)
    time.sleep(settle)
    hide_notifications(browser)
    return bytes(browser.screenshot(timeout=max(10.0, deadline - time.monotonic())))


def hide_notifications(browser: Any) -> None:
    """Close viser's pop-up notices (e.g. its note on software WebGL) before a picture."""
    browser.evaluate(
        "document.querySelectorAll('.mantine-Notifications-root, .mantine-Notification-root')"
        ".forEach(e => e.style.display = 'none')"
    )


def view(
    mesh: trimesh.Trimesh,
    plan: GraspPlan | None = None,
    tree: DecompositionTree | None = None,
    hand: Hand | None = None,
    *,
    port: int = DEFAULT_PORT,
    host: str = "127.0.0.1",
    block: bool = True,
    friction: float | None = None,
) -> Viewer:
    """Serve the interactive viewer of ``mesh`` with an optional plan and decomposition tree
    (default: the plan's) on ``http://host:port`` (``port=0``: any free port). ``hand``
    defaults to the plan's shipped hand (else the Barrett), ``friction`` (for the cones) to
    the hand's. With ``block`` it serves until Ctrl+C; otherwise it returns the running
    :class:`Viewer`."""
    block = as_flag(block, "block")  # before serving: block="no" served forever
    viewer = Viewer(mesh, plan, tree, hand, host=host, port=port, friction=friction)
    if block:
        viewer.wait()
    return viewer
