//! The swarm's energy ledger. Between events the net energy falls linearly
//! (each robot not in Wait pays per step, the swarm pays per step); at events
//! it jumps (an avoidance costs, a deposit credits). F(t) is net energy over
//! the energy of one item, so it is piecewise linear with jumps.

use crate::config::Config;

/// Energy in, energy out, and the running net.
#[derive(Clone, Debug)]
pub struct Ledger {
    /// Time up to which costs are accrued.
    pub t: f64,
    /// Net energy at `t`.
    pub energy: f64,
    pub initial: f64,
    /// Robots not in Wait, which pay the per-step cost.
    pub n_active: usize,
    /// Items credited, avoidances charged, active robot-seconds accrued.
    pub delivered: u64,
    pub avoidances: u64,
    pub active_time: f64,
    food_energy: f64,
    robot_rate: f64,
    swarm_rate: f64,
    avoidance_cost: f64,
}

impl Ledger {
    pub fn new(cfg: &Config) -> Self {
        let initial = cfg.initial_food * cfg.food_energy;
        Self {
            t: 0.0,
            energy: initial,
            initial,
            n_active: 0,
            delivered: 0,
            avoidances: 0,
            active_time: 0.0,
            food_energy: cfg.food_energy,
            robot_rate: cfg.robot_cost_per_step / cfg.control_period,
            swarm_rate: cfg.swarm_cost_per_step / cfg.control_period,
            avoidance_cost: cfg.avoidance_cost,
        }
    }

    /// dE/dt now (energy per second, <= 0).
    pub fn rate(&self) -> f64 {
        -(self.robot_rate * self.n_active as f64 + self.swarm_rate)
    }

    /// Net energy at `t >= self.t`, if nothing happens before `t`.
    #[inline]
    pub fn energy_at(&self, t: f64) -> f64 {
        self.energy + self.rate() * (t - self.t)
    }

    /// F(t) for `t >= self.t`, if nothing happens before `t`.
    #[inline]
    pub fn food_at(&self, t: f64) -> f64 {
        self.energy_at(t) / self.food_energy
    }

    /// dF/dt now.
    pub fn food_slope(&self) -> f64 {
        self.rate() / self.food_energy
    }

    /// Accrues the continuous costs up to `t`.
    pub fn advance(&mut self, t: f64) {
        let dt = t - self.t;
        debug_assert!(dt >= 0.0, "time runs forward");
        self.energy += self.rate() * dt;
        self.active_time += self.n_active as f64 * dt;
        self.t = t;
    }

    pub fn charge_avoidance(&mut self) {
        self.avoidances += 1;
        self.energy -= self.avoidance_cost;
    }

    pub fn credit_item(&mut self) {
        self.delivered += 1;
        self.energy += self.food_energy;
    }

    /// F now.
    pub fn food(&self) -> f64 {
        self.energy / self.food_energy
    }

    /// The identity the ledger must satisfy: initial + credits - every cost,
    /// recomputed from the counts. Returns (incremental, closed form).
    pub fn identity(&self) -> (f64, f64) {
        let closed = self.initial + self.delivered as f64 * self.food_energy
            - self.avoidances as f64 * self.avoidance_cost
            - self.active_time * self.robot_rate
            - self.t * self.swarm_rate;
        (self.energy, closed)
    }

    /// The energy that has flowed through the ledger (every credit and
    /// every cost, in absolute value): the scale of the rounding its
    /// running sum accumulates, so the scale the identity is checked at.
    pub fn gross_flow(&self) -> f64 {
        self.initial.abs()
            + self.delivered as f64 * self.food_energy
            + self.avoidances as f64 * self.avoidance_cost
            + self.active_time * self.robot_rate
            + self.t * self.swarm_rate
    }

    /// Energy of every item credited so far (E_T of eq. 10).
    pub fn collected(&self) -> f64 {
        self.delivered as f64 * self.food_energy
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn costs_accrue_linearly_and_balance() {
        let cfg = Config::default();
        let mut l = Ledger::new(&cfg);
        assert_eq!(l.food(), 5.0);
        l.n_active = 3;
        // 3 robots at 10/s plus the swarm at 50/s: 80 per second.
        assert_eq!(l.rate(), -80.0);
        l.advance(10.0);
        assert!((l.energy - (7500.0 - 800.0)).abs() < 1e-9);
        l.charge_avoidance();
        l.credit_item();
        let (inc, closed) = l.identity();
        assert!((inc - closed).abs() < 1e-9);
        assert!((inc - (7500.0 - 800.0 - 10.0 + 1500.0)).abs() < 1e-9);
    }
}
