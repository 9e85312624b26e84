//! Argument parsing and dispatch: each command's body lives in its own
//! module (`run`, `trace`, `view`, `check`, `study` for replicate, `paper`, `plot`,
//! `audit`, `merge`, `bench`, `meanfield`).

use crate::error::CliError;
use clap::{Parser, Subcommand};
use kernel::PolicyKind;
use std::path::PathBuf;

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
pub struct RunArgs {
    /// Scenario config (JSON), e.g. fixtures/paper-L4.json.
    #[arg(long)]
    pub config: PathBuf,
    /// Override config fields, `key=value` (values as JSON, dotted keys
    /// reach sections; repeatable; one value per key, as for replicate).
    #[arg(long = "set")]
    pub set: Vec<String>,
    /// Allocation policy.
    #[arg(long, default_value = "frtm")]
    pub policy: PolicyKind,
    /// Run seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Re-verify the world after every event (slow; for debugging).
    #[arg(long)]
    pub check_invariants: bool,
    #[command(flatten)]
    pub integrator: IntegratorArgs,
}

/// Which integrator advances time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum IntegratorKind {
    /// Exact, event to event.
    #[default]
    Event,
    /// The fixed-step reference (moves by v dt, tests contacts every step).
    Stepped,
}

#[derive(clap::Args, Clone, Copy, Default)]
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

    /// The integrator, checked against the configs it will run: the
    /// fixed-step reference models the idealised contact robot only.
    pub fn resolve_for<'a>(
        &self,
        configs: impl IntoIterator<Item = &'a kernel::Config>,
    ) -> Result<kernel::Integrator, CliError> {
        let integrator = self.resolve()?;
        if matches!(integrator, kernel::Integrator::Stepped { .. })
            && configs
                .into_iter()
                .any(|c| c.sensing != kernel::config::SensingModel::Contact)
        {
            return Err(CliError::Input(
                "--integrator stepped: the fixed-step reference models the contact robot only; \
                 the config has sensing = \"ir\" (use --set sensing=\"contact\" or fixtures/ideal-*.json)"
                    .into(),
            ));
        }
        Ok(integrator)
    }
}

#[derive(clap::Args)]
pub struct StudyArgs {
    /// Policies, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "rtsm,artm")]
    pub policy: Vec<PolicyKind>,
    /// Runs per (config, policy).
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..))]
    pub runs: u64,
    /// Base seed; run seeds are derived from (base, config hash, policy, run index).
    #[arg(long, default_value_t = 1, conflicts_with = "first_seed")]
    pub seed: u64,
    /// Use consecutive seeds first_seed, first_seed + 1, ... in every cell instead.
    #[arg(long)]
    pub first_seed: Option<u64>,
    /// Worker threads (results never depend on it).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Write the JSON report here (`-` for stdout); with --shard, the shard's JSON Lines.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write tidy CSV (runs.csv, series.csv: per-tick F and m_v, mean and 95 % band) here.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Run only the runs with index = I mod N (`I/N`); needs --json.
    #[arg(long, value_parser = parse_shard)]
    pub shard: Option<(u64, u64)>,
    /// Add a bootstrap percentile interval from this many resamples.
    #[arg(long)]
    pub bootstrap: Option<usize>,
    /// Append every finished run to this JSON Lines journal; rerunning the
    /// same command with it computes only the runs it lacks.
    #[arg(long)]
    pub journal: Option<PathBuf>,
    /// Re-verify the world after every event (slow; for debugging).
    #[arg(long)]
    pub check_invariants: bool,
    #[command(flatten)]
    pub integrator: IntegratorArgs,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// The `view` command's arguments: a run to make, or a trace to render.
#[derive(clap::Args)]
pub struct ViewArgs {
    /// Render this trace (JSON Lines, version 1 or 2) instead of making a run.
    #[arg(long)]
    pub trace: Option<PathBuf>,
    /// Scenario config of the run to make; with --trace, where a version-1
    /// trace's ledger comes from (else the paper's defaults).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override config fields, `key=value`, as for run.
    #[arg(long = "set", requires = "config")]
    pub set: Vec<String>,
    /// Allocation policy of the run.
    #[arg(long, default_value = "frtm", conflicts_with = "trace")]
    pub policy: PolicyKind,
    /// Run seed.
    #[arg(long, default_value_t = 1, conflicts_with = "trace")]
    pub seed: u64,
    /// Where to write the page (one self-contained HTML file).
    #[arg(long)]
    pub out: PathBuf,
}

