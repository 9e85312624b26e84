//! The out-of-sample design (issue 16): the worlds the model is judged on,
//! none of which it was built on.
//!
//! Sixteen worlds are drawn once from a Latin hypercube with a fixed seed
//! ([`SEED`]) over the ranges, eight factors each: robot count
//! 5-30, arena side 2.5-6 m, nest radius 0.5-1.0 m, camera range from the
//! base's (the calibrated 0.5 m) to 1 m, T1, T2 and T3 each at 0.5x-2x
//! the base's (log-uniform), and F_d 10-30 items (the buffer kept F_d + 1
//! as in the paper). One factor is constrained: the nest must hold the
//! swarm at random placement, so the robot count is drawn over
//! [5, min(30, 0.30 (R / r)^2)], at most 30 % of the nest's area under
//! robots (the paper's nest is 19 % covered; random sequential placement
//! jams near 55 %). Two anchor worlds are added, built to make sure the
//! regimes the issue names are in the design: one where the swarm starves
//! (a large arena, few robots, a short search, a high F_d) and one where it
//! saturates (a small arena, robots that see far, a low F_d).
//! The statistical suite checks from the simulated ensembles that the
//! anchors do starve and saturate.
//!
//! Every other field is the base config's (`fixtures/paper-L4.json`).

use crate::validation::Comparison;
use kernel::Config;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

/// A world starves when the ensemble's mean F is below zero on at least
/// this share of the output times after 120 s, and saturates when it is
/// within one item of F_d, or above, on at least [`SATURATED_SHARE`].
pub const STARVING_SHARE: f64 = 0.25;
pub const SATURATED_SHARE: f64 = 0.90;

/// Where a world's ensemble sits ([`FoodShares::regime`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Regime {
    Starving,
    Saturated,
    Between,
}

/// What a world's regime is judged on: the shares of the output times
/// after 120 s at which the ensemble's mean F is below zero, and within one
/// item of F_d or above.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FoodShares {
    pub below_zero: f64,
    pub at_desired: f64,
}

impl FoodShares {
    pub fn of(c: &Comparison, desired_food: f64) -> Self {
        Self {
            below_zero: c.late_food_share(|f| f < 0.0),
            at_desired: c.late_food_share(|f| f >= desired_food - 1.0),
        }
    }

    pub fn regime(self) -> Regime {
        if self.below_zero >= STARVING_SHARE {
            Regime::Starving
        } else if self.at_desired >= SATURATED_SHARE {
            Regime::Saturated
        } else {
            Regime::Between
        }
    }
}

impl Regime {
    pub fn name(self) -> &'static str {
        match self {
            Regime::Starving => "starving",
            Regime::Saturated => "saturated",
            Regime::Between => "between",
        }
    }
}

/// The Latin hypercube's seed and size.
pub const SEED: u64 = 16;
pub const DRAWN: usize = 16;

/// Most of the nest's area the swarm may cover (see the module doc).
const MAX_NEST_COVER: f64 = 0.30;

/// One world's factors, as drawn.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Factors {
    pub n_robots: usize,
    pub arena_side: f64,
    pub nest_radius: f64,
    pub camera_range: f64,
    pub t1_steps: u64,
    pub t2_steps: u64,
    pub t3_steps: u64,
    pub desired_food: f64,
}

/// One world of the design.
#[derive(Clone, Debug, Serialize)]
pub struct World {
    /// `lhs-01` .. `lhs-16`, `starve`, `saturate`.
    pub name: String,
    pub factors: Factors,
    #[serde(skip)]
    pub cfg: Config,
}

