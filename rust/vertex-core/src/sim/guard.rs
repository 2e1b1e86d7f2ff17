//! The guards against self-intersection: local folds of a ring and of the free boundary,
//! self-crossing rings, far contacts of the free boundary, and the tiling of a periodic box.
//! Reads the mesh; adds what it finds to a scan or fails the move.

use crate::error::Result;
use crate::geometry::{Vec2, segments_intersect, star_shaped};
use crate::model::CellGeometry;

use super::Simulation;
use super::scan::CellScan;
use crate::error::Divergence;
use crate::topology::{BOUNDARY_FOLD_WINDOW, BOUNDARY_NEAR, boundary_crossing_far};

/// Two non-adjacent edges `(i, j)` (edge `i` is `r[i] → r[i+1]`) of ring `r` that meet, if any.
pub(super) fn ring_crossing(r: &[Vec2]) -> Option<(usize, usize)> {
    let n = r.len();
    for i in 0..n.saturating_sub(2) {
        let (p, q) = (r[i], r[i + 1]);
        for j in i + 2..n {
            if i == 0 && j == n - 1 {
                continue;
            }
            if segments_intersect(p, q, r[j], r[(j + 1) % n]) {
                return Some((i, j));
            }
        }
    }
    None
}

/// The simple-polygon guard of one cell's ring, for a ring that is not convex
/// ([`CellGeometry::maybe_not_simple`]; skipped when the local fold tests found a fold in it:
/// the fold is resolved first and the cell scanned again).
#[inline]
pub(super) fn check_simple(r: &[Vec2], c: usize, scan: &mut CellScan) {
    if scan.crossed.is_none()
        && !star_shaped(r)
        && let Some((i, j)) = ring_crossing(r)
    {
        scan.crossed = Some((c, i, j));
    }
}

/// Local folds of a ring, reported as `(edge to flip, first vertex of the crossing, number of
/// its vertices)`: an edge `j → j+1` whose neighbours `j−1 → j` and `j+1 → j+2` cross (it
/// passed through zero length within one step), and a two-edge spike whose sides' outer
/// neighbours cross. Only the candidates of the cell's fold masks are tested
/// ([`CellGeometry::fold_edges`], [`CellGeometry::fold_tips`]: both need a corner that turns
/// back, and turns that add up to at least π; none in a convex ring); rings longer than 63
/// with a sharp corner test every edge and corner.
pub(super) fn folded_edges(r: &[Vec2], g: &CellGeometry, mut found: impl FnMut(usize, usize, usize)) {
    let n = r.len();
    if n < 4 || g.sharp == 0 {
        return;
    }
    if n > 63 {
        // Long rings: test every edge and corner.
        (0..n).for_each(|j| fold_tests(r, j, true, true, &mut found));
        return;
    }
    let (edges, tips) = (g.fold_edges, g.fold_tips);
    for j in crate::model::set_bits(edges | tips) {
        fold_tests(r, j, edges >> j & 1 == 1, tips >> j & 1 == 1, &mut found);
    }
}

/// The two fold tests at index `j` of ring `r` (see [`folded_edges`]).
#[inline]
pub(super) fn fold_tests(r: &[Vec2], j: usize, edge: bool, tip: bool, found: &mut impl FnMut(usize, usize, usize)) {
    let n = r.len();
    let wrap = |i: usize| if i >= n { i - n } else { i };
    let (j0, j1, j2) = (wrap(j + n - 1), wrap(j + 1), wrap(j + 2));
    if edge && segments_intersect(r[j0], r[j], r[j1], r[j2]) {
        found(j, j0, 4);
    }
    if tip && n >= 5 {
        let jm2 = wrap(j + n - 2);
        if segments_intersect(r[jm2], r[j0], r[j1], r[j2]) {
            let len = |k: usize| (r[wrap(k + 1)] - r[k]).norm();
            found(if len(j0) < len(j) { j0 } else { j }, jm2, 5);
        }
    }
}

