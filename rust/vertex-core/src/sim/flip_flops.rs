//! Net rearrangements: a T1 undone by the reverse T1 on the same four cells within a window
//! of time is a flip-flop, and the pair counts for nothing.
//!
//! A T1 takes an edge from the two cells that share it (`lost`) and gives an edge to the two
//! at its ends (`gained`). A later T1 with `lost` and `gained` exchanged restores the four
//! cells' contacts: if it comes within `t1_flip_flop_window` time units of the first, the two
//! form a flip-flop (counted in `Counters::t1_flip_flops`; each T1 is in at most one pair),
//! and the net count `t1 − 2 · t1_flip_flops` ([`Counters::t1_net`]) counts only the T1s that
//! changed the tissue's neighbours for longer. Flip-flops are the noise's short returns over
//! the threshold; their fraction grows as T1s are detected more finely (smaller dt, or the
//! crossing detector), while the net count converges.
//!
//! The record is updated once a step is accepted, from its T1 events in order, so failed
//! moves and retaken steps never enter it, and it is the same for any thread count.
//!
//! [`Counters::t1_net`]: super::config::Counters::t1_net

use std::collections::HashMap;

use super::Simulation;
use super::config::Event;

/// The void beyond the free boundary, in a T1's cell pairs.
pub const NO_CELL: u64 = u64::MAX;

/// The T1s of the last window that no later T1 has undone: `(lost, gained)` → the step at
/// whose end it was made.
pub type RecentT1 = HashMap<([u64; 2], [u64; 2]), u64>;

impl Simulation {
    /// Account the T1 events of the step just accepted (`self.events[from..]`): pair each
    /// with an earlier T1 it reverses, within the window, and forget what left the window.
    pub(super) fn count_flip_flops(&mut self, from: usize) {
        let window = self.cfg.t1_flip_flop_window;
        let dt = self.cfg.dt;
        let now = self.step;
        self.recent_t1.retain(|_, &mut s| (now - s) as f64 * dt <= window);
        for e in &self.events[from..] {
            if let Event::T1 { lost, gained, .. } = *e {
                if self.recent_t1.remove(&(gained, lost)).is_some() {
                    self.counters.t1_flip_flops += 1;
                } else if window > 0.0 {
                    self.recent_t1.insert((lost, gained), now);
                }
            }
        }
    }

    /// The T1s that a reverse T1 would still pair as a flip-flop: `(step, lost, gained)`,
    /// sorted, for a restart to continue the count exactly.
    #[must_use]
    pub fn recent_t1(&self) -> Vec<(u64, [u64; 2], [u64; 2])> {
        let mut v: Vec<_> = self.recent_t1.iter().map(|(&(l, g), &s)| (s, l, g)).collect();
        v.sort_unstable();
        v
    }

    /// Replace the record of recent T1s (a restart; see [`Self::recent_t1`]).
    pub fn set_recent_t1(&mut self, recent: &[(u64, [u64; 2], [u64; 2])]) {
        self.recent_t1 = recent.iter().map(|&(s, l, g)| ((l, g), s)).collect();
    }
}

/// The sorted pair of the two cells (stable ids) on the sides of the edge `a → b`, the void
/// at a free boundary being [`NO_CELL`].
pub(super) fn sides(mesh: &crate::mesh::Mesh, a: u32, b: u32) -> [u64; 2] {
    let id = |c: Option<u32>| c.map_or(NO_CELL, |c| mesh.cell_ids()[c as usize]);
    let (x, y) = (id(mesh.cell_with_directed_edge(a, b)), id(mesh.cell_with_directed_edge(b, a)));
    [x.min(y), x.max(y)]
}
