//! Which headings a robot may take after sensing obstacles.
//!
//! Two rules, one per sensing model (docs/model.md section 4).
//!
//! The IR ring (sensing "ir", the reference's rule): a heading is free when
//! it is at least `margin` away from every lit sensor's direction. The
//! forbidden set is a union of arcs, so the free set ([`FreeSet`]) is a
//! union of disjoint arcs, possibly empty (a deadlock).
//!
//! The contact robot (sensing "contact"): each obstacle in contact (a robot within sensing reach, a wall being
//! touched) forbids every heading that does not move away from it: heading
//! `u` is allowed when `u . n >= sin(margin)` for the obstacle's outward unit
//! normal `n`. Each constraint is an arc of half-width `pi/2 - margin` around
//! `n`; arcs shorter than a half circle intersect in a single arc or not at
//! all, so the allowed set is one [`Arc`] or empty (a deadlock).
//!
//! Because a pair of robots that both obey their constraint has a
//! non-decreasing distance for as long as both keep their velocity (the
//! squared distance is a convex quadratic in time with non-negative slope at
//! the start), this is what keeps bodies apart without any stepping.

use crate::geometry::Vec2;
use smallvec::SmallVec;
use std::f64::consts::{PI, TAU};

/// A closed arc of headings `[lo, hi]` (radians, `hi - lo < 2 pi`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arc {
    pub lo: f64,
    pub hi: f64,
}

/// The set of allowed headings: the full circle, one arc, or nothing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Allowed {
    Any,
    Arc(Arc),
    None,
}

/// Wraps an angle into `[-pi, pi)`.
pub fn wrap(a: f64) -> f64 {
    let x = a + PI;
    // Already in [0, 2 pi): fmod would return x itself, exactly, for the
    // cost of a library call (most angles wrapped are within a turn).
    let w = if (0.0..TAU).contains(&x) {
        x
    } else {
        x.rem_euclid(TAU)
    } - PI;
    if w >= PI {
        w - TAU
    } else {
        w
    }
}

/// Intersects the allowed headings of every constraint normal.
pub fn allowed(normals: &[Vec2], margin: f64) -> Allowed {
    let half = PI / 2.0 - margin;
    let mut acc = Allowed::Any;
    for n in normals {
        let c = n.y.atan2(n.x);
        acc = match acc {
            Allowed::None => return Allowed::None,
            Allowed::Any => Allowed::Arc(Arc {
                lo: c - half,
                hi: c + half,
            }),
            Allowed::Arc(a) => {
                // Represent the new arc's centre nearest to the current arc's middle.
                let mid = 0.5 * (a.lo + a.hi);
                let c = mid + wrap(c - mid);
                let lo = a.lo.max(c - half);
                let hi = a.hi.min(c + half);
                if lo > hi {
                    Allowed::None
                } else {
                    Allowed::Arc(Arc { lo, hi })
                }
            }
        };
    }
    acc
}

/// A heading drawn uniformly from the allowed set, given `u` uniform in [0, 1).
pub fn uniform(allowed: Allowed, u: f64) -> Option<f64> {
    match allowed {
        Allowed::Any => Some(wrap(TAU * u)),
        Allowed::Arc(a) => Some(wrap(a.lo + (a.hi - a.lo) * u)),
        Allowed::None => None,
    }
}

/// The allowed heading nearest to `goal`: `goal` itself when allowed,
/// otherwise the nearer end of the arc (the lower end on an exact tie, so the
/// choice is a pure function of the geometry).
pub fn nearest(allowed: Allowed, goal: f64) -> Option<f64> {
    match allowed {
        Allowed::Any => Some(goal),
        Allowed::None => None,
        Allowed::Arc(a) => {
            let mid = 0.5 * (a.lo + a.hi);
            let g = mid + wrap(goal - mid);
            if g >= a.lo && g <= a.hi {
                return Some(wrap(g));
            }
            let d_lo = wrap(g - a.lo).abs();
            let d_hi = wrap(g - a.hi).abs();
            Some(wrap(if d_lo <= d_hi { a.lo } else { a.hi }))
        }
    }
}

/// The headings free of every lit sensor: the circle less the closed arcs
/// of half-width `margin` about each lit direction. Stored as disjoint open
/// arcs `(lo, hi)`, `lo` in `[-pi, pi)`, `hi - lo` in `(0, 2 pi]`, sorted by `lo`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FreeSet {
    arcs: Vec<(f64, f64)>,
}

