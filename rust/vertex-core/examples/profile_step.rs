//! A fixed workload for profilers: 4096-cell periodic tissue, motility 0.01, T1 on.
use vertex_core::{mesh::Mesh, model::Model, motility::Field, sim::{SimConfig, Simulation}};

fn main() {
    let mesh = Mesh::hexagonal(64, 64, true).expect("mesh");
    let model = Model::new(1.0, 1.0, 0.1, -0.74).expect("model");
    let cfg = SimConfig { motility: Field::Uniform(0.01), t1_length: 0.04, threads: Some(1), seed: 1, ..SimConfig::default() };
    let mut sim = Simulation::new(mesh, model, cfg).expect("sim");
    sim.run_steps(6000).expect("run");
    eprintln!("{:?}", sim.counters());
}
