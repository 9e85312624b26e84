//! Item competition: the chance that another robot takes the item a robot
//! is capturing before it gets there (docs/model.md §13.2, "Item
//! competition").
//!
//! The kernel's capturer drives to its item; whoever touches it first
//! grabs it, and every other robot heading for it goes back to Search with
//! the rest of its T2 (`kernel::controller`, `grab`). The item layout
//! (`harvest::Layout`) already gives the rate `lambda(d)` at which an item
//! at distance d from the nest centre is taken: by outward legs, roaming
//! searchers and departures that have it in view. Taking those takers as
//! a Poisson stream, independent of the capturer, a capturer that needs
//! `T` seconds to reach its item loses it exactly when some other robot
//! set off for it in the `T` seconds before its own arrival and gets there
//! first. For a taker that needs `T'`, the start times that beat it lie in
//! an interval of length `T` (from `-T'` to `T - T'`), whatever `T'`; so
//! the number of robots that beat it is Poisson with mean `lambda T`, and
//!
//! `P(lost) = 1 - exp(-lambda T)`,
//!
//! with the first of them arriving, given a loss, at the conditional mean
//! of a Poisson stream's first event in (0, T):
//! `1 / lambda - T exp(-lambda T) / (1 - exp(-lambda T))`.
//!
//! Nothing is fitted: lambda is the layout's, T the model's own capture
//! time. The stream is taken independent of the capturer's own departure,
//! which it is not where departures come in bursts (a rise of F frees
//! several waiting robots that see the same item at once); `analysis
//! legs` prints the kernel's losses beside the model's.

/// The outcome of a capture's race for its item.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Contest {
    /// The chance another robot takes the item first.
    pub lost: f64,
    /// Given a loss, the mean time from the capture's start to it (s).
    pub lost_after_s: f64,
}

impl Contest {
    /// A capture of `capture_s` seconds for an item taken at `take_rate`
    /// per second.
    pub fn new(take_rate: f64, capture_s: f64) -> Self {
        let x = take_rate * capture_s;
        if x.is_nan() || x <= 1e-12 {
            // The first loss of a slow stream is uniform over the capture.
            return Self {
                lost: x.max(0.0),
                lost_after_s: 0.5 * capture_s.max(0.0),
            };
        }
        let lost = -(-x).exp_m1();
        Self {
            lost,
            lost_after_s: (1.0 / take_rate - capture_s * (-x).exp() / lost).clamp(0.0, capture_s),
        }
    }

    /// The loss's time in whole ticks of `dt`, at least one (a capture
    /// lost in the tick it began still spent that tick in Capture).
    pub fn lost_after_ticks(&self, dt: f64) -> usize {
        ((self.lost_after_s / dt).round() as usize).max(1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_takers_no_loss() {
        let c = Contest::new(0.0, 4.0);
        assert_eq!(c.lost, 0.0);
        assert_eq!(c.lost_after_s, 2.0);
    }

    #[test]
    fn the_loss_is_poisson_and_its_time_inside_the_capture() {
        let c = Contest::new(0.1, 5.0);
        assert!((c.lost - (1.0 - (-0.5f64).exp())).abs() < 1e-15);
        // Slow stream: about half way; fast stream: early.
        assert!(c.lost_after_s > 2.0 && c.lost_after_s < 2.5, "{c:?}");
        let fast = Contest::new(10.0, 5.0);
        assert!((fast.lost_after_s - 0.1).abs() < 1e-9, "{fast:?}");
    }

    #[test]
    fn losses_agree_with_a_sampled_race() {
        // Takers set off as a Poisson stream of rate lambda and need T'
        // each, uniform in [0, 2T]; their arrivals are then a Poisson
        // stream of rate lambda too. The capturer sees the item at 0 (so
        // no taker arrived before: draws where one did are dropped) and
        // needs T; it loses when a taker arrives in (0, T). Statistic: the
        // share lost and the mean time of the first arrival, each within
        // four standard errors of the formula, over the kept draws.
        use rand::{Rng, SeedableRng};
        let (lambda, t) = (0.3, 3.0);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let (mut kept, mut times) = (0usize, Vec::new());
        for _ in 0..200_000 {
            let (mut first, mut seen) = (f64::INFINITY, true);
            let mut s = -2.0 * t;
            loop {
                s += -(1.0 - rng.random::<f64>()).ln() / lambda;
                if s >= t {
                    break;
                }
                let arrive = s + rng.random::<f64>() * 2.0 * t;
                if arrive <= 0.0 {
                    seen = false;
                } else if arrive < t {
                    first = first.min(arrive);
                }
            }
            if seen {
                kept += 1;
                if first.is_finite() {
                    times.push(first);
                }
            }
        }
        let c = Contest::new(lambda, t);
        let share = times.len() as f64 / kept as f64;
        let se = (c.lost * (1.0 - c.lost) / kept as f64).sqrt();
        assert!(
            (share - c.lost).abs() < 4.0 * se,
            "{share} vs {c:?} (se {se}, {kept} kept)"
        );
        let mean = times.iter().sum::<f64>() / times.len() as f64;
        let var = times.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / times.len() as f64;
        let se = (var / times.len() as f64).sqrt();
        assert!(
            (mean - c.lost_after_s).abs() < 4.0 * se,
            "{mean} vs {c:?} (se {se})"
        );
    }
}
