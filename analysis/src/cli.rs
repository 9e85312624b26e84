//! Argument parsing and the subcommands.

use crate::output::write_atomic;
use crate::replicate::{Plan, RunRecord, Scenario, Seeding};
use crate::report::{ConfigInfo, Manifest, Report};
use clap::{Parser, Subcommand};
use kernel::trace::{JsonLines, NoTrace};
use kernel::trace_check::{self, Limits};
use kernel::{Config, PolicyKind, RunOptions};
use std::fmt;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// An error that ends the program: bad input (exit 2) or a failed run (exit 1).
#[derive(Debug)]
pub enum CliError {
    /// The user's input is wrong: arguments, files, configs.
    Input(String),
    /// The work itself failed.
    Failed(String),
}

impl CliError {
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Input(_) => 2,
            CliError::Failed(_) => 1,
        }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CliError::Input(m) | CliError::Failed(m) => f.write_str(m),
        }
    }
}

#[derive(Parser)]
#[command(
    name = "analysis",
    version,
    about = "Event-driven foraging swarm: runs, traces, checks"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Args)]
struct RunArgs {
    /// Scenario config (JSON), e.g. fixtures/paper-L4.json.
    #[arg(long)]
    config: PathBuf,
    /// Allocation policy.
    #[arg(long, default_value = "frtm")]
    policy: PolicyKind,
    /// Run seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Re-verify the world after every event (slow; for debugging).
    #[arg(long)]
    check_invariants: bool,
    #[command(flatten)]
    integrator: IntegratorArgs,
}

/// Which integrator advances time.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum IntegratorKind {
    /// Exact, event to event.
    Event,
    /// The fixed-step reference (moves by v dt, tests contacts every step).
    Stepped,
}

#[derive(clap::Args, Clone, Copy)]
pub struct IntegratorArgs {
    /// Time integration: exact events (default) or the fixed-step reference.
    #[arg(long, value_enum, default_value = "event")]
    integrator: IntegratorKind,
    /// Step of the stepped integrator, seconds (default 0.1; needs --integrator stepped).
    #[arg(long)]
    dt: Option<f64>,
}

impl IntegratorArgs {
    /// The kernel's integrator, or a one-line error naming the bad flag.
    pub fn resolve(&self) -> Result<kernel::Integrator, CliError> {
        match (self.integrator, self.dt) {
            (IntegratorKind::Event, None) => Ok(kernel::Integrator::Event),
            (IntegratorKind::Event, Some(_)) => Err(CliError::Input(
                "--dt: only the stepped integrator has a step (add --integrator stepped)".into(),
            )),
            (IntegratorKind::Stepped, dt) => {
                let dt = dt.unwrap_or(0.1);
                if !(dt.is_finite() && dt > 0.0 && dt <= 10.0) {
                    return Err(CliError::Input(format!(
                        "--dt {dt}: must be a number of seconds in (0, 10]"
                    )));
                }
                Ok(kernel::Integrator::Stepped { dt })
            }
        }
    }
}

#[derive(clap::Args)]
struct StudyArgs {
    /// Policies, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "rtsm,artm")]
    policy: Vec<PolicyKind>,
    /// Runs per (config, policy).
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..))]
    runs: u64,
    /// Base seed; run seeds are derived from (base, config hash, policy, run index).
    #[arg(long, default_value_t = 1, conflicts_with = "first_seed")]
    seed: u64,
    /// Use consecutive seeds first_seed, first_seed + 1, ... in every cell instead.
    #[arg(long)]
    first_seed: Option<u64>,
    /// Worker threads (results never depend on it).
    #[arg(long)]
    threads: Option<usize>,
    /// Write the JSON report here (`-` for stdout); with --shard, the shard's JSON Lines.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Write tidy CSV (runs.csv, series.csv: per-tick F and m_v, mean and 95 % band) here.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Run only the runs with index = I mod N (`I/N`); needs --json.
    #[arg(long, value_parser = parse_shard)]
    shard: Option<(u64, u64)>,
    /// Add a bootstrap percentile interval from this many resamples.
    #[arg(long)]
    bootstrap: Option<usize>,
    /// Append every finished run to this JSON Lines journal; rerunning the
    /// same command with it computes only the runs it lacks.
    #[arg(long)]
    journal: Option<PathBuf>,
    /// Re-verify the world after every event (slow; for debugging).
    #[arg(long)]
    check_invariants: bool,
    #[command(flatten)]
    integrator: IntegratorArgs,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

fn parse_shard(s: &str) -> Result<(u64, u64), String> {
    let bad = || format!("'{s}' is not I/N with 0 <= I < N");
    let (i, n) = s.split_once('/').ok_or_else(bad)?;
    let (i, n): (u64, u64) = (i.parse().map_err(|_| bad())?, n.parse().map_err(|_| bad())?);
    if n == 0 || i >= n {
        return Err(bad());
    }
    Ok((i, n))
}

