//! Topology changes: T1 (neighbour exchange) and T2 (removal of a small triangle).
//!
//! Both work at the free boundary. Each change is applied tentatively and kept only if the
//! cells and vertices it touched are still valid (counter-clockwise simple cells, manifold
//! vertices); otherwise it is undone and reported as rejected, so the mesh stays valid.

use smallvec::SmallVec;

use crate::geometry::{Vec2, is_simple, segments_intersect, signed_area, star_shaped};
use crate::mesh::{MAX_CORNERS, Mesh, Ring, VertexCells};

/// Why a topology change was not applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rejected {
    /// The two vertices do not share an edge.
    NotAnEdge,
    /// An end point is not 3-fold (e.g. a 2-fold corner of the free boundary).
    Valence,
    /// A cell would drop below three vertices.
    TooFewSides,
    /// A cell would have more than [`MAX_CORNERS`] vertices.
    TooManySides,
    /// The exchange would create an edge in no cell, or join a cell to itself.
    Degenerate,
    /// The result would have an inverted or self-crossing cell, or a pinched vertex.
    Geometry,
    /// The cell is not a triangle.
    NotTriangle,
    /// An end point is clamped (clamped vertices take part in no topology change).
    Clamped,
}

fn remove_value<A: smallvec::Array<Item = u32>>(v: &mut SmallVec<A>, x: u32) {
    if let Some(i) = v.iter().position(|&y| y == x) {
        v.remove(i);
    }
}

fn insert_sorted<A: smallvec::Array<Item = u32>>(v: &mut SmallVec<A>, x: u32) {
    if let Err(i) = v.binary_search(&x) {
        v.insert(i, x);
    }
}

/// Whether vertex `v`'s cells form a single fan (interior, or one gap at the free boundary).
pub(crate) fn vertex_is_manifold(mesh: &Mesh, v: u32) -> bool {
    let nbrs = mesh.neighbours(v);
    let k = mesh.vcells[v as usize].len();
    let mut boundary_edges = 0;
    for &u in &nbrs {
        let shared = mesh.vcells[v as usize]
            .iter()
            .filter(|&&c| {
                let ring = &mesh.cells[c as usize];
                let n = ring.len();
                ring.iter().enumerate().any(|(i, &x)| x == v && (ring[(i + 1) % n] == u || ring[(i + n - 1) % n] == u))
            })
            .count();
        if shared == 1 {
            boundary_edges += 1;
        } else if shared != 2 {
            return false;
        }
    }
    (boundary_edges == 0 && nbrs.len() == k) || (boundary_edges == 2 && nbrs.len() == k + 1)
}

/// The other neighbours of the end points of edge `a`–`b`: `x`, `z` on the side of `L`
/// (the cell holding `a → b`), `y`, `w` on the side of `R`.
struct Sides {
    x: u32,
    y: u32,
    z: u32,
    w: u32,
}

fn junction_sides(mesh: &Mesh, a: u32, b: u32, l: Option<u32>, r: Option<u32>) -> Option<Sides> {
    let around = |c: u32, v: u32| {
        let ring = &mesh.cells[c as usize];
        let n = ring.len();
        let i = ring.iter().position(|&u| u == v).expect("vertex in cell");
        (ring[(i + n - 1) % n], ring[(i + 1) % n])
    };
    let other = |v: u32, not: [u32; 2]| mesh.neighbours(v).into_iter().find(|u| !not.contains(u));
    match (l, r) {
        (Some(l), Some(r)) => Some(Sides { x: around(l, a).0, z: around(l, b).1, y: around(r, a).1, w: around(r, b).0 }),
        (Some(l), None) => {
            let (x, z) = (around(l, a).0, around(l, b).1);
            Some(Sides { x, z, y: other(a, [b, x])?, w: other(b, [a, z])? })
        }
        (None, Some(r)) => {
            let (y, w) = (around(r, a).1, around(r, b).0);
            Some(Sides { y, w, x: other(a, [b, y])?, z: other(b, [a, w])? })
        }
        (None, None) => None,
    }
}

