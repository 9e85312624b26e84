//! Exact time-of-impact predictions, and nothing else.
//!
//! Every motion in the world is piecewise linear (a robot translates, or
//! rotates in place), so every contact the kernel cares about is the first
//! root of a quadratic (disc against disc) or of a linear equation (disc
//! against a wall, an angle sweeping onto an interval). Disc-disc and
//! disc-wall are closed form in `parry2d-f64` (`cast_shapes_ball_ball`,
//! `cast_shapes_halfspace_support_map`), which is what this module calls.
//! parry added on top: shapes that already overlap at time zero report a
//! contact at once only if approaching (straight-line motion can never
//! bring separating shapes closer again).
//!
//! The IR ring (`ir_ring`) adds two queries parry has no closed form for,
//! written out here: a moving disc against a fixed ray segment (a point
//! entering a capsule: two end discs and a slab, each a linear or quadratic
//! root; `tests/tests/toi_exactness.rs` checks it against parry's iterative
//! ball-capsule cast), and a rotating ray against a standing disc or a wall
//! (the ray's direction entering an angular interval, linear in time).
//!
//! Math types are nalgebra 0.34's, shared with parry 0.25: no conversion
//! boundary exists anywhere in the kernel.

use nalgebra::{Isometry2, Unit, Vector2};
use parry2d_f64::query::details::{
    cast_shapes_ball_ball, cast_shapes_halfspace_support_map, ShapeCastOptions,
};
use parry2d_f64::shape::{Ball, HalfSpace};

/// A 2-D vector in metres (positions) or metres per second (velocities).
pub type Vec2 = Vector2<f64>;

fn options() -> ShapeCastOptions {
    ShapeCastOptions {
        max_time_of_impact: f64::MAX,
        target_distance: 0.0,
        stop_at_penetration: true,
        compute_impact_geometry_on_penetration: false,
    }
}

/// First time `t >= 0` at which two discs, with centres `p1 + v1 t` and
/// `p2 + v2 t`, come within `reach` (centre to centre) while approaching.
///
/// Already within `reach` and approaching: `Some(0.0)`. Already within and
/// not approaching: `None` (straight-line motion only separates them further).
pub fn disc_contact(p1: Vec2, v1: Vec2, p2: Vec2, v2: Vec2, reach: f64) -> Option<f64> {
    let dp = p2 - p1;
    let dv = v2 - v1;
    if dp.norm_squared() <= reach * reach {
        return (dp.dot(&dv) < 0.0).then_some(0.0);
    }
    if dv.norm_squared() == 0.0 {
        return None;
    }
    // Split `reach` between the two balls; parry only needs the sum.
    let pos12 = Isometry2::translation(dp.x, dp.y);
    cast_shapes_ball_ball(&pos12, &dv, &Ball::new(reach), &Ball::new(0.0), options())
        .map(|hit| hit.time_of_impact)
}

/// The four walls of the square arena `[0, L] x [0, L]`, as the inward unit
/// normal of each (the direction a robot touching it may move away in).
pub const WALL_NORMALS: [[f64; 2]; 4] = [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]];

/// A point on wall `w` of an arena of side `side`.
fn wall_origin(w: usize, side: f64) -> Vec2 {
    match w {
        0 => Vec2::new(0.0, 0.0),
        1 => Vec2::new(side, 0.0),
        2 => Vec2::new(0.0, 0.0),
        _ => Vec2::new(0.0, side),
    }
}

/// Signed distance from `p` to wall `w` (positive inside the arena).
pub fn wall_distance(w: usize, side: f64, p: Vec2) -> f64 {
    let n = Vec2::from(WALL_NORMALS[w]);
    (p - wall_origin(w, side)).dot(&n)
}

/// First time `t >= 0` at which a disc of `radius` centred at `p + v t`
/// touches wall `w` while moving into it.
pub fn wall_contact(w: usize, side: f64, radius: f64, p: Vec2, v: Vec2) -> Option<f64> {
    let n = Vec2::from(WALL_NORMALS[w]);
    if wall_distance(w, side, p) <= radius {
        return (v.dot(&n) < 0.0).then_some(0.0);
    }
    if v.dot(&n) >= 0.0 {
        return None;
    }
    // parry's half-space is solid on the side opposite its normal, so the
    // wall's solid side (outside the arena) is given by the inward normal.
    let wall = HalfSpace::new(Unit::new_normalize(n));
    let rel = p - wall_origin(w, side);
    cast_shapes_halfspace_support_map(
        &Isometry2::translation(rel.x, rel.y),
        &v,
        &wall,
        &Ball::new(radius),
        options(),
    )
    .map(|hit| hit.time_of_impact)
}

