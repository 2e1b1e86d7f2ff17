"""activevertex.plot and Tissue.polygons: unwrapped cells, colours, colour bars, errors."""

import os
import subprocess
import sys
from pathlib import Path

import activevertex as av
import matplotlib
import numpy as np
import pytest
from activevertex import plot

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.collections import LineCollection, PolyCollection  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def shoelace(p):
    x, y = p.T
    return 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)


def centroid(p):
    x, y = p.T
    cr = x * np.roll(y, -1) - np.roll(x, -1) * y
    return np.array([((x + np.roll(x, -1)) * cr).sum(), ((y + np.roll(y, -1)) * cr).sum()]) / (3 * cr.sum())


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


@pytest.mark.parametrize("tilt", [0.0, 1.7])
def test_periodic_polygons_are_whole_cells(disordered_periodic, tilt):
    t = disordered_periodic
    lx, ly, _ = t.box
    t = t.with_box((lx, ly, tilt))
    polys = t.polygons()
    assert [len(p) for p in polys] == [len(r) for r in t.cells]
    np.testing.assert_allclose([shoelace(p) for p in polys], t.areas(), rtol=1e-12)
    edges = np.concatenate([np.hypot(*(np.roll(p, -1, axis=0) - p).T) for p in polys])
    assert edges.max() < 0.5 * min(lx, ly)
    np.testing.assert_allclose([np.hypot(*(np.roll(p, -1, axis=0) - p).T).sum() for p in polys],
                               t.perimeters(), rtol=1e-12)
    # each polygon is placed where centroids() puts its cell: in the box
    np.testing.assert_allclose([centroid(p) for p in polys], t.centroids(), atol=1e-9)
    # without into_box a polygon starts at its (wrapped) first vertex
    first = t.polygons(into_box=False)
    np.testing.assert_array_equal([p[0] for p in first], t.vertices[[r[0] for r in t.cells]])
    np.testing.assert_allclose([shoelace(p) for p in first], t.areas(), rtol=1e-12)


def test_free_polygons_are_the_rings(disordered_free):
    t = disordered_free
    for p, r in zip(t.polygons(), t.cells):
        np.testing.assert_array_equal(p, t.vertices[r])


def test_colour_by_shape_index_with_a_colour_bar(disordered_periodic):
    t = disordered_periodic
    ax = plot.tissue(t, color_by="shape_index")
    cells = ax.collections[-1]
    assert isinstance(cells, PolyCollection)
    assert len(cells.get_paths()) == t.n_cells
    np.testing.assert_array_equal(cells.get_array(), t.shape_index())
    assert cells.colorbar is not None and "shape index" in cells.colorbar.ax.get_ylabel()
    assert len(ax.figure.axes) == 2
    # drawn polygons are the unwrapped cells: none spans half the box
    lx, ly, _ = t.box
    spans = np.array([np.ptp(path.vertices, axis=0) for path in cells.get_paths()])
    assert spans[:, 0].max() < lx / 2 and spans[:, 1].max() < ly / 2


def test_no_colour_bar_without_a_quantity_and_one_figure_per_call(disordered_free):
    ax = plot.tissue(disordered_free)
    assert ax.collections[-1].get_array() is None
    assert ax.collections[-1].colorbar is None and len(ax.figure.axes) == 1
    fig, ax2 = plt.subplots()
    assert plot.tissue(disordered_free, ax2, color_by="area", colorbar=False) is ax2
    assert len(fig.axes) == 1


def test_sheared_box_is_drawn_as_a_parallelogram(disordered_periodic):
    lx, ly, _ = disordered_periodic.box
    t = disordered_periodic.with_box((lx, ly, 2.0))
    ax = plot.tissue(t)
    (patch,) = ax.patches
    corners = patch.get_xy()[:4]
    np.testing.assert_allclose(corners, [(0, 0), (lx, 0), (lx + 2.0, ly), (2.0, ly)])
    assert not plot.tissue(t, box=False).patches
    assert not plot.tissue(av.Tissue.hexagonal(3, 3)).patches  # a free tissue has no box


def test_clip_to_box_fills_the_box_with_periodic_images(disordered_periodic):
    t = disordered_periodic
    ax = plot.tissue(t, color_by="area", clip_to_box=True, colorbar=False)
    cells = ax.collections[-1]
    assert len(cells.get_paths()) == 9 * t.n_cells
    assert cells.get_clip_path() is not None
    np.testing.assert_array_equal(cells.get_array(), np.tile(t.areas(), 9))
    lx, ly, _ = t.box
    x0, x1 = ax.get_xlim()
    assert x0 < 0 < lx < x1 and x1 - x0 < 1.2 * lx  # limits follow the box, not the images


def test_free_boundary_is_highlighted(disordered_free):
    t = disordered_free
    ax = plot.tissue(t, boundary=True)
    (line,) = [c for c in ax.collections if isinstance(c, LineCollection)]
    n_free = int((t.edges[:, 3] == -1).sum())
    assert len(line.get_segments()) == n_free > 0
    assert isinstance(ax.collections[-1], PolyCollection)  # the cells stay the last collection


def test_motility_needs_a_simulation_and_offset_moves_the_drawing():
    sim = av.Simulation(av.Tissue.voronoi(30, seed=1), av.Model(),
                        motility=av.motility.ExponentialGradient(m0=0.02, length=3.0))
    ax = plot.tissue(sim, color_by="motility", offset=(10.0, -5.0))
    np.testing.assert_array_equal(ax.collections[-1].get_array(), sim.cell_motilities())
    np.testing.assert_allclose(ax.collections[-1].get_paths()[0].vertices[:-1],
                               sim.tissue.polygons()[0] + (10.0, -5.0))
    with pytest.raises(ValueError, match="pass the Simulation"):
        plot.tissue(sim.tissue, color_by="motility")


def test_bad_input_names_the_argument_and_the_fix(disordered_free):
    t = disordered_free
    with pytest.raises(ValueError, match=r"color_by has shape \(3,\); it needs one value per cell"):
        plot.tissue(t, color_by=[1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match=r"color_by='volume' is not a cell quantity; use one of 'area'"):
        plot.tissue(t, color_by="volume")
    with pytest.raises(TypeError, match="t must be a Tissue or a Simulation"):
        plot.tissue(t.vertices)
    with pytest.raises(ValueError, match="clim or norm"):
        from matplotlib.colors import Normalize
        plot.tissue(t, color_by="area", clim=(0, 1), norm=Normalize(0, 1))
    with pytest.raises(ValueError, match="offset"):
        plot.tissue(t, offset=(1.0,))


def test_gallery_example_writes_a_png(tmp_path):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    r = subprocess.run([sys.executable, str(ROOT / "examples" / "gallery" / "plot_tissues.py"), "--out",
                        str(tmp_path)], capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    png = tmp_path / "plot_tissues.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    from PIL import Image

    with Image.open(png) as im:
        w, h = im.size
        assert w > 600 and h > 300
        pixels = np.asarray(im.convert("RGB")).reshape(-1, 3)
        assert len(np.unique(pixels, axis=0)) > 50  # cells in many colours, not a blank page
    source = (ROOT / "examples" / "gallery" / "plot_tissues.py").read_text()
    assert source.startswith('"""\nDrawing tissues\n===============')  # sphinx-gallery: title first