/// The `meanfield` command's arguments.
#[derive(clap::Args)]
pub struct FidelityArgs {
    /// Kernel configs; each reference cell runs on the one with its arena side.
    #[arg(long, default_values = ["fixtures/argos-L4.json", "fixtures/argos-L3.json"])]
    pub config: Vec<PathBuf>,
    /// Overrides applied to every config (single values, as for run).
    #[arg(long = "set")]
    pub set: Vec<String>,
    /// Reference runs (CSV, columns as in fixtures/argos/README.md).
    #[arg(long, default_values = [
        "fixtures/argos/runs-L4.csv",
        "fixtures/argos/runs-more.csv",
        "fixtures/argos/runs-sweep-more.csv"
    ])]
    pub reference: Vec<PathBuf>,
    /// Kernel runs per cell (seeds 1, 2, ...).
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(2..))]
    pub runs: u64,
    /// Only cells of these policies.
    #[arg(long, value_delimiter = ',')]
    pub policy: Vec<PolicyKind>,
    /// Only cells with this camera range (m).
    #[arg(long)]
    pub camera: Option<f64>,
    /// Worker threads (results never depend on it).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Write every cell's comparison as JSON here (`-` for stdout).
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// No progress display (shown on stderr only when it is a terminal).
    #[arg(long)]
    pub quiet: bool,
}

#[derive(clap::Args)]
pub struct MeanfieldArgs {
    /// Scenario config (JSON), e.g. fixtures/paper-L4.json.
    #[arg(long)]
    pub config: PathBuf,
    /// Override config fields, `key=value` (values as JSON, dotted keys
    /// reach sections; repeatable; one value per key, as for replicate).
    #[arg(long = "set")]
    pub set: Vec<String>,
    /// Allocation policy (default rtsm; with --design, every policy unless
    /// given).
    #[arg(long)]
    pub policy: Option<PolicyKind>,
    /// Judge the model on the out-of-sample design (`model::design`: 16
    /// worlds drawn by a fixed-seed Latin hypercube around --config, plus a
    /// starving and a saturating world), every world against issue 16's
    /// targets; exit 1 if any world misses one.
    #[arg(long)]
    pub design: bool,
    /// With --design: only these worlds (e.g. `lhs-03`, `starve`;
    /// repeatable). Without it: one world of the design around --config,
    /// compared as a single cell with its curves, instead of --config itself.
    #[arg(long = "world")]
    pub worlds: Vec<String>,
    /// Simulated runs (seeds first_seed, first_seed + 1, ...).
    #[arg(long, default_value_t = 200, value_parser = clap::value_parser!(u64).range(2..))]
    pub runs: u64,
    #[arg(long, default_value_t = 1)]
    pub first_seed: u64,
    /// Curves every this many control ticks.
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..))]
    pub stride: u64,
    /// Ablations: items uniform (no harvest near the nest); no crowd on
    /// the rim (straight legs home, no trapped arrivals); decisions
    /// averaged over F's spread.
    #[arg(long)]
    pub no_depletion: bool,
    #[arg(long)]
    pub no_congestion: bool,
    #[arg(long)]
    pub food_spread: bool,
    /// The foot-bot's departures leave through the crowd by its exit
    /// scenes (`model::Options::crowd_exit`; docs/model.md 13.2).
    #[arg(long)]
    pub crowd_exit: bool,
    /// The foot-bot's returns by their own gap may find their spot taken
    /// by an arrival while they were away (`model::Options::gap_fills`;
    /// docs/model.md 13.2 "The gap meanwhile").
    #[arg(long)]
    pub gap_fills: bool,
    /// The finite version's departures with an item in view race the
    /// earlier ones making for it (`model::Options::chases`; docs/model.md
    /// 13.2 "Chases").
    #[arg(long)]
    pub chases: bool,
    /// Worker threads (results never depend on it).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Write the curves and errors as JSON here (`-` for stdout).
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

