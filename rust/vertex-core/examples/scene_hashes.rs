//! Fingerprints of short runs that cover every path of the step: each integrator, free and
//! periodic tissues, box and clamped shear, body and external forces, lab-frame motility,
//! T2s, boundary T1s, sub-steps and rejected moves, and debug validation; on 1, 2 and 3
//! threads. A refactor of the step must leave every line unchanged:
//! `cargo run --release -p vertex-core --example scene_hashes > before.txt`, then the same after
//! the change, then `diff before.txt after.txt`.
#![allow(clippy::print_stdout)] // the fingerprints are the output, for diffing

use vertex_core::{
    geometry::Vec2,
    mesh::Mesh,
    model::Model,
    motility::{Field, Frame, Hotspot},
    sim::{Integrator, PulsedShearForce, ShearMode, ShearProtocol, SimConfig, Simulation},
};

/// A honeycomb with every vertex moved by a fixed pseudo-random offset of size up to `jitter`.
fn jittered(nx: usize, ny: usize, periodic: bool, jitter: f64) -> Mesh {
    let mut mesh = Mesh::hexagonal(nx, ny, periodic).expect("mesh");
    let pos: Vec<Vec2> = mesh
        .positions()
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let a = ((i * 7919) % 101) as f64 / 101.0 - 0.5;
            let b = ((i * 104_729) % 97) as f64 / 97.0 - 0.5;
            p + Vec2::new(jitter * a, jitter * b)
        })
        .collect();
    mesh.set_positions(&pos).expect("positions");
    mesh
}

fn report(name: &str, threads: usize, sim: &Simulation, outcome: Result<(), vertex_core::Error>) {
    let pos_hash = sim.mesh().fingerprint();
    let outcome = match outcome {
        Ok(()) => "ok".to_string(),
        Err(e) => format!("error: {e}"),
    };
    println!("{name} [{threads} threads]: step {} hash {pos_hash:016x} {:?} {outcome}", sim.step(), sim.counters());
}

fn main() {
    let model = Model::new(1.0, 1.0, 0.1, -0.74).expect("model");
    let fluid = Model::new(1.0, 1.0, 0.04, -0.3).expect("model");
    let tense = model.with_boundary_tension(0.2).expect("model");
    for threads in [1, 2, 3] {
        let base = SimConfig { threads: Some(threads), seed: 3, ..SimConfig::default() };
        let scenes: Vec<(&str, Mesh, Model, SimConfig, u64)> = vec![
            (
                "periodic euler fluid",
                jittered(40, 40, true, 0.05),
                fluid,
                SimConfig { motility: Field::Uniform(0.02), t1_length: 0.04, ..base.clone() },
                1500,
            ),
            (
                "free explant euler",
                jittered(10, 10, false, 0.05),
                model,
                SimConfig { motility: Field::Uniform(0.04), t1_length: 0.08, ..base.clone() },
                4000,
            ),
            (
                "free explant boundary tension, lab gradient",
                jittered(12, 8, false, 0.05),
                tense,
                SimConfig {
                    motility: Field::Exponential { m0: 0.05, origin: Vec2::new(0.0, 0.0), direction: Vec2::new(1.0, 0.0), length: 6.0 },
                    frame: Frame::Lab,
                    t1_length: 0.06,
                    ..base.clone()
                },
                3000,
            ),
            (
                "free hotspots heun",
                jittered(10, 10, false, 0.05),
                model,
                SimConfig {
                    motility: Field::Hotspots {
                        background: 0.005,
                        spots: vec![Hotspot { center: Vec2::new(5.0, 5.0), amplitude: 0.05, sigma: 2.0 }],
                    },
                    integrator: Integrator::Heun,
                    t1_length: 0.05,
                    ..base.clone()
                },
                2000,
            ),
            (
                "periodic leimkuhler-matthews",
                jittered(16, 16, true, 0.05),
                fluid,
                SimConfig { motility: Field::Uniform(0.02), integrator: Integrator::LeimkuhlerMatthews, t1_length: 0.04, ..base.clone() },
                2000,
            ),
            (
                "periodic implicit large step",
                jittered(12, 12, true, 0.05),
                model,
                SimConfig { motility: Field::Uniform(0.01), integrator: Integrator::Implicit, dt: 0.05, t1_length: 0.04, ..base.clone() },
                300,
            ),
            (
                "free implicit",
                jittered(8, 8, false, 0.05),
                model,
                SimConfig { motility: Field::Uniform(0.01), integrator: Integrator::Implicit, dt: 0.02, t1_length: 0.05, ..base.clone() },
                300,
            ),
            (
                "periodic t2 fluid",
                jittered(12, 12, true, 0.05),
                fluid,
                SimConfig { motility: Field::Uniform(0.06), t1_length: 0.06, t2_area: 0.3, ..base.clone() },
                3000,
            ),
            (
                "free validate every step",
                jittered(6, 6, false, 0.05),
                model,
                SimConfig { motility: Field::Uniform(0.04), t1_length: 0.08, validate_every_step: true, ..base.clone() },
                800,
            ),
            (
                "free large step substeps",
                jittered(8, 8, false, 0.08),
                model,
                SimConfig { motility: Field::Uniform(0.05), dt: 0.05, t1_length: 0.08, ..base.clone() },
                400,
            ),
        ];
        for (name, mesh, m, cfg, steps) in scenes {
            let mut sim = Simulation::new(mesh, m, cfg).expect("sim");
            let outcome = sim.run_steps(steps);
            report(name, threads, &sim, outcome);
        }
        // Drivers: box shear with a body force (periodic), clamped oscillatory shear with
        // external forces (free).
        let mut sim = Simulation::new(
            jittered(16, 16, true, 0.05),
            model,
            SimConfig { motility: Field::Uniform(0.01), t1_length: 0.04, ..base.clone() },
        )
        .expect("sim");
        sim.set_shear(Some(ShearProtocol::new(0.05, 0.02, 0.3, 0.5, ShearMode::Box).expect("shear"))).expect("set shear");
        sim.set_body_force(Some(PulsedShearForce::new(0.02, 0.4, 0.1, 1.0, 0.5, 0.2).expect("force")));
        let outcome = sim.run_steps(1500);
        report("periodic box shear, body force", threads, &sim, outcome);
        let mesh = jittered(10, 10, false, 0.05);
        let ids = mesh.vertex_ids().to_vec();
        let ys: Vec<f64> = mesh.positions().iter().map(|p| p.y).collect();
        let (lo, hi) = ys.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &y| (a.min(y), b.max(y)));
        let clamped: Vec<u64> = ids.iter().zip(&ys).filter(|(_, y)| **y < lo + 1.0 || **y > hi - 1.0).map(|(i, _)| *i).collect();
        let mut sim =
            Simulation::new(mesh, model, SimConfig { motility: Field::Uniform(0.01), t1_length: 0.05, ..base.clone() }).expect("sim");
        sim.set_clamped(&clamped).expect("clamp");
        sim.set_shear(Some(ShearProtocol::new(0.0, 0.05, 0.5, 0.0, ShearMode::Clamped { y0: lo }).expect("shear"))).expect("set shear");
        let pushed: Vec<(u64, Vec2)> = ids.iter().take(5).map(|&i| (i, Vec2::new(0.01, -0.02))).collect();
        sim.set_external_forces(&pushed).expect("forces");
        let outcome = sim.run_steps(1500);
        report("free clamped shear, external forces", threads, &sim, outcome);
    }
}
