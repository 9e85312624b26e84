//! The mean-field model on worlds it was not built on (issue 16).
//!
//! Design: `model::design::worlds` around `fixtures/paper-L4.json` (the
//! foot-bot), 16 worlds drawn once by a Latin hypercube with seed 16 over
//! robot count 5-30, arena side 2.5-6 m, nest radius 0.5-1 m, camera range
//! 0.5-1 m, T1, T2, T3 at 0.5x-2x and F_d 10-30, plus a starving and a
//! saturating anchor; for RTSM, ARTM and FRTM.
//!
//! Run in every CI build:
//! - the model solves on every (world, policy), 54 solves: finite curves,
//!   the occupancies summing to N_T at every output time (to 1e-6 N_T), and
//!   finite measures;
//! - the design holds both regimes the issue names, judged on 20 simulated
//!   runs per anchor (RTSM, seeds 1..=20): the `starve` world's ensemble
//!   mean F is below zero on at least 25 % of the output times after 120 s,
//!   the `saturate` world's within one item of F_d, or above, on at least
//!   90 % (`model::design::Regime`).
//!
//! Not yet met, so `#[ignore]`d (issue 16 is open; see docs/model.md
//! §13.5): issue 16's targets on every cell, each its own test, judged by
//! `model::targets::verdict` on 100 simulated runs per cell (seeds
//! 1..=100, cut from the 200 to keep the suite to a few minutes)
//! against the model's prediction, the mean of 1000 samples of its
//! finite version (docs/model.md §13.4). Run them with
//! `cargo test --release -p swarm-tests --test meanfield_design -- --ignored --nocapture`;
//! each prints how many cells meet its target and fails on any that does
//! not. Statistics: occupancy, time-averaged |model - ensemble mean| / N_T
//! per state, at most 0.05; F, time-averaged |F_model - F_mean| / F_d after
//! 120 s, at most 0.05; V_f, E_e, m_v, |model - mean| / |mean| at most 0.10
//! (E_e: |model - mean| at most 0.01 where |mean| < 0.1); signs: every
//! RTSM - ARTM difference of V_f, E_e or m_v that Welch's test finds at
//! p < 0.01 has the model's sign.

use kernel::{Config, PolicyKind};
use model::design::{self, FoodShares, Regime, World};
use model::targets::{self, Verdict};
use model::validation::{compare, Comparison};
use std::sync::OnceLock;
use swarm_tests::fixture;

const RUNS: usize = 100;
const REGIME_RUNS: usize = 20;
const FIRST_SEED: u64 = 1;

fn worlds() -> &'static [World] {
    static WORLDS: OnceLock<Vec<World>> = OnceLock::new();
    WORLDS.get_or_init(|| design::worlds(&fixture("paper-L4.json")))
}

fn world(name: &str) -> &'static World {
    worlds().iter().find(|w| w.name == name).expect("world")
}

#[test]
fn the_model_solves_on_every_world_and_policy() {
    for w in worlds() {
        for policy in PolicyKind::ALL {
            let s = model::solve(&w.cfg, policy, model::Options::default());
            let n = w.cfg.n_robots as f64;
            for (k, t) in s.times.iter().enumerate() {
                let total: f64 = s.occupancy.iter().map(|c| c[k]).sum();
                assert!(
                    (total - n).abs() <= 1e-6 * n,
                    "{} {policy}: {total} robots at t = {t}, not {n}",
                    w.name
                );
                assert!(s.food[k].is_finite() && s.m_v[k].is_finite());
            }
            for (what, x) in [("V_f", s.v_f), ("E_e", s.e_e), ("m_v", s.m_v_final)] {
                assert!(x.is_finite(), "{} {policy}: {what} = {x}", w.name);
            }
        }
    }
}

#[test]
fn the_design_holds_a_starving_and_a_saturating_world() {
    let shares = |name: &str| {
        let w = world(name);
        let c = compare(
            &w.cfg,
            PolicyKind::Rtsm,
            REGIME_RUNS,
            FIRST_SEED,
            model::Options::default(),
        )
        .expect("ensemble runs");
        FoodShares::of(&c, w.cfg.desired_food)
    };
    let s = shares("starve");
    assert_eq!(
        s.regime(),
        Regime::Starving,
        "starve: F < 0 on {:.2} of the late ticks",
        s.below_zero
    );
    let s = shares("saturate");
    assert_eq!(
        s.regime(),
        Regime::Saturated,
        "saturate: F >= F_d - 1 on {:.2} of the late ticks",
        s.at_desired
    );
}

struct Cell {
    world: &'static str,
    cfg: &'static Config,
    policy: PolicyKind,
    comparison: Comparison,
    verdict: Verdict,
}