/// Whether an edge at `moved` vertices crosses another edge of the cells around them
/// (the cells containing the moved vertices or their neighbours).
pub(crate) fn star_edges_cross(mesh: &Mesh, moved: &[u32]) -> bool {
    fn push_new<A: smallvec::Array<Item = u32>>(v: &mut SmallVec<A>, x: u32) {
        if !v.contains(&x) {
            v.push(x);
        }
    }
    let origin = mesh.pos[moved[0] as usize];
    // An edge's segment, unwrapped about `origin` from its smaller end.
    let segment = |p: u32, q: u32| {
        let (p, q) = (p.min(q), p.max(q));
        let p0 = origin + mesh.delta_to(origin, p as usize);
        (p, q, p0, p0 + mesh.delta(p as usize, q as usize))
    };
    // The moved vertices' own edges, each once, and the cells around the moved vertices and
    // their neighbours, each once.
    let mut mine: SmallVec<[(u32, u32, Vec2, Vec2); 8]> = SmallVec::new();
    let (mut near, mut cells): (SmallVec<[u32; 16]>, SmallVec<[u32; 32]>) = (SmallVec::new(), SmallVec::new());
    for &v in moved {
        push_new(&mut near, v);
        for &c in &mesh.vcells[v as usize] {
            let ring = &mesh.cells[c as usize];
            let n = ring.len();
            let Some(i) = ring.iter().position(|&x| x == v) else { continue };
            for u in [ring[(i + 1) % n], ring[(i + n - 1) % n]] {
                push_new(&mut near, u);
                let (p, q) = (v.min(u), v.max(u));
                if !mine.iter().any(|e| (e.0, e.1) == (p, q)) {
                    mine.push(segment(p, q));
                }
            }
        }
    }
    for &v in &near {
        for &c in &mesh.vcells[v as usize] {
            push_new(&mut cells, c);
        }
    }
    // Every edge of those cells (an edge between two of them comes twice) that reaches the
    // moved vertices' edges' bounding box, against those of them that share no end with it.
    let (lo, hi) = mine.iter().fold((Vec2::repeat(f64::INFINITY), Vec2::repeat(f64::NEG_INFINITY)), |(lo, hi), e| {
        (lo.inf(&e.2).inf(&e.3), hi.sup(&e.2).sup(&e.3))
    });
    // Each ring is unwrapped once about `origin`, corner to corner.
    cells.iter().any(|&c| {
        let ring = &mesh.cells[c as usize];
        let n = ring.len();
        let mut s1 = origin + mesh.delta_to(origin, ring[0] as usize);
        (0..n).any(|i| {
            let (s, t) = (ring[i], ring[(i + 1) % n]);
            let s0 = s1;
            s1 = s0 + mesh.delta(s as usize, t as usize);
            let (s_lo, s_hi) = (s0.inf(&s1), s0.sup(&s1));
            s_lo.x <= hi.x
                && s_lo.y <= hi.y
                && s_hi.x >= lo.x
                && s_hi.y >= lo.y
                && mine.iter().any(|&(p, q, p0, p1)| s != p && s != q && t != p && t != q && segments_intersect(p0, p1, s0, s1))
        })
    })
}

/// Whether the free boundary crosses itself anywhere (false in a periodic box). O(N); for
/// the rare changes (T2, detachment) whose effect can reach beyond the local check.
fn boundary_crosses(mesh: &Mesh) -> bool {
    if mesh.periodic_box().is_some() {
        return false;
    }
    let edges: Vec<(u32, u32)> =
        mesh.boundary_loops().iter().flat_map(|lp| (0..lp.len()).map(move |i| (lp[i], lp[(i + 1) % lp.len()]))).collect();
    crate::mesh::crossing_edges(&mesh.pos, &edges).is_some()
}

/// The free-boundary guard of a T1: if any of the `cells` it changed has an edge on the
/// free boundary, whether the whole boundary now crosses itself ([`boundary_crosses`], the
/// test the step runs after every move), since a boundary edge it moved can reach across
/// the tissue's neck to a part of the boundary the local check does not see.
fn boundary_t1_crosses(mesh: &Mesh, cells: &[u32]) -> bool {
    if mesh.periodic_box().is_some() {
        return false;
    }
    let on_boundary = cells.iter().any(|&c| mesh.free_edges_of(c as usize) != 0);
    on_boundary && boundary_crosses_far(mesh, BOUNDARY_NEAR)
}

/// Folds of the free boundary span at most this many edges: the step's boundary fold test
/// looks for crossings of edges up to this far apart along a loop.
pub(crate) const BOUNDARY_FOLD_WINDOW: usize = 4;

/// Boundary edges within this many places of each other on their loop are left to the
/// fold guard; the global tests (the step's and a T1's) look for crossings farther apart.
pub(crate) const BOUNDARY_NEAR: usize = BOUNDARY_FOLD_WINDOW + 1;

/// Whether two free-boundary edges more than `near` places apart on their loop (or on
/// different loops) cross. O(N).
pub(crate) fn boundary_crosses_far(mesh: &Mesh, near: usize) -> bool {
    mesh.periodic_box().is_none() && boundary_crossing_far(&mesh.pos, &mesh.boundary_loops(), near).is_some()
}