/// Folds of a free-boundary loop spanning up to [`BOUNDARY_FOLD_WINDOW`] edges: boundary
/// edges `i−1` and `i+k` cross. Reports the shortest edge in between (the one to flip) and
/// the range of loop positions `first..=last` of the crossing (indices taken modulo `n`).
pub(super) fn boundary_folds(r: &[Vec2], mut found: impl FnMut(usize, usize, usize)) {
    let n = r.len();
    if n < 6 {
        return;
    }
    for i in 0..n {
        let (p0, p1) = (r[(i + n - 1) % n], r[i]);
        for k in 1..=BOUNDARY_FOLD_WINDOW.min(n - 3) {
            if segments_intersect(p0, p1, r[(i + k) % n], r[(i + k + 1) % n]) {
                let len = |j: usize| (r[(j + 1) % n] - r[j % n]).norm();
                let j = (i..i + k).min_by(|&a, &b| len(a).total_cmp(&len(b))).unwrap_or(i);
                found(j % n, i + n - 1, i + k + 1 + n);
            }
        }
    }
}

impl Simulation {
    /// Add the folds along the free boundary; a divergence if a cell is inverted.
    pub(super) fn finish_scan(&mut self, mut scan: CellScan) -> Result<CellScan> {
        self.kernel.fresh = true;
        if let Some((c, a)) = scan.inverted {
            self.kernel.fresh = false;
            return Err(self.diverged(Divergence::Inverted { cell: self.mesh.cell_ids()[c], area: a }));
        }
        if let Some((c, i, j)) = scan.crossed {
            self.kernel.fresh = false;
            let ring = &self.mesh.cells()[c];
            let (n, ids) = (ring.len(), self.mesh.vertex_ids());
            let edge = |k: usize| (ids[ring[k] as usize], ids[ring[(k + 1) % n] as usize]);
            let cause = Divergence::SelfCrossing { cell: self.mesh.cell_ids()[c], edges: [edge(i), edge(j)] };
            return Err(self.diverged(cause));
        }
        // The free boundary must not cross itself anywhere (contacts beyond the fold window
        // make the move fail, so it is retaken in halves or rejected).
        if !self.kernel.boundary_loops.is_empty() {
            // Look past near crossings (folds) so that they cannot hide a far one.
            if let Some((p, q)) = boundary_crossing_far(self.mesh.positions(), &self.kernel.boundary_loops, BOUNDARY_NEAR) {
                let ids = self.mesh.vertex_ids();
                let id = |e: (u32, u32)| (ids[e.0 as usize], ids[e.1 as usize]);
                self.kernel.fresh = false;
                return Err(self.diverged(Divergence::BoundaryContact { edges: [id(p), id(q)] }));
            }
        }
        let mut ring = Vec::new();
        for lp in &self.kernel.boundary_loops {
            ring.clear();
            ring.extend(lp.iter().map(|&v| self.mesh.positions()[v as usize]));
            let n = lp.len();
            boundary_folds(&ring, |i, first, last| {
                scan.folded.push((lp[i], lp[(i + 1) % n]));
                scan.fold_spans.push((first..=last).map(|j| lp[j % n]).collect());
            });
        }
        Ok(scan)
    }

    /// The overlap guard of a periodic box, after a whole cell pass: the cells tile the
    /// torus, so their signed areas sum to the box area (to [`TILING_TOLERANCE`]); they do
    /// not when a cell outgrows half the box (its ring no longer closes) or cells overlap.
    pub(super) fn check_tiling(&mut self, scan: CellScan) -> Result<CellScan> {
        let Some(b) = self.mesh.periodic_box() else { return Ok(scan) };
        if (scan.area_sum - b.area()).abs() <= TILING_TOLERANCE * b.area() {
            return Ok(scan);
        }
        self.kernel.fresh = false;
        let culprit = self.mesh.overlap_culprit();
        let (cell, detail) = (self.mesh.cell_ids()[culprit], self.mesh.overlap_message(culprit));
        Err(self.diverged(Divergence::Overlap { area_sum: scan.area_sum, box_area: b.area(), cell, detail }))
    }
}

/// Relative tolerance of the overlap guard (tighter than `Mesh::validate`'s 1e-8; rounding
/// of the area sum is far below it).
pub(super) const TILING_TOLERANCE: f64 = 1e-9;

#[cfg(test)]
mod guard_tests {
    use super::*;
    use crate::mesh::Mesh;
    use crate::model::{Model, cell_corner_forces};
    use crate::motility::Field;
    use crate::sim::{SimConfig, Simulation};

