"""activevertex.interop: tyssue datasets round trip (always) and parity with real tyssue (where installed)."""

import pathlib
import runpy
import sys
import types

import activevertex as av
import numpy as np
import pytest

pd = pytest.importorskip("pandas")
from activevertex import interop  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
# tyssue 1.1 calls numpy and pandas in ways they deprecate; those warnings are tyssue's own.
tyssue_warnings = pytest.mark.filterwarnings("ignore::DeprecationWarning:tyssue", "ignore::FutureWarning:tyssue")


def _same(a: av.Tissue, b: av.Tissue) -> None:
    np.testing.assert_array_equal(a.vertices, b.vertices)
    assert len(a.cells) == len(b.cells)
    for ra, rb in zip(a.cells, b.cells):
        np.testing.assert_array_equal(ra, rb)
    assert a.box == b.box


@pytest.fixture(params=["free", "periodic"])
def tissue(request, disordered_free, disordered_periodic):
    return disordered_free if request.param == "free" else disordered_periodic


def test_round_trip_through_datasets(tissue):
    d = interop.to_tyssue(tissue, as_sheet=False)
    assert set(d) == {"vert", "edge", "face", "settings"}
    assert {"x", "y"} <= set(d["vert"].columns) and {"srce", "trgt", "face"} <= set(d["edge"].columns)
    assert [d[k].index.name for k in ("vert", "edge", "face")] == ["vert", "edge", "face"]
    assert len(d["edge"]) == sum(len(c) for c in tissue.cells)
    np.testing.assert_allclose(d["face"]["area"], tissue.areas(), rtol=0, atol=0)
    np.testing.assert_allclose(d["edge"].groupby("face")["length"].sum(), tissue.perimeters(), atol=1e-12)
    if tissue.periodic:
        assert d["settings"]["boundaries"] == {"x": [0.0, tissue.box[0]], "y": [0.0, tissue.box[1]]}
    else:
        assert "boundaries" not in d["settings"]
    back = interop.from_tyssue(d)
    _same(tissue, back)
    np.testing.assert_array_equal(back.areas(), tissue.areas())


def test_from_tyssue_reads_tyssue_layout(disordered_periodic):
    """A sheet as tyssue keeps it: shuffled half-edges, a non-zero box origin, vertex labels that
    are not row numbers, an unused vertex, no settings (boundaries given instead)."""
    t = disordered_periodic
    d = interop.to_tyssue(t, as_sheet=False)
    lo = np.array([-0.1, 2.5])
    vert = d["vert"].copy()
    vert[["x", "y"]] += lo
    vert.index = pd.Index(vert.index * 3 + 7, name="vert")
    vert.loc[10**6] = [0.0, 0.0, 1]
    edge = d["edge"].sample(frac=1.0, random_state=3)
    edge["srce"] = edge["srce"] * 3 + 7
    edge["trgt"] = edge["trgt"] * 3 + 7
    bnd = {"x": [lo[0], lo[0] + t.box[0]], "y": [lo[1], lo[1] + t.box[1]]}
    back = interop.from_tyssue({"vert": vert, "edge": edge, "face": d["face"]}, boundaries=bnd)
    assert back.box == t.box and back.n_vertices == t.n_vertices
    np.testing.assert_allclose(back.vertices, t.vertices, atol=1e-12)
    np.testing.assert_allclose(back.areas(), t.areas(), atol=1e-12)
    np.testing.assert_allclose(av.Model().energy(back), av.Model().energy(t), rtol=1e-12)


def test_model_columns_and_specs():
    t = av.Tissue.hexagonal(3, 3)
    m = av.Model(lam=1.5, A0=0.9, beta=0.2, gamma=-0.5, eta=2.0, boundary_tension=0.1)
    d = interop.to_tyssue(t, m, as_sheet=False)
    assert (d["face"]["area_elasticity"] == 3.0).all() and (d["face"]["perimeter_elasticity"] == 0.4).all()
    assert (d["face"]["prefered_area"] == 0.9).all() and (d["face"]["prefered_perimeter"] == 0.0).all()
    assert (d["vert"]["viscosity"] == 2.0).all() and d["settings"]["nrj_norm_factor"] == 1.0
    # Half-edges without an opposite are the free boundary: they carry 2 (γ + Λ_b).
    e = d["edge"]
    pairs = set(zip(e["srce"], e["trgt"]))
    border = np.array([(t_, s) not in pairs for s, t_ in zip(e["srce"], e["trgt"])])
    np.testing.assert_allclose(e["line_tension"][border], 2 * (-0.5 + 0.1))
    np.testing.assert_allclose(e["line_tension"][~border], -1.0)
    # the mapped energy, summed from the datasets as tyssue's effectors would
    f = d["face"]
    u = (0.5 * f["area_elasticity"] * (f["area"] - f["prefered_area"]) ** 2).sum() \
        + (0.5 * f["perimeter_elasticity"] * f["perimeter"] ** 2).sum() + (e["line_tension"] * e["length"] / 2).sum()
    assert u == pytest.approx(m.energy(t), rel=1e-12)
    with pytest.raises(ValueError, match="boundary_tension"):
        interop.tyssue_specs(m)
    s = interop.tyssue_specs(av.Model(lam=1.5, beta=0.2, gamma=-0.5))
    assert s["face"]["area_elasticity"] == 3.0 and s["edge"]["line_tension"] == -1.0


