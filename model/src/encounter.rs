//! Expected avoidances per second, from kinetic-theory encounter rates.
//!
//! Two discs sense each other at centre distance d = 2r + g, so a robot
//! sweeps a band of width 2d. Against a robot moving at the same speed in
//! an independent uniform direction the mean relative speed is 4v/pi;
//! against a standing one it is v. Positions are taken uniform over the
//! area robot centres can reach, except where the nest makes that false:
//! robots stand on the nest's rim (they stop as their centre crosses it),
//! so robots leaving through the rim and robots arriving at it meet the
//! standing crowd there; only on their first trip do robots leave from the
//! start lattice, spread over the nest's inside.

use crate::geometry::TravelLaws;
use kernel::Config;

#[derive(Clone, Debug)]
pub struct Encounters {
    /// Encounter rate of one pair of mobile robots (1/s); each encounter
    /// is two avoidances.
    pub mobile_pair: f64,
    /// Encounter rate of one pair of robots both on their way out across
    /// the nest (1/s): the same kinetic rate over the nest's area.
    pub nest_pair: f64,
    /// Rate at which one searcher meets one given standing robot (1/s).
    pub search_standing: f64,
    /// Avoidances of one robot leaving the start lattice, per standing robot.
    pub exit_start: f64,
    /// Share of rim departures that head inwards, across the nest.
    inwards: f64,
    /// Standing robots per metre of rim, per standing robot (1 / 2 pi R).
    rim_density: f64,
    /// Band width 2d (m) and the sideways gain of one side-step (m).
    width: f64,
    side_step: f64,
    n_total: f64,
}

impl Encounters {
    pub fn new(cfg: &Config, laws: &TravelLaws) -> Self {
        let width = 2.0 * cfg.sensing_reach();
        let v = cfg.robot_speed;
        let nest_area = std::f64::consts::PI * cfg.nest_radius * cfg.nest_radius;
        let rim = std::f64::consts::TAU * cfg.nest_radius;
        Self {
            mobile_pair: width * 4.0 * v / std::f64::consts::PI / laws.robot_area,
            nest_pair: width * 4.0 * v / std::f64::consts::PI / nest_area,
            search_standing: width * v / laws.robot_area,
            exit_start: width * laws.exit_path_start / nest_area,
            inwards: 1.0 - laws.exit_rim.p[0],
            rim_density: 1.0 / rim,
            width,
            side_step: cfg.robot_speed * cfg.side_step_time,
            n_total: cfg.n_robots as f64,
        }
    }

    /// Avoidances per second among `mobile` robots, of which `searching`
    /// search and `exiting` of those are still crossing the nest on their
    /// way out, with `standing` robots in the nest. Every trip starts and
    /// ends at the nest, so movers are not uniform: the exiting ones are
    /// taken uniform over the nest's disc, the others over the arena (and
    /// the two groups do not meet). E[M (M - 1)] is taken as
    /// M^2 (1 - 1/N_T), its value when M is binomial over the N_T robots.
    /// The exiting robots' encounters with the standing crowd are those of
    /// [`Encounters::per_rim_departure`].
    pub fn rate(&self, mobile: f64, searching: f64, exiting: f64, standing: f64) -> f64 {
        let pairs = |m: f64| m * m * (1.0 - 1.0 / self.n_total);
        let roaming = (mobile - exiting).max(0.0);
        self.mobile_pair * pairs(roaming)
            + self.nest_pair * pairs(exiting)
            + self.search_standing * (searching - exiting).max(0.0) * standing
    }