#[derive(Subcommand)]
enum Command {
    /// One run: prints V_f, E_e, m_v, food delivered, avoidances, events, wall time.
    Run {
        #[command(flatten)]
        run: RunArgs,
        /// One JSON object on one line (the trace summary's keys, plus run facts).
        #[arg(long)]
        json: bool,
    },
    /// One run, written as a JSON Lines trace.
    Trace {
        #[command(flatten)]
        run: RunArgs,
        /// Where to write the trace.
        #[arg(long)]
        out: PathBuf,
    },
    /// Many runs per (config, policy), in parallel: mean, sd and 95 % CI of
    /// V_f, E_e, m_v, and Welch's test between every pair of policies.
    Replicate {
        /// Scenario configs (repeatable).
        #[arg(long, required = true)]
        config: Vec<PathBuf>,
        /// Override config fields, `key=v` or a sweep `key=v1,v2,...`
        /// (values as JSON, dotted keys reach sections; repeatable: the grid
        /// of all combinations is run).
        #[arg(long = "set")]
        set: Vec<String>,
        #[command(flatten)]
        study: StudyArgs,
    },
    /// The paper's Section 4: both arenas, RTSM and ARTM, its numbers beside ours.
    Paper {
        #[command(flatten)]
        study: StudyArgs,
    },
    /// Figs. 5 to 8 (F(t) and m_v(t), mean and 95 % band per policy) as SVG
    /// and PNG; with one swept `--set key=v1,v2,...`, also each measure
    /// against the swept parameter.
    Plot {
        /// Scenario configs (repeatable).
        #[arg(long, required = true)]
        config: Vec<PathBuf>,
        /// Overrides or one sweep, as for replicate.
        #[arg(long = "set")]
        set: Vec<String>,
        /// Directory for the figures.
        #[arg(long)]
        out: PathBuf,
        #[command(flatten)]
        study: StudyArgs,
    },
    /// Re-runs golden records (default: every fixtures/audit/*.json) and
    /// prints PASS or FAIL per case with what differs (exit 1 on any FAIL);
    /// or, with --replay, re-runs the runs a report lists.
    Audit {
        /// Golden record files.
        records: Vec<PathBuf>,
        /// Rewrite the records' pinned values from today's runs (review the diff).
        #[arg(long, conflicts_with = "replay")]
        bless: bool,
        /// Re-run the runs of this report and check every measure is identical.
        #[arg(long)]
        replay: Option<PathBuf>,
        /// The config files the report was made from (matched by file stem).
        #[arg(long)]
        config: Vec<PathBuf>,
        /// Replay only this many runs, spread evenly over the report.
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
        sample: Option<u64>,
    },
    /// Combines shard files (`replicate --shard I/N --json F`) into one report.
    Merge {
        /// Shard files (JSON Lines).
        #[arg(required = true)]
        shards: Vec<PathBuf>,
        /// Where to write the report (`-` for stdout).
        #[arg(long)]
        json: Option<PathBuf>,
        /// Add a bootstrap percentile interval from this many resamples.
        #[arg(long)]
        bootstrap: Option<usize>,
    },
    /// Performance benchmark: paper plan wall time, events per second on one
    /// core, a scaling series to 150,000 robots (peak memory per point), and
    /// the speed ratio over the fixed-step reference. Takes a few minutes.
    Bench {
        /// Also write the results as JSON here (`-` for stdout).
        #[arg(long)]
        json: Option<PathBuf>,
        /// Largest N of the scaling series (15, 150, 1500, 15000, 150000).
        #[arg(long, default_value_t = 150_000)]
        max_n: usize,
        /// Runs per (arena, policy) of the paper plan.
        #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..))]
        paper_runs: u64,
        /// Runs per (arena, policy) of the stepped-versus-event comparison.
        #[arg(long, default_value_t = 25, value_parser = clap::value_parser!(u64).range(1..))]
        stepped_runs: u64,
    },
    /// One scaling point of `bench`, in its own process (internal).
    #[command(hide = true)]
    BenchPoint {
        #[arg(long)]
        n: usize,
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
        mission_steps: u64,
    },
    /// The mean-field model beside a simulated ensemble: per-state
    /// occupancy and F(t), the model's and the ensemble's V_f, E_e and m_v,
    /// and the errors the statistical suite judges (docs/model.md §13).
    Meanfield {
        /// Scenario config (JSON), e.g. fixtures/paper-L4.json.
        #[arg(long)]
        config: PathBuf,
        /// Allocation policy.
        #[arg(long, default_value = "rtsm")]
        policy: PolicyKind,
        /// Simulated runs (seeds first_seed, first_seed + 1, ...), and as
        /// many finite-swarm samples of the model.
        #[arg(long, default_value_t = 200, value_parser = clap::value_parser!(u64).range(2..))]
        runs: u64,
        #[arg(long, default_value_t = 1)]
        first_seed: u64,
        /// Curves every this many control ticks.
        #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..))]
        stride: u64,
        /// Ablations: items uniform (no harvest near the nest); no crowd on
        /// the rim (straight legs home, no trapped arrivals); decisions
        /// averaged over F's spread.
        #[arg(long)]
        no_depletion: bool,
        #[arg(long)]
        no_congestion: bool,
        #[arg(long)]
        food_spread: bool,
        /// Worker threads (results never depend on it).
        #[arg(long)]
        threads: Option<usize>,
        /// Write the curves and errors as JSON here (`-` for stdout).
        #[arg(long)]
        json: Option<PathBuf>,
    },
    /// The kernel beside the ARGoS reference (fixtures/argos/): V_f, E_e,
    /// m_v and the reference's diagnostics per cell (policy, arena, camera),
    /// each judged by the fidelity rule (exit 1 if any quantity fails).
    Fidelity {
        /// Kernel configs; each reference cell runs on the one with its arena side.
        #[arg(long, default_values = ["fixtures/argos-L4.json", "fixtures/argos-L3.json"])]
        config: Vec<PathBuf>,
        /// Overrides applied to every config (single values, as for run).
        #[arg(long = "set")]
        set: Vec<String>,
        /// Reference runs (CSV, columns as in fixtures/argos/README.md).
        #[arg(long, default_values = ["fixtures/argos/runs-L4.csv", "fixtures/argos/runs-more.csv"])]
        reference: Vec<PathBuf>,
        /// Kernel runs per cell (seeds 1, 2, ...).
        #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(2..))]
        runs: u64,
        /// Only cells of these policies.
        #[arg(long, value_delimiter = ',')]
        policy: Vec<PolicyKind>,
        /// Only cells with this camera range (m).
        #[arg(long)]
        camera: Option<f64>,
        /// Worker threads (results never depend on it).
        #[arg(long)]
        threads: Option<usize>,
        /// Write every cell's comparison as JSON here (`-` for stdout).
        #[arg(long)]
        json: Option<PathBuf>,
    },
    /// Checks every kernel property on a trace (exit 1 if any fails).
    Check {
        /// The config the trace was made with.
        #[arg(long)]
        config: PathBuf,
        /// The trace file.
        trace: PathBuf,
    },
}

