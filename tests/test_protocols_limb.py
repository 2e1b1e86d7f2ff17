"""Limb-bud protocol (Fig. 4d) on tiny sheets: structure, JSON, bad arguments, the protrusion
detector, and a physics check that can fail."""

import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pytest
from activevertex.protocols import limb

TINY = {"nx": 16, "ny": 5, "duration": 40.0, "interval": 10.0, "members": 2}


@pytest.fixture(scope="module")
def tiny():
    return limb.limb_bud(**TINY)


def test_result_shape_and_snapshots(tiny):
    r = tiny
    assert r.time.tolist() == [0.0, 10.0, 20.0, 30.0, 40.0]
    n_t, n_x = len(r.time), len(r.x)
    assert r.height.shape == r.height_control.shape == (n_t, n_x)
    assert r.hotspot_x.shape == r.hotspot_y.shape == (4,)
    assert np.all(np.diff(r.hotspot_x) > 0) and r.x[0] < r.hotspot_x[0] and r.hotspot_x[-1] < r.x[-1]
    np.testing.assert_allclose(np.diff(r.hotspot_x), np.diff(r.hotspot_x)[0])  # evenly spaced
    # both runs start from the one noise-free relaxed sheet: the same edge at t = 0
    np.testing.assert_array_equal(r.height[0], r.height_control[0])
    assert r.amplitude_t[0] == r.amplitude_t_control[0]
    for name in ("amplitude_t", "amplitude_t_err", "amplitude_t_control", "amplitude_t_control_err"):
        assert getattr(r, name).shape == (n_t,)
    assert r.protrusion.shape == r.protrusion_control.shape == (4,)
    assert np.isfinite([r.protrusion_hotspots, r.protrusion_hotspots_err, r.protrusion_control_mean,
                        r.n_protrusions, r.n_protrusions_control]).all()
    assert len(r.prominence) == 2 and min(r.prominence) >= r.params["min_prominence"]
    assert len(r.runs) == 4  # hotspots + control per member
    # start / middle / end of the hotspot run, then the control's end
    assert [s.time for s in r.snapshots] == pytest.approx([0.0, 20.0, 40.0, 40.0])
    m0 = r.snapshots[0].motility
    bg = r.params["background"]
    assert m0.max() / r.motility_max > 0.6 and bg <= m0.min() < 2 * bg  # Gaussian tails reach everywhere
    assert np.allclose(r.snapshots[-1].motility, r.params["background"])  # control: background only
    ax = r.plot()
    assert isinstance(ax, matplotlib.axes.Axes) and len(ax.lines) >= 2  # hotspots and control
    plt.close(ax.figure)


def test_hot_cells_become_contractile(tiny):
    # The measured reason why no buds form (module docstring): vertex noise raises the hotspot
    # cells' shape index well above p0 and so their edge tension, and they shrink, while the
    # background cells keep their shape and area.
    hot, bg = tiny.cell_shapes["hot"], tiny.cell_shapes["background"]
    assert hot["shape_index"][1] > hot["shape_index"][0] + 0.15, hot
    assert hot["area"][1] < hot["area"][0] - 0.01, hot
    assert abs(bg["shape_index"][1] - bg["shape_index"][0]) < 0.05, bg
    assert bg["area"][1] == pytest.approx(bg["area"][0], rel=0.02), bg


def test_to_dict_is_json(tiny):
    d = tiny.to_dict()
    again = json.loads(json.dumps(d, allow_nan=False))
    assert again == d
    assert {"protrusion_hotspots", "protrusion_control_mean", "n_protrusions", "params", "runs"} <= d.keys()
    json.dumps(tiny.to_dict(snapshots=True), allow_nan=False)


def test_clamped_frame_stays_and_only_top_edge_is_free():
    sheet, clamped = limb.limb_sheet(16, 5, 0.93)
    assert sheet.areas().mean() == pytest.approx(0.93**2, rel=1e-6)  # compressed: A < A0
    v = sheet.vertices
    free = sheet.boundary_vertices() & ~np.isin(sheet.vertex_ids, clamped)
    assert free.sum() > 10
    assert v[free, 1].min() > v[:, 1].mean()  # every free boundary vertex is on the top edge


@pytest.mark.parametrize(("kwargs", "name"), [
    ({"scale": "huge"}, "scale"),
    ({"amplitude": -0.01}, "amplitude"),
    ({"background": float("nan")}, "background"),
    ({"sigma": 0.0}, "sigma"),
    ({"n_hotspots": 0}, "n_hotspots"),
    ({"compression": 1.2}, "compression"),
    ({"frame": "space"}, "frame"),
    ({"interval": 3.0, "duration": 10.0}, "duration"),
    ({"average": 100}, "average"),
    ({"convergence": 0.7}, "convergence"),
    ({"nx": 2}, "nx"),
    ({"members": 0}, "members"),
])
def test_bad_arguments_name_the_argument(kwargs, name):
    args = {**TINY, **kwargs}
    with pytest.raises(ValueError, match=name):
        limb.limb_bud(**args)


def test_detector_finds_four_bumps_and_no_noise_peaks():
    rng = np.random.default_rng(3)
    x = np.linspace(0.0, 24.0, 49)
    centres = [3.0, 9.0, 15.0, 21.0]
    bumps = sum(1.0 * np.exp(-((x - c) ** 2) / (2 * 1.0**2)) for c in centres)
    noisy = bumps + 0.05 * rng.standard_normal(x.size) + 0.02 * (x - 12) ** 2 / 12  # plus a dome
    found = limb.detect_protrusions(x, noisy, prominence=0.3)
    assert len(found) == 4
    assert np.allclose(np.sort(found), centres, atol=1.0)
    flat = 5.0 + 0.05 * rng.standard_normal(x.size)
    assert len(limb.detect_protrusions(x, flat, prominence=0.3)) == 0
    # a gap (empty bin) is interpolated, not a peak
    gappy = flat.copy()
    gappy[10] = np.nan
    assert len(limb.detect_protrusions(x, gappy, prominence=0.3)) == 0
    with pytest.raises(ValueError, match="prominence"):
        limb.detect_protrusions(x, flat, prominence=0.0)


def test_strong_hotspots_raise_the_edge_above_the_control():
    # Strong hotspots fixed in space just below the free edge (lab frame), nearly solid
    # background: the free edge at the hotspots stands higher than the control's at the same x
    # (time mean of the amplitude over the second half of the record, over four seeds: the
    # difference of one pair of runs ranges from 0.01 to 0.1).
    r = limb.limb_bud(nx=16, ny=5, duration=100.0, interval=5.0, members=4, amplitude=0.04,
                      background=0.001, frame="lab", depth=1.0)
    half = len(r.time) // 2
    hot = float(np.nanmean(r.amplitude_t[half:]))
    ctl = float(np.nanmean(r.amplitude_t_control[half:]))
    assert hot > ctl + 0.02, (hot, ctl)
    assert sum(run["t1"] for run in r.runs[0::2]) > 5 * sum(run["t1"] for run in r.runs[1::2])
