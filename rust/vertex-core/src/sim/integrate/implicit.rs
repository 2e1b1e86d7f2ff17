//! Backward Euler on the deterministic part, solved by Newton–Krylov.
//!
//! Over an interval of length `h = dt/η` (a whole step, or a part of it when the step is
//! sub-stepped), the new positions solve
//!
//! ```text
//! R(x) = x − b − h F(x) = 0,   b = x0 + Δx_stream + Δξ
//! ```
//!
//! where `F` is the force of the energy plus the external and body forces (evaluated at the
//! new positions), `Δξ = sqrt(2 M dt/η) N` is exactly the noise the Euler step draws (same
//! counter-based generator, streams and Brownian-bridge splits), and `Δx_stream = Δε y x̂` is
//! the affine streaming of a box shear, as in the Euler step. Clamped vertices are not
//! unknowns: they stay, or follow the imposed clamped shear, exactly as in the Euler step.
//!
//! Newton's method starts from the explicit Euler predictor `x = b + h F(x0)` (or from `b`
//! when the predictor inverts a cell or is no closer), and solves each linear system
//! `J δ = −R`, `J = I − h ∂F/∂x`, with restarted GMRES. `J` is applied matrix-free with the
//! analytic derivative of the forces ([`jvp_pass`], one pass over the cells
//! and one per-vertex gather in fixed order, like the force). A backtracking line search on
//! `‖R‖₂` rejects steps that invert a cell. The solve stops when
//! `‖R‖∞ ≤ implicit_tol · h · max(‖F(x0)‖∞, λ A0^{3/2} + β A0^{1/2} + |γ|)` — `implicit_tol` times the length an
//! Euler step with the current force (at least the model's force scale) would move a vertex.
//! If that is not reached in [`MAX_NEWTON`] iterations the move fails (a divergence), so the
//! step is retaken in halves like any failed move. Every reduction (dot products, norms) is
//! summed over fixed chunks in a fixed order: results do not depend on the thread count.

use rayon::prelude::*;

use crate::error::ImplicitFailure;
use crate::geometry::{Space, Vec2};
use crate::model::Model;
use crate::sim::config::Counters;
use crate::sim::integrate::VertexCtx;
use crate::sim::kernel::{Gather, Kernel, VERTEX_CHUNK};
use crate::sim::scan::{cell_pass, jvp_pass};

/// Newton iterations before a move counts as failed.
pub(in crate::sim) const MAX_NEWTON: u32 = 25;
/// GMRES restart length.
const RESTART: usize = 20;
/// Matrix–vector products per linear solve at most.
const MAX_LINEAR: usize = 300;
/// Backtracking halvings of a Newton step at most.
const MAX_BACKTRACK: u32 = 6;
/// Relative residual each linear solve aims for (inexact Newton forcing term).
const FORCING: f64 = 1e-4;

/// Work arrays of the solve, kept between steps.
#[derive(Debug, Default)]
pub(in crate::sim) struct Work {
    /// Base point `b` (old positions, streaming, noise; clamped targets).
    base: Vec<Vec2>,
    /// Whether each vertex is an unknown (not clamped).
    free: Vec<bool>,
    /// Displacement `d = x − b` of the current iterate.
    d: Vec<Vec2>,
    /// Positions `wrap(b + d)` of the last evaluated point.
    p: Vec<Vec2>,
    /// Residual at the last evaluated point.
    r: Vec<Vec2>,
    /// Newton direction.
    delta: Vec<Vec2>,
    /// Trial displacement of the line search.
    trial: Vec<Vec2>,
    /// Accepted iterate's positions and residual (kept while a trial is evaluated).
    p_ok: Vec<Vec2>,
    r_ok: Vec<Vec2>,
    /// Corner force derivatives (layout of the kernel's corner forces).
    corner_jv: Vec<Vec2>,
    /// Krylov basis and a work vector.
    basis: Vec<Vec<Vec2>>,
    w: Vec<Vec2>,
    rhs: Vec<Vec2>,
}

