"""Mesh input: real files, cleaning, units, and every kind of bad file."""

from __future__ import annotations

import csv
import warnings

import numpy as np
import pytest
import trimesh

import sqgrasp_rs as sg
from conftest import SHARED_MESHES


def test_shared_meshes_load_clean_in_metres(shared_meshes):
    manifest = {}
    with open(SHARED_MESHES / "MANIFEST.tsv") as fh:
        for row in csv.DictReader(fh, delimiter="\t"):
            manifest[row["file"]] = row
    for path in shared_meshes:
        with warnings.catch_warnings():
            warnings.simplefilter("error", sg.UnitsWarning)
            mesh = sg.load_mesh(path)
        info = mesh.metadata["sqgrasp"]
        assert isinstance(mesh, trimesh.Trimesh) and len(mesh.faces) > 0
        assert info["units"] == "m" and info["scale"] == 1.0
        row = manifest[f"{path.parent.name}/{path.name}"]
        expected = sorted(float(x) for x in row["extents_m"].split(" x "))
        np.testing.assert_allclose(sorted(mesh.extents), expected, atol=2e-3)
        assert info["watertight"] == (row["watertight"] == "True")
        assert info["bodies"] == int(row["bodies"])
        assert len(trimesh.grouping.unique_rows(mesh.vertices)[0]) == len(mesh.vertices)


def _write(path, text):
    path.write_text(text)
    return path


def cube_obj(size: float) -> str:
    """An OBJ cube of the given edge length (in file units)."""
    return "\n".join(
        [f"v {x} {y} {z}" for x in (0, size) for y in (0, size) for z in (0, size)]
        + ["f 1 3 4 2", "f 5 6 8 7", "f 1 2 6 5", "f 3 7 8 4", "f 1 5 7 3", "f 2 4 8 6"]
    )


def test_units_auto_converts_millimetres_with_a_warning(tmp_path):
    path = _write(tmp_path / "cube.obj", cube_obj(80))
    with pytest.warns(sg.UnitsWarning, match="assuming mm"):
        mesh = sg.load_mesh(path)
    np.testing.assert_allclose(mesh.extents, [0.08] * 3)
    assert mesh.metadata["sqgrasp"]["units_guessed"] is True
    explicit = sg.load_mesh(path, units="cm")
    np.testing.assert_allclose(explicit.extents, [0.8] * 3)


def test_a_mug_100_m_tall_is_read_as_millimetres(tmp_path):
    path = _write(tmp_path / "mug.obj", cube_obj(100))
    with pytest.warns(sg.UnitsWarning):
        mesh = sg.load_mesh(path)
    assert mesh.metadata["sqgrasp"]["units"] == "mm"
    with pytest.warns(sg.UnitsWarning, match="outside the graspable range"):
        sg.load_mesh(path, units="m")


def test_no_unit_fits_an_absurd_size(tmp_path):
    path = _write(tmp_path / "huge.obj", cube_obj(1e9))
    with pytest.raises(sg.MeshError, match="fits no unit"):
        sg.load_mesh(path)
    # 1e200 read as "zero surface area" (trimesh's area overflowed)
    with pytest.raises(sg.MeshError, match=r"1\.73e\+200 units across, which fits no unit"):
        sg.load_mesh(_write(tmp_path / "absurd.obj", cube_obj(1e200)))


def test_a_byte_order_mark_is_read_past(tmp_path):
    """An OBJ that a Windows tool began with a UTF-8 byte-order mark lost its first vertex in
    trimesh and failed with 'index 3 is out of bounds'; it reads as the same file without."""
    lines = ["v 0 0 0", "v 0.05 0 0", "v 0 0.05 0", "v 0 0 0.05"]
    text = "\n".join([*lines, "f 1 3 2", "f 1 2 4", "f 1 4 3", "f 2 3 4"]).encode()
    plain, marked = tmp_path / "plain.obj", tmp_path / "marked.obj"
    plain.write_bytes(text)
    marked.write_bytes(b"\xef\xbb\xbf" + text)
    a, b = sg.load_mesh(marked), sg.load_mesh(plain)
    np.testing.assert_array_equal(a.vertices, b.vertices)
    np.testing.assert_array_equal(a.faces, b.faces)


