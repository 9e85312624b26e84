//! RTSM, the paper's response threshold sigmoid model: the threshold is
//! set by traffic, eq. 5, and the response is a sigmoid, eq. 8.

use super::{p_sigmoid, rtsm_theta, Observables, Policy};

/// Eq. 5 and eq. 8. Holds m, the avoidances reported to the nest (on
/// arrival) in the current T3 window.
#[derive(Clone, Debug, Default)]
pub struct Rtsm {
    /// Avoidances reported in the current T3 window.
    pub m: u64,
}

impl Policy for Rtsm {
    fn name(&self) -> &'static str {
        "rtsm"
    }

    fn theta(&self, _robot: usize, obs: &Observables) -> f64 {
        rtsm_theta(obs.n_total, obs.n_wait, obs.arena_side, self.m)
    }

    fn p_forage(&self, robot: usize, n: u32, s: f64, obs: &Observables) -> f64 {
        p_sigmoid(s, self.theta(robot, obs), n)
    }

    fn on_window(&mut self, _t: f64, _food: f64) -> bool {
        let changed = self.m != 0;
        self.m = 0;
        changed
    }

    fn on_report(&mut self, _robot: usize, avoidances: u64, _t: f64) -> bool {
        // m only grows within a window, so theta only rises: P_f only falls.
        self.m += avoidances;
        avoidances > 0
    }

    fn reads_n_wait(&self) -> bool {
        // Eq. 5: theta falls as N_w rises, so P_f (eq. 8) rises with N_w.
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn m_counts_reports_and_resets_each_window() {
        let mut p = Rtsm::default();
        let obs = Observables {
            n_total: 15,
            n_wait: 10,
            arena_side: 4.0,
        };
        assert!(!p.on_report(0, 0, 1.0));
        assert!(p.on_report(0, 3, 1.0));
        assert!(p.on_report(4, 12, 2.0));
        assert_eq!(p.m, 15);
        // eq. 5: (15 - 10)/4 + 15/15 = 2.25.
        assert!((p.theta(0, &obs) - 2.25).abs() < 1e-15);
        assert!(p.on_window(30.0, 20.0));
        assert_eq!(p.m, 0);
        assert!((p.theta(0, &obs) - 1.25).abs() < 1e-15);
        assert!(!p.on_window(60.0, 20.0));
    }
}
