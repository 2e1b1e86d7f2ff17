"""The shared protocol core: one registry, one vocabulary, one seed derivation, one validator."""

from __future__ import annotations

import subprocess
import sys
import warnings

import activevertex as av
import numpy as np
import pytest
from activevertex import _checks, figures
from activevertex.analysis import stats
from activevertex.protocols import REGISTRY, _base, explant, limb, oscillatory
from activevertex.scene import PROTOCOLS


def test_registry_scene_and_cli_list_the_same_protocols():
    # The CLI's `run --help` lists the protocols a scene can name; all three come from the registry.
    out = subprocess.run([sys.executable, "-m", "activevertex.cli", "run", "--help"], capture_output=True,
                         text=True, check=True).stdout
    listed = out.split("name = one of", 1)[1].split("[protocol.params]", 1)[0]
    cli = {w.strip(" ,\n") for w in listed.split()} - {""}
    assert set(REGISTRY) == set(PROTOCOLS) == cli
    by_figure = {n for f in figures.FIGURES for n in figures.protocols_of(f)}
    assert by_figure == set(REGISTRY)
    assert all(spec.policy in ("rewind", "rerun", "stop") for spec in REGISTRY.values())


def test_figure_phases_follow_their_dependencies():
    assert figures.phases(["fig1", "fig2", "fig3", "fig4"]) == [["fig1", "fig2", "fig4"], ["fig3"]]
    assert figures.phases(["fig3", "fig2"]) == [["fig2"], ["fig3"]]


def test_old_keywords_warn_and_give_the_same_run():
    kw = {"motilities": (0.02,), "n_cells": 12, "duration": 4.0, "interval": 2.0}
    new = explant.rounding(members=1, retries=3, **kw)
    with pytest.warns(DeprecationWarning) as caught:
        old = explant.rounding(seeds=1, max_rewinds=3, **kw)
    said = sorted(str(w.message) for w in caught)
    assert said == ["rounding: max_rewinds= is deprecated, use retries= (same meaning)",
                    "rounding: seeds= is deprecated, use members= (same meaning)"]
    np.testing.assert_array_equal(new.circularity, old.circularity)
    with pytest.raises(TypeError, match="give members= only"), warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        limb.limb_bud(seeds=1, members=1, nx=16, ny=5, duration=10.0, interval=5.0)
    with pytest.raises(TypeError, match="unexpected keyword argument 'bogus'"):
        explant.rounding(bogus=1, **kw)


def test_config_objects_and_keywords_agree():
    cfg = oscillatory.OscillatoryShearConfig(members=2, interval=0.5)
    assert cfg.replace(members=3).members == 3 and cfg.members == 2
    merged = oscillatory.OscillatoryShearConfig.merged(cfg, {"members": 4}, "oscillatory_shear")
    assert (merged.members, merged.interval) == (4, 0.5)
    with pytest.warns(DeprecationWarning, match="sample_every= is deprecated, use interval="):
        assert oscillatory.OscillatoryShearConfig.merged(None, {"sample_every": 0.1}, "x").interval == 0.1
    with pytest.raises(TypeError, match="unexpected keyword argument 'nope'"):
        oscillatory.oscillatory_shear(0.01, 1.0, nope=1)
    with pytest.raises(TypeError, match="config must be a LimbBudConfig"):
        limb.limb_bud(config=cfg)


def test_seed_recipes_are_the_historical_ones():
    # The shear protocols' and the rewinds' recipes, written out as they were before the core.
    ss = np.random.SeedSequence
    assert _base.derive_seed(5, 13, 2) == int(ss([5, 13, 2]).generate_state(2, dtype=np.uint64)[0] >> np.uint64(1))
    assert _base.rewind_seed(7, 1) == int(ss([7, 1]).generate_state(2, dtype=np.uint32).view(np.uint64)[0]
                                          % (2**63))
    assert _base.member_seeds(3, seed=4) == [4, 5, 6] and _base.member_seeds([9, 2]) == [9, 2]
    assert 0 <= _base.derive_seed(2**40, 1) < 2**63


