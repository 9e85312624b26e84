//! `analysis bench`: the performance benchmark (not a test). Everything it
//! times is the real code path: the `paper` plan through
//! `replicate::execute`, single runs through `kernel::run_policy`.
//!
//! What it owns: the scaled scenarios (docs/model.md section 12), the
//! measurements, and their report. Each point of the scaling series runs
//! in a fresh child process (this binary re-invoked with the hidden
//! `bench-point` subcommand) so that its peak resident memory (`VmHWM` of
//! /proc/self/status) belongs to that point alone.

use crate::error::CliError;
use crate::output::write_output;
use crate::paper::built_in_scenarios;
use crate::replicate::{Plan, Seeding};
use kernel::trace::NoTrace;
use kernel::{Config, Integrator, PolicyKind, RunOptions};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;

/// The `bench` command: the table on stdout, the report as JSON.
pub fn command(
    json: Option<&Path>,
    max_n: usize,
    paper_runs: u64,
    stepped_runs: u64,
) -> Result<(), CliError> {
    let report = run(max_n, paper_runs, stepped_runs)?;
    print!("{}", table(&report));
    if let Some(path) = json {
        let text = serde_json::to_string_pretty(&report).expect("serialises") + "\n";
        write_output(path, text.as_bytes())?;
    }
    Ok(())
}

/// Robot counts of the scaling series (the paper's 15 times 10^0..10^4).
pub const SCALING_N: [usize; 5] = [15, 150, 1_500, 15_000, 150_000];

/// Mission length (control steps) of a scaling point: the paper's 1200 s
/// up to 1,500 robots, shorter above so the whole bench takes minutes.
pub fn scaling_mission_steps(n: usize) -> u64 {
    match n {
        0..=1_500 => 12_000,
        1_501..=15_000 => 3_000,
        _ => 600,
    }
}

/// The paper's 4 m scenario scaled to `n` robots at the paper's density:
/// side L sqrt(n/15), food 25 n/15, nest radius scaled with the side (so
/// it keeps its share of the area), and every F-related parameter (F(0),
/// F_d, buffer, the swarm's cost) times n/15 so each robot's energy
/// balance is the paper's.
pub fn scaled_config(base: &Config, n: usize, mission_steps: u64) -> Config {
    let s = n as f64 / base.n_robots as f64;
    let mut c = base.clone();
    c.n_robots = n;
    c.arena_side = base.arena_side * s.sqrt();
    c.nest_radius = base.nest_radius * s.sqrt();
    c.n_food = ((base.n_food as f64) * s).round() as usize;
    c.initial_food = base.initial_food * s;
    c.desired_food = base.desired_food * s;
    c.buffer_food = base.buffer_food * s;
    c.swarm_cost_per_step = base.swarm_cost_per_step * s;
    c.mission_steps = mission_steps;
    c
}

/// One point of the scaling series.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ScalingPoint {
    pub n_robots: usize,
    pub mission_s: f64,
    pub events: u64,
    /// Bookkeeping entries popped besides events (cell crossings, rejected
    /// decision candidates).
    pub bookkeeping: u64,
    pub wall_s: f64,
    pub ns_per_event: f64,
    pub peak_rss_bytes: u64,
    pub rss_per_robot_bytes: f64,
    pub grid_cells: usize,
}

/// The whole benchmark.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct BenchReport {
    pub threads: usize,
    /// Wall time of the `paper` plan (2 arenas x rtsm, artm x 100 runs).
    pub paper_wall_s: f64,
    /// One core, the paper's scale (both arenas, both policies).
    pub events_per_s: f64,
    pub ns_per_event: f64,
    pub scaling: Vec<ScalingPoint>,
    /// Stepped (dt = 0.1 s) wall over event-driven wall, same runs, one core.
    pub stepped_ratio: f64,
    pub stepped_runs: usize,
    pub stepped_wall_s: f64,
    pub event_wall_s: f64,
    /// The mean-field model's solve time per (arena, policy), median of 7.
    pub model_solve_ms: Vec<ModelSolve>,
}

/// One mean-field solve time.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ModelSolve {
    pub config: String,
    pub policy: String,
    pub ms: f64,
}

/// The idealised contact robot's worlds: the fixed-step reference models
/// only that robot, so the speed baseline compares both integrators on it.
const IDEAL_FIXTURES: [(&str, &str); 2] = [
    ("ideal-L4", include_str!("../../fixtures/ideal-L4.json")),
    ("ideal-L3", include_str!("../../fixtures/ideal-L3.json")),
];