pub fn main() -> Result<(), CliError> {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(
                e.kind(),
                ErrorKind::DisplayHelp
                    | ErrorKind::DisplayVersion
                    | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            ) {
                let _ = e.print();
                return Ok(());
            }
            let text = e.to_string();
            let first = text.lines().next().unwrap_or("bad arguments");
            return Err(CliError::Input(
                first.trim_start_matches("error: ").to_string(),
            ));
        }
    };
    match cli.command {
        Command::Run { run, json } => cmd_run(&run, json),
        Command::Trace { run, out } => cmd_trace(&run, &out),
        Command::Check { config, trace } => cmd_check(&config, &trace),
        Command::Fidelity {
            config,
            set,
            reference,
            runs,
            policy,
            camera,
            threads,
            json,
        } => {
            set_threads(threads)?;
            let configs = config
                .iter()
                .map(|p| load_config_with(p, &set))
                .collect::<Result<Vec<_>, _>>()?;
            let refs: Vec<&Path> = reference.iter().map(PathBuf::as_path).collect();
            let cells = crate::fidelity::load_reference(&refs).map_err(CliError::Input)?;
            let cells: Vec<_> = cells
                .into_iter()
                .filter(|c| policy.is_empty() || policy.contains(&c.policy))
                .filter(|c| camera.is_none_or(|r| c.camera_range == r))
                .collect();
            if cells.is_empty() {
                return Err(CliError::Input(
                    "--policy/--camera: no reference cell matches".into(),
                ));
            }
            let reports =
                crate::fidelity::run_cells(&cells, &configs, runs).map_err(CliError::Failed)?;
            print!("{}", crate::fidelity::table(&reports));
            if let Some(path) = json {
                let text = serde_json::to_string_pretty(&reports).expect("serialisable") + "\n";
                write_output(&path, text.as_bytes())?;
            }
            let failed = reports.iter().filter(|r| !r.pass()).count();
            if failed > 0 {
                return Err(CliError::Failed(format!(
                    "{failed} of {} reference cells differ beyond tolerance",
                    reports.len()
                )));
            }
            Ok(())
        }
        Command::Bench {
            json,
            max_n,
            paper_runs,
            stepped_runs,
        } => {
            let report = crate::bench::run(max_n, paper_runs, stepped_runs)?;
            print!("{}", crate::bench::table(&report));
            if let Some(path) = json {
                let text = serde_json::to_string_pretty(&report).expect("serialises") + "\n";
                write_output(&path, text.as_bytes())?;
            }
            Ok(())
        }
        Command::BenchPoint { n, mission_steps } => crate::bench::point(n, mission_steps),
        Command::Meanfield {
            config,
            policy,
            runs,
            first_seed,
            stride,
            no_depletion,
            no_congestion,
            food_spread,
            threads,
            json,
        } => {
            let cfg = load_config(&config)?;
            let opts = model::Options {
                stride,
                depletion: !no_depletion,
                congestion: !no_congestion,
                food_spread,
            };
            set_threads(threads)?;
            let (comparison, ms) =
                crate::meanfield::run(&cfg, policy, runs as usize, first_seed, opts)?;
            let label = config
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            print!("{}", crate::meanfield::table(&label, &comparison, ms));
            if let Some(path) = json {
                let mut value = serde_json::to_value(&comparison).expect("serialises");
                let extra = serde_json::json!({
                    "config": label,
                    "config_hash": cfg.hash(),
                    "solve_ms": ms,
                    "options": {
                        "stride": stride,
                        "depletion": opts.depletion,
                        "congestion": opts.congestion,
                        "food_spread": opts.food_spread,
                    },
                    "thresholds": {
                        "occupancy": crate::meanfield::OCCUPANCY_THRESHOLD,
                        "F": crate::meanfield::FOOD_THRESHOLD,
                    },
                    "manifest": crate::report::build_manifest(),
                });
                if let (Some(obj), serde_json::Value::Object(more)) = (value.as_object_mut(), extra)
                {
                    obj.extend(more);
                }
                let text = serde_json::to_string(&value).expect("serialises") + "\n";
                write_output(&path, text.as_bytes())?;
            }
            Ok(())
        }
        Command::Replicate { config, set, study } => {
            let scenarios = scenarios_from_files(&config, &set)?;
            cmd_study(scenarios, &study, false)
        }
        Command::Paper { study } => {
            let mut scenarios = Vec::new();
            for (label, text) in crate::paper::FIXTURES {
                let cfg = Config::from_json(text)
                    .map_err(|e| CliError::Failed(format!("built-in {label}: {e}")))?;
                scenarios.push(Scenario::new(label.to_string(), cfg, Vec::new()));
            }
            cmd_study(scenarios, &study, true)
        }
        Command::Plot {
            config,
            set,
            out,
            study,
        } => cmd_plot(&config, &set, &out, &study),
        Command::Merge {
            shards,
            json,
            bootstrap,
        } => cmd_merge(&shards, json.as_deref(), bootstrap),
        Command::Audit {
            records,
            bless,
            replay,
            config,
            sample,
        } => match replay {
            Some(report) => cmd_replay(&report, &config, sample.map(|k| k as usize)),
            None => cmd_audit(&records, bless),
        },
    }
}