#[derive(clap::Args)]
pub struct LegsArgs {
    /// Scenario config (JSON), e.g. fixtures/paper-L4.json.
    #[arg(long)]
    pub config: PathBuf,
    /// Override config fields, `key=value` (one value per key).
    #[arg(long = "set")]
    pub set: Vec<String>,
    /// Allocation policy.
    #[arg(long, default_value = "rtsm")]
    pub policy: PolicyKind,
    /// A world of the out-of-sample design around --config (`lhs-01`, ...,
    /// `starve`, `saturate`) instead of --config itself.
    #[arg(long)]
    pub world: Option<String>,
    /// Runs (seeds first_seed, first_seed + 1, ...).
    #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u64).range(1..))]
    pub runs: u64,
    #[arg(long, default_value_t = 1)]
    pub first_seed: u64,
    /// The model side with the foot-bot's departures leaving through the
    /// crowd by its exit scenes (`model::Options::crowd_exit`).
    #[arg(long)]
    pub crowd_exit: bool,
    /// The model side with the foot-bot's own-gap returns finding their
    /// spot taken by an arrival meanwhile (`model::Options::gap_fills`).
    #[arg(long)]
    pub gap_fills: bool,
    /// Worker threads (results never depend on it).
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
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
    /// One run, or an existing trace, as a self-contained HTML page that
    /// replays it in the browser (arena, robots by state, F(t), controls).
    View {
        #[command(flatten)]
        args: ViewArgs,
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
        /// No progress display.
        #[arg(long)]
        quiet: bool,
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
        #[command(flatten)]
        args: MeanfieldArgs,
    },
    /// Where a trip's time goes: per state, the time inside the nest, in
    /// the rim band and outside, rotating, and the avoidances, from the
    /// kernel's traces; beside the mean-field model's legs.
    Legs {
        #[command(flatten)]
        args: LegsArgs,
    },
    /// The kernel beside the ARGoS reference (fixtures/argos/): V_f, E_e,
    /// m_v and the reference's diagnostics per cell (policy, arena, camera),
    /// each judged by the fidelity rule (exit 1 if any quantity fails).
    Fidelity {
        #[command(flatten)]
        args: FidelityArgs,
    },
    /// Checks every kernel property on a trace (exit 1 if any fails).
    Check {
        /// The config the trace was made with.
        #[arg(long)]
        config: PathBuf,
        /// Override config fields, `key=value` (values as JSON, dotted keys
        /// reach sections; repeatable; one value per key, as for replicate).
        #[arg(long = "set")]
        set: Vec<String>,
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
            // One line: clap's first, with what it lists after a colon
            // ("required arguments were not provided: --config <CONFIG>").
            let text = e.to_string();
            let mut lines = text.lines().map(str::trim).filter(|l| !l.is_empty());
            let mut first = lines.next().unwrap_or("bad arguments").to_string();
            if first.ends_with(':') {
                let listed: Vec<&str> = lines.take_while(|l| !l.starts_with("Usage")).collect();
                first = format!("{first} {}", listed.join(", "));
            }
            return Err(CliError::Input(
                first.trim_start_matches("error: ").to_string(),
            ));
        }
    };
    match cli.command {
        Command::Run { run, json } => crate::run::command(&run, json),
        Command::Trace { run, out } => crate::trace::command(&run, &out),
        Command::View { args } => crate::view::command(&args),
        Command::Check { config, set, trace } => crate::check::command(&config, &set, &trace),
        Command::Fidelity { args } => crate::fidelity::command(&args),
        Command::Legs { args } => crate::legs::command(&args),
        Command::Bench {
            json,
            max_n,
            paper_runs,
            stepped_runs,
            quiet,
        } => crate::bench::command(json.as_deref(), max_n, paper_runs, stepped_runs, quiet),
        Command::BenchPoint { n, mission_steps } => crate::bench::point(n, mission_steps),
        Command::Meanfield { args } => crate::meanfield::command(&args),
        Command::Replicate { config, set, study } => crate::study::replicate(&config, &set, &study),
        Command::Paper { study } => crate::paper::command(&study),
        Command::Plot {
            config,
            set,
            out,
            study,
        } => crate::plot::command(&config, &set, &out, &study),
        Command::Merge {
            shards,
            json,
            bootstrap,
        } => crate::merge::command(&shards, json.as_deref(), bootstrap),
        Command::Audit {
            records,
            bless,
            replay,
            config,
            sample,
        } => match replay {
            Some(report) => crate::audit::replay(&report, &config, sample.map(|k| k as usize)),
            None => crate::audit::command(&records, bless),
        },
    }
}
