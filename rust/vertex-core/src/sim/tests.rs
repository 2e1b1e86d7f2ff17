//! Tests of the step as a whole: thread independence, integrator identities, bitwise
//! equality of the fast paths with the general ones.

use super::guard::{fold_tests, folded_edges};
use super::integrate::normals;
use super::kernel::SlotIndex;
use super::*;
use crate::mesh::Mesh;
use crate::model::Model;
use crate::model::cell_corner_forces;
use crate::motility::Field;
use crate::rng::{CounterRng, Stream};
use rand_core::RngCore;

/// The id→slot index finds every id, as a table (dense ids) or a map (sparse ones).
#[test]
fn slot_index_finds_every_id() {
    let dense: Vec<u64> = (0..100).rev().collect();
    let sparse: Vec<u64> = (0..100).map(|i| i * 1_000_003 + 7).collect();
    for (ids, next, is_table) in [(dense, 100, true), (sparse, 99_000_305, false)] {
        let index = SlotIndex::new(&ids, next);
        assert_eq!(matches!(index, SlotIndex::Dense(_)), is_table);
        for (s, &id) in ids.iter().enumerate() {
            assert_eq!(index.get(id), Some(s as u32));
        }
        assert_eq!(index.get(next + 5), None);
    }
}

/// An undo copy gives back the mesh, adjacency included, also when refreshed in place.
#[test]
fn mesh_copies_give_the_mesh_back() {
    let mut sim = Simulation::new(
        Mesh::hexagonal(8, 8, false).unwrap(),
        Model::new(1.0, 1.0, 0.1, -0.74).unwrap(),
        SimConfig { threads: Some(1), motility: Field::Uniform(0.05), seed: 2, ..SimConfig::default() },
    )
    .unwrap();
    let first = sim.mesh.clone();
    sim.run_steps(2000).unwrap();
    assert!(sim.counters().t1 > 0);
    let copy = MeshCopy::of(&first, None);
    let refreshed = MeshCopy::of(&sim.mesh, Some(copy.clone()));
    for (back, mesh) in [(copy.into_mesh(), &first), (refreshed.into_mesh(), &sim.mesh)] {
        assert_eq!(back.fingerprint(), mesh.fingerprint());
        assert_eq!(back.vcells, mesh.vcells);
        assert_eq!((back.next_vertex_id, back.next_cell_id, back.cell_ids()), (mesh.next_vertex_id, mesh.next_cell_id, mesh.cell_ids()));
        back.validate().unwrap();
    }
}

/// The fused Euler pass (one part per thread, halos recomputed) gives the bitwise-same
/// trajectory for 1, 2 and 3 threads: a periodic fluid with T1s (4096 cells: 16 chunks, parts
/// of 8 / 5–6 chunks) and a free explant with boundary T1s (1600 cells: 3 parts on 3 threads).
#[test]
fn fused_parts_are_thread_independent() {
    use crate::mesh::Mesh;
    use crate::motility::Field;
    let model = Model::new(1.0, 1.0, 0.1, -0.74).unwrap();
    let run = |periodic: bool, threads: usize| {
        let (mesh, m, t1, steps) = if periodic {
            (Mesh::hexagonal(64, 64, true).unwrap(), 0.01, 0.04, 1500)
        } else {
            (Mesh::hexagonal(40, 40, false).unwrap(), 0.04, 0.08, 3000) // 3 parts on 3 or 4 threads
        };
        let cfg = SimConfig { motility: Field::Uniform(m), t1_length: t1, threads: Some(threads), seed: 5, ..SimConfig::default() };
        let mut sim = Simulation::new(mesh, model, cfg).unwrap();
        sim.run_steps(steps).unwrap();
        let bits: Vec<(u64, u64)> = sim.mesh().positions().iter().map(|p| (p.x.to_bits(), p.y.to_bits())).collect();
        (bits, sim.mesh().vertex_ids().to_vec(), sim.mesh().cells().to_vec(), sim.counters())
    };
    for periodic in [true, false] {
        let one = run(periodic, 1);
        assert!(one.3.t1 > 10 && (periodic || one.3.t1_boundary > 0), "{:?}", one.3);
        for threads in [2, 3, 4] {
            assert!(run(periodic, threads) == one, "periodic {periodic}: {threads} threads differ from 1");
        }
    }
}

