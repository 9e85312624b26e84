//! The robot classes the model keeps apart: each robot's exponent n, drawn
//! uniformly from [n_min, n_max] once per run, and, for ARTM, its threshold
//! theta on a grid over [theta_min, theta_max].
//!
//! A class is what decides how fast a waiting robot leaves, so waiting
//! robots are tracked per class: robots that leave quickly do not linger in
//! the Wait pool, which the model would miss if it averaged P_f over n.
//! ARTM's thresholds move at each T3 window by `kernel`'s own update
//! (`artm_step`); the model moves the whole distribution with the transfer
//! matrix of that update under Gaussian noise.

use kernel::allocation::artm_step;
use kernel::config::ArtmConfig;

/// Grid points for ARTM's theta (spacing (10 - 1)/18 = 0.5 with the paper's bounds).
pub const THETA_POINTS: usize = 19;

/// Quadrature nodes for the standard normal noise of one ARTM step.
const NOISE_NODES: usize = 401;

/// The classes: every (n, theta) pair, theta only for ARTM.
#[derive(Clone, Debug)]
pub struct Classes {
    pub n: Vec<u32>,
    pub theta: Vec<f64>,
}

impl Classes {
    /// One class per n, at threshold `theta`.
    pub fn fixed(n_min: u32, n_max: u32, theta: f64) -> Self {
        Self {
            n: (n_min..=n_max).collect(),
            theta: vec![theta],
        }
    }

    /// One class per (n, theta grid point).
    pub fn artm(n_min: u32, n_max: u32, p: &ArtmConfig) -> Self {
        let step = (p.theta_max - p.theta_min) / (THETA_POINTS - 1) as f64;
        Self {
            n: (n_min..=n_max).collect(),
            theta: (0..THETA_POINTS)
                .map(|g| p.theta_min + g as f64 * step)
                .collect(),
        }
    }

    pub fn len(&self) -> usize {
        self.n.len() * self.theta.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// (n, theta) of class `c`; classes are ordered n-major.
    pub fn of(&self, c: usize) -> (u32, f64) {
        (
            self.n[c / self.theta.len()],
            self.theta[c % self.theta.len()],
        )
    }

    /// The share of robots in each class at the start: n uniform, theta
    /// at `theta0` (spread on its two grid neighbours, keeping its mean).
    pub fn initial_shares(&self, theta0: f64) -> Vec<f64> {
        let per_n = 1.0 / self.n.len() as f64;
        let on_grid = tent(&self.theta, theta0);
        let mut shares = vec![0.0; self.len()];
        for ni in 0..self.n.len() {
            for (g, w) in on_grid.iter().enumerate() {
                shares[ni * self.theta.len() + g] = per_n * w;
            }
        }
        shares
    }
}

/// Weights of `x` on the grid's "tent" (linear interpolation) functions:
/// they sum to 1 and keep the mean, so small moves are not lost to rounding.
fn tent(grid: &[f64], x: f64) -> Vec<f64> {
    let mut w = vec![0.0; grid.len()];
    if grid.len() == 1 {
        w[0] = 1.0;
        return w;
    }
    let step = grid[1] - grid[0];
    let u = ((x - grid[0]) / step).clamp(0.0, (grid.len() - 1) as f64);
    let g = (u.floor() as usize).min(grid.len() - 2);
    let frac = u - g as f64;
    w[g] += 1.0 - frac;
    w[g + 1] += frac;
    w
}

/// ARTM's window update as a Markov matrix on the theta grid, for activity
/// `a`: `m[from][to]`, the chance that `artm_step` moves a threshold at
/// grid point `from` to (the tent of) grid point `to`, averaged over the
/// standard normal noise by midpoint quadrature on [-8, 8].
pub fn artm_transfer(p: &ArtmConfig, grid: &[f64], activity: f64) -> Vec<Vec<f64>> {
    let nodes = crate::noise::normal_nodes(NOISE_NODES, 8.0);
    grid.iter()
        .map(|&theta| {
            let mut row = vec![0.0; grid.len()];
            for &(z, w) in &nodes {
                let next = artm_step(p, theta, activity, z);
                for (g, t) in tent(grid, next).into_iter().enumerate() {
                    row[g] += w * t;
                }
            }
            row
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> ArtmConfig {
        kernel::Config::default().artm
    }

    #[test]
    fn transfer_rows_are_distributions() {
        let p = paper();
        let c = Classes::artm(2, 9, &p);
        for a in [0.0, 0.3, 0.9, 1.0] {
            for row in artm_transfer(&p, &c.theta, a) {
                let s: f64 = row.iter().sum();
                assert!((s - 1.0).abs() < 1e-12);
                assert!(row.iter().all(|x| *x >= 0.0));
            }
        }
    }

    #[test]
    fn full_activity_is_the_deterministic_drift() {
        // A = 1: no noise, theta moves by alpha (target - theta), mean kept.
        let p = paper();
        let c = Classes::artm(2, 9, &p);
        let m = artm_transfer(&p, &c.theta, 1.0);
        for (from, row) in m.iter().enumerate() {
            let mean: f64 = row.iter().zip(&c.theta).map(|(w, t)| w * t).sum();
            let expected = artm_step(&p, c.theta[from], 1.0, 0.0);
            assert!((mean - expected).abs() < 1e-12, "{mean} vs {expected}");
        }
    }

    #[test]
    fn zero_activity_spreads_with_the_noise_and_the_clamp() {
        // A = 0: theta + N(0, Delta^2), clamped. From the middle of the range
        // the mean stays put (symmetric) and the variance is about Delta^2
        // (plus the tent's own spread, at most step^2 / 4).
        let p = paper();
        let c = Classes::artm(2, 9, &p);
        let m = artm_transfer(&p, &c.theta, 0.0);
        let mid = c.theta.len() / 2;
        let mean: f64 = m[mid].iter().zip(&c.theta).map(|(w, t)| w * t).sum();
        let var: f64 = m[mid]
            .iter()
            .zip(&c.theta)
            .map(|(w, t)| w * (t - mean).powi(2))
            .sum();
        assert!((mean - c.theta[mid]).abs() < 1e-9);
        assert!(var > 1.0 - 1e-3 && var < 1.0 + 0.0625 + 1e-3, "{var}");
    }

    #[test]
    fn initial_shares_keep_theta0() {
        let p = paper();
        let c = Classes::artm(2, 9, &p);
        let s = c.initial_shares(p.theta0);
        let total: f64 = s.iter().sum();
        let mean: f64 = s.iter().enumerate().map(|(k, w)| w * c.of(k).1).sum();
        assert!((total - 1.0).abs() < 1e-12);
        assert!((mean - p.theta0).abs() < 1e-12);
    }
}