/// RTSM and ARTM on built-in `fixtures`, `runs` per cell, derived seeds.
fn plan_of(fixtures: &[(&str, &str)], runs: u64) -> Result<Plan, CliError> {
    Ok(Plan {
        scenarios: built_in_scenarios(fixtures)?,
        policies: vec![PolicyKind::Rtsm, PolicyKind::Artm],
        runs,
        seeding: Seeding::Derived(1),
    })
}

/// Runs every job of `plan` one after the other on this thread with
/// `integrator`; returns (wall seconds, events).
fn serial(plan: &Plan, integrator: Integrator) -> Result<(f64, u64), CliError> {
    let opts = RunOptions {
        integrator,
        ..RunOptions::default()
    };
    let start = Instant::now();
    let mut events = 0;
    for job in plan.jobs(None) {
        let s = &plan.scenarios[job.scenario];
        let res = kernel::run_policy(
            &s.config,
            plan.policies[job.policy],
            plan.seed(job),
            &mut NoTrace,
            opts,
        )
        .map_err(|e| CliError::Failed(e.to_string()))?;
        events += res.summary.events;
    }
    Ok((start.elapsed().as_secs_f64(), events))
}

/// Peak resident set of this process (VmHWM), bytes.
pub fn peak_rss() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// The hidden `bench-point` subcommand: one scaled RTSM run, seed 1,
/// printed as one JSON line.
pub fn point(n: usize, mission_steps: u64) -> Result<(), CliError> {
    if n == 0 {
        return Err(CliError::Input("--n: must be at least 1".into()));
    }
    let base = Config::default();
    let cfg = scaled_config(&base, n, mission_steps);
    cfg.validate()
        .map_err(|e| CliError::Input(format!("scaled config for n = {n}: {e}")))?;
    let start = Instant::now();
    let res = kernel::run_policy(
        &cfg,
        PolicyKind::Rtsm,
        1,
        &mut NoTrace,
        RunOptions::default(),
    )
    .map_err(|e| CliError::Failed(e.to_string()))?;
    let wall = start.elapsed().as_secs_f64();
    let rss = peak_rss().unwrap_or(0);
    let p = ScalingPoint {
        n_robots: n,
        mission_s: cfg.duration(),
        events: res.summary.events,
        bookkeeping: res.cell_crossings + res.rejected_candidates + res.stale_events,
        wall_s: wall,
        ns_per_event: wall * 1e9 / res.summary.events.max(1) as f64,
        peak_rss_bytes: rss,
        rss_per_robot_bytes: rss as f64 / n as f64,
        grid_cells: res.grid_cells,
    };
    println!("{}", serde_json::to_string(&p).expect("serialises"));
    Ok(())
}