impl FreeSet {
    /// The free headings for sensors lit in the directions `lit` (absolute,
    /// radians), each forbidding `margin` either side (`margin < pi`).
    pub fn new(lit: &[f64], margin: f64) -> Self {
        Self::without(lit.iter().map(|&d| (d, margin)))
    }

    /// The circle less the closed arcs `(centre, half_width)` (each half
    /// width in `[0, pi)`).
    pub fn without(bans: impl IntoIterator<Item = (f64, f64)>) -> Self {
        // Forbidden arcs as [start, end) on [0, 2 pi) + overhang, sorted.
        let mut bans: Vec<(f64, f64)> = bans
            .into_iter()
            .map(|(d, half)| {
                let s = (d - half).rem_euclid(TAU);
                (s, s + 2.0 * half)
            })
            .collect();
        if bans.is_empty() {
            return FreeSet {
                arcs: vec![(-PI, PI)],
            };
        }
        bans.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut merged: Vec<(f64, f64)> = Vec::with_capacity(bans.len());
        for (s, e) in bans {
            match merged.last_mut() {
                Some(last) if s <= last.1 => last.1 = last.1.max(e),
                _ => merged.push((s, e)),
            }
        }
        // Free arcs: the gaps between consecutive bans, and the gap from the
        // last ban round to the first. The last ban may run past 2 pi: its
        // overhang [0, over) is forbidden too and clips the early gaps.
        let last_end = merged.last().expect("non-empty").1;
        let over = last_end - TAU;
        let mut arcs = Vec::with_capacity(merged.len());
        let mut gap = |lo: f64, hi: f64| {
            if hi > lo {
                let w = wrap(lo);
                arcs.push((w, w + (hi - lo)));
            }
        };
        for k in 0..merged.len() - 1 {
            gap(merged[k].1.max(over), merged[k + 1].0);
        }
        gap(last_end, merged[0].0 + TAU);
        arcs.sort_by(|a, b| a.0.total_cmp(&b.0));
        FreeSet { arcs }
    }

    /// The first span of `t` in `[0, horizon]` during which a heading
    /// turning as `h0 + omega t` (`omega != 0`) is in the set.
    pub fn first_span(&self, h0: f64, omega: f64, horizon: f64) -> Option<(f64, f64)> {
        let rate = omega.abs();
        // For each arc: the angle to turn to enter it (0 if inside) and to leave it.
        let through = |&(lo, hi): &(f64, f64)| {
            let width = hi - lo;
            let into = (h0 - lo).rem_euclid(TAU);
            if into <= width {
                let left = if omega > 0.0 { width - into } else { into };
                (0.0, left)
            } else if omega > 0.0 {
                let gap = (lo - h0).rem_euclid(TAU);
                (gap, gap + width)
            } else {
                let gap = (h0 - hi).rem_euclid(TAU);
                (gap, gap + width)
            }
        };
        let (enter, leave) = self
            .arcs
            .iter()
            .map(through)
            .min_by(|a, b| a.0.total_cmp(&b.0))?;
        let start = enter / rate;
        (start <= horizon).then(|| (start, (leave / rate).min(horizon)))
    }

    /// No free heading: a deadlock.
    pub fn is_empty(&self) -> bool {
        self.arcs.is_empty()
    }

    /// The free arcs, `(lo, hi)` with `lo` in `[-pi, pi)`.
    pub fn arcs(&self) -> &[(f64, f64)] {
        &self.arcs
    }

    /// Whether heading `h` is free (boundaries included).
    pub fn contains(&self, h: f64) -> bool {
        self.arcs
            .iter()
            .any(|&(lo, hi)| (h - lo).rem_euclid(TAU) <= hi - lo)
    }

    /// A heading uniform over the free set, given `u` uniform in [0, 1).
    pub fn uniform(&self, u: f64) -> Option<f64> {
        let total: f64 = self.arcs.iter().map(|&(lo, hi)| hi - lo).sum();
        let mut x = u * total;
        for &(lo, hi) in &self.arcs {
            if x < hi - lo {
                return Some(wrap(lo + x));
            }
            x -= hi - lo;
        }
        self.arcs.last().map(|&(_, hi)| wrap(hi))
    }

