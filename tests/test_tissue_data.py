"""Per-cell tables, edge and neighbour lists of a Tissue."""

import sys

import activevertex as av
import numpy as np
import pytest


def ring_edges(t):
    """Directed edges a -> b of every ring, with their cell: the independent reference."""
    return {(int(a), int(b)): c for c, r in enumerate(t.cells) for a, b in zip(r, np.roll(r, -1))}


@pytest.fixture(params=["free", "periodic", "sheared", "hexagonal"])
def tissue(request, disordered_free, disordered_periodic):
    if request.param == "free":
        return disordered_free
    if request.param == "periodic":
        return disordered_periodic
    if request.param == "sheared":
        lx, ly, _ = disordered_periodic.box
        return disordered_periodic.with_box((lx, ly, 1.3))
    return av.Tissue.hexagonal(6, 6, periodic=True)


def test_edges_satisfy_euler_and_list_each_edge_once_with_its_cells(tissue):
    t = tissue
    e = t.edges
    assert e.dtype == np.int64 and e.shape[1] == 4
    euler = t.n_vertices - len(e) + t.n_cells
    assert euler == (0 if t.periodic else 1)  # torus / disc
    directed = ring_edges(t)
    undirected = {frozenset(k) for k in directed}
    assert len(e) == len(undirected) == len({frozenset(r[:2]) for r in e.tolist()})
    for v0, v1, left, right in e.tolist():
        assert directed[(v0, v1)] == left  # counter-clockwise around left
        if right == -1:
            assert (v1, v0) not in directed
        else:
            assert directed[(v1, v0)] == right and left < right
    interior = e[e[:, 3] >= 0]
    assert 2 * len(interior) + (len(e) - len(interior)) == sum(len(r) for r in t.cells)
    if t.periodic:
        assert len(interior) == len(e)  # no free boundary in a box
    else:
        free = e[e[:, 3] == -1]
        b = t.boundary_vertices()
        assert b[free[:, :2]].all() and set(np.flatnonzero(b)) == set(free[:, :2].ravel())


def test_neighbours_are_the_cells_sharing_an_edge(tissue):
    t = tissue
    n = t.neighbours
    assert n.dtype == np.int64 and n.shape[1] == 2 and np.all(n[:, 0] < n[:, 1])
    assert len(np.unique(n, axis=0)) == len(n)
    adj = np.zeros((t.n_cells, t.n_cells), dtype=bool)
    adj[n[:, 0], n[:, 1]] = True
    adj |= adj.T
    directed = ring_edges(t)
    ref = np.zeros_like(adj)
    for (a, b), c in directed.items():
        d = directed.get((b, a))
        if d is not None and d != c:
            ref[c, d] = True
    assert np.array_equal(ref, ref.T)
    assert np.array_equal(adj, ref)


def test_hexagonal_counts():
    t = av.Tissue.hexagonal(6, 6, periodic=True)
    assert len(t.edges) == 3 * t.n_cells and len(t.neighbours) == 3 * t.n_cells
    assert np.all(np.bincount(t.neighbours.ravel(), minlength=t.n_cells) == 6)


def test_dataframe_columns_equal_the_tissue_arrays(tissue):
    pytest.importorskip("pandas")
    t = tissue
    df = t.to_dataframe()
    assert list(df.columns) == ["id", "area", "perimeter", "shape_index", "n_sides", "x", "y"]
    assert len(df) == t.n_cells
    np.testing.assert_array_equal(df["id"].to_numpy(), t.cell_ids)
    np.testing.assert_array_equal(df["area"].to_numpy(), t.areas())
    np.testing.assert_array_equal(df["perimeter"].to_numpy(), t.perimeters())
    np.testing.assert_array_equal(df["shape_index"].to_numpy(), t.shape_index())
    np.testing.assert_array_equal(df["n_sides"].to_numpy(), [len(r) for r in t.cells])
    np.testing.assert_array_equal(df[["x", "y"]].to_numpy(), t.centroids())


def test_simulation_dataframe_adds_motility():
    pytest.importorskip("pandas")
    sim = av.Simulation(av.Tissue.voronoi(30, seed=1), av.Model(),
                        motility=av.motility.ExponentialGradient(m0=0.02, length=3.0))
    sim.run(0.1)
    df = sim.to_dataframe()
    assert list(df.columns)[-1] == "motility"
    np.testing.assert_array_equal(df["motility"].to_numpy(), sim.cell_motilities())
    np.testing.assert_array_equal(df["area"].to_numpy(), sim.tissue.areas())


def test_dataframe_without_pandas_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas now raises ImportError
    with pytest.raises(ImportError, match=r"activevertex\[dataframe\]"):
        av.Tissue.hexagonal(2, 2).to_dataframe()