/// Reads and validates a config file.
/// Sizes rayon's global pool (`--threads`); returns the thread count.
fn set_threads(threads: Option<usize>) -> Result<usize, CliError> {
    match threads {
        Some(0) => Err(CliError::Input("--threads must be at least 1".into())),
        Some(k) => {
            rayon::ThreadPoolBuilder::new()
                .num_threads(k)
                .build_global()
                .map_err(|e| CliError::Failed(format!("--threads {k}: {e}")))?;
            Ok(k)
        }
        None => Ok(rayon::current_num_threads()),
    }
}

pub fn load_config(path: &Path) -> Result<Config, CliError> {
    load_config_with(path, &[])
}

/// Reads a config file, applies `key=value` overrides (dotted keys reach
/// into sections, values are JSON), then validates.
pub fn load_config_with(path: &Path, sets: &[String]) -> Result<Config, CliError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::Input(format!("--config {}: {e}", path.display())))?;
    let text = if sets.is_empty() {
        text
    } else {
        let mut doc: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| CliError::Input(format!("{}: config $: {e}", path.display())))?;
        for kv in sets {
            let (key, value) = kv
                .split_once('=')
                .ok_or_else(|| CliError::Input(format!("--set {kv}: expected key=value")))?;
            let value: serde_json::Value = serde_json::from_str(value)
                .map_err(|e| CliError::Input(format!("--set {kv}: value is not JSON: {e}")))?;
            let mut slot = &mut doc;
            for part in key.split('.') {
                slot = slot
                    .as_object_mut()
                    .ok_or_else(|| CliError::Input(format!("--set {kv}: {key} is not a field")))?
                    .entry(part.to_string())
                    .or_insert(serde_json::Value::Null);
            }
            *slot = value;
        }
        doc.to_string()
    };
    Config::from_json(&text).map_err(|e| CliError::Input(format!("{}: {e}", path.display())))
}

/// Expands `--set` overrides (each `key=v1,v2,...`) into the grid of
/// scenarios over every config file.
fn scenarios_from_files(paths: &[PathBuf], sets: &[String]) -> Result<Vec<Scenario>, CliError> {
    let mut axes: Vec<(String, Vec<String>)> = Vec::new();
    for kv in sets {
        let (key, values) = kv
            .split_once('=')
            .ok_or_else(|| CliError::Input(format!("--set {kv}: expected key=value")))?;
        axes.push((
            key.to_string(),
            values.split(',').map(str::to_string).collect(),
        ));
    }
    let mut grid: Vec<Vec<(String, String)>> = vec![Vec::new()];
    for (key, values) in &axes {
        grid = grid
            .into_iter()
            .flat_map(|point| {
                values.iter().map(move |v| {
                    let mut p = point.clone();
                    p.push((key.clone(), v.clone()));
                    p
                })
            })
            .collect();
    }
    let sweep = axes.iter().any(|(_, v)| v.len() > 1);
    let mut out = Vec::new();
    for path in paths {
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| path.display().to_string());
        for point in &grid {
            let overrides: Vec<String> = point.iter().map(|(k, v)| format!("{k}={v}")).collect();
            let label = if sweep {
                format!("{stem}[{}]", overrides.join(","))
            } else {
                stem.clone()
            };
            let cfg = load_config_with(path, &overrides)?;
            out.push(Scenario::new(label, cfg, overrides));
        }
    }
    let mut labels: Vec<&str> = out.iter().map(|s| s.label.as_str()).collect();
    labels.sort_unstable();
    if labels.windows(2).any(|w| w[0] == w[1]) {
        return Err(CliError::Input(
            "--config: two scenarios share a label (same file stem twice?)".into(),
        ));
    }
    Ok(out)
}

