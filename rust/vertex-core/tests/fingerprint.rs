//! The fixed noisy run of `examples/trajectory_hash.rs` (fluid, p0 = 3.7, 4096 periodic cells,
//! 2000 steps with T1) ends in a pinned state, bitwise, on one and on two threads: an
//! optimisation of the step that changes any result fails here. A deliberate change of the
//! numbers updates the pin and says why in its commit. The pin is that of x86-64 Linux (glibc's
//! `exp` enters through the ziggurat's tail).
#![cfg(all(target_arch = "x86_64", target_os = "linux"))]

use vertex_core::{
    mesh::Mesh,
    model::Model,
    motility::Field,
    sim::{SimConfig, Simulation},
};

const PINNED: u64 = 0xb92a_7f73_b315_7c95;

#[test]
fn the_reference_run_is_bitwise_unchanged() {
    for threads in [1, 2] {
        let mesh = Mesh::hexagonal(64, 64, true).unwrap();
        let model = Model::new(1.0, 1.0, 0.1, -0.74).unwrap();
        let cfg = SimConfig { motility: Field::Uniform(0.01), t1_length: 0.04, threads: Some(threads), seed: 1, ..SimConfig::default() };
        let mut sim = Simulation::new(mesh, model, cfg).unwrap();
        sim.run_steps(2000).unwrap();
        assert!(sim.counters().t1 > 500, "the reference run is meant to be fluid: {:?}", sim.counters());
        assert_eq!(sim.mesh().fingerprint(), PINNED, "{threads} threads: {:016x}", sim.mesh().fingerprint());
    }
}
