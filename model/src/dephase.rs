//! Phase diffusion: from one run's curve to the ensemble's mean.
//!
//! The rate equations describe one swarm responding to one F. With the
//! dead time of a trip and the hard cut at F_d they settle on a relaxation
//! cycle (F overshoots F_d, every robot waits until it drains back, a
//! cohort leaves), and so does every simulated run: traces show Wait
//! swinging between 0-4 and 14-15 robots every 150-250 s. But each run
//! keeps its own clock, so the ensemble's mean is flat after a few cycles.
//!
//! A run's clock is F. Each trip is a Bernoulli trial for one item
//! (success chance s), so the items credited up to t scatter around the
//! curve's with variance `sum_k credit_k (1 - s)` (binomial per trip).
//! An item more or less is consumed before the swarm's next departures,
//! in the drain phase, where F falls by one item every
//! `tau = E_item dt / (c_swarm + c_robot N_out)` seconds (N_out: the
//! robots still out while F >= F_d). So a run runs late or early by a
//! shift of standard deviation `sigma(t) = tau sqrt(sum_{k <= t}
//! credit_k (1 - s))`, which grows as the square root of time: phase
//! diffusion. The ensemble mean at t is the curve averaged over such
//! shifts, a Gaussian of width sigma(t) (`ensemble_means`).
//!
//! This is a first-order account: it keeps only the credits' binomial
//! noise, not that of the decisions or of trip lengths, so it dephases no
//! faster than the runs do. Where the equations reach a fixed point
//! instead of a cycle the average changes only the transient.

/// Curves averaged over time shifts: at output `j`, the Gaussian average
/// of each curve around `times[j]` with standard deviation `sigma[j]` (s).
/// The window is cut at the ends of the curves and renormalised (the
/// mission's end is a boundary, not a wall, so this biases the last few
/// sigma towards earlier times). Linear in each curve: applied to every
/// state it keeps the robot count. The weights are computed once for all
/// the curves.
pub fn ensemble_means<const K: usize>(
    times: &[f64],
    curves: [&[f64]; K],
    sigma: &[f64],
) -> [Vec<f64>; K] {
    assert!(curves.iter().all(|c| c.len() == times.len()));
    assert_eq!(times.len(), sigma.len());
    let step = if times.len() > 1 {
        times[1] - times[0]
    } else {
        1.0
    };
    let mut out: [Vec<f64>; K] = std::array::from_fn(|_| Vec::with_capacity(times.len()));
    let mut weights = Vec::new();
    for j in 0..times.len() {
        if sigma[j] < 0.5 * step {
            for (o, c) in out.iter_mut().zip(&curves) {
                o.push(c[j]);
            }
            continue;
        }
        let reach = (4.0 * sigma[j] / step).ceil() as usize;
        let (lo, hi) = (j.saturating_sub(reach), (j + reach).min(times.len() - 1));
        weights.clear();
        weights.extend((lo..=hi).map(|i| {
            let z = (times[i] - times[j]) / sigma[j];
            (-0.5 * z * z).exp()
        }));
        let norm: f64 = weights.iter().sum();
        for (o, c) in out.iter_mut().zip(&curves) {
            let sum: f64 = weights.iter().zip(&c[lo..=hi]).map(|(w, x)| w * x).sum();
            o.push(sum / norm);
        }
    }
    out
}

/// [`ensemble_means`] of one curve.
pub fn ensemble_mean(times: &[f64], curve: &[f64], sigma: &[f64]) -> Vec<f64> {
    let [out] = ensemble_means(times, [curve], sigma);
    out
}

/// The runs' clock spread at each output: `tau * sqrt(variance)`, with
/// `variance[j]` the credited items' variance accumulated up to output j
/// and `tau` the seconds the swarm takes to consume one item in the drain
/// phase.
pub fn clock_spread(variance: &[f64], tau: f64) -> Vec<f64> {
    variance.iter().map(|v| tau * v.max(0.0).sqrt()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_curves_are_unchanged() {
        let times: Vec<f64> = (1..=500).map(f64::from).collect();
        let curve = vec![7.25; 500];
        let sigma: Vec<f64> = times.iter().map(|t| t.sqrt() * 3.0).collect();
        for x in ensemble_mean(&times, &curve, &sigma) {
            assert!((x - 7.25).abs() < 1e-12);
        }
    }

    #[test]
    fn zero_spread_is_the_identity() {
        let times: Vec<f64> = (1..=50).map(f64::from).collect();
        let curve: Vec<f64> = times.iter().map(|t| (t * 0.3).sin()).collect();
        assert_eq!(ensemble_mean(&times, &curve, &[0.0; 50]), curve);
    }

    /// A cycle averaged over Gaussian shifts of width sigma keeps its
    /// frequency and loses amplitude by exp(-omega^2 sigma^2 / 2), the
    /// closed form (the Gaussian's characteristic function); checked away
    /// from the ends, on a 1 s grid. The window stops at 4 sigma (tail mass
    /// 6e-5), which bounds the error to about 1e-4 of the amplitude.
    #[test]
    fn a_cycle_is_damped_by_the_characteristic_function() {
        let period = 200.0;
        let omega = 2.0 * std::f64::consts::PI / period;
        let times: Vec<f64> = (0..2000).map(f64::from).collect();
        let curve: Vec<f64> = times
            .iter()
            .map(|t| 8.0 + 6.0 * (omega * t).cos())
            .collect();
        for sigma in [10.0, 40.0, 80.0] {
            let out = ensemble_mean(&times, &curve, &vec![sigma; times.len()]);
            let damping = (-0.5 * (omega * sigma).powi(2)).exp();
            for j in (500..1500).step_by(37) {
                let expect = 8.0 + 6.0 * damping * (omega * times[j]).cos();
                assert!(
                    (out[j] - expect).abs() < 1e-3,
                    "sigma {sigma}, t {}: {} vs {expect}",
                    times[j],
                    out[j]
                );
            }
        }
    }

    #[test]
    fn spread_grows_as_the_root_of_the_variance() {
        assert_eq!(clock_spread(&[0.0, 4.0, 9.0], 30.0), vec![0.0, 60.0, 90.0]);
    }
}
