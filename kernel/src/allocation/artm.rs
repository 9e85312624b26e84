//! ARTM, the adaptive response threshold model of Castello et al., the
//! paper's baseline: eq. 6's response with a per-robot threshold adapted by
//! discrete attractor selection.
//!
//! RECONSTRUCTION. The RTSM paper gives only theta(0) = 3.3, Delta = 1,
//! alpha = 0.25 and the bounds [1, 10]; the original update equations are
//! not available here. The update implemented (docs/model.md, "ARTM"):
//! at every T3 window boundary, for every robot,
//!
//!   A      = 1 - min(1, |F_d - F| / F_d)              activity in [0, 1]
//!   target = theta_min if theta < (theta_min + theta_max)/2 else theta_max
//!   theta <- clamp(theta + alpha A (target - theta) + Delta (1 - A) xi,
//!                  theta_min, theta_max),   xi ~ N(0, 1)
//!
//! a Langevin step in a double-well landscape: drift toward the attractor
//! of the current basin weighted by the activity, noise weighted by its
//! complement. It uses the food level only, no traffic information.

use super::{p_threshold, Observables, Policy};
use crate::config::ArtmConfig;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Per-robot thresholds and their noise streams.
#[derive(Clone, Debug)]
pub struct Artm {
    pub params: ArtmConfig,
    pub desired_food: f64,
    pub theta: Vec<f64>,
    noise: Vec<ChaCha8Rng>,
}

impl Artm {
    /// One threshold per robot at theta(0), each with its own noise stream.
    pub fn new(params: ArtmConfig, desired_food: f64, noise: Vec<ChaCha8Rng>) -> Self {
        Self {
            theta: vec![params.theta0; noise.len()],
            params,
            desired_food,
            noise,
        }
    }
}

/// Activity A in [0, 1]: 1 when F is at F_d, falling to 0 as |F_d - F| reaches F_d.
pub fn artm_activity(desired_food: f64, food: f64) -> f64 {
    1.0 - ((desired_food - food).abs() / desired_food).min(1.0)
}

/// One attractor-selection step of one threshold, given a standard normal `xi`.
pub fn artm_step(p: &ArtmConfig, theta: f64, activity: f64, xi: f64) -> f64 {
    let mid = 0.5 * (p.theta_min + p.theta_max);
    let target = if theta < mid {
        p.theta_min
    } else {
        p.theta_max
    };
    let next = theta + p.alpha * activity * (target - theta) + p.delta * (1.0 - activity) * xi;
    next.clamp(p.theta_min, p.theta_max)
}

impl Policy for Artm {
    fn name(&self) -> &'static str {
        "artm"
    }

    fn theta(&self, robot: usize, _obs: &Observables) -> f64 {
        self.theta[robot]
    }

    fn p_forage(&self, robot: usize, n: u32, s: f64, _obs: &Observables) -> f64 {
        p_threshold(s, self.theta[robot], n)
    }

    fn own_theta(&self, robot: usize) -> Option<f64> {
        Some(self.theta[robot])
    }

    fn on_window(&mut self, _t: f64, food: f64) -> bool {
        let a = artm_activity(self.desired_food, food);
        for (theta, rng) in self.theta.iter_mut().zip(&mut self.noise) {
            let xi: f64 = StandardNormal.sample(rng);
            *theta = artm_step(&self.params, *theta, a, xi);
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_drifts_without_noise_at_full_activity() {
        let p = ArtmConfig::default();
        // A = 1: theta 3.3 is in the lower basin, drifts 25 % toward 1.
        let t = artm_step(&p, 3.3, 1.0, 5.0);
        assert!((t - (3.3 + 0.25 * (1.0 - 3.3))).abs() < 1e-15);
        // Upper basin drifts toward 10.
        assert!((artm_step(&p, 8.0, 1.0, 0.0) - 8.5).abs() < 1e-15);
    }

    #[test]
    fn step_is_pure_noise_at_zero_activity_and_clamped() {
        let p = ArtmConfig::default();
        assert!((artm_step(&p, 3.3, 0.0, 0.5) - 3.8).abs() < 1e-15);
        assert_eq!(artm_step(&p, 3.3, 0.0, 100.0), 10.0);
        assert_eq!(artm_step(&p, 3.3, 0.0, -100.0), 1.0);
    }

    #[test]
    fn activity_is_one_at_target_and_zero_far_away() {
        assert_eq!(artm_activity(20.0, 20.0), 1.0);
        assert_eq!(artm_activity(20.0, 10.0), 0.5);
        assert_eq!(artm_activity(20.0, -5.0), 0.0);
        assert_eq!(artm_activity(20.0, 45.0), 0.0);
    }

    #[test]
    fn thresholds_stay_in_bounds_over_many_steps() {
        let p = ArtmConfig::default();
        let rngs = (0..15)
            .map(|i| crate::rng::stream(9, i, crate::rng::Purpose::Threshold))
            .collect();
        let mut artm = Artm::new(p.clone(), 20.0, rngs);
        for k in 0..10_000 {
            let food = 20.0 + 25.0 * ((k as f64) * 0.37).sin();
            artm.on_window(k as f64, food);
            assert!(artm
                .theta
                .iter()
                .all(|&t| (p.theta_min..=p.theta_max).contains(&t)));
        }
    }
}