    fn ring(pts: &[(f64, f64)]) -> Vec<Vec2> {
        pts.iter().map(|&(x, y)| Vec2::new(x, y)).collect()
    }

    fn may_self_intersect(r: &[Vec2]) -> bool {
        let model = Model::new(1.0, 1.0, 0.1, -0.74).expect("model");
        cell_corner_forces(&model, r, &mut vec![Vec2::zeros(); r.len()]).maybe_not_simple
    }

    /// The star test is sufficient: on random rings (5–8 corners jittered about a circle, many
    /// of them reflex, some crossing), no star-shaped ring has two edges that meet, and it
    /// spares most simple non-convex rings the O(n²) test.
    #[test]
    fn star_shaped_rings_never_cross() {
        use crate::rng::{CounterRng, Stream};
        let (mut star, mut simple, mut crossing) = (0, 0, 0);
        for k in 0..200_000u64 {
            let mut rng = CounterRng::new(11, k, Stream::VertexNoise, 0);
            let n = 5 + (k % 4) as usize;
            let jitter = 0.2 + 0.6 * ((k / 4) % 5) as f64 / 4.0;
            let r: Vec<Vec2> = (0..n)
                .map(|i| {
                    let a = std::f64::consts::TAU * i as f64 / n as f64;
                    Vec2::new(a.cos() + jitter * rng.normal(), a.sin() + jitter * rng.normal())
                })
                .collect();
            let crosses = ring_crossing(&r).is_some();
            crossing += usize::from(crosses);
            if !crosses && may_self_intersect(&r) {
                simple += 1;
                star += usize::from(star_shaped(&r));
            }
            assert!(!(star_shaped(&r) && crosses), "star-shaped ring {k} crosses: {r:?}");
        }
        assert!(crossing > 10_000, "too few crossing rings to test: {crossing}");
        assert!(star * 2 > simple, "the star test spares only {star} of {simple} simple non-convex rings");
    }

