//! A loaded foot-bot threading the crowd that waits on the nest's rim,
//! run by the kernel's own controller (`kernel::scene::rim_arrival`): its
//! IR ring, its in-place turns onto the reference's heading grid, its
//! side-steps, its ground sensors. This is the foot-bot's `pocket`: the
//! contact robot's rules fit in a page of geometry, the foot-bot's do not,
//! so its arrivals are followed with the controller itself (docs/model.md
//! §13.2, "Threading the crowd"). Nothing is fitted: each number below is
//! an average over arrivals of the exact robot at crowds laid out as
//! arrivals lay them out.
//!
//! **The crowd.** Robots wait where they stopped, so the crowd is what
//! arrivals leave: a chain at fixed size n, each step removing a robot at
//! random (a departure) and adding the next arrival that gets in (from a
//! uniform bearing) where it stopped. The chain starts from hard rods of
//! the blocking reach (`encounter::blocking_reach`), the model's crowd
//! elsewhere, and runs 2n + 8 steps before it is measured.
//!
//! **The arrivals.** Each starts `START` beyond the rim heading for the
//! centre and is followed for `HORIZON`: one that is not in by then is
//! **held**, bouncing off the crowd until a neighbour leaves (the solver's
//! trapped pool). For those that get in: the time beyond driving straight
//! in, and the avoidances; for the held: avoidances per second.

use crate::encounter::blocking_reach;
use crate::geometry::arrival_depth;
use kernel::geometry::Vec2;
use kernel::scene::rim_arrival;
use kernel::Config;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::TAU;

/// Where arrivals start beyond the rim (m): past the rim band, so their
/// avoidances on the way in are counted.
const START: f64 = 0.3;
/// How long an arrival is followed (s); a static crowd either lets an
/// arrival in within seconds or not at all (over 99 % of those in by 60 s
/// were in by 20 s at paper-L4), so the split is not sensitive to it.
pub const HORIZON: f64 = 30.0;
/// Arrivals measured per crowd size.
const ARRIVALS: usize = 64;
/// Attempts per chain step before the crowd is left as it was (a jammed
/// rim lets nobody in).
const ATTEMPTS: usize = 8;
const SEED: u64 = 0x7468_7265_6164;

/// What arrivals meet at one crowd size.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AtCrowd {
    /// Share of arrivals held (not in within the horizon).
    pub held: f64,
    /// Mean seconds beyond the straight drive in, of those that got in.
    pub extra_s: f64,
    /// Mean avoidances of those that got in.
    pub avoidances: f64,
    /// Avoidances per second of the held ones.
    pub held_rate: f64,
}

/// The foot-bot's arrivals at every crowd size from 0 to `n_robots - 1`.
#[derive(Clone, Debug)]
pub struct Threading {
    pub by_crowd: Vec<AtCrowd>,
}

impl Threading {
    pub fn new(cfg: &Config) -> Self {
        let most = cfg.n_robots.saturating_sub(1);
        Self {
            by_crowd: (0..=most).map(|n| at_crowd(cfg, n)).collect(),
        }
    }

    /// Linear in the crowd size between the integers measured.
    pub fn at(&self, standing: f64) -> AtCrowd {
        let last = self.by_crowd.len() - 1;
        let u = standing.clamp(0.0, last as f64);
        let i = (u.floor() as usize).min(last.saturating_sub(1));
        let (a, b) = (self.by_crowd[i], self.by_crowd[(i + 1).min(last)]);
        let w = u - i as f64;
        let mix = |x: f64, y: f64| x * (1.0 - w) + y * w;
        AtCrowd {
            held: mix(a.held, b.held),
            extra_s: mix(a.extra_s, b.extra_s),
            avoidances: mix(a.avoidances, b.avoidances),
            held_rate: mix(a.held_rate, b.held_rate),
        }
    }
}

