//! A fixed workload for profilers and quick timing: a 4096-cell periodic tissue evolved with
//! motility 0.01 and T1, then timed with and without noise from the same disordered state.
//! Env: `WARMUP` (steps, 4000), `STEPS` (2000), `CHUNK` (steps per `run_steps` call: all by
//! default; the criterion benchmark's calls are 20 steps), `NOISE_ONLY`, `THREADS` (1),
//! `SCENE` (`steady`, the default, or `fluid`), `MELT` (fluid scene only, 4000), `RINGS`,
//! `SIDE` (cells per side of the hexagonal start, 64), `MESH_OUT` / `MESH_IN` (a file).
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
//! `TIMERS=1` turns on the step timers (`Simulation::set_timers`) for the timed phases and
//! prints the serial seconds, the step seconds and their ratio (the serial fraction), with the
//! settling's share of the serial time.
//! `RINGS=1` prints the ring-size distribution at the start and end of each timed phase.
//! `MESH_OUT=file` writes the warmed-up mesh to a text file; `MESH_IN=file` starts the timed
//! phases from such a file instead of warming up (a profiler then runs the timed steps alone;
//! the state is the same, though a rebuilt mesh's lists may order its steps' work otherwise).
//! Besides the wall rate it reports the rate per CPU-second of the process's threads (from
//! `/proc/self/task/*/schedstat`, Linux), and the time they waited for a CPU: on a shared
//! machine the CPU-time rate is the steadier number, and the wait says how much the wall
//! rate lost to other processes. The timed steps run inside `timed` (not inlined): with
//! `valgrind --tool=callgrind --dump-before=profile_step::timed --dump-after=profile_step::timed`
//! the second dump (`callgrind.out.<pid>.2`) counts them alone, on all threads.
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
    let side = std::env::var("SIDE").ok().and_then(|s| s.parse().ok()).unwrap_or(64);
    let mesh_in = std::env::var("MESH_IN").ok();
    let mesh = Mesh::hexagonal(side, side, true).expect("mesh");
    let model = if fluid { Model::new(1.0, 1.0, 0.04, -0.30) } else { Model::new(1.0, 1.0, 0.1, -0.74) }.expect("model");
    let threads = std::env::var("THREADS").ok().and_then(|s| s.parse().ok()).unwrap_or(1);
    let t1_length = if fluid { 0.02 } else { 0.04 };
    let cfg = SimConfig { motility: Field::Uniform(0.01), t1_length, threads: Some(threads), seed: 1, ..SimConfig::default() };
    // The warm-up simulations live to the end, as their pools' threads do: the CPU time of a
    // thread that exits during a timed phase would leave the process's sum.
    let mut warmed = Vec::new();
    let mesh = if fluid && mesh_in.is_none() {
        let melt = std::env::var("MELT").ok().and_then(|s| s.parse().ok()).unwrap_or(4000);
        let hot = SimConfig { motility: Field::Uniform(0.05), seed: 2, ..cfg.clone() };
        let mut sim = Simulation::new(mesh, model, hot).expect("sim");
        sim.run_steps(melt).expect("melt");
        per_step("melt (M = 0.05)", &sim, None);
        let mesh = sim.mesh().clone();
        warmed.push(sim);
        mesh
    } else {
        mesh
    };
    let disordered = if let Some(path) = mesh_in {
        read_mesh(&path)
    } else {
        let mut sim = Simulation::new(mesh, model, cfg.clone()).expect("sim");
        sim.run_steps(std::env::var("WARMUP").ok().and_then(|s| s.parse().ok()).unwrap_or(4000)).expect("run");
        if fluid {
            per_step("warm-up (M = 0.01)", &sim, None);
        }
        let mesh = sim.mesh().clone();
        warmed.push(sim);
        mesh
    };
    if let Ok(path) = std::env::var("MESH_OUT") {
        write_mesh(&disordered, &path);
    }
    let rings = std::env::var("RINGS").is_ok();
    let phases: Vec<(&str, f64)> =
        if std::env::var("NOISE_ONLY").is_ok() { vec![("noise", 0.01)] } else { vec![("no noise", 0.0), ("noise", 0.01)] };
    for (name, m) in phases {
        let cfg = SimConfig { motility: Field::Uniform(m), ..cfg.clone() };
        let mut s = Simulation::new(disordered.clone(), model, cfg).expect("sim");
        let before = rings.then(|| ring_sizes(s.mesh()));
        let timers = std::env::var("TIMERS").is_ok();
        s.set_timers(timers);
        let (cpu0, wait0) = sched();
        let t0 = Instant::now();
        let total: u64 = std::env::var("STEPS").ok().and_then(|s| s.parse().ok()).unwrap_or(2000);
        let chunk: u64 = std::env::var("CHUNK").ok().and_then(|s| s.parse().ok()).unwrap_or(total).max(1);
        timed(&mut s, total, chunk);
        let dt = t0.elapsed().as_secs_f64();
        let (cpu1, wait1) = sched();
        let work = s.mesh().n_vertices() as f64 * s.step() as f64;
        eprintln!(
            "{name} ({threads} threads): {:.3e} vertex-steps/s wall, {:.3e} per CPU-second; CPU {:.2} s, waited for a CPU {:.2} s, wall {dt:.2} s; {:?}",
            work / dt,
            work / (cpu1 - cpu0),
            cpu1 - cpu0,
            wait1 - wait0,
            s.counters()
        );
        if let Some(t) = s.timers() {
            eprintln!(
                "{name}: serial {:.4} s of step {:.4} s = serial fraction {:.4} (settling {:.4} s, parallel regions {:.4} s, {} steps; T1 candidates side by side {}, serial {})",
                t.serial(),
                t.step,
                t.serial_fraction(),
                t.settle,
                t.parallel,
                t.steps,
                t.t1_apart,
                t.t1_serial
            );
        }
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

/// Write `m` (a periodic mesh) as text: the box; the next vertex id; a line `x y id` per
/// vertex; a line `id v0 v1 …` per cell (floats in Rust's shortest round-trip form).
fn write_mesh(m: &Mesh, path: &str) {
    let b = m.periodic_box().expect("a periodic mesh");
    let mut out = format!("{:?} {:?} {:?}\n{}\n{}\n", b.lx, b.ly, b.tilt, m.next_vertex_id(), m.n_vertices());
    for (p, id) in m.positions().iter().zip(m.vertex_ids()) {
        out += &format!("{:?} {:?} {id}\n", p.x, p.y);
    }
    out += &format!("{}\n", m.n_cells());
    for (ring, id) in m.cells().iter().zip(m.cell_ids()) {
        let vs: Vec<String> = ring.iter().map(u32::to_string).collect();
        out += &format!("{id} {}\n", vs.join(" "));
    }
    std::fs::write(path, out).expect("write MESH_OUT");
}

/// Read a mesh written by [`write_mesh`].
fn read_mesh(path: &str) -> Mesh {
    let text = std::fs::read_to_string(path).expect("read MESH_IN");
    let mut lines = text.lines();
    let mut fields = || lines.next().expect("a line").split_whitespace().map(str::to_owned).collect::<Vec<_>>();
    let f = |s: &str| s.parse::<f64>().expect("a number");
    let u = |s: &str| s.parse::<u64>().expect("an integer");
    let b = fields();
    let pbox = vertex_core::geometry::PeriodicBox::new(f(&b[0]), f(&b[1]), f(&b[2])).expect("box");
    let next = u(&fields()[0]);
    let nv = u(&fields()[0]);
    let (mut pos, mut vids) = (Vec::new(), Vec::new());
    for _ in 0..nv {
        let l = fields();
        pos.push(vertex_core::geometry::Vec2::new(f(&l[0]), f(&l[1])));
        vids.push(u(&l[2]));
    }
    let nc = u(&fields()[0]);
    let (mut cells, mut cids) = (Vec::new(), Vec::new());
    for _ in 0..nc {
        let l = fields();
        cids.push(u(&l[0]));
        cells.push(l[1..].iter().map(|v| u(v) as u32).collect());
    }
    let mut m = Mesh::from_parts(pos, cells, Some(pbox)).expect("MESH_IN mesh");
    m.set_ids(vids, cids).expect("ids");
    m.set_next_vertex_id(next).expect("next vertex id");
    m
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
