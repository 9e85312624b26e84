//! Task allocation: when a waiting robot leaves to forage.
//!
//! The paper's formulas live here once, as public functions, so that the
//! mean-field model calls the very same code. A [`Policy`] turns the swarm's
//! observables into a foraging probability P_f per robot; the kernel samples
//! the per-tick Bernoulli(P_f) decisions (see `sampler`).
//!
//! Contract every policy keeps, which the exact sampler relies on (the
//! decision box of `sim`, docs/model.md section 5): P_f is non-decreasing
//! in the stimulus S and in N_w; a report ([`Policy::on_report`]) never
//! raises any robot's P_f; anything else that may raise it happens in
//! [`Policy::on_window`], which then returns true. So P_f evaluated at the
//! box's largest S and largest N_w bounds every tick inside the box.

mod artm;
mod frtm;
mod rtsm;

pub use artm::{artm_activity, artm_step, Artm};
pub use frtm::Frtm;
pub use rtsm::Rtsm;

/// Stimulus, eq. 1: S(t) = F_d - F(t).
pub fn stimulus(desired_food: f64, food: f64) -> f64 {
    desired_food - food
}

/// Fixed-threshold response, eq. 6: P_f = S^n / (S^n + theta^n) for S > 0, else 0.
pub fn p_threshold(s: f64, theta: f64, n: u32) -> f64 {
    if s <= 0.0 {
        return 0.0;
    }
    // Divide through by S^n: 1 / (1 + (theta/S)^n) cannot overflow to inf/inf.
    let r = (theta / s).powi(n as i32);
    1.0 / (1.0 + r)
}

/// Sigmoid response, eq. 8: P_f = 1 / (1 + exp(n (theta - S))) for S > 0, else 0.
pub fn p_sigmoid(s: f64, theta: f64, n: u32) -> f64 {
    if s <= 0.0 {
        return 0.0;
    }
    1.0 / (1.0 + (n as f64 * (theta - s)).exp())
}

/// RTSM threshold, eq. 5: theta = (N_T - N_w) / L + m / N_T, the traffic
/// flow density of eq. 4 plus the windowed avoidance count per robot.
pub fn rtsm_theta(n_total: usize, n_wait: usize, arena_side: f64, m: u64) -> f64 {
    rtsm_theta_real(n_total as f64, n_wait as f64, arena_side, m as f64)
}

/// Eq. 5 on real-valued counts, as the mean-field model has them (expected
/// N_w and m). Same arithmetic as [`rtsm_theta`], which calls it.
pub fn rtsm_theta_real(n_total: f64, n_wait: f64, arena_side: f64, m: f64) -> f64 {
    (n_total - n_wait) / arena_side + m / n_total
}

/// What a policy may observe about the swarm when a robot decides.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observables {
    /// N_T.
    pub n_total: usize,
    /// N_w: robots in Wait at this instant.
    pub n_wait: usize,
    /// Side L of the arena.
    pub arena_side: f64,
}

/// A task-allocation policy behind which FRTM, RTSM and ARTM sit.
pub trait Policy: Send {
    /// Short lower-case name used on the command line and in traces.
    fn name(&self) -> &'static str;

    /// The response threshold theta robot `robot` uses now.
    fn theta(&self, robot: usize, obs: &Observables) -> f64;

    /// P_f for `robot` at stimulus `s` with exponent `n`; 0 for S <= 0.
    /// Must be non-decreasing in `s` (see the module contract).
    fn p_forage(&self, robot: usize, n: u32, s: f64, obs: &Observables) -> f64;

    /// A T3 window boundary at `t`, with F at that instant (RTSM resets its
    /// avoidance count, ARTM adapts its thresholds). Returns whether the
    /// policy's state changed.
    fn on_window(&mut self, _t: f64, _food: f64) -> bool {
        false
    }

