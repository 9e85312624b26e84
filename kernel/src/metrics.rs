//! The paper's measures, eqs. 9 to 11, and the per-tick series behind
//! Figs. 5 to 8 and the mean-field comparison. F(t) and the state counts are
//! sampled at every control tick t_k = k dt, k = 1..T, taking the value
//! after every event at that instant. Also the diagnostics the ARGoS
//! reference records per run (trips, time shares, rotation, where
//! avoidances happen), which the fidelity suite compares.

use crate::energy::Ledger;
use crate::world::{Robot, State};
use serde::{Deserialize, Serialize};

/// Width of the rim band, beyond the nest's edge, in which the reference
/// counts "rim" avoidances (0.75 to 1.0 m from the centre in the paper's nest).
pub const RIM_BAND: f64 = 0.25;

/// What a run did besides its measures, in the reference's terms
/// (docs/model.md section 10): every time is robot-seconds, exact (the
/// segments' own durations).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Diagnostics {
    /// Trips started (Wait -> Search), ended (back in the nest), and ended
    /// with a deposit; the summed duration of the ended ones.
    pub trips: u64,
    pub trips_ended: u64,
    pub trips_ok: u64,
    pub trip_time: f64,
    /// Time in each state (`State::ALL` order).
    pub state_time: [f64; 6],
    /// Time in the moving states (Search, Capture, Delivery, Return), and
    /// time rotating in place.
    pub moving_time: f64,
    pub rotating_time: f64,
    /// Avoidances by the avoiding robot's distance d from the nest centre:
    /// d < nest radius, within [`RIM_BAND`] beyond it, farther.
    pub avoid_in_nest: u64,
    pub avoid_rim: u64,
    pub avoid_outside: u64,
    /// Avoidances by the avoiding robot's state, and those of a standing
    /// (Wait, Deposit) robot.
    pub avoid_by_state: [u64; 6],
    pub avoid_vs_standing: u64,
    /// Bodies that touched (sensing "ir": the rays did not see it first).
    pub body_contacts: u64,
    /// Avoidances whose manoeuvre started the instant an in-place turn ended
    /// (the front cone lit on arrival at the new heading).
    pub avoid_after_turn: u64,
}

impl Diagnostics {
    /// Robot `r`'s current segment ends at `t`: its time goes to its state.
    pub fn close_segment(&mut self, r: &Robot, t: f64) {
        let dt = t - r.seg_t0;
        self.state_time[r.state.index()] += dt;
        if r.state.is_mobile() {
            self.moving_time += dt;
        }
        if r.omega != 0.0 {
            self.rotating_time += dt;
        }
    }

    /// One avoidance by a robot in `state`, `dist` from the nest centre.
    pub fn count_avoidance(&mut self, state: State, dist: f64, nest_r: f64, standing: bool) {
        if dist < nest_r {
            self.avoid_in_nest += 1;
        } else if dist < nest_r + RIM_BAND {
            self.avoid_rim += 1;
        } else {
            self.avoid_outside += 1;
        }
        self.avoid_by_state[state.index()] += 1;
        if standing {
            self.avoid_vs_standing += 1;
        }
    }

    /// Mean duration of an ended trip (s), 0 if none ended.
    pub fn mean_trip(&self) -> f64 {
        ratio(self.trip_time, self.trips_ended as f64)
    }

    /// Share of started trips that delivered an item.
    pub fn success(&self) -> f64 {
        ratio(self.trips_ok as f64, self.trips as f64)
    }

    /// Share of moving time spent rotating in place.
    pub fn rotating_share(&self) -> f64 {
        ratio(self.rotating_time, self.moving_time)
    }

    /// Share of all robot time spent in Wait.
    pub fn wait_share(&self) -> f64 {
        ratio(
            self.state_time[State::Wait.index()],
            self.state_time.iter().sum(),
        )
    }
}

fn ratio(a: f64, b: f64) -> f64 {
    if b > 0.0 {
        a / b
    } else {
        0.0
    }
}

/// Robots in each state, indexed like [`crate::world::State::ALL`].
pub type Occupancy = [u32; 6];

/// Per-tick F(t), cumulative avoidances per robot (m_v(t)) and the number
/// of robots in each state.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Series {
    pub food: Vec<f64>,
    pub m_v: Vec<f64>,
    pub occupancy: Vec<Occupancy>,
}

