r"""Conversion to and from `tyssue <https://github.com/DamCB/tyssue>`_ planar sheets.

tyssue stores a 2-D sheet as three :class:`pandas.DataFrame` objects, its *datasets*:

- ``vert`` (index ``vert``): ``x``, ``y``, ``is_active``;
- ``edge`` (index ``edge``): one row per *half-edge*, ``srce`` → ``trgt`` (rows of ``vert``)
  running counter-clockwise around ``face``; an edge between two cells is two half-edges, an
  edge of the free boundary one;
- ``face`` (index ``face``): ``x``, ``y`` (the mean of its vertices), ``area``, ``perimeter``,
  ``num_sides``, ``is_alive``.

A periodic sheet sets ``settings["boundaries"] = {"x": [x_min, x_max], "y": [y_min, y_max]}``;
tyssue then takes each edge vector as the minimum image (``dx``, ``dy``) and keeps the vertices
in ``(min, max]``. tyssue has no sheared box, so a tissue with a tilted box is refused.

Energy mapping
--------------
activevertex's :math:`U = \sum_c \lambda (A_c - A_0)^2 + \beta P_c^2 + \gamma P_c` is tyssue's
``model_factory([FaceAreaElasticity, PerimeterElasticity, LineTension])`` with

==========================  ===========================  ===============================================
tyssue column               value                        why
==========================  ===========================  ===============================================
``area_elasticity`` (face)  :math:`K_A = 2\lambda`       tyssue's term is :math:`\tfrac12 K_A (A - A_0)^2`
``prefered_area`` (face)    :math:`A_0`
``perimeter_elasticity``    :math:`K_P = 2\beta`         :math:`\tfrac12 K_P (P - P_0)^2`
``prefered_perimeter``      :math:`P_0 = 0`
``line_tension`` (edge)     :math:`\Lambda = 2\gamma`    :math:`\Lambda \ell / 2` per half-edge: a face collects :math:`\Lambda P / 2`
``nrj_norm_factor``         1                            tyssue divides energy and gradient by it
``viscosity`` (vert)        :math:`\eta`                 the friction of tyssue's ``EulerSolver``
==========================  ===========================  ===============================================

A free-boundary edge is one half-edge in tyssue and one cell's edge here, so the mapping holds
there too. ``Model(boundary_tension=Λ_b)`` adds :math:`2\Lambda_b` to the ``line_tension`` of
free-boundary half-edges (:func:`to_tyssue` with ``model``). Units are unchanged (lengths in
:math:`\sqrt{A_0}`, energies in :math:`\lambda A_0^2`). Against tyssue 1.1.0 the energies and
gradients agree to a few 1e-14 on free and periodic sheets (the tyssue tests in
``tests/test_interop.py``, which run where tyssue is installed).

pandas is an optional dependency: ``pip install "activevertex[interop]"``. tyssue itself is
never one; where it is importable, :func:`to_tyssue` returns its :class:`tyssue.Sheet`.

Examples
--------
>>> import activevertex as av
>>> from activevertex import interop
>>> t = av.Tissue.hexagonal(4, 4, periodic=True)
>>> d = interop.to_tyssue(t, as_sheet=False)
>>> sorted(d), len(d["edge"]), d["settings"]["boundaries"]["y"][0]
(['edge', 'face', 'settings', 'vert'], 96, 0.0)
>>> back = interop.from_tyssue(d)
>>> bool((back.vertices == t.vertices).all()), back.box == t.box
(True, True)
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from activevertex.model import Model
from activevertex.tissue import Tissue

__all__ = ["from_tyssue", "to_tyssue", "tyssue_model", "tyssue_specs"]

_EXTRA = 'pip install "activevertex[interop]"'


def _pandas() -> Any:
    try:
        import pandas as pd
    except ImportError:
        raise ImportError(f"activevertex.interop needs pandas; {_EXTRA} (or pip install pandas)") from None
    return pd


def _tyssue_available() -> bool:
    try:
        import tyssue  # noqa: F401
    except ImportError:
        return False
    return True


def tyssue_specs(model: Model) -> dict[str, dict[str, Any]]:
    """tyssue specs giving ``model``'s energy (see the module's energy mapping).

    Parameters
    ----------
    model : Model
        The mechanics; ``boundary_tension`` must be 0 (a per-edge value, which
        ``to_tyssue(t, model)`` writes into the ``line_tension`` column).

    Returns
    -------
    dict
        ``{"face": ..., "edge": ..., "vert": ..., "settings": ...}`` for
        ``sheet.update_specs(specs, reset=True)``; moduli in units of ``λ A0²`` per area² / length².
    """
    if not isinstance(model, Model):
        raise TypeError(f"model must be an activevertex Model, got {type(model).__name__}")
    if model.boundary_tension != 0:
        raise ValueError("model.boundary_tension is a tension of free-boundary edges only, which uniform "
                         "specs cannot hold; use to_tyssue(tissue, model) to write per-edge line tensions")
    return {"face": {"area_elasticity": 2 * model.lam, "prefered_area": model.A0,
                     "perimeter_elasticity": 2 * model.beta, "prefered_perimeter": 0.0, "is_alive": 1},
            "edge": {"line_tension": 2 * model.gamma, "is_active": 1},
            "vert": {"viscosity": model.eta, "is_active": 1},
            "settings": {"nrj_norm_factor": 1.0}}


def tyssue_model() -> Any:
    """tyssue's model class with the activevertex energy terms (needs tyssue).

    Returns
    -------
    type
        ``model_factory([FaceAreaElasticity, PerimeterElasticity, LineTension])``: its
        ``compute_energy(sheet)`` is ``U`` and ``compute_gradient(sheet)`` is ``∇U`` (one row per
        vertex) for a sheet made by :func:`to_tyssue` with a model.
    """
    try:
        from tyssue.dynamics import effectors, model_factory
    except ImportError:
        raise ImportError("tyssue_model needs tyssue; pip install tyssue") from None
    return model_factory([effectors.FaceAreaElasticity, effectors.PerimeterElasticity, effectors.LineTension])


def _min_image(d: np.ndarray, box: tuple[float, float, float] | None) -> np.ndarray:
    if box is None:
        return d
    lx, ly, _ = box
    out = d.copy()
    out[:, 0] -= lx * np.round(d[:, 0] / lx)
    out[:, 1] -= ly * np.round(d[:, 1] / ly)
    return out


def to_tyssue(tissue: Tissue, model: Model | None = None, *, as_sheet: bool | None = None,
              identifier: str = "activevertex") -> Any:
    """A tissue as a tyssue planar sheet (or its datasets), in tyssue's column names.

    Parameters
    ----------
    tissue : Tissue
        Free or periodic; a periodic box must not be tilted (tyssue has no sheared box).
    model : Model, optional
        Also write the mechanics as columns (``area_elasticity``, ``prefered_area``,
        ``perimeter_elasticity``, ``prefered_perimeter``, ``line_tension``, ``viscosity``; see the
        module's energy mapping) and ``settings["nrj_norm_factor"] = 1``.
    as_sheet : bool, optional
        ``True``: return a :class:`tyssue.Sheet` (ImportError without tyssue); ``False``: the
        datasets; ``None`` (default): a Sheet where tyssue is importable, else the datasets.
    identifier : str
        The Sheet's name.

    Returns
    -------
    tyssue.Sheet or dict
        A Sheet with planar specs, ``coords=["x", "y"]`` and its geometry updated by
        ``PlanarGeometry``; or ``{"vert", "edge", "face"}`` DataFrames plus ``"settings"`` (a
        dict, with ``"boundaries"`` if periodic): ``tyssue.Sheet(name, {k: d[k] for k in
        ("vert", "edge", "face")}, specs)`` with ``specs["settings"] = d["settings"]`` rebuilds it.
        Vertex ``i`` is row ``i`` of ``tissue.vertices``, face ``c`` is ``tissue.cells[c]``, and each
        face's half-edges follow its ring from ``tissue.cells[c][0]``. In the datasets, edges carry
        ``dx``, ``dy`` (minimum image), ``length``; faces ``x``, ``y`` (mean of the unwrapped ring),
        ``area``, ``perimeter``, ``num_sides``.
    """
    if not isinstance(tissue, Tissue):
        raise TypeError(f"tissue must be an activevertex Tissue, got {type(tissue).__name__}")
    if model is not None and not isinstance(model, Model):
        raise TypeError(f"model must be an activevertex Model or None, got {type(model).__name__}")
    box = tissue.box
    if box is not None and box[2] != 0:
        raise ValueError(f"tissue: tyssue has no sheared box, and this box has tilt {box[2]:g}; "
                         "undo the shear first, e.g. tissue.with_box((Lx, Ly, 0.0))")
    pd = _pandas()
    sheet = _tyssue_available() if as_sheet is None else bool(as_sheet)
    v = tissue.vertices
    off, idx = tissue.cells_csr
    nv, nf = len(v), len(off) - 1
    sides = np.diff(off)
    face = np.repeat(np.arange(nf), sides)
    pos = np.arange(len(idx))
    nxt = pos + 1
    last = off[1:] - 1
    nxt[last] = off[:-1]
    srce, trgt = idx, idx[nxt]
    d = _min_image(v[trgt] - v[srce], box)
    length = np.hypot(d[:, 0], d[:, 1])
    # Unwrapped ring positions (prefix sums of the edge vectors from each ring's first vertex).
    steps = np.where((pos == off[face])[:, None], 0.0, np.roll(d, 1, axis=0))
    unwrapped = v[idx[off[face]]] + _segment_cumsum(steps, off)
    centre = np.add.reduceat(unwrapped, off[:-1], axis=0) / sides[:, None]

    vert = pd.DataFrame({"x": v[:, 0], "y": v[:, 1], "is_active": np.ones(nv, dtype=np.int64)},
                        index=pd.RangeIndex(nv, name="vert"))
    edge = pd.DataFrame({"srce": srce.astype(np.int64), "trgt": trgt.astype(np.int64),
                         "face": face.astype(np.int64), "dx": d[:, 0], "dy": d[:, 1], "length": length,
                         "is_active": np.ones(len(idx), dtype=np.int64)},
                        index=pd.RangeIndex(len(idx), name="edge"))
    facedf = pd.DataFrame({"x": centre[:, 0], "y": centre[:, 1], "area": tissue.areas(),
                           "perimeter": tissue.perimeters(), "num_sides": sides.astype(np.int64),
                           "is_alive": np.ones(nf, dtype=np.int64)},
                          index=pd.RangeIndex(nf, name="face"))
    settings: dict[str, Any] = {}
    if box is not None:
        settings["boundaries"] = {"x": [0.0, float(box[0])], "y": [0.0, float(box[1])]}
    if model is not None:
        facedf["area_elasticity"] = 2 * model.lam
        facedf["prefered_area"] = model.A0
        facedf["perimeter_elasticity"] = 2 * model.beta
        facedf["prefered_perimeter"] = 0.0
        keys = srce.astype(np.int64) * nv + trgt
        opposite = np.isin(trgt.astype(np.int64) * nv + srce, keys)
        edge["line_tension"] = 2 * model.gamma + np.where(opposite, 0.0, 2 * model.boundary_tension)
        vert["viscosity"] = model.eta
        settings["nrj_norm_factor"] = 1.0
    datasets = {"vert": vert, "edge": edge, "face": facedf}
    if not sheet:
        return {**datasets, "settings": settings}
    try:
        from tyssue import PlanarGeometry, Sheet
        from tyssue.config.geometry import planar_spec
    except ImportError:
        raise ImportError("to_tyssue(as_sheet=True) needs tyssue; pip install tyssue") from None
    specs = planar_spec()
    specs["settings"].update(settings)
    if model is not None:
        specs["face"].update({k: facedf[k].iloc[0] for k in
                              ("area_elasticity", "prefered_area", "perimeter_elasticity", "prefered_perimeter")})
        specs["edge"]["line_tension"] = 2 * model.gamma
        specs["vert"]["viscosity"] = model.eta
    s = Sheet(identifier, datasets, specs=specs, coords=["x", "y"])
    # twice: PlanarGeometry.update_all takes the unit vectors from the lengths it found before
    PlanarGeometry.update_all(s)
    PlanarGeometry.update_all(s)
    return s


def _label(x: Any) -> Any:
    """A table label for a message: numpy scalars as plain Python values."""
    return x.item() if isinstance(x, np.generic) else x


def _segment_cumsum(steps: np.ndarray, off: np.ndarray) -> np.ndarray:
    """Cumulative sums of ``steps`` restarting at each segment start ``off[:-1]``."""
    c = np.cumsum(steps, axis=0)
    seg = np.repeat(np.arange(len(off) - 1), np.diff(off))
    before = np.vstack([np.zeros((1, steps.shape[1])), c])[off[:-1]]
    return c - before[seg]


def from_tyssue(obj: Any, boundaries: Mapping[str, Any] | None = None) -> Tissue:
    """A tyssue planar sheet (a :class:`tyssue.Sheet` or its datasets) as a :class:`Tissue`.

    Parameters
    ----------
    obj : tyssue.Sheet or mapping
        A Sheet, or a mapping with ``"vert"`` (``x``, ``y``), ``"edge"`` (``srce``, ``trgt``,
        ``face``) and ``"face"`` DataFrames and optionally ``"settings"`` (as
        :func:`to_tyssue` returns). Other columns (masks, mechanics) are not read.
    boundaries : mapping, optional
        ``{"x": [x_min, x_max], "y": [y_min, y_max]}`` for a periodic sheet, overriding the
        settings' ``"boundaries"`` (tyssue's HDF5 datasets do not store settings).

    Returns
    -------
    Tissue
        Cell ``c`` is row ``c`` of the face table, its ring starts at the face's first half-edge
        (in edge-table order); vertices keep the vertex table's row order, less those in no face.
        A periodic sheet becomes the box ``(x_max − x_min, y_max − y_min)``, translated so that it
        starts at the origin; periodic along both axes only.

    Raises
    ------
    ValueError
        A face whose half-edges do not form one closed ring (an open border face of an
        unsanitised sheet: call ``sheet.sanitize(trim_borders=True)``), a half-edge naming a
        missing vertex or face, a 3-D sheet, or a mesh that is not a valid tissue (clockwise or
        overlapping faces; the message names the cell).
    """
    pd = _pandas()
    if hasattr(obj, "datasets") and hasattr(obj, "settings"):
        data, settings = obj.datasets, obj.settings
    elif isinstance(obj, Mapping):
        data, settings = obj, obj.get("settings") or {}
    else:
        raise TypeError(f"obj must be a tyssue Sheet or a mapping of its datasets, got {type(obj).__name__}")
    for part in ("vert", "edge", "face"):
        if part not in data or not isinstance(data[part], pd.DataFrame):
            raise ValueError(f"obj: the {part!r} dataset (a pandas DataFrame) is missing")
    vert, edge, face = data["vert"], data["edge"], data["face"]
    for name, df, cols in (("vert", vert, ("x", "y")), ("edge", edge, ("srce", "trgt", "face"))):
        missing = [c for c in cols if c not in df.columns]
        if missing:
            raise ValueError(f"obj: the {name!r} dataset has no column(s) {missing}")
    if "z" in vert.columns and np.ptp(vert["z"].to_numpy(dtype=np.float64)) > 0:
        raise ValueError("obj: a 3-D sheet (its vertices' z differ); only planar sheets convert")
    bnd = boundaries if boundaries is not None else settings.get("boundaries")
    pos = vert[["x", "y"]].to_numpy(dtype=np.float64)
    box: tuple[float, float] | None = None
    if bnd is not None:
        if set(bnd) != {"x", "y"}:
            raise ValueError(f"boundaries: an activevertex box is periodic along x and y, got axes {sorted(bnd)}")
        lo = np.array([float(bnd["x"][0]), float(bnd["y"][0])])
        hi = np.array([float(bnd["x"][1]), float(bnd["y"][1])])
        if not np.all(hi > lo):
            raise ValueError(f"boundaries: each axis needs [min, max] with max > min, got {dict(bnd)}")
        box = (float(hi[0] - lo[0]), float(hi[1] - lo[1]))
        pos = pos - lo
    nv, nf, ne = len(vert), len(face), len(edge)
    if ne == 0 or nf == 0:
        raise ValueError("obj: the sheet has no faces or no half-edges")
    srce = vert.index.get_indexer(edge["srce"])
    trgt = vert.index.get_indexer(edge["trgt"])
    fidx = face.index.get_indexer(edge["face"])
    for name, a, col in (("vertex", srce, "srce"), ("vertex", trgt, "trgt"), ("face", fidx, "face")):
        if np.any(a < 0):
            bad = edge.index[a < 0][0]
            raise ValueError(f"obj: half-edge {_label(bad)!r} names a {name} ({col} = {_label(edge.loc[bad, col])!r}) "
                             f"that is not in the {'vert' if name == 'vertex' else 'face'} table")
    srce, trgt, fidx = srce.astype(np.int64), trgt.astype(np.int64), fidx.astype(np.int64)
    key = fidx * nv + srce
    order = np.argsort(key, kind="stable")
    sk = key[order]
    dup = np.flatnonzero(sk[1:] == sk[:-1])
    if len(dup):
        e = order[dup[0]]
        raise ValueError(f"obj: face {_label(face.index[fidx[e]])!r} has two half-edges leaving vertex "
                         f"{_label(vert.index[srce[e]])!r}")
    want = fidx * nv + trgt
    at = np.minimum(np.searchsorted(sk, want), ne - 1)
    open_ = sk[at] != want
    counts = np.bincount(fidx, minlength=nf)
    if np.any(open_) or np.any(counts < 3):
        f = fidx[np.flatnonzero(open_)[0]] if np.any(open_) else int(np.flatnonzero(counts < 3)[0])
        raise ValueError(f"obj: the half-edges of face {_label(face.index[f])!r} do not form a closed ring of at least "
                         "three edges (an open border face? call sheet.sanitize(trim_borders=True) first)")
    nxt = order[at]
    _, first = np.unique(fidx, return_index=True)
    cur = first.copy()
    width = int(counts.max())
    rings = np.empty((nf, width), dtype=np.int64)
    seen = np.zeros(ne, dtype=np.int64)
    for k in range(width):
        live = counts > k
        rings[live, k] = srce[cur[live]]
        np.add.at(seen, cur[live], 1)
        cur = np.where(live, nxt[cur], cur)
    if np.any(seen != 1) or np.any(cur != first):
        f = fidx[np.flatnonzero(seen != 1)[0]] if np.any(seen != 1) else int(np.flatnonzero(cur != first)[0])
        raise ValueError(f"obj: the half-edges of face {_label(face.index[f])!r} form more than one ring")
    used = np.zeros(nv, dtype=bool)
    used[srce] = True
    remap = np.cumsum(used) - 1
    cells = [remap[rings[f, :counts[f]]] for f in range(nf)]
    try:
        return Tissue.from_arrays(pos[used], cells, box=box)
    except ValueError as e:
        raise ValueError(f"obj: the sheet is not a valid tissue (cell c is face row c): {e}") from e
