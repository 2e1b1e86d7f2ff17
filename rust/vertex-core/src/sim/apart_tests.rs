//! Tests of the T1s computed side by side (`apart`): long random sequences of T1s and T2s
//! applied through the pass of a settling round on two threads and on one give the same mesh,
//! counters and events bit for bit, keep every mesh invariant, and are undone exactly by the
//! move's undo.

use proptest::prelude::*;
use rand::{Rng, SeedableRng, rngs::StdRng};

use super::settle::Candidate;
use super::undo::MoveUndo;
use super::*;
use crate::mesh::Mesh;
use crate::model::Model;
use crate::motility::Field;

/// A honeycomb of `n × n` cells with jittered vertices.
fn jittered(n: usize, periodic: bool, seed: u64) -> Mesh {
    let mut m = Mesh::hexagonal(n, n, periodic).unwrap();
    let mut rng = StdRng::seed_from_u64(seed);
    let pos: Vec<Vec2> =
        m.positions().iter().map(|p| p + Vec2::new(rng.random_range(-0.05..0.05), rng.random_range(-0.05..0.05))).collect();
    m.set_positions(&pos).unwrap();
    m
}

/// The kernel's bookkeeping after a round of changes, as `settle` does it.
fn refresh(sim: &mut Simulation) {
    let mut cells = std::mem::take(&mut sim.touched);
    cells.sort_unstable();
    cells.dedup();
    if std::mem::take(&mut sim.slots_shifted) || !sim.patch(&cells) {
        sim.compile();
    }
}

/// `rounds` rounds of random T1 candidates (any edge: as the crossing detector's, with no
/// length test, or as a fold's, with its fallbacks) and a T2 of a random triangle, on one and on two threads, inside one move's
/// undo; every round compared bit for bit and validated; then the move undone.
fn random_rounds(periodic: bool, seed: u64, rounds: usize) -> (u64, u64, u64) {
    // 1296 cells: two parts on two threads (at least 512 cells each) while T2s and
    // detachments remove up to a few hundred.
    let mesh = jittered(36, periodic, seed);
    let start = mesh.fingerprint();
    let model = Model::new(1.0, 1.0, 0.04, -0.30).unwrap();
    let sims: Vec<Simulation> = [1, 2]
        .into_iter()
        .map(|threads| {
            let cfg = SimConfig { motility: Field::Uniform(0.01), t1_length: 0.3, threads: Some(threads), seed, ..SimConfig::default() };
            let mut sim = Simulation::new(mesh.clone(), model, cfg).unwrap();
            sim.set_timers(true);
            sim.undo = Some(MoveUndo::new(sim.mesh.positions().to_vec()));
            sim
        })
        .collect();
    let [mut one, mut two]: [Simulation; 2] = sims.try_into().unwrap();
    assert_eq!(two.kernel.parts.len(), 2, "two parts on two threads");
    let mut rng = StdRng::seed_from_u64(seed ^ 0x5eed);
    for round in 0..rounds {
        // Candidates: random edges, a few of them at one vertex (their neighbourhoods meet).
        let m = &one.mesh;
        let ids = m.vertex_ids();
        let mut edges = Vec::new();
        for _ in 0..rng.random_range(2..16) {
            let v = rng.random_range(0..m.n_vertices()) as u32;
            let near = m.neighbours(v);
            for _ in 0..if rng.random_bool(0.2) { 2 } else { 1 } {
                let u = near[rng.random_range(0..near.len())];
                edges.push((ids[v as usize].min(ids[u as usize]), ids[v as usize].max(ids[u as usize])));
            }
        }
        edges.sort_unstable();
        edges.dedup();
        let whys: Vec<Candidate> = edges
            .iter()
            .map(|_| match rng.random_range(0..10) {
                0 => Candidate::Short,
                1 | 2 => Candidate::Fold,
                _ => Candidate::Crossed,
            })
            .collect();
        let t2 = (0..m.n_cells()).filter(|&c| m.cells()[c].len() == 3).nth(rng.random_range(0..8));
        let t2 = t2.map(|c| m.cell_ids()[c]);
        for sim in [&mut one, &mut two] {
            sim.on_threads(|sim| {
                sim.t1_pass(edges.clone(), whys.clone());
                // (A T1 at the free boundary may have detached the triangle.)
                if let Some(c) = t2.and_then(|id| sim.mesh.cell_ids().iter().position(|&x| x == id)) {
                    let _ = sim.t2_on(c);
                }
            });
            refresh(sim);
            sim.mesh.validate().unwrap_or_else(|e| panic!("round {round}: {e}"));
        }
        assert_eq!(one.mesh.fingerprint(), two.mesh.fingerprint(), "round {round}");
        assert_eq!(one.mesh.vcells, two.mesh.vcells, "round {round}");
        assert_eq!(one.counters, two.counters, "round {round}");
        assert_eq!(one.events, two.events, "round {round}");
    }
    assert_eq!(two.kernel.parts.len(), 2, "still two parts");
    let (c, apart) = (one.counters, two.timers().unwrap().t1_apart);
    for sim in [&mut one, &mut two] {
        let undo = sim.undo.take().unwrap();
        let b = sim.mesh.periodic_box();
        sim.undo_move(undo, b, Counters::default(), 0);
        assert_eq!(sim.mesh.fingerprint(), start, "the move's undo gives the start back");
        assert!(sim.events.is_empty() && sim.counters.t1 == 0);
        sim.mesh.validate().unwrap();
    }
    (c.t1, c.t2, apart)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 6, rng_seed: proptest::test_runner::RngSeed::Fixed(20_261_221), ..ProptestConfig::default() })]
    #[test]
    fn t1s_side_by_side_match_one_thread_and_undo(seed in any::<u64>(), periodic in any::<bool>()) {
        let (t1, _, apart) = random_rounds(periodic, seed, 150);
        prop_assert!(t1 > 300, "only {t1} T1s applied");
        prop_assert!(apart > 300, "only {apart} candidates computed side by side");
    }
}

/// Over a few sequences T2s happen too (slots shift between rounds and within them).
#[test]
fn random_rounds_include_t2s() {
    let t2: u64 = (0..4).map(|s| random_rounds(s % 2 == 0, s, 150).1).sum();
    assert!(t2 > 0, "no T2 in four sequences");
}
