//! The free boundary, its rule written once: an edge `a → b` of a cell is on it when no
//! cell holds `b → a`. Its loops, its vertices, each cell's free edges, and crossing tests
//! of edge sets.

use super::*;

impl Mesh {
    /// Whether the edge `a → b` of a cell lies on the free boundary: no cell holds `b → a`.
    /// The one rule of what the free boundary is.
    #[must_use]
    pub fn is_free_edge(&self, a: u32, b: u32) -> bool {
        self.cell_with_directed_edge(b, a).is_none()
    }

    /// The free-boundary edges of cell slot `c` as a bit mask (bit `i`: its edge `i → i+1`; a
    /// ring has at most [`MAX_CORNERS`] = 64); 0 in a periodic box.
    #[must_use]
    pub fn free_edges_of(&self, c: usize) -> u64 {
        if self.space.is_some() {
            return 0;
        }
        let ring = &self.cells[c];
        let n = ring.len();
        (0..n.min(64)).filter(|&i| self.is_free_edge(ring[i], ring[(i + 1) % n])).fold(0, |mask, i| mask | 1 << i)
    }

    /// Boundary loops of a free mesh as vertex slots, each traversed with the tissue on the
    /// left (counter-clockwise for the outer boundary), each starting at its smallest slot.
    #[must_use]
    pub fn boundary_loops(&self) -> Vec<Vec<u32>> {
        let on_boundary: Vec<bool> = (0..self.pos.len() as u32).map(|v| self.is_boundary_vertex(v)).collect();
        self.boundary_loops_from(&on_boundary)
    }

    /// [`Mesh::boundary_loops`] given which vertices are on the boundary: the successor of a
    /// boundary vertex `u` is the neighbour `v` with `u → v` in a cell and `v → u` in none.
    #[must_use]
    pub fn boundary_loops_from(&self, on_boundary: &[bool]) -> Vec<Vec<u32>> {
        let successor = |u: u32| -> Option<u32> {
            self.vcells[u as usize].iter().find_map(|&c| {
                let ring = &self.cells[c as usize];
                let i = ring.iter().position(|&x| x == u)?;
                let v = ring[(i + 1) % ring.len()];
                self.is_free_edge(u, v).then_some(v)
            })
        };
        let mut seen = vec![false; on_boundary.len()];
        let mut loops = Vec::new();
        for s in (0..on_boundary.len() as u32).filter(|&v| on_boundary[v as usize]) {
            if seen[s as usize] {
                continue;
            }
            let mut lp = Vec::new();
            let mut v = s;
            while !seen[v as usize] {
                seen[v as usize] = true;
                lp.push(v);
                match successor(v) {
                    Some(n) => v = n,
                    None => break,
                }
            }
            loops.push(lp);
        }
        loops
    }

    /// Whether vertex slot `v` lies on the free boundary.
    #[must_use]
    pub fn is_boundary_vertex(&self, v: u32) -> bool {
        let nbrs = self.neighbours(v);
        nbrs.len() > self.vcells[v as usize].len()
    }
}

/// The first pair of segments `(a, b)` (vertex slots into `pos`, open plane) that cross without
/// sharing an end point, found with a uniform grid of cell size twice the longest segment, so
/// the cost stays near-linear in the number of segments.
#[must_use]
pub fn crossing_edges(pos: &[Vec2], segments: &[(u32, u32)]) -> Option<((u32, u32), (u32, u32))> {
    crossing_edges_where(pos, segments, |_, _| true)
}

/// [`crossing_edges`] among the pairs of segments (by index) that `counts` accepts.
pub fn crossing_edges_where(
    pos: &[Vec2],
    segments: &[(u32, u32)],
    counts: impl Fn(usize, usize) -> bool,
) -> Option<((u32, u32), (u32, u32))> {
    let h = segments.iter().map(|&(a, b)| (pos[b as usize] - pos[a as usize]).norm()).fold(0.0, f64::max).max(1e-9) * 2.0;
    let mut grid: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    for (k, &(a, b)) in segments.iter().enumerate() {
        let (p, q) = (pos[a as usize], pos[b as usize]);
        let (lo, hi) = (p.inf(&q) / h, p.sup(&q) / h);
        for gx in (lo.x.floor() as i64)..=(hi.x.floor() as i64) {
            for gy in (lo.y.floor() as i64)..=(hi.y.floor() as i64) {
                grid.entry((gx, gy)).or_default().push(k);
            }
        }
    }
    let mut keys: Vec<&(i64, i64)> = grid.keys().collect();
    keys.sort_unstable();
    for key in keys {
        let bucket = &grid[key];
        for (x, &i) in bucket.iter().enumerate() {
            for &j in &bucket[x + 1..] {
                let (p, q) = (segments[i], segments[j]);
                if p.0 == q.0 || p.0 == q.1 || p.1 == q.0 || p.1 == q.1 {
                    continue;
                }
                if segments_intersect(pos[p.0 as usize], pos[p.1 as usize], pos[q.0 as usize], pos[q.1 as usize]) && counts(i, j) {
                    return Some((p, q));
                }
            }
        }
    }
    None
}