/// The model's force scale `λ A0^{3/2} + β A0^{1/2} + |γ|` (the size of each term of `−∇U`
/// on a cell of area `A0`), the floor of the Newton tolerance's force.
fn force_scale(model: &Model) -> f64 {
    model.lam * model.a0.powf(1.5) + model.beta * model.a0.sqrt() + model.gamma.abs()
}

/// `Σ a·b`, summed over fixed chunks in order (independent of the thread count).
fn dot(a: &[Vec2], b: &[Vec2]) -> f64 {
    let parts: Vec<f64> =
        a.par_chunks(VERTEX_CHUNK).zip(b.par_chunks(VERTEX_CHUNK)).map(|(x, y)| x.iter().zip(y).map(|(p, q)| p.dot(q)).sum()).collect();
    parts.iter().sum()
}

fn norm2(a: &[Vec2]) -> f64 {
    dot(a, a).sqrt()
}

/// Largest component magnitude (`NaN` if any is not finite).
fn norm_inf(a: &[Vec2]) -> f64 {
    let parts: Vec<f64> = a
        .par_chunks(VERTEX_CHUNK)
        .map(|x| x.iter().fold(0.0f64, |m, p| if p.x.is_finite() && p.y.is_finite() { m.max(p.x.abs()).max(p.y.abs()) } else { f64::NAN }))
        .collect();
    parts.iter().fold(0.0f64, |m, &x| if m.is_nan() || x.is_nan() { f64::NAN } else { m.max(x) })
}

/// `y += a x`.
fn axpy(y: &mut [Vec2], a: f64, x: &[Vec2]) {
    y.par_iter_mut().zip(x.par_iter()).for_each(|(p, q)| *p += q * a);
}

/// Residual norms at a point: `(‖R‖∞, ‖R‖₂)`.
#[derive(Debug, Clone, Copy)]
struct Norms {
    inf: f64,
    two: f64,
}

/// The problem of one move.
struct Problem<'a, S: Space> {
    space: S,
    model: &'a Model,
    h: f64,
    ctx: &'a VertexCtx<'a>,
}

