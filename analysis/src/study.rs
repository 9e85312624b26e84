//! A study: what `replicate`, `paper` and `plot` share. Validates the study
//! arguments, runs the plan (sharded, journaled, in parallel), builds the
//! report and writes it (table on stdout, JSON, CSV or a shard file).

use crate::cli::StudyArgs;
use crate::error::CliError;
use crate::output::write_output;
use crate::replicate::{Plan, RunRecord, Scenario, Seeding};
use crate::report::{ConfigInfo, Manifest, Report};
use kernel::{PolicyKind, RunOptions};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The `replicate` command: every config file times every `--set` point.
pub fn replicate(configs: &[PathBuf], sets: &[String], args: &StudyArgs) -> Result<(), CliError> {
    let scenarios = crate::config_file::scenarios_from_files(configs, sets)?;
    report_study(scenarios, args, false)
}

/// Sizes rayon's global pool (`--threads`); returns the thread count.
pub fn set_threads(threads: Option<usize>) -> Result<usize, CliError> {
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

/// One line of a shard file.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(tag = "type", rename_all = "lowercase")]
pub enum ShardLine {
    Shard {
        index: u64,
        count: u64,
        manifest: Manifest,
    },
    Run(RunRecord),
}

/// A finished study: the plan, every run (with series when asked), the report.
pub struct Study {
    pub plan: Plan,
    pub runs: Vec<(RunRecord, Option<kernel::metrics::Series>)>,
    pub report: Option<Report>,
    pub wall: f64,
    pub threads: usize,
    pub integrator: kernel::Integrator,
}

/// Validates the study arguments, runs the (sharded) plan, builds the report.
pub fn run_study(
    scenarios: Vec<Scenario>,
    args: &StudyArgs,
    series: bool,
) -> Result<Study, CliError> {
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
    let integrator = args
        .integrator
        .resolve_for(scenarios.iter().map(|s| &s.config))?;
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
    let pb = crate::progress::runs(jobs.len() as u64, args.quiet);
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

/// Runs a study and writes what it gives: the table (the paper's with
/// `paper`), the JSON report, CSV, or with `--shard` the shard file.
pub fn report_study(
    scenarios: Vec<Scenario>,
    args: &StudyArgs,
    paper: bool,
) -> Result<(), CliError> {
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

/// Prints the table (on stderr when the JSON goes to stdout) and writes
/// the JSON report, refusing a report with a non-finite number.
pub fn finish_report(report: &Report, json: Option<&Path>, paper: bool) -> Result<(), CliError> {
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
