//! FRTM: the fixed response threshold model (Bonabeau), eq. 6 with a
//! constant theta. The baseline both adaptive models improve on.

use super::{p_threshold, Observables, Policy};

/// Eq. 6 with the same fixed theta for every robot.
#[derive(Clone, Debug)]
pub struct Frtm {
    pub theta: f64,
}

impl Policy for Frtm {
    fn name(&self) -> &'static str {
        "frtm"
    }

    fn theta(&self, _robot: usize, _obs: &Observables) -> f64 {
        self.theta
    }

    fn p_forage(&self, _robot: usize, n: u32, s: f64, _obs: &Observables) -> f64 {
        p_threshold(s, self.theta, n)
    }

    fn own_theta(&self, _robot: usize) -> Option<f64> {
        Some(self.theta)
    }
}