    /// The free heading nearest `goal`: `goal` itself if free, otherwise the
    /// nearest end of a free arc (the one first in arc order on a tie, so
    /// the choice is a pure function of the geometry).
    pub fn nearest(&self, goal: f64) -> Option<f64> {
        if self.contains(goal) {
            return Some(wrap(goal));
        }
        let mut best: Option<(f64, f64)> = None;
        for &(lo, hi) in &self.arcs {
            for end in [lo, hi] {
                let d = wrap(goal - end).abs();
                if best.is_none_or(|(bd, _)| d < bd) {
                    best = Some((d, wrap(end)));
                }
            }
        }
        best.map(|(_, h)| h)
    }
}

/// The reference controller's free headings on its grid, bit for bit.
///
/// The reference picks a new heading among relative headings `k pi / K`
/// (`k` from -K to K - 1; K = 72 for its 2.5 degree grid), keeping those
/// at least `margin` from every lit sensor. Sensor and grid headings come
/// from different sums of floating-point multiples of pi, so a pair that
/// is exactly `margin` apart in real numbers is decided by rounding: with
/// the reference's constants 18 of the 48 such pairs count as too close.
/// That knife edge moves the avoidance count by a tenth (docs/model.md
/// section 4), so the test is evaluated here with the reference's own
/// expressions (its `CCI_FootBotProximitySensor` angles, `WrapPi` and
/// `ToRadians`), tabulated once per (sensor, grid heading).
#[derive(Clone, Debug)]
pub struct ReferenceGrid {
    /// K: grid headings per half turn.
    k: i64,
    /// For each sensor, which grid headings (index `k + K`) it forbids, as
    /// a bit set (bit `j % 64` of word `j / 64`): a reading ORs the lit
    /// sensors' sets, a word at a time.
    forbidden: Vec<Vec<u64>>,
}

/// The free grid headings of one reading ([`ReferenceGrid::free`]), in
/// grid order. A manoeuvre counts them and then takes the k-th, so the
/// free set is read by its bits (popcount, lowest set bit) rather than
/// heading by heading: 144 headings are three words.
#[derive(Clone, Debug)]
pub struct FreeHeadings {
    /// Free grid indices not yet given, as bits; words before `word` are
    /// spent.
    free: SmallVec<[u64; 8]>,
    word: usize,
    k: i64,
}

impl FreeHeadings {
    fn heading(&self, j: usize) -> f64 {
        (j as i64 - self.k) as f64 * PI / self.k as f64
    }
}

impl Iterator for FreeHeadings {
    type Item = f64;

    fn next(&mut self) -> Option<f64> {
        while let Some(w) = self.free.get_mut(self.word) {
            if *w != 0 {
                let j = self.word * 64 + w.trailing_zeros() as usize;
                *w &= *w - 1;
                return Some(self.heading(j));
            }
            self.word += 1;
        }
        None
    }

    fn count(self) -> usize {
        let rest = self.free.get(self.word..).unwrap_or_default();
        rest.iter().map(|w| w.count_ones() as usize).sum()
    }

    fn nth(&mut self, mut n: usize) -> Option<f64> {
        while let Some(w) = self.free.get_mut(self.word) {
            let ones = w.count_ones() as usize;
            if n < ones {
                for _ in 0..n {
                    *w &= *w - 1;
                }
                return self.next();
            }
            n -= ones;
            *w = 0;
            self.word += 1;
        }
        None
    }
}

/// The reference's `WrapPi`: subtract or add 2 pi until in [-pi, pi].
fn reference_wrap_pi(mut f: f64) -> f64 {
    let two_pi = 2.0 * PI;
    while f > PI {
        f -= two_pi;
    }
    while f < -PI {
        f += two_pi;
    }
    f
}