/// Leimkuhler–Matthews is Euler's move with the noise `(ξ_n + ξ_{n+1})/2`: one step from
/// the same state differs from Euler's by exactly `a ((ξ_n + ξ_{n+1})/2 − ξ_n)` per vertex
/// (`a = sqrt(2 M dt / η)`), and without noise the two trajectories are bitwise the same.
#[test]
fn leimkuhler_matthews_is_euler_with_averaged_noise() {
    use crate::mesh::Mesh;
    use crate::motility::Field;
    use crate::rng::StepKey;
    let model = Model::new(1.0, 1.0, 0.1, -0.74).unwrap();
    let cfg = |integrator, m: f64| SimConfig { motility: Field::Uniform(m), integrator, seed: 3, t1_length: 0.0, ..SimConfig::default() };
    let mesh = Mesh::hexagonal(6, 6, true).unwrap();
    let step = |integrator, m, steps| {
        let mut sim = Simulation::new(mesh.clone(), model, cfg(integrator, m)).unwrap();
        sim.run_steps(steps).unwrap();
        sim
    };
    let (e, l) = (step(Integrator::Euler, 0.0, 200), step(Integrator::LeimkuhlerMatthews, 0.0, 200));
    assert_eq!(e.mesh().positions(), l.mesh().positions());
    let (m, n) = (0.01, 7);
    let (e, l) = (step(Integrator::Euler, m, n), step(Integrator::LeimkuhlerMatthews, m, n));
    // The accumulated difference after n steps is the drift's response to a different
    // noise, so compare single steps from one state instead.
    let (mut e1, mut l1) = (
        Simulation::new(e.mesh().clone(), model, cfg(Integrator::Euler, m)).unwrap(),
        Simulation::new(e.mesh().clone(), model, cfg(Integrator::LeimkuhlerMatthews, m)).unwrap(),
    );
    assert!(l.mesh().positions() != e.mesh().positions());
    e1.run_steps(1).unwrap();
    l1.run_steps(1).unwrap();
    let a = (2.0 * m * SimConfig::default().dt / SimConfig::default().eta).sqrt();
    let (k0, k1) = (StepKey::new(3, 0, Stream::VertexNoise), StepKey::new(3, 1, Stream::VertexNoise));
    let pbox = e.mesh().space.unwrap();
    for (v, &id) in e1.mesh().vertex_ids().iter().enumerate() {
        let (x0, x1) = (normals(k0, id), normals(k1, id));
        let expected = ((x0 + x1) * 0.5 - x0) * a;
        let got = pbox.minimum_image(l1.mesh().positions()[v] - e1.mesh().positions()[v]);
        assert!((got - expected).norm() < 1e-12, "vertex {id}: {got:?} vs {expected:?}");
    }
    assert_eq!(Integrator::from_name("leimkuhler_matthews").unwrap(), Integrator::LeimkuhlerMatthews);
}

/// A plain move (no shear, lab field, sub-step or applied force; clamped vertices held)
/// skips the general update's checks and gives bitwise what the general update gives: the
/// same noisy fluid run, with every 10th vertex clamped, and a zero external force on every
/// vertex (which takes the general update).
#[test]
fn plain_moves_match_the_general_update_bitwise() {
    use crate::mesh::Mesh;
    use crate::motility::Field;
    let model = Model::new(1.0, 1.0, 0.1, -0.74).unwrap();
    for threads in [1, 2] {
        let cfg = SimConfig { motility: Field::Uniform(0.02), t1_length: 0.04, seed: 5, threads: Some(threads), ..SimConfig::default() };
        let mut plain = Simulation::new(Mesh::hexagonal(40, 40, true).unwrap(), model, cfg.clone()).unwrap();
        let mut general = Simulation::new(Mesh::hexagonal(40, 40, true).unwrap(), model, cfg).unwrap();
        let zero: Vec<(u64, Vec2)> = general.mesh().vertex_ids().iter().map(|&id| (id, Vec2::zeros())).collect();
        general.set_external_forces(&zero).unwrap();
        // Every 10th vertex held (a plain move holds them without the general update).
        let held: Vec<u64> = general.mesh().vertex_ids().iter().copied().step_by(10).collect();
        plain.set_clamped(&held).unwrap();
        general.set_clamped(&held).unwrap();
        plain.run_steps(400).unwrap();
        general.run_steps(400).unwrap();
        assert!(plain.counters().t1 > 20, "{:?}", plain.counters());
        assert_eq!(plain.mesh().fingerprint(), general.mesh().fingerprint(), "{threads} threads");
    }
}