/// The first pair of free-boundary edges (vertex slots) more than `near` places apart on
/// their loop (or on different loops) that cross, given the boundary `loops`. O(N).
pub(crate) fn boundary_crossing_far(pos: &[crate::geometry::Vec2], loops: &[Vec<u32>], near: usize) -> Option<((u32, u32), (u32, u32))> {
    let mut edges = Vec::new();
    let mut place = Vec::new(); // (loop, position, loop length) of each edge
    for (l, lp) in loops.iter().enumerate() {
        let n = lp.len();
        for i in 0..n {
            edges.push((lp[i], lp[(i + 1) % n]));
            place.push((l, i, n));
        }
    }
    crate::mesh::crossing_edges_where(pos, &edges, |i, j| {
        let ((li, pi, n), (lj, pj, _)) = (place[i], place[j]);
        let d = pi.abs_diff(pj);
        li != lj || d.min(n - d) > near
    })
}

pub(crate) fn locally_valid(mesh: &Mesh, cells: &[u32], verts: &[u32]) -> bool {
    cells.iter().all(|&c| {
        let r = mesh.ring_positions(c as usize);
        // In a periodic box the ring must also close (a cell must not wind around the torus).
        let ring = &mesh.cells[c as usize];
        let closes = mesh.periodic_box().is_none()
            || (r[r.len() - 1] + mesh.delta(ring[ring.len() - 1] as usize, ring[0] as usize) - r[0]).norm() < 1e-9;
        closes && signed_area(&r) > 0.0 && (star_shaped(&r) || is_simple(&r))
    }) && verts.iter().all(|&v| vertex_is_manifold(mesh, v))
}

/// T1 on the edge between vertex slots `a` and `b`: the edge is rotated by 90° about its
/// midpoint and given length `new_length`; the two cells that shared it lose it and the two
/// cells at its tips gain it. Works on boundary edges and edges touching the boundary.
///
/// With `L` the cell holding `a → b` and `R` the cell holding `b → a` (either may be absent
/// at the free boundary), and `Ca`, `Cb` the third cells at `a` and `b`:
/// `L` drops `b`, `R` drops `a`, `Ca` gets `b` before `a`, `Cb` gets `a` before `b`.
pub fn apply_t1(mesh: &mut Mesh, a: u32, b: u32, new_length: f64) -> Result<(), Rejected> {
    apply_t1_at(mesh, a, b, new_length, false)
}

/// [`apply_t1`], with the new edge centred either at the old edge's midpoint or (with
/// `centre_on_neighbours`) at the mean of the four neighbouring vertices — the robust
/// choice when the old edge has folded over and its end points are out of place.
pub fn apply_t1_at(mesh: &mut Mesh, a: u32, b: u32, new_length: f64, centre_on_neighbours: bool) -> Result<(), Rejected> {
    let l = mesh.cell_with_directed_edge(a, b);
    let r = mesh.cell_with_directed_edge(b, a);
    if l.is_none() && r.is_none() {
        return Err(Rejected::NotAnEdge);
    }
    if mesh.neighbours(a).len() != 3 || mesh.neighbours(b).len() != 3 {
        return Err(Rejected::Valence);
    }
    let third =
        |v: u32| -> SmallVec<[u32; 4]> { mesh.vcells[v as usize].iter().copied().filter(|&c| Some(c) != l && Some(c) != r).collect() };
    let (ta, tb) = (third(a), third(b));
    if ta.len() > 1 || tb.len() > 1 {
        return Err(Rejected::Valence);
    }
    let (ca, cb) = (ta.first().copied(), tb.first().copied());
    if (ca.is_none() && cb.is_none()) || (ca.is_some() && ca == cb) {
        return Err(Rejected::Degenerate);
    }
    for c in [l, r].into_iter().flatten() {
        if mesh.cells[c as usize].len() < 4 {
            return Err(Rejected::TooFewSides);
        }
    }
    if [ca, cb].into_iter().flatten().any(|c| mesh.cells[c as usize].len() >= MAX_CORNERS) {
        return Err(Rejected::TooManySides);
    }
    let Some(sides) = junction_sides(mesh, a, b, l, r) else { return Err(Rejected::Degenerate) };
    let touched: SmallVec<[u32; 4]> = [l, r, ca, cb].into_iter().flatten().collect();
    let saved_rings: SmallVec<[Ring; 4]> = touched.iter().map(|&c| mesh.cells[c as usize].clone()).collect();
    let saved = (mesh.pos[a as usize], mesh.pos[b as usize], mesh.vcells[a as usize].clone(), mesh.vcells[b as usize].clone());

    if let Some(c) = l {
        remove_value(&mut mesh.cells[c as usize], b);
        remove_value(&mut mesh.vcells[b as usize], c);
    }
    if let Some(c) = r {
        remove_value(&mut mesh.cells[c as usize], a);
        remove_value(&mut mesh.vcells[a as usize], c);
    }
    if let Some(c) = ca {
        let ring = &mut mesh.cells[c as usize];
        let i = ring.iter().position(|&x| x == a).expect("Ca contains a");
        ring.insert(i, b);
        insert_sorted(&mut mesh.vcells[b as usize], c);
    }
    if let Some(c) = cb {
        let ring = &mut mesh.cells[c as usize];
        let i = ring.iter().position(|&x| x == b).expect("Cb contains b");
        ring.insert(i, a);
        insert_sorted(&mut mesh.vcells[a as usize], c);
    }
    // New edge direction: from the R side (y, w) towards the L side (x, z), which is the
    // edge's perpendicular for a regular junction and stays right when the edge has folded.
    let d = mesh.delta(a as usize, b as usize);
    let mut mid = mesh.pos[a as usize] + d * 0.5;
    if centre_on_neighbours {
        let m0 = mid;
        mid += [sides.x, sides.y, sides.z, sides.w].iter().map(|&u| mesh.delta_to(m0, u as usize)).sum::<Vec2>() * 0.25;
    }
    let side = |u: u32| mesh.delta_to(mid, u as usize);
    let towards_l = (side(sides.x) + side(sides.z) - side(sides.y) - side(sides.w)) * 0.5;
    let len = towards_l.norm();
    let dir = if len > 1e-12 { towards_l / len } else { Vec2::new(-d.y, d.x).normalize() };
    let half = dir * (0.5 * new_length);
    mesh.pos[a as usize] = mesh.wrap(mid + half);
    mesh.pos[b as usize] = mesh.wrap(mid - half);

    if locally_valid(mesh, &touched, &[a, b]) && !star_edges_cross(mesh, &[a, b]) && !boundary_t1_crosses(mesh, &touched) {
        return Ok(());
    }
    for (&c, ring) in touched.iter().zip(saved_rings) {
        mesh.cells[c as usize] = ring;
    }
    mesh.pos[a as usize] = saved.0;
    mesh.pos[b as usize] = saved.1;
    mesh.vcells[a as usize] = saved.2;
    mesh.vcells[b as usize] = saved.3;
    Err(Rejected::Geometry)
}