    /// `robot` arrived in the nest at `t` reporting `avoidances` since its
    /// last report. Returns whether the policy's state changed. Must never
    /// raise P_f (see the module contract).
    fn on_report(&mut self, _robot: usize, _avoidances: u64, _t: f64) -> bool {
        false
    }

    /// The robot's own threshold, for policies that keep one per robot
    /// (ARTM, FRTM); `None` when theta is the swarm's (RTSM, eq. 5).
    fn own_theta(&self, _robot: usize) -> Option<f64> {
        None
    }

    /// Whether P_f reads N_w (then it must be non-decreasing in it).
    fn reads_n_wait(&self) -> bool {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq1_stimulus() {
        assert_eq!(stimulus(20.0, 5.0), 15.0);
        assert_eq!(stimulus(20.0, 21.5), -1.5);
    }

    #[test]
    fn eq5_hand_values() {
        // 15 robots, 10 waiting, L = 4, m = 30: 5/4 + 30/15 = 3.25.
        assert_eq!(rtsm_theta(15, 10, 4.0, 30), 3.25);
        // All waiting, no avoidances: 0.
        assert_eq!(rtsm_theta(15, 15, 3.0, 0), 0.0);
        // All out in the 3 m arena: 15/3 = 5.
        assert_eq!(rtsm_theta(15, 0, 3.0, 0), 5.0);
    }

    #[test]
    fn eq8_hand_values() {
        // S = theta: 1/2 for any n.
        assert_eq!(p_sigmoid(2.5, 2.5, 7), 0.5);
        // S = 3, theta = 2, n = 2: 1 / (1 + e^-2).
        assert!((p_sigmoid(3.0, 2.0, 2) - 1.0 / (1.0 + (-2.0f64).exp())).abs() < 1e-15);
        // S = 1, theta = 3.25, n = 9: 1 / (1 + e^20.25).
        assert!((p_sigmoid(1.0, 3.25, 9) - 1.0 / (1.0 + 20.25f64.exp())).abs() < 1e-30);
        // S <= 0: no foraging, even with theta far below S.
        assert_eq!(p_sigmoid(0.0, -10.0, 2), 0.0);
        assert_eq!(p_sigmoid(-0.5, 0.0, 2), 0.0);
        // Far tails stay finite: exp overflow gives 0, not NaN.
        assert_eq!(p_sigmoid(1e-3, 1e6, 9), 0.0);
        assert_eq!(p_sigmoid(1e6, 0.0, 9), 1.0);
    }

    #[test]
    fn responses_are_non_decreasing_in_s() {
        for n in 2..=9 {
            for theta in [1.0, 3.3, 5.0, 10.0] {
                let mut last = (0.0, 0.0);
                for k in 0..=400 {
                    let s = k as f64 * 0.05;
                    let now = (p_threshold(s, theta, n), p_sigmoid(s, theta, n));
                    assert!(
                        now.0 >= last.0 && now.1 >= last.1,
                        "n {n} theta {theta} s {s}"
                    );
                    last = now;
                }
            }
        }
    }

    #[test]
    fn eq6_hand_values() {
        // S = 2, theta = 2, any n: 1/2.
        assert!((p_threshold(2.0, 2.0, 5) - 0.5).abs() < 1e-15);
        // S = 3, theta = 1, n = 2: 9 / 10.
        assert!((p_threshold(3.0, 1.0, 2) - 0.9).abs() < 1e-15);
        // S = 1, theta = 3.3, n = 2: 1 / (1 + 10.89).
        assert!((p_threshold(1.0, 3.3, 2) - 1.0 / 11.89).abs() < 1e-15);
        assert_eq!(p_threshold(0.0, 3.3, 2), 0.0);
        assert_eq!(p_threshold(-4.0, 3.3, 2), 0.0);
        // Huge S and n stay finite.
        assert!((p_threshold(1e300, 3.3, 9) - 1.0).abs() < 1e-15);
    }
}