    #[test]
    fn convex_rings_skip_the_simple_polygon_test() {
        let hex: Vec<Vec2> = (0..6).map(|i| Vec2::new((i as f64 * 1.047).cos(), (i as f64 * 1.047).sin())).collect();
        assert!(!may_self_intersect(&hex));
        assert!(ring_crossing(&hex).is_none());
        let tri = ring(&[(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]);
        assert!(!may_self_intersect(&tri));
    }

    #[test]
    fn a_pentagram_turns_left_everywhere_but_winds_twice() {
        let star: Vec<Vec2> = (0..5)
            .map(|i| Vec2::new((i as f64 * 4.0 * std::f64::consts::PI / 5.0).cos(), (i as f64 * 4.0 * std::f64::consts::PI / 5.0).sin()))
            .collect();
        assert!(star.windows(3).all(|w| (w[1] - w[0]).perp(&(w[2] - w[1])) > 0.0));
        assert!(may_self_intersect(&star));
        assert!(ring_crossing(&star).is_some());
    }

    #[test]
    fn reflex_rings_are_tested_and_only_crossings_count() {
        // A simple L-shaped hexagon (one reflex corner): tested, no crossing.
        let l = ring(&[(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 1.0), (1.0, 2.0), (0.0, 2.0)]);
        assert!(may_self_intersect(&l));
        assert!(ring_crossing(&l).is_none());
        // The notch pushed through the far side: edges 2 and 5 (non-adjacent, three apart) cross.
        let bad = ring(&[(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (-0.5, 1.2), (1.0, 2.0), (0.0, 2.0)]);
        assert!(may_self_intersect(&bad));
        let (i, j) = ring_crossing(&bad).expect("crossing");
        assert!(j >= i + 2 && !(i == 0 && j == 5));
        assert!(!star_shaped(&bad));
        let mut scan = CellScan::default();
        check_simple(&bad, 7, &mut scan);
        assert_eq!(scan.crossed.map(|(c, _, _)| c), Some(7));
    }

    #[test]
    fn the_tiling_guard_fails_a_cell_wider_than_half_the_box() {
        let mesh = Mesh::hexagonal(3, 4, true).expect("mesh");
        let cfg = SimConfig { threads: Some(1), ..SimConfig::default() };
        let mut sim = Simulation::new(mesh, Model::new(1.0, 1.0, 0.1, -0.74).expect("model"), cfg).expect("sim");
        let b = sim.mesh.periodic_box().expect("box");
        let scan = sim.scan(b).expect("scan");
        assert!((scan.area_sum - b.area()).abs() < 1e-12 * b.area());
        assert!(sim.check_tiling(scan).is_ok());
        // A fake scan whose areas do not add up is a failed move naming a cell.
        let bad = CellScan { area_sum: b.area() * (1.0 + 1e-6), ..CellScan::default() };
        let e = sim.check_tiling(bad).expect_err("overlap").to_string();
        assert!(e.contains("cells overlap (cell "), "{e}");
    }

    #[test]
    fn validate_mode_rolls_back_to_the_step_before() {
        let mesh = Mesh::hexagonal(4, 4, false).expect("mesh");
        let cfg =
            SimConfig { threads: Some(1), validate_every_step: true, motility: Field::Uniform(0.01), seed: 3, ..SimConfig::default() };
        let mut sim = Simulation::new(mesh, Model::new(1.0, 1.0, 0.1, -0.74).expect("model"), cfg).expect("sim");
        sim.run_steps(3).expect("steps");
        let (pos, counters) = (sim.mesh.pos.clone(), sim.counters());
        let snap = sim.snapshot();
        sim.run_steps(1).expect("step");
        let after = sim.mesh.pos.clone();
        sim.step -= 1;
        sim.roll_back(snap);
        assert_eq!((sim.step(), &sim.mesh.pos, sim.counters()), (3, &pos, counters));
        // The kernel is rebuilt: the same step again gives the same result.
        sim.run_steps(1).expect("step");
        assert_eq!(sim.mesh.pos, after);
    }

    /// Cost of the simple-polygon guard beside the corner forces, on the bench's fluid tissue
    /// (run with `cargo test --release -p vertex-core guard_cost -- --ignored --nocapture`).
    #[test]
    #[ignore]
    fn guard_cost() {
        let mesh = Mesh::hexagonal(64, 64, true).expect("mesh");
        let model = Model::new(1.0, 1.0, 0.1, -2.0 * 0.1 * 3.7).expect("model");
        let cfg = SimConfig { motility: Field::Uniform(0.01), t1_length: 0.04, threads: Some(1), seed: 1, ..SimConfig::default() };
        let mut sim = Simulation::new(mesh, model, cfg).expect("sim");
        sim.run_steps(3000).expect("warm-up");
        let rings: Vec<Vec<Vec2>> = (0..sim.mesh.n_cells()).map(|c| sim.mesh.ring_positions(c)).collect();
        let flags: Vec<bool> = rings.iter().map(|r| may_self_intersect(r)).collect();
        let flagged = flags.iter().filter(|&&f| f).count();
        let mut out = vec![Vec2::zeros(); 64];
        let (mut t_forces, mut t_guard, mut sink) = (0.0, 0.0, 0.0);
        for _ in 0..50 {
            let t = std::time::Instant::now();
            for r in &rings {
                sink += cell_corner_forces(&sim.model, r, &mut out).area;
            }
            t_forces += t.elapsed().as_secs_f64();
            let t = std::time::Instant::now();
            for (c, r) in rings.iter().enumerate() {
                let mut scan = CellScan::default();
                if flags[c] {
                    check_simple(r, c, &mut scan);
                }
                sink += scan.crossed.map_or(0.0, |x| x.1 as f64);
            }
            t_guard += t.elapsed().as_secs_f64();
        }
        let t = std::time::Instant::now();
        for _ in 0..20 {
            sim.run_steps(1).expect("step");
        }
        let t_step = t.elapsed().as_secs_f64() / 20.0;
        eprintln!(
            "cells {}, flagged {} ({:.1} %), corner forces {:.3} ms/pass, guard {:.3} ms/pass ({:.1} % of the forces, {:.2} % of a step of {:.3} ms) [{sink:.1}]",
            rings.len(),
            flagged,
            100.0 * flagged as f64 / rings.len() as f64,
            t_forces * 20.0,
            t_guard * 20.0,
            100.0 * t_guard / t_forces,
            100.0 * t_guard / 50.0 / t_step,
            t_step * 1e3
        );
    }
}
