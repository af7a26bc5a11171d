"""Simulated grasps with the shipped Barrett against geometric truth."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

import sqgrasp_rs as sg
from conftest import palm_down

THRESHOLD = sg.grasp.CONTACT_THRESHOLD


@pytest.fixture(scope="module")
def sphere():
    return trimesh.creation.icosphere(subdivisions=5, radius=0.04)


def posed_link_meshes(hand, grasp):
    """The hand's collision pieces posed by trimesh from the grasp's joints (independent of
    the core's geometry code)."""
    # Breakaway leaves joints off the coupling: pose the links from the joint values (yourdfpy).
    poses = _poses_from_joints(hand, grasp)
    meshes = {}
    for link, shapes in hand.collision_shapes.items():
        for shape in shapes:
            if shape.kind == "box":
                m = trimesh.creation.box(extents=shape.params)
            elif shape.kind == "cylinder":
                m = trimesh.creation.cylinder(
                    radius=shape.params[0], height=shape.params[1], sections=24
                )
            else:
                continue
            m.apply_transform(poses[link] @ shape.origin)
            meshes.setdefault(link, []).append(m)
    return meshes


def _poses_from_joints(hand, grasp):
    import yourdfpy

    urdf = yourdfpy.URDF.load(str(sg.hand.BARRETT_URDF), build_scene_graph=True, load_meshes=False)
    cfg = {name: float(v) for name, v in grasp.joints.items() if name in urdf.actuated_joint_names}
    urdf.update_cfg(cfg)
    return {link: grasp.pose @ urdf.get_transform(link, "palm") for link in hand.link_names}


def test_sphere_from_above_three_fingers_touch_symmetrically(barrett, sphere):
    g = sg.simulate_grasp(barrett, sphere, palm_down(0.2), spread=np.radians(60))
    assert g.status == "ok"
    touching = {link.split("_")[0] for link in g.contact_links if link.startswith("f")}
    assert touching == {"f1", "f2", "f3"}
    radii = np.linalg.norm(g.contact_points, axis=1)
    assert np.all(np.abs(radii - 0.04) < 5e-4)
    np.testing.assert_allclose(np.linalg.norm(g.contact_normals, axis=1), 1.0)
    assert np.all(np.einsum("ij,ij->i", g.contact_normals, g.contact_points) < 0)  # into the object
    # F1 and F2 mirror each other about the palm's x = 0 plane.
    f1 = g.contact_points[[link == "f1_distal" for link in g.contact_links]]
    f2 = g.contact_points[[link == "f2_distal" for link in g.contact_links]]
    assert len(f1) and len(f2)
    assert abs(np.abs(f1[:, 0]).mean() - np.abs(f2[:, 0]).mean()) < 1e-3
    assert abs(f1[:, 1].mean() - f2[:, 1].mean()) < 1e-3
    assert g.joints["f1_proximal"] == pytest.approx(g.joints["f2_proximal"], abs=1e-3)
    assert g.quality is not None and g.quality.force_closure


def test_no_link_penetrates_the_object(barrett, sphere):
    g = sg.simulate_grasp(barrett, sphere, palm_down(0.2), spread=np.radians(60))
    probe = trimesh.proximity.ProximityQuery(sphere)
    for link, meshes in posed_link_meshes(barrett, g).items():
        for m in meshes:
            samples = np.vstack([m.vertices, trimesh.sample.sample_surface(m, 400, seed=1)[0]])
            depth = probe.signed_distance(samples)  # positive inside
            assert depth.max() < THRESHOLD, f"{link} is {depth.max() * 1e3:.3f} mm inside"


def test_thin_cylinder_triggers_breakaway(barrett):
    # A thin rod across the open F1 and F2 fingers (which point along world +y with the palm
    # facing down): the proximal links land on it during the approach, so they stop at once
    # and only the distal joints keep closing.
    rod = trimesh.creation.cylinder(radius=0.006, height=0.3, sections=48)
    rod.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
    rod.apply_translation([0.0, 0.085, 0.0])
    g = sg.simulate_grasp(barrett, rod, palm_down(0.1), spread=0.0)
    assert g.status == "ok"
    j = g.joints
    for k in (1, 2):
        assert j[f"f{k}_distal"] > j[f"f{k}_proximal"] / 3 + 0.1, f"no breakaway: {j}"
        assert f"f{k}_proximal" in g.contact_links
    # F3 meets nothing and closes to its coupled limit.
    assert j["f3_proximal"] == pytest.approx(np.radians(140))


def test_empty_space_closes_to_the_limits(barrett, sphere):
    far = palm_down(0.2, x=1.0)
    g = sg.simulate_grasp(barrett, sphere, far, max_approach=0.05)
    assert g.status == "no_contact" and len(g.contact_points) == 0
    for k in (1, 2, 3):
        assert g.joints[f"f{k}_proximal"] == pytest.approx(np.radians(140))
        assert g.joints[f"f{k}_distal"] == pytest.approx(np.radians(140) / 3)


def test_with_self_collision_closing_fingers_stop_on_each_other(barrett, sphere):
    # At the 60° preshape the box fingers meet under the palm before their limits: with
    # self_collision they stop there, touching but not inside each other.
    far = palm_down(0.2, x=1.0)
    g = sg.simulate_grasp(barrett, sphere, far, max_approach=0.05, self_collision=True)
    assert g.status == "no_contact"
    limit = np.radians(140)
    assert any(g.joints[f"f{k}_proximal"] < limit - 0.05 for k in (1, 2, 3))
    meshes = posed_link_meshes(barrett, g)
    finger = {link: link.split("_")[0] for link in meshes}
    links = sorted(meshes)
    for i, a in enumerate(links):
        for b in links[i + 1 :]:
            if finger[a] == finger[b] or "palm" in (finger[a], finger[b]):
                continue
            for ma in meshes[a]:
                pts = np.vstack([ma.vertices, trimesh.sample.sample_surface(ma, 300, seed=2)[0]])
                for mb in meshes[b]:
                    depth = trimesh.proximity.ProximityQuery(mb).signed_distance(pts)
                    assert depth.max() < THRESHOLD, f"{a} is {depth.max() * 1e3:.2f} mm in {b}"
    # Without it (the default) they pass through each other to their limits.
    free = sg.simulate_grasp(barrett, sphere, far, max_approach=0.05)
    assert all(free.joints[f"f{k}_proximal"] == pytest.approx(limit) for k in (1, 2, 3))


def test_start_inside_the_object_is_a_start_collision(barrett, sphere):
    g = sg.simulate_grasp(barrett, sphere, palm_down(0.0))
    assert g.status == "start_collision"
    np.testing.assert_allclose(g.pose, palm_down(0.0))


def test_a_table_blocks_fingers_that_would_pass_below_it(barrett):
    box = trimesh.creation.box(extents=(0.03, 0.03, 0.03))
    box.apply_translation([0, 0, 0.015])  # a small cube standing on the table z = 0
    table = sg.Plane(point=(0, 0, 0), normal=(0, 0, 1))

    def lowest(grasp):
        return min(
            m.vertices[:, 2].min()
            for meshes in posed_link_meshes(barrett, grasp).values()
            for m in meshes
        )

    free = sg.simulate_grasp(barrett, box, palm_down(0.2), spread=np.radians(60))
    assert lowest(free) < -0.005  # without the table the fingers sweep below z = 0
    blocked = sg.simulate_grasp(
        barrett, box, palm_down(0.2), spread=np.radians(60), obstacles=[table]
    )
    assert lowest(blocked) > -THRESHOLD
    assert blocked.status in ("ok", "no_contact")


def test_a_closed_obstacle_mesh_is_a_solid(barrett):
    """A closed obstacle had no inside: a hand started inside a table's slab was "no_contact"
    after moving through the solid up to its top face. Now a closed mesh is solid on the side
    its faces point away from: a start in the slab collides; a room wound inward is free
    inside, as the same faces as a sheet are; a solid holding the object (the slab wound
    inward, a room wound outward) is refused; an open mesh is still a sheet, and a hand
    outside the slab meets it as it meets the same faces as a sheet."""
    box = trimesh.creation.box(extents=(0.03, 0.03, 0.03))
    box.apply_translation([0, 0, 0.015])
    slab = trimesh.creation.box(extents=(0.6, 0.6, 0.1))
    slab.apply_translation([0, 0, -0.05])  # the table's top face at z = 0

    def inverted(mesh):
        turned = mesh.copy()
        turned.invert()
        return turned

    def sheet(mesh):  # the same faces but the bottom ones: open
        return trimesh.Trimesh(mesh.vertices, mesh.faces[mesh.face_normals[:, 2] > -0.5])

    room = inverted(trimesh.creation.box(extents=(2.0, 2.0, 2.0)))
    assert slab.is_watertight and room.volume < 0 and not sheet(slab).is_watertight
    below = np.eye(4)
    below[:3, 3] = (0.0, 0.0, -0.06)  # the palm in the slab, facing up at the cube

    def grasp(pose, table):
        return sg.simulate_grasp(barrett, box, pose, spread=np.radians(60), obstacles=[table])

    assert grasp(below, slab).status == "start_collision"
    assert grasp(below, sheet(slab)).status != "start_collision"
    for block, sheet_of_it in [(slab, sheet(slab)), (room, sheet(room))]:
        a, b = grasp(palm_down(0.2), block), grasp(palm_down(0.2), sheet_of_it)
        assert a.status == b.status != "start_collision" and a.joints == b.joints
        np.testing.assert_array_equal(a.pose, b.pose)
    for holding in (inverted(slab), inverted(room)):
        with pytest.raises(sg.InputError, match="obstacle mesh 0 holds the object"):
            grasp(palm_down(0.2), holding)


def test_a_planes_normal_is_a_direction_at_any_length(barrett):
    """A table normal of 1e200 (its norm overflows) or 1e-300 (its norm underflows) is the
    unit normal's table; a zero normal is refused."""
    box = trimesh.creation.box(extents=(0.03, 0.03, 0.03))
    box.apply_translation([0, 0, 0.015])
    pose = palm_down(0.2)

    def on_table(normal):
        table = sg.Plane(point=(0, 0, 0), normal=normal)
        return sg.simulate_grasp(barrett, box, pose, spread=np.radians(60), obstacles=[table])

    unit = on_table((0, 0, 1))
    for normal in ((0, 0, 1e200), (0, 0, 1e-300), (0, 0, 7.0)):
        g = on_table(normal)
        assert g.status == unit.status and g.joints == unit.joints
        np.testing.assert_array_equal(g.pose, unit.pose)
    with pytest.raises(sg.InputError, match="non-zero normal"):
        on_table((0, 0, 0))


def test_deterministic_and_smooth_on_smooth_shapes(barrett, sphere):
    a = sg.simulate_grasp(barrett, sphere, palm_down(0.2, yaw=0.3), spread=np.radians(60))
    b = sg.simulate_grasp(barrett, sphere, palm_down(0.2, yaw=0.3), spread=np.radians(60))
    assert a.joints == b.joints and np.array_equal(a.contact_points, b.contact_points)
    moved = sg.simulate_grasp(
        barrett, sphere, palm_down(0.2, x=1e-6, yaw=0.3), spread=np.radians(60)
    )
    diffs = [abs(moved.joints[n] - a.joints[n]) for n in a.joints]
    assert max(diffs) < 1e-3


def test_bad_input(barrett, sphere):
    with pytest.raises(sg.InputError):
        sg.simulate_grasp(barrett, sphere, np.eye(3))
    with pytest.raises(sg.MeshError):
        sg.simulate_grasp(barrett, trimesh.Trimesh(), palm_down(0.2))
    with pytest.raises(sg.InputError):
        sg.simulate_grasp(barrett, sphere, palm_down(0.2), obstacles=["table"])


def test_many_threads_at_once_give_the_same_grasps(barrett, sphere):
    from concurrent.futures import ThreadPoolExecutor

    from sqgrasp_rs.grasp import make_scene

    scene = make_scene(sphere)
    poses = [palm_down(0.2, x=0.01 * k, yaw=0.2 * k) for k in range(6)]
    serial = [sg.simulate_grasp(barrett, sphere, p, scene=scene) for p in poses]
    with ThreadPoolExecutor(max_workers=3) as pool:
        threaded = list(
            pool.map(lambda p: sg.simulate_grasp(barrett, sphere, p, scene=scene), poses)
        )
    for a, b in zip(serial, threaded, strict=True):
        assert a.joints == b.joints and np.array_equal(a.contact_points, b.contact_points)


def test_a_moved_mesh_gives_the_moved_contacts_and_the_same_epsilon(barrett):
    """Simulated from the moved start, a grasp on a turned and shifted mug touches at the
    moved points with the moved normals, and ε is the same. Contacts at an edge or a vertex
    took the normal of whichever face the projection reported, which rests on rounding: before
    2026-12-24, 276 of 477 planned starts changed ε by over 1e-6 (up to 0.32) under this
    motion."""
    from scipy.spatial.transform import Rotation

    mug = sg.sample_object("mug")
    motion = np.eye(4)
    motion[:3, :3] = Rotation.from_rotvec([0.3, -0.5, 0.9]).as_matrix()
    motion[:3, 3] = [0.2, -0.1, 0.05]
    moved = mug.copy()
    moved.apply_transform(motion)
    plan = sg.plan_grasps(mug, barrett, n=2, seed=0, paper=True)
    starts = plan.grasps[:: max(1, len(plan.grasps) // 60)]
    rot = motion[:3, :3]
    eps_diffs = []
    for g in starts:
        here = sg.simulate_grasp(barrett, mug, g.start_pose, dofs=g.preshape)
        there = sg.simulate_grasp(barrett, moved, motion @ g.start_pose, dofs=g.preshape)
        assert len(here.contact_points) == len(there.contact_points)
        carried = here.contact_points @ rot.T + motion[:3, 3]
        assert np.allclose(there.contact_points, carried, atol=1e-5)
        assert np.allclose(there.contact_normals, here.contact_normals @ rot.T, atol=1e-4)
        eps_diffs.append(abs(there.epsilon - here.epsilon))
    assert len(eps_diffs) >= 40
    assert max(eps_diffs) < 1e-4 and np.median(eps_diffs) < 1e-9
