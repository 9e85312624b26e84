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
//!
//! Where departures do come together (a T3 window that lowers RTSM's
//! threshold frees most of the waiting robots in one tick), the robots
//! that leave the rim in one tick with the same item nearest in view race
//! for it from the same start: [`same_tick_win`] and
//! [`ViewField::same_target`]
//! (docs/model.md §13.2, "Same-tick races").

use kernel::Config;

/// [`ViewField::same_target`] samples item fields until this many have an item in
/// view of both robots (its standard error is at most 0.5 / sqrt(pairs),
/// 0.011), or until it has sampled `SAME_TARGET_MAX_TRIALS` fields.
const SAME_TARGET_PAIRS: usize = 2000;
const SAME_TARGET_MAX_TRIALS: usize = 100_000;

/// The items two robots standing on the rim can see, for [`ViewField::same_target`]:
/// the Poisson field of a density by distance d from the nest centre (per
/// m^2, the layout's), taken constant over each of 200 rings out to the
/// farthest point either robot sees, inside the square the robot centres
/// reach; the robots at the rim's standing radius `spot`.
#[derive(Clone, Debug, Default)]
pub struct ViewField {
    /// Expected items within each ring, cumulated.
    cumulative: Vec<f64>,
    ring: f64,
    half: f64,
    spot: f64,
    camera: f64,
    /// The smallest bearing between two robots a body apart on the rim.
    min_bearing: f64,
}

impl ViewField {
    pub fn new(cfg: &Config, spot: f64, density: impl Fn(f64) -> f64) -> Self {
        const RINGS: usize = 200;
        let ring = (spot + cfg.camera_range) / RINGS as f64;
        let cumulative = (0..RINGS)
            .scan(0.0, |acc, k| {
                let area = std::f64::consts::PI * ring * ring * (2 * k + 1) as f64;
                *acc += density((k as f64 + 0.5) * ring) * area;
                Some(*acc)
            })
            .collect();
        Self {
            cumulative,
            ring,
            half: crate::harvest::square_half(cfg),
            spot,
            camera: cfg.camera_range,
            min_bearing: 2.0 * (cfg.robot_radius / spot.max(1e-9)).min(1.0).asin(),
        }
    }

    /// The chance that two robots standing on the rim, each with an item
    /// in view, make for the same one: each makes for its nearest item in
    /// camera range (`kernel::prediction`, Search), so they share it when
    /// one item is the nearest of both; the second robot at a bearing from
    /// the first uniform over those a body apart. Sampled with a fixed seed
    /// (an item's ring by its share of the expected count, its place
    /// uniform in the ring, those outside the square dropped), so the
    /// model stays a pure function of its config.
    pub fn same_target(&self) -> f64 {
        let (mut pairs, mut same) = (0usize, 0usize);
        self.sample(|nearest| {
            let [Some(a), Some(b)] = nearest else {
                return false;
            };
            same += usize::from(a == b);
            pairs += 1;
            true
        });
        if pairs == 0 {
            0.0
        } else {
            same as f64 / pairs as f64
        }
    }

    /// Given that the first robot makes for an item in view: the chance
    /// that the second makes for the same one, and that it makes for
    /// another (sampled as [`Self::same_target`]). The finite version's
    /// chases (`finite`, `Options::chases`) read it: a robot that leaves
    /// while another is on its way to an item it saw from the rim has that
    /// item in view more often than a departure at large, since the item
    /// is known to be there.
    pub fn beside_a_target(&self) -> (f64, f64) {
        let (mut looks, mut same, mut other) = (0usize, 0usize, 0usize);
        self.sample(|nearest| {
            let [Some(a), b] = nearest else {
                return false;
            };
            looks += 1;
            same += usize::from(b == Some(a));
            other += usize::from(b.is_some_and(|b| b != a));
            true
        });
        if looks == 0 {
            (0.0, 0.0)
        } else {
            (same as f64 / looks as f64, other as f64 / looks as f64)
        }
    }

