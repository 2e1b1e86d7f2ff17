//! The mesh invariants (Euler characteristic, counter-clockwise simple cells, manifold
//! vertices, no overlaps, a simple free boundary) and what to say when cells overlap.

use std::collections::HashMap;

use super::*;

impl Mesh {
    /// The cell to name when the cells' areas do not add up to the box area (overlapping
    /// cells): the first whose ring does not close, else the one with the largest area.
    #[must_use]
    pub fn overlap_culprit(&self) -> usize {
        (0..self.cells.len())
            .find(|&c| !self.ring_closes(c))
            .unwrap_or_else(|| (0..self.cells.len()).max_by(|&a, &b| self.signed_area(a).total_cmp(&self.signed_area(b))).unwrap_or(0))
    }

    /// What to say about cell slot `c` when the cells overlap.
    #[must_use]
    pub fn overlap_message(&self, c: usize) -> String {
        let id = self.cell_ids[c];
        if self.ring_closes(c) {
            format!("cell {id} (area {:.4}) is the largest", self.signed_area(c))
        } else {
            format!("cell {id} spans more than half the box (its ring does not close under the minimum image); use a larger box")
        }
    }

    /// Check every invariant; the first violation is returned with the ids involved.
    ///
    /// - each cell has ≥ 3 distinct vertices, is counter-clockwise and simple;
    /// - each directed edge is in at most one cell, so each edge is in at most two cells;
    /// - every vertex is in a cell and its cells form one fan (a manifold vertex);
    /// - Euler characteristic `V − E + F` is 0 on the torus, and on a free mesh equals the
    ///   number of boundary loops (each connected piece a disc);
    /// - no overlaps: cell areas sum to the box area (periodic) or to the area enclosed by the
    ///   boundary, and the boundary does not cross itself (free).
    pub fn validate(&self) -> Result<()> {
        let nv = self.pos.len();
        let mut directed: HashMap<(u32, u32), u32> = HashMap::new();
        for (c, ring) in self.cells.iter().enumerate() {
            let id = self.cell_ids[c];
            let n = ring.len();
            if !(3..=MAX_CORNERS).contains(&n) {
                return Err(mesh_err(format!("cell {id} has {n} vertices (3 to {MAX_CORNERS} are allowed)")));
            }
            let mut sorted = ring.clone();
            sorted.sort_unstable();
            if sorted.windows(2).any(|w| w[0] == w[1]) {
                return Err(mesh_err(format!("cell {id} repeats a vertex")));
            }
            if let Some(&v) = ring.iter().find(|&&v| v as usize >= nv) {
                return Err(mesh_err(format!("cell {id} refers to missing vertex slot {v}")));
            }
            let r = self.ring_positions(c);
            if signed_area(&r) <= 0.0 {
                return Err(mesh_err(format!("cell {id} is inverted (signed area {:.3e})", signed_area(&r))));
            }
            if !is_simple(&r) {
                return Err(mesh_err(format!("cell {id} crosses itself")));
            }
            for i in 0..n {
                if let Some(other) = directed.insert((ring[i], ring[(i + 1) % n]), c as u32) {
                    return Err(mesh_err(format!(
                        "edge ({}, {}) has the same orientation in cells {} and {id}",
                        self.vertex_ids[ring[i] as usize],
                        self.vertex_ids[ring[(i + 1) % n] as usize],
                        self.cell_ids[other as usize]
                    )));
                }
            }
        }
        // Adjacency lists agree with the rings.
        let mut vc = vec![VertexCells::new(); nv];
        for (c, ring) in self.cells.iter().enumerate() {
            for &v in ring {
                vc[v as usize].push(c as u32);
            }
        }
        if vc != self.vcells {
            return Err(mesh_err("vertex-to-cell adjacency is stale".into()));
        }
        // Boundary edges: directed edges without their reverse.
        let boundary: Vec<(u32, u32)> = directed.keys().copied().filter(|&(a, b)| !directed.contains_key(&(b, a))).collect();
        let mut bdeg = vec![0u32; nv];
        let mut edeg = vec![0u32; nv];
        for &(a, b) in directed.keys() {
            if a < b || !directed.contains_key(&(b, a)) {
                edeg[a as usize] += 1;
                edeg[b as usize] += 1;
            }
        }
        for &(a, b) in &boundary {
            bdeg[a as usize] += 1;
            bdeg[b as usize] += 1;
        }
        for v in 0..nv {
            let id = self.vertex_ids[v];
            let (k, e, bd) = (vc[v].len() as u32, edeg[v], bdeg[v]);
            if k == 0 {
                return Err(mesh_err(format!("vertex {id} belongs to no cell")));
            }
            let fan = (bd == 0 && e == k) || (bd == 2 && e == k + 1);
            if !fan {
                return Err(mesh_err(format!("vertex {id} is not manifold ({k} cells, {e} edges, {bd} boundary edges)")));
            }
        }
        let n_edges = directed.len() - (directed.len() - boundary.len()) / 2;
        let chi = nv as i64 - n_edges as i64 + self.cells.len() as i64;
        let total_area: f64 = (0..self.cells.len()).map(|c| self.signed_area(c)).sum();
        match self.space {
            Some(b) => {
                if !boundary.is_empty() {
                    return Err(mesh_err(format!("periodic mesh has {} boundary edges", boundary.len())));
                }
                if chi != 0 {
                    return Err(mesh_err(format!("Euler characteristic V − E + F = {chi}, expected 0 on the torus")));
                }
                if (total_area - b.area()).abs() > 1e-8 * b.area() {
                    let culprit = self.overlap_message(self.overlap_culprit());
                    return Err(mesh_err(format!("cell areas sum to {total_area}, box area is {}: cells overlap ({culprit})", b.area())));
                }
            }
            None => self.validate_free_boundary(&boundary, chi, total_area)?,
        }
        Ok(())
    }

    fn validate_free_boundary(&self, boundary: &[(u32, u32)], chi: i64, total_area: f64) -> Result<()> {
        let next: HashMap<u32, u32> = boundary.iter().copied().collect();
        let mut seen: HashMap<u32, bool> = HashMap::new();
        let mut loops = 0i64;
        let mut enclosed = 0.0;
        let mut starts: Vec<u32> = next.keys().copied().collect();
        starts.sort_unstable();
        for s in starts {
            if seen.contains_key(&s) {
                continue;
            }
            loops += 1;
            let mut ring = Vec::new();
            let mut v = s;
            loop {
                seen.insert(v, true);
                ring.push(self.pos[v as usize]);
                v = next[&v];
                if v == s {
                    break;
                }
            }
            enclosed += signed_area(&ring);
        }
        if chi != loops {
            return Err(mesh_err(format!("Euler characteristic V − E + F = {chi} with {loops} boundary loops: the tissue has a hole")));
        }
        if (total_area - enclosed).abs() > 1e-8 * enclosed.abs().max(1.0) {
            let culprit = self.overlap_message(self.overlap_culprit());
            return Err(mesh_err(format!("cell areas sum to {total_area}, the boundary encloses {enclosed}: cells overlap ({culprit})")));
        }
        if let Some((p, q)) = crossing_edges(&self.pos, boundary) {
            let id = |v: u32| self.vertex_ids[v as usize];
            return Err(mesh_err(format!("the boundary crosses itself: edges ({}, {}) and ({}, {})", id(p.0), id(p.1), id(q.0), id(q.1))));
        }
        Ok(())
    }
}
