//! The fluid high-T1 scene and a fluid free explant give the bitwise-same run on 1, 2, 3 and 4
//! threads (mesh, counters, events), with the T1s of a settling round computed side by side
//! on two or more threads: the order of application is that of the ids, whatever the threads.
#![allow(clippy::unwrap_used)] // a failed unwrap is a failed test

use vertex_core::mesh::Mesh;
use vertex_core::model::Model;
use vertex_core::motility::Field;
use vertex_core::sim::{Counters, Event, SimConfig, Simulation};

/// What a run leaves: the mesh's fingerprint, its counters and events, and how many T1
/// candidates were computed side by side.
fn run(mesh: Mesh, phases: &[(f64, u64, u64)], threads: usize) -> (u64, Counters, Vec<Event>, u64) {
    let model = Model::new(1.0, 1.0, 0.04, -0.30).unwrap(); // p0 = 3.75
    let (mut mesh, mut events, mut apart, mut counters) = (mesh, Vec::new(), 0, Counters::default());
    for &(m, seed, steps) in phases {
        let cfg = SimConfig { motility: Field::Uniform(m), t1_length: 0.02, threads: Some(threads), seed, ..SimConfig::default() };
        let mut sim = Simulation::new(mesh, model, cfg).unwrap();
        sim.set_timers(true);
        sim.run_steps(steps).unwrap();
        events.extend(sim.take_events());
        apart += sim.timers().unwrap().t1_apart;
        counters = sim.counters();
        mesh = sim.mesh().clone();
    }
    mesh.validate().unwrap();
    (mesh.fingerprint(), counters, events, apart)
}

fn thread_independent(mesh: &Mesh, phases: &[(f64, u64, u64)], check: impl Fn(&Counters)) {
    let one = run(mesh.clone(), phases, 1);
    check(&one.1);
    assert_eq!(one.3, 0, "one thread computes nothing side by side");
    for threads in [2, 3, 4] {
        let other = run(mesh.clone(), phases, threads);
        assert!(other.3 > 20, "{threads} threads: only {} T1 candidates side by side", other.3);
        assert_eq!((other.0, other.1), (one.0, one.1), "{threads} threads differ from one");
        assert!(other.2 == one.2, "{threads} threads: the events differ from one thread's");
    }
}

/// The fluid high-T1 scene (p0 = 3.75, T1 threshold 0.02, M = 0.01), 2304 periodic cells (four
/// parts on four threads): the lattice melted at M = 0.05, then at M = 0.01.
#[test]
fn fluid_periodic_scene_is_thread_independent() {
    let mesh = Mesh::hexagonal(48, 48, true).unwrap();
    thread_independent(&mesh, &[(0.05, 2, 1200), (0.01, 1, 800)], |c| {
        assert!(c.t1 > 2000, "the scene is meant to be fluid: {c:?}");
    });
}

/// A free explant of 2304 cells at M = 0.02, with T1s at its boundary.
#[test]
fn fluid_free_explant_is_thread_independent() {
    let mesh = Mesh::hexagonal(48, 48, false).unwrap();
    thread_independent(&mesh, &[(0.02, 3, 2500)], |c| {
        assert!(c.t1 > 300 && c.t1_boundary > 20, "T1s, some at the boundary: {c:?}");
    });
}