impl ReferenceGrid {
    /// The grid for `sensors` sensors (the first half a spacing off the
    /// heading), a step of `step_deg` and a free margin of `margin_deg`.
    pub fn new(sensors: usize, step_deg: f64, margin_deg: f64) -> Self {
        let k = (180.0 / step_deg).round() as i64;
        // CCI_FootBotProximitySensor: SPACING = pi / 12 (24 sensors),
        // START = SPACING / 2, angle i = START + i SPACING, normalised.
        let spacing = PI / (sensors as f64 / 2.0);
        let start = spacing * 0.5;
        let span = PI - (-PI);
        let margin = margin_deg * (PI / 180.0);
        let forbidden = (0..sensors)
            .map(|i| {
                let mut a = start + i as f64 * spacing;
                while a > PI {
                    a -= span;
                }
                while a < -PI {
                    a += span;
                }
                let mut bits = vec![0u64; (2 * k as usize).div_ceil(64)];
                for (j, h) in (-k..k).enumerate() {
                    let h = h as f64 * PI / k as f64;
                    if reference_wrap_pi(a - h).abs() < margin {
                        bits[j / 64] |= 1 << (j % 64);
                    }
                }
                bits
            })
            .collect();
        ReferenceGrid { k, forbidden }
    }

    /// The relative headings (radians, in grid order) left free by the
    /// lit sensors `lit` (sensor indices). Lazy and allocation-free: the
    /// ban is a few words on the stack (144 grid headings at 2.5 degrees),
    /// and a manoeuvre reads the free headings once or twice.
    pub fn free(&self, lit: impl IntoIterator<Item = usize>) -> FreeHeadings {
        let n = 2 * self.k as usize;
        let mut free: SmallVec<[u64; 8]> = smallvec::smallvec![!0u64; n.div_ceil(64)];
        for i in lit {
            for (b, f) in free.iter_mut().zip(&self.forbidden[i]) {
                *b &= !f;
            }
        }
        if !n.is_multiple_of(64) {
            // The last word's bits past the grid are no headings.
            *free.last_mut().expect("a grid has headings") &= (1u64 << (n % 64)) - 1;
        }
        FreeHeadings {
            free,
            word: 0,
            k: self.k,
        }
    }

    /// The reference's side-step choice: the free relative heading nearest
    /// the relative goal `goal`, the first in grid order on a tie.
    pub fn nearest(free: impl IntoIterator<Item = f64>, goal: f64) -> Option<f64> {
        let mut best: Option<(f64, f64)> = None;
        for h in free {
            let d = reference_wrap_pi(h - goal).abs();
            if best.is_none_or(|(bd, _)| d < bd - 1e-12) {
                best = Some((d, h));
            }
        }
        best.map(|(_, h)| h)
    }

    /// Half a grid step: the reference jitters a random-walk heading by up
    /// to this much either way.
    pub fn half_step(&self) -> f64 {
        0.5 * PI / self.k as f64
    }
}

