//! Building a mesh: from arrays (checked), the honeycomb, and stable ids set by the caller.

use super::*;

impl Mesh {
    /// Build a mesh from positions and counter-clockwise cell rings, checking every invariant
    /// (see [`Mesh::validate`]). Positions in a periodic box are wrapped into it.
    pub fn from_parts(positions: Vec<Vec2>, cells: Vec<Vec<u32>>, space: Option<PeriodicBox>) -> Result<Self> {
        let nv = positions.len();
        if let Some((i, p)) = positions.iter().enumerate().find(|(_, p)| !(p.x.is_finite() && p.y.is_finite())) {
            return Err(invalid("vertices", format!("vertex {i} has a non-finite position ({}, {})", p.x, p.y)));
        }
        if cells.is_empty() {
            return Err(invalid("cells", "at least one cell is needed"));
        }
        for (c, ring) in cells.iter().enumerate() {
            if ring.len() < 3 {
                return Err(invalid("cells", format!("cell {c} has {} vertices; a cell needs at least 3", ring.len())));
            }
            if ring.len() > MAX_CORNERS {
                return Err(invalid(
                    "cells",
                    format!("cell {c} has {} vertices; at most {MAX_CORNERS} are supported (split it)", ring.len()),
                ));
            }
            if let Some(&v) = ring.iter().find(|&&v| v as usize >= nv) {
                return Err(invalid("cells", format!("cell {c} refers to vertex {v}, but there are only {nv} vertices")));
            }
        }
        let pos = match space {
            Some(b) => positions.into_iter().map(|p| b.wrap(p)).collect(),
            None => positions,
        };
        let nc = cells.len();
        let mut mesh = Mesh {
            pos,
            vertex_ids: (0..nv as u64).collect(),
            cells: cells.iter().map(|r| Ring::from_slice(r)).collect(),
            cell_ids: (0..nc as u64).collect(),
            vcells: Vec::new(),
            space,
            next_vertex_id: nv as u64,
            next_cell_id: nc as u64,
        };
        mesh.rebuild_adjacency();
        if let Some(v) = mesh.vcells.iter().position(SmallVec::is_empty) {
            return Err(invalid("vertices", format!("vertex {v} belongs to no cell; remove unused vertices")));
        }
        for c in 0..nc {
            if mesh.signed_area(c) <= 0.0 {
                return Err(invalid(
                    "cells",
                    format!(
                        "cell {c} is clockwise or degenerate (signed area {:.3e}); list its vertices counter-clockwise",
                        mesh.signed_area(c)
                    ),
                ));
            }
        }
        mesh.validate().map_err(|e| match e {
            Error::InvalidMesh(m) => invalid("cells", m),
            other => other,
        })?;
        Ok(mesh)
    }

    /// A regular honeycomb of `nx × ny` hexagonal cells of area 1 (pointy-top hexagons,
    /// rows offset by half a cell). Periodic meshes need `nx ≥ 3` and an even `ny ≥ 4`;
    /// the box is `(nx √3 s, 1.5 ny s)` with side `s = sqrt(2 / (3√3))`.
    pub fn hexagonal(nx: usize, ny: usize, periodic: bool) -> Result<Self> {
        if nx == 0 || ny == 0 {
            return Err(invalid("nx, ny", "need at least one cell in each direction"));
        }
        if periodic && (nx < 3 || ny < 4 || ny % 2 == 1) {
            return Err(invalid("nx, ny", format!("a periodic honeycomb needs nx ≥ 3 and an even ny ≥ 4, got ({nx}, {ny})")));
        }
        let s = (2.0 / (3.0 * 3f64.sqrt())).sqrt();
        let (ux, uy) = (0.5 * 3f64.sqrt() * s, 0.5 * s); // lattice units of corner coordinates
        let corners: [(i64, i64); 6] = [(1, 1), (0, 2), (-1, 1), (-1, -1), (0, -2), (1, -1)];
        let (mx, my) = (2 * nx as i64, 3 * ny as i64);
        let mut index: HashMap<(i64, i64), u32> = HashMap::new();
        let mut pos = Vec::new();
        let mut cells = Vec::with_capacity(nx * ny);
        for j in 0..ny as i64 {
            for i in 0..nx as i64 {
                let (cx, cy) = (2 * i + (j & 1) + 1, 3 * j + 2);
                let ring = corners
                    .iter()
                    .map(|&(dx, dy)| {
                        let (mut x, mut y) = (cx + dx, cy + dy);
                        if periodic {
                            x = x.rem_euclid(mx);
                            y = y.rem_euclid(my);
                        }
                        *index.entry((x, y)).or_insert_with(|| {
                            pos.push(Vec2::new(x as f64 * ux, y as f64 * uy));
                            (pos.len() - 1) as u32
                        })
                    })
                    .collect();
                cells.push(ring);
            }
        }
        let space = if periodic { Some(PeriodicBox::new(mx as f64 * ux, my as f64 * uy, 0.0)?) } else { None };
        Self::from_parts(pos, cells, space)
    }

    /// Restore stable ids (e.g. from a saved trajectory); ids must be unique.
    pub fn set_ids(&mut self, vertex_ids: Vec<u64>, cell_ids: Vec<u64>) -> Result<()> {
        if vertex_ids.len() != self.pos.len() || cell_ids.len() != self.cells.len() {
            return Err(invalid("ids", "need one id per vertex and one per cell"));
        }
        for (name, ids) in [("vertex_ids", &vertex_ids), ("cell_ids", &cell_ids)] {
            let mut s = ids.clone();
            s.sort_unstable();
            if s.windows(2).any(|w| w[0] == w[1]) {
                return Err(invalid(name, "ids must be unique"));
            }
        }
        self.next_vertex_id = vertex_ids.iter().max().map_or(0, |m| m + 1).max(self.next_vertex_id);
        self.next_cell_id = cell_ids.iter().max().map_or(0, |m| m + 1).max(self.next_cell_id);
        self.vertex_ids = vertex_ids;
        self.cell_ids = cell_ids;
        Ok(())
    }

    /// Set the counter of new vertex ids (restoring a saved state exactly); it must exceed every
    /// vertex id in use.
    pub fn set_next_vertex_id(&mut self, next: u64) -> Result<()> {
        if let Some(&m) = self.vertex_ids.iter().max()
            && next <= m
        {
            return Err(invalid("next_vertex_id", format!("{next} does not exceed the largest vertex id in use, {m}")));
        }
        self.next_vertex_id = next;
        Ok(())
    }
}
