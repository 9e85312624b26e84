//! The swarm's steady state, from energy balance alone.
//!
//! Once F has settled near F_d it neither grows nor shrinks on average, so
//! the items credited per second pay for every cost per second. With D
//! trips started per second and a trip law that brings an item home with
//! chance s and keeps a robot out T seconds on average (Little's law: D T
//! robots are out), balance reads
//!
//! `D s E_item = c_robot (D T) + c_swarm + c_avoid A(D)`   (costs per second)
//!
//! where A is the avoidance rate of `encounter` at the occupancies D T_x.
//! This fixes the traffic (trips per second, searchers, standing robots)
//! that shapes the items' layout and the crowd at the rim, without
//! integrating the equations: the self-consistent rates are solved for
//! here, once, and the full equations are integrated once with them.

use crate::encounter::Encounters;
use crate::trip::TripKernels;
use kernel::world::State;
use kernel::Config;

/// Bisection steps for D (the bracket shrinks 2^-60: far below f64 noise).
const BISECTION: usize = 60;

/// Stationary occupancies and flows.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Steady {
    /// Trips started per second.
    pub departures: f64,
    pub searching: f64,
    /// Searchers still crossing the nest on their way out.
    pub exiting: f64,
    pub mobile: f64,
    /// Robots standing in the nest: Wait and Deposit.
    pub standing: f64,
}

impl Steady {
    /// The steady state of trips with kernels `trip` (started from the rim,
    /// as every trip but a robot's first).
    pub fn new(cfg: &Config, enc: &Encounters, trip: &TripKernels) -> Self {
        let dt = cfg.control_period;
        let n = cfg.n_robots as f64;
        let time_in = |s: State| trip.occupancy[s.index()].iter().sum::<f64>() * dt;
        let mobile_time: f64 = State::ALL
            .iter()
            .filter(|s| s.is_mobile())
            .map(|s| time_in(*s))
            .sum();
        let search_time = time_in(State::Search);
        let exit_time = trip.exiting.iter().sum::<f64>() * dt;
        let trip_time = trip.mean_length() * dt;
        let at = |d: f64| Steady {
            departures: d,
            searching: d * search_time,
            exiting: d * exit_time,
            mobile: d * mobile_time,
            standing: n - d * mobile_time,
        };
        // Net energy per second at D trips per second: positive while the
        // trips bring more than they cost.
        let surplus = |d: f64| {
            let s = at(d);
            let avoid = enc.rate(s.mobile, s.searching, s.exiting, s.standing)
                + enc.at_nest(d, 0.0, d, s.standing);
            d * trip.success() * cfg.food_energy
                - cfg.robot_cost_per_step / dt * d * trip_time
                - cfg.swarm_cost_per_step / dt
                - cfg.avoidance_cost * avoid
        };
        // Every robot out all the time is the most the swarm can do.
        let most = n / trip_time.max(dt);
        if surplus(most) <= 0.0 {
            return at(most);
        }
        let (mut lo, mut hi) = (0.0, most);
        for _ in 0..BISECTION {
            let mid = 0.5 * (lo + hi);
            if surplus(mid) > 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        at(0.5 * (lo + hi))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::TravelLaws;
    use crate::solver::Feedback;
    use crate::trip::{Start, TripLegs};

    #[test]
    fn balance_holds_at_the_steady_state() {
        let cfg = Config::default();
        let laws = TravelLaws::new(&cfg);
        let enc = Encounters::new(&cfg, &laws);
        let legs = TripLegs::new(&cfg, &laws, Feedback::default());
        let trip = TripKernels::new(&legs, Start::Rim);
        let s = Steady::new(&cfg, &enc, &trip);
        let dt = cfg.control_period;
        let income = s.departures * trip.success() * cfg.food_energy;
        let avoid = enc.rate(s.mobile, s.searching, s.exiting, s.standing)
            + enc.at_nest(s.departures, 0.0, s.departures, s.standing);
        let cost = cfg.robot_cost_per_step / dt * s.departures * trip.mean_length() * dt
            + cfg.swarm_cost_per_step / dt
            + cfg.avoidance_cost * avoid;
        assert!((income - cost).abs() < 1e-9 * cost, "{income} vs {cost}");
        assert!(s.departures > 0.0 && s.standing > 0.0 && s.standing < 15.0);
    }
}