def test_errors():
    t = av.Tissue.hexagonal(4, 4, periodic=True)
    with pytest.raises(ValueError, match="tilt"):
        interop.to_tyssue(t.with_box((t.box[0], t.box[1], 0.3)), as_sheet=False)
    with pytest.raises(TypeError, match="Tissue"):
        interop.to_tyssue(t.vertices)
    with pytest.raises(TypeError, match="Sheet"):
        interop.from_tyssue(42)
    d = interop.to_tyssue(av.Tissue.hexagonal(3, 3), as_sheet=False)
    with pytest.raises(ValueError, match="'edge' dataset"):
        interop.from_tyssue({"vert": d["vert"], "face": d["face"]})
    open_face = {**d, "edge": d["edge"].drop(index=0)}
    with pytest.raises(ValueError, match="closed ring.*sanitize"):
        interop.from_tyssue(open_face)
    bad = d["edge"].copy()
    bad.loc[0, "srce"] = 999
    with pytest.raises(ValueError, match="half-edge 0 names a vertex"):
        interop.from_tyssue({**d, "edge": bad})
    cw = d["edge"].copy()
    cw[["srce", "trgt"]] = cw[["trgt", "srce"]].to_numpy()
    with pytest.raises(ValueError, match="not a valid tissue"):
        interop.from_tyssue({**d, "edge": cw})
    with pytest.raises(ValueError, match="along x and y"):
        interop.from_tyssue(d, boundaries={"x": [0, 5]})


def test_missing_pandas_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(ImportError, match=r"activevertex\[interop\]"):
        interop.to_tyssue(av.Tissue.hexagonal(2, 2), as_sheet=False)


def test_as_sheet_without_tyssue(monkeypatch):
    monkeypatch.setitem(sys.modules, "tyssue", None)
    t = av.Tissue.hexagonal(2, 2)
    assert isinstance(interop.to_tyssue(t), dict)
    with pytest.raises(ImportError, match="tyssue"):
        interop.to_tyssue(t, as_sheet=True)


@tyssue_warnings
def test_gallery_example_runs(monkeypatch, capsys):
    monkeypatch.setattr(sys, "argv", ["tyssue_roundtrip.py"])
    runpy.run_path(str(ROOT / "examples" / "gallery" / "tyssue_roundtrip.py"), run_name="__main__")
    assert "round trip exact: True" in capsys.readouterr().out


# ---- against real tyssue 1.1 (needs pandas < 3; not in CI) ---------------------------------
def _tyssue():
    import importlib.util

    if importlib.util.find_spec("tyssue") is None:
        pytest.skip("tyssue is not installed")
    if "tyssue._mesh_generation" not in sys.modules and importlib.util.find_spec("tyssue._mesh_generation") is None:
        # built without its C++ (CGAL) extension, which only 3-D generators need
        stub = types.ModuleType("tyssue._mesh_generation")
        stub.make_spherical = None
        sys.modules["tyssue._mesh_generation"] = stub
    return pytest.importorskip("tyssue")


@tyssue_warnings
@pytest.mark.parametrize("boundary_tension", [0.0, 0.1])
def test_energy_and_gradient_equal_tyssue(tissue, boundary_tension):
    tyssue = _tyssue()
    if tissue.periodic and boundary_tension:
        pytest.skip("a periodic tissue has no free boundary")
    m = av.Model(lam=1.3, A0=1.1, beta=0.15, gamma=-0.9, boundary_tension=boundary_tension)
    sheet = interop.to_tyssue(tissue, m)
    assert isinstance(sheet, tyssue.Sheet)
    assert (sheet.settings.get("boundaries") is not None) == tissue.periodic
    model = interop.tyssue_model()
    e_ty = float(model.compute_energy(sheet))
    g_ty = model.compute_gradient(sheet).to_numpy()
    e, f = m.energy(tissue), m.forces(tissue)
    np.testing.assert_allclose(sheet.face_df["area"], tissue.areas(), atol=1e-12)
    assert abs(e_ty - e) <= 1e-10 * max(1.0, abs(e)), (e_ty, e)
    assert np.abs(-g_ty - f).max() <= 1e-10, np.abs(-g_ty - f).max()
    print(f"tyssue parity ({'periodic' if tissue.periodic else 'free'}, Λ_b = {boundary_tension}): "
          f"|ΔU| = {abs(e_ty - e):.2e} (U = {e:.6f}), max |Δ∇U| = {np.abs(-g_ty - f).max():.2e}")
    # and back: tyssue's own geometry pass leaves the mesh unchanged
    back = interop.from_tyssue(sheet)
    np.testing.assert_allclose(back.vertices, tissue.vertices, atol=1e-12)
    assert back.box == tissue.box
    for ra, rb in zip(back.cells, tissue.cells):
        np.testing.assert_array_equal(ra, rb)


@tyssue_warnings
def test_tyssue_planar_sheet_converts():
    """tyssue's own generator: its sanitised planar sheet converts, with the same energy."""
    tyssue = _tyssue()
    from tyssue import PlanarGeometry

    sheet = tyssue.Sheet.planar_sheet_2d("t", 8, 8, 1.0, 1.0)
    sheet.sanitize(trim_borders=True)
    PlanarGeometry.update_all(sheet)
    m = av.Model()
    sheet.update_specs(interop.tyssue_specs(m), reset=True)
    PlanarGeometry.update_all(sheet)
    t = interop.from_tyssue(sheet)
    assert t.n_cells == sheet.Nf
    model = interop.tyssue_model()
    de = abs(m.energy(t) - float(model.compute_energy(sheet)))
    df = np.abs(-model.compute_gradient(sheet).to_numpy() - m.forces(t)).max()
    assert de <= 1e-10 and df <= 1e-10, (de, df)
    print(f"tyssue parity (planar_sheet_2d, {t.n_cells} cells): |ΔU| = {de:.2e}, max |Δ∇U| = {df:.2e}")
