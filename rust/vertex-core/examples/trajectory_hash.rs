//! A fingerprint of a fixed noisy run with T1 (fluid, p0 = 3.7, 4096 periodic cells): a hash
//! of the bit patterns of every position and the counters after `STEPS` steps (default 2000),
//! for one, two and three threads. Optimisations of the step must keep it unchanged (or say why not).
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
        // FNV-1a over the position bits, the vertex ids and the cell rings.
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |x: u64| {
            for b in x.to_le_bytes() {
                h = (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3);
            }
        };
        for (p, id) in sim.mesh().positions().iter().zip(sim.mesh().vertex_ids()) {
            eat(p.x.to_bits());
            eat(p.y.to_bits());
            eat(*id);
        }
        for ring in sim.mesh().cells() {
            ring.iter().for_each(|&v| eat(u64::from(v)));
        }
        eprintln!("threads {threads}: steps {steps}, hash {h:016x}, {:?}", sim.counters());
    }
}
