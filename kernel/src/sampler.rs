//! The Wait decision law: one Bernoulli(P_f) draw per control tick, sampled
//! without visiting the ticks one by one.
//!
//! A waiting robot draws at ticks `k = from, from + 1, ...` and leaves at the
//! first success. [`first_success`] finds that tick exactly by thinning:
//! within a window of ticks `[a, b]` where `bound(a, b) >= p(k)` for every
//! `k`, candidates are Bernoulli(`p_bar`) ticks found by geometric skipping,
//! and a candidate at tick `k` is kept with probability `p(k) / p_bar`. Each
//! tick is then a success with probability exactly `p(k)`, independently.
//! The geometric law is memoryless, so moving to the next window, or
//! discarding the prediction when an event changes `p` and calling again
//! from the next undrawn tick, leaves the law unchanged.
//!
//! The kernel itself uses the lazy form of the same thinning
//! ([`next_candidate`], [`accept`], driven as in [`first_success_lazy`]):
//! one bound `p_bar` valid for as long as the swarm stays in a "box" of
//! states (docs/model.md section 5), candidates drawn ahead with `p_bar`,
//! and each candidate accepted with probability `p(k) / p_bar` evaluated
//! only when its tick comes, from the swarm as it is then. An event that
//! changes `p` without leaving the box needs no new draw.

use rand::Rng;

/// Initial window length in ticks; windows double while no candidate falls
/// in them, so a long stretch of tiny `p` costs a logarithmic number of draws.
const FIRST_WINDOW: u64 = 64;

/// First tick in `[from, until)` whose Bernoulli(`p(k)`) draw succeeds.
///
/// `bound(a, b)` must be an upper bound of `p` on `[a, b]`; for the
/// kernel's policies `p` is non-decreasing between events, so the bound is
/// `p(b)`.
pub fn first_success<R: Rng + ?Sized>(
    rng: &mut R,
    from: u64,
    until: u64,
    p: impl Fn(u64) -> f64,
    bound: impl Fn(u64, u64) -> f64,
) -> Option<u64> {
    let mut a = from;
    let mut len = FIRST_WINDOW;
    while a < until {
        let b = a.saturating_add(len - 1).min(until - 1);
        let p_bar = bound(a, b).clamp(0.0, 1.0);
        if p_bar > 0.0 {
            let mut k = a;
            loop {
                let skip = geometric_failures(rng, p_bar);
                k = match k.checked_add(skip) {
                    Some(k) if k <= b => k,
                    _ => break,
                };
                let accept = p(k).clamp(0.0, 1.0) / p_bar;
                if accept >= 1.0 || rng.random::<f64>() < accept {
                    return Some(k);
                }
                k += 1;
                if k > b {
                    break;
                }
            }
        }
        a = b + 1;
        len = len.saturating_mul(2);
    }
    None
}

/// The first candidate tick in `[from, until)` of Bernoulli(`p_bar`)
/// thinning: `from` plus a geometric number of failures. `None` when it
/// falls at or after `until`, or when `p_bar` is 0.
pub fn next_candidate<R: Rng + ?Sized>(
    rng: &mut R,
    from: u64,
    until: u64,
    p_bar: f64,
) -> Option<u64> {
    // NaN or non-positive bounds give no candidate.
    if p_bar.is_nan() || p_bar <= 0.0 || from >= until {
        return None;
    }
    let skip = geometric_failures(rng, p_bar.min(1.0));
    from.checked_add(skip).filter(|&k| k < until)
}

/// Whether a candidate drawn with bound `p_bar` is kept when the per-tick
/// probability at its tick is `p` (`p <= p_bar`): with probability
/// `p / p_bar`, no draw when that is 1 or more.
pub fn accept<R: Rng + ?Sized>(rng: &mut R, p: f64, p_bar: f64) -> bool {
    let a = p.clamp(0.0, 1.0) / p_bar;
    a >= 1.0 || rng.random::<f64>() < a
}