    /// Draws item fields and the second robot's bearing (fixed seed) and
    /// hands each draw's nearest items in view of the two robots to
    /// `counted`, until it has counted `SAME_TARGET_PAIRS` of them or
    /// `SAME_TARGET_MAX_TRIALS` fields are drawn.
    fn sample(&self, mut counted: impl FnMut([Option<usize>; 2]) -> bool) {
        use rand::{Rng, SeedableRng};
        use rand_distr::{Distribution, Poisson};
        let Some(&total) = self.cumulative.last() else {
            return;
        };
        let Ok(count) = Poisson::new(total) else {
            return;
        };
        let (ring, spot, half) = (self.ring, self.spot, self.half);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x5a4e_7a26);
        let mut pairs = 0usize;
        let mut items = Vec::new();
        for _ in 0..SAME_TARGET_MAX_TRIALS {
            if pairs >= SAME_TARGET_PAIRS {
                break;
            }
            items.clear();
            for _ in 0..count.sample(&mut rng) as usize {
                let u = rng.random::<f64>() * total;
                let k = self
                    .cumulative
                    .partition_point(|c| *c < u)
                    .min(self.cumulative.len() - 1);
                let (r0, r1) = (k as f64 * ring, (k + 1) as f64 * ring);
                let r = (r0 * r0 + rng.random::<f64>() * (r1 * r1 - r0 * r0)).sqrt();
                let phi = rng.random_range(0.0..std::f64::consts::TAU);
                let (x, y) = (r * phi.cos(), r * phi.sin());
                if x.abs() <= half && y.abs() <= half {
                    items.push((x, y));
                }
            }
            let tau = std::f64::consts::TAU;
            let bearing = rng.random_range(self.min_bearing..tau - self.min_bearing);
            let robots = [(spot, 0.0), (spot * bearing.cos(), spot * bearing.sin())];
            let nearest = robots.map(|(px, py)| {
                items
                    .iter()
                    .enumerate()
                    .map(|(k, (x, y))| (k, (x - px).hypot(y - py)))
                    .filter(|(_, r)| *r <= self.camera)
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .map(|(k, _)| k)
            });
            pairs += usize::from(counted(nearest));
        }
    }
}

/// The chance that a robot wins the race with the `rivals` others that
/// left the rim in its tick, each making for its item with chance `s`
/// (an item in view, and the same nearest one): they all set off at once,
/// so among the `1 + M` that make for it each wins with chance 1 / (1 + M),
/// and for M ~ Binomial(rivals, s), E[1 / (1 + M)] = (1 - (1 - s)^(n+1)) /
/// ((n + 1) s) with n = rivals.
pub fn same_tick_win(rivals: usize, s: f64) -> f64 {
    let (n, s) = (rivals as f64 + 1.0, s.min(1.0));
    if s <= 1e-12 || rivals == 0 {
        return 1.0;
    }
    (1.0 - (1.0 - s).powf(n)) / (n * s)
}

/// The same for a Poisson number of rivals making for the item, of mean
/// `mu` (the rate equations' departures are expected values): E[1 / (1 +
/// M)] = (1 - e^-mu) / mu.
pub fn same_tick_win_poisson(mu: f64) -> f64 {
    if mu <= 1e-12 {
        return 1.0;
    }
    -(-mu).exp_m1() / mu
}

