//! A fingerprint of a fixed noisy run with T1 (fluid, p0 = 3.7, 4096 periodic cells):
//! [`Mesh::fingerprint`] and the counters after `STEPS` steps (default 2000), for one, two and
//! three threads (`tests/fingerprint.rs` pins the value). Optimisations of the step must keep it unchanged (or say why not).
use vertex_core::{
    mesh::Mesh,
    model::Model,
    motility::Field,
    sim::{SimConfig, Simulation},
};

fn main() {
    let steps = std::env::var("STEPS").ok().and_then(|s| s.parse().ok()).unwrap_or(2000);
    for threads in [1, 2, 3] {
        let mesh = Mesh::hexagonal(64, 64, true).expect("mesh");
        let model = Model::new(1.0, 1.0, 0.1, -0.74).expect("model");
        let cfg = SimConfig { motility: Field::Uniform(0.01), t1_length: 0.04, threads: Some(threads), seed: 1, ..SimConfig::default() };
        let mut sim = Simulation::new(mesh, model, cfg).expect("sim");
        sim.run_steps(steps).expect("run");
        let h = sim.mesh().fingerprint();
        eprintln!("threads {threads}: steps {steps}, hash {h:016x}, {:?}", sim.counters());
    }
}
