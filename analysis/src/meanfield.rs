//! `analysis meanfield`: the mean-field model beside a simulated ensemble.
//!
//! Solves the model's rate equations (`model::solve`), samples the same
//! rates for a finite swarm (`model::finite`), runs the kernel `runs` times,
//! and prints the errors of both against the ensemble, with the targets
//! (`model::targets`) beside them; `--json` writes the curves
//! (docs/output.md). With `--design`, the same on every world of the
//! out-of-sample design (`model::design`) and every policy: one row per
//! (world, policy), the sign checks, and how many worlds meet each target.

use crate::cli::MeanfieldArgs;
use crate::config_file::load_config_single;
use crate::error::CliError;
use crate::output::write_output;
use kernel::{Config, PolicyKind};
use model::targets::{self, Verdict};
use model::validation::{compare_solution, Comparison};
use model::{Options, Solution};
use std::time::Instant;

/// How many solves the reported solve time is the median of.
const SOLVES: usize = 7;

/// Solves the model `SOLVES` times: the solution and the median wall time
/// of one solve, in milliseconds.
pub fn timed_solve(cfg: &Config, policy: PolicyKind, opts: Options) -> (Solution, f64) {
    let mut times = Vec::with_capacity(SOLVES);
    let mut solution = None;
    for _ in 0..SOLVES {
        let t = Instant::now();
        solution = Some(std::hint::black_box(model::solve(cfg, policy, opts)));
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    (solution.expect("SOLVES > 0"), times[SOLVES / 2])
}

/// Runs the comparison on the current rayon pool.
pub fn run(
    cfg: &Config,
    policy: PolicyKind,
    runs: usize,
    first_seed: u64,
    opts: Options,
    pb: &indicatif::ProgressBar,
) -> Result<(Comparison, f64), CliError> {
    let (solution, ms) = timed_solve(cfg, policy, opts);
    let comparison = compare_solution(
        cfg,
        policy,
        &solution,
        runs,
        first_seed,
        opts.stride,
        &|| pb.inc(1),
    )
    .map_err(|e| CliError::Failed(e.to_string()))?;
    Ok((comparison, ms))
}

/// The human-readable summary.
pub fn table(label: &str, c: &Comparison, solve_ms: f64) -> String {
    let mut out = String::new();
    let verdict = |x: f64, limit: f64| if x <= limit { "ok" } else { "ABOVE" };
    out += &format!(
        "{label} {}: model solved in {solve_ms:.1} ms (median of {SOLVES}); {} simulated runs, seeds {}..{}\n",
        c.policy,
        c.runs,
        c.first_seed,
        c.first_seed + c.runs as u64 - 1
    );
    out += &format!(
        "{:<16}{:>14}{:>14}{:>14}{:>12}\n",
        "state", "mean-field", "in phase", "finite N", "target"
    );
    out += "(judged: finite N, the model's prediction for N_T robots; mean-field: the rate equations, dephased; docs/model.md 13.4)\n";
    let row = |name: &str, key: &str, limit: f64, unit: &str| {
        let (m, p, f) = (
            c.errors_mean_field[key],
            c.errors_in_phase[key],
            c.errors[key],
        );
        format!(
            "{:<16}{:>10.3} {:<5}{:>8.3} {:<5}{:>8.3} {:<5}{:>8.2} {unit}\n",
            name,
            m,
            verdict(m, limit),
            p,
            verdict(p, limit),
            f,
            verdict(f, limit),
            limit
        )
    };
    for s in &c.states {
        out += &row(s, s, targets::OCCUPANCY, "N_T");
    }
    out += &row(
        "F after 120 s",
        "F",
        targets::FOOD,
        "F_d (|F_model - F_sim| / F_d)",
    );
    let (m, f) = (c.errors_mean_field["F_relative"], c.errors["F_relative"]);
    out += &format!(
        "{:<16}{:>9.1} %{:>14}{:>9.1} %  (relative to F_sim; no target)\n",
        "  relative",
        100.0 * m,
        "",
        100.0 * f
    );
    let ci = |e: &model::validation::Estimate| {
        format!("{:.3} [99 % CI {:.3}, {:.3}]", e.mean, e.ci99[0], e.ci99[1])
    };
    let judged = targets::verdict(c);
    let mark = |ok: bool| if ok { "ok" } else { "MISSED" };
    out += &format!(
        "V_f   model {:.3} (finite N, {} samples; mean-field closure {:.3}), simulated {}; error {:.1} % {} (target {:.0} %)\n",
        c.V_f_model,
        c.V_f_finite.n,
        c.V_f_mean_field,
        ci(&c.V_f_sim),
        100.0 * c.errors["V_f"],
        mark(judged.V_f),
        100.0 * targets::MEASURE
    );
    out += &format!(
        "m_v   model {:.2} (finite N; rate equations {:.2}), simulated {}; error {:.1} % {} (target {:.0} %)\n",
        c.m_v_final_model,
        c.m_v_final_mean_field,
        ci(&c.m_v_final_sim),
        100.0 * c.errors["m_v"],
        mark(judged.m_v),
        100.0 * targets::MEASURE
    );
    out += &format!(
        "E_e   model {:.4} (finite N; rate equations {:.4}), simulated {}; error {:.1} % / {:.4} absolute {} (target {:.0} %, or {} absolute where |E_e| < {})\n",
        c.E_e_model,
        c.E_e_mean_field,
        ci(&c.E_e_sim),
        100.0 * c.errors["E_e"],
        c.errors["E_e_abs"],
        mark(judged.E_e),
        100.0 * targets::MEASURE,
        targets::E_E_ABS,
        targets::E_E_SMALL
    );
    let r = &c.rates;
    out += &format!(
        "trip  model {:.1} s, simulated {:.1} s; success model {:.3}, simulated {:.3}\n",
        r.mean_trip_s, c.mean_trip_sim.mean, r.trip_success, c.trip_success_sim.mean
    );
    out += &format!(
        "runs' clock spread (sd): {:.0} s at {:.0} s, {:.0} s at the end (one item = {:.1} s of drain)\n",
        c.clock_sd_s.get(c.times.len() / 4).copied().unwrap_or(0.0),
        c.times.get(c.times.len() / 4).copied().unwrap_or(0.0),
        c.clock_sd_s.last().copied().unwrap_or(0.0),
        r.item_drain_s
    );
    out += &format!(
        "rates: sighting {:.4}/s roaming ({:.4}/s over the first minute out, {:.4}/s on the second leg), trip success {:.3}, mean trip {:.1} s, \
         exit {:.1} s, delivery {:.1} s, homing {:.1} s (sliding at the rim {:.2} s; {:.0} % of deliveries home by the gap they left through, {:.1} % of those held; {:.1} % of arrivals trapped there for {:.1} s), \
         {} fixed-point iterations\n",
        r.find_rate_uniform,
        r.find_rate,
        r.find_rate_second_leg,
        r.trip_success,
        r.mean_trip_s,
        r.exit_rim_s,
        r.delivery_s,
        r.homing_s,
        r.arrival_delay_s,
        100.0 * r.own_gap_share,
        100.0 * r.own_gap_held,
        100.0 * r.trapped_share,
        r.trap_s,
        r.iterations
    );
    out
}

/// The targets, as the JSON records them.
fn targets_json() -> serde_json::Value {
    serde_json::json!({
        "occupancy": targets::OCCUPANCY,
        "F": targets::FOOD,
        "measures": targets::MEASURE,
        "E_e_abs": targets::E_E_ABS,
        "E_e_abs_below": targets::E_E_SMALL,
        "sign_alpha": targets::SIGN_ALPHA,
    })
}

/// The `meanfield` command: the table on stdout, the curves as JSON; or,
/// with `--design`, every world of the design.
pub fn command(args: &MeanfieldArgs) -> Result<(), CliError> {
    let mut cfg = load_config_single(&args.config, &args.set)?;
    let opts = model::Options {
        stride: args.stride,
        depletion: !args.no_depletion,
        congestion: !args.no_congestion,
        food_spread: args.food_spread,
        crowd_exit: args.crowd_exit,
        gap_fills: args.gap_fills,
        chases: args.chases,
    };
    crate::study::set_threads(args.threads)?;
    let mut label = args
        .config
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    if args.design {
        return design_command(args, &cfg, &label, opts);
    }
    match args.worlds.as_slice() {
        [] => {}
        [name] => {
            cfg = design_world(&cfg, name)?;
            label = format!("{name} (around {label})");
        }
        _ => {
            return Err(CliError::Input(
                "--world: one world without --design (several only with it)".into(),
            ))
        }
    }
    let policy = args.policy.unwrap_or(PolicyKind::Rtsm);
    let pb = crate::progress::runs(args.runs, args.quiet);
    let (comparison, ms) = run(&cfg, policy, args.runs as usize, args.first_seed, opts, &pb)?;
    pb.finish_and_clear();
    print!("{}", table(&label, &comparison, ms));
    if let Some(path) = &args.json {
        let mut value = serde_json::to_value(&comparison).expect("serialises");
        let extra = serde_json::json!({
            "config": label,
            "config_hash": cfg.hash(),
            "solve_ms": ms,
            "options": options_json(args, opts),
            "verdict": targets::verdict(&comparison),
            "targets": targets_json(),
            "manifest": crate::report::build_manifest(),
        });
        if let (Some(obj), serde_json::Value::Object(more)) = (value.as_object_mut(), extra) {
            obj.extend(more);
        }
        let text = serde_json::to_string(&value).expect("serialises") + "\n";
        write_output(path, text.as_bytes())?;
    }
    Ok(())
}

fn options_json(args: &MeanfieldArgs, opts: Options) -> serde_json::Value {
    serde_json::json!({
        "stride": args.stride,
        "depletion": opts.depletion,
        "congestion": opts.congestion,
        "food_spread": opts.food_spread,
        "crowd_exit": opts.crowd_exit,
        "gap_fills": opts.gap_fills,
        "chases": opts.chases,
    })
}

/// One (world, policy) of the design: what the JSON keeps of it (the
/// errors and measures, not the curves).
#[derive(serde::Serialize)]
#[allow(non_snake_case)]
struct DesignCell {
    world: String,
    policy: &'static str,
    solve_ms: f64,
    errors: std::collections::BTreeMap<&'static str, f64>,
    verdict: Verdict,
    bias: std::collections::BTreeMap<&'static str, f64>,
    /// The same errors and verdict for the deterministic rate equations.
    errors_mean_field: std::collections::BTreeMap<&'static str, f64>,
    verdict_mean_field: Verdict,
    V_f_model: f64,
    V_f_sim: model::validation::Estimate,
    E_e_model: f64,
    E_e_sim: model::validation::Estimate,
    m_v_model: f64,
    m_v_sim: model::validation::Estimate,
    /// Share of the ticks after 120 s at which the ensemble's mean F is
    /// below zero (starving) or within one item of F_d or above (saturated).
    F_below_zero_share: f64,
    F_at_desired_share: f64,
    regime: model::design::Regime,
    mean_trip_model_s: f64,
    mean_trip_sim_s: f64,
    trip_success_model: f64,
    trip_success_sim: f64,
}

/// The world `name` of the design around `base`.
pub fn design_world(base: &kernel::Config, name: &str) -> Result<kernel::Config, CliError> {
    model::design::worlds(base)
        .into_iter()
        .find(|w| w.name == name)
        .map(|w| w.cfg)
        .ok_or_else(|| unknown_world(name))
}

/// The error for a `--world` the design does not have.
pub fn unknown_world(name: &str) -> CliError {
    CliError::Input(format!(
        "--world: no world '{name}' in the design (lhs-01..lhs-{:02}, starve, saturate)",
        model::design::DRAWN
    ))
}

fn design_command(
    args: &MeanfieldArgs,
    base: &Config,
    label: &str,
    opts: Options,
) -> Result<(), CliError> {
    let mut worlds = model::design::worlds(base);
    if !args.worlds.is_empty() {
        if let Some(bad) = args
            .worlds
            .iter()
            .find(|w| !worlds.iter().any(|x| &x.name == *w))
        {
            return Err(unknown_world(bad));
        }
        worlds.retain(|w| args.worlds.contains(&w.name));
    }
    let policies: Vec<PolicyKind> = match args.policy {
        Some(p) => vec![p],
        None => PolicyKind::ALL.to_vec(),
    };
    let pb = crate::progress::runs(
        args.runs * (worlds.len() * policies.len()) as u64,
        args.quiet,
    );
    let mut cells: Vec<DesignCell> = Vec::new();
    let mut comparisons: Vec<(String, PolicyKind, Comparison)> = Vec::new();
    for w in &worlds {
        for &policy in &policies {
            let (c, ms) = run(
                &w.cfg,
                policy,
                args.runs as usize,
                args.first_seed,
                opts,
                &pb,
            )
            .map_err(|e| CliError::Failed(format!("world {}, {policy}: {e}", w.name)))?;
            let shares = model::design::FoodShares::of(&c, w.cfg.desired_food);
            cells.push(DesignCell {
                world: w.name.clone(),
                policy: policy.name(),
                solve_ms: ms,
                errors: c.errors.clone(),
                verdict: targets::verdict(&c),
                bias: c.bias.clone(),
                errors_mean_field: c.errors_mean_field.clone(),
                verdict_mean_field: targets::verdict_mean_field(&c),
                V_f_model: c.V_f_model,
                V_f_sim: c.V_f_sim.clone(),
                E_e_model: c.E_e_model,
                E_e_sim: c.E_e_sim.clone(),
                m_v_model: c.m_v_final_model,
                m_v_sim: c.m_v_final_sim.clone(),
                F_below_zero_share: shares.below_zero,
                F_at_desired_share: shares.at_desired,
                regime: shares.regime(),
                mean_trip_model_s: c.rates.mean_trip_s,
                mean_trip_sim_s: c.mean_trip_sim.mean,
                trip_success_model: c.rates.trip_success,
                trip_success_sim: c.trip_success_sim.mean,
            });
            comparisons.push((w.name.clone(), policy, c));
        }
    }
    pb.finish_and_clear();
    let signs: Vec<(String, targets::SignCheck)> = worlds
        .iter()
        .flat_map(|w| {
            let find = |p: PolicyKind| {
                comparisons
                    .iter()
                    .find(|(n, q, _)| n == &w.name && *q == p)
                    .map(|x| &x.2)
            };
            match (find(PolicyKind::Rtsm), find(PolicyKind::Artm)) {
                (Some(r), Some(a)) => targets::sign_checks(r, a)
                    .into_iter()
                    .map(|s| (w.name.clone(), s))
                    .collect(),
                _ => Vec::new(),
            }
        })
        .collect();
    print!("{}", design_table(label, args, &worlds, &cells, &signs));
    let missed = cells.iter().filter(|c| !c.verdict.all()).count()
        + signs.iter().filter(|(_, s)| !s.ok).count();
    if let Some(path) = &args.json {
        let value = serde_json::json!({
            "config": label,
            "config_hash": base.hash(),
            "design_seed": model::design::SEED,
            "runs": args.runs,
            "first_seed": args.first_seed,
            "options": options_json(args, opts),
            "targets": targets_json(),
            "worlds": worlds,
            "cells": cells,
            "signs": signs.iter().map(|(w, s)| serde_json::json!({"world": w, "check": s})).collect::<Vec<_>>(),
            "manifest": crate::report::build_manifest(),
        });
        let text = serde_json::to_string(&value).expect("serialises") + "\n";
        write_output(path, text.as_bytes())?;
    }
    if missed > 0 {
        return Err(CliError::Failed(format!(
            "meanfield --design: {missed} (world, policy) cells or sign checks miss a target"
        )));
    }
    Ok(())
}

/// The design's table: the worlds, one row per (world, policy), the sign
/// checks and the counts.
fn design_table(
    label: &str,
    args: &MeanfieldArgs,
    worlds: &[model::design::World],
    cells: &[DesignCell],
    signs: &[(String, targets::SignCheck)],
) -> String {
    let mut out = format!(
        "out-of-sample design around {label} (Latin hypercube, seed {}): {} worlds, {} simulated runs per (world, policy), seeds {}..{}\n",
        model::design::SEED,
        worlds.len(),
        args.runs,
        args.first_seed,
        args.first_seed + args.runs - 1
    );
    out += &format!(
        "{:<9}{:>4}{:>6}{:>6}{:>6}{:>5}{:>6}{:>5}{:>5}\n",
        "world", "N", "L", "R", "cam", "T1", "T2", "T3", "F_d"
    );
    for w in worlds {
        let f = &w.factors;
        out += &format!(
            "{:<9}{:>4}{:>6.2}{:>6.2}{:>6.2}{:>5}{:>6}{:>5}{:>5.0}\n",
            w.name,
            f.n_robots,
            f.arena_side,
            f.nest_radius,
            f.camera_range,
            f.t1_steps,
            f.t2_steps,
            f.t3_steps,
            f.desired_food
        );
    }
    out += &format!(
        "\ntargets: state <= {} N_T, F <= {} F_d, V_f, E_e, m_v <= {:.0} % (E_e <= {} absolute where |E_e| < {}); * marks a miss\n",
        targets::OCCUPANCY,
        targets::FOOD,
        100.0 * targets::MEASURE,
        targets::E_E_ABS,
        targets::E_E_SMALL
    );
    out += &format!(
        "{:<9}{:<6}{:>18}{:>9}{:>17}{:>20}{:>17}{:>7}{:>7} {:<10}{:>12}{:>12}{:>9}\n",
        "world",
        "pol",
        "worst state",
        "F/F_d",
        "V_f mod/sim",
        "E_e mod/sim",
        "m_v mod/sim",
        "F<0",
        "F~F_d",
        "regime",
        "trip mod/sim",
        "ok mod/sim",
        "solve ms"
    );
    let star = |ok: bool| if ok { " " } else { "*" };
    for c in cells {
        let v = &c.verdict;
        out += &format!(
            "{:<9}{:<6}{:>8} {:.3}{} {:>7.3}{} {:>6.2}/{:<6.2}{} {:>8.4}/{:<8.4}{} {:>6.1}/{:<6.1}{} {:>5.2} {:>6.2} {:<10}{:>6.1}/{:<5.1}{:>6.2}/{:<5.2}{:>9.0}\n",
            c.world,
            c.policy,
            v.worst_state,
            v.worst_state_error,
            star(v.occupancy),
            c.errors["F"],
            star(v.F),
            c.V_f_model,
            c.V_f_sim.mean,
            star(v.V_f),
            c.E_e_model,
            c.E_e_sim.mean,
            star(v.E_e),
            c.m_v_model,
            c.m_v_sim.mean,
            star(v.m_v),
            c.F_below_zero_share,
            c.F_at_desired_share,
            c.regime.name(),
            c.mean_trip_model_s,
            c.mean_trip_sim_s,
            c.trip_success_model,
            c.trip_success_sim,
            c.solve_ms
        );
    }
    let significant: Vec<_> = signs.iter().filter(|(_, s)| s.significant).collect();
    out += &format!(
        "\nRTSM - ARTM differences significant at p < {} (Welch): {}; sign predicted for {}\n",
        targets::SIGN_ALPHA,
        significant.len(),
        significant.iter().filter(|(_, s)| s.ok).count()
    );
    for (w, s) in &significant {
        out += &format!(
            "  {:<9}{:<5} simulated {:+.4}, model {:+.4} (p = {:.1e}){}\n",
            w,
            s.measure,
            s.simulated,
            s.model,
            s.p,
            if s.ok { "" } else { "  WRONG SIGN" }
        );
    }
    let n = cells.len();
    let counts = |what: &str, verdicts: Vec<&Verdict>| {
        let count = |f: fn(&Verdict) -> bool| verdicts.iter().filter(|v| f(v)).count();
        format!(
            "{what} (of {n}): occupancy {}, F {}, V_f {}, E_e {}, m_v {}; all five {}\n",
            count(|v| v.occupancy),
            count(|v| v.F),
            count(|v| v.V_f),
            count(|v| v.E_e),
            count(|v| v.m_v),
            count(|v| v.all())
        )
    };
    out += &counts(
        "cells meeting each target",
        cells.iter().map(|c| &c.verdict).collect(),
    );
    out += &counts(
        "  the rate equations instead (dephased curves, their E_e and m_v)",
        cells.iter().map(|c| &c.verdict_mean_field).collect(),
    );
    let ms: Vec<f64> = cells.iter().map(|c| c.solve_ms).collect();
    if !ms.is_empty() {
        out += &format!(
            "solve time {:.0}-{:.0} ms (median of {SOLVES} per cell)\n",
            ms.iter().cloned().fold(f64::INFINITY, f64::min),
            ms.iter().cloned().fold(0.0, f64::max)
        );
    }
    out
}
