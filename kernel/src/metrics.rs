//! The paper's measures, eqs. 9 to 11, and the per-tick series behind
//! Figs. 5 to 8 and the mean-field comparison. F(t) and the state counts are
//! sampled at every control tick t_k = k dt, k = 1..T, taking the value
//! after every event at that instant.

use crate::energy::Ledger;
use serde::{Deserialize, Serialize};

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
    pub fn before(&mut self, t: f64, ledger: &Ledger, occupancy: &Occupancy) {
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
