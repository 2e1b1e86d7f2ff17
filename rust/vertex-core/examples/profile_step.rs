//! A fixed workload for profilers and quick timing: a 4096-cell periodic tissue evolved with
//! motility 0.01 and T1, then timed with and without noise from the same disordered state.
//! Env: `WARMUP` (steps, 4000), `STEPS` (2000), `CHUNK` (steps per `run_steps` call: all by
//! default; the criterion benchmark's calls are 20 steps), `NOISE_ONLY`, `THREADS` (1),
//! `SCENE` (`steady`, the default, or `fluid`), `MELT` (fluid scene only, 4000), `RINGS`.
//!
//! - `steady` (the default): p0 = 3.7 (β = 0.1, γ = −0.74), T1 threshold 0.04, `WARMUP` steps
//!   at M = 0.01 from the hexagonal lattice (about 1.5 T1 per step).
//! - `fluid`, the fluid high-T1 scene: p0 = 3.75 (β = 0.04, γ = −0.30), T1 threshold 0.02, M =
//!   0.01. The hexagonal lattice is first melted for `MELT` steps (10 time units) at M = 0.05
//!   (noise seed 2), a disordered start in place of a Voronoi tissue (from the lattice at
//!   M = 0.01 alone the disorder still grows after 40 time units); then `WARMUP` steps (10 time
//!   units) at M = 0.01 reach the fluid state: about 4 T1 per step, and the ring sizes of a
//!   periodic Voronoi tissue after the same 10 time units (about half hexagons, 3–4 % of rings
//!   with more than 7 corners).
//!   After each phase it also prints the counters per step.
//!
//! `RINGS=1` prints the ring-size distribution at the start and end of each timed phase.
//! Besides the wall rate it reports the rate per CPU-second of the process's threads (from
//! `/proc/self/task/*/schedstat`, Linux), and the time they waited for a CPU: on a shared
//! machine the CPU-time rate is the steadier number, and the wait says how much the wall
//! rate lost to other processes. The timed steps run inside `timed` (not inlined), so that
//! `valgrind --tool=callgrind --toggle-collect='profile_step::timed'` counts them alone.
use std::time::Instant;
use vertex_core::{
    mesh::Mesh,
    model::Model,
    motility::Field,
    sim::{Counters, SimConfig, Simulation},
};

fn main() {
    let fluid = match std::env::var("SCENE").as_deref() {
        Err(_) | Ok("steady") => false,
        Ok("fluid") => true,
        Ok(other) => panic!("SCENE must be steady or fluid, got {other:?}"),
    };
    let mesh = Mesh::hexagonal(64, 64, true).expect("mesh");
    let model = if fluid { Model::new(1.0, 1.0, 0.04, -0.30) } else { Model::new(1.0, 1.0, 0.1, -0.74) }.expect("model");
    let threads = std::env::var("THREADS").ok().and_then(|s| s.parse().ok()).unwrap_or(1);
    let t1_length = if fluid { 0.02 } else { 0.04 };
    let cfg = SimConfig { motility: Field::Uniform(0.01), t1_length, threads: Some(threads), seed: 1, ..SimConfig::default() };
    let mesh = if fluid {
        let melt = std::env::var("MELT").ok().and_then(|s| s.parse().ok()).unwrap_or(4000);
        let hot = SimConfig { motility: Field::Uniform(0.05), seed: 2, ..cfg.clone() };
        let mut sim = Simulation::new(mesh, model, hot).expect("sim");
        sim.run_steps(melt).expect("melt");
        per_step("melt (M = 0.05)", &sim, None);
        sim.mesh().clone()
    } else {
        mesh
    };
    let mut sim = Simulation::new(mesh, model, cfg.clone()).expect("sim");
    sim.run_steps(std::env::var("WARMUP").ok().and_then(|s| s.parse().ok()).unwrap_or(4000)).expect("run");
    if fluid {
        per_step("warm-up (M = 0.01)", &sim, None);
    }
    let disordered = sim.mesh().clone();
    let rings = std::env::var("RINGS").is_ok();
    let phases: Vec<(&str, f64)> =
        if std::env::var("NOISE_ONLY").is_ok() { vec![("noise", 0.01)] } else { vec![("no noise", 0.0), ("noise", 0.01)] };
    for (name, m) in phases {
        let cfg = SimConfig { motility: Field::Uniform(m), ..cfg.clone() };
        let mut s = Simulation::new(disordered.clone(), model, cfg).expect("sim");
        let before = rings.then(|| ring_sizes(s.mesh()));
        let (cpu0, wait0) = sched();
        let t0 = Instant::now();
        let total: u64 = std::env::var("STEPS").ok().and_then(|s| s.parse().ok()).unwrap_or(2000);
        let chunk: u64 = std::env::var("CHUNK").ok().and_then(|s| s.parse().ok()).unwrap_or(total).max(1);
        timed(&mut s, total, chunk);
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
        if fluid {
            per_step(name, &s, None);
        }
        if let Some(before) = before {
            per_step(name, &s, Some(before));
        }
    }
}

/// The timed steps: `total` steps in calls of `chunk`.
#[inline(never)]
fn timed(s: &mut Simulation, total: u64, chunk: u64) {
    while s.step() < total {
        s.run_steps(chunk.min(total - s.step())).expect("run");
    }
}

/// Counters per step of a phase's run (and, given the ring sizes at its start, those at its end).
fn per_step(name: &str, s: &Simulation, rings_before: Option<String>) {
    let Counters { t1, t1_rejected, folds_reverted, substeps, moves_rejected, t2, .. } = s.counters();
    let n = s.step().max(1) as f64;
    match rings_before {
        None => eprintln!(
            "{name}: {} steps; per step: T1 {:.3}, T1 refused {:.4}, folds reverted {:.4}, sub-steps {:.4}, moves rejected {:.4}, T2 {:.4}",
            s.step(),
            t1 as f64 / n,
            t1_rejected as f64 / n,
            folds_reverted as f64 / n,
            substeps as f64 / n,
            moves_rejected as f64 / n,
            t2 as f64 / n
        ),
        Some(before) => eprintln!("{name}: ring sizes (corners: cells) at the start {before}; at the end {}", ring_sizes(s.mesh())),
    }
}

/// The distribution of ring sizes, as `corners:cells` pairs, and the number of rings that are
/// not convex (a corner that does not turn left: the cell pass's guards test these further).
fn ring_sizes(m: &Mesh) -> String {
    let mut count = std::collections::BTreeMap::new();
    let mut not_convex = 0;
    for (c, r) in m.cells().iter().enumerate() {
        *count.entry(r.len()).or_insert(0usize) += 1;
        let p = m.ring_positions(c);
        let n = p.len();
        not_convex += usize::from((0..n).any(|i| {
            let (a, b, d) = (p[i], p[(i + 1) % n], p[(i + 2) % n]);
            (b - a).perp(&(d - b)) <= 0.0
        }));
    }
    let sizes: Vec<String> = count.iter().map(|(k, n)| format!("{k}:{n}")).collect();
    format!("{} (not convex: {not_convex})", sizes.join(" "))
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
