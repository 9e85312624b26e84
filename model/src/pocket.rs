//! One arrival in a pocket of the rim crowd, followed with the controller's
//! own rules: how fast a trapped robot avoids.
//!
//! Two robots stand on the rim (radius R) with centres s apart, s < 2d, so
//! no path between them is clear. An arrival heads for the nest centre
//! between them. It is followed exactly, segment by segment, with the rules
//! of docs/model.md §4 and the kernel's heading functions
//! (`kernel::heading::{allowed, nearest}`): a contact (centres d apart and
//! closing) is an avoidance and a side-step of `side_step_time` along the
//! allowed heading nearest the goal, given every neighbour within d +
//! awareness; then straight at the goal again; no allowed heading, or a
//! second turn within `min_turn_interval`, stands it still for
//! `deadlock_retry`. It is free when its centre crosses the rim.
//!
//! This is geometry, not a sample: the motion is deterministic, so each
//! (s, offset) is one exact trajectory. `encounter` averages the
//! avoidance rate of the trapped ones over the pockets' widths.

use kernel::geometry::Vec2;
use kernel::heading::{allowed, nearest, unit};
use kernel::Config;

/// The controller's parameters that shape a bounce.
#[derive(Clone, Copy, Debug)]
pub struct Rules {
    pub reach: f64,
    pub aware: f64,
    pub margin: f64,
    pub speed: f64,
    pub side_step_time: f64,
    pub deadlock_retry: f64,
    pub min_turn_interval: f64,
    pub nest_radius: f64,
}

impl Rules {
    pub fn new(cfg: &Config) -> Self {
        Self {
            reach: cfg.sensing_reach(),
            aware: cfg.sensing_reach() + cfg.obstacle_awareness,
            margin: cfg.heading_margin,
            speed: cfg.robot_speed,
            side_step_time: cfg.side_step_time,
            deadlock_retry: cfg.deadlock_retry,
            min_turn_interval: cfg.min_turn_interval,
            nest_radius: cfg.nest_radius,
        }
    }
}

/// What became of one arrival.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounce {
    /// It crossed the rim before the horizon.
    pub escaped: bool,
    /// Avoidances, and seconds from the first contact to the rim or the
    /// horizon.
    pub avoidances: u32,
    pub seconds: f64,
}

/// Time until `p + v t` comes within `d` of `c` while closing in on it:
/// 0 if it already is and closing, `None` if it never does.
fn contact(p: Vec2, v: Vec2, c: Vec2, d: f64) -> Option<f64> {
    let w = p - c;
    let b = w.dot(&v);
    if b >= 0.0 {
        return None;
    }
    let cc = w.dot(&w) - d * d;
    if cc <= 0.0 {
        return Some(0.0);
    }
    let a = v.dot(&v);
    let disc = b * b - a * cc;
    (disc >= 0.0).then(|| (-b - disc.sqrt()) / a)
}

#[derive(Clone, Copy)]
enum Mode {
    Cruise,
    SideStep(f64),
    Stalled(f64),
}

