//! The delay integrator: what the departures so far imply for later ticks.
//!
//! A robot that leaves at tick `j` contributes `kernel[a]` to some quantity
//! at tick `j + a` (its chance of being in a state, of arriving, ...). The
//! quantity at tick `k` is then the convolution
//! `sum_j departures[j] kernel[k - j]`, the discrete form of a
//! distributed-delay rate equation. `Future` computes it by pushing each
//! departure forward once (the cost is one kernel length per tick with a
//! departure), and reading the sum when its tick comes. Exact for the
//! delay itself: no numerical diffusion, whatever the kernel's shape.

/// Accumulated future values of `N` quantities, one row per tick. The
/// quantities share one pass over the kernel, which is most of the model's
/// running time.
#[derive(Clone, Debug)]
pub struct Future<const N: usize> {
    values: Vec<[f64; N]>,
}

impl<const N: usize> Future<N> {
    /// Room for ticks `0..horizon`; contributions past it are dropped.
    pub fn new(horizon: usize) -> Self {
        Self {
            values: vec![[0.0; N]; horizon],
        }
    }

    /// Adds `weight * kernel[a]` at tick `at + a` for every age `a`.
    pub fn push(&mut self, at: usize, weight: f64, kernel: &[[f64; N]]) {
        let end = (at + kernel.len()).min(self.values.len());
        if at >= end {
            return;
        }
        for (v, k) in self.values[at..end].iter_mut().zip(kernel) {
            for q in 0..N {
                v[q] += weight * k[q];
            }
        }
    }

    /// The values at tick `k` (0 beyond the horizon).
    pub fn at(&self, k: usize) -> [f64; N] {
        self.values.get(k).copied().unwrap_or([0.0; N])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pool where each robot leaves with chance `p` per tick, and a trip
    /// that ends with chance `q` per tick (a geometric delay, kernel
    /// q (1-q)^(a-1)). Observed before each tick's decisions, the pool is
    /// the discrete two-state chain W_{k+1} = (1-p)(1-q) W_k + q N, so
    /// W_k = W_inf + (N - W_inf) r^k with r = (1-p)(1-q), W_inf = q N / (1 - r).
    fn two_state(p: f64, q: f64, n: f64, steps: usize) -> Vec<f64> {
        let len = 4000;
        let kernel: Vec<[f64; 1]> = (0..len)
            .map(|a| {
                if a == 0 {
                    [0.0]
                } else {
                    [q * (1.0 - q).powi(a as i32 - 1)]
                }
            })
            .collect();
        let mut back = Future::<1>::new(steps + len + 1);
        let mut pool = n;
        let mut out = Vec::with_capacity(steps + 1);
        for k in 0..=steps {
            pool += back.at(k)[0];
            out.push(pool);
            let leave = pool * p;
            pool -= leave;
            back.push(k, leave, &kernel);
        }
        out
    }

    #[test]
    fn two_state_chain_matches_its_closed_form() {
        let (p, q, n) = (0.03, 0.01, 15.0);
        let w = two_state(p, q, n, 500);
        let r = (1.0 - p) * (1.0 - q);
        let w_inf = q * n / (1.0 - r);
        for (k, wk) in w.iter().enumerate() {
            let exact = w_inf + (n - w_inf) * r.powi(k as i32);
            assert!((wk - exact).abs() < 1e-9, "tick {k}: {wk} vs {exact}");
        }
    }

    #[test]
    fn converges_to_the_continuous_chain() {
        // Rates lambda (leave) and mu (return) per second; dt -> 0 gives
        // W(t) = W_inf + (N - W_inf) exp(-(lambda + mu) t). First order in dt
        // (the tick's decisions see the pool before that tick's returns leave).
        let (lambda, mu, n, t): (f64, f64, f64, f64) = (0.3, 0.1, 15.0, 10.0);
        let w_inf = n * mu / (lambda + mu);
        let exact = w_inf + (n - w_inf) * (-(lambda + mu) * t).exp();
        let err = |dt: f64| {
            let steps = (t / dt).round() as usize;
            let w = two_state(1.0 - (-lambda * dt).exp(), 1.0 - (-mu * dt).exp(), n, steps);
            (w[steps] - exact).abs()
        };
        let (coarse, fine) = (err(0.1), err(0.01));
        assert!(fine < 0.02, "error {fine} at dt = 0.01");
        assert!(coarse / fine > 5.0, "not first order: {coarse} / {fine}");
    }

    #[test]
    fn a_fixed_delay_is_carried_exactly() {
        let mut f = Future::<2>::new(10);
        f.push(2, 3.0, &[[0.0, 1.0], [0.0, 0.0], [0.0, 0.0], [1.0, 0.0]]);
        assert_eq!(f.at(5), [3.0, 0.0]);
        assert_eq!(f.at(2), [0.0, 3.0]);
        assert_eq!((0..10).map(|k| f.at(k)[0]).sum::<f64>(), 3.0);
        // Past the horizon: dropped, not a panic.
        f.push(8, 1.0, &[[0.0; 2], [0.0; 2], [0.0; 2], [1.0; 2]]);
        assert_eq!(f.at(11), [0.0, 0.0]);
    }
}
