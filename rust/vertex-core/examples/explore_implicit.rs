use rand::{Rng, SeedableRng, rngs::StdRng};
use vertex_core::geometry::Vec2;
use vertex_core::mesh::Mesh;
use vertex_core::model::Model;
use vertex_core::sim::{Integrator, SimConfig, Simulation};

fn jittered(nx: usize, ny: usize, periodic: bool, seed: u64, amount: f64) -> Mesh {
    let mut m = Mesh::hexagonal(nx, ny, periodic).unwrap();
    let mut rng = StdRng::seed_from_u64(seed);
    let pos: Vec<Vec2> =
        m.positions().iter().map(|p| p + Vec2::new(rng.random_range(-amount..amount), rng.random_range(-amount..amount))).collect();
    m.set_positions(&pos).unwrap();
    m
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let lam: f64 = args[1].parse().unwrap();
    let t_end: f64 = args[2].parse().unwrap();
    let model = Model::new(lam, 1.0, 0.1, -0.74).unwrap();
    let mesh = jittered(6, 6, true, 3, 0.1);
    for integ in [Integrator::Euler, Integrator::Implicit] {
        for mult in [1.0, 2.0, 3.0, 4.0, 8.0, 16.0, 32.0, 100.0] {
            let dt = 2.5e-3 * mult;
            let cfg = SimConfig { dt, t1_length: 0.0, t2_area: 0.0, threads: Some(1), integrator: integ, ..SimConfig::default() };
            let mut sim = Simulation::new(mesh.clone(), model, cfg).unwrap();
            let e0 = model.energy(sim.mesh());
            let n = (t_end / dt).round() as u64;
            let t = std::time::Instant::now();
            let r = sim.run_steps(n);
            let c = sim.counters();
            println!(
                "{integ:?} dt={dt:.4} ok={} E0={e0:.6} E={:.8} substeps={} rejected={} newton={} linear={} {:.3}s {}",
                r.is_ok(),
                model.energy(sim.mesh()),
                c.substeps,
                c.moves_rejected,
                c.newton_iterations,
                c.linear_iterations,
                t.elapsed().as_secs_f64(),
                r.err().map(|e| e.to_string()).unwrap_or_default()
            );
        }
    }
}
