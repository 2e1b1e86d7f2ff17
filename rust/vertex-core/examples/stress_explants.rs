//! Long free-explant runs over seeds and motilities, validating the mesh periodically.
//! `cargo run --release -p vertex-core --example stress_explants -- [steps] [seeds]`
use vertex_core::{
    geometry::Vec2,
    mesh::Mesh,
    model::Model,
    motility::Field,
    sim::{SimConfig, Simulation},
};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let steps: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(100_000);
    let seeds: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(5);
    let model = Model::new(1.0, 1.0, 0.1, -0.74).expect("model");
    for &(m, t1) in &[(0.01, 0.04), (0.02, 0.08), (0.04, 0.08)] {
        let (mut ok, mut t1s, mut bt1s, mut reverts, mut subs, mut det, mut rej) = (0, 0, 0, 0, 0, 0, 0);
        for seed in 0..seeds {
            let mut mesh = Mesh::hexagonal(10, 10, false).expect("mesh");
            let pos: Vec<Vec2> = mesh
                .positions()
                .iter()
                .enumerate()
                .map(|(i, p)| p + Vec2::new(0.01 * ((i * 7 + seed as usize) % 5) as f64 - 0.02, 0.0))
                .collect();
            mesh.set_positions(&pos).expect("pos");
            let cfg = SimConfig { motility: Field::Uniform(m), seed, t1_length: t1, threads: Some(1), ..SimConfig::default() };
            let mut sim = Simulation::new(mesh, model, cfg).expect("sim");
            let mut failure = None;
            for _ in 0..steps / 5000 {
                if let Err(e) = sim.run_steps(5000) {
                    failure = Some(e.to_string());
                    break;
                }
                if let Err(e) = sim.mesh().validate() {
                    failure = Some(format!("INVALID at step {}: {e}", sim.step()));
                    break;
                }
            }
            let c = sim.counters();
            t1s += c.t1;
            bt1s += c.t1_boundary;
            reverts += c.folds_reverted;
            subs += c.substeps;
            det += c.detached;
            rej += c.moves_rejected;
            match failure {
                None => ok += 1,
                Some(f) => eprintln!("M={m} seed={seed}: {f}"),
            }
        }
        eprintln!(
            "M={m} t1_length={t1}: {ok}/{seeds} runs of {steps} steps valid; T1 {t1s} (boundary {bt1s}); folds reverted {reverts}; sub-steps {subs}; detached {det}; moves rejected {rej}"
        );
    }
}