impl<S: Space> Problem<'_, S> {
    /// Evaluate the residual at `b + d` into `w.p`, `w.r`; `None` if a cell inverts or a value
    /// is not finite.
    fn residual(&self, k: &mut Kernel, w: &mut Work, use_trial: bool) -> Option<Norms> {
        let d = if use_trial { &w.trial } else { &w.d };
        let (space, base) = (self.space, &w.base);
        w.p.par_iter_mut().enumerate().for_each(|(v, p)| *p = space.wrap(base[v] + d[v]));
        let scan = cell_pass(self.space, self.model, k, &w.p, 0.0, 0.0);
        if scan.inverted.is_some() {
            return None;
        }
        let g = Gather::new(k, self.ctx.body);
        let (p, free, h) = (&w.p, &w.free, self.h);
        w.r.par_iter_mut().enumerate().for_each(|(v, r)| *r = if free[v] { d[v] - g.force(p, v) * h } else { Vec2::zeros() });
        let inf = norm_inf(&w.r);
        if !inf.is_finite() {
            return None;
        }
        Some(Norms { inf, two: norm2(&w.r) })
    }

    /// `out = J z = z − h ∂F/∂x z` at positions `p` (identity on clamped vertices).
    fn apply(&self, k: &Kernel, p: &[Vec2], free: &[bool], corner_jv: &mut [Vec2], z: &[Vec2], out: &mut [Vec2]) {
        jvp_pass(self.space, self.model, k, p, z, corner_jv);
        let corner_jv = &*corner_jv;
        let (h, body) = (self.h, self.ctx.body);
        out.par_iter_mut().enumerate().for_each(|(v, o)| {
            if !free[v] {
                *o = z[v];
                return;
            }
            let mut df = Vec2::zeros();
            let s = k.vtx_off[v];
            for &c in &k.vtx_corner[s..s + k.vtx_len[v] as usize] {
                df += corner_jv[c as usize];
            }
            if let Some(b) = body {
                df.x += b.f0 * b.k0 * (b.k0 * p[v].y + b.phase).cos() * z[v].y;
            }
            *o = z[v] - df * h;
        });
    }

    /// Restarted GMRES for `J x = rhs` from `x = 0`, to `‖rhs − J x‖₂ ≤ atol`. Returns the
    /// number of products with `J`; `x` is the best iterate found.
    fn gmres(&self, k: &Kernel, w: &mut Work, atol: f64) -> usize {
        let n = w.rhs.len();
        w.delta.clear();
        w.delta.resize(n, Vec2::zeros());
        if w.basis.len() < RESTART + 1 {
            w.basis.resize_with(RESTART + 1, Vec::new);
        }
        for b in &mut w.basis {
            b.resize(n, Vec2::zeros());
        }
        w.w.resize(n, Vec2::zeros());
        let mut products = 0;
        let mut corner_jv = std::mem::take(&mut w.corner_jv);
        corner_jv.resize(k.corner.len(), Vec2::zeros());
        // Residual of the current x (x = 0 at first).
        w.basis[0].copy_from_slice(&w.rhs);
        loop {
            let beta = norm2(&w.basis[0]);
            if beta.is_nan() || beta <= atol || products >= MAX_LINEAR {
                break;
            }
            let inv = beta.recip();
            w.basis[0].par_iter_mut().for_each(|x| *x *= inv);
            let mut hess = [[0.0f64; RESTART]; RESTART + 1];
            let (mut cs, mut sn) = ([0.0f64; RESTART], [0.0f64; RESTART]);
            let mut g = [0.0f64; RESTART + 1];
            g[0] = beta;
            let mut m = 0;
            for j in 0..RESTART {
                let (head, tail) = w.basis.split_at_mut(j + 1);
                self.apply(k, &w.p, &w.free, &mut corner_jv, &head[j], &mut tail[0]);
                products += 1;
                for (i, vi) in head.iter().enumerate() {
                    let hij = dot(&tail[0], vi);
                    hess[i][j] = hij;
                    axpy(&mut tail[0], -hij, vi);
                }
                let hn = norm2(&tail[0]);
                hess[j + 1][j] = hn;
                if hn > 0.0 {
                    let inv = hn.recip();
                    tail[0].par_iter_mut().for_each(|x| *x *= inv);
                }
                for i in 0..j {
                    let (a, b) = (hess[i][j], hess[i + 1][j]);
                    hess[i][j] = cs[i] * a + sn[i] * b;
                    hess[i + 1][j] = -sn[i] * a + cs[i] * b;
                }
                let (a, b) = (hess[j][j], hess[j + 1][j]);
                let rho = a.hypot(b);
                (cs[j], sn[j]) = if rho > 0.0 { (a / rho, b / rho) } else { (1.0, 0.0) };
                hess[j][j] = rho;
                hess[j + 1][j] = 0.0;
                g[j + 1] = -sn[j] * g[j];
                g[j] *= cs[j];
                m = j + 1;
                if g[j + 1].abs() <= atol || hn.is_nan() || hn <= 0.0 || products >= MAX_LINEAR {
                    break;
                }
            }
            // Back substitution, then x += V y.
            let mut y = [0.0f64; RESTART];
            for i in (0..m).rev() {
                let s: f64 = ((i + 1)..m).map(|l| hess[i][l] * y[l]).sum();
                y[i] = if hess[i][i] != 0.0 { (g[i] - s) / hess[i][i] } else { 0.0 };
            }
            for (i, &yi) in y.iter().enumerate().take(m) {
                axpy(&mut w.delta, yi, &w.basis[i]);
            }
            if g[m].abs() <= atol || products >= MAX_LINEAR {
                break;
            }
            // Restart from the true residual rhs − J x.
            let (head, tail) = w.basis.split_at_mut(1);
            self.apply(k, &w.p, &w.free, &mut corner_jv, &w.delta, &mut tail[0]);
            products += 1;
            let (rhs, jx) = (&w.rhs, &tail[0]);
            head[0].par_iter_mut().enumerate().for_each(|(v, x)| *x = rhs[v] - jx[v]);
        }
        w.corner_jv = corner_jv;
        products
    }
}

