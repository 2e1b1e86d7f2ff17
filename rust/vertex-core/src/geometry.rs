//! Plane vectors, the (possibly sheared) periodic box, and polygon geometry.

use crate::error::{Result, check, invalid};

/// A point or vector in the plane.
pub type Vec2 = nalgebra::Vector2<f64>;
/// A 2×2 tensor (stress, deformation gradient).
pub type Mat2 = nalgebra::Matrix2<f64>;

/// A periodic box with lattice vectors `a1 = (lx, 0)` and `a2 = (tilt, ly)`.
///
/// `tilt` is the x-offset of the upper periodic image: a box sheared by strain `ε`
/// has `tilt = ε ly` (Lees–Edwards boundary).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeriodicBox {
    /// Width (length units).
    pub lx: f64,
    /// Height (length units).
    pub ly: f64,
    /// x-offset of the upper image (length units).
    pub tilt: f64,
}

impl PeriodicBox {
    /// A checked box: `lx, ly > 0`, finite `tilt`.
    pub fn new(lx: f64, ly: f64, tilt: f64) -> Result<Self> {
        check("box", lx, lx > 0.0, "a positive width Lx")?;
        check("box", ly, ly > 0.0, "a positive height Ly")?;
        if !tilt.is_finite() {
            return Err(invalid("box", format!("tilt must be finite, got {tilt}")));
        }
        Ok(Self { lx, ly, tilt })
    }

    /// Box area `lx ly`.
    #[must_use]
    pub fn area(&self) -> f64 {
        self.lx * self.ly
    }

    /// Minimum-image vector `d` reduced into the box's central cell.
    #[inline]
    #[must_use]
    pub fn minimum_image(&self, mut d: Vec2) -> Vec2 {
        let n2 = (d.y / self.ly).round();
        d.x -= n2 * self.tilt;
        d.y -= n2 * self.ly;
        d.x -= (d.x / self.lx).round() * self.lx;
        d
    }

    /// Minimum image of a vector between two wrapped positions (`|d.y| < 1.5 ly`,
    /// `|d.x| < 1.5 lx` after the tilt correction): at most one correction per axis, no
    /// rounding calls. Falls back to [`Self::minimum_image`] otherwise.
    #[inline]
    #[must_use]
    pub fn minimum_image_near(&self, mut d: Vec2) -> Vec2 {
        let (hx, hy) = (0.5 * self.lx, 0.5 * self.ly);
        // Already the minimum image (the usual case: an edge inside the box), decided first.
        if d.x.abs() <= hx && d.y.abs() <= hy {
            return d;
        }
        if d.y > hy {
            d.y -= self.ly;
            d.x -= self.tilt;
        } else if d.y < -hy {
            d.y += self.ly;
            d.x += self.tilt;
        }
        if d.x > hx {
            d.x -= self.lx;
        } else if d.x < -hx {
            d.x += self.lx;
        }
        if d.x.abs() <= hx && d.y.abs() <= hy { d } else { self.minimum_image(d) }
    }

    /// The image of `p` inside the primary cell `0 ≤ y < ly`, `0 ≤ x − y·tilt/ly < lx`.
    #[inline]
    #[must_use]
    pub fn wrap(&self, mut p: Vec2) -> Vec2 {
        let n2 = (p.y / self.ly).floor();
        p.x -= n2 * self.tilt;
        p.y -= n2 * self.ly;
        let s = p.x - p.y * self.tilt / self.ly;
        p.x -= (s / self.lx).floor() * self.lx;
        p
    }
}

/// How vertex positions relate: in the open plane, or in a periodic box.
pub trait Space: Sync + Copy {
    /// Vector from `a` to `b`.
    fn delta(&self, a: Vec2, b: Vec2) -> Vec2;
    /// Canonical stored position of `p`.
    fn wrap(&self, p: Vec2) -> Vec2;
    /// The same kind of space with the mesh's current box (a sheared box changes in a step).
    #[must_use]
    fn refreshed(self, current: Option<PeriodicBox>) -> Self;
}

/// The open plane: a free boundary.
#[derive(Debug, Clone, Copy)]
pub struct Plane;

impl Space for Plane {
    #[inline]
    fn delta(&self, a: Vec2, b: Vec2) -> Vec2 {
        b - a
    }
    #[inline]
    fn wrap(&self, p: Vec2) -> Vec2 {
        p
    }
    fn refreshed(self, _: Option<PeriodicBox>) -> Self {
        self
    }
}

impl Space for PeriodicBox {
    #[inline]
    fn delta(&self, a: Vec2, b: Vec2) -> Vec2 {
        self.minimum_image_near(b - a)
    }
    #[inline]
    fn wrap(&self, p: Vec2) -> Vec2 {
        // Fast path: a point already inside, the usual case after a small move. Without tilt
        // `s = p.x` exactly, and the division (on every vertex of every step) is skipped.
        if p.y >= 0.0 && p.y < self.ly {
            if self.tilt == 0.0 {
                if p.x >= 0.0 && p.x < self.lx {
                    return p;
                }
            } else {
                let s = p.x - p.y * self.tilt / self.ly;
                if s >= 0.0 && s < self.lx {
                    return p;
                }
            }
        }
        PeriodicBox::wrap(self, p)
    }
    fn refreshed(self, current: Option<PeriodicBox>) -> Self {
        current.unwrap_or(self)
    }
}