/// What a T1 writes, computed off the mesh by [`t1_in_copy`]: the new rings of the cells at
/// its edge's end points `a`, `b` (slots), their new cell lists and positions.
#[derive(Debug, Clone)]
pub(crate) struct T1Change {
    pub(crate) a: u32,
    pub(crate) b: u32,
    pub(crate) rings: SmallVec<[(u32, Ring); 4]>,
    pub(crate) cells_a: VertexCells,
    pub(crate) cells_b: VertexCells,
    pub(crate) pos_a: Vec2,
    pub(crate) pos_b: Vec2,
}

/// The cells (slots, sorted, into `out`) whose rings, cell lists and vertex positions a T1 of
/// edge `a`–`b` reads or writes ([`apply_t1_at`] with its checks): every cell at `a`, `b` or
/// a neighbour of theirs. On a free boundary also every cell at a vertex of a cell at `a` or
/// `b`, so that the free edges of the cells it changes are those of the mesh.
pub(crate) fn t1_neighbourhood(mesh: &Mesh, a: u32, b: u32, out: &mut Vec<u32>) {
    out.clear();
    let mut verts: SmallVec<[u32; 48]> = SmallVec::new();
    if mesh.space.is_some() {
        verts.extend([a, b]);
        verts.extend(mesh.neighbours(a));
        verts.extend(mesh.neighbours(b));
    } else {
        for v in [a, b] {
            for &c in &mesh.vcells[v as usize] {
                verts.extend_from_slice(&mesh.cells[c as usize]);
            }
        }
    }
    verts.sort_unstable();
    verts.dedup();
    for &v in &verts {
        out.extend_from_slice(&mesh.vcells[v as usize]);
    }
    out.sort_unstable();
    out.dedup();
}