/// Follows an arrival aimed at the nest centre at lateral offset `x` from
/// the pocket's middle (|x| < s/2), between two robots standing on the rim
/// `s` apart, for at most `horizon` seconds after its first contact.
pub fn bounce(rules: &Rules, s: f64, x: f64, horizon: f64) -> Bounce {
    let r = rules.nest_radius;
    // Flankers at +-phi from the top of the rim, chord s apart.
    let phi = (0.5 * s / r).asin();
    let flank = [
        Vec2::new(-r * phi.sin(), r * phi.cos()),
        Vec2::new(r * phi.sin(), r * phi.cos()),
    ];
    let angle = std::f64::consts::FRAC_PI_2 - (x / r).asin();
    let mut p = Vec2::new(angle.cos(), angle.sin()) * (r + 2.0 * rules.aware);
    let goal_velocity = |p: Vec2| -p * (rules.speed / p.norm());
    let (mut v, mut mode) = (goal_velocity(p), Mode::Cruise);
    let (mut t, mut first, mut last_turn) = (0.0, None::<f64>, f64::NEG_INFINITY);
    let mut avoidances = 0;
    let end = |t: f64, first: Option<f64>| first.is_some_and(|f| t - f >= horizon);
    for _ in 0..100_000 {
        if end(t, first) {
            break;
        }
        // The next thing to happen: a contact, the rim, or the end of a manoeuvre.
        let touch = flank
            .iter()
            .filter_map(|c| contact(p, v, *c, rules.reach))
            .fold(f64::INFINITY, f64::min);
        let rim = if v.norm() > 0.0 {
            contact(p, v, Vec2::zeros(), r).unwrap_or(f64::INFINITY)
        } else {
            f64::INFINITY
        };
        let until = match mode {
            Mode::Cruise => f64::INFINITY,
            Mode::SideStep(u) | Mode::Stalled(u) => u - t,
        };
        let step = touch.min(rim).min(until);
        if !step.is_finite() {
            break; // standing still for good: counted as trapped
        }
        p += v * step;
        t += step;
        if rim <= step && rim < touch {
            return Bounce {
                escaped: true,
                avoidances,
                seconds: first.map_or(0.0, |f| t - f),
            };
        }
        let turn = if touch <= step {
            avoidances += 1;
            first.get_or_insert(t);
            true
        } else {
            match mode {
                Mode::SideStep(_) => {
                    mode = Mode::Cruise;
                    v = goal_velocity(p);
                    false
                }
                Mode::Stalled(_) => true, // a retry: a new heading, no avoidance
                Mode::Cruise => false,
            }
        };
        if turn {
            let normals: Vec<Vec2> = flank
                .iter()
                .map(|c| p - c)
                .filter(|w| w.norm() <= rules.aware + 1e-9)
                .map(|w| w / w.norm())
                .collect();
            let boxed_in = t - last_turn < rules.min_turn_interval;
            last_turn = t;
            let goal = (-p.y).atan2(-p.x);
            match nearest(allowed(&normals, rules.margin), goal).filter(|_| !boxed_in) {
                Some(h) => {
                    v = unit(h) * rules.speed;
                    mode = Mode::SideStep(t + rules.side_step_time);
                }
                None => {
                    v = Vec2::zeros();
                    mode = Mode::Stalled(t + rules.deadlock_retry);
                }
            }
        }
    }
    Bounce {
        escaped: false,
        avoidances,
        seconds: first.map_or(0.0, |f| t - f),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contact_times_are_exact() {
        let (p, v) = (Vec2::new(0.0, 1.0), Vec2::new(0.0, -0.1));
        let t = contact(p, v, Vec2::zeros(), 0.2).unwrap();
        assert!((t - 8.0).abs() < 1e-12);
        assert_eq!(contact(p, -v, Vec2::zeros(), 0.2), None);
        assert_eq!(
            contact(Vec2::new(0.0, 0.1), v, Vec2::zeros(), 0.2),
            Some(0.0)
        );
    }

    #[test]
    fn a_wide_gap_lets_the_arrival_in_untouched() {
        let rules = Rules::new(&Config::default());
        let b = bounce(&rules, 3.0 * rules.reach, 0.0, 60.0);
        assert!(b.escaped && b.avoidances == 0);
    }

    #[test]
    fn every_arrival_into_a_closed_pocket_is_trapped() {
        // Across the pocket and over its widths: no side-step carries it
        // past a neighbour's centre, so it bounces for the whole horizon.
        let rules = Rules::new(&Config::default());
        for i in 0..10 {
            let s = rules.reach * (1.0 + (i as f64 + 0.5) / 10.0);
            for j in 0..10 {
                let x = s * ((j as f64 + 0.5) / 10.0 - 0.5);
                let b = bounce(&rules, s, x, 60.0);
                assert!(!b.escaped && b.avoidances > 20, "s {s}, x {x}: {b:?}");
            }
        }
    }
}