@pytest.mark.parametrize(("call", "exc", "match"), [
    (lambda: _checks.positive("dt", "0.1"), TypeError, "dt must be a number"),
    (lambda: _checks.positive("dt", -1.0), ValueError, "dt must be > 0"),
    (lambda: _checks.positive("age_time", -1.0, allow_zero=True), ValueError, "age_time must be >= 0"),
    (lambda: _checks.integer("members", 2.0), TypeError, "members must be an integer"),
    (lambda: _checks.integer("members", 0), ValueError, "members must be >= 1"),
    (lambda: _checks.choice("frame", "space", ("material", "lab")), ValueError, "frame must be one of"),
])
def test_one_validator_type_then_value(call, exc, match):
    with pytest.raises(exc, match=match):
        call()


@pytest.mark.parametrize("call", [
    lambda: limb.limb_bud(nx=16, ny=5, duration=10.0, interval=5.0, members=1, sigma="1"),
    lambda: av.protocols.pulsed_forcing(motility=(0.0,), cycles="3"),
    lambda: av.protocols.stress_relaxation(0.01, strain="0.1"),
])
def test_protocols_raise_type_error_for_a_wrong_type(call):
    with pytest.raises(TypeError):
        call()


def test_level_crossing_and_fits():
    t = np.array([0.0, 1.0, 2.0, 3.0])
    assert stats.first_crossing(t, np.array([0.0, 0.5, 1.0, 1.0]), 0.75) == 1.5
    assert np.isnan(stats.first_crossing(t, np.array([0.0, np.nan, 0.1, 0.2]), 0.5))
    assert stats.crossing_time(t, np.array([1.0, 0.5, 0.0, 0.0]), 2, 0.25) == 1.5
    alpha, err = stats.power_law_fit([1.0, 2.0, 4.0], [1.0, 0.25, 0.0625])
    assert alpha == pytest.approx(2.0) and err == pytest.approx(0.0, abs=1e-12)
    assert np.isnan(stats.power_law_fit([1.0, 2.0], [1.0, 0.5])[0])  # fewer than three points
    assert av.theory.power_law_exponent([1.0, 2.0], [1.0, 0.25]) == pytest.approx(2.0)
    m, e = stats.mean_err(np.array([1.0, 3.0, np.nan]))
    assert m == 2.0 and e == pytest.approx(1.0)
    assert stats.stderr(np.array([1.0, 3.0])) == pytest.approx(1.0)
    assert stats.jackknife([1.0, 3.0], 2.0) == pytest.approx(1.0)


def test_single_panel_plots_return_their_axes():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    r = explant.rounding(motilities=(0.02,), n_cells=12, duration=4.0, interval=2.0, members=1)
    fig, ax = plt.subplots()
    assert r.plot(ax) is ax and r.t1_counts().plot(ax) is ax and r.plot_snapshots(ax) is ax
    assert r.plot().figure is not fig
    plt.close("all")


def test_default_steps_come_from_the_step_table_and_divide_the_protocols_intervals():
    # Every protocol's default dt is its family's entry of STEP (one owner of the choice), and
    # the intervals its default settings sample at are whole numbers of that step.
    import inspect

    from activevertex.protocols import STEP, pulsed, relaxation

    family = {"bulging": "explant", "rounding": "explant", "record_bulk": "bulk", "pulsed_forcing": "pulsed",
              "bulk_rotation": "rotation", "stress_relaxation": "shear"}
    for name, fam in family.items():
        assert inspect.signature(REGISTRY[name].function).parameters["dt"].default == STEP[fam], name
    assert oscillatory.OscillatoryShearConfig().dt == STEP["shear"]
    assert limb.LimbBudConfig().dt == STEP["limb"]
    sig = inspect.signature
    intervals = {
        "explant": [s["interval"] for p in ("bulging", "rounding") for s in explant._SCALES[p].values()],
        "bulk": [sig(REGISTRY["record_bulk"].function).parameters[k].default for k in ("stress_interval", "frame_interval")],
        "shear": [oscillatory.OscillatoryShearConfig().interval, sig(relaxation.stress_relaxation).parameters["interval"].default],
        "pulsed": [sig(pulsed.pulsed_forcing).parameters[k].default for k in ("interval", "tau_on", "tau_off")],
        "limb": [s["interval"] for s in limb._SCALES.values()],
    }
    for fam, values in intervals.items():
        for v in values:
            assert _base.whole_steps(v, STEP[fam], "interval") * STEP[fam] == pytest.approx(v), (fam, v)
