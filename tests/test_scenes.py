"""The shipped scene files (examples/scenes): each loads as shipped and runs at a tiny size.

The shipped files are at the protocols' quick scale (minutes each); these tests override their
sizes and durations with ``TINY`` (the keys replaced or added, per file) so each runs in
seconds, and check the outputs.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from activevertex import cli
from activevertex.scene import PROTOCOLS, load_scene, run_scene

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

SCENES = Path(__file__).resolve().parents[1] / "examples" / "scenes"

# Overrides per scene file: {table path: {key: value}}; "protocol.params" for protocol scenes.
_BULK = {"motilities": [0.03], "n_cells": 16, "duration": 6.0, "age_time": 0.5, "members": 2}
_EXPLANT = {"n_cells": 12, "duration": 4.0, "interval": 2.0, "members": 1}
_SHEAR = {"n_cells": 16, "members": 1, "relax_time": 1.0, "age_time": 0.5}
TINY: dict[str, dict[str, dict[str, object]]] = {
    "plain": {"tissue": {"n_cells": 16}, "simulation": {"duration": 0.5},
              "recording": {"every": 0.25, "checkpoint_every": 0.25}},
    "bulging": {"protocol.params": {**_EXPLANT, "aspect": 2.0}},
    "rounding": {"protocol.params": {**_EXPLANT, "motilities": [0.01, 0.02]}},
    "t1_counts": {"protocol.params": {**_EXPLANT, "motilities": [0.02]}},
    "record_bulk": {"protocol.params": _BULK},
    "overlap": {"protocol.params": _BULK},
    "green_kubo": {"protocol.params": _BULK},
    "stress_relaxation": {"protocol.params": {**_SHEAR, "motility": [0.01], "duration": 8.0, "n_samples": 8,
                                              "interval": 0.5, "split_time": 1.0}},
    "oscillatory_shear": {"protocol.params": {**_SHEAR, "motility": [0.01], "omega": [1.0, 2.0],
                                              "transient": 1.0, "linear_check": False}},
    "pulsed_forcing": {"protocol.params": {"motility": [0.005], "n_cells": 64, "modes": [1, 2, 4], "long_mode": 1,
                                           "short_mode": 4, "cycles": 2, "recovery_time": 10.0, "members": 1,
                                           "age_time": 1.0}},
    "bulk_rotation": {"protocol.params": {"motility": [0.0], "n_cells": 40, "cycles": 2, "age_time": 1.0}},
    "limb_bud": {"protocol.params": {"nx": 16, "ny": 5, "duration": 15.0, "interval": 5.0, "members": 1}},
}


def _toml(d: dict[str, object], prefix: str = "") -> str:
    """A minimal TOML writer for the scene dicts (tables of scalars, lists and sub-tables)."""
    scalars = {k: v for k, v in d.items() if not isinstance(v, dict)}
    tables = {k: v for k, v in d.items() if isinstance(v, dict)}
    out = [f"[{prefix}]"] if prefix and scalars else []
    out += [f"{k} = {json.dumps(v)}" for k, v in scalars.items()]
    for k, v in tables.items():
        out.append(_toml(v, f"{prefix}.{k}" if prefix else k))
    return "\n".join(out) + "\n"


def test_every_protocol_has_a_scene_and_every_scene_a_tiny_setting():
    names = {p.stem for p in SCENES.glob("*.toml")}
    assert names == set(PROTOCOLS) | {"plain"} == set(TINY)


@pytest.mark.parametrize("name", sorted(TINY))
def test_scene_runs_tiny(name, tmp_path):
    shipped = SCENES / f"{name}.toml"
    load_scene(shipped)  # as shipped
    scene = tomllib.loads(shipped.read_text())
    for where, over in TINY[name].items():
        table = scene
        for part in where.split("."):
            table = table[part]
        table.update(over)
    path = tmp_path / f"{name}.toml"
    path.write_text(_toml(scene))
    out = tmp_path / "out"
    result = run_scene(path, out, progress=False)
    doc = json.loads((out / "result.json").read_text())
    if name == "plain":
        assert doc["step"] == 200
        assert {p.name for p in out.iterdir()} == {"result.json", "checkpoint.h5", "trajectory.h5", "final.vtu",
                                                    "movie.gif"}
    else:
        assert doc["protocol"] == name and doc["result"]
        assert (out / "result.png").exists() == (name != "record_bulk")  # its result has no plot
    assert result["wall_seconds"] >= 0


def test_run_help_points_to_the_scenes_and_the_format(capsys):
    with pytest.raises(SystemExit):
        cli.main(["run", "--help"])
    text = capsys.readouterr().out
    assert "examples/scenes" in text and "[protocol.params]" in text and "[tissue]" in text
    for name in ("plain.toml", "limb_bud"):
        assert name in text
