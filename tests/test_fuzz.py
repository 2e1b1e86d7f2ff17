"""Property-based fuzz of the scene parser and the trajectory/checkpoint readers: any input
gives a result or one of the documented errors (``SceneError``; ``FileFormatError``), never
another exception."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import activevertex as av
import h5py
import numpy as np
import pytest
from activevertex import io
from activevertex.io import FileFormatError
from activevertex.scene import _KEYS, SceneError, load_scene, run_scene
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

# Derandomized: the same examples every run, so a failure in CI is reproducible, not chance.
FUZZ = settings(max_examples=200, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


# ---- a TOML writer for generated scenes -----------------------------------------------------------
def _value(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(v)


def to_toml(scene: dict[str, object]) -> str:
    """Top-level scalars first, then one [table] per dict (nested dicts as inline tables)."""
    lines = [f"{json.dumps(k)} = {_value(v)}" for k, v in scene.items() if not isinstance(v, dict)]
    for k, v in scene.items():
        if isinstance(v, dict):
            lines.append(f"[{json.dumps(k)}]")
            lines += [f"{json.dumps(kk)} = {_value(vv)}" for kk, vv in v.items()]
    return "\n".join(lines) + "\n"


scalars = st.one_of(st.booleans(), st.integers(-(2**63), 2**63 - 1), st.floats(allow_nan=True),
                    st.text(max_size=8))
values = st.recursive(scalars, lambda c: st.lists(c, max_size=3) | st.dictionaries(st.text(max_size=4), c,
                                                                                    max_size=3), max_leaves=6)
tables = st.sampled_from(sorted(_KEYS)) | st.text(min_size=1, max_size=6)


@st.composite
def scene_dicts(draw: st.DrawFn) -> dict[str, object]:
    """Scenes whose tables and keys are mostly the real ones, with values of any type."""
    scene: dict[str, object] = {}
    for table in draw(st.lists(tables, max_size=5, unique=True)):
        keys = sorted(_KEYS.get(table, {})) or ["x"]
        body = draw(st.dictionaries(st.sampled_from(keys) | st.text(min_size=1, max_size=5), values, max_size=5))
        scene[table] = body if draw(st.integers(0, 9)) else draw(values)
    return scene


@FUZZ
@given(data=st.binary(max_size=300))
def test_scene_parser_bytes(tmp_path, data):
    p = tmp_path / "s.toml"
    p.write_bytes(data)
    try:
        assert isinstance(load_scene(p), dict)
    except SceneError:
        pass


@FUZZ
@given(scene=scene_dicts())
def test_scene_parser_toml(tmp_path, scene):
    p = tmp_path / "s.toml"
    p.write_text(to_toml(scene))
    try:
        assert isinstance(load_scene(p), dict)
    except SceneError:
        pass


# Scenes near a valid, tiny one (sizes and step counts bounded so each runs in milliseconds:
# a valid dt of 1e-300 would run forever): every mistake in the file must be a SceneError; the
# run itself may diverge (documented), nothing else.
small = st.one_of(st.integers(-3, 20), st.floats(-2.0, 2.0), st.sampled_from([0.0, 1e-3, 2.5e-3, 0.01, 0.05]),
                  st.booleans(), st.text(max_size=4), st.lists(st.floats(-2, 2) | st.integers(-2, 2), max_size=3),
                  st.lists(st.lists(st.floats(-2, 2), max_size=3), max_size=2))
BASE = {"tissue": {"builder": "hexagonal", "nx": 3, "ny": 4, "periodic": False},
        "simulation": {"duration": 0.01, "threads": 1}}
CHOICES = {
    "tissue": ["builder", "nx", "ny", "periodic", "n_cells", "seed", "relax", "aspect", "shape"],
    "model": sorted(_KEYS["model"]),
    "motility": sorted(_KEYS["motility"]),
    "forcing": sorted(_KEYS["forcing"]),
    "simulation": ["duration", "dt", "integrator", "seed", "t1_length", "t2_area", "frame", "motility",
                   "t1_reset_factor"],
    "recording": ["every", "checkpoint_every"],
    "output": ["vtk", "movie"],
}


@st.composite
def near_valid(draw: st.DrawFn) -> dict[str, dict[str, object]]:
    scene = {k: dict(v) for k, v in BASE.items()}
    for _ in range(draw(st.integers(1, 4))):
        table = draw(st.sampled_from(sorted(CHOICES)))
        key = draw(st.sampled_from(CHOICES[table]))
        if key == "builder":
            v: object = draw(st.sampled_from(["voronoi", "hexagonal", "x"]))
        elif key == "type":
            v = draw(st.sampled_from(["Uniform", "ExponentialGradient", "Hotspots", "PerCell"]))
        elif key == "integrator":
            v = draw(st.sampled_from(["euler", "heun", "implicit", "rk4"]))
        elif key == "n_cells":
            v = draw(st.integers(-2, 30))
        elif key in ("dt", "every", "checkpoint_every"):
            v = draw(st.sampled_from([-1.0, 0.0, 1e-3, 2.5e-3, 0.005, 0.01, 0.02, 1.0, math.inf, math.nan, 1, "x"]))
        elif key == "duration":
            v = draw(st.sampled_from([-1.0, 0.0, 0.001, 0.01, 0.02, 0.05, 1, True, math.nan]))
        elif key == "relax":
            v = draw(st.integers(-1, 3))
        else:
            v = draw(small)
        scene.setdefault(table, {})[key] = v
    return scene


@settings(max_examples=120, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(scene=near_valid())
def test_scene_run_near_valid(tmp_path, scene):
    d = tmp_path / "case"
    shutil.rmtree(d, ignore_errors=True)
    d.mkdir()
    p = d / "s.toml"
    p.write_text(to_toml(scene))
    try:
        run_scene(p, d / "out", progress=False)
    except (SceneError, av.SimulationDivergedError):
        pass


# ---- trajectory and checkpoint files ---------------------------------------------------------------
@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzz_files")
    sim = av.Simulation(av.Tissue.hexagonal(3, 4, periodic=True), av.Model(), motility=0.02, seed=1, threads=1)
    sim.clamp([0])
    sim.set_external_forces([1], [[0.01, 0.0]])
    with io.TrajectoryWriter(d / "t.h5", sim) as w:
        for _ in range(3):
            w.append(sim)
            sim.run(0.05)
    io.save_checkpoint(sim, d / "c.h5")
    return {"trajectory": d / "t.h5", "checkpoint": d / "c.h5"}


def _read(kind: str, path: Path) -> None:
    try:
        if kind == "trajectory":
            io.read_trajectory(path)
        else:
            io.read_checkpoint(path)
            io.load_checkpoint(path)
    except FileFormatError:
        pass


@FUZZ
@given(kind=st.sampled_from(["trajectory", "checkpoint"]), cut=st.floats(0, 1),
       flips=st.lists(st.tuples(st.floats(0, 1), st.integers(1, 255)), max_size=4))
def test_readers_on_truncated_or_corrupted_bytes(files, tmp_path, kind, cut, flips):
    data = bytearray(files[kind].read_bytes())
    for where, x in flips:
        data[int(where * (len(data) - 1))] ^= x
    if not flips or cut < 0.5:
        data = data[: int(cut * len(data))]
    p = tmp_path / f"{kind}.h5"
    p.write_bytes(bytes(data))
    _read(kind, p)


def _names(path: Path) -> tuple[list[str], list[str]]:
    out: list[str] = []
    groups = ["/"]
    with h5py.File(path, "r") as f:
        f.visititems(lambda n, o: (out if isinstance(o, h5py.Dataset) else groups).append(n))
    return sorted(out), sorted(groups)


arrays = st.one_of(
    st.builds(lambda n, d: np.zeros(n, dtype=d), st.integers(0, 5), st.sampled_from(["f8", "i4", "u8", "i8", "u1"])),
    st.builds(lambda n, m: np.arange(n * m, dtype="f8").reshape(n, m), st.integers(0, 4), st.integers(0, 4)),
    st.builds(lambda n: np.full(n, -1, dtype="i8"), st.integers(1, 40)),
    st.builds(lambda n: np.full(n, 2**63 + 5, dtype="u8"), st.integers(1, 5)),
    st.builds(lambda n: np.full(n, np.nan), st.integers(1, 40)),
    st.just(np.array([b"ab", b"c"])),
    st.builds(lambda x: np.asarray(x, dtype="f8"), st.floats(allow_nan=True)),
)
# HDF5 attribute strings cannot hold NUL (h5py refuses to write them), so none are drawn.
attr_values = st.one_of(st.integers(-5, 2**40), st.floats(allow_nan=True),
                        st.text(st.characters(exclude_characters="\x00"), max_size=12),
                        st.sampled_from(["null", "{}", "[]", '{"type": "Uniform"}', '{"m": 1}', "[1, 2]", "1e999",
                                         '"x"']),
                        st.builds(lambda x: np.asarray(x, dtype="u8"), st.integers(0, 2**64 - 1)))


@FUZZ
@given(kind=st.sampled_from(["trajectory", "checkpoint"]), data=st.data(), redigest=st.booleans())
def test_readers_on_wrong_structure(files, tmp_path, kind, data, redigest):
    """Datasets replaced by others of wrong dtype or shape, deleted, attributes changed; with the
    file's checksum recomputed (``redigest``) so the reader's own checks are reached."""
    p = tmp_path / f"{kind}.h5"
    shutil.copyfile(files[kind], p)
    datasets, groups = _names(p)
    with h5py.File(p, "a") as f:
        for _ in range(data.draw(st.integers(1, 3))):
            what = data.draw(st.sampled_from(["replace", "delete", "attr", "group_attr"]))
            if what in ("replace", "delete"):
                name = data.draw(st.sampled_from(datasets))
                if name in f:
                    del f[name]
                if what == "replace":
                    f.create_dataset(name, data=data.draw(arrays))
            else:
                g = f[data.draw(st.sampled_from(groups))] if what == "group_attr" else f
                keys = sorted(g.attrs) + ["sha256", "box", "next_vertex_id"]
                key = data.draw(st.sampled_from(keys))
                if data.draw(st.integers(0, 4)) == 0 and key in g.attrs:
                    del g.attrs[key]
                else:
                    g.attrs[key] = data.draw(attr_values)
        if redigest:
            f.attrs["sha256"] = io.checkpoint._digest(f, datasets=kind == "checkpoint")
    _read(kind, p)
