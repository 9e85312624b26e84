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
//! At the rim a share p of the D arrivals per second is trapped between
//! two standing robots until one of the N_w waiting ones next to it leaves
//! (rate 2 D / N_w), so p D_rim N_w / (2 D) robots are trapped on average
//! (D_rim: the trips that end at the rim, not inside the nest), whatever
//! D: they are out (they pay) but not on a leg. Those back by the gap they
//! left through are left free here, unless their spot may be taken while
//! they are away (`Options::gap_fills`, the foot-bot's): then they are
//! held with their own share, which grows with the chance that one of the
//! arrivals that got in meanwhile (D_rim times their trips' mean length)
//! took it.
//! This fixes the traffic (trips per second, searchers, standing robots)
//! that shapes the items' layout and the crowd at the rim, without
//! integrating the equations: the self-consistent rates are solved for
//! here, once, and the full equations are integrated once with them.

use crate::encounter::Encounters;
use crate::threading::ReturnLag;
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
    /// Robots in Wait, and arrivals trapped at the rim.
    pub waiting: f64,
    pub trapped: f64,
    /// Trips per second that end at the rim at a point of the crowd, and
    /// by the gap they left through.
    pub rim_arrivals: f64,
    pub own_gap_arrivals: f64,
    /// The arrivals that get in at the rim while a robot that comes back
    /// by its own gap is away, on average.
    pub own_gap_lag: f64,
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
        // Trips that end at the rim (not those whose T2 ends inside the nest),
        // and of them those back by the gap they left through, and how long
        // those are away.
        let own_gap = trip.loaded_own_gap.iter().sum::<f64>();
        let at_rim = trip.loaded_at_rim.iter().sum::<f64>() - own_gap
            + trip.empty_at_rim.iter().sum::<f64>();
        let own_gap_trip = trip.own_gap_length() * dt;
        let at = |d: f64| {
            let mobile = d * mobile_time;
            let depositing = d * trip.success() * cfg.deposit_time;
            let free = (n - mobile - depositing).max(0.0);
            // N_w = free - p N_w at_rim / 2, p at the crowd N_w + depositing:
            // a contraction (p / 2 < 1), a few rounds converge. With the gap
            // filling meanwhile, own-gap returns are held too, with their
            // share p_own: - p_own N_w own_gap / 2. The arrivals that change
            // the crowd while one is away are the others and the freed (as
            // many as are held), not the own-gap returns (each fills its gap).
            let (mut waiting, mut lag) = (free, 0.0);
            for _ in 0..100 {
                let (standing, trapped) = (waiting + depositing, free - waiting);
                let p = enc.trapped_share(standing, trapped);
                let next = if enc.gap_fills() {
                    let p_own = enc.own_gap_held_share(standing, trapped, ReturnLag::Poisson(lag));
                    lag = d * (at_rim + p_own * own_gap) * own_gap_trip;
                    free / (1.0 + 0.5 * (p * at_rim + p_own * own_gap))
                } else {
                    free / (1.0 + 0.5 * p * at_rim)
                };
                let done = (next - waiting).abs() < 1e-12;
                waiting = next;
                if done {
                    break;
                }
            }
            Steady {
                departures: d,
                searching: d * search_time,
                exiting: d * exit_time,
                mobile,
                standing: waiting + depositing,
                waiting,
                trapped: free - waiting,
                rim_arrivals: d * at_rim,
                own_gap_arrivals: d * own_gap,
                own_gap_lag: lag,
            }
        };
        // Net energy per second at D trips per second: positive while the
        // trips bring more than they cost.
        let surplus = |d: f64| {
            let s = at(d);
            d * trip.success() * cfg.food_energy
                - cfg.robot_cost_per_step / dt * (n - s.waiting)
                - cfg.swarm_cost_per_step / dt
                - cfg.avoidance_cost * s.avoidances(enc)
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

    /// Avoidances per second in this state.
    pub fn avoidances(&self, enc: &Encounters) -> f64 {
        let d = self.departures;
        enc.rate(self.mobile, self.searching, self.exiting, self.standing)
            + enc.at_nest(
                (d, 0.0),
                (
                    self.rim_arrivals,
                    &[(self.own_gap_arrivals, ReturnLag::Poisson(self.own_gap_lag))],
                ),
                self.standing,
                self.trapped,
            )
            + enc.trapped_rate(self.standing) * self.trapped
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
        let legs = TripLegs::new(&cfg, &laws, &enc, Feedback::default());
        let trip = TripKernels::new(&legs, Start::Rim);
        let s = Steady::new(&cfg, &enc, &trip);
        let dt = cfg.control_period;
        let income = s.departures * trip.success() * cfg.food_energy;
        let cost = cfg.robot_cost_per_step / dt * (15.0 - s.waiting)
            + cfg.swarm_cost_per_step / dt
            + cfg.avoidance_cost * s.avoidances(&enc);
        assert!((income - cost).abs() < 1e-9 * cost, "{income} vs {cost}");
        assert!(s.departures > 0.0 && s.standing > 0.0 && s.standing < 15.0);
        // Every robot is somewhere: on a leg, depositing, trapped or waiting.
        let depositing = s.departures * trip.success() * cfg.deposit_time;
        assert!((s.mobile + depositing + s.trapped + s.waiting - 15.0).abs() < 1e-9);
        assert!(s.trapped > 0.0);
    }
}
