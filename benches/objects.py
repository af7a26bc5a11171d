"""The objects the Python benchmarks run over: the shipped samples, then the shared meshes."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import trimesh

import sqgrasp_rs as sg

DEFAULT_MESHES = Path(__file__).resolve().parents[2] / "shared" / "data" / "meshes"


def objects(mesh_dir: Path = DEFAULT_MESHES) -> Iterator[tuple[str, trimesh.Trimesh]]:
    """(name, mesh in metres) for every sample object and every mesh under ``mesh_dir``."""
    for name in sg.samples.SAMPLES:
        yield f"sample:{name}", sg.sample_object(name)
    if mesh_dir.is_dir():
        for path in sorted(mesh_dir.glob("*/*")):
            if path.suffix.lower() in (".obj", ".ply", ".stl"):
                yield f"{path.parent.name}/{path.stem}", sg.load_mesh(path)