/// [`apply_t1_at`] of edge `a`–`b`, tried as `attempts` (centred on the neighbours or not,
/// and a factor of `new_length`) until one is accepted, made on a copy of its neighbourhood
/// `cells` ([`t1_neighbourhood`]) and not on the mesh: the change it would make, bit for bit,
/// or the last attempt's refusal. The copy keeps the mesh's order of slots (its slots are the
/// ranks of the mesh's), so every loop, minimum and sort of the change runs as on the mesh.
/// Read-only on the mesh: changes of disjoint neighbourhoods are computed side by side.
pub(crate) fn t1_in_copy(
    mesh: &Mesh,
    a: u32,
    b: u32,
    cells: &[u32],
    new_length: f64,
    attempts: &[(bool, f64)],
) -> Result<T1Change, Rejected> {
    let mut verts: Vec<u32> = cells.iter().flat_map(|&c| mesh.cells[c as usize].iter().copied()).collect();
    verts.sort_unstable();
    verts.dedup();
    let local = |v: u32| verts.binary_search(&v).expect("a vertex of the neighbourhood") as u32;
    let mut copy = Mesh {
        pos: verts.iter().map(|&v| mesh.pos[v as usize]).collect(),
        // (A T1 reads no ids.)
        vertex_ids: Vec::new(),
        cells: cells.iter().map(|&c| mesh.cells[c as usize].iter().map(|&v| local(v)).collect()).collect(),
        cell_ids: Vec::new(),
        vcells: Vec::new(),
        space: mesh.space,
        next_vertex_id: mesh.next_vertex_id,
        next_cell_id: mesh.next_cell_id,
    };
    copy.rebuild_adjacency();
    let (la, lb) = (local(a), local(b));
    let mut result = Err(Rejected::Geometry);
    for &(centred, scale) in attempts {
        result = apply_t1_at(&mut copy, la, lb, new_length * scale, centred);
        if result.is_ok() {
            break;
        }
    }
    result?;
    let mut at: SmallVec<[u32; 8]> = copy.vcells[la as usize].iter().chain(&copy.vcells[lb as usize]).copied().collect();
    at.sort_unstable();
    at.dedup();
    let global_cells = |lc: &VertexCells| lc.iter().map(|&c| cells[c as usize]).collect::<VertexCells>();
    Ok(T1Change {
        a,
        b,
        rings: at.iter().map(|&c| (cells[c as usize], copy.cells[c as usize].iter().map(|&v| verts[v as usize]).collect())).collect(),
        cells_a: global_cells(&copy.vcells[la as usize]),
        cells_b: global_cells(&copy.vcells[lb as usize]),
        pos_a: copy.pos[la as usize],
        pos_b: copy.pos[lb as usize],
    })
}

/// Write a change that [`t1_in_copy`] computed, on the mesh it computed it from (or one that
/// differs only outside the change's neighbourhood).
pub(crate) fn commit_t1(mesh: &mut Mesh, change: &T1Change) {
    for (c, ring) in &change.rings {
        mesh.cells[*c as usize].clone_from(ring);
    }
    mesh.vcells[change.a as usize].clone_from(&change.cells_a);
    mesh.vcells[change.b as usize].clone_from(&change.cells_b);
    mesh.pos[change.a as usize] = change.pos_a;
    mesh.pos[change.b as usize] = change.pos_b;
}

/// Remove a 2-fold corner vertex `a` of the free boundary (a vertex in one cell only)
/// whose edge to `b` has vanished: its cell drops it. The free-boundary analogue of a T1,
/// since a corner carries no junction to exchange. Slots after `a` shift down.
pub fn merge_corner(mesh: &mut Mesh, a: u32, b: u32) -> Result<(), Rejected> {
    if mesh.vcells[a as usize].len() != 1 || mesh.neighbours(a).len() != 2 || !mesh.neighbours(a).contains(&b) {
        return Err(Rejected::Valence);
    }
    let c = mesh.vcells[a as usize][0] as usize;
    if mesh.cells[c].len() < 4 {
        return Err(Rejected::TooFewSides);
    }
    let backup = mesh.clone();
    mesh.cells[c].retain(|v| *v != a);
    remove_vertex_slots(mesh, &[a]);
    let b = if b > a { b - 1 } else { b };
    let cells = mesh.vcells[b as usize].clone();
    if locally_valid(mesh, &cells, &[b]) && !star_edges_cross(mesh, &[b]) && !boundary_crosses_far(mesh, BOUNDARY_NEAR) {
        Ok(())
    } else {
        *mesh = backup;
        Err(Rejected::Geometry)
    }
}