/// Unit vector of a heading.
pub fn unit(heading: f64) -> Vec2 {
    Vec2::new(heading.cos(), heading.sin())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ok(h: f64, normals: &[Vec2], margin: f64) -> bool {
        normals
            .iter()
            .all(|n| unit(h).dot(n) >= margin.sin() - 1e-12)
    }

    #[test]
    fn single_constraint_is_a_half_circle_less_margins() {
        let n = [Vec2::new(1.0, 0.0)];
        match allowed(&n, 0.1) {
            Allowed::Arc(a) => {
                assert!((a.lo + PI / 2.0 - 0.1).abs() < 1e-12);
                assert!((a.hi - PI / 2.0 + 0.1).abs() < 1e-12);
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn opposite_constraints_deadlock() {
        let n = [Vec2::new(1.0, 0.0), Vec2::new(-1.0, 0.0)];
        assert_eq!(allowed(&n, 0.1), Allowed::None);
    }

    #[test]
    fn corner_leaves_a_quarter() {
        let n = [Vec2::new(1.0, 0.0), Vec2::new(0.0, 1.0)];
        let a = allowed(&n, 0.0);
        for k in 0..=100 {
            let h = uniform(a, k as f64 / 100.0).unwrap();
            assert!(ok(h, &n, 0.0), "{h}");
        }
    }

    #[test]
    fn arcs_across_the_branch_cut() {
        let n = [
            Vec2::new(-1.0, 0.01).normalize(),
            Vec2::new(-1.0, -0.01).normalize(),
        ];
        let a = allowed(&n, 0.05);
        for k in 0..=50 {
            let h = uniform(a, k as f64 / 50.0).unwrap();
            assert!(ok(h, &n, 0.05), "{h}");
        }
    }

    #[test]
    fn free_set_keeps_margin_from_every_lit_sensor() {
        let lit = [0.1, 0.3, 2.0, -2.9];
        let m = 75f64.to_radians();
        let f = FreeSet::new(&lit, m);
        for k in 0..720 {
            let h = -PI + k as f64 * TAU / 720.0;
            let far = lit.iter().all(|&d| wrap(h - d).abs() >= m - 1e-12);
            let strictly = lit.iter().all(|&d| wrap(h - d).abs() > m + 1e-9);
            assert!(!strictly || f.contains(h), "{h} should be free");
            if f.contains(h) {
                assert!(far, "{h} is too near a lit sensor");
            }
        }
        for k in 0..100 {
            let h = f.uniform(k as f64 / 100.0).unwrap();
            assert!(lit.iter().all(|&d| wrap(h - d).abs() >= m - 1e-9), "{h}");
        }
    }

    #[test]
    fn free_set_wraps_and_empties() {
        assert!(FreeSet::new(&[], 1.0).contains(3.0));
        // Three sensors 120 degrees apart with 75-degree margins cover the circle.
        let f = FreeSet::new(&[0.0, TAU / 3.0, -TAU / 3.0], 75f64.to_radians());
        assert!(f.is_empty());
        // One sensor just below pi: the free arc is around 0 and crosses no cut.
        let f = FreeSet::new(&[PI - 0.01], 1.0);
        assert_eq!(f.arcs().len(), 1);
        assert!(f.contains(0.0) && !f.contains(PI) && !f.contains(-PI + 0.5));
        // A sensor at 0: the free arc crosses the branch cut at pi.
        let f = FreeSet::new(&[0.0], 1.0);
        assert!(f.contains(PI) && f.contains(-PI + 0.2) && !f.contains(0.5));
        assert!((f.nearest(0.2).unwrap() - 1.0).abs() < 1e-12);
        assert!((f.nearest(-0.2).unwrap() + 1.0).abs() < 1e-12);
    }

    /// The free headings read by their bits are the grid headings no lit
    /// sensor forbids, in grid order, and `count` and `nth` agree with
    /// walking them one by one.
    #[test]
    fn free_headings_are_the_unforbidden_grid_in_order() {
        use rand::{Rng, SeedableRng};
        let grid = ReferenceGrid::new(24, 2.5, 75.0);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for _ in 0..2_000 {
            let lit: Vec<usize> = (0..24).filter(|_| rng.random_bool(0.15)).collect();
            let n = 2 * grid.k as usize;
            let want: Vec<f64> = (0..n)
                .filter(|&j| {
                    lit.iter()
                        .all(|&i| grid.forbidden[i][j / 64] & 1 << (j % 64) == 0)
                })
                .map(|j| (j as i64 - grid.k) as f64 * PI / grid.k as f64)
                .collect();
            let got: Vec<f64> = grid.free(lit.iter().copied()).collect();
            assert_eq!(got, want, "{lit:?}");
            assert_eq!(grid.free(lit.iter().copied()).count(), want.len());
            for (k, h) in want.iter().enumerate() {
                assert_eq!(grid.free(lit.iter().copied()).nth(k), Some(*h));
            }
            assert_eq!(grid.free(lit.iter().copied()).nth(want.len()), None);
        }
    }

    #[test]
    fn wrap_agrees_with_the_euclidean_remainder() {
        let old = |a: f64| {
            let w = (a + PI).rem_euclid(TAU) - PI;
            if w >= PI {
                w - TAU
            } else {
                w
            }
        };
        let mut a = -20.0;
        while a < 20.0 {
            for x in [a, -PI, PI, -PI - 1e-16, PI - 1e-16, TAU, -0.0, 0.0] {
                assert_eq!(wrap(x).to_bits(), old(x).to_bits(), "{x}");
            }
            a += 0.001_234_567;
        }
    }

    #[test]
    fn nearest_picks_goal_or_arc_end() {
        let n = [Vec2::new(1.0, 0.0)];
        let a = allowed(&n, 0.0);
        assert!((nearest(a, 0.3).unwrap() - 0.3).abs() < 1e-12);
        // Goal straight into the obstacle: tie, lower end.
        assert!((nearest(a, PI).unwrap() + PI / 2.0).abs() < 1e-12);
        assert!((nearest(a, 3.0).unwrap() - PI / 2.0).abs() < 1e-12);
    }
}
