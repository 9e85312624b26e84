//! Expected avoidances per second, from kinetic-theory encounter rates.
//!
//! Two discs sense each other at centre distance d = 2r + g, so a robot
//! sweeps a band of width 2d. Against a robot moving at the same speed in
//! an independent uniform direction the mean relative speed is 4v/pi;
//! against a standing one it is v. Positions are taken uniform over the
//! area robot centres can reach, except where the nest makes that false:
//! robots stand on the nest's rim, so a robot leaving the nest crosses the
//! waiting crowd, and a robot arriving meets the robots on the rim.

use crate::geometry::TravelLaws;
use kernel::Config;

#[derive(Clone, Debug)]
pub struct Encounters {
    /// Encounter rate of one pair of mobile robots (1/s); each encounter
    /// is two avoidances.
    pub mobile_pair: f64,
    /// Rate at which one searcher meets one given standing robot (1/s).
    pub search_standing: f64,
    /// Avoidances of one robot leaving the nest, per standing robot, from
    /// the rim and from the start lattice.
    pub exit_rim: f64,
    pub exit_start: f64,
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
            search_standing: width * v / laws.robot_area,
            exit_rim: width * laws.exit_path_rim / nest_area,
            exit_start: width * laws.exit_path_start / nest_area,
            rim_density: 1.0 / rim,
            width,
            side_step: cfg.robot_speed * cfg.side_step_time,
            n_total: cfg.n_robots as f64,
        }
    }

    /// Avoidances per second among `mobile` robots, of which `searching`
    /// roam, with `standing` robots in the nest. E[M (M - 1)] is taken as
    /// M^2 (1 - 1/N_T), its value when M is binomial over the N_T robots.
    pub fn rate(&self, mobile: f64, searching: f64, standing: f64) -> f64 {
        let pairs = mobile * mobile * (1.0 - 1.0 / self.n_total);
        self.mobile_pair * pairs + self.search_standing * searching * standing
    }

    /// Avoidances of one robot arriving at the rim with `standing` robots on
    /// it. The standing robots block stretches of width 2d of the rim,
    /// placed at random (a Boolean model of rate rho = N_s / 2 pi R): the
    /// arrival is blocked with chance b = 1 - exp(-2 d rho), and a blocked
    /// robot side-steps along the blocked run, one avoidance per side-step
    /// of `v side_step_time`, until it clears the run's nearer end. Covered
    /// runs have mean length l = (exp(2 d rho) - 1) / rho; taking them
    /// exponential, the length-biased distance to the nearer end is l / 2.
    pub fn per_arrival(&self, standing: f64) -> f64 {
        let rho = standing * self.rim_density;
        if rho <= 0.0 {
            return 0.0;
        }
        let x = self.width * rho;
        let blocked = -(-x).exp_m1();
        let run = x.exp_m1() / rho;
        blocked * (1.0 + 0.5 * run / self.side_step)
    }

    /// Avoidances of robots leaving the nest (`from_rim` and `from_start`
    /// of them) and arriving at it, with `standing` robots in the nest.
    pub fn at_nest(&self, from_rim: f64, from_start: f64, arriving: f64, standing: f64) -> f64 {
        (self.exit_rim * from_rim + self.exit_start * from_start) * standing
            + self.per_arrival(standing) * arriving
    }
}
