//! Expectations over standard normal noise, by midpoint quadrature.
//!
//! Two places average over a Gaussian: ARTM's threshold noise (`classes`)
//! and the spread of F around its mean when robots decide (`solver`). A
//! midpoint rule on [-Z, Z] with weights proportional to the density is
//! plenty for the smooth responses involved and needs no special tables.

/// `count` nodes `(z, weight)` on [-`span`, `span`]; the weights sum to 1.
pub fn normal_nodes(count: usize, span: f64) -> Vec<(f64, f64)> {
    let h = 2.0 * span / count as f64;
    let raw: Vec<(f64, f64)> = (0..count)
        .map(|i| {
            let z = -span + (i as f64 + 0.5) * h;
            (z, (-0.5 * z * z).exp())
        })
        .collect();
    let total: f64 = raw.iter().map(|(_, w)| w).sum();
    raw.into_iter().map(|(z, w)| (z, w / total)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moments_of_the_standard_normal() {
        // (nodes, span, tolerance on the 2nd moment, on the 4th)
        for (count, span, tol2, tol4) in [(16, 4.0, 1e-2, 3e-2), (401, 8.0, 1e-9, 1e-8)] {
            let nodes = normal_nodes(count, span);
            let m = |k: i32| nodes.iter().map(|(z, w)| w * z.powi(k)).sum::<f64>();
            assert!((m(0) - 1.0).abs() < 1e-12);
            assert!(m(1).abs() < 1e-12);
            assert!((m(2) - 1.0).abs() < tol2, "{count}: {}", m(2));
            assert!((m(4) - 3.0).abs() < tol4, "{count}: {}", m(4));
        }
    }
}
