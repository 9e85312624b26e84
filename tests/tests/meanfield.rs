//! The mean-field model against simulated ensembles (issue 5).
//!
//! Sample: for each fixture (ideal-L4, ideal-L3: the model is derived for
//! the idealised contact robot; docs/model.md section 13) and policy (RTSM, ARTM),
//! 200 kernel runs with seeds 1..=200, and 1000 samples of the model's
//! finite-swarm version. Statistics, each computed by
//! `model::validation::compare` exactly as `analysis meanfield` prints it:
//! - occupancy error per state: the time average (one point per second)
//!   of |model - ensemble mean| / N_T;
//! - F error: the time average after t = 120 s of |F_model - F_mean| / F_mean
//!   (`errors["F_relative"]`; issue 16's error in items is judged on the
//!   design, `meanfield_design.rs`);
//! - V_f: the model's eq. 9 (a measure of each run's fluctuations, which
//!   the model takes from its finite version: docs/model.md §13.4) against
//!   the ensemble's Student-t 99 % interval;
//! - signs: of the RTSM - ARTM difference of the ensemble means of V_f and
//!   m_v, where Welch's test finds it at p < 0.01.
//!
//! The criteria are occupancy error <= 0.10 N_T in every state, F
//! error <= 15 %, V_f inside the widened 99 % interval, and both signs.
//! They are judged on both of the model's accounts of the ensemble mean:
//! the rate equations' curves averaged over the runs' clock spread
//! ("mean-field", `model::dephase`) and the same rates sampled for 15
//! robots ("finite", the model's prediction since issue 16: V_f and the
//! m_v sign are its). The rate equations' own curves ("in phase", one
//! run's course) are checked where they explain the dephasing.
//! The tests below assert every criterion in every cell.

use kernel::{Config, PolicyKind};
use model::targets::welch_p;
use model::validation::{compare, occupancy_error, Comparison};
use std::sync::OnceLock;
use swarm_tests::fixture;

const RUNS: usize = 200;
const FIRST_SEED: u64 = 1;
/// Occupancy threshold (fraction of N_T) and F threshold (relative).
const OCCUPANCY: f64 = 0.10;
const FOOD: f64 = 0.15;
/// The model tolerance that widens the ensemble's 99 % interval for V_f:
/// the finite version's runs have the right fluctuations only as far as
/// its rates are right, which the occupancy and F errors put at a few
/// per cent; this allows 10 %.
const V_F_TOLERANCE: f64 = 0.10;
/// Significance for the sign checks.
const ALPHA: f64 = 0.01;

struct Cell {
    fixture: &'static str,
    policy: PolicyKind,
    comparison: Comparison,
}

/// The four comparisons, computed once for every test of this file.
fn cells() -> &'static [Cell] {
    static CELLS: OnceLock<Vec<Cell>> = OnceLock::new();
    CELLS.get_or_init(|| {
        let mut out = Vec::new();
        for fixture_name in ["ideal-L4", "ideal-L3"] {
            let cfg: Config = fixture(&format!("{fixture_name}.json"));
            for policy in [PolicyKind::Rtsm, PolicyKind::Artm] {
                let comparison = compare(&cfg, policy, RUNS, FIRST_SEED, model::Options::default())
                    .expect("ensemble runs");
                out.push(Cell {
                    fixture: fixture_name,
                    policy,
                    comparison,
                });
            }
        }
        out
    })
}

fn cell(fixture: &str, policy: PolicyKind) -> &'static Comparison {
    &cells()
        .iter()
        .find(|c| c.fixture == fixture && c.policy == policy)
        .expect("cell")
        .comparison
}

/// Which occupancy error: (fixture, policy, version, state).
type Key = (&'static str, &'static str, &'static str, &'static str);

const STATES: [&str; 6] = ["wait", "search", "capture", "delivery", "return", "deposit"];

/// Every (cell, version, state) occupancy error with its label.
fn occupancy_errors(which: &'static str) -> Vec<(Key, f64)> {
    let mut out = Vec::new();
    for c in cells() {
        let errors = match which {
            "mean-field" => &c.comparison.errors_mean_field,
            "in phase" => &c.comparison.errors_in_phase,
            _ => &c.comparison.errors,
        };
        for state in STATES {
            out.push(((c.fixture, c.policy.name(), which, state), errors[state]));
        }
    }
    out
}

#[test]
fn occupancy_within_threshold() {
    // The model's prediction: 4 cells x 6 states = 24 errors, no exception.
    for (key, e) in occupancy_errors("mean-field") {
        assert!(e <= OCCUPANCY, "{key:?}: error {e:.3} N_T > {OCCUPANCY}");
    }
}

#[test]
fn finite_swarm_occupancy_within_threshold() {
    for (key, e) in occupancy_errors("finite") {
        assert!(e <= OCCUPANCY, "{key:?}: error {e:.3} N_T > {OCCUPANCY}");
    }
}

