//! A fixed workload for profilers and quick timing: a 4096-cell periodic tissue evolved with
//! motility 0.01 and T1, then timed with and without noise from the same disordered state.
//! Env: `WARMUP` (steps, 4000), `STEPS` (2000), `CHUNK` (steps per `run_steps` call: all by
//! default; the criterion benchmark's calls are 20 steps), `NOISE_ONLY`, `THREADS` (1).
//! Besides the wall rate it reports the rate per CPU-second of the process's threads (from
//! `/proc/self/task/*/schedstat`, Linux), and the time they waited for a CPU: on a shared
//! machine the CPU-time rate is the steadier number, and the wait says how much the wall
//! rate lost to other processes.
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
    let threads = std::env::var("THREADS").ok().and_then(|s| s.parse().ok()).unwrap_or(1);
    let cfg = SimConfig { motility: Field::Uniform(0.01), t1_length: 0.04, threads: Some(threads), seed: 1, ..SimConfig::default() };
    let mut sim = Simulation::new(mesh, model, cfg.clone()).expect("sim");
    sim.run_steps(std::env::var("WARMUP").ok().and_then(|s| s.parse().ok()).unwrap_or(4000)).expect("run");
    let disordered = sim.mesh().clone();
    let phases: Vec<(&str, f64)> =
        if std::env::var("NOISE_ONLY").is_ok() { vec![("noise", 0.01)] } else { vec![("no noise", 0.0), ("noise", 0.01)] };
    for (name, m) in phases {
        let cfg = SimConfig { motility: Field::Uniform(m), ..cfg.clone() };
        let mut s = Simulation::new(disordered.clone(), model, cfg).expect("sim");
        let (cpu0, wait0) = sched();
        let t0 = Instant::now();
        let total: u64 = std::env::var("STEPS").ok().and_then(|s| s.parse().ok()).unwrap_or(2000);
        let chunk: u64 = std::env::var("CHUNK").ok().and_then(|s| s.parse().ok()).unwrap_or(total).max(1);
        while s.step() < total {
            s.run_steps(chunk.min(total - s.step())).expect("run");
        }
        let dt = t0.elapsed().as_secs_f64();
        let (cpu1, wait1) = sched();
        let work = 8192.0 * s.step() as f64;
        eprintln!(
            "{name} ({threads} threads): {:.3e} vertex-steps/s wall, {:.3e} per CPU-second; CPU {:.2} s, waited for a CPU {:.2} s, wall {dt:.2} s; {:?}",
            work / dt,
            work / (cpu1 - cpu0),
            cpu1 - cpu0,
            wait1 - wait0,
            s.counters()
        );
    }
}

/// Total on-CPU and run-queue wait time of this process's threads, in seconds (0 if unknown).
fn sched() -> (f64, f64) {
    let (mut cpu, mut wait) = (0.0, 0.0);
    for task in std::fs::read_dir("/proc/self/task").into_iter().flatten().flatten() {
        if let Ok(s) = std::fs::read_to_string(task.path().join("schedstat")) {
            let mut f = s.split_whitespace().map(|x| x.parse::<f64>().unwrap_or(0.0));
            cpu += f.next().unwrap_or(0.0) * 1e-9;
            wait += f.next().unwrap_or(0.0) * 1e-9;
        }
    }
    (cpu, wait)
}