/// Detach cell slot `c` from a free boundary: the cell hangs on a single edge (all its
/// other edges are on the boundary), that edge has vanished, and the cell leaves the tissue
/// (the study's extrusion of a cell through a T2, at the boundary). Its vertices used by no
/// other cell are removed. Slots after them shift down.
pub fn detach_cell(mesh: &mut Mesh, c: usize) -> Result<(), Rejected> {
    let ring = mesh.cells[c].clone();
    let n = ring.len();
    let shared = n - mesh.free_edges_of(c).count_ones() as usize;
    if shared != 1 || mesh.cells.len() < 2 {
        return Err(Rejected::Degenerate);
    }
    let backup = mesh.clone();
    let private: Vec<u32> = ring.iter().copied().filter(|&v| mesh.vcells[v as usize].len() == 1).collect();
    let kept: Vec<u32> = ring.iter().copied().filter(|&v| mesh.vcells[v as usize].len() > 1).collect();
    let kept_ids: Vec<u64> = kept.iter().map(|&v| mesh.vertex_ids[v as usize]).collect();
    mesh.cells.remove(c);
    mesh.cell_ids.remove(c);
    remove_vertex_slots(mesh, &private);
    let kept_now: Vec<u32> = kept_ids.iter().filter_map(|id| mesh.vertex_ids.iter().position(|x| x == id).map(|s| s as u32)).collect();
    let mut cells: Vec<u32> = kept_now.iter().flat_map(|&v| mesh.vcells[v as usize].clone()).collect();
    cells.sort_unstable();
    cells.dedup();
    if kept_now.len() == kept.len() && locally_valid(mesh, &cells, &kept_now) && !boundary_crosses(mesh) {
        Ok(())
    } else {
        *mesh = backup;
        Err(Rejected::Geometry)
    }
}

/// Drop vertex slots that no cell uses any more, renumbering the rings.
fn remove_vertex_slots(mesh: &mut Mesh, dead: &[u32]) -> Vec<u32> {
    let nv = mesh.pos.len();
    let mut remap = vec![u32::MAX; nv];
    let mut next = 0u32;
    for (v, slot) in remap.iter_mut().enumerate() {
        if !dead.contains(&(v as u32)) {
            *slot = next;
            next += 1;
        }
    }
    let keep = |v: &usize| !dead.contains(&(*v as u32));
    mesh.pos = (0..nv).filter(keep).map(|v| mesh.pos[v]).collect();
    mesh.vertex_ids = (0..nv).filter(keep).map(|v| mesh.vertex_ids[v]).collect();
    for ring in &mut mesh.cells {
        for v in ring.iter_mut() {
            *v = remap[*v as usize];
        }
    }
    mesh.rebuild_adjacency();
    remap
}

