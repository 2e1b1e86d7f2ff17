//! A fixed workload for profilers and quick timing: a 4096-cell periodic tissue evolved with
//! motility 0.01 and T1, then timed with and without noise from the same disordered state.
use std::time::Instant;
use vertex_core::{
    mesh::Mesh,
    model::Model,
    motility::Field,
    sim::{SimConfig, Simulation},
};

fn main() {
    let mesh = Mesh::hexagonal(64, 64, true).expect("mesh");
    let model = Model::new(1.0, 1.0, 0.1, -0.74).expect("model");
    let cfg = SimConfig { motility: Field::Uniform(0.01), t1_length: 0.04, threads: Some(1), seed: 1, ..SimConfig::default() };
    let mut sim = Simulation::new(mesh, model, cfg.clone()).expect("sim");
    sim.run_steps(std::env::var("WARMUP").ok().and_then(|s| s.parse().ok()).unwrap_or(4000)).expect("run");
    let disordered = sim.mesh().clone();
    let phases: Vec<(&str, f64)> =
        if std::env::var("NOISE_ONLY").is_ok() { vec![("noise", 0.01)] } else { vec![("no noise", 0.0), ("noise", 0.01)] };
    for (name, m) in phases {
        let cfg = SimConfig { motility: Field::Uniform(m), ..cfg.clone() };
        let mut s = Simulation::new(disordered.clone(), model, cfg).expect("sim");
        let t0 = Instant::now();
        s.run_steps(std::env::var("STEPS").ok().and_then(|s| s.parse().ok()).unwrap_or(2000)).expect("run");
        let dt = t0.elapsed().as_secs_f64();
        eprintln!("{name}: {:.3e} vertex-steps/s, {:?}", 8192.0 * s.step() as f64 / dt, s.counters());
    }
}
