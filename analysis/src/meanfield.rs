//! `analysis meanfield`: the mean-field model beside a simulated ensemble.
//!
//! Solves the model's rate equations (`model::solve`), samples the same
//! rates for a finite swarm (`model::finite`), runs the kernel `runs` times,
//! and prints the errors of both against the ensemble, with the issue's
//! thresholds beside them; `--json` writes the curves (docs/output.md).

use crate::cli::MeanfieldArgs;
use crate::config_file::load_config_single;
use crate::error::CliError;
use crate::output::write_output;
use kernel::{Config, PolicyKind};
use model::validation::{compare_solution, Comparison};
use model::{Options, Solution};
use std::time::Instant;

/// The thresholds the statistical suite holds the model to (issue 5).
pub const OCCUPANCY_THRESHOLD: f64 = 0.10;
pub const FOOD_THRESHOLD: f64 = 0.15;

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
    quiet: bool,
) -> Result<(Comparison, f64), CliError> {
    let (solution, ms) = timed_solve(cfg, policy, opts);
    let pb = crate::progress::runs(runs as u64, quiet);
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
    pb.finish_and_clear();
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
        "state", "mean-field", "in phase", "finite N", "threshold"
    );
    for s in &c.states {
        let (m, p, f) = (c.errors[s], c.errors_in_phase[s], c.errors_finite[s]);
        out += &format!(
            "{:<16}{:>10.3} {:<5}{:>8.3} {:<5}{:>8.3} {:<5}{:>8.2} N_T\n",
            s,
            m,
            verdict(m, OCCUPANCY_THRESHOLD),
            p,
            verdict(p, OCCUPANCY_THRESHOLD),
            f,
            verdict(f, OCCUPANCY_THRESHOLD),
            OCCUPANCY_THRESHOLD
        );
    }
    let (m, p, f) = (c.errors["F"], c.errors_in_phase["F"], c.errors_finite["F"]);
    out += &format!(
        "{:<16}{:>9.1} % {:<5}{:>7.1} % {:<5}{:>7.1} % {:<5}{:>9.0} %\n",
        "F after 120 s",
        100.0 * m,
        verdict(m, FOOD_THRESHOLD),
        100.0 * p,
        verdict(p, FOOD_THRESHOLD),
        100.0 * f,
        verdict(f, FOOD_THRESHOLD),
        100.0 * FOOD_THRESHOLD
    );
    let ci = |e: &model::validation::Estimate| {
        format!("{:.3} [99 % CI {:.3}, {:.3}]", e.mean, e.ci99[0], e.ci99[1])
    };
    out += &format!(
        "V_f   model {:.3} (finite N, {} samples; mean-field closure {:.3}), simulated {}\n",
        c.V_f_model,
        c.V_f_finite.n,
        c.V_f_mean_field,
        ci(&c.V_f_sim)
    );
    out += &format!(
        "m_v   model {:.2}, finite N {:.2}, simulated {}\n",
        c.m_v_final_model,
        c.m_v_final_finite.mean,
        ci(&c.m_v_final_sim)
    );
    out += &format!(
        "E_e   model {:.4}, simulated {}\n",
        c.E_e_model,
        ci(&c.E_e_sim)
    );
    let r = &c.rates;
    out += &format!(
        "runs' clock spread (sd): {:.0} s at {:.0} s, {:.0} s at the end (one item = {:.1} s of drain)\n",
        c.clock_sd_s.get(c.times.len() / 4).copied().unwrap_or(0.0),
        c.times.get(c.times.len() / 4).copied().unwrap_or(0.0),
        c.clock_sd_s.last().copied().unwrap_or(0.0),
        r.item_drain_s
    );
    out += &format!(
        "rates: sighting {:.4}/s roaming ({:.4}/s over the first minute out), trip success {:.3}, mean trip {:.1} s, \
         exit {:.1} s, delivery {:.1} s, homing {:.1} s (sliding at the rim {:.2} s; {:.1} % trapped there for {:.1} s), \
         {} fixed-point iterations\n",
        r.find_rate_uniform,
        r.find_rate,
        r.trip_success,
        r.mean_trip_s,
        r.exit_rim_s,
        r.delivery_s,
        r.homing_s,
        r.arrival_delay_s,
        100.0 * r.trapped_share,
        r.trap_s,
        r.iterations
    );
    out
}

/// The `meanfield` command: the table on stdout, the curves as JSON.
pub fn command(args: &MeanfieldArgs) -> Result<(), CliError> {
    let cfg = load_config_single(&args.config, &args.set)?;
    let opts = model::Options {
        stride: args.stride,
        depletion: !args.no_depletion,
        congestion: !args.no_congestion,
        food_spread: args.food_spread,
    };
    crate::study::set_threads(args.threads)?;
    let (comparison, ms) = run(
        &cfg,
        args.policy,
        args.runs as usize,
        args.first_seed,
        opts,
        args.quiet,
    )?;
    let label = args
        .config
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    print!("{}", table(&label, &comparison, ms));
    if let Some(path) = &args.json {
        let mut value = serde_json::to_value(&comparison).expect("serialises");
        let extra = serde_json::json!({
            "config": label,
            "config_hash": cfg.hash(),
            "solve_ms": ms,
            "options": {
                "stride": args.stride,
                "depletion": opts.depletion,
                "congestion": opts.congestion,
                "food_spread": opts.food_spread,
            },
            "thresholds": {
                "occupancy": OCCUPANCY_THRESHOLD,
                "F": FOOD_THRESHOLD,
            },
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
