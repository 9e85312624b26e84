//! `analysis bench`: the performance benchmark (not a test). Everything it
//! times is the real code path: the `paper` plan through
//! `replicate::execute`, single runs through `kernel::run_policy`.
//!
//! What it owns: the scaled scenarios (docs/model.md section 12), the
//! measurements, the targets of issue 14 and their report. Each point of
//! the scaling series runs in a fresh child process (this binary
//! re-invoked with the hidden `bench-point` subcommand) so that its peak
//! resident memory (`VmHWM` of /proc/self/status) belongs to that point
//! alone. A point is run twice in its process, for the start-up
//! (`WARMUP_STEPS`) and for the whole mission: the difference is the cost
//! per event in the steady state, with the start-up (every robot in the
//! nest at t = 0) left out; both are reported.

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
    quiet: bool,
) -> Result<(), CliError> {
    let report = run(max_n, paper_runs, stepped_runs, quiet)?;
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
/// up to 1,500 robots, shorter above so the whole bench takes minutes,
/// but at least three times the start-up.
pub fn scaling_mission_steps(n: usize) -> u64 {
    match n {
        0..=1_500 => 12_000,
        1_501..=15_000 => 3_000,
        _ => 1_800,
    }
}

/// The start-up a scaling point measures apart: the first 60 s (all robots
/// leave the nest within T1 of each other, the densest the swarm gets).
pub const WARMUP_STEPS: u64 = 600;

/// The stepped-versus-event comparison at 1,500 robots: one run each, the
/// idealised robot at the paper's density, 300 s.
const STEPPED_N: usize = 1_500;
const STEPPED_N_STEPS: u64 = 3_000;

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
    /// Bookkeeping entries popped besides events: cell crossings, rejected
    /// decision candidates and stale predictions (each also below).
    pub bookkeeping: u64,
    pub cell_crossings: u64,
    pub rejected: u64,
    pub stale: u64,
    /// Rejected decision candidates per applied event.
    pub rejected_per_event: f64,
    pub wall_s: f64,
    /// Whole mission: wall time (bookkeeping included) per applied event.
    pub ns_per_event: f64,
    /// The start-up measured apart: its length, events and wall time.
    pub warmup_s: f64,
    pub warmup_events: u64,
    pub warmup_wall_s: f64,
    /// After the start-up: extra wall time per extra applied event of the
    /// whole mission over the start-up alone (bookkeeping included).
    pub steady_ns_per_event: f64,
    pub peak_rss_bytes: u64,
    pub rss_per_robot_bytes: f64,
    pub grid_cells: usize,
}

/// The whole benchmark.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct BenchReport {
    /// Every target of issue 14, judged.
    pub targets: Vec<Target>,
    pub threads: usize,
    /// Wall time of the `paper` plan (2 arenas x rtsm, artm x 100 runs).
    pub paper_wall_s: f64,
    /// One core, the paper's scale (both arenas, both policies).
    pub events_per_s: f64,
    pub ns_per_event: f64,
    /// Rejected decision candidates per applied event over the same runs'
    /// RTSM half (200 runs of 15 robots; RTSM rejects the most, ARTM and
    /// FRTM about 0.02), where a scaling point has one seed.
    #[serde(default)]
    pub paper_rejected_per_event: f64,
    pub scaling: Vec<ScalingPoint>,
    /// Stepped (dt = 0.1 s) wall over event-driven wall, same runs, one
    /// core, at the paper's 15 robots (the idealised robot: the stepped
    /// reference models only it).
    pub stepped_ratio: f64,
    pub stepped_runs: usize,
    pub stepped_wall_s: f64,
    pub event_wall_s: f64,
    /// The same at 1,500 robots (one 300 s run each, both on the grid).
    pub stepped_ratio_1500: f64,
    pub stepped_wall_s_1500: f64,
    pub event_wall_s_1500: f64,
    /// The mean-field model's solve time per (arena, policy), median of 7.
    pub model_solve_ms: Vec<ModelSolve>,
}

/// One target of issue 14: what is measured, the bound, and whether the
/// measurement meets it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Target {
    pub name: String,
    /// `<=` or `>=`.
    pub sense: String,
    pub bound: f64,
    /// `None`: not measured in this run (e.g. `--max-n` left the point out).
    pub measured: Option<f64>,
    pub met: Option<bool>,
}

impl Target {
    fn at_most(name: &str, bound: f64, measured: Option<f64>) -> Self {
        Target {
            name: name.into(),
            sense: "<=".into(),
            bound,
            measured,
            met: measured.map(|m| m <= bound),
        }
    }

    fn at_least(name: &str, bound: f64, measured: Option<f64>) -> Self {
        Target {
            name: name.into(),
            sense: ">=".into(),
            bound,
            measured,
            met: measured.map(|m| m >= bound),
        }
    }
}