/// The fold masks only skip tests that cannot succeed: on random rings (convex, bent,
/// spiky and folded, with short edges), the masked tests (none for a convex ring) find
/// exactly the folds that testing every edge and corner next to a sharp corner finds, in
/// the same order.
#[test]
fn fold_masks_skip_no_fold() {
    let model = Model::new(1.0, 1.0, 0.1, -0.74).unwrap();
    let (mut rings, mut with_folds) = (0, 0);
    for case in 0..200_000u64 {
        let mut rng = CounterRng::new(7, case, Stream::VertexNoise, 0);
        let n = 4 + (rng.next_u64() % 7) as usize;
        let jitter = [0.0, 0.05, 0.3, 1.0][(rng.next_u64() % 4) as usize];
        let r: Vec<Vec2> = (0..n)
            .map(|i| {
                let a = i as f64 * std::f64::consts::TAU / n as f64;
                Vec2::new(a.cos() + jitter * rng.normal(), a.sin() + jitter * rng.normal())
            })
            .collect();
        let mut out = vec![Vec2::zeros(); n];
        let g = cell_corner_forces(&model, &r, &mut out);
        let mut filtered = Vec::new();
        folded_edges(&r, &g, |i, first, count| filtered.push((i, first, count)));
        // Every edge and corner next to a sharp corner, whether the ring is convex or not.
        let unit = |i: usize| (r[(i + 1) % n] - r[i]).normalize();
        let sharp = (0..n).fold(0u64, |m, i| m | u64::from(unit((i + n - 1) % n).dot(&unit(i)) < 0.0) << i);
        let mut all = Vec::new();
        if sharp != 0 {
            let edges = (sharp | sharp >> 1 | (sharp & 1) << (n - 1)) & ((1 << n) - 1);
            for j in crate::model::set_bits(edges | sharp) {
                fold_tests(&r, j, edges >> j & 1 == 1, sharp >> j & 1 == 1, &mut |i, first, count| all.push((i, first, count)));
            }
        }
        assert_eq!(filtered, all, "ring {r:?}");
        rings += 1;
        with_folds += usize::from(!all.is_empty());
    }
    assert!(with_folds > rings / 20, "too few folded rings to be a test: {with_folds} of {rings}");
}

/// The stiffness is the largest eigenvalue of the energy's Hessian: against a dense Hessian by
/// central differences of the model's forces (a jittered free honeycomb with a boundary
/// tension, and a periodic one), from below and within 2 %.
#[test]
fn stiffness_is_the_hessians_top_eigenvalue() {
    for periodic in [false, true] {
        let mut mesh = Mesh::hexagonal(4, 4, periodic).unwrap();
        let pos: Vec<Vec2> = mesh
            .positions()
            .iter()
            .enumerate()
            .map(|(i, p)| p + Vec2::new(0.06 * (i as f64 * 1.3).sin(), 0.05 * (i as f64 * 0.7).cos()))
            .collect();
        mesh.set_positions(&pos).unwrap();
        let model = Model::new(1.0, 1.0, 0.5, -3.5).unwrap().with_boundary_tension(0.2).unwrap();
        let n = 2 * mesh.n_vertices();
        let h = 1e-6;
        let mut hess = nalgebra::DMatrix::<f64>::zeros(n, n);
        for j in 0..n {
            let moved = |d: f64| {
                let mut p = mesh.positions().to_vec();
                p[j / 2][j % 2] += d;
                let mut t = mesh.clone();
                t.set_positions(&p).unwrap();
                model.forces(&t)
            };
            let (fp, fm) = (moved(h), moved(-h));
            for i in 0..n {
                hess[(i, j)] = -(fp[i / 2][i % 2] - fm[i / 2][i % 2]) / (2.0 * h);
            }
        }
        let sym = (&hess + hess.transpose()) * 0.5;
        let top = sym.symmetric_eigenvalues().max();
        let mut sim = Simulation::new(mesh, model, SimConfig { threads: Some(2), t1_length: 0.0, ..SimConfig::default() }).unwrap();
        let est = sim.stiffness();
        assert!(est <= top * (1.0 + 1e-6) && est >= 0.98 * top, "periodic {periodic}: {est} vs {top}");
        assert_eq!(sim.explicit_step_limit(), Some(2.0 * sim.config().eta / est));
    }
}

/// The crossing detector keeps every result independent of the thread count, in a periodic
/// fluid and in a free explant (boundary T1s), and finds T1s the end-of-step test misses.
#[test]
fn crossing_detection_is_thread_independent() {
    let model = Model::new(1.0, 1.0, 0.1, -0.74).unwrap();
    let run = |periodic: bool, threads: usize, crossing: bool| {
        let (mesh, m, t1) = if periodic {
            (Mesh::hexagonal(40, 40, true).unwrap(), 0.02, 0.04)
        } else {
            (Mesh::hexagonal(40, 40, false).unwrap(), 0.04, 0.08)
        };
        let cfg = SimConfig {
            motility: Field::Uniform(m),
            t1_length: t1,
            t1_crossing: crossing,
            threads: Some(threads),
            seed: 4,
            ..SimConfig::default()
        };
        let mut sim = Simulation::new(mesh, model, cfg).unwrap();
        sim.run_steps(1500).unwrap();
        (sim.mesh().fingerprint(), sim.counters())
    };
    for periodic in [true, false] {
        let one = run(periodic, 1, true);
        for threads in [2, 3] {
            assert_eq!(run(periodic, threads, true), one, "periodic {periodic}: {threads} threads differ");
        }
        let end_only = run(periodic, 1, false);
        assert!(one.1.t1 > end_only.1.t1, "periodic {periodic}: {:?} vs {:?}", one.1, end_only.1);
    }
}