/// A closed interval of times `[start, end]` (`end` may be infinite), from
/// the instant the motions were taken at: when a cue holds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Span {
    pub start: f64,
    pub end: f64,
}

impl Span {
    /// The part of `[start, end]` at or after 0, if any.
    pub fn new(start: f64, end: f64) -> Option<Span> {
        (start <= end && end >= 0.0).then(|| Span {
            start: start.max(0.0),
            end,
        })
    }

    /// Both at once.
    pub fn intersect(self, o: Span) -> Option<Span> {
        Span::new(self.start.max(o.start), self.end.min(o.end))
    }

    /// The smallest span holding both (for the overlapping parts of one
    /// convex set met by one line).
    fn hull(a: Option<Span>, b: Option<Span>) -> Option<Span> {
        match (a, b) {
            (Some(a), Some(b)) => Some(Span {
                start: a.start.min(b.start),
                end: a.end.max(b.end),
            }),
            (a, b) => a.or(b),
        }
    }

    /// The earlier of two spans (by start), for cues that may hold on
    /// several disjoint spans of which only the first matters.
    pub fn earlier(a: Option<Span>, b: Option<Span>) -> Option<Span> {
        match (a, b) {
            (Some(x), Some(y)) => Some(if y.start < x.start { y } else { x }),
            (a, b) => a.or(b),
        }
    }
}

/// A cheap lower bound on when `p + v t` (t >= 0) first comes within
/// `radius` of `c`, to gate the exact queries (`disc_contact`,
/// `point_enters_disc`, `disc_span`) without a square root: `Some(0.0)`
/// inside already, `None` when it never comes in (outside and not closing,
/// or passing wide). Outside and closing, the entry is the smaller root t1
/// of a t^2 + 2 b t + c = 0, and t1 = c / (a t2) >= c / (-2 b) since
/// t2 <= -2 b / a. Both the miss and the bound are loosened by a relative
/// 1e-9, far above the rounding of the exact queries: a candidate the gate
/// drops is one they would have put later, or nowhere, so gating keeps
/// runs bit for bit.
#[inline]
pub fn entry_lower_bound(p: Vec2, v: Vec2, c: Vec2, radius: f64) -> Option<f64> {
    let d = p - c;
    let cc = d.norm_squared() - radius * radius;
    if cc <= 0.0 {
        return Some(0.0);
    }
    let b = d.dot(&v);
    if b >= 0.0 || b * b < v.norm_squared() * cc * (1.0 - 1e-9) {
        return None;
    }
    Some(cc / (-2.0 * b) * (1.0 - 1e-9))
}

/// When `p + v t` lies in the disc of `radius` about `c`.
#[inline]
pub fn disc_span(p: Vec2, v: Vec2, c: Vec2, radius: f64) -> Option<Span> {
    let d = p - c;
    let cc = d.norm_squared() - radius * radius;
    let a = v.norm_squared();
    if a == 0.0 {
        return (cc <= 0.0).then_some(Span {
            start: 0.0,
            end: f64::INFINITY,
        });
    }
    let b = d.dot(&v);
    let disc = b * b - a * cc;
    if disc < 0.0 {
        return None;
    }
    // Roots of a t^2 + 2 b t + cc = 0, each in the form that does not cancel.
    let sq = disc.sqrt();
    let (lo, hi) = if b >= 0.0 {
        let q = -(b + sq);
        (q / a, cc / q)
    } else {
        let q = sq - b;
        (cc / q, q / a)
    };
    Span::new(lo.min(hi), lo.max(hi))
}

/// When `x0 + rate t` lies in `[min, max]`.
#[inline]
fn linear_span(x0: f64, rate: f64, min: f64, max: f64) -> Option<Span> {
    if rate == 0.0 {
        return (x0 >= min && x0 <= max).then_some(Span {
            start: 0.0,
            end: f64::INFINITY,
        });
    }
    let (t1, t2) = ((min - x0) / rate, (max - x0) / rate);
    Span::new(t1.min(t2), t1.max(t2))
}

/// When `x0 + rate t <= limit`.
pub fn below_span(x0: f64, rate: f64, limit: f64) -> Option<Span> {
    linear_span(x0, rate, f64::NEG_INFINITY, limit)
}

