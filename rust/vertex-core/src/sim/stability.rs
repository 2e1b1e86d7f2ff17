//! The stiffness of the tissue and the explicit integrators' stability limit. The Euler,
//! Leimkuhler–Matthews and Heun moves of `η dr/dt = −∇U` amplify a mode of the energy's
//! Hessian with eigenvalue `λ` by `1 − dt λ/η` (Heun: `1 − z + z²/2`, `z = dt λ/η`), so all of
//! them are stable for `dt < 2η/λ_max`. Reads the mesh and the kernel's layout; writes nothing
//! the step uses.

use crate::geometry::{Space, Vec2};
use crate::model::Model;

use super::Simulation;
use super::kernel::Kernel;
use super::scan::jvp_pass;

/// Products with the Hessian in the power iteration.
const POWER_ITERATIONS: usize = 40;

impl Simulation {
    /// The largest eigenvalue `λ_max` of the energy's Hessian `∂²U/∂r²` over the free (not
    /// clamped) vertices at the current positions (energy per length²), by power iteration
    /// with the analytic force derivative from a fixed start: the same state gives the same
    /// number for any thread count. An estimate from below (a Rayleigh quotient). External and
    /// body forces are not part of it.
    pub fn stiffness(&mut self) -> f64 {
        self.stiffest_mode().0
    }

    /// [`Self::stiffness`] and the vertex (stable id) where the stiffest mode's amplitude is
    /// largest: where the tissue is stiffest.
    pub fn stiffest_mode(&mut self) -> (f64, u64) {
        let (model, k, pos) = (&self.model, &self.kernel, self.mesh.positions());
        let (top, v) = match self.mesh.periodic_box() {
            None => top_eigenvalue(crate::geometry::Plane, model, k, pos),
            Some(b) => top_eigenvalue(b, model, k, pos),
        };
        (top, self.mesh.vertex_ids()[v])
    }

    /// The explicit integrators' stability limit `2η/λ_max` of the time step at the current
    /// state, or `None` if the energy has no positive curvature (`λ_max ≤ 0`).
    pub fn explicit_step_limit(&mut self) -> Option<f64> {
        let top = self.stiffness();
        (top > 0.0).then(|| 2.0 * self.cfg.eta / top)
    }
}

/// `out = H z = −(∂F/∂r) z` on the free vertices (0 on clamped ones).
fn hessian_times<S: Space>(space: S, model: &Model, k: &Kernel, pos: &[Vec2], z: &[Vec2], corner_jv: &mut [Vec2], out: &mut [Vec2]) {
    jvp_pass(space, model, k, pos, z, corner_jv);
    for (v, o) in out.iter_mut().enumerate() {
        *o = Vec2::zeros();
        if !k.clamped.is_empty() && k.clamped[v] {
            continue;
        }
        let s = k.vtx_off[v];
        for &c in &k.vtx_corner[s..s + k.vtx_len[v] as usize] {
            *o -= corner_jv[c as usize];
        }
    }
}

fn dot(a: &[Vec2], b: &[Vec2]) -> f64 {
    a.iter().zip(b).map(|(p, q)| p.dot(q)).sum()
}

/// Power iteration for the largest eigenvalue of the (symmetric) Hessian; if the dominant one
/// is negative (an unstable tissue), again on `H + μ I` with `μ` its magnitude, whose dominant
/// eigenvalue is `λ_max + μ`. With the vertex slot of the mode's largest amplitude.
fn top_eigenvalue<S: Space>(space: S, model: &Model, k: &Kernel, pos: &[Vec2]) -> (f64, usize) {
    let n = pos.len();
    let mut corner_jv = vec![Vec2::zeros(); k.corner.len()];
    let free = |v: usize| k.clamped.is_empty() || !k.clamped[v];
    // A fixed start with a component along every mode (no symmetry of a honeycomb).
    let start: Vec<Vec2> = (0..n)
        .map(|v| if free(v) { Vec2::new((1.7 * v as f64 + 0.3).sin(), (2.3 * v as f64 + 1.1).cos()) } else { Vec2::zeros() })
        .collect();
    let mut power = |shift: f64| {
        let (mut z, mut hz) = (start.clone(), vec![Vec2::zeros(); n]);
        let mut rayleigh = 0.0;
        for _ in 0..POWER_ITERATIONS {
            let norm = dot(&z, &z).sqrt();
            if norm.is_nan() || norm <= 0.0 {
                return (0.0, 0);
            }
            z.iter_mut().for_each(|x| *x /= norm);
            hessian_times(space, model, k, pos, &z, &mut corner_jv, &mut hz);
            hz.iter_mut().zip(&z).for_each(|(y, x)| *y += x * shift);
            rayleigh = dot(&z, &hz);
            std::mem::swap(&mut z, &mut hz);
        }
        let peak = (0..n).max_by(|&a, &b| z[a].norm().total_cmp(&z[b].norm())).unwrap_or(0);
        (rayleigh - shift, peak)
    };
    let dominant = power(0.0);
    if dominant.0 >= 0.0 { dominant } else { power(-dominant.0) }
}