#[test]
fn food_within_fifteen_percent_after_two_minutes() {
    for c in cells() {
        for (which, errors) in [
            ("mean-field", &c.comparison.errors_mean_field),
            ("in phase", &c.comparison.errors_in_phase),
            ("finite", &c.comparison.errors),
        ] {
            let e = errors["F_relative"];
            assert!(
                e <= FOOD,
                "{} {} F ({which}): {e:.3} > {FOOD}",
                c.fixture,
                c.policy
            );
        }
    }
}

/// How much worse than the in-phase curves the dephased ones may be, where
/// the equations settle on a fixed point and dephasing has little to do.
const DEPHASING_SLACK: f64 = 0.005;

#[test]
fn dephasing_explains_the_in_phase_error() {
    // The rate equations' own curves cycle where the runs do (ARTM at
    // L = 4 m, in-phase errors above 0.2 N_T); averaging them over the
    // runs' clock spread must bring Wait and Search within the threshold
    // there, and may not make any cell worse by more than the slack, or
    // the phase-diffusion account of docs/model.md §13.4 is wrong.
    let mut cycling = 0;
    for c in cells() {
        for state in ["wait", "search"] {
            let (phase, mean) = (
                c.comparison.errors_in_phase[state],
                c.comparison.errors_mean_field[state],
            );
            assert!(
                mean <= phase + DEPHASING_SLACK,
                "{} {} {state}: dephased {mean:.3} worse than in-phase {phase:.3}",
                c.fixture,
                c.policy
            );
            if phase > OCCUPANCY {
                cycling += 1;
                assert!(mean <= OCCUPANCY);
            }
        }
    }
    assert!(
        cycling > 0,
        "no cell cycles: the dephasing test has nothing to test"
    );
}

/// How far the dephased curves may lie from the mean of the finite swarm
/// sampled with the same rates (time-averaged |difference| / N_T): about
/// one robot.
const DEPHASED_VS_FINITE: f64 = 0.07;

#[test]
fn dephased_curves_match_the_finite_swarm() {
    // A check of the phase-diffusion derivation that does not involve the
    // kernel: the same rates, sampled for 15 robots (1000 samples), have an
    // ensemble mean the dephased curves must follow in every state. Measured
    // today: at most 0.025 N_T in any state and cell; the in-phase curves
    // are up to 0.22 N_T away.
    for c in cells() {
        let cmp = &c.comparison;
        let n_total: f64 = STATES.iter().map(|s| cmp.model[*s][0]).sum();
        for state in STATES {
            let gap = occupancy_error(&cmp.model[state], &cmp.finite_mean[state], n_total);
            assert!(
                gap <= DEPHASED_VS_FINITE,
                "{} {} {state}: dephased curve {gap:.3} N_T from the finite swarm",
                c.fixture,
                c.policy
            );
        }
    }
}

#[test]
fn v_f_inside_the_widened_interval() {
    for (fixture, policy) in [
        ("ideal-L4", PolicyKind::Rtsm),
        ("ideal-L4", PolicyKind::Artm),
        ("ideal-L3", PolicyKind::Rtsm),
        ("ideal-L3", PolicyKind::Artm),
    ] {
        let c = cell(fixture, policy);
        let [lo, hi] = c.V_f_sim.ci99;
        let (lo, hi) = (lo * (1.0 - V_F_TOLERANCE), hi * (1.0 + V_F_TOLERANCE));
        assert!(
            (lo..=hi).contains(&c.V_f_model),
            "{fixture} {policy}: V_f model {:.3} outside [{lo:.3}, {hi:.3}]",
            c.V_f_model
        );
    }
}

/// The model must give the sign of RTSM - ARTM in `measure` in every arena
/// where the simulated difference is significant (Welch, p < ALPHA), and
/// at least one arena must qualify.
fn assert_sign_of_difference(
    measure: &str,
    sim: fn(&Comparison) -> &model::validation::Estimate,
    model: fn(&Comparison) -> f64,
) {
    let mut checked = 0;
    for fixture in ["ideal-L4", "ideal-L3"] {
        let (r, a) = (
            cell(fixture, PolicyKind::Rtsm),
            cell(fixture, PolicyKind::Artm),
        );
        if welch_p(sim(r), sim(a)) >= ALPHA {
            continue;
        }
        checked += 1;
        let (s, m) = (sim(r).mean - sim(a).mean, model(r) - model(a));
        assert_eq!(
            s.signum(),
            m.signum(),
            "{fixture}: RTSM - ARTM in {measure} is {s:.3} simulated, {m:.3} in the model"
        );
    }
    assert!(
        checked > 0,
        "no arena shows a significant {measure} difference"
    );
}

#[test]
fn sign_of_the_v_f_difference() {
    assert_sign_of_difference("V_f", |c| &c.V_f_sim, |c| c.V_f_model);
}

#[test]
fn sign_of_the_m_v_difference() {
    // m_v: avoidances per robot at the end of the mission.
    assert_sign_of_difference("m_v", |c| &c.m_v_final_sim, |c| c.m_v_final_model);
}
