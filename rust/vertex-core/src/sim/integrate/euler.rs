//! The Euler–Maruyama move (also Leimkuhler–Matthews', whose noise [`VertexCtx::noise`]
//! averages two keys), fused with the cell pass at the moved positions: one parallel region per
//! move instead of two (see [`Part`]).

use std::sync::PoisonError;
use std::sync::atomic::Ordering;

use crate::geometry::{Space, Vec2};
use crate::model::Model;
use crate::sim::integrate::{VertexCtx, nan_unless_finite};
use crate::sim::kernel::{Gather, Kernel};
use crate::sim::parallel::{Part, PartJob, keep_warm, share_parts, wait_awake};
use crate::sim::scan::{CellScan, merge_scans, scan_cell_at};

/// One Euler move fused with the cell pass at the moved positions, one [`Part`] per thread:
/// new positions into `k.trial`, corner forces in place into `k.corner`. Returns the first
/// vertex with a non-finite position, and the scan.
pub(super) fn fused_move<S: Space>(
    space: S,
    model: &Model,
    k: &mut Kernel,
    pos: &[Vec2],
    ctx: &VertexCtx<'_>,
    t1: f64,
    t2: f64,
) -> (Option<usize>, CellScan) {
    if let Some(flag) = k.warm.take() {
        flag.store(true, Ordering::Release);
    }
    let spin = k.warm_jobs > 0; // a thread per core at most: waiting threads may spin
    // Forces of the vertices whose cells span parts, from the corner forces before the move.
    let mut seam_force = std::mem::take(&mut k.seam_force);
    {
        let g = Gather::new(k, ctx.body);
        seam_force.clear();
        seam_force.extend(k.seam.iter().map(|&v| g.force(pos, v as usize)));
    }
    let mut trial = std::mem::take(&mut k.trial);
    let mut parts = std::mem::take(&mut k.parts);
    let (mut trial_parts, mut corner_parts) = (Vec::with_capacity(parts.len()), Vec::with_capacity(parts.len()));
    let (mut tr, mut co) = (trial.as_mut_slice(), k.corner.as_mut_slice());
    for part in &parts {
        let (a, b) = tr.split_at_mut(part.verts.1 - part.verts.0);
        trial_parts.push(a);
        tr = b;
        let (a, b) = co.split_at_mut(k.cell_off[part.cells.1] - k.cell_off[part.cells.0]);
        corner_parts.push(a);
        co = b;
    }
    let (amp, clamped, seam_idx, seam_f) = (&k.amp, &k.clamped, &k.seam_idx, &seam_force);
    let (vtx_off, vtx_len, vtx_corner, ext) = (&k.vtx_off, &k.vtx_len, &k.vtx_corner, &k.external);
    let (cell_off, cell_len, cell_vtx, cell_bnd, cell_loc) = (&k.cell_off, &k.cell_len, &k.cell_vtx, &k.cell_bnd, &k.cell_loc);
    // The move of a part's own vertices and its halo's (into `part.halo_pos`), with the
    // corner forces `out` from before it; the first vertex with a non-finite position.
    let move_part = |part: &mut Part, own: &mut [Vec2], out: &[Vec2]| {
        let base = cell_off[part.cells.0];
        let (v0, n) = (part.verts.0, own.len());
        let (pos_p, seam_p, off_p, len_p) = (&pos[v0..v0 + n], &seam_idx[v0..v0 + n], &vtx_off[v0..v0 + n], &vtx_len[v0..v0 + n]);
        // The force on own vertex `i` (slot v0 + i): from this part's own corners (as
        // `Gather::force`, before the part overwrites them), else gathered before the region.
        #[inline(always)] // once per vertex and step
        fn own_force(seam: u32, corners: &[u32], out: &[Vec2], base: usize, seam_f: &[Vec2], applied: impl Fn(Vec2) -> Vec2) -> Vec2 {
            match seam {
                u32::MAX => applied(Gather::sum(corners, out, base)),
                j => seam_f[j as usize],
            }
        }
        let corners = |i: usize| &vtx_corner[off_p[i]..off_p[i] + len_p[i] as usize];
        // A sum that flags a non-finite position without a branch per vertex (the first
        // is looked up only then).
        let mut nonfinite = Vec2::zeros();
        if ctx.is_plain(ext) {
            let (ids_p, amp_p, held) = (&ctx.ids[v0..v0 + n], amp.get(v0..v0 + n), clamped.get(v0..v0 + n));
            for (i, slot) in own.iter_mut().enumerate() {
                // A clamped vertex of a plain move is held where it is.
                let r = if held.is_some_and(|h| h[i]) {
                    pos_p[i]
                } else {
                    let a = amp_p.map_or(0.0, |a| a[i]);
                    let f = own_force(seam_p[i], corners(i), out, base, seam_f, |f| f);
                    ctx.advance_plain(space, pos_p[i], f, a, ids_p[i])
                };
                nonfinite += nan_unless_finite(r);
                *slot = r;
            }
        } else {
            for (i, slot) in own.iter_mut().enumerate() {
                let f = own_force(seam_p[i], corners(i), out, base, seam_f, |f| Gather::add_applied(f, ext, ctx.body, pos, v0 + i));
                let r = ctx.advance(space, pos_p[i], f, v0 + i, amp, clamped);
                nonfinite += nan_unless_finite(r);
                *slot = r;
            }
        }
        let bad =
            if nonfinite == Vec2::zeros() { None } else { own.iter().position(|r| !(r.x.is_finite() && r.y.is_finite())).map(|i| v0 + i) };
        part.halo_pos.clear();
        part.halo_pos.extend(part.halo.iter().map(|&h| {
            let v = h as usize;
            ctx.advance(space, pos[v], seam_f[seam_idx[v] as usize], v, amp, clamped)
        }));
        bad
    };
    // The cell pass over cells `cells` (a chunk) at the moved positions of their part
    // (own, then halo), with corner forces into `out` (the chunk's); `ring` is scratch.
    // `scan` is a cleared scan, for its allocations.
    let scan_chunk = |cells: (usize, usize), own: &[Vec2], halo: &[Vec2], out: &mut [Vec2], ring: &mut Vec<Vec2>, mut scan: CellScan| {
        let (base, n_own) = (cell_off[cells.0], own.len());
        let at = |i: u32| if (i as usize) < n_own { own[i as usize] } else { halo[i as usize - n_own] };
        for c in cells.0..cells.1 {
            let (s, n) = (cell_off[c], cell_len[c] as usize);
            let o = s - base;
            scan_cell_at(
                cell_bnd[c],
                space,
                model,
                &cell_vtx[s..s + n],
                &cell_loc[s..s + n],
                at,
                ring,
                &mut out[o..o + n],
                c,
                t1,
                t2,
                &mut scan,
            );
        }
        scan
    };
    let jobs: Vec<PartJob<'_>> =
        parts.iter_mut().zip(trial_parts).zip(corner_parts).map(|((p, own), out)| PartJob::new(p, own, out)).collect();
    let (cell_off, scans) = (&k.cell_off, &k.chunk_scans);
    let work = |first: usize| share_parts(&jobs, first, cell_off, scans, &move_part, &scan_chunk);
    let t0 = k.region_seconds.is_some().then(std::time::Instant::now);
    if jobs.len() == 1 {
        work(0);
    } else {
        let remaining = || jobs.iter().any(|j| !j.done());
        rayon::scope(|s| {
            for p in 1..jobs.len() {
                let work = &work;
                s.spawn(move |_| work(p));
            }
            work(0);
            // Wait awake for the chunks that others still scan: rayon's own wait would put
            // this thread to sleep after about 30 µs, and waking it costs as much again (a
            // tenth of a 4096-cell step on two threads).
            if spin {
                wait_awake(|| !remaining());
            }
        });
    }
    if let (Some(acc), Some(t0)) = (k.region_seconds.as_mut(), t0) {
        *acc += t0.elapsed().as_secs_f64();
    }
    // Each chunk's scan in cell order: the same grouping of the area sum for any number
    // of threads (so the tiling guard does not depend on them).
    let bad = jobs.iter().filter_map(PartJob::bad).min();
    drop(jobs);
    // (Scans of a part whose move failed are stale, but then the move fails.)
    let scan = if bad.is_none() {
        merge_scans(k.chunk_scans.iter_mut().map(|m| m.get_mut().unwrap_or_else(PoisonError::into_inner)))
    } else {
        CellScan::default()
    };
    k.trial = trial;
    k.parts = parts;
    k.seam_force = seam_force;
    if k.warm_jobs > 0 {
        k.warm = Some(keep_warm(k.warm_jobs));
    }
    (bad, scan)
}