def test_units_given_must_make_a_size_in_metres(tmp_path):
    """units= given skips the guess, so a 5e8 file read in metres came back 866 000 km
    across and failed later, elsewhere; it is refused where it is read."""
    path = _write(tmp_path / "far.obj", cube_obj(5e8))
    with pytest.warns(sg.UnitsWarning), pytest.raises(sg.MeshError, match="m across"):
        sg.load_mesh(path, units="m")
    with pytest.warns(sg.UnitsWarning):
        assert np.max(sg.load_mesh(path, units="mm").extents) == pytest.approx(5e5)


def test_seam_duplicates_are_merged(tmp_path):
    # Every face has its own three vertices, as texture seams produce.
    cube = trimesh.creation.box(extents=(0.05, 0.06, 0.07))
    lines = []
    for k, face in enumerate(cube.faces):
        lines += [f"v {x} {y} {z}" for x, y, z in cube.vertices[face]]
        lines.append(f"f {3 * k + 1} {3 * k + 2} {3 * k + 3}")
    mesh = sg.load_mesh(_write(tmp_path / "seams.obj", "\n".join(lines)))
    assert len(mesh.vertices) == 8 and mesh.is_watertight
    assert mesh.metadata["sqgrasp"]["merged_vertices"] == 36 - 8


def test_scene_with_two_bodies_is_concatenated(tmp_path):
    a = trimesh.creation.box(extents=(0.05, 0.05, 0.05))
    b = trimesh.creation.icosphere(radius=0.02)
    b.apply_translation([0.1, 0, 0])
    path = tmp_path / "scene.glb"
    trimesh.Scene([a, b]).export(path)
    mesh = sg.load_mesh(path)
    assert mesh.metadata["sqgrasp"]["bodies"] == 2
    assert len(mesh.faces) == len(a.faces) + len(b.faces)


@pytest.mark.parametrize("fmt", ["stl", "ply", "off", "obj"])
def test_formats_round_trip(tmp_path, fmt):
    box = trimesh.creation.box(extents=(0.05, 0.06, 0.07))
    path = tmp_path / f"box.{fmt}"
    box.export(path)
    mesh = sg.load_mesh(path)
    np.testing.assert_allclose(sorted(mesh.extents), [0.05, 0.06, 0.07], atol=1e-9)
    assert mesh.is_watertight and mesh.volume == pytest.approx(0.05 * 0.06 * 0.07)


BAD_FILES = {
    "missing": None,
    "empty.obj": "",
    "garbage.stl": "\x00\x01 not an stl at all",
    "garbage.ply": "ply\nformat nonsense\nend_header\n\x00\x00",
    "broken.off": "OFF\n3 1 0\n0 0\n",
    "points_only.obj": "v 0 0 0\nv 1 0 0\nv 0 1 0\n",
    "nan.obj": "v 0 0 0\nv nan 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\nf 1 2 4\nf 2 3 4\n",
    "flat.obj": "v 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 2 3\n",
    "model.xyz": "0 0 0\n1 1 1\n",
}


@pytest.mark.parametrize("name", sorted(BAD_FILES))
def test_bad_files_raise_mesh_error(tmp_path, name):
    text = BAD_FILES[name]
    path = tmp_path / name
    if text is not None:
        path.write_text(text)
    with pytest.raises(sg.MeshError) as err:
        sg.load_mesh(path)
    assert str(path) in str(err.value) or name in str(err.value)


def test_directory_and_bad_units_argument(tmp_path):
    with pytest.raises(sg.MeshError, match="not a regular file"):
        sg.load_mesh(tmp_path)
    path = _write(tmp_path / "cube.obj", cube_obj(0.05))
    with pytest.raises(sg.InputError, match="units"):
        sg.load_mesh(path, units="furlongs")