/// The targets of issue 14 for a report's measurements. Costs per event
/// are judged after the start-up (`steady_ns_per_event`); the whole-run
/// figures are in the scaling table beside them.
fn targets(r: &BenchReport) -> Vec<Target> {
    let at = |n: usize| r.scaling.iter().find(|p| p.n_robots == n);
    let ns = |n: usize| at(n).map(|p| p.steady_ns_per_event);
    let mut t = vec![
        Target::at_most("ns_per_event N=15", 500.0, ns(15)),
        Target::at_most("ns_per_event N=1500", 500.0, ns(1_500)),
        Target::at_most("ns_per_event N=15000", 1_000.0, ns(15_000)),
        Target::at_most("ns_per_event N=150000", 1_000.0, ns(150_000)),
        Target::at_most(
            "ns_per_event N=150000 / N=1500",
            2.0,
            ns(150_000).zip(ns(1_500)).map(|(a, b)| a / b),
        ),
    ];
    for &n in &SCALING_N {
        t.push(Target::at_most(
            &format!("rejected_per_event N={n}"),
            1.0,
            at(n).map(|p| p.rejected_per_event),
        ));
    }
    t.push(Target::at_most(
        "rejected_per_event N=15, RTSM, paper plan",
        1.0,
        Some(r.paper_rejected_per_event),
    ));
    t.push(Target::at_least(
        "stepped_ratio N=15",
        5.0,
        Some(r.stepped_ratio),
    ));
    t.push(Target::at_least(
        "stepped_ratio N=1500",
        10.0,
        Some(r.stepped_ratio_1500),
    ));
    t.push(Target::at_most(
        "B_per_robot N=150000",
        2_048.0,
        at(150_000).map(|p| p.rss_per_robot_bytes),
    ));
    t.push(Target::at_most(
        "paper_wall_s (400 runs)",
        0.5,
        Some(r.paper_wall_s),
    ));
    t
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

/// What [`serial`] measured: wall seconds and applied events of every run,
/// and the RTSM runs' applied events and rejected decision candidates.
struct Serial {
    wall: f64,
    events: u64,
    rtsm_events: u64,
    rtsm_rejected: u64,
}

/// Runs every job of `plan` one after the other on this thread with
/// `integrator`.
fn serial(plan: &Plan, integrator: Integrator) -> Result<Serial, CliError> {
    let mut out = Serial {
        wall: 0.0,
        events: 0,
        rtsm_events: 0,
        rtsm_rejected: 0,
    };
    for job in plan.jobs(None) {
        let s = &plan.scenarios[job.scenario];
        let policy = plan.policies[job.policy];
        let (w, res) = timed_run(&s.config, policy, plan.seed(job), integrator)?;
        out.wall += w;
        out.events += res.summary.events;
        if policy == PolicyKind::Rtsm {
            out.rtsm_events += res.summary.events;
            out.rtsm_rejected += res.rejected_candidates;
        }
    }
    Ok(out)
}

/// Peak resident set of this process (VmHWM), bytes.
pub fn peak_rss() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// The hidden `bench-point` subcommand: one scaled RTSM run, seed 1,
/// printed as one JSON line; the start-up is run first on its own.
pub fn point(n: usize, mission_steps: u64) -> Result<(), CliError> {
    if n == 0 {
        return Err(CliError::Input("--n: must be at least 1".into()));
    }
    let base = Config::default();
    let cfg = scaled_config(&base, n, mission_steps);
    cfg.validate()
        .map_err(|e| CliError::Input(format!("scaled config for n = {n}: {e}")))?;
    let warmup_steps = WARMUP_STEPS.min(mission_steps);
    let rtsm = |cfg: &Config| timed_run(cfg, PolicyKind::Rtsm, 1, Integrator::Event);
    let warmup = rtsm(&scaled_config(&base, n, warmup_steps))?;
    let (wall, res) = rtsm(&cfg)?;
    let rss = peak_rss().unwrap_or(0);
    let events = res.summary.events;
    let steady_events = events.saturating_sub(warmup.1.summary.events).max(1);
    let p = ScalingPoint {
        n_robots: n,
        mission_s: cfg.duration(),
        events,
        bookkeeping: res.cell_crossings + res.rejected_candidates + res.stale_events,
        cell_crossings: res.cell_crossings,
        rejected: res.rejected_candidates,
        stale: res.stale_events,
        rejected_per_event: res.rejected_candidates as f64 / events.max(1) as f64,
        wall_s: wall,
        ns_per_event: wall * 1e9 / events.max(1) as f64,
        warmup_s: warmup_steps as f64 * cfg.control_period,
        warmup_events: warmup.1.summary.events,
        warmup_wall_s: warmup.0,
        steady_ns_per_event: (wall - warmup.0).max(0.0) * 1e9 / steady_events as f64,
        peak_rss_bytes: rss,
        rss_per_robot_bytes: rss as f64 / n as f64,
        grid_cells: res.grid_cells,
    };
    println!("{}", serde_json::to_string(&p).expect("serialises"));
    Ok(())
}

/// One run with `integrator`, untraced: its wall seconds and result.
fn timed_run(
    cfg: &Config,
    policy: PolicyKind,
    seed: u64,
    integrator: Integrator,
) -> Result<(f64, kernel::RunResult), CliError> {
    let opts = RunOptions {
        integrator,
        ..RunOptions::default()
    };
    let start = Instant::now();
    let res = kernel::run_policy(cfg, policy, seed, &mut NoTrace, opts)
        .map_err(|e| CliError::Failed(e.to_string()))?;
    Ok((start.elapsed().as_secs_f64(), res))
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
pub fn run(
    max_n: usize,
    paper_runs: u64,
    stepped_runs: u64,
    quiet: bool,
) -> Result<BenchReport, CliError> {
    let threads = rayon::current_num_threads();
    let points: Vec<usize> = SCALING_N.iter().copied().filter(|&n| n <= max_n).collect();
    let pb = crate::progress::stages(5 + points.len() as u64, quiet);
    pb.set_message(format!(
        "paper plan ({paper_runs} runs per cell, {threads} threads)"
    ));
    let plan = plan_of(&crate::paper::FIXTURES, paper_runs)?;
    let jobs = plan.jobs(None);
    let start = Instant::now();
    crate::replicate::execute(&plan, &jobs, RunOptions::default(), &|_| Ok(()))
        .map_err(CliError::Failed)?;
    let paper_wall_s = start.elapsed().as_secs_f64();

    pb.inc(1);
    pb.set_message("one core, paper scale");
    let one_core = serial(&plan, Integrator::Event)?;
    let events_per_s = one_core.events as f64 / one_core.wall;

    pb.inc(1);
    pb.set_message(format!(
        "stepped reference, dt = 0.1 s ({stepped_runs} runs per cell, idealised robot)"
    ));
    let small = plan_of(&IDEAL_FIXTURES, stepped_runs)?;
    let event_wall_s = serial(&small, Integrator::Event)?.wall;
    let stepped_wall_s = serial(&small, Integrator::Stepped { dt: 0.1 })?.wall;

    pb.inc(1);
    pb.set_message(format!("stepped reference, dt = 0.1 s, N = {STEPPED_N}"));
    let ideal = Config::from_json(IDEAL_FIXTURES[0].1)
        .map_err(|e| CliError::Failed(format!("{}: {e}", IDEAL_FIXTURES[0].0)))?;
    let big = scaled_config(&ideal, STEPPED_N, STEPPED_N_STEPS);
    let (event_wall_s_1500, _) = timed_run(&big, PolicyKind::Rtsm, 1, Integrator::Event)?;
    let stepped = Integrator::Stepped { dt: 0.1 };
    let (stepped_wall_s_1500, _) = timed_run(&big, PolicyKind::Rtsm, 1, stepped)?;

    pb.inc(1);
    pb.set_message("mean-field model solves");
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
    for &n in &points {
        pb.inc(1);
        pb.set_message(format!("scaling point N = {n}"));
        scaling.push(run_point(n, scaling_mission_steps(n))?);
    }
    pb.finish_and_clear();
    let mut report = BenchReport {
        targets: Vec::new(),
        threads,
        paper_wall_s,
        events_per_s,
        ns_per_event: 1e9 / events_per_s,
        paper_rejected_per_event: one_core.rtsm_rejected as f64
            / one_core.rtsm_events.max(1) as f64,
        scaling,
        stepped_ratio: stepped_wall_s / event_wall_s,
        stepped_runs: small.jobs(None).len(),
        stepped_wall_s,
        event_wall_s,
        stepped_ratio_1500: stepped_wall_s_1500 / event_wall_s_1500,
        stepped_wall_s_1500,
        event_wall_s_1500,
        model_solve_ms,
    };
    report.targets = targets(&report);
    Ok(report)
}

/// The human-readable report: the measurements, then every target of
/// issue 14 judged.
pub fn table(r: &BenchReport) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "paper replication (400 runs, {} threads): {:.3} s wall\n",
        r.threads, r.paper_wall_s
    ));
    s.push_str(&format!(
        "paper scale, one core: {:.0} events/s, {:.0} ns/event; RTSM: {:.3} rejected candidates/event\n",
        r.events_per_s, r.ns_per_event, r.paper_rejected_per_event
    ));
    s.push_str(&format!(
        "stepped reference dt = 0.1 s, idealised robot, one core: N = 15 ({} runs) stepped {:.3} s, event {:.3} s, ratio {:.1}x; N = {STEPPED_N} (one 300 s run) stepped {:.3} s, event {:.3} s, ratio {:.1}x\n\n",
        r.stepped_runs,
        r.stepped_wall_s,
        r.event_wall_s,
        r.stepped_ratio,
        r.stepped_wall_s_1500,
        r.event_wall_s_1500,
        r.stepped_ratio_1500,
    ));
    for m in &r.model_solve_ms {
        s.push_str(&format!(
            "mean-field model, {} {}: solved in {:.1} ms (median of 7)\n",
            m.config, m.policy, m.ms
        ));
    }
    s.push('\n');
    s.push_str("scaling (RTSM, seed 1, paper density, fresh process per point; ns/event: wall, bookkeeping included, per applied event; steady: after the first 60 s)\n");
    s.push_str("       N  mission_s      events  bookkeeping  rejected/ev    wall_s  ns/event  steady_ns/ev  startup_ns/ev   peak_rss_MB  B/robot  cells/side\n");
    for p in &r.scaling {
        s.push_str(&format!(
            "{:>8} {:>10.0} {:>11} {:>12} {:>12.2} {:>9.3} {:>9.0} {:>13.0} {:>14.0} {:>13.1} {:>8.0} {:>11}\n",
            p.n_robots,
            p.mission_s,
            p.events,
            p.bookkeeping,
            p.rejected_per_event,
            p.wall_s,
            p.ns_per_event,
            p.steady_ns_per_event,
            p.warmup_wall_s * 1e9 / p.warmup_events.max(1) as f64,
            p.peak_rss_bytes as f64 / 1e6,
            p.rss_per_robot_bytes,
            p.grid_cells
        ));
    }
    s.push_str("\ntargets (issue 14)\n");
    for t in &r.targets {
        let (measured, verdict) = match (t.measured, t.met) {
            (Some(m), Some(ok)) => (format!("{m:.3}"), if ok { "met" } else { "NOT met" }),
            _ => ("-".to_string(), "not measured"),
        };
        s.push_str(&format!(
            "  {:<34} {:>12}   [target {} {}: {}]\n",
            t.name, measured, t.sense, t.bound, verdict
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

    fn point(n: usize, steady: f64, rejected_per_event: f64, rss: f64) -> ScalingPoint {
        ScalingPoint {
            n_robots: n,
            mission_s: 60.0,
            events: 100,
            bookkeeping: 0,
            cell_crossings: 0,
            rejected: 0,
            stale: 0,
            rejected_per_event,
            wall_s: 1.0,
            ns_per_event: 1e7,
            warmup_s: 60.0,
            warmup_events: 10,
            warmup_wall_s: 0.1,
            steady_ns_per_event: steady,
            peak_rss_bytes: 0,
            rss_per_robot_bytes: rss,
            grid_cells: 1,
        }
    }

    /// Each target is judged on its own figure, against its own bound and
    /// sense; a point left out by `--max-n` is "not measured", never met.
    #[test]
    fn targets_are_judged_on_their_figures() {
        let mut r = BenchReport {
            targets: Vec::new(),
            threads: 2,
            paper_wall_s: 0.4,
            events_per_s: 1e6,
            ns_per_event: 1e3,
            paper_rejected_per_event: 0.5,
            scaling: vec![point(15, 400.0, 1.5, 1e5), point(1_500, 600.0, 0.0, 4e3)],
            stepped_ratio: 6.0,
            stepped_runs: 100,
            stepped_wall_s: 6.0,
            event_wall_s: 1.0,
            stepped_ratio_1500: 9.0,
            stepped_wall_s_1500: 9.0,
            event_wall_s_1500: 1.0,
            model_solve_ms: Vec::new(),
        };
        r.targets = targets(&r);
        let met = |name: &str| r.targets.iter().find(|t| t.name == name).unwrap().met;
        assert_eq!(met("ns_per_event N=15"), Some(true));
        assert_eq!(met("ns_per_event N=1500"), Some(false));
        assert_eq!(met("ns_per_event N=150000"), None);
        assert_eq!(met("ns_per_event N=150000 / N=1500"), None);
        assert_eq!(met("rejected_per_event N=15"), Some(false));
        assert_eq!(met("rejected_per_event N=1500"), Some(true));
        assert_eq!(met("rejected_per_event N=15, RTSM, paper plan"), Some(true));
        assert_eq!(met("stepped_ratio N=15"), Some(true));
        assert_eq!(met("stepped_ratio N=1500"), Some(false));
        assert_eq!(met("paper_wall_s (400 runs)"), Some(true));
        assert_eq!(met("B_per_robot N=150000"), None);
        assert!(table(&r).contains("[target <= 500: NOT met]"));
    }
}
