//! What the model is held to on every world (issue 16), and the verdict of
//! one comparison against it: each state's occupancy within 0.05 N_T, F(t)
//! within 0.05 F_d items after 120 s, and V_f, E_e and m_v within 10 % of
//! the ensemble mean (E_e within 0.01 absolute where |E_e| < 0.1). Also
//! Welch's test, for the signs of the RTSM - ARTM differences.
//!
//! `analysis meanfield` prints these verdicts and the statistical suite
//! (`tests/tests/meanfield_design.rs`) asserts them, from this one place.

use crate::validation::{Comparison, Estimate};
use serde::Serialize;
use statrs::distribution::{ContinuousCDF, StudentsT};

/// Largest time-averaged |model - ensemble mean| / N_T of any state.
pub const OCCUPANCY: f64 = 0.05;
/// Largest time-averaged |F_model - F_sim| / F_d after 120 s.
pub const FOOD: f64 = 0.05;
/// Largest |model - sim| / |sim| of V_f, E_e and m_v.
pub const MEASURE: f64 = 0.10;
/// Where |E_e| is below [`E_E_SMALL`], the absolute bound on E_e instead.
pub const E_E_ABS: f64 = 0.01;
pub const E_E_SMALL: f64 = 0.1;
/// Significance of a simulated RTSM - ARTM difference whose sign the model
/// must give.
pub const SIGN_ALPHA: f64 = 0.01;

/// One comparison judged against the targets.
#[derive(Clone, Debug, Serialize)]
#[allow(non_snake_case)]
pub struct Verdict {
    /// The state with the largest occupancy error, and that error (N_T).
    pub worst_state: &'static str,
    pub worst_state_error: f64,
    pub occupancy: bool,
    pub F: bool,
    pub V_f: bool,
    pub E_e: bool,
    pub m_v: bool,
}

impl Verdict {
    /// Every target met.
    pub fn all(&self) -> bool {
        self.occupancy && self.F && self.V_f && self.E_e && self.m_v
    }
}

/// Judges the model's prediction: its finite version for N_T robots, whose
/// mean curves, V_f, E_e and m_v over the sampled swarms are the model's
/// ensemble means (`Comparison::errors`; docs/model.md §13.4).
pub fn verdict(c: &Comparison) -> Verdict {
    verdict_of(c, &c.errors)
}

/// The same verdict for the deterministic rate equations (the dephased
/// curves and the equations' E_e and m_v; `Comparison::errors_mean_field`),
/// reported beside it.
pub fn verdict_mean_field(c: &Comparison) -> Verdict {
    verdict_of(c, &c.errors_mean_field)
}

fn verdict_of(c: &Comparison, e: &std::collections::BTreeMap<&'static str, f64>) -> Verdict {
    let (worst_state, worst_state_error) =
        c.states
            .iter()
            .map(|s| (*s, e[s]))
            .fold(
                ("", f64::NEG_INFINITY),
                |a, b| if b.1 > a.1 { b } else { a },
            );
    let e_e = if c.E_e_sim.mean.abs() < E_E_SMALL {
        e["E_e_abs"] <= E_E_ABS
    } else {
        e["E_e"] <= MEASURE
    };
    Verdict {
        worst_state,
        worst_state_error,
        occupancy: worst_state_error <= OCCUPANCY,
        F: e["F"] <= FOOD,
        V_f: e["V_f"] <= MEASURE,
        E_e: e_e,
        m_v: e["m_v"] <= MEASURE,
    }
}

/// Two-sided Welch p-value for the difference of two means.
pub fn welch_p(a: &Estimate, b: &Estimate) -> f64 {
    let (va, vb) = (a.sd * a.sd / a.n as f64, b.sd * b.sd / b.n as f64);
    if va + vb == 0.0 {
        return if a.mean == b.mean { 1.0 } else { 0.0 };
    }
    let t = (a.mean - b.mean) / (va + vb).sqrt();
    let df = (va + vb).powi(2) / (va * va / (a.n as f64 - 1.0) + vb * vb / (b.n as f64 - 1.0));
    let dist = StudentsT::new(0.0, 1.0, df).expect("df > 0");
    2.0 * (1.0 - dist.cdf(t.abs()))
}

/// One measure's RTSM - ARTM difference on one world.
#[derive(Clone, Debug, Serialize)]
pub struct SignCheck {
    pub measure: &'static str,
    pub simulated: f64,
    pub model: f64,
    pub p: f64,
    /// Whether Welch's test finds the simulated difference at p < 0.01.
    pub significant: bool,
    /// Whether the model gives its sign (true where not significant).
    pub ok: bool,
}

/// A measure of a comparison: its simulated estimate and the model's value.
type Measure = fn(&Comparison) -> (&Estimate, f64);

/// The sign checks of V_f, E_e and m_v between an RTSM and an ARTM
/// comparison of the same world.
pub fn sign_checks(rtsm: &Comparison, artm: &Comparison) -> Vec<SignCheck> {
    let measures: [(&'static str, Measure); 3] = [
        ("V_f", |c| (&c.V_f_sim, c.V_f_model)),
        ("E_e", |c| (&c.E_e_sim, c.E_e_model)),
        ("m_v", |c| (&c.m_v_final_sim, c.m_v_final_model)),
    ];
    measures
        .iter()
        .map(|(measure, get)| {
            let ((sr, mr), (sa, ma)) = (get(rtsm), get(artm));
            let p = welch_p(sr, sa);
            let (simulated, model) = (sr.mean - sa.mean, mr - ma);
            let significant = p < SIGN_ALPHA;
            SignCheck {
                measure,
                simulated,
                model,
                p,
                significant,
                ok: !significant || simulated.signum() == model.signum(),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn est(mean: f64, sd: f64, n: usize) -> Estimate {
        Estimate {
            mean,
            ci95: [mean; 2],
            ci99: [mean; 2],
            sd,
            n,
        }
    }

    #[test]
    fn welch_agrees_with_a_hand_computed_case() {
        // t = 1 / sqrt(0.01 + 0.01) = 7.07 on ~198 df: p ~ 3e-11.
        let p = welch_p(&est(1.0, 1.0, 100), &est(0.0, 1.0, 100));
        assert!(p < 1e-9 && p > 0.0, "p = {p}");
        // Equal means: p = 1.
        assert!((welch_p(&est(1.0, 1.0, 100), &est(1.0, 2.0, 50)) - 1.0).abs() < 1e-12);
        // t = 0.1 / sqrt(0.02): p ~ 0.48.
        let p = welch_p(&est(0.1, 1.0, 100), &est(0.0, 1.0, 100));
        assert!((p - 0.4807).abs() < 2e-3, "p = {p}");
    }
}