fn progress_bar(total: u64, quiet: bool) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if quiet || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let pb = indicatif::ProgressBar::new(total);
    pb.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} runs, {elapsed} ({eta} left)",
        )
        .expect("valid template"),
    );
    pb
}

fn write_output(path: &Path, bytes: &[u8]) -> Result<(), CliError> {
    if path == Path::new("-") {
        use std::io::Write;
        std::io::stdout()
            .write_all(bytes)
            .map_err(|e| CliError::Failed(format!("stdout: {e}")))
    } else {
        write_atomic(path, bytes).map_err(|e| CliError::Input(format!("{}: {e}", path.display())))
    }
}

/// One line of a shard file.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(tag = "type", rename_all = "lowercase")]
enum ShardLine {
    Shard {
        index: u64,
        count: u64,
        manifest: Manifest,
    },
    Run(RunRecord),
}

/// A finished study: the plan, every run (with series when asked), the report.
struct Study {
    plan: Plan,
    runs: Vec<(RunRecord, Option<kernel::metrics::Series>)>,
    report: Option<Report>,
    wall: f64,
    threads: usize,
    integrator: kernel::Integrator,
}

/// Validates the study arguments, runs the (sharded) plan, builds the report.
fn run_study(scenarios: Vec<Scenario>, args: &StudyArgs, series: bool) -> Result<Study, CliError> {
    if args.shard.is_some() && args.json.is_none() {
        return Err(CliError::Input(
            "--shard needs --json FILE for the shard's runs".into(),
        ));
    }
    if args.shard.is_some() && (args.csv.is_some() || series) {
        return Err(CliError::Input(
            "--shard cannot be used with --csv or plot (merge first)".into(),
        ));
    }
    if let Some(dir) = &args.csv {
        if !dir.is_dir() {
            return Err(CliError::Input(format!(
                "--csv {}: not a directory",
                dir.display()
            )));
        }
    }
    // Each policy once, in the order given (a repeat would double its cell).
    let mut policies: Vec<PolicyKind> = Vec::new();
    for p in &args.policy {
        if !policies.contains(p) {
            policies.push(*p);
        }
    }
    let threads = set_threads(args.threads)?;
    let integrator = args.integrator.resolve()?;
    let seeding = match args.first_seed {
        Some(f) => Seeding::Consecutive(f),
        None => Seeding::Derived(args.seed),
    };
    let plan = Plan {
        scenarios,
        policies,
        runs: args.runs,
        seeding,
    };
    let mut jobs = plan.jobs(args.shard);
    let journal = match &args.journal {
        Some(path) => Some(
            crate::journal::Journal::open(path, &manifest(&plan, threads, integrator))
                .map_err(CliError::Input)?,
        ),
        None => None,
    };
    let mut runs: Vec<(RunRecord, Option<kernel::metrics::Series>)> = Vec::new();
    if let Some(j) = &journal {
        // Keep the journal's runs of this plan (and shard); compute the rest.
        let key = |r: &RunRecord| (r.config.clone(), r.policy.clone(), r.run);
        let wanted: std::collections::BTreeSet<_> = jobs
            .iter()
            .map(|job| {
                (
                    plan.scenarios[job.scenario].label.clone(),
                    plan.policies[job.policy].name().to_string(),
                    job.run,
                )
            })
            .collect();
        let have: std::collections::BTreeSet<_> = j.done.iter().map(key).collect();
        runs.extend(
            j.done
                .iter()
                .filter(|r| wanted.contains(&key(r)))
                .map(|r| (r.clone(), None)),
        );
        jobs.retain(|job| {
            !have.contains(&(
                plan.scenarios[job.scenario].label.clone(),
                plan.policies[job.policy].name().to_string(),
                job.run,
            ))
        });
        if !args.quiet && !runs.is_empty() {
            eprintln!(
                "journal: {} runs already done, {} to go",
                runs.len(),
                jobs.len()
            );
        }
    }
    let pb = progress_bar(jobs.len() as u64, args.quiet);
    let start = Instant::now();
    let opts = RunOptions {
        series: series || args.csv.is_some(),
        check_invariants: args.check_invariants,
        integrator,
        ..RunOptions::default()
    };
    let on_done = |r: &RunRecord| {
        pb.inc(1);
        journal.as_ref().map_or(Ok(()), |j| j.append(r))
    };
    runs.extend(crate::replicate::execute(&plan, &jobs, opts, &on_done).map_err(CliError::Failed)?);
    pb.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    let report = match args.shard {
        Some(_) => None,
        None => {
            let m = manifest(&plan, threads, integrator);
            let records: Vec<RunRecord> = runs.iter().map(|(r, _)| r.clone()).collect();
            let ordered = crate::report::order_runs(&m, records).map_err(CliError::Failed)?;
            Some(crate::report::build(m, ordered, args.bootstrap))
        }
    };
    Ok(Study {
        plan,
        runs,
        report,
        wall,
        threads,
        integrator,
    })
}

/// How a study's runs were advanced, as its manifest records it.
fn integrator_label(integrator: kernel::Integrator) -> String {
    match integrator {
        kernel::Integrator::Event => "event".into(),
        kernel::Integrator::Stepped { dt } => format!("stepped dt={dt}"),
    }
}