fn run_point(n: usize, steps: u64) -> Result<ScalingPoint, CliError> {
    let exe = std::env::current_exe()
        .map_err(|e| CliError::Failed(format!("bench: cannot find own binary: {e}")))?;
    let out = std::process::Command::new(exe)
        .args([
            "bench-point",
            "--n",
            &n.to_string(),
            "--mission-steps",
            &steps.to_string(),
        ])
        .output()
        .map_err(|e| CliError::Failed(format!("bench-point {n}: {e}")))?;
    if !out.status.success() {
        return Err(CliError::Failed(format!(
            "bench-point {n}: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        )));
    }
    serde_json::from_slice(&out.stdout)
        .map_err(|e| CliError::Failed(format!("bench-point {n}: bad output: {e}")))
}

/// Runs the benchmark. `max_n` caps the scaling series (for quick checks);
/// `paper_runs` is the runs per cell of the paper plan (100 for the real
/// figure) and `stepped_runs` per cell of the stepped comparison.
pub fn run(max_n: usize, paper_runs: u64, stepped_runs: u64) -> Result<BenchReport, CliError> {
    let threads = rayon::current_num_threads();
    eprintln!("bench: paper plan ({paper_runs} runs per cell, {threads} threads)");
    let plan = plan_of(&crate::paper::FIXTURES, paper_runs)?;
    let jobs = plan.jobs(None);
    let start = Instant::now();
    crate::replicate::execute(&plan, &jobs, RunOptions::default(), &|_| Ok(()))
        .map_err(CliError::Failed)?;
    let paper_wall_s = start.elapsed().as_secs_f64();

    eprintln!("bench: one core, paper scale");
    let (wall, events) = serial(&plan, Integrator::Event)?;
    let events_per_s = events as f64 / wall;

    eprintln!(
        "bench: stepped reference, dt = 0.1 s ({stepped_runs} runs per cell, idealised robot)"
    );
    let small = plan_of(&IDEAL_FIXTURES, stepped_runs)?;
    let (event_wall_s, _) = serial(&small, Integrator::Event)?;
    let (stepped_wall_s, _) = serial(&small, Integrator::Stepped { dt: 0.1 })?;

    eprintln!("bench: mean-field model solves");
    let mut model_solve_ms = Vec::new();
    for sc in built_in_scenarios(&crate::paper::FIXTURES)? {
        for policy in [PolicyKind::Rtsm, PolicyKind::Artm] {
            let (_, ms) =
                crate::meanfield::timed_solve(&sc.config, policy, model::Options::default());
            model_solve_ms.push(ModelSolve {
                config: sc.label.clone(),
                policy: policy.name().to_string(),
                ms,
            });
        }
    }

    let mut scaling = Vec::new();
    for &n in SCALING_N.iter().filter(|&&n| n <= max_n) {
        eprintln!("bench: scaling point N = {n}");
        scaling.push(run_point(n, scaling_mission_steps(n))?);
    }
    Ok(BenchReport {
        threads,
        paper_wall_s,
        events_per_s,
        ns_per_event: 1e9 / events_per_s,
        scaling,
        stepped_ratio: stepped_wall_s / event_wall_s,
        stepped_runs: small.jobs(None).len(),
        stepped_wall_s,
        event_wall_s,
        model_solve_ms,
    })
}

/// The human-readable report, with each target of issue 7 judged.
pub fn table(r: &BenchReport) -> String {
    let mut s = String::new();
    let verdict = |ok: bool| if ok { "met" } else { "NOT met" };
    s.push_str(&format!(
        "paper replication (400 runs, {} threads): {:.3} s wall   [target < 2 s: {}]\n",
        r.threads,
        r.paper_wall_s,
        verdict(r.paper_wall_s < 2.0)
    ));
    s.push_str(&format!(
        "paper scale, one core: {:.0} events/s, {:.0} ns/event\n",
        r.events_per_s, r.ns_per_event
    ));
    s.push_str(&format!(
        "stepped reference dt = 0.1 s, {} runs, one core: stepped {:.3} s, event {:.3} s, ratio {:.1}x   [target >= 10x: {}]\n\n",
        r.stepped_runs,
        r.stepped_wall_s,
        r.event_wall_s,
        r.stepped_ratio,
        verdict(r.stepped_ratio >= 10.0)
    ));
    for m in &r.model_solve_ms {
        s.push_str(&format!(
            "mean-field model, {} {}: solved in {:.1} ms (median of 7)\n",
            m.config, m.policy, m.ms
        ));
    }
    s.push('\n');
    s.push_str("scaling (RTSM, seed 1, paper density, fresh process per point)\n");
    s.push_str("       N  mission_s      events  bookkeeping    wall_s  ns/event  events/s   peak_rss_MB  B/robot  cells/side\n");
    for p in &r.scaling {
        s.push_str(&format!(
            "{:>8} {:>10.0} {:>11} {:>12} {:>9.3} {:>9.0} {:>9.0} {:>13.1} {:>8.0} {:>11}\n",
            p.n_robots,
            p.mission_s,
            p.events,
            p.bookkeeping,
            p.wall_s,
            p.ns_per_event,
            p.events as f64 / p.wall_s,
            p.peak_rss_bytes as f64 / 1e6,
            p.rss_per_robot_bytes,
            p.grid_cells
        ));
    }
    let at = |n: usize| r.scaling.iter().find(|p| p.n_robots == n);
    if let Some(p) = at(15_000) {
        let eps = p.events as f64 / p.wall_s;
        s.push_str(&format!(
            "\nN = 15,000: {eps:.0} events/s on one core   [target >= 1,000,000: {}]\n",
            verdict(eps >= 1e6)
        ));
    }
    if let (Some(a), Some(b)) = (at(1_500), at(150_000)) {
        let ratio = b.ns_per_event / a.ns_per_event;
        s.push_str(&format!(
            "ns/event N = 150,000 over N = 1,500: {ratio:.2}   [target <= 2: {}]\n",
            verdict(ratio <= 2.0)
        ));
    }
    if let Some(b) = at(150_000) {
        s.push_str(&format!(
            "memory at N = 150,000: {:.0} B/robot (peak RSS / N)   [target <= 2048: {}]\n",
            b.rss_per_robot_bytes,
            verdict(b.rss_per_robot_bytes <= 2048.0)
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `fixtures/scaled-1500.json` (what `view` and the browser test replay
    /// at 1,500 robots) is this module's scaling of the paper's 4 m arena.
    #[test]
    fn the_shipped_1500_robot_fixture_is_the_scaled_paper_arena() {
        let shipped = Config::from_json(include_str!("../../fixtures/scaled-1500.json")).unwrap();
        let base = Config::from_json(crate::paper::FIXTURES[0].1).unwrap();
        assert_eq!(shipped, scaled_config(&base, 1_500, 12_000));
    }
}