/// The design on `base`: the sixteen drawn worlds, then the two anchors.
pub fn worlds(base: &Config) -> Vec<World> {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED);
    // One stratum per world and factor: column j is a permutation of the
    // strata, each point uniform inside its stratum.
    const FACTORS: usize = 8;
    let mut columns = [[0.0; DRAWN]; FACTORS];
    for column in &mut columns {
        let mut strata: Vec<usize> = (0..DRAWN).collect();
        strata.shuffle(&mut rng);
        for (u, s) in column.iter_mut().zip(strata) {
            *u = (s as f64 + rng.random::<f64>()) / DRAWN as f64;
        }
    }
    let mut out: Vec<World> = (0..DRAWN)
        .map(|i| {
            let u: Vec<f64> = columns.iter().map(|c| c[i]).collect();
            let nest_radius = round_to(0.5 + 0.5 * u[2], 0.01);
            let n_max = max_robots(nest_radius, base.robot_radius);
            let factors = Factors {
                n_robots: (5.0 + u[0] * (n_max - 5) as f64).round() as usize,
                arena_side: round_to(2.5 + 3.5 * u[1], 0.01),
                nest_radius,
                camera_range: round_to(base.camera_range + (1.0 - base.camera_range) * u[3], 0.01),
                t1_steps: scaled(base.t1_steps, u[4]),
                t2_steps: scaled(base.t2_steps, u[5]),
                t3_steps: scaled(base.t3_steps, u[6]),
                desired_food: (10.0 + 20.0 * u[7]).round(),
            };
            world(base, format!("lhs-{:02}", i + 1), factors)
        })
        .collect();
    let starve = Factors {
        n_robots: 5,
        arena_side: 6.0,
        nest_radius: 0.5,
        camera_range: base.camera_range,
        t1_steps: base.t1_steps,
        t2_steps: base.t2_steps / 2,
        t3_steps: base.t3_steps,
        desired_food: 30.0,
    };
    let saturate = Factors {
        n_robots: 8,
        arena_side: 2.5,
        nest_radius: 0.5,
        camera_range: 1.0,
        t1_steps: base.t1_steps / 2,
        t2_steps: base.t2_steps,
        t3_steps: base.t3_steps,
        desired_food: 10.0,
    };
    out.push(world(base, "starve".into(), starve));
    out.push(world(base, "saturate".into(), saturate));
    out
}

/// The largest swarm a nest of radius `nest_radius` holds (module doc).
pub fn max_robots(nest_radius: f64, robot_radius: f64) -> usize {
    ((MAX_NEST_COVER * (nest_radius / robot_radius).powi(2)).floor() as usize).min(30)
}

fn world(base: &Config, name: String, f: Factors) -> World {
    let mut cfg = base.clone();
    cfg.n_robots = f.n_robots;
    cfg.arena_side = f.arena_side;
    cfg.nest_radius = f.nest_radius;
    cfg.camera_range = f.camera_range;
    cfg.t1_steps = f.t1_steps;
    cfg.t2_steps = f.t2_steps;
    cfg.t3_steps = f.t3_steps;
    cfg.buffer_food = f.desired_food + (base.buffer_food - base.desired_food);
    cfg.desired_food = f.desired_food;
    World {
        name,
        factors: f,
        cfg,
    }
}

/// `steps` scaled by 2^(2u - 1), in 0.5x-2x, log-uniform in u.
fn scaled(steps: u64, u: f64) -> u64 {
    ((steps as f64 * 2f64.powf(2.0 * u - 1.0)).round() as u64).max(1)
}

fn round_to(x: f64, step: f64) -> f64 {
    (x / step).round() * step
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_design_covers_the_ranges_and_every_world_is_valid() {
        let base = Config::default();
        let ws = worlds(&base);
        assert_eq!(ws.len(), DRAWN + 2);
        for w in &ws {
            w.cfg
                .validate()
                .unwrap_or_else(|e| panic!("{}: {e}", w.name));
            let f = &w.factors;
            assert!((5..=30).contains(&f.n_robots), "{}", w.name);
            assert!(f.n_robots <= max_robots(f.nest_radius, base.robot_radius));
            assert!((2.5..=6.0).contains(&f.arena_side));
            assert!((0.5..=1.0).contains(&f.nest_radius));
            assert!((base.camera_range..=1.0).contains(&f.camera_range));
            assert!((10.0..=30.0).contains(&f.desired_food));
            for (steps, b) in [
                (f.t1_steps, base.t1_steps),
                (f.t2_steps, base.t2_steps),
                (f.t3_steps, base.t3_steps),
            ] {
                let r = steps as f64 / b as f64;
                assert!((0.49..=2.01).contains(&r), "{}: {r}", w.name);
            }
        }
        // A Latin hypercube: every factor has one drawn world in each of
        // its 16 strata (checked on the unconstrained factors).
        let strata = |x: fn(&Factors) -> f64, lo: f64, hi: f64| {
            let mut hit = [false; DRAWN];
            for w in &ws[..DRAWN] {
                let s = ((x(&w.factors) - lo) / (hi - lo) * DRAWN as f64).floor() as usize;
                hit[s.min(DRAWN - 1)] = true;
            }
            hit.iter().filter(|h| **h).count()
        };
        // Rounding to 0.01 may move a point across a stratum edge.
        assert!(strata(|f| f.arena_side, 2.5, 6.0) >= DRAWN - 2);
        assert!(strata(|f| f.nest_radius, 0.5, 1.0) >= DRAWN - 2);
        // Drawn once: the same worlds every time.
        let again = worlds(&base);
        assert!(ws.iter().zip(&again).all(|(a, b)| a.factors == b.factors));
    }
}
