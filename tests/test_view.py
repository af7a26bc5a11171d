"""The viewer: served by viser, drawn by a real browser (headless Chromium with software
WebGL), checked on the pixels of the page."""

from __future__ import annotations

import socket
import time
from pathlib import Path

import numpy as np
import pytest
import trimesh

import sqgrasp_rs as sg
from sqgrasp_rs.cli import main
from sqgrasp_rs.export import HAND_COLOUR, OBJECT_COLOUR

viser = pytest.importorskip("viser")

from sqgrasp_rs._browser import HeadlessChromium, find_chromium  # noqa: E402
from sqgrasp_rs.viewer import (  # noqa: E402
    CONTACT_COLOUR,
    Viewer,
    colour_mask,
    friction_cones,
    read_png,
    wait_for_drawing,
)

#: The whole browser check must finish within this (seconds); software WebGL on a busy
#: two-core machine took 25 s to 2 min to draw the first frame.
BROWSER_BUDGET = 300.0


@pytest.fixture(scope="module")
def bottle() -> trimesh.Trimesh:
    return sg.sample_object("bottle")


@pytest.fixture(scope="module")
def plan(bottle) -> sg.GraspPlan:
    plan = sg.plan_grasps(bottle, n=2, spacing=0.05, seed=0)
    assert len(plan.grasps) >= 2 and plan.tree is not None
    return plan


def _processes_naming(text: str) -> list[int]:
    """Ids of running processes whose command line holds ``text``."""
    found = []
    for proc in Path("/proc").iterdir():
        try:
            if proc.name.isdigit() and text in (proc / "cmdline").read_text(errors="replace"):
                found.append(int(proc.name))
        except OSError:
            continue
    return found