/// One backward-Euler move into `k.trial`. `Err` is the reason it failed (a divergence).
pub(in crate::sim) fn solve<S: Space>(
    space: S,
    model: &Model,
    tol_rel: f64,
    k: &mut Kernel,
    pos: &[Vec2],
    ctx: &VertexCtx<'_>,
    counters: &mut Counters,
) -> std::result::Result<(), ImplicitFailure> {
    let mut w = std::mem::take(&mut k.implicit);
    let out = solve_with(space, model, tol_rel, k, &mut w, pos, ctx, counters);
    k.implicit = w;
    out
}

#[allow(clippy::too_many_arguments)]
fn solve_with<S: Space>(
    space: S,
    model: &Model,
    tol_rel: f64,
    k: &mut Kernel,
    w: &mut Work,
    pos: &[Vec2],
    ctx: &VertexCtx<'_>,
    counters: &mut Counters,
) -> std::result::Result<(), ImplicitFailure> {
    let n = pos.len();
    let h = ctx.dt / ctx.eta;
    for buf in [&mut w.base, &mut w.d, &mut w.p, &mut w.r, &mut w.trial, &mut w.rhs, &mut w.p_ok, &mut w.r_ok] {
        buf.resize(n, Vec2::zeros());
    }
    w.free.resize(n, true);
    let (amp, clamped) = (&k.amp, &k.clamped);
    w.free.par_iter_mut().enumerate().for_each(|(v, f)| *f = clamped.is_empty() || !clamped[v]);
    // Base point: the Euler update without the force (same noise, streaming, clamping).
    w.base.par_iter_mut().enumerate().for_each(|(v, b)| *b = ctx.advance(space, pos[v], Vec2::zeros(), v, amp, clamped));
    // Euler predictor from the forces at the old positions (the kernel's corner forces are current).
    let g = Gather::new(k, ctx.body);
    let free = &w.free;
    w.d.par_iter_mut().enumerate().for_each(|(v, d)| *d = if free[v] { g.force(pos, v) * h } else { Vec2::zeros() });
    let f_scale = norm_inf(&w.d) / h;
    if !f_scale.is_finite() {
        return Err(ImplicitFailure::NonFiniteForce);
    }
    let tol = tol_rel * h * f_scale.max(force_scale(model));
    let problem = Problem { space, model, h, ctx };
    let predictor_len = norm2(&w.d);
    let mut norms = problem.residual(k, w, false);
    // The predictor can overshoot at large dt: start from the base point if that is better.
    if norms.is_none_or(|r| r.two >= predictor_len && predictor_len > 0.0) {
        w.p_ok.copy_from_slice(&w.p);
        w.r_ok.copy_from_slice(&w.r);
        w.trial.iter_mut().for_each(|d| *d = Vec2::zeros());
        let alt = problem.residual(k, w, true);
        match (norms, alt) {
            (_, Some(a)) if norms.is_none_or(|r| a.two < r.two) => {
                std::mem::swap(&mut w.d, &mut w.trial);
                norms = alt;
            }
            (Some(_), _) => {
                std::mem::swap(&mut w.p, &mut w.p_ok);
                std::mem::swap(&mut w.r, &mut w.r_ok);
            }
            (None, _) => {}
        }
    }
    let Some(mut cur) = norms else {
        return Err(ImplicitFailure::StartInverts);
    };
    let mut iterations = 0;
    while cur.inf > tol {
        if iterations == MAX_NEWTON {
            return Err(ImplicitFailure::NotConverged { iterations: MAX_NEWTON, residual: cur.inf, tolerance: tol });
        }
        iterations += 1;
        counters.newton_iterations += 1;
        // J δ = −R.
        w.rhs.par_iter_mut().zip(w.r.par_iter()).for_each(|(b, r)| *b = -r);
        let products = problem.gmres(k, w, (FORCING * cur.two).max(0.1 * tol));
        counters.linear_iterations += products as u64;
        // Backtracking line search on ‖R‖₂; rejects steps that invert a cell.
        w.p_ok.copy_from_slice(&w.p);
        w.r_ok.copy_from_slice(&w.r);
        let mut alpha = 1.0;
        let mut accepted = None;
        for _ in 0..=MAX_BACKTRACK {
            let (d, delta) = (&w.d, &w.delta);
            w.trial.par_iter_mut().enumerate().for_each(|(v, t)| *t = d[v] + delta[v] * alpha);
            if let Some(next) = problem.residual(k, w, true)
                && (next.two < (1.0 - 1e-4 * alpha) * cur.two || next.inf <= tol)
            {
                accepted = Some(next);
                break;
            }
            alpha *= 0.5;
        }
        let Some(next) = accepted else {
            return Err(ImplicitFailure::NoProgress { residual: cur.inf, tolerance: tol });
        };
        std::mem::swap(&mut w.d, &mut w.trial);
        cur = next;
    }
    // Converged: free vertices at wrap(b + d), clamped ones exactly at their targets.
    let (base, free, p) = (&w.base, &w.free, &w.p);
    k.trial.par_iter_mut().enumerate().for_each(|(v, t)| *t = if free[v] { p[v] } else { base[v] });
    Ok(())
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng, rngs::StdRng};

    use crate::Error;
    use crate::geometry::Vec2;
    use crate::mesh::Mesh;
    use crate::model::Model;
    use crate::motility::Field;
    use crate::sim::{Integrator, ShearMode, ShearProtocol, SimConfig, Simulation};

    fn jittered(nx: usize, ny: usize, periodic: bool, seed: u64, amount: f64) -> Mesh {
        let mut m = Mesh::hexagonal(nx, ny, periodic).unwrap();
        let mut rng = StdRng::seed_from_u64(seed);
        let pos: Vec<Vec2> =
            m.positions().iter().map(|p| p + Vec2::new(rng.random_range(-amount..amount), rng.random_range(-amount..amount))).collect();
        m.set_positions(&pos).unwrap();
        m.validate().unwrap();
        m
    }

    fn deterministic(integrator: Integrator, dt: f64) -> SimConfig {
        SimConfig { dt, integrator, t1_length: 0.0, t2_area: 0.0, threads: Some(1), ..SimConfig::default() }
    }

    fn run(mesh: &Mesh, model: Model, cfg: SimConfig, duration: f64) -> crate::Result<Simulation> {
        let n = (duration / cfg.dt).round() as u64;
        let mut sim = Simulation::new(mesh.clone(), model, cfg)?;
        sim.run_steps(n)?;
        Ok(sim)
    }

    fn max_diff(a: &Mesh, b: &Mesh) -> f64 {
        (0..a.n_vertices()).map(|v| a.delta_to(b.positions()[v], v).amax()).fold(0.0, f64::max)
    }

    #[test]
    fn implicit_relaxes_to_the_euler_state() {
        let mesh = jittered(6, 6, true, 3, 0.1);
        // A solid (p0 = 3.6); its slowest mode decays at a rate ≈ 0.02, so at t = 200 the
        // largest force is ≈ 5e-6.
        let model = Model::new(10.0, 1.0, 0.2, -1.44).unwrap();
        let euler = run(&mesh, model, deterministic(Integrator::Euler, 0.02), 200.0).unwrap();
        let implicit = run(&mesh, model, deterministic(Integrator::Implicit, 0.02), 200.0).unwrap();
        let (e0, e1, e2) = (model.energy(&mesh), model.energy(euler.mesh()), model.energy(implicit.mesh()));
        assert!(e2 < e0 - 1.0, "implicit relaxation lowered the energy only from {e0} to {e2}");
        assert!((e1 - e2).abs() < 1e-9 * e1.abs(), "relaxed energies differ: Euler {e1}, implicit {e2}");
        let fmax = model.forces(implicit.mesh()).iter().map(|f| f.amax()).fold(0.0, f64::max);
        let d = max_diff(euler.mesh(), implicit.mesh());
        assert!(fmax < 2e-5, "implicit state not relaxed: max force {fmax} (distance to Euler's {d})");
        assert!(d < 5e-6, "relaxed states differ by {d}");
        let c = implicit.counters();
        assert!(c.newton_iterations > 0 && c.linear_iterations >= c.newton_iterations, "{c:?}");
        assert_eq!(euler.counters().newton_iterations, 0);
    }

    #[test]
    fn implicit_is_first_order_in_dt() {
        let mesh = jittered(5, 5, false, 7, 0.12);
        let model = Model::new(1.0, 1.0, 0.1, -0.74).unwrap();
        let t = 0.5;
        let reference = run(&mesh, model, deterministic(Integrator::Heun, 1.25e-4), t).unwrap();
        let err = |dt: f64| max_diff(run(&mesh, model, deterministic(Integrator::Implicit, dt), t).unwrap().mesh(), reference.mesh());
        let (e1, e2, e3) = (err(0.02), err(0.01), err(0.005));
        for (a, b) in [(e1, e2), (e2, e3)] {
            let order = (a / b).log2();
            assert!((order - 1.0).abs() < 0.15, "observed order {order} (errors {e1:.3e}, {e2:.3e}, {e3:.3e})");
        }
        // Backward and forward Euler err on opposite sides, by about the same amount.
        let euler = max_diff(run(&mesh, model, deterministic(Integrator::Euler, 0.01), t).unwrap().mesh(), reference.mesh());
        assert!(euler > 0.5 * e2 && euler < 2.0 * e2, "Euler error {euler:.3e}, implicit {e2:.3e}");
    }

    #[test]
    fn implicit_is_stable_where_euler_diverges() {
        // Stiff area term: explicit Euler is stable at dt = 7.5e-3 and diverges from 1e-2 on
        // (measured); the implicit step is stable at 16 times that.
        let mesh = jittered(6, 6, true, 3, 0.1);
        let model = Model::new(50.0, 1.0, 0.1, -0.74).unwrap();
        let dt = 0.04;
        match run(&mesh, model, deterministic(Integrator::Euler, dt), 40.0) {
            Err(Error::Diverged { .. }) => {}
            other => panic!("expected Euler to diverge at dt = {dt}, got {:?}", other.map(|s| model.energy(s.mesh()))),
        }
        let mut sim = Simulation::new(mesh.clone(), model, deterministic(Integrator::Implicit, dt)).unwrap();
        let mut energy = model.energy(&mesh);
        for _ in 0..40 {
            sim.run_steps(25).unwrap();
            let e = model.energy(sim.mesh());
            assert!(e <= energy + 1e-12 * energy.abs(), "energy rose from {energy} to {e}");
            energy = e;
        }
        assert_eq!(sim.counters().substeps, 0);
        let fine = run(&mesh, model, deterministic(Integrator::Euler, 2.5e-3), 40.0).unwrap();
        assert!((model.energy(fine.mesh()) - energy).abs() < 1e-6, "{} vs {energy}", model.energy(fine.mesh()));
    }

    #[test]
    fn implicit_draws_the_euler_noise() {
        // Negligible forces: backward and forward Euler coincide, so the trajectories with
        // the same seed agree to rounding, including the affine streaming of a box shear.
        let mesh = Mesh::hexagonal(8, 8, true).unwrap();
        let model = Model::new(1e-9, 1.0, 0.0, 0.0).unwrap();
        let noisy = |integrator| SimConfig {
            motility: Field::Uniform(1e-4),
            seed: 5,
            integrator,
            t1_length: 0.0,
            t2_area: 0.0,
            threads: Some(1),
            ..SimConfig::default()
        };
        let shear = ShearProtocol::new(0.0, 0.05, 2.0, 0.0, ShearMode::Box).unwrap();
        let mut sims: Vec<Simulation> = [Integrator::Euler, Integrator::Implicit]
            .into_iter()
            .map(|i| {
                let mut s = Simulation::new(mesh.clone(), model, noisy(i)).unwrap();
                s.set_shear(Some(shear)).unwrap();
                s.run_steps(200).unwrap();
                s
            })
            .collect();
        let (b, a) = (sims.pop().unwrap(), sims.pop().unwrap());
        let moved = max_diff(&mesh, a.mesh());
        assert!(moved > 0.01, "the noise moved the vertices by only {moved}");
        let d = max_diff(a.mesh(), b.mesh());
        assert!(d < 1e-12, "Euler and implicit differ by {d} with negligible forces");
        // A different seed gives a different realisation.
        let mut other = Simulation::new(mesh.clone(), model, SimConfig { seed: 6, ..noisy(Integrator::Implicit) }).unwrap();
        other.set_shear(Some(shear)).unwrap();
        other.run_steps(200).unwrap();
        assert!(max_diff(other.mesh(), b.mesh()) > 1e-3);
    }

    #[test]
    fn implicit_holds_clamped_vertices_and_is_thread_independent() {
        let mesh = jittered(24, 24, true, 11, 0.08); // more cells and vertices than one chunk
        let model = Model::new(1.0, 1.0, 0.1, -0.74).unwrap();
        let run_with = |threads| {
            let cfg = SimConfig {
                motility: Field::Uniform(0.01),
                seed: 3,
                integrator: Integrator::Implicit,
                t1_length: 0.04,
                threads: Some(threads),
                ..SimConfig::default()
            };
            let mut sim = Simulation::new(mesh.clone(), model, cfg).unwrap();
            let ids: Vec<u64> = sim.mesh().vertex_ids()[..40].to_vec();
            sim.set_clamped(&ids).unwrap();
            sim.run_steps(60).unwrap();
            (sim.mesh().positions().to_vec(), sim.mesh().vertex_ids().to_vec(), sim.counters())
        };
        let (p1, ids1, c1) = run_with(1);
        let (p2, ids2, c2) = run_with(2);
        assert_eq!(ids1, ids2);
        assert!(p1.iter().zip(&p2).all(|(a, b)| a.x.to_bits() == b.x.to_bits() && a.y.to_bits() == b.y.to_bits()));
        assert_eq!(c1, c2);
        // Clamped vertices did not move.
        let start: std::collections::HashMap<u64, Vec2> = mesh.vertex_ids().iter().copied().zip(mesh.positions().iter().copied()).collect();
        for (id, p) in ids1.iter().zip(&p1).take(40) {
            assert_eq!(start[id], *p, "clamped vertex {id} moved");
        }
    }

    #[test]
    fn implicit_tolerance_is_checked() {
        let mesh = Mesh::hexagonal(4, 4, true).unwrap();
        let model = Model::new(1.0, 1.0, 0.1, -0.74).unwrap();
        for tol in [0.0, -1.0, 1.0, f64::NAN] {
            let err = Simulation::new(mesh.clone(), model, SimConfig { implicit_tol: tol, ..SimConfig::default() }).unwrap_err();
            assert!(err.to_string().contains("implicit_tol"), "{err}");
        }
        assert_eq!(Integrator::from_name("implicit").unwrap(), Integrator::Implicit);
    }
}