fn manifest(plan: &Plan, threads: usize, integrator: kernel::Integrator) -> Manifest {
    Manifest::new(
        plan.scenarios
            .iter()
            .map(|s| ConfigInfo {
                label: s.label.clone(),
                arena_side: s.config.arena_side,
                hash: s.hash.clone(),
                overrides: s.overrides.clone(),
            })
            .collect(),
        plan.policies.iter().map(|p| p.name().to_string()).collect(),
        plan.seeding,
        plan.runs,
        threads,
        integrator_label(integrator),
    )
}

fn cmd_study(scenarios: Vec<Scenario>, args: &StudyArgs, paper: bool) -> Result<(), CliError> {
    let study = run_study(scenarios, args, false)?;
    if let Some((index, count)) = args.shard {
        if let Some((r, f)) = study
            .runs
            .iter()
            .find_map(|(r, _)| crate::report::summary_non_finite(&r.summary).map(|f| (r, f)))
        {
            return Err(CliError::Failed(format!(
                "{} {} run {}: {f} is not a finite number; no shard written",
                r.config, r.policy, r.run
            )));
        }
        let mut text = serde_json::to_string(&ShardLine::Shard {
            index,
            count,
            manifest: manifest(&study.plan, study.threads, study.integrator),
        })
        .expect("serialises");
        text.push('\n');
        for (r, _) in &study.runs {
            text.push_str(&serde_json::to_string(&ShardLine::Run(r.clone())).expect("serialises"));
            text.push('\n');
        }
        write_output(args.json.as_deref().expect("checked"), text.as_bytes())?;
        eprintln!(
            "shard {index}/{count}: {} runs in {:.2} s",
            study.runs.len(),
            study.wall
        );
        return Ok(());
    }
    if let Some(dir) = &args.csv {
        write_csv(&study, dir)?;
    }
    let report = study.report.as_ref().expect("not sharded");
    finish_report(report, args.json.as_deref(), paper)?;
    eprintln!(
        "{} runs in {:.2} s wall on {} threads",
        study.runs.len(),
        study.wall,
        study.threads
    );
    Ok(())
}

fn write_csv(study: &Study, dir: &Path) -> Result<(), CliError> {
    let dt = study.plan.scenarios[0].config.control_period;
    let cells = crate::report::aggregate_series(&study.runs);
    let records: Vec<RunRecord> = study.runs.iter().map(|(r, _)| r.clone()).collect();
    write_output(
        &dir.join("series.csv"),
        crate::report::series_csv(&cells, dt).as_bytes(),
    )?;
    write_output(
        &dir.join("runs.csv"),
        crate::report::runs_csv(&records).as_bytes(),
    )
}

fn cmd_plot(
    config: &[PathBuf],
    sets: &[String],
    out: &Path,
    args: &StudyArgs,
) -> Result<(), CliError> {
    if !out.is_dir() {
        return Err(CliError::Input(format!(
            "--out {}: not a directory",
            out.display()
        )));
    }
    crate::plot::init_font().map_err(CliError::Failed)?;
    let scenarios = scenarios_from_files(config, sets)?;
    let study = run_study(scenarios, args, true)?;
    let report = study.report.as_ref().expect("not sharded");
    let first = &study.plan.scenarios[0].config;
    let cells = crate::report::aggregate_series(&study.runs);
    let mut written = crate::plot::series_figures(
        &cells,
        report,
        first.control_period,
        first.desired_food,
        out,
    )
    .map_err(CliError::Failed)?;
    // A sweep over one key: the measure-against-parameter curves.
    let swept: Vec<(&str, Vec<&str>)> = sets
        .iter()
        .filter_map(|kv| kv.split_once('='))
        .map(|(k, v)| (k, v.split(',').collect::<Vec<_>>()))
        .filter(|(_, v)| v.len() > 1)
        .collect();
    if let [(key, values)] = swept.as_slice() {
        let xs: Option<Vec<f64>> = values.iter().map(|v| v.parse().ok()).collect();
        if let Some(xs) = xs {
            let by_metric: Vec<(&str, Vec<crate::plot::SweepPoint>)> = ["V_f", "E_e", "m_v"]
                .into_iter()
                .map(|metric| {
                    let scale = if metric == "E_e" { 100.0 } else { 1.0 };
                    let points = report
                        .results
                        .iter()
                        .filter_map(|r| {
                            let k = values
                                .iter()
                                .position(|v| r.config.contains(&format!("{key}={v}")))?;
                            let i = r.get(metric);
                            Some(crate::plot::SweepPoint {
                                x: xs[k],
                                policy: r.policy.clone(),
                                mean: i.mean * scale,
                                lo: i.ci95[0] * scale,
                                hi: i.ci95[1] * scale,
                            })
                        })
                        .collect();
                    (metric, points)
                })
                .collect();
            written.extend(
                crate::plot::sweep_figures(key, &by_metric, out).map_err(CliError::Failed)?,
            );
        }
    }
    if let Some(p) = &args.json {
        let mut text = serde_json::to_string_pretty(report).expect("serialises");
        text.push('\n');
        write_output(p, text.as_bytes())?;
    }
    for p in &written {
        println!("{}", p.display());
    }
    eprintln!("{} runs in {:.2} s wall", study.runs.len(), study.wall);
    Ok(())
}