def _refused(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(2.0)
        return s.connect_ex(("127.0.0.1", port)) != 0


@pytest.mark.skipif(find_chromium() is None, reason="no chromium (apt-get install chromium)")
def test_the_browser_draws_the_object_and_the_hand_and_follows_the_selection(bottle, plan):
    start = time.monotonic()
    viewer = Viewer(bottle, plan, port=0)
    port = viewer.port
    try:
        with HeadlessChromium(800, 600) as browser:
            profile = browser._profile
            first = read_png(wait_for_drawing(browser, viewer, OBJECT_COLOUR, BROWSER_BUDGET / 2))
            hand = colour_mask(first, HAND_COLOUR)
            assert colour_mask(first, OBJECT_COLOUR).mean() > 0.002
            assert hand.mean() > 0.002
            assert colour_mask(first, CONTACT_COLOUR).mean() > 0.0002
            # Select the second grasp from Python, as the dropdown would: the hand moves.
            viewer.select(1)
            assert viewer.grasp_dropdown.value.startswith("2.")
            while True:
                left = BROWSER_BUDGET - (time.monotonic() - start)
                second = read_png(browser.screenshot(max(1.0, left)))
                moved = (colour_mask(second, HAND_COLOUR) != hand).mean()
                if moved > 0.002:
                    break
                assert time.monotonic() - start < BROWSER_BUDGET, "the picture did not change"
                time.sleep(0.5)
            assert colour_mask(second, HAND_COLOUR).mean() > 0.002
            assert colour_mask(second, OBJECT_COLOUR).mean() > 0.002
    finally:
        viewer.close()
    assert _refused(port)  # the server is gone
    assert not _processes_naming(profile)  # and so is every browser process


def test_viewer_state_without_a_browser(bottle, plan):
    tree = plan.tree
    assert tree is not None
    with Viewer(bottle, plan, port=0) as viewer:
        assert viewer.url == f"http://127.0.0.1:{viewer.port}"
        assert len(viewer.grasp_dropdown.options) == len(plan.grasps)
        # The tree is hidden while a plan is shown; the slider picks the cut.
        assert not any(h.visible for h in viewer._tree_nodes.values())
        viewer.show_tree.value = True
        for m in (1, 2):
            viewer.level_slider.value = m
            shown = {i for i, h in viewer._tree_nodes.items() if h.visible}
            assert shown == {node.id for node in tree.cut(m)}
        # Choosing in the dropdown selects the grasp and poses the hand at it.
        viewer.grasp_dropdown.value = viewer.grasp_dropdown.options[1]
        assert viewer.selected == 1
        g = plan.grasps[1]
        poses = sg.Hand.barrett().link_poses_from_joints(g.pose, g.joints)
        for link, handle in viewer._links.items():
            assert np.allclose(handle.position, poses[link][:3, 3])
        assert "Grasp 2" in viewer.info.content and "not run" in viewer.info.content
        viewer.run_shake_test()  # what the button runs
        assert viewer.grasps[1].validation is not None and "shake test: " in viewer.info.content
        assert "not run" not in viewer.info.content
        with pytest.raises(sg.InputError):
            viewer.select(len(plan.grasps))
        for index in (1.5, True, "1"):  # 1.5 and True showed grasp 1
            with pytest.raises(sg.InputError, match="grasp index must be a whole number"):
                viewer.select(index)
        assert viewer.selected == 1


def test_viewer_refuses_what_it_cannot_draw(bottle, plan):
    with pytest.raises(sg.MeshError):
        Viewer(trimesh.Trimesh(), port=0)
    broken = bottle.copy()
    broken.vertices[0] = np.nan  # render and export refused it; the viewer served it
    with pytest.raises(sg.MeshError, match="NaN or infinite"):
        Viewer(broken, port=0)
    with pytest.raises(sg.InputError, match="listed must be a whole number"):
        Viewer(bottle, plan, port=0, listed=2.5)
    with pytest.raises(sg.InputError, match="block must be True or False"):
        sg.view(bottle, port=0, block="no")  # "no" is true: it served until Ctrl+C
    alien = plan.grasps[0].replace(joints={"elbow": 0.0})
    with pytest.raises(sg.HandError, match="another hand"):
        Viewer(bottle, sg.GraspPlan([alien]), port=0)
    # viser's server thread died on these and the call never returned
    for port in (99999, -1, 1.5):
        with pytest.raises(sg.InputError, match="port"):
            Viewer(bottle, plan, port=port)
    # viser retried a failed bind on the next port for ever: these hung
    for host in ("10.9.9.9", "999.1.1.1"):  # not this machine's; does not resolve
        with pytest.raises(sg.InputError, match=f"cannot serve on host '{host}'"):
            Viewer(bottle, plan, host=host, port=0)
    bad = {
        "host": (dict(host=5), "host must be a str"),
        "friction NaN": (
            dict(friction=float("nan")),
            "friction must be a coefficient from 0 to 1000",
        ),
        "friction text": (dict(friction="x"), "friction must be a real number"),
        "plan a path": (dict(plan="plan.json"), "plan must be a sg.GraspPlan or None, got str"),
        "tree a number": (dict(tree=5), "tree must be a sg.DecompositionTree or None, got int"),
    }
    for name, (given, message) in bad.items():
        with pytest.raises(sg.InputError, match=message):  # was AttributeError / ValueError
            sg.view(bottle, block=False, port=0, **given)
            pytest.fail(name)


def test_friction_cones_open_out_of_the_object():
    g = sg.Grasp(
        start_pose=np.eye(4),
        pose=np.eye(4),
        dofs=np.zeros(4),
        joints={"f1_proximal": 0.0},
        contact_points=np.array([[0.0, 0.0, 0.1]]),
        contact_normals=np.array([[0.0, 0.0, -1.0]]),  # pushing down into the object
        contact_links=["f1_tip"],
        status="ok",
    )
    cone = friction_cones(g, friction=0.5, height=0.02)
    lo, hi = cone.bounds
    assert np.isclose(lo[2], 0.1) and np.isclose(hi[2], 0.12)  # apex on the contact, base out
    apex = cone.vertices[np.argmin(cone.vertices[:, 2])]
    assert np.allclose(apex, [0.0, 0.0, 0.1])
    base = cone.vertices[np.isclose(cone.vertices[:, 2], 0.12)]
    assert np.allclose(np.linalg.norm(base[:, :2], axis=1).max(), 0.5 * 0.02)  # atan(mu)


def test_view_command_serves_until_stopped(tmp_path, bottle, plan, monkeypatch, capsys):
    mesh_path, plan_path, tree_path = tmp_path / "b.stl", tmp_path / "p.json", tmp_path / "t.json"
    bottle.export(mesh_path)
    plan.save(plan_path)
    assert plan.tree is not None
    plan.tree.save(tree_path)
    ports = []

    def stop_at_once(self):
        ports.append(self.port)
        assert len(self.grasps) == len(plan.grasps) and self.tree is not None
        self.close()

    monkeypatch.setattr(Viewer, "wait", stop_at_once)
    argv = ["view", str(mesh_path), str(plan_path), "--tree", str(tree_path), "--port", "0"]
    assert main(argv) == 0
    assert f"http://127.0.0.1:{ports[0]}" in capsys.readouterr().out
    assert _refused(ports[0])