/// Every (world, policy) comparison, computed once for the ignored tests.
fn cells() -> &'static [Cell] {
    static CELLS: OnceLock<Vec<Cell>> = OnceLock::new();
    CELLS.get_or_init(|| {
        let mut out = Vec::new();
        for w in worlds() {
            for policy in PolicyKind::ALL {
                let comparison =
                    compare(&w.cfg, policy, RUNS, FIRST_SEED, model::Options::default())
                        .expect("ensemble runs");
                let verdict = targets::verdict(&comparison);
                out.push(Cell {
                    world: &w.name,
                    cfg: &w.cfg,
                    policy,
                    comparison,
                    verdict,
                });
            }
        }
        out
    })
}

/// Prints how many cells meet `target`, then fails listing those that miss.
fn assert_every_cell(target: &str, met: fn(&Verdict) -> bool, show: fn(&Cell) -> String) {
    let cells = cells();
    let missed: Vec<String> = cells
        .iter()
        .filter(|c| !met(&c.verdict))
        .map(|c| format!("{} {}: {}", c.world, c.policy, show(c)))
        .collect();
    println!(
        "{target}: {} of {} (world, policy) cells meet the target",
        cells.len() - missed.len(),
        cells.len()
    );
    assert!(
        missed.is_empty(),
        "{target}: {} cells miss:\n{}",
        missed.len(),
        missed.join("\n")
    );
}

#[test]
#[ignore = "issue 16 open: the model misses this target on the foot-bot (docs/model.md §13.5)"]
fn occupancy_within_005_n_t_on_every_world() {
    assert_every_cell(
        "occupancy",
        |v| v.occupancy,
        |c| {
            format!(
                "{} {:.3} N_T",
                c.verdict.worst_state, c.verdict.worst_state_error
            )
        },
    );
}

#[test]
#[ignore = "issue 16 open: the model misses this target on the foot-bot (docs/model.md §13.5)"]
fn food_within_005_f_d_after_two_minutes_on_every_world() {
    assert_every_cell(
        "F",
        |v| v.F,
        |c| {
            format!(
                "{:.3} F_d (F_d = {})",
                c.comparison.errors["F"], c.cfg.desired_food
            )
        },
    );
}

#[test]
#[ignore = "issue 16 open: the model misses this target on the foot-bot (docs/model.md §13.5)"]
fn v_f_within_ten_percent_on_every_world() {
    assert_every_cell(
        "V_f",
        |v| v.V_f,
        |c| {
            format!(
                "model {:.3}, simulated {:.3}",
                c.comparison.V_f_model, c.comparison.V_f_sim.mean
            )
        },
    );
}

#[test]
#[ignore = "issue 16 open: the model misses this target on the foot-bot (docs/model.md §13.5)"]
fn e_e_within_ten_percent_or_001_on_every_world() {
    assert_every_cell(
        "E_e",
        |v| v.E_e,
        |c| {
            format!(
                "model {:.4}, simulated {:.4}",
                c.comparison.E_e_model, c.comparison.E_e_sim.mean
            )
        },
    );
}

#[test]
#[ignore = "issue 16 open: the model misses this target on the foot-bot (docs/model.md §13.5)"]
fn m_v_within_ten_percent_on_every_world() {
    assert_every_cell(
        "m_v",
        |v| v.m_v,
        |c| {
            format!(
                "model {:.1}, simulated {:.1}",
                c.comparison.m_v_final_model, c.comparison.m_v_final_sim.mean
            )
        },
    );
}

#[test]
#[ignore = "issue 16 open: the model misses this target on the foot-bot (docs/model.md §13.5)"]
fn signs_of_significant_rtsm_artm_differences() {
    let cells = cells();
    let find = |w: &str, p: PolicyKind| {
        &cells
            .iter()
            .find(|c| c.world == w && c.policy == p)
            .expect("cell")
            .comparison
    };
    let (mut significant, mut wrong) = (0, Vec::new());
    for w in worlds() {
        for s in targets::sign_checks(
            find(&w.name, PolicyKind::Rtsm),
            find(&w.name, PolicyKind::Artm),
        ) {
            significant += s.significant as usize;
            if !s.ok {
                wrong.push(format!(
                    "{} {}: simulated {:+.4}, model {:+.4} (p = {:.1e})",
                    w.name, s.measure, s.simulated, s.model, s.p
                ));
            }
        }
    }
    println!(
        "signs: {} of {significant} significant differences predicted",
        significant - wrong.len()
    );
    assert!(significant > 0, "no significant difference to check");
    assert!(wrong.is_empty(), "wrong signs:\n{}", wrong.join("\n"));
}