fn finish_report(report: &Report, json: Option<&Path>, paper: bool) -> Result<(), CliError> {
    if let Some(path) = report.non_finite() {
        return Err(CliError::Failed(format!(
            "{path} is not a finite number; no report written"
        )));
    }
    let human = if paper {
        crate::paper::table(report)
    } else {
        crate::report::table(report)
    };
    match json {
        Some(p) if p == Path::new("-") => {
            eprint!("{human}");
        }
        _ => print!("{human}"),
    }
    if let Some(p) = json {
        let mut text = serde_json::to_string_pretty(report).expect("serialises");
        text.push('\n');
        write_output(p, text.as_bytes())?;
    }
    Ok(())
}

fn config_loader(path: &Path, sets: &[String]) -> Result<Config, String> {
    load_config_with(path, sets).map_err(|e| e.to_string())
}

fn cmd_audit(records: &[PathBuf], bless: bool) -> Result<(), CliError> {
    use crate::audit;
    let files =
        audit::record_files(records, Path::new("fixtures/audit")).map_err(CliError::Input)?;
    let start = Instant::now();
    let mut failed = 0;
    for file in &files {
        let (golden, cfg, policy) = match audit::load(file, &config_loader) {
            Ok(x) => x,
            Err(e) => {
                println!("FAIL {e}");
                failed += 1;
                continue;
            }
        };
        let now = audit::run_case(&cfg, policy, golden.seed)
            .map_err(|e| CliError::Failed(format!("case {}: {e}", golden.case)))?;
        if bless {
            let blessed = audit::Golden {
                config_hash: now.config_hash,
                trace_body_sha256: now.trace_body_sha256,
                trace_lines: now.trace_lines,
                summary: now.summary,
                ..golden
            };
            let mut text = serde_json::to_string_pretty(&blessed).expect("serialises");
            text.push('\n');
            write_output(file, text.as_bytes())?;
            println!("BLESSED {}", blessed.case);
            continue;
        }
        let diffs = audit::differences(&golden, &now);
        if diffs.is_empty() {
            println!("PASS {}", golden.case);
        } else {
            failed += 1;
            println!("FAIL {}: {}", golden.case, diffs.join("; "));
        }
    }
    eprintln!(
        "{} cases, {failed} failed, {:.2} s",
        files.len(),
        start.elapsed().as_secs_f64()
    );
    if failed > 0 {
        return Err(CliError::Failed(format!(
            "{failed} of {} audit cases failed",
            files.len()
        )));
    }
    Ok(())
}

fn cmd_replay(report: &Path, configs: &[PathBuf], sample: Option<usize>) -> Result<(), CliError> {
    use crate::audit;
    let text = std::fs::read_to_string(report)
        .map_err(|e| CliError::Input(format!("--replay {}: {e}", report.display())))?;
    let report: Report = serde_json::from_str(&text).map_err(|e| {
        CliError::Input(format!("--replay {}: not a report: {e}", report.display()))
    })?;
    let cfgs = audit::report_configs(&report, configs, &config_loader).map_err(CliError::Input)?;
    let runs = audit::sample(&report.per_run, sample);
    let results: Vec<Result<Vec<String>, String>> = {
        use rayon::prelude::*;
        runs.par_iter()
            .map(|r| {
                let cfg = &cfgs
                    .iter()
                    .find(|(l, _)| *l == r.config)
                    .ok_or_else(|| format!("run of unknown config {}", r.config))?
                    .1;
                let policy: PolicyKind = r.policy.parse()?;
                let res =
                    kernel::run_policy(cfg, policy, r.seed, &mut NoTrace, RunOptions::default())
                        .map_err(|e| e.to_string())?;
                Ok(audit::summary_differences(&r.summary, &res.summary))
            })
            .collect()
    };
    let mut failed = 0;
    for (r, res) in runs.iter().zip(results) {
        let diffs = res.map_err(CliError::Failed)?;
        if !diffs.is_empty() {
            failed += 1;
            println!(
                "FAIL {} {} run {} (seed {}): {}",
                r.config,
                r.policy,
                r.run,
                r.seed,
                diffs.join("; ")
            );
        }
    }
    println!(
        "{} runs replayed, {} identical, {failed} differ",
        runs.len(),
        runs.len() - failed
    );
    if failed > 0 {
        return Err(CliError::Failed(format!(
            "{failed} replayed runs differ from the report"
        )));
    }
    Ok(())
}

fn cmd_merge(
    paths: &[PathBuf],
    json: Option<&Path>,
    bootstrap: Option<usize>,
) -> Result<(), CliError> {
    let mut manifest: Option<Manifest> = None;
    let mut runs = Vec::new();
    for path in paths {
        let text = std::fs::read_to_string(path)
            .map_err(|e| CliError::Input(format!("{}: {e}", path.display())))?;
        for (n, line) in text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty())
        {
            let parsed: ShardLine = serde_json::from_str(line).map_err(|e| {
                CliError::Input(format!(
                    "{} line {}: not a shard line: {e}",
                    path.display(),
                    n + 1
                ))
            })?;
            match parsed {
                ShardLine::Shard { manifest: m, .. } => match &manifest {
                    None => manifest = Some(m),
                    Some(first) if first.same_study(&m) => {}
                    Some(_) => {
                        return Err(CliError::Input(format!(
                        "{}: shard of a different study (configs, policies, seeds, runs or integrator differ)",
                        path.display()
                    )))
                    }
                },
                ShardLine::Run(r) => runs.push(r),
            }
        }
    }
    let manifest =
        manifest.ok_or_else(|| CliError::Input("no shard header in the given files".into()))?;
    let runs = crate::report::order_runs(&manifest, runs).map_err(CliError::Input)?;
    let report = crate::report::build(manifest, runs, bootstrap);
    finish_report(&report, json, false)
}