/// Accumulates eq. 9's sum tick by tick as the clock advances.
#[derive(Clone, Debug)]
pub struct TickSampler {
    next: u64,
    last: u64,
    dt: f64,
    desired: f64,
    n_robots: f64,
    deviation_sum: f64,
    series: Option<Series>,
}

impl TickSampler {
    pub fn new(mission_steps: u64, dt: f64, desired: f64, n_robots: usize, series: bool) -> Self {
        Self {
            next: 1,
            last: mission_steps,
            dt,
            desired,
            n_robots: n_robots as f64,
            deviation_sum: 0.0,
            series: series.then(|| {
                let cap = mission_steps.min(1 << 20) as usize;
                Series {
                    food: Vec::with_capacity(cap),
                    m_v: Vec::with_capacity(cap),
                    occupancy: Vec::with_capacity(cap),
                }
            }),
        }
    }

    /// Samples every tick strictly before `t` (ticks at `t` wait until all
    /// events at `t` are applied). Call before the ledger advances to `t`.
    ///
    /// Inlined up to the first tick's test: most events (those at an
    /// instant already reached) have no tick to sample, and the loop's
    /// set-up cost more than that test.
    #[inline]
    pub fn before(&mut self, t: f64, ledger: &Ledger, occupancy: &Occupancy) {
        if self.next <= self.last && (self.next as f64 * self.dt) < t {
            self.sample_before(t, ledger, occupancy);
        }
    }

    /// [`TickSampler::before`]'s loop (the same test again on its first
    /// tick, so the same ticks are sampled).
    #[inline(never)]
    fn sample_before(&mut self, t: f64, ledger: &Ledger, occupancy: &Occupancy) {
        while self.next <= self.last {
            let tk = self.next as f64 * self.dt;
            if tk >= t {
                break;
            }
            self.sample(ledger.food_at(tk), ledger.avoidances, occupancy);
            self.next += 1;
        }
    }

    /// Samples the remaining ticks (up to and including T) at the end.
    pub fn finish(&mut self, ledger: &Ledger, occupancy: &Occupancy) {
        while self.next <= self.last {
            let tk = self.next as f64 * self.dt;
            self.sample(ledger.food_at(tk), ledger.avoidances, occupancy);
            self.next += 1;
        }
    }

    fn sample(&mut self, food: f64, avoidances: u64, occupancy: &Occupancy) {
        self.deviation_sum += (self.desired - food).abs();
        if let Some(s) = &mut self.series {
            s.food.push(food);
            s.m_v.push(avoidances as f64 / self.n_robots);
            s.occupancy.push(*occupancy);
        }
    }

    /// V_f, eq. 9: mean over ticks of |F_d - F(t)|.
    pub fn v_f(&self) -> f64 {
        self.deviation_sum / self.last as f64
    }

    pub fn take_series(&mut self) -> Option<Series> {
        self.series.take()
    }
}

/// E_e, eq. 10: net energy left over energy collected (0 if nothing was collected).
pub fn energy_efficiency(net: f64, collected: f64) -> f64 {
    if collected > 0.0 {
        net / collected
    } else {
        0.0
    }
}

/// m_v, eq. 11: avoidances per robot.
pub fn mean_avoidances(total: u64, n_robots: usize) -> f64 {
    total as f64 / n_robots as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;

    #[test]
    fn constant_food_gives_constant_deviation() {
        let cfg = Config {
            swarm_cost_per_step: 0.0,
            ..Config::default()
        };
        let l = Ledger::new(&cfg);
        let mut s = TickSampler::new(100, 0.1, 20.0, 15, true);
        let occ = [15, 0, 0, 0, 0, 0];
        s.before(5.0, &l, &occ);
        s.finish(&l, &occ);
        assert!((s.v_f() - 15.0).abs() < 1e-12);
        let series = s.take_series().unwrap();
        assert_eq!(series.food.len(), 100);
        assert!(series.occupancy.iter().all(|o| *o == occ));
    }

    #[test]
    fn eqs_10_and_11() {
        assert_eq!(energy_efficiency(300.0, 1500.0), 0.2);
        assert_eq!(energy_efficiency(300.0, 0.0), 0.0);
        assert_eq!(mean_avoidances(30, 15), 2.0);
    }
}