/// When a point moving as `q + w t` is within `radius` of the fixed
/// segment `[a, b]` (inside the capsule about it): an IR ray meets a body.
/// The capsule is convex, so a line meets it in one interval, the hull of
/// where it meets the two end discs and the slab between them.
#[inline]
pub fn capsule_span(q: Vec2, w: Vec2, a: Vec2, b: Vec2, radius: f64) -> Option<Span> {
    let ends = Span::hull(disc_span(q, w, a, radius), disc_span(q, w, b, radius));
    let ab = b - a;
    let len = ab.norm();
    if len == 0.0 {
        return ends;
    }
    let e = ab / len;
    let n = Vec2::new(-e.y, e.x);
    let d = q - a;
    let slab = linear_span(d.dot(&e), w.dot(&e), 0.0, len)
        .and_then(|s| s.intersect(linear_span(d.dot(&n), w.dot(&n), -radius, radius)?));
    Span::hull(ends, slab)
}

/// How much wider than a ray's capsule [`ray_box`] is, relative to the
/// radius. The box is computed in the ray's own unit direction `u`, the
/// capsule in `(b - a) / |b - a|`, which differ by rounding (~1e-16); over
/// any reachable time (up to 1e5 s at the robots' speeds) that moves the
/// box's sides by far less than this margin, so the box's span holds the
/// capsule's in floating point too.
const RAY_BOX_MARGIN: f64 = 1e-7;

/// The box about the ray from `s0 u` to `s1 u`, `radius` (and a relative
/// `RAY_BOX_MARGIN`) on every side, in the ray's own frame (`x` along the
/// ray): `((lo, hi), half)` for [`box_span`] and [`box_entry`]. A superset
/// of that ray's capsule at no square root, so the start of a point's
/// span in it bounds `capsule_span`'s from below, and a line that misses
/// the box misses the capsule.
pub fn ray_box(s0: f64, s1: f64, radius: f64) -> ((f64, f64), f64) {
    let r = radius * (1.0 + RAY_BOX_MARGIN);
    ((s0 - r, s1 + r), r)
}

/// When (t >= 0) a point moving as `q + w t` first lies in the box
/// `{x in [lo, hi], |y| <= half}`: the start of [`box_span`] along the
/// `x` axis, for gates that need only that. The spans' ends are compared
/// as plain numbers, not by `f64::min` and `max` (whose NaN handling is
/// half the instructions): the inputs are finite, so no NaN arises.
#[inline]
pub fn box_entry(q: Vec2, w: Vec2, (lo, hi): (f64, f64), half: f64) -> Option<f64> {
    #[inline]
    fn slab(x0: f64, rate: f64, lo: f64, hi: f64) -> Option<(f64, f64)> {
        if rate == 0.0 {
            return (x0 >= lo && x0 <= hi).then_some((0.0, f64::INFINITY));
        }
        let (t1, t2) = ((lo - x0) / rate, (hi - x0) / rate);
        Some(if t1 < t2 { (t1, t2) } else { (t2, t1) })
    }
    let (a_in, a_out) = slab(q.x, w.x, lo, hi)?;
    let (b_in, b_out) = slab(q.y, w.y, -half, half)?;
    let start = if a_in > b_in { a_in } else { b_in };
    let start = if start > 0.0 { start } else { 0.0 };
    let end = if a_out < b_out { a_out } else { b_out };
    (start <= end).then_some(start)
}

/// Whether the segment from `a` to `b` meets the box `{x in [lo, hi], |y|
/// <= half}` (closed): [`box_entry`]`(a, b - a, ..)` at most 1, asked
/// without dividing. A separating-axis test: the box's two axes (the
/// segment's extent on each) and the segment's normal (the box's extent
/// on it), which for two convex shapes in the plane are all the axes
/// there are.
#[inline]
pub fn segment_meets_box(a: Vec2, b: Vec2, (lo, hi): (f64, f64), half: f64) -> bool {
    let sorted = |x: f64, y: f64| if x < y { (x, y) } else { (y, x) };
    let (x0, x1) = sorted(a.x, b.x);
    let (y0, y1) = sorted(a.y, b.y);
    if x1 < lo || x0 > hi || y1 < -half || y0 > half {
        return false;
    }
    // The box's centre (c, 0) and half-extents (hx, half) on the normal
    // (-d.y, d.x), against the segment's one point there.
    let d = b - a;
    let (c, hx) = ((lo + hi) * 0.5, (hi - lo) * 0.5);
    let gap = d.x * a.y + d.y * (c - a.x);
    gap.abs() <= hx * d.y.abs() + half * d.x.abs()
}

