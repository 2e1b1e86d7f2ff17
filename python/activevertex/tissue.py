"""Tissues: polygonal cells on a free boundary or in a (sheared) periodic box.

Lengths are in units of sqrt(A0); builders make cells of mean area 1.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.spatial import Voronoi

from activevertex import _core
from activevertex._checks import finite, points

Box = tuple[float, float] | tuple[float, float, float]


def _box3(box: Any) -> tuple[float, float, float] | None:
    if box is None:
        return None
    b = tuple(box)
    if len(b) not in (2, 3):
        raise ValueError(f"box must be (Lx, Ly) or (Lx, Ly, tilt), got {box!r}")
    lx = finite("box Lx", b[0], positive=True)
    ly = finite("box Ly", b[1], positive=True)
    tilt = finite("box tilt", b[2]) if len(b) == 3 else 0.0
    return (lx, ly, tilt)


class Tissue:
    """A validated vertex mesh: positions, counter-clockwise cell rings, stable ids, box.

    A ``Tissue`` is a snapshot: its arrays are fresh copies, and simulations never change it.

    Examples
    --------
    >>> import activevertex as av
    >>> t = av.Tissue.hexagonal(4, 4)
    >>> t.n_cells, round(float(t.areas().mean()), 12)
    (16, 1.0)
    """

    __slots__ = ("_mesh",)

    def __init__(self, mesh: _core.Mesh) -> None:
        if not isinstance(mesh, _core.Mesh):
            raise TypeError("Tissue(...) wraps a native mesh; build one with Tissue.hexagonal, "
                            "Tissue.voronoi or Tissue.from_arrays")
        self._mesh = mesh

    # ---- builders -------------------------------------------------------------------------
    @classmethod
    def hexagonal(cls, nx: int, ny: int, periodic: bool = False) -> Tissue:
        """Regular honeycomb of ``nx × ny`` unit-area hexagons (periodic: ``ny`` even ≥ 4, ``nx`` ≥ 3)."""
        for name, n in (("nx", nx), ("ny", ny)):
            if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
                raise ValueError(f"{name} must be a positive integer, got {n!r}")
        return cls(_core.Mesh.hexagonal(int(nx), int(ny), bool(periodic)))

    @classmethod
    def from_arrays(cls, vertices: Any, cells: Sequence[Any], box: Box | None = None) -> Tissue:
        """Build from ``(Nv, 2)`` positions and counter-clockwise rings of vertex indices.

        ``box=(Lx, Ly)`` or ``(Lx, Ly, tilt)`` makes the tissue periodic; ``tilt`` is the
        x-offset of the upper periodic image (a sheared box). Every invariant is checked and a
        violation raises ``ValueError`` naming it (clockwise or self-crossing cells, vertices
        in no cell, edges in more than two cells, non-manifold vertices, overlaps, holes).
        """
        v = points("vertices", vertices)
        if isinstance(cells, np.ndarray) and cells.ndim == 2:
            cells = list(cells)
        rings = []
        for k, c in enumerate(cells):
            try:
                r = np.asarray(c).ravel()
            except (TypeError, ValueError) as e:
                raise TypeError(f"cells[{k}] must be a sequence of integer vertex indices: {e}") from None
            if r.size and r.dtype.kind not in "iu":
                # Floats would be truncated silently, booleans read as 0/1.
                raise TypeError(f"cells[{k}] must hold integer vertex indices, got dtype {r.dtype} "
                                f"({r[:4].tolist()}...); pass integers, e.g. np.asarray(ring, dtype=int) "
                                "if the values are whole")
            if r.dtype.kind == "u" and r.size and r.max() > np.iinfo(np.int64).max:
                raise ValueError(f"cells[{k}] has vertex index {int(r.max())}, outside 0..{len(v) - 1} "
                                 "(the rows of vertices)")
            rings.append(r.astype(np.int64))
        if not rings:
            raise ValueError("cells is empty; a tissue needs at least one cell")
        offsets = np.concatenate([[0], np.cumsum([len(r) for r in rings])]).astype(np.int64)
        indices = np.concatenate(rings).astype(np.int64)
        return cls(_core.Mesh.from_arrays(v, offsets, indices, _box3(box)))

    @classmethod
    def voronoi(cls, n_cells: int, aspect: float = 1.0, periodic: bool = False, seed: int = 0,
                relax: int = 3, shape: str = "rectangle") -> Tissue:
        """Disordered tissue: Voronoi cells of random points, Lloyd-relaxed ``relax`` times.

        Periodic: an ``Lx × Ly`` box with ``Lx / Ly = aspect`` and ``Lx Ly = n_cells``.
        Free: the cells whose seed points fall in a rectangle of that aspect (``shape=
        "rectangle"``) or in a disc (``shape="disc"``) of area ``n_cells``, cut from a larger
        periodic tissue. Mean cell area is about 1 (exactly 1 when periodic).
        """
        if isinstance(n_cells, bool) or not isinstance(n_cells, (int, np.integer)) or n_cells < 1:
            raise ValueError(f"n_cells must be a positive integer, got {n_cells!r}")
        aspect = finite("aspect", aspect, positive=True)
        if shape not in ("rectangle", "disc"):
            raise ValueError(f"shape must be 'rectangle' or 'disc', got {shape!r}")
        if isinstance(relax, bool) or not isinstance(relax, (int, np.integer)) or relax < 0:
            raise ValueError(f"relax must be a non-negative integer, got {relax!r}")
        rng = np.random.default_rng(seed)
        if periodic:
            ly = np.sqrt(n_cells / aspect)
            lx = aspect * ly
            pts = rng.uniform((0, 0), (lx, ly), size=(n_cells, 2))
            verts, rings = _periodic_voronoi(pts, lx, ly, relax)
            try:
                return cls.from_arrays(verts, rings, box=(lx, ly))
            except ValueError as e:
                if min(lx, ly) >= 3.5:
                    raise
                # In a box narrower than about 3.5 cells a Voronoi cell can wrap onto itself.
                need = int(np.ceil(12.25 * max(aspect, 1 / aspect)))
                raise ValueError(f"n_cells: this periodic Voronoi tissue is too narrow ({min(lx, ly):.2f} cells across "
                                 f"its box's shorter side; n_cells={n_cells}, aspect={aspect:g}, seed={seed}), so its "
                                 f"cells wrap onto themselves. Use n_cells >= {need} at this aspect (3.5 cells "
                                 f"across) or another seed") from e
        # Free: cut from a periodic tissue with a margin of three cell rows on each side.
        h = np.sqrt(n_cells / aspect) if shape == "rectangle" else 2 * np.sqrt(n_cells / np.pi)
        w = aspect * h if shape == "rectangle" else h
        lx, ly = w + 6.0, h + 6.0
        n_all = int(round(lx * ly))
        pts = rng.uniform((0, 0), (lx, ly), size=(n_all, 2))
        verts, rings = _periodic_voronoi(pts, lx, ly, relax)
        centre = np.array([lx / 2, ly / 2])
        cents = np.array([_ring_centroid(verts, r, lx, ly) for r in rings]) - centre
        norm = (np.maximum(np.abs(cents[:, 0]) / w, np.abs(cents[:, 1]) / h) if shape == "rectangle"
                else np.hypot(cents[:, 0], cents[:, 1]) / h)
        chosen = [rings[i] for i in sorted(_disc_patch(rings, np.argsort(norm, kind="stable")[:n_cells]))]
        used = np.unique(np.concatenate(chosen))
        remap = -np.ones(len(verts), dtype=np.int64)
        remap[used] = np.arange(len(used))
        return cls.from_arrays(verts[used], [remap[r] for r in chosen])

    # ---- data -----------------------------------------------------------------------------
    @property
    def vertices(self) -> np.ndarray:
        """Vertex positions, a fresh ``(Nv, 2)`` array (wrapped into the box if periodic)."""
        return self._mesh.vertices()

    @property
    def cells(self) -> list[np.ndarray]:
        """Counter-clockwise vertex rings, one int64 array per cell."""
        off, idx = self._mesh.cells_csr()
        return np.split(idx, off[1:-1])

    @property
    def cells_csr(self) -> tuple[np.ndarray, np.ndarray]:
        """Cell rings as CSR ``(offsets, indices)``."""
        return self._mesh.cells_csr()

    @property
    def box(self) -> tuple[float, float, float] | None:
        """``(Lx, Ly, tilt)`` if periodic, else ``None``."""
        return self._mesh.box

    @property
    def periodic(self) -> bool:
        """Whether the tissue lives in a periodic box."""
        return self._mesh.box is not None

    @property
    def vertex_ids(self) -> np.ndarray:
        """Stable vertex ids (never reused within a run)."""
        return self._mesh.vertex_ids()

    @property
    def cell_ids(self) -> np.ndarray:
        """Stable cell ids."""
        return self._mesh.cell_ids()

    @property
    def next_vertex_id(self) -> int:
        """The id the next vertex created by a T2 will get. Ids are never reused, so this can
        exceed ``vertex_ids.max() + 1`` (e.g. after the highest-id vertex was merged away)."""
        return int(self._mesh.next_vertex_id)

    @property
    def n_cells(self) -> int:
        """Number of cells."""
        return len(self._mesh.cell_ids())

    @property
    def n_vertices(self) -> int:
        """Number of vertices."""
        return len(self._mesh.vertex_ids())

    def areas(self) -> np.ndarray:
        """Cell areas ``A_c`` (shoelace), shape ``(n_cells,)``."""
        return self._mesh.areas()

    def perimeters(self) -> np.ndarray:
        """Cell perimeters ``P_c``, shape ``(n_cells,)``."""
        return self._mesh.perimeters()

    def centroids(self) -> np.ndarray:
        """Cell area centroids, shape ``(n_cells, 2)``."""
        return self._mesh.centroids()

    def shape_index(self) -> np.ndarray:
        """Cell shape index ``P_c / sqrt(A_c)``."""
        return self.perimeters() / np.sqrt(self.areas())

    def polygons(self, *, into_box: bool = True) -> list[np.ndarray]:
        """Each cell's ring of positions, unwrapped: a polygon that is not split by the box.

        In a periodic tissue consecutive vertices of a ring are taken as minimum images of
        each other (the rule the engine uses), so each polygon has the cell's area and
        perimeter and no edge longer than half the box. This is the one place polygons are
        unwrapped: :func:`activevertex.plot.tissue`, the movie and VTK writers use it.

        Parameters
        ----------
        into_box : bool
            Periodic tissues only: move each polygon by a lattice vector of the box so that
            its area centroid lies in the box (where :meth:`centroids` puts it). Else a
            polygon starts at its first vertex, which lies in the box.

        Returns
        -------
        list of ndarray
            One ``(n_sides, 2)`` array per cell, in the order of :attr:`cells` [length].
        """
        v = self.vertices
        box = self.box
        out = []
        for ring in self.cells:
            p = v[ring]
            if box is not None:
                lx, ly, tilt = box
                d = np.diff(p, axis=0)
                n2 = np.round(d[:, 1] / ly)
                d[:, 0] -= n2 * tilt
                d[:, 1] -= n2 * ly
                d[:, 0] -= np.round(d[:, 0] / lx) * lx
                p = np.vstack([p[:1], p[0] + np.cumsum(d, axis=0)])
                if into_box:
                    c = _polygon_centroid(p)
                    k2 = np.floor(c[1] / ly)
                    k1 = np.floor((c[0] - k2 * tilt - (c[1] - k2 * ly) * tilt / ly) / lx)
                    p = p - (k1 * lx + k2 * tilt, k2 * ly)
            out.append(p)
        return out

    @property
    def edges(self) -> np.ndarray:
        """Every edge once, with the cells on either side: a fresh ``(n_edges, 4)`` int64 array.

        Columns ``v0, v1, left, right``: ``v0``, ``v1`` index :attr:`vertices` (as the
        rings of :attr:`cells` do), and the edge runs from ``v0`` to ``v1`` counter-clockwise
        around cell ``left`` (which lies on its left) and clockwise around cell ``right``
        (on its right); ``right`` is −1 on the free boundary. Cells are indices into
        :attr:`cells`. An edge between two cells is listed with ``left < right``; rows follow
        the cells' order and, within a cell, its ring. In a periodic tissue the edge is the
        minimum image of ``vertices[v1] − vertices[v0]`` (see :meth:`polygons` to draw it).
        Euler's relation holds:
        ``n_vertices − n_edges + n_cells`` is 1 for a free tissue (a disc) and 0 for a
        periodic one (a torus).

        Examples
        --------
        >>> import activevertex as av
        >>> e = av.Tissue.hexagonal(3, 3).edges
        >>> e.shape[1], int((e[:, 3] == -1).sum()) > 0
        (4, True)
        """
        off, idx = self.cells_csr
        directed: dict[tuple[int, int], int] = {}
        rows: list[tuple[int, int, int]] = []
        for c in range(len(off) - 1):
            ring = idx[off[c]:off[c + 1]].tolist()
            for a, b in zip(ring, ring[1:] + ring[:1]):
                directed[(a, b)] = c
                rows.append((a, b, c))
        out = []
        for a, b, c in rows:
            d = directed.get((b, a), -1)
            if d == -1 or d > c or (d == c and a < b):
                out.append((a, b, c, d))
        return np.array(out, dtype=np.int64).reshape(-1, 4)

    @property
    def neighbours(self) -> np.ndarray:
        """Pairs of cells that share at least one edge: a fresh ``(n_pairs, 2)`` int64 array.

        Each pair once, as ``(i, j)`` with ``i < j`` (indices into :attr:`cells`), rows sorted.
        Both directions: ``np.vstack([n, n[:, ::-1]])``.
        """
        e = self.edges
        inner = e[(e[:, 3] >= 0) & (e[:, 2] != e[:, 3])]
        pairs = np.sort(inner[:, 2:4], axis=1)
        return np.unique(pairs, axis=0).reshape(-1, 2).astype(np.int64)

    def to_dataframe(self) -> Any:
        """One row per cell, in the order of :attr:`cells`, as a pandas DataFrame.

        Columns: ``id`` (stable cell id), ``area`` [length²], ``perimeter`` [length],
        ``shape_index`` (``P / sqrt(A)``), ``n_sides``, ``x``, ``y`` (area centroid, in the box
        if periodic) [length]. Needs pandas (``pip install "activevertex[dataframe]"``).

        Examples
        --------
        >>> import activevertex as av
        >>> df = av.Tissue.hexagonal(3, 3).to_dataframe()    # doctest: +SKIP
        >>> list(df.columns)                                    # doctest: +SKIP
        ['id', 'area', 'perimeter', 'shape_index', 'n_sides', 'x', 'y']
        """
        pd = _need_pandas("Tissue.to_dataframe")
        off, _ = self.cells_csr
        c = self.centroids()
        return pd.DataFrame({"id": self.cell_ids, "area": self.areas(), "perimeter": self.perimeters(),
                             "shape_index": self.shape_index(), "n_sides": np.diff(off), "x": c[:, 0],
                             "y": c[:, 1]})

    def boundary_vertices(self) -> np.ndarray:
        """Boolean mask of vertices on the free boundary."""
        return self._mesh.boundary_vertices()

    def validate(self) -> None:
        """Check every invariant; raise ``InvalidMeshError`` naming the first violation."""
        self._mesh.validate()

    def with_positions(self, vertices: Any) -> Tissue:
        """The same cells with new vertex positions (validated)."""
        return Tissue(self._mesh.with_positions(points("vertices", vertices, self.n_vertices)))

    def with_box(self, box: Box, affine: bool = True) -> Tissue:
        """The tissue in a new periodic box; with ``affine`` the vertices follow the box map."""
        b = _box3(box)
        assert b is not None
        return Tissue(self._mesh.with_box(b, bool(affine)))

    def __getstate__(self) -> dict[str, Any]:
        off, idx = self._mesh.cells_csr()
        return {"vertices": self.vertices, "offsets": off, "indices": idx, "box": self.box,
                "vertex_ids": self.vertex_ids, "cell_ids": self.cell_ids,
                "next_vertex_id": self.next_vertex_id}

    def __setstate__(self, s: dict[str, Any]) -> None:
        m = _core.Mesh.from_arrays(s["vertices"], s["offsets"], s["indices"], s["box"])
        nv = s.get("next_vertex_id")
        self._mesh = m.with_ids([int(i) for i in s["vertex_ids"]], [int(i) for i in s["cell_ids"]],
                                None if nv is None else int(nv))

    def __repr__(self) -> str:
        kind = f"periodic box {self.box}" if self.periodic else "free boundary"
        return f"<Tissue: {self.n_cells} cells, {self.n_vertices} vertices, {kind}>"


def _need_pandas(what: str) -> Any:
    try:
        import pandas
    except ImportError:
        raise ImportError(f"{what} needs pandas, an optional dependency: pip install "
                          "\"activevertex[dataframe]\" (or pip install pandas)") from None
    return pandas


def _disc_patch(rings: list[np.ndarray], selected: np.ndarray) -> set[int]:
    """Grow a selection of cells until it is a disc: no pinched vertex, no hole."""
    sel = set(int(i) for i in selected)
    by_vertex: dict[int, list[int]] = {}
    for c, r in enumerate(rings):
        for v in r:
            by_vertex.setdefault(int(v), []).append(c)
    while True:
        edge_count: dict[tuple[int, int], int] = {}
        for c in sel:
            r = rings[c]
            for a, b in zip(r, np.roll(r, -1)):
                k = (int(min(a, b)), int(max(a, b)))
                edge_count[k] = edge_count.get(k, 0) + 1
        boundary_deg: dict[int, int] = {}
        for (a, b), n in edge_count.items():
            if n == 1:
                boundary_deg[a] = boundary_deg.get(a, 0) + 1
                boundary_deg[b] = boundary_deg.get(b, 0) + 1
        add = {c for v, d in boundary_deg.items() if d > 2 for c in by_vertex[v]}
        # Holes: an unselected cell whose every edge borders the selection.
        for c in {c for v in boundary_deg for c in by_vertex[v]} - sel:
            r = rings[c]
            if all(edge_count.get((int(min(a, b)), int(max(a, b))), 0) == 1 for a, b in zip(r, np.roll(r, -1))):
                add.add(c)
        add -= sel
        if not add:
            return sel
        sel |= add


def _ring_centroid(verts: np.ndarray, ring: np.ndarray, lx: float, ly: float) -> np.ndarray:
    p = verts[ring]
    d = p - p[0]
    d -= np.round(d / (lx, ly)) * (lx, ly)
    c = p[0] + d.mean(axis=0)
    return np.mod(c, (lx, ly))


def _periodic_voronoi(pts: np.ndarray, lx: float, ly: float, relax: int) -> tuple[np.ndarray, list[np.ndarray]]:
    """Voronoi tessellation of points on the torus, with ``relax`` Lloyd steps."""
    n = len(pts)
    shifts = np.array([(i * lx, j * ly) for j in (-1, 0, 1) for i in (-1, 0, 1)])
    for it in range(relax + 1):
        tiled = (pts[None, :, :] + shifts[:, None, :]).reshape(-1, 2)
        vor = Voronoi(tiled)
        centre = 4 * n  # the (0, 0) shift block
        regions = [vor.regions[vor.point_region[centre + i]] for i in range(n)]
        if it < relax:
            new = np.empty_like(pts)
            for i, reg in enumerate(regions):
                poly = vor.vertices[reg]
                new[i] = _polygon_centroid(poly)
            pts = np.mod(new, (lx, ly))
            continue
        # Deduplicate vertices by their wrapped position.
        key_to_index: dict[tuple[int, int], int] = {}
        verts: list[np.ndarray] = []
        rings = []
        q = 1e-6
        for reg in regions:
            ring = []
            for vi in reg:
                p = np.mod(vor.vertices[vi], (lx, ly))
                key = (int(round(p[0] / q)) % int(round(lx / q)), int(round(p[1] / q)) % int(round(ly / q)))
                if key not in key_to_index:
                    key_to_index[key] = len(verts)
                    verts.append(p)
                ring.append(key_to_index[key])
            poly = vor.vertices[reg]
            if _signed_area(poly) < 0:
                ring = ring[::-1]
            rings.append(np.asarray(ring, dtype=np.int64))
        return np.asarray(verts), rings
    raise AssertionError("unreachable")


def _signed_area(p: np.ndarray) -> float:
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _polygon_centroid(p: np.ndarray) -> np.ndarray:
    x, y = p[:, 0], p[:, 1]
    cross = x * np.roll(y, -1) - np.roll(x, -1) * y
    a = 0.5 * cross.sum()
    return np.array([((x + np.roll(x, -1)) * cross).sum(), ((y + np.roll(y, -1)) * cross).sum()]) / (6 * a)