/// T2: remove triangular cell slot `c` and merge its three vertices into one new vertex at
/// its centroid (a new stable id). Neighbouring cells replace the merged vertices by it.
/// Slots of cells and vertices after `c` shift down; stable ids are unchanged.
pub fn apply_t2(mesh: &mut Mesh, c: usize) -> Result<(), Rejected> {
    if mesh.cells[c].len() != 3 {
        return Err(Rejected::NotTriangle);
    }
    let tri = mesh.cells[c].clone();
    let centroid = mesh.centroid(c);
    let backup = mesh.clone();
    let m = tri[0];
    let mut affected: Vec<u32> = tri.iter().flat_map(|&v| mesh.vcells[v as usize].clone()).filter(|&x| x as usize != c).collect();
    affected.sort_unstable();
    affected.dedup();
    for &k in &affected {
        let ring = &mesh.cells[k as usize];
        let n = ring.len();
        let inside: Vec<bool> = ring.iter().map(|v| tri.contains(v)).collect();
        // Triangle vertices must form one contiguous run in the ring.
        let starts = (0..n).filter(|&i| inside[i] && !inside[(i + n - 1) % n]).count();
        if starts != 1 {
            *mesh = backup;
            return Err(Rejected::Geometry);
        }
        let kept = n - inside.iter().filter(|&&x| x).count();
        if kept + 1 < 3 {
            *mesh = backup;
            return Err(Rejected::TooFewSides);
        }
        let mut out = Ring::new();
        for i in 0..n {
            if !inside[i] {
                out.push(ring[i]);
            } else if !inside[(i + n - 1) % n] {
                out.push(m);
            }
        }
        mesh.cells[k as usize] = out;
    }
    mesh.pos[m as usize] = centroid;
    mesh.vertex_ids[m as usize] = mesh.next_vertex_id;
    mesh.next_vertex_id += 1;
    mesh.cells.remove(c);
    mesh.cell_ids.remove(c);
    let remap = remove_vertex_slots(mesh, &[tri[1], tri[2]]);
    let m_new = remap[m as usize];
    let cells_after = mesh.vcells[m_new as usize].clone();
    if locally_valid(mesh, &cells_after, &[m_new]) && !star_edges_cross(mesh, &[m_new]) && !boundary_crosses(mesh) {
        Ok(())
    } else {
        *mesh = backup;
        Err(Rejected::Geometry)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn edge_between(mesh: &Mesh, a: u32, b: u32) -> bool {
        mesh.neighbours(a).contains(&b)
    }

    /// The interior edge shared by two cells of a honeycomb, found by shared vertex pairs.
    fn shared_edge(mesh: &Mesh, c1: usize, c2: usize) -> (u32, u32) {
        let s: Vec<u32> = mesh.cells()[c1].iter().copied().filter(|v| mesh.cells()[c2].contains(v)).collect();
        assert_eq!(s.len(), 2);
        (s[0], s[1])
    }

    /// `star_edges_cross` against its definition, enumerated plainly: an edge at a moved
    /// vertex crosses an edge (sharing no end with it) of a cell that holds a moved vertex or
    /// a neighbour of one. Honeycombs (free and periodic) with their vertices jittered so
    /// that some edges cross; moved sets of one vertex and of an edge's two.
    #[test]
    fn star_edges_cross_matches_its_definition() {
        let mut seed = 12345_u64;
        let mut uniform = move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let (mut crossing, mut clear) = (0, 0);
        for periodic in [false, true] {
            for trial in 0..40_u32 {
                let mut m = Mesh::hexagonal(6, 6, periodic).unwrap();
                let jitter = 0.4 + 0.03 * f64::from(trial);
                for v in 0..m.n_vertices() {
                    let p = m.pos[v] + Vec2::new(uniform(), uniform()) * jitter;
                    m.pos[v] = m.wrap(p);
                }
                let a = (trial as usize * 7 % m.n_vertices()) as u32;
                let b = m.neighbours(a)[0];
                for moved in [vec![a], vec![a, b]] {
                    let origin = m.pos[moved[0] as usize];
                    let seg = |p: u32, q: u32| {
                        let (p, q) = (p.min(q), p.max(q));
                        let p0 = origin + m.delta_to(origin, p as usize);
                        (p0, p0 + m.delta(p as usize, q as usize))
                    };
                    let near: Vec<u32> = moved.iter().flat_map(|&v| m.neighbours(v)).chain(moved.iter().copied()).collect();
                    let mut edges = Vec::new();
                    for ring in m.cells() {
                        if ring.iter().any(|v| near.contains(v)) {
                            edges.extend((0..ring.len()).map(|i| (ring[i], ring[(i + 1) % ring.len()])));
                        }
                    }
                    let expected = edges.iter().filter(|(p, q)| moved.contains(p) || moved.contains(q)).any(|&(p, q)| {
                        edges.iter().any(|&(s, t)| {
                            let ((p0, p1), (s0, s1)) = (seg(p, q), seg(s, t));
                            ![s, t].iter().any(|x| *x == p || *x == q) && segments_intersect(p0, p1, s0, s1)
                        })
                    });
                    assert_eq!(star_edges_cross(&m, &moved), expected, "periodic {periodic}, trial {trial}, moved {moved:?}");
                    if expected { crossing += 1 } else { clear += 1 }
                }
            }
        }
        assert!(crossing > 10 && clear > 10, "{crossing} crossing and {clear} clear cases");
    }

    /// A cell with `n` corners (a regular polygon) in a ring of quads, free boundary outside.
    fn polygon_in_quads(n: u32) -> Mesh {
        let at = |i: u32, r: f64| {
            let t = std::f64::consts::TAU * f64::from(i) / f64::from(n);
            Vec2::new(r * t.cos(), r * t.sin())
        };
        let pos: Vec<Vec2> = (0..n).map(|i| at(i, 10.0)).chain((0..n).map(|i| at(i, 10.6))).collect();
        let mut cells = vec![(0..n).collect::<Vec<u32>>()];
        cells.extend((0..n).map(|i| vec![(i + 1) % n, i, n + i, n + (i + 1) % n]));
        Mesh::from_parts(pos, cells, None).expect("mesh")
    }

    #[test]
    fn no_t1_grows_a_cell_past_the_corner_limit() {
        // The T1 of spoke 0 gives the polygon one more corner: allowed up to MAX_CORNERS.
        let n = MAX_CORNERS as u32;
        let mut below = polygon_in_quads(n - 1);
        apply_t1(&mut below, 0, n - 1, 0.2).expect("a T1 to the limit");
        assert_eq!(below.cells()[0].len(), MAX_CORNERS);
        below.validate().expect("valid");
        let mut at_limit = polygon_in_quads(n);
        let before = at_limit.clone();
        assert_eq!(apply_t1(&mut at_limit, 0, n, 0.2), Err(Rejected::TooManySides));
        assert_eq!(at_limit.cells(), before.cells());
        // A mesh with a longer ring is refused, naming the limit.
        let cells = vec![(0..=n).collect::<Vec<u32>>()];
        let pos = (0..=n).map(|i| Vec2::new(f64::from(i).cos(), f64::from(i).sin())).collect();
        let err = Mesh::from_parts(pos, cells, None).expect_err("too long").to_string();
        assert!(err.contains(&format!("at most {MAX_CORNERS}")), "{err}");
    }

    #[test]
    fn interior_t1_exchanges_neighbours() {
        let mut m = Mesh::hexagonal(4, 4, false).unwrap();
        let (c1, c2) = (5, 6); // neighbours in one row
        let (a, b) = shared_edge(&m, c1, c2);
        let (n1, n2) = (m.cells()[c1].len(), m.cells()[c2].len());
        apply_t1(&mut m, a, b, 0.05).unwrap();
        m.validate().unwrap();
        assert_eq!(m.cells()[c1].len() + m.cells()[c2].len(), n1 + n2 - 2);
        assert!(edge_between(&m, a, b));
        assert!((m.delta(a as usize, b as usize).norm() - 0.05).abs() < 1e-12);
        // The two cells no longer share an edge; the two tip cells do.
        let shared = m.cells()[c1].iter().filter(|v| m.cells()[c2].contains(v)).count();
        assert_eq!(shared, 0);
        let tips: Vec<u32> = m.vertex_cells(a as usize).iter().copied().filter(|c| m.vertex_cells(b as usize).contains(c)).collect();
        assert_eq!(tips.len(), 2);
        // T1 twice on the same edge gives back the original topology.
        apply_t1(&mut m, a, b, 0.05).unwrap();
        m.validate().unwrap();
        assert_eq!(m.cells()[c1].len(), n1);
    }

    #[test]
    fn boundary_t1_and_valence_rule() {
        let m = Mesh::hexagonal(4, 4, false).unwrap();
        let mut applied = 0;
        let mut rejected_valence = 0;
        for (a, b) in m.edges() {
            let both_boundary = m.is_boundary_vertex(a) && m.is_boundary_vertex(b);
            if !both_boundary {
                continue;
            }
            let mut t = m.clone();
            match apply_t1(&mut t, a, b, 0.05) {
                Ok(()) => {
                    t.validate().unwrap();
                    applied += 1;
                }
                Err(Rejected::Valence) => rejected_valence += 1,
                Err(e) => panic!("unexpected rejection {e:?}"),
            }
        }
        assert!(applied > 0, "no boundary T1 applied");
        assert!(rejected_valence > 0, "2-fold corners must be refused");
        m.validate().unwrap();
    }

    #[test]
    fn periodic_t1_across_the_box_edge() {
        let mut m = Mesh::hexagonal(4, 4, true).unwrap();
        let lx = m.periodic_box().unwrap().lx;
        // An edge whose end points are stored on opposite sides of the box.
        let (a, b) =
            m.edges().into_iter().find(|&(a, b)| (m.positions()[a as usize] - m.positions()[b as usize]).norm() > 0.5 * lx).unwrap();
        apply_t1(&mut m, a, b, 0.05).unwrap();
        m.validate().unwrap();
    }

    fn shrink_cell(m: &mut Mesh, c: usize, factor: f64) {
        let centre = m.centroid(c);
        let mut pos = m.positions().to_vec();
        for &v in &m.cells()[c].clone() {
            let d = m.delta_to(centre, v as usize);
            pos[v as usize] = centre + d * factor;
        }
        m.set_positions(&pos).unwrap();
    }

    #[test]
    fn interior_and_boundary_t2() {
        let mut done = Vec::new();
        for (periodic, cell) in [(false, 9usize), (false, 1), (false, 2), (true, 5)] {
            let mut m = Mesh::hexagonal(4, 4, periodic).unwrap();
            // Make `cell` a triangle by T1s on its edges, then shrink it.
            let ring = m.cells()[cell].clone();
            for k in 0..ring.len() {
                if m.cells()[cell].len() == 3 {
                    break;
                }
                let (a, b) = (ring[k], ring[(k + 1) % ring.len()]);
                if m.neighbours(a).contains(&b) && m.cells()[cell].contains(&a) && m.cells()[cell].contains(&b) {
                    let _ = apply_t1(&mut m, a, b, 0.05);
                }
            }
            if m.cells()[cell].len() != 3 {
                continue;
            }
            m.validate().unwrap();
            let boundary = m.cells()[cell].iter().any(|&v| m.is_boundary_vertex(v));
            shrink_cell(&mut m, cell, 0.3);
            let (nc, nv) = (m.n_cells(), m.n_vertices());
            let id = m.cell_ids()[cell];
            apply_t2(&mut m, cell).unwrap();
            m.validate().unwrap();
            assert_eq!(m.n_cells(), nc - 1);
            assert_eq!(m.n_vertices(), nv - 2);
            assert!(!m.cell_ids().contains(&id));
            done.push((periodic, boundary));
        }
        assert!(done.contains(&(false, false)) && done.contains(&(false, true)) && done.contains(&(true, false)), "cases run: {done:?}");
    }
}