/// The crossing detector shrinks the T1 count's dependence on dt: in a 256-cell periodic fluid
/// (p0 = 3.75, M = 0.01, threshold 0.04), its rate at dt = 2.5e-3 differs from its rate at a
/// quarter of that step by less than 8 % and by less than half of the end-of-step test's
/// difference (about −13 %; see the time-step page of the docs for the rates against dt).
#[test]
fn crossing_detection_shrinks_the_dt_bias_of_the_t1_rate() {
    let model = Model::new(1.0, 1.0, 0.04, -0.3).unwrap();
    let rate = |dt: f64, crossing: bool| {
        let mut total = 0u64;
        for seed in 0..2 {
            let cfg = SimConfig {
                dt,
                motility: Field::Uniform(0.01),
                t1_length: 0.04,
                t1_crossing: crossing,
                threads: Some(1),
                seed,
                ..SimConfig::default()
            };
            let mut sim = Simulation::new(Mesh::hexagonal(16, 16, true).unwrap(), model, cfg).unwrap();
            sim.run_steps((20.0 / dt).round() as u64).unwrap();
            let before = sim.counters().t1;
            sim.run_steps((30.0 / dt).round() as u64).unwrap();
            total += sim.counters().t1 - before;
        }
        total as f64
    };
    let crossing = rate(2.5e-3, true) / rate(6.25e-4, true) - 1.0;
    let end_only = rate(2.5e-3, false) / rate(6.25e-4, false) - 1.0;
    assert!(
        crossing.abs() < 0.08 && crossing.abs() < 0.5 * end_only.abs(),
        "bias at 4× the step: crossings {crossing:+.3}, end of step {end_only:+.3}"
    );
}

/// The net T1 count pairs exactly the reversals within the window: replayed from the events
/// (each T1's lost and gained cell pairs) by a plain search, the flip-flops are the counter's.
/// A T1's `gained` cells share an edge after its step and its `lost` cells do not (checked on
/// the steps with one T1), and a longer window pairs at least as many.
#[test]
fn flip_flops_pair_each_t1_with_its_reversal_within_the_window() {
    let model = Model::new(1.0, 1.0, 0.04, -0.3).unwrap();
    let mut counts = Vec::new();
    for window in [0.0, 0.2, 2.0] {
        let cfg = SimConfig {
            motility: Field::Uniform(0.01),
            t1_length: 0.04,
            t1_crossing: true,
            t1_flip_flop_window: window,
            threads: Some(2),
            seed: 3,
            ..SimConfig::default()
        };
        let mut sim = Simulation::new(Mesh::hexagonal(12, 12, true).unwrap(), model, cfg).unwrap();
        let mut t1s = Vec::new(); // (step at whose end, lost, gained)
        for _ in 0..6000 {
            sim.run_steps(1).unwrap();
            let step_t1s: Vec<_> = sim
                .take_events()
                .into_iter()
                .filter_map(|e| match e {
                    Event::T1 { lost, gained, .. } => Some((sim.step(), lost, gained)),
                    _ => None,
                })
                .collect();
            if let [(_, lost, gained)] = step_t1s[..] {
                let m = sim.mesh();
                let share = |p: [u64; 2]| {
                    let slot = |id| m.cell_ids().iter().position(|&c| c == id).unwrap();
                    let (a, b) = (&m.cells()[slot(p[0])], &m.cells()[slot(p[1])]);
                    a.iter().filter(|v| b.contains(v)).count() >= 2
                };
                assert!(share(gained) && !share(lost), "{lost:?} → {gained:?}");
            }
            t1s.extend(step_t1s);
        }
        let mut open: Vec<(u64, [u64; 2], [u64; 2])> = Vec::new();
        let mut pairs = 0u64;
        for &(s, lost, gained) in &t1s {
            open.retain(|&(s0, ..)| (s - s0) as f64 * sim.cfg.dt <= window);
            if let Some(k) = open.iter().position(|&(_, l, g)| l == gained && g == lost) {
                open.remove(k);
                pairs += 1;
            } else if window > 0.0 {
                open.push((s, lost, gained));
            }
        }
        let c = sim.counters();
        assert!(c.t1 > 200, "{c:?}");
        assert_eq!((c.t1, c.t1_flip_flops), (t1s.len() as u64, pairs));
        assert_eq!(c.t1_net(), c.t1 - 2 * pairs);
        counts.push(pairs);
    }
    assert!(counts[0] == 0 && counts[1] > 0 && counts[2] >= counts[1], "{counts:?}");
}