/// Shoelace signed area of a closed polygon (positive if counter-clockwise).
#[must_use]
pub fn signed_area(ring: &[Vec2]) -> f64 {
    let n = ring.len();
    (0..n).map(|i| ring[i].perp(&ring[(i + 1) % n])).sum::<f64>() * 0.5
}

/// Whether open segments `p1p2` and `q1q2` properly intersect or touch (shared end points excluded by the caller).
#[inline]
#[must_use]
pub fn segments_intersect(p1: Vec2, p2: Vec2, q1: Vec2, q2: Vec2) -> bool {
    // Disjoint bounding boxes: no contact (the common case, decided without products).
    if p1.x.max(p2.x) < q1.x.min(q2.x)
        || q1.x.max(q2.x) < p1.x.min(p2.x)
        || p1.y.max(p2.y) < q1.y.min(q2.y)
        || q1.y.max(q2.y) < p1.y.min(p2.y)
    {
        return false;
    }
    let d1 = (p2 - p1).perp(&(q1 - p1));
    let d2 = (p2 - p1).perp(&(q2 - p1));
    let d3 = (q2 - q1).perp(&(p1 - q1));
    let d4 = (q2 - q1).perp(&(p2 - q1));
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0)) && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0)) {
        return true;
    }
    let on = |a: Vec2, b: Vec2, p: Vec2, d: f64| {
        d == 0.0 && p.x >= a.x.min(b.x) && p.x <= a.x.max(b.x) && p.y >= a.y.min(b.y) && p.y <= a.y.max(b.y)
    };
    on(p1, p2, q1, d1) || on(p1, p2, q2, d2) || on(q1, q2, p1, d3) || on(q1, q2, p2, d4)
}

/// Whether ring `r` (`n ≥ 3`) is star-shaped from its vertex mean `c`, with margin: every
/// edge sees `c` on its left, `(r_i − c) × (r_{i+1} − c) > 10⁻¹² (|r_i − c|² + |r_{i+1} − c|²)`,
/// and the angle of `r_i` about `c` winds once. Each edge then sweeps its own wedge about `c`
/// (the angles increase by less than π per edge and by 2π in all), so no two edges meet but
/// neighbours at their shared corner: a sufficient test of a simple polygon in O(n), which
/// spares the O(n²) test of all edge pairs for nearly every non-convex cell of a tissue. The winding counts
/// the passes of angle 0 from below (`y_i < 0 ≤ y_{i+1}` relative to `c`), exact when every
/// step turns left by less than π.
#[inline]
pub(crate) fn star_shaped(r: &[Vec2]) -> bool {
    let n = r.len();
    let c = r.iter().fold(Vec2::zeros(), |s, p| s + p) / n as f64;
    let mut prev = r[n - 1] - c;
    let mut winds = 0u32;
    let mut left = true;
    for p in r {
        let next = p - c;
        left &= prev.perp(&next) > 1e-12 * (prev.norm_squared() + next.norm_squared());
        winds += u32::from(prev.y < 0.0 && next.y >= 0.0);
        prev = next;
    }
    left && winds == 1
}

/// Whether a closed polygon is simple (no two non-adjacent edges meet). O(n²).
#[must_use]
pub fn is_simple(ring: &[Vec2]) -> bool {
    let n = ring.len();
    for i in 0..n {
        for j in (i + 1)..n {
            if j == i + 1 || (i == 0 && j == n - 1) {
                continue;
            }
            if segments_intersect(ring[i], ring[(i + 1) % n], ring[j], ring[(j + 1) % n]) {
                return false;
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimum_image_in_a_sheared_box() {
        let b = PeriodicBox::new(4.0, 3.0, 1.0).unwrap();
        // A vector crossing the top boundary picks up the tilt.
        let d = b.minimum_image(Vec2::new(0.2, 2.9));
        assert!((d - Vec2::new(-0.8, -0.1)).norm() < 1e-12);
        let w = b.wrap(Vec2::new(5.0, -0.5));
        assert!(w.y >= 0.0 && w.y < 3.0);
        assert!((b.minimum_image(w - Vec2::new(5.0, -0.5))).norm() < 1e-12);
    }

    #[test]
    fn polygon_area_and_simplicity() {
        let sq = [Vec2::new(0.0, 0.0), Vec2::new(2.0, 0.0), Vec2::new(2.0, 1.0), Vec2::new(0.0, 1.0)];
        assert_eq!(signed_area(&sq), 2.0);
        assert!(is_simple(&sq));
        let bow = [Vec2::new(0.0, 0.0), Vec2::new(1.0, 1.0), Vec2::new(1.0, 0.0), Vec2::new(0.0, 1.0)];
        assert!(!is_simple(&bow));
    }
}