/// When a point moving as `q + w t` is inside the box `{x : x.u in [lo, hi],
/// |x.n| <= half}` (`u` a unit vector, `n` its normal): a square-root-free
/// bound for whatever lies inside the box.
#[inline]
pub fn box_span(q: Vec2, w: Vec2, u: Vec2, (lo, hi): (f64, f64), half: f64) -> Option<Span> {
    let n = Vec2::new(-u.y, u.x);
    linear_span(q.dot(&u), w.dot(&u), lo, hi)?.intersect(linear_span(
        q.dot(&n),
        w.dot(&n),
        -half,
        half,
    )?)
}

/// The box, in a ring's frame (`x` along the heading), that holds every
/// [`ray_box`] for rays of body-frame directions `dirs` from
/// `s0` to `s1` about bodies of `radius`: `((lo, hi), half)` for
/// [`box_span`], widened by a relative 1e-9 so that rounding in either
/// frame never puts a ray's box outside it.
pub fn rays_bounding_box(dirs: &[Vec2], s0: f64, s1: f64, radius: f64) -> ((f64, f64), f64) {
    let ((near, far), r) = ray_box(s0, s1, radius);
    let (mut lo, mut hi, mut half) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
    for u in dirs {
        let n = Vec2::new(-u.y, u.x);
        for along in [near, far] {
            for side in [-r, r] {
                let c = u * along + n * side;
                (lo, hi, half) = (lo.min(c.x), hi.max(c.x), half.max(c.y.abs()));
            }
        }
    }
    let pad = 1e-9 * (s1 + r);
    ((lo - pad, hi + pad), half + pad)
}

