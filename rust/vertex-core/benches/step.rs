//! Throughput of one step of a 4096-cell periodic tissue with motility noise (M = 0.01) and
//! T1 detection on, one and two threads, in two scenes: a fluid tissue at the package's
//! default p0 = 3.7 (about 1.5 T1 per step in steady state) and a solid one at p0 = 3.6
//! (T1 detection, rare T1s); the fluid high-T1 scene (p0 = 3.75 with β = 0.04, T1 threshold
//! 0.02: about 4 T1 per step; its warm-up as in `profile_step`'s `SCENE=fluid`); beside a
//! deterministic step without T1 (the baseline).
//! Each iteration runs `STEPS` steps in one call (as `run` does), so the thread pool's
//! hand-off is amortised; criterion reports elements/s = vertex-steps/s.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use vertex_core::{
    mesh::Mesh,
    model::Model,
    motility::Field,
    sim::{SimConfig, Simulation},
};

const STEPS: u64 = 20;

fn tissue(threads: usize, motility: f64, t1: f64, p0: f64) -> Simulation {
    let mesh = Mesh::hexagonal(64, 64, true).expect("mesh");
    let model = Model::new(1.0, 1.0, 0.1, -2.0 * 0.1 * p0).expect("model");
    let cfg = SimConfig { motility: Field::Uniform(motility), t1_length: t1, threads: Some(threads), seed: 1, ..SimConfig::default() };
    let mut sim = Simulation::new(mesh, model, cfg).expect("sim");
    sim.run_steps(3000).expect("warm-up"); // leave the perfect lattice for the steady state
    sim
}

/// The fluid high-T1 scene of `profile_step` (`SCENE=fluid`): the lattice melted for 10 time
/// units at M = 0.05, then 10 time units at M = 0.01.
fn fluid_high_t1(threads: usize) -> Simulation {
    let model = Model::new(1.0, 1.0, 0.04, -0.30).expect("model");
    let cfg = SimConfig { motility: Field::Uniform(0.01), t1_length: 0.02, threads: Some(threads), seed: 1, ..SimConfig::default() };
    let hot = SimConfig { motility: Field::Uniform(0.05), seed: 2, ..cfg.clone() };
    let mut melt = Simulation::new(Mesh::hexagonal(64, 64, true).expect("mesh"), model, hot).expect("sim");
    melt.run_steps(4000).expect("melt");
    let mut sim = Simulation::new(melt.mesh().clone(), model, cfg).expect("sim");
    sim.run_steps(4000).expect("warm-up");
    sim
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("step_4096_cells");
    for (name, threads, motility, t1, p0) in [
        ("fluid_noise_t1_1thread", 1, 0.01, 0.04, 3.7),
        ("fluid_noise_t1_2threads", 2, 0.01, 0.04, 3.7),
        ("solid_noise_t1_1thread", 1, 0.01, 0.04, 3.6),
        ("solid_noise_t1_2threads", 2, 0.01, 0.04, 3.6),
        ("deterministic_no_t1_1thread", 1, 0.0, 0.0, 3.7),
    ] {
        let mut sim = tissue(threads, motility, t1, p0);
        g.throughput(Throughput::Elements(sim.mesh().n_vertices() as u64 * STEPS));
        g.bench_function(name, |b| b.iter(|| sim.run_steps(STEPS).expect("step")));
    }
    for (name, threads) in [("fluid_high_t1_1thread", 1), ("fluid_high_t1_2threads", 2)] {
        let mut sim = fluid_high_t1(threads);
        g.throughput(Throughput::Elements(sim.mesh().n_vertices() as u64 * STEPS));
        g.bench_function(name, |b| b.iter(|| sim.run_steps(STEPS).expect("step")));
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(5));
    targets = bench
}
criterion_main!(benches);