/// First success in `[from, until)` by lazy thinning against one bound
/// `p_bar >= p(k)`, exactly as the kernel drives [`next_candidate`] and
/// [`accept`] (`p` is called once per candidate, in tick order, so it may
/// depend on what happened before that tick). For tests.
pub fn first_success_lazy<R: Rng + ?Sized>(
    rng: &mut R,
    from: u64,
    until: u64,
    p_bar: f64,
    mut p: impl FnMut(u64) -> f64,
) -> Option<u64> {
    let mut from = from;
    while let Some(k) = next_candidate(rng, from, until, p_bar) {
        if accept(rng, p(k), p_bar) {
            return Some(k);
        }
        from = k + 1;
    }
    None
}

/// Failures before the first success of Bernoulli(`p`) trials, `0 < p <= 1`,
/// by inversion: `floor(ln U / ln(1 - p))` with U uniform on (0, 1].
///
/// Written here rather than taken from `rand_distr::Geometric`, whose
/// constructor never returns for `p` below about 1e-16 (it squares
/// `1 - p`, which rounds to 1, until it drops under 1/2) - and P_f that
/// small is common at the foot of the response curves.
pub fn geometric_failures<R: Rng + ?Sized>(rng: &mut R, p: f64) -> u64 {
    if p >= 1.0 {
        return 0;
    }
    let u = 1.0 - rng.random::<f64>(); // (0, 1]
    let g = (u.ln() / (-p).ln_1p()).floor();
    if g >= u64::MAX as f64 {
        u64::MAX
    } else {
        g as u64
    }
}

/// The reference law: one draw per tick, visited one by one. Used by tests
/// and as executable documentation of what [`first_success`] reproduces.
pub fn first_success_naive<R: Rng + ?Sized>(
    rng: &mut R,
    from: u64,
    until: u64,
    p: impl Fn(u64) -> f64,
) -> Option<u64> {
    (from..until).find(|&k| rng.random::<f64>() < p(k))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{stream, Purpose};

    #[test]
    fn certain_success_is_immediate() {
        let mut r = stream(1, 0, Purpose::Decision);
        assert_eq!(first_success(&mut r, 5, 100, |_| 1.0, |_, _| 1.0), Some(5));
    }

    #[test]
    fn zero_probability_never_succeeds() {
        let mut r = stream(1, 0, Purpose::Decision);
        assert_eq!(first_success(&mut r, 0, 100_000, |_| 0.0, |_, _| 0.0), None);
    }

    #[test]
    fn tiny_probabilities_terminate() {
        let mut r = stream(3, 0, Purpose::Decision);
        for p in [1e-300, 1e-17, 1e-12] {
            assert_eq!(first_success(&mut r, 0, 12_000, |_| p, |_, _| p), None);
        }
        assert!(geometric_failures(&mut r, 1e-300) > 1 << 60);
    }

    #[test]
    fn geometric_mean_matches() {
        // E[failures] = (1 - p) / p; 20,000 draws, tolerance 5 standard errors.
        let mut r = stream(4, 0, Purpose::Decision);
        for p in [0.5, 0.1, 0.01] {
            let n = 20_000;
            let mean: f64 = (0..n)
                .map(|_| geometric_failures(&mut r, p) as f64)
                .sum::<f64>()
                / n as f64;
            let expect = (1.0 - p) / p;
            let se = ((1.0 - p).sqrt() / p) / (n as f64).sqrt();
            assert!(
                (mean - expect).abs() < 5.0 * se,
                "p {p}: {mean} vs {expect}"
            );
        }
    }

    #[test]
    fn success_lies_where_p_is_positive() {
        let mut r = stream(2, 0, Purpose::Decision);
        let p = |k: u64| if k >= 500 { 0.2 } else { 0.0 };
        for _ in 0..200 {
            let k = first_success(&mut r, 0, 10_000, p, |_, b| p(b)).unwrap();
            assert!(k >= 500);
        }
    }
}