/// Distance from `p` to the segment `[a, b]`.
pub fn point_segment_distance(p: Vec2, a: Vec2, b: Vec2) -> f64 {
    let ab = b - a;
    let l2 = ab.norm_squared();
    let s = if l2 > 0.0 {
        ((p - a).dot(&ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + ab * s)).norm()
}

/// When every point `p_k + v t` lies in the disc of `radius` about `c` at
/// once (the nest under all ground sensors).
pub fn all_in_disc_span(points: &[Vec2], v: Vec2, c: Vec2, radius: f64) -> Option<Span> {
    let mut acc = Span {
        start: 0.0,
        end: f64::INFINITY,
    };
    for &p in points {
        acc = acc.intersect(disc_span(p, v, c, radius)?)?;
    }
    Some(acc)
}

/// A lower bound on [`all_in_disc_span`]'s start, without a square root:
/// the latest of the points' [`entry_lower_bound`]s (each at most its
/// point's entry, loosened by a relative 1e-9), so at most the first time
/// all are in. `None` when a point never comes in, and then
/// [`all_in_disc_span`] is `None` too (that point's `disc_span` is: it is
/// outside and not closing, or passes wide by far more than rounding).
#[inline]
pub fn all_in_disc_lower_bound(points: &[Vec2], v: Vec2, c: Vec2, radius: f64) -> Option<f64> {
    let mut bound = 0.0f64;
    for &p in points {
        bound = bound.max(entry_lower_bound(p, v, c, radius)?);
    }
    Some(bound)
}

/// When, within `[0, horizon]`, every point `centre + R(h) o_k` of a body
/// turning in place (heading `h0 + omega t`, `omega != 0`) lies in the disc
/// of `radius` about `c` (the first such span). Point k is inside exactly
/// when its angle from the direction `c -> centre` is at least an angle
/// fixed by the distances, so the headings that put them all inside are
/// the circle less one arc per point (`heading::FreeSet`).
pub fn turning_all_in_disc_span(
    centre: Vec2,
    offsets: &[Vec2],
    h0: f64,
    omega: f64,
    c: Vec2,
    radius: f64,
    horizon: f64,
) -> Option<Span> {
    let d = centre - c;
    let dist = d.norm();
    // The bearing only when a point bans an arc (most bodies turning away
    // from the nest have a point that cannot reach it, and return `None`
    // at once); the same `atan2`, so the same bans. On the stack: a body
    // has at most 16 ground points (`Config::validate`).
    let mut gamma = None;
    let mut bans = smallvec::SmallVec::<[(f64, f64); 16]>::new();
    for o in offsets {
        let rho = o.norm();
        if rho == 0.0 || dist == 0.0 {
            if dist + rho > radius {
                return None;
            }
            continue;
        }
        let kappa = (radius * radius - dist * dist - rho * rho) / (2.0 * rho * dist);
        if kappa < -1.0 {
            return None;
        }
        if kappa < 1.0 {
            let gamma = *gamma.get_or_insert_with(|| d.y.atan2(d.x));
            bans.push((gamma - o.y.atan2(o.x), kappa.acos()));
        }
    }
    let (start, end) = crate::heading::FreeSet::without(bans).first_span(h0, omega, horizon)?;
    Span::new(start, end)
}

/// Half-width of the set of directions `phi` (about the disc's bearing)
/// for which the ray segment `{s u(phi) : s in [s0, s1]}` from the origin
/// meets a disc of radius `rb` centred at distance `rho`; `None` if none
/// does. The segment's distance to the centre grows with the angle away
/// from the bearing, so the set is one interval, and its edge is where
/// that distance is `rb`: at the perpendicular foot, or at an end.
pub fn ray_disc_half_width(rho: f64, s0: f64, s1: f64, rb: f64) -> Option<f64> {
    let nearest = if rho < s0 {
        s0 - rho
    } else if rho > s1 {
        rho - s1
    } else {
        0.0
    };
    if nearest > rb || rho <= 0.0 {
        return None;
    }
    // Foot of the perpendicular inside the segment at the edge?
    if rb < rho {
        let psi = (rb / rho).asin();
        let foot = rho * psi.cos();
        if foot >= s0 && foot <= s1 {
            return Some(psi);
        }
    }
    // Otherwise the edge is where an end point is at distance rb.
    let end = |s: f64| -> Option<f64> {
        let c = (rho * rho + s * s - rb * rb) / (2.0 * rho * s);
        (c <= 1.0).then(|| c.max(-1.0).acos())
    };
    // The far end limits a centre beyond the foot, the near end one before it.
    let far = end(s1).filter(|&psi| rho * psi.cos() >= s1);
    let near = end(s0).filter(|&psi| rho * psi.cos() <= s0);
    // Rounding at a regime boundary: the wider of the two end solutions.
    far.or(near).or_else(|| match (end(s1), end(s0)) {
        (Some(a), Some(b)) => Some(a.max(b)),
        (a, b) => a.or(b),
    })
}

/// Half-width of the set of directions (about a wall's outward normal)
/// for which a ray reaching `s1` from the centre meets a wall at distance
/// `d` from the centre; `None` if the wall is beyond the ray's reach.
pub fn ray_wall_half_width(d: f64, s1: f64) -> Option<f64> {
    (d < s1).then(|| (d / s1).max(-1.0).acos())
}

/// When, within `[0, horizon]`, the direction `phi0 + omega t`
/// (`omega != 0`) lies within `half` of `beta` (the first such span; a turn
/// of less than a full circle meets an interval of directions once).
pub fn angle_span(phi0: f64, omega: f64, beta: f64, half: f64, horizon: f64) -> Option<Span> {
    use std::f64::consts::{PI, TAU};
    if half >= PI {
        return Span::new(0.0, horizon);
    }
    let x = crate::heading::wrap(phi0 - beta);
    let rate = omega.abs();
    // Angle still to turn, in the sense of rotation, to reach the interval's
    // near edge, and across it.
    let (to_edge, across) = if x.abs() <= half {
        let left = if omega > 0.0 { half - x } else { x + half };
        (0.0, left)
    } else {
        let gap = if omega > 0.0 {
            (-half - x).rem_euclid(TAU)
        } else {
            (x - half).rem_euclid(TAU)
        };
        (gap, gap + 2.0 * half)
    };
    let start = to_edge / rate;
    (start <= horizon).then(|| Span {
        start,
        end: (across / rate).min(horizon),
    })
}

/// First time `t >= 0` at which a point moving as `p + v t` enters the disc
/// of `radius` centred at `c` (the nest, or a camera's range around food).
/// A point already inside gives `Some(0.0)` whatever its velocity.
pub fn point_enters_disc(p: Vec2, v: Vec2, c: Vec2, radius: f64) -> Option<f64> {
    if (p - c).norm_squared() <= radius * radius {
        return Some(0.0);
    }
    disc_contact(p, v, c, Vec2::zeros(), radius)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn head_on_discs_meet_when_gap_closes() {
        let t = disc_contact(
            Vec2::new(0.0, 0.0),
            Vec2::new(0.1, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(-0.1, 0.0),
            0.2,
        )
        .unwrap();
        assert!((t - 4.0).abs() < 1e-12, "{t}");
    }

    #[test]
    fn overlapping_discs_report_only_when_approaching() {
        let p1 = Vec2::new(0.0, 0.0);
        let p2 = Vec2::new(0.1, 0.0);
        assert_eq!(
            disc_contact(p1, Vec2::new(0.1, 0.0), p2, Vec2::zeros(), 0.2),
            Some(0.0)
        );
        assert_eq!(
            disc_contact(p1, Vec2::new(-0.1, 0.0), p2, Vec2::zeros(), 0.2),
            None
        );
    }

    #[test]
    fn passing_discs_miss() {
        let t = disc_contact(
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(5.0, 1.0),
            Vec2::zeros(),
            0.5,
        );
        assert_eq!(t, None);
    }

    #[test]
    fn wall_contact_is_linear() {
        // Centre at x = 1, radius 0.1, moving left at 0.1 m/s: touches x = 0 at t = 9.
        let t = wall_contact(0, 4.0, 0.1, Vec2::new(1.0, 2.0), Vec2::new(-0.1, 0.0)).unwrap();
        assert!((t - 9.0).abs() < 1e-12, "{t}");
        let t = wall_contact(1, 4.0, 0.1, Vec2::new(1.0, 2.0), Vec2::new(0.1, 0.05)).unwrap();
        assert!((t - 29.0).abs() < 1e-9, "{t}");
        let t = wall_contact(3, 4.0, 0.1, Vec2::new(1.0, 2.0), Vec2::new(0.0, 0.2)).unwrap();
        assert!((t - 9.5).abs() < 1e-12, "{t}");
        assert_eq!(
            wall_contact(2, 4.0, 0.1, Vec2::new(1.0, 2.0), Vec2::new(0.0, 0.2)),
            None
        );
    }

    #[test]
    fn point_enters_nest() {
        let t = point_enters_disc(
            Vec2::new(0.0, 2.0),
            Vec2::new(0.1, 0.0),
            Vec2::new(2.0, 2.0),
            0.75,
        )
        .unwrap();
        assert!((t - 12.5).abs() < 1e-12, "{t}");
        assert_eq!(
            point_enters_disc(
                Vec2::new(2.1, 2.0),
                Vec2::zeros(),
                Vec2::new(2.0, 2.0),
                0.75
            ),
            Some(0.0)
        );
    }

    /// The box about a ray holds the ray's capsule span, on random lines
    /// and on lines grazing the capsule (where rounding matters most), so
    /// pruning rays by it cannot change a prediction.
    #[test]
    fn ray_box_holds_the_capsule_span() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(14);
        let (s0, s1, radius) = (0.085, 0.185, 0.085);
        let (box_along, box_half) = ray_box(s0, s1, radius);
        let mut met = 0;
        for k in 0..200_000 {
            let u = nalgebra::Rotation2::new(rng.random_range(-3.2..3.2)) * Vec2::new(1.0, 0.0);
            let w = Vec2::new(rng.random_range(-0.6..0.6), rng.random_range(-0.6..0.6));
            let q = if k % 2 == 0 {
                Vec2::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0))
            } else {
                // A line tangent (to within 1e-12) to an end disc or to a
                // side of the slab, started a way back along itself.
                let end = if rng.random_bool(0.5) { s0 } else { s1 };
                let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                let dir = w.normalize();
                let off =
                    Vec2::new(-dir.y, dir.x) * side * (radius + rng.random_range(-1e-12..1e-12));
                let along = rng.random_range(0.0..1.0);
                let on_ray = u * (end + if k % 4 == 1 { 0.0 } else { along * (s1 - s0) });
                on_ray + off - w * rng.random_range(0.1..100.0)
            };
            let caps = capsule_span(q, w, u * s0, u * s1, radius);
            let bx = box_span(q, w, u, box_along, box_half);
            if let Some(c) = caps {
                met += 1;
                let b = bx.unwrap_or_else(|| panic!("box missed: q {q:?} w {w:?} u {u:?}"));
                assert!(b.start <= c.start && b.end >= c.end, "{b:?} vs {c:?}");
            }
        }
        assert!(met > 10_000, "only {met} lines met a capsule");
    }

    /// One of the four corners of the box `{x in along, |y| <= half}`, at
    /// random.
    fn box_corner(rng: &mut impl rand::Rng, along: (f64, f64), half: f64) -> Vec2 {
        let x = if rng.random_bool(0.5) {
            along.0
        } else {
            along.1
        };
        let y = if rng.random_bool(0.5) { half } else { -half };
        Vec2::new(x, y)
    }

    /// `box_entry` is where `box_span` along the x axis starts, on random
    /// lines, lines through the box's corners and along its sides, and
    /// still or axis-parallel motion.
    #[test]
    fn box_entry_is_the_box_span_start() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(22);
        let (along, half) = ray_box(0.085, 0.185, 0.085);
        let mut met = 0;
        for k in 0..200_000 {
            let mut w = Vec2::new(rng.random_range(-0.6..0.6), rng.random_range(-0.6..0.6));
            match k % 5 {
                1 => w.x = 0.0,
                2 => w.y = 0.0,
                3 => w = Vec2::zeros(),
                _ => {}
            }
            let q = if k % 2 == 0 {
                Vec2::new(rng.random_range(-0.6..0.6), rng.random_range(-0.6..0.6))
            } else {
                box_corner(&mut rng, along, half) - w * rng.random_range(0.0..10.0)
            };
            let want = box_span(q, w, Vec2::x(), along, half).map(|s| s.start);
            assert_eq!(box_entry(q, w, along, half), want, "q {q:?} w {w:?}");
            met += usize::from(want.is_some());
        }
        assert!(met > 10_000, "only {met} lines met the box");
    }

    /// `segment_meets_box` says what `box_entry` says of the same window:
    /// the segment from `a` to `b` meets the box exactly when the point
    /// moving as `a + (b - a) t` enters it by t = 1. On random segments
    /// and on segments passing within 1e-6 of the box's corners or ending
    /// there; only grazing segments and entries within 1e-9 of the
    /// window's end (rounding's to decide) are left out.
    #[test]
    fn segment_meets_box_is_box_entry_by_the_window_end() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(24);
        let (along, half) = ray_box(0.085, 0.185, 0.085);
        let (mut met, mut missed) = (0, 0);
        for k in 0..200_000 {
            let a = Vec2::new(rng.random_range(-0.6..0.6), rng.random_range(-0.6..0.6));
            let b = match k % 4 {
                0 => Vec2::new(rng.random_range(-0.6..0.6), rng.random_range(-0.6..0.6)),
                1 => a,
                _ => {
                    let corner = box_corner(&mut rng, along, half);
                    let off =
                        Vec2::new(rng.random_range(-1e-6..1e-6), rng.random_range(-1e-6..1e-6));
                    // By the corner, or on past it by up to its own length.
                    a + (corner + off - a) * rng.random_range(0.999..2.0)
                }
            };
            let want = box_entry(a, b - a, along, half);
            let got = segment_meets_box(a, b, along, half);
            // Grazing lines (in the box for under 1e-9) and entries at the
            // window's end are rounding's to decide.
            let span = box_span(a, b - a, Vec2::x(), along, half);
            if span.is_some_and(|s| s.end - s.start < 1e-9 || (s.start - 1.0).abs() < 1e-9) {
                continue;
            }
            assert_eq!(got, want.is_some_and(|t| t <= 1.0), "a {a:?} b {b:?}");
            met += usize::from(got);
            missed += usize::from(!got);
        }
        assert!(
            met > 10_000 && missed > 10_000,
            "{met} met, {missed} missed"
        );
    }

    /// The ring's front box holds every front ray's box, whatever the
    /// heading: on random lines and on lines grazing a ray box's corners
    /// and sides (to within 1e-12), the front box is entered no later and
    /// left no earlier, so gating the rays by it cannot change a prediction.
    #[test]
    fn the_front_box_holds_every_ray_box() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
        let (s0, s1, radius) = (0.085, 0.185, 0.085);
        let dirs: Vec<Vec2> = (0..10)
            .map(|k| crate::heading::unit((-67.5 + 15.0 * k as f64).to_radians()))
            .collect();
        let (along, half) = rays_bounding_box(&dirs, s0, s1, radius);
        let (ray_along, ray_half) = ray_box(s0, s1, radius);
        let mut met = 0;
        for k in 0..200_000 {
            let rot = nalgebra::Rotation2::new(rng.random_range(-3.2..3.2));
            let w = Vec2::new(rng.random_range(-0.6..0.6), rng.random_range(-0.6..0.6));
            let ray = rot * dirs[rng.random_range(0..dirs.len())];
            let q = if k % 2 == 0 {
                Vec2::new(rng.random_range(-0.6..0.6), rng.random_range(-0.6..0.6))
            } else {
                // Through a corner of the ray's box, or along its side.
                let n = Vec2::new(-ray.y, ray.x);
                let end = if rng.random_bool(0.5) {
                    ray_along.0
                } else {
                    ray_along.1
                };
                let side = if rng.random_bool(0.5) {
                    ray_half
                } else {
                    -ray_half
                };
                let at = ray * end + n * side * (1.0 + rng.random_range(-1e-12..1e-12));
                let w = if k % 4 == 1 { ray * w.norm() } else { w };
                at - w * rng.random_range(0.1..100.0)
            };
            let Some(b) = box_span(q, w, ray, ray_along, ray_half) else {
                continue;
            };
            met += 1;
            let f = box_span(q, w, rot * Vec2::x(), along, half)
                .unwrap_or_else(|| panic!("front box missed: q {q:?} w {w:?} ray {ray:?}"));
            assert!(f.start <= b.start && f.end >= b.end, "{f:?} vs {b:?}");
        }
        assert!(met > 10_000, "only {met} lines met a ray box");
    }

    /// The entry gate never drops what the exact queries would find, and
    /// never puts an entry later than they do: on random lines and on
    /// lines grazing the disc to within 1e-12 (where rounding matters).
    #[test]
    fn the_entry_gate_bounds_the_exact_queries() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(20);
        let (mut entered, mut grazing) = (0, 0);
        for k in 0..200_000 {
            let radius = rng.random_range(0.05..1.0);
            let v = Vec2::new(rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3));
            let c = Vec2::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
            let p = if k % 2 == 0 || v == Vec2::zeros() {
                Vec2::new(rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0))
            } else {
                let dir = v.normalize();
                let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                let off = Vec2::new(-dir.y, dir.x)
                    * side
                    * radius
                    * (1.0 + rng.random_range(-1e-12..1e-12));
                grazing += 1;
                c + off - v * rng.random_range(0.1..100.0)
            };
            let gate = entry_lower_bound(p, v, c, radius);
            let exact = [
                point_enters_disc(p, v, c, radius),
                disc_contact(p, v, c, Vec2::zeros(), radius),
                disc_span(p, v, c, radius).and_then(|s| (s.end > 0.0).then_some(s.start.max(0.0))),
            ];
            for t in exact.into_iter().flatten() {
                entered += 1;
                let lower = gate
                    .unwrap_or_else(|| panic!("gate dropped p {p:?} v {v:?} c {c:?} r {radius}"));
                assert!(lower <= t, "bound {lower} above entry {t}");
            }
        }
        assert!(
            entered > 20_000 && grazing > 50_000,
            "{entered} entries, {grazing} grazing"
        );
    }

    /// The all-in gate never drops a span `all_in_disc_span` finds and is
    /// never after its start: on 200,000 random bodies of four ground
    /// points (the foot-bot's layout, at any heading) moving at random,
    /// half of them with a point grazing the disc to within 1e-12.
    #[test]
    fn the_all_in_gate_bounds_the_span() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
        let ground = [
            (0.063, 0.0116),
            (-0.063, 0.0116),
            (-0.063, -0.0116),
            (0.063, -0.0116),
        ];
        let (mut found, mut grazing) = (0, 0);
        for k in 0..200_000 {
            let radius = rng.random_range(0.3..1.0);
            let c = Vec2::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
            let v = Vec2::new(rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3));
            let rot = nalgebra::Rotation2::new(rng.random_range(-4.0..4.0));
            let mut centre =
                c + Vec2::new(rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0));
            let offsets: Vec<Vec2> = ground.iter().map(|&(x, y)| rot * Vec2::new(x, y)).collect();
            if k % 2 == 1 && v != Vec2::zeros() {
                // Point 0 passes the disc's edge within 1e-12, somewhere
                // along the line ahead.
                let dir = v.normalize();
                let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                let off = Vec2::new(-dir.y, dir.x)
                    * side
                    * radius
                    * (1.0 + rng.random_range(-1e-12..1e-12));
                centre = c + off - offsets[0] - v * rng.random_range(0.1..100.0);
                grazing += 1;
            }
            let points: Vec<Vec2> = offsets.iter().map(|o| centre + o).collect();
            let gate = all_in_disc_lower_bound(&points, v, c, radius);
            if let Some(span) = all_in_disc_span(&points, v, c, radius) {
                found += 1;
                let lower = gate.unwrap_or_else(|| {
                    panic!("gate dropped {points:?} v {v:?} c {c:?} r {radius}")
                });
                assert!(
                    lower <= span.start,
                    "bound {lower} above start {}",
                    span.start
                );
            }
        }
        assert!(
            found > 10_000 && grazing > 50_000,
            "{found} spans, {grazing} grazing"
        );
    }
}