    /// The standing crowd on the rim as hard rods (a Tonks gas): `n` robots
    /// at random on the circle of length C = 2 pi R, no two centres closer
    /// than d (they avoided each other while arriving), so the gaps between
    /// cores of length d are exponential with mean mu = (C - n d) / n. A
    /// crossing is blocked where some standing robot is within d of its
    /// path: each robot blocks its core plus half of each gap, up to d/2 a
    /// side. Returns the blocked fraction b and the length-biased mean
    /// length E[L^2] / E[L] of a blocked run (the run an arrival lands on).
    fn rim_crowd(&self, standing: f64) -> (f64, f64) {
        let n = standing.max(0.0);
        if n <= 0.0 {
            return (0.0, 0.0);
        }
        let rim = 1.0 / self.rim_density;
        let core = 0.5 * self.width;
        let mu = ((rim - n * core) / n).max(1e-9);
        let closed = -(-core / mu).exp_m1(); // P(gap < d): the next robot's band touches
        let covered = core + mu * closed; // E[core + min(gap, d)]
        let blocked = (n * covered / rim).min(1.0);
        // A run holds K robots, K geometric on 1, 2, ... with
        // P(K > k) = closed^k; it spans K cores, the K - 1 closed gaps inside
        // it (mean length g), and d/2 at each end: L = a K + c with
        // a = d + g, c = d - g.
        let q = (1.0 - closed).max(1e-9);
        let (k1, k2) = (1.0 / q, (2.0 - q) / (q * q)); // E[K], E[K^2]
        let inner_gap = if closed > 0.0 {
            (mu - core * (1.0 - closed) / closed).max(0.0)
        } else {
            0.0
        };
        let (a, c) = (core + inner_gap, core - inner_gap);
        let mean = a * k1 + c;
        let square = a * a * k2 + 2.0 * a * c * k1 + c * c;
        (blocked, square / mean.max(1e-12))
    }

    /// Avoidances of one robot arriving at the rim with `standing` robots on
    /// it: blocked with chance b, a robot side-steps along the blocked run,
    /// one avoidance per side-step of `v side_step_time`, until it clears
    /// an end of the run. Which end is set by the side of the first
    /// blocker's centre its path passes (the side-step takes the allowed
    /// heading nearest the goal, docs/model.md §4): a fair coin,
    /// independent of where the run ends, so from a uniform point of a run
    /// of length L it travels L/2 on average, and the run it lands on is
    /// length-biased.
    pub fn per_arrival(&self, standing: f64) -> f64 {
        let (blocked, run) = self.rim_crowd(standing);
        blocked * (1.0 + 0.5 * run / self.side_step)
    }

    /// The chance that a robot crossing the rim meets a standing robot
    /// within reach of its path.
    pub fn rim_blocked(&self, standing: f64) -> f64 {
        self.rim_crowd(standing).0
    }

    /// The chance that a robot leaving through the rim is sent back across
    /// the nest: blocked by a standing robot ahead, it takes a heading
    /// uniform among those pointing away from it (docs/model.md §4), which
    /// points inwards unless the impact angle alpha tilts the allowed half
    /// circle outwards: P(inwards) = 1 - |alpha| / pi, alpha = asin(beta)
    /// for a uniform impact parameter beta in [-1, 1], so
    /// E = 1 - (pi/2 - 1)/pi.
    pub fn rim_reflection(&self, standing: f64) -> f64 {
        let inwards = 1.0 - (std::f64::consts::FRAC_PI_2 - 1.0) / std::f64::consts::PI;
        self.rim_blocked(standing) * inwards
    }

    /// Avoidances of one robot leaving from the rim: those heading inwards
    /// reach the rim again across the nest, and every attempt to cross it is
    /// blocked with chance b; a blocked robot is sent back with chance c
    /// ([`Encounters::rim_reflection`]), so it makes 1/(1 - c) attempts.
    pub fn per_rim_departure(&self, standing: f64) -> f64 {
        let c = self.rim_reflection(standing);
        self.inwards * self.rim_blocked(standing) / (1.0 - c)
    }

    /// Avoidances of robots leaving the nest (`from_rim` and `from_start`
    /// of them) and arriving at it, with `standing` robots in the nest.
    pub fn at_nest(&self, from_rim: f64, from_start: f64, arriving: f64, standing: f64) -> f64 {
        self.per_rim_departure(standing) * from_rim
            + self.exit_start * from_start * standing
            + self.per_arrival(standing) * arriving
    }
}