/// When (ticks into its capture) a robot loses a same-tick race: when the
/// winner touches the item, the sooner of its own capture `capture` and
/// the winner's, an independent draw from the same in-view captures
/// (`captures`: (ticks, probability)). At least one tick.
pub fn same_tick_loss_after(capture: usize, captures: &[(usize, f64)]) -> usize {
    let total: f64 = captures.iter().map(|c| c.1).sum();
    if total <= 0.0 {
        return capture.max(1);
    }
    let mean: f64 = captures
        .iter()
        .map(|&(c, p)| p * c.min(capture) as f64)
        .sum::<f64>()
        / total;
    (mean.round() as usize).max(1)
}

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
    fn same_tick_races_are_won_by_one_of_those_that_make_for_the_item() {
        // Statistic: the share of sampled races won (M ~ Binomial(n, s)
        // rivals make for the item, the winner uniform among the 1 + M),
        // within four standard errors of the formula, over 200,000 races;
        // and the Poisson form's limit of many rivals each unlikely.
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for (n, s) in [(1usize, 0.5f64), (6, 0.2), (20, 0.05)] {
            let draws = 200_000;
            let won = (0..draws)
                .filter(|_| {
                    let m = (0..n).filter(|_| rng.random::<f64>() < s).count();
                    rng.random_range(0..=m) == 0
                })
                .count();
            let p = same_tick_win(n, s);
            let share = won as f64 / draws as f64;
            let se = (p * (1.0 - p) / draws as f64).sqrt();
            assert!((share - p).abs() < 4.0 * se, "{n} {s}: {share} vs {p}");
        }
        assert_eq!(same_tick_win(0, 0.3), 1.0);
        assert!((same_tick_win(100_000, 2e-5) - same_tick_win_poisson(2.0)).abs() < 1e-4);
        assert_eq!(same_tick_win_poisson(0.0), 1.0);
        // The loser loses when the sooner of the two arrives.
        assert_eq!(same_tick_loss_after(10, &[(4, 0.5), (20, 0.5)]), 7);
        assert_eq!(same_tick_loss_after(0, &[(4, 1.0)]), 1);
    }

    #[test]
    fn two_robots_share_their_nearest_item_less_often_where_items_are_dense() {
        // Uniform items: where they are dense each robot's nearest is
        // close to it, and two robots a body or more apart rarely share
        // it; where they are sparse, one item is often the only one in
        // view of both.
        let cfg = Config::default();
        let spot = cfg.nest_radius - 0.06;
        let keep_out = cfg.nest_radius + cfg.food_radius;
        let field = |rho: f64| move |d: f64| if d > keep_out { rho } else { 0.0 };
        let q = |rho: f64| ViewField::new(&cfg, spot, field(rho)).same_target();
        let (sparse, dense) = (q(0.3), q(30.0));
        assert!(sparse > 0.2 && sparse < 1.0, "{sparse}");
        assert!(dense < 0.5 * sparse, "{dense} vs {sparse}");
        assert_eq!(q(0.0), 0.0);
        assert_eq!(ViewField::default().same_target(), 0.0);
        // A pure function of its inputs (fixed seed).
        assert_eq!(sparse, q(0.3));
    }

    #[test]
    fn beside_a_target_is_the_same_target_read_from_one_side() {
        // Given that the first robot has an item in view, the second makes
        // for the same one (s1), another (s2) or none: s1 / (s1 + s2) is
        // the chance that both make for one item given both have one,
        // `same_target`, drawn on other fields (each within 0.011 standard
        // error: four of them both ways, 0.06).
        let cfg = Config::default();
        let spot = cfg.nest_radius - 0.06;
        let keep_out = cfg.nest_radius + cfg.food_radius;
        for rho in [0.3, 3.0, 30.0] {
            let field = ViewField::new(
                &cfg,
                spot,
                move |d: f64| if d > keep_out { rho } else { 0.0 },
            );
            let (s1, s2) = field.beside_a_target();
            assert!(s1 > 0.0 && s2 >= 0.0 && s1 + s2 <= 1.0, "{rho}: {s1} {s2}");
            let q = field.same_target();
            assert!((s1 / (s1 + s2) - q).abs() < 0.06, "{rho}: {s1} {s2} vs {q}");
        }
        assert_eq!(ViewField::default().beside_a_target(), (0.0, 0.0));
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