/// One run as `run` and `trace` make it: the config loaded and validated,
/// the policy and seed from the arguments, the trace sent to `sink`.
fn run_one(
    args: &RunArgs,
    sink: &mut dyn kernel::trace::TraceSink,
) -> Result<(Config, kernel::RunResult), CliError> {
    let cfg = load_config(&args.config)?;
    let opts = RunOptions {
        check_invariants: args.check_invariants,
        integrator: args.integrator.resolve()?,
        ..RunOptions::default()
    };
    let res = kernel::run_policy(&cfg, args.policy, args.seed, sink, opts)
        .map_err(|e| CliError::Failed(e.to_string()))?;
    Ok((cfg, res))
}

fn cmd_run(args: &RunArgs, json: bool) -> Result<(), CliError> {
    let start = Instant::now();
    let (cfg, res) = run_one(args, &mut NoTrace)?;
    let wall = start.elapsed().as_secs_f64();
    let s = &res.summary;
    if let Some(field) = crate::report::summary_non_finite(s) {
        return Err(CliError::Failed(format!("{field} is not a finite number")));
    }
    if json {
        let mut obj = serde_json::to_value(s).expect("summary serialises");
        let map = obj.as_object_mut().expect("summary is an object");
        map.insert("policy".into(), args.policy.name().into());
        map.insert("seed".into(), args.seed.into());
        map.insert("config_hash".into(), cfg.hash().into());
        map.insert("stale_events".into(), res.stale_events.into());
        map.insert(
            "diagnostics".into(),
            serde_json::to_value(&res.diagnostics).expect("diagnostics serialise"),
        );
        map.insert("wall_s".into(), wall.into());
        map.insert(
            "manifest".into(),
            serde_json::to_value(crate::report::build_manifest()).expect("serialises"),
        );
        println!("{obj}");
    } else {
        println!("config          {}", args.config.display());
        println!("policy          {}", args.policy);
        println!("seed            {}", args.seed);
        println!("V_f             {:.4}", s.v_f);
        println!("E_e             {:.2} %", 100.0 * s.e_e);
        println!("m_v             {:.4}", s.m_v);
        println!("food delivered  {}", s.food_delivered);
        println!("avoidances      {}", s.avoidances);
        println!("final F         {:.4}", s.final_f);
        let d = &res.diagnostics;
        println!(
            "trips           {} ({:.1} % delivered, mean {:.1} s)",
            d.trips,
            100.0 * d.success(),
            d.mean_trip()
        );
        println!(
            "time shares     Wait {:.1} %, rotating {:.1} % of moving time",
            100.0 * d.wait_share(),
            100.0 * d.rotating_share()
        );
        println!(
            "avoidances at   nest {}, rim band {}, outside {}",
            d.avoid_in_nest, d.avoid_rim, d.avoid_outside
        );
        println!(
            "events          {} (+{} stale predictions)",
            s.events, res.stale_events
        );
        println!("wall time       {:.3} ms", wall * 1e3);
    }
    Ok(())
}

fn cmd_trace(args: &RunArgs, out: &Path) -> Result<(), CliError> {
    let mut sink = JsonLines::with_manifest(Vec::new(), crate::report::build_manifest());
    let (_, res) = run_one(args, &mut sink)?;
    let bytes = sink
        .finish()
        .map_err(|e| CliError::Failed(format!("trace: {e}")))?;
    write_atomic(out, &bytes)
        .map_err(|e| CliError::Input(format!("--out {}: {e}", out.display())))?;
    eprintln!(
        "wrote {} ({} bytes, {} events)",
        out.display(),
        bytes.len(),
        res.summary.events
    );
    Ok(())
}

fn cmd_check(config: &Path, trace: &Path) -> Result<(), CliError> {
    let cfg = load_config(config)?;
    let text = std::fs::read_to_string(trace)
        .map_err(|e| CliError::Input(format!("{}: {e}", trace.display())))?;
    let records = kernel::trace::parse(&text).map_err(CliError::Input)?;
    match trace_check::check(&records, &cfg, Limits::default()) {
        Ok(st) => {
            println!(
                "PASS {}: {} segments, {} events, {} segment pairs, min distance {:.6} m, ledger rel error {:.2e}",
                trace.display(),
                st.segments,
                st.events,
                st.pairs_checked,
                st.min_pair_distance,
                st.ledger_rel_error
            );
            Ok(())
        }
        Err(errs) => {
            for e in errs.iter().take(20) {
                println!("FAIL {e}");
            }
            Err(CliError::Failed(format!(
                "{}: {} properties violated",
                trace.display(),
                errs.len()
            )))
        }
    }
}
