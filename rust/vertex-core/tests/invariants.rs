//! Property tests: mesh invariants hold after long random sequences of T1 and T2, on free
//! and periodic meshes, and through long high-motility runs at the free boundary.
#![allow(clippy::unwrap_used)] // a failed unwrap is a failed test

use proptest::prelude::*;
use rand::{Rng, SeedableRng, rngs::StdRng};
use vertex_core::geometry::Vec2;
use vertex_core::mesh::Mesh;
use vertex_core::model::Model;
use vertex_core::motility::Field;
use vertex_core::sim::{Event, SimConfig, Simulation};
use vertex_core::topology::{apply_t1, apply_t2};

fn jittered(nx: usize, ny: usize, periodic: bool, seed: u64, amount: f64) -> Mesh {
    let mut m = Mesh::hexagonal(nx, ny, periodic).unwrap();
    let mut rng = StdRng::seed_from_u64(seed);
    let pos: Vec<Vec2> =
        m.positions().iter().map(|p| p + Vec2::new(rng.random_range(-amount..amount), rng.random_range(-amount..amount))).collect();
    m.set_positions(&pos).unwrap();
    m.validate().unwrap();
    m
}

/// Random T1s on random edges, and T2 on any triangle that appears (after shrinking it).
fn random_topology(mut m: Mesh, seed: u64, n_ops: usize) -> (Mesh, usize, usize) {
    let mut rng = StdRng::seed_from_u64(seed);
    let (mut t1, mut t2) = (0, 0);
    for _ in 0..n_ops {
        let edges = m.edges();
        let (a, b) = edges[rng.random_range(0..edges.len())];
        // As the dynamics would: the edge first shrinks (if that leaves the mesh valid), then flips.
        let before = m.positions().to_vec();
        let d = m.delta(a as usize, b as usize);
        let shrink = rng.random_range(0.3..0.5);
        let mut pos = before.clone();
        pos[a as usize] += d * shrink;
        pos[b as usize] -= d * shrink;
        m.set_positions(&pos).unwrap();
        if m.validate().is_err() {
            m.set_positions(&before).unwrap();
            continue;
        }
        let len = rng.random_range(0.02..0.2);
        if apply_t1(&mut m, a, b, len).is_ok() {
            t1 += 1;
        }
        m.validate().unwrap_or_else(|e| panic!("after T1 ({a}, {b}): {e}"));
        if let Some(c) = (0..m.n_cells()).find(|&c| m.cells()[c].len() == 3) {
            if m.n_cells() > 4 && apply_t2(&mut m, c).is_ok() {
                t2 += 1;
            }
            m.validate().unwrap_or_else(|e| panic!("after T2: {e}"));
        }
    }
    (m, t1, t2)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, rng_seed: proptest::test_runner::RngSeed::Fixed(20_261_213), ..ProptestConfig::default() })]
    #[test]
    fn free_mesh_survives_random_t1_t2(seed in any::<u64>()) {
        let (m, t1, _) = random_topology(jittered(7, 6, false, seed, 0.05), seed, 400);
        prop_assert!(t1 > 50, "only {t1} T1s applied");
        prop_assert!(m.validate().is_ok());
    }

    #[test]
    fn periodic_mesh_survives_random_t1_t2(seed in any::<u64>()) {
        let (m, t1, _) = random_topology(jittered(6, 6, true, seed, 0.05), seed, 400);
        prop_assert!(t1 > 50, "only {t1} T1s applied");
        let b = m.periodic_box().unwrap();
        let total: f64 = (0..m.n_cells()).map(|c| m.signed_area(c)).sum();
        prop_assert!((total - b.area()).abs() < 1e-9 * b.area());
    }
}

#[test]
fn t2_happens_in_random_sequences() {
    let total: usize = (0..6).map(|s| random_topology(jittered(6, 6, true, s, 0.05), s, 400).2).sum();
    assert!(total > 0, "no T2 in six random sequences");
}

#[test]
fn high_motility_free_explant_stays_valid() {
    let mesh = jittered(10, 10, false, 3, 0.02);
    let model = Model::new(1.0, 1.0, 0.1, -0.74).unwrap();
    let cfg = SimConfig { motility: Field::Uniform(0.04), seed: 9, t1_length: 0.08, ..SimConfig::default() };
    let mut sim = Simulation::new(mesh, model, cfg).unwrap();
    let mut boundary = 0;
    for _ in 0..100 {
        sim.run_steps(1000).unwrap();
        sim.mesh().validate().unwrap_or_else(|e| panic!("step {}: {e}", sim.step()));
        boundary += sim.take_events().iter().filter(|e| matches!(e, Event::T1 { boundary: true, .. })).count();
    }
    let c = sim.counters();
    assert!(c.t1 >= 1000, "only {} T1s", c.t1);
    assert!(boundary >= 100 && c.t1_boundary as usize == boundary, "boundary T1s: {boundary}");
}

#[test]
fn debug_mode_validates_every_step() {
    let mesh = jittered(6, 6, true, 5, 0.02);
    let model = Model::new(1.0, 1.0, 0.1, -0.74).unwrap();
    let cfg = SimConfig { motility: Field::Uniform(0.03), validate_every_step: true, ..SimConfig::default() };
    let mut sim = Simulation::new(mesh, model, cfg).unwrap();
    sim.run_steps(2000).unwrap();
    assert!(sim.counters().t1 > 0);
}