def test_sample_surface_even_on_the_mesh_and_outward():
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.05)
    pts, nrm = sg.sample_surface(sphere, count=800, seed=1)
    assert pts.shape == (800, 3) and nrm.shape == (800, 3)
    _, dist, _ = trimesh.proximity.closest_point(sphere, pts)
    assert dist.max() < 1e-12
    assert np.all(np.einsum("ij,ij->i", pts, nrm) > 0)
    np.testing.assert_allclose(np.linalg.norm(nrm, axis=1), 1.0)
    again, _ = sg.sample_surface(sphere, count=800, seed=1)
    other, _ = sg.sample_surface(sphere, count=800, seed=2)
    assert np.array_equal(pts, again) and not np.array_equal(pts, other)
    # Even: nearest-neighbour gaps are far more uniform than plain random sampling.
    from scipy.spatial import cKDTree

    plain, _ = trimesh.sample.sample_surface(sphere, 800, seed=1)
    nn_even = cKDTree(pts).query(pts, k=2)[0][:, 1]
    nn_plain = cKDTree(plain).query(plain, k=2)[0][:, 1]
    assert nn_even.std() / nn_even.mean() < 0.5 * nn_plain.std() / nn_plain.mean()
    assert nn_even.min() > 3 * nn_plain.min()


def test_sample_surface_is_the_barycentric_draws_thinned_farthest_first():
    # The core's even_surface_samples against the same draws written out in numpy: the
    # area-uniform point (Osada et al. 2002) on each drawn face, then farthest-point sampling.
    from sqgrasp_rs import _core

    mesh = sg.sample_object("mug")
    count, seed = 3000, 4
    rng = np.random.default_rng(seed)
    faces = rng.choice(len(mesh.faces), size=4 * count, p=mesh.area_faces / mesh.area)
    r1, r2 = np.sqrt(rng.random(4 * count)), rng.random(4 * count)
    tri = mesh.triangles[faces]
    draws = (
        (1.0 - r1)[:, None] * tri[:, 0]
        + (r1 * (1.0 - r2))[:, None] * tri[:, 1]
        + (r1 * r2)[:, None] * tri[:, 2]
    )
    keep = _core.farthest_point_sample(np.ascontiguousarray(draws), count, 0)
    points, normals = sg.sample_surface(mesh, count=count, seed=seed)
    assert np.array_equal(points, draws[keep])
    assert np.array_equal(normals, mesh.face_normals[faces[keep]])


def test_even_surface_samples_rejects_draws_that_do_not_fit_the_mesh():
    from sqgrasp_rs import _core

    box = trimesh.creation.box()
    v, f = np.asarray(box.vertices), np.asarray(box.faces, dtype=np.int64)
    cdf = np.arange(1, 13) / 12.0
    w, half = np.array([0.0, 0.5, 0.99]), np.full(3, 0.5)
    faces, points = _core.even_surface_samples(v, f, cdf, w, half, half, 2)
    assert set(faces.tolist()) <= {0, 6, 11} and points.shape == (2, 3)
    cases = [
        ((cdf[:-1], w, half, half), "one entry per face"),
        ((cdf[::-1].copy(), w, half, half), "non-decreasing"),
        ((cdf * 0.5, w, half, half), "exactly 1"),
        ((cdf, np.array([0.0, 1.0, 0.5]), half, half), r"w must lie in \[0, 1\)"),
        ((cdf, w, np.full(2, 0.5), half), "one entry per draw"),
        ((cdf, w, np.array([0.5, 1.5, 0.0]), half), r"\[0, 1\]"),
        ((cdf, w, half, np.array([0.5, np.nan, 0.0])), r"\[0, 1\]"),
    ]
    for args, message in cases:
        with pytest.raises(sg.InputError, match=message):
            _core.even_surface_samples(v, f, *args, 2)
    with pytest.raises(sg.MeshError, match="missing vertex"):
        _core.even_surface_samples(v, f + 100, cdf, w, half, half, 2)


def test_sample_surface_bad_arguments():
    box = trimesh.creation.box()
    with pytest.raises(sg.InputError):
        sg.sample_surface(box, count=0)
    with pytest.raises(sg.InputError):
        sg.sample_surface("box.obj", count=10)