/// The ring robots wait on, and the point at `bearing` on a circle of
/// `radius` about the nest centre.
fn on_circle(cfg: &Config, radius: f64, bearing: f64) -> Vec2 {
    Vec2::from(cfg.nest_center()) + Vec2::new(bearing.cos(), bearing.sin()) * radius
}

/// `n` hard rods of length `d` at random on the waiting ring (shortened
/// if they do not fit).
fn rods(cfg: &Config, rng: &mut ChaCha8Rng, n: usize, ring: f64) -> Vec<Vec2> {
    let circumference = TAU * ring;
    let d = blocking_reach(cfg).min(0.95 * circumference / n.max(1) as f64);
    let free = circumference - n as f64 * d;
    let mut u: Vec<f64> = (0..n).map(|_| rng.random_range(0.0..free)).collect();
    u.sort_by(f64::total_cmp);
    let offset = rng.random_range(0.0..TAU);
    u.iter()
        .enumerate()
        .map(|(k, x)| on_circle(cfg, ring, offset + (x + k as f64 * d) / ring))
        .collect()
}

fn at_crowd(cfg: &Config, n: usize) -> AtCrowd {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED ^ n as u64);
    let depth = arrival_depth(cfg);
    let ring = cfg.nest_radius - depth;
    let straight = (START + depth) / cfg.robot_speed;
    let mut crowd = rods(cfg, &mut rng, n, ring);
    let burn_in = 2 * n + 8;
    let (mut tried, mut got_in, mut extra, mut avoided, mut held_avoided) = (0, 0, 0.0, 0.0, 0.0);
    let mut step = 0;
    // (A rim where every scene fails would never fill the count.)
    while (tried < ARRIVALS || step < burn_in) && step < burn_in + 8 * ARRIVALS {
        let measured = step >= burn_in;
        let left = (n > 0).then(|| crowd.swap_remove(rng.random_range(0..crowd.len())));
        let mut settled = false;
        for _ in 0..ATTEMPTS {
            let start = on_circle(cfg, cfg.nest_radius + START, rng.random_range(0.0..TAU));
            let seed = rng.random::<u64>();
            let Ok(a) = rim_arrival(cfg, &crowd, start, HORIZON, seed) else {
                continue;
            };
            if measured {
                tried += 1;
            }
            match a.in_nest_s {
                Some(t) => {
                    if measured {
                        got_in += 1;
                        extra += (t - straight).max(0.0);
                        avoided += a.avoidances as f64;
                    }
                    if n > 0 {
                        crowd.push(a.at);
                    }
                    settled = true;
                    break;
                }
                None if measured => held_avoided += a.avoidances as f64,
                None => {}
            }
            if measured && tried >= ARRIVALS {
                break;
            }
        }
        if let (false, Some(p)) = (settled, left) {
            crowd.push(p);
        }
        step += 1;
    }
    let held = tried - got_in;
    AtCrowd {
        held: held as f64 / tried.max(1) as f64,
        extra_s: if got_in > 0 {
            extra / got_in as f64
        } else {
            0.0
        },
        avoidances: if got_in > 0 {
            avoided / got_in as f64
        } else {
            0.0
        },
        held_rate: if held > 0 {
            held_avoided / (held as f64 * HORIZON)
        } else {
            0.0
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> Config {
        Config::from_json(include_str!("../../fixtures/paper-L4.json")).unwrap()
    }

    /// An empty rim holds nobody and costs nothing; a fuller one holds
    /// more of the arrivals (the chain's crowd, 64 arrivals each).
    #[test]
    fn a_fuller_rim_holds_more_arrivals() {
        let t = Threading::new(&paper());
        let empty = t.by_crowd[0];
        assert_eq!(empty.held, 0.0);
        assert_eq!(empty.avoidances, 0.0);
        assert!(empty.extra_s < 0.2, "{empty:?}");
        let (few, many) = (t.at(4.0), t.at(12.0));
        assert!(many.held > few.held + 0.2, "{few:?} {many:?}");
        assert!(many.held_rate > 0.3 && many.held_rate < 1.0, "{many:?}");
    }
}
