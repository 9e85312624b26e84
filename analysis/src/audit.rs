//! Reproducibility audits.
//!
//! A golden record (`fixtures/audit/*.json`) pins one run: its config (a file
//! plus overrides, and the config's hash), policy and seed, the SHA-256 of its
//! trace body (every line after the header, whose build stamp may change
//! without the run changing) and its summary. `audit` re-runs each record and
//! reports PASS or FAIL with what differs; `audit --bless` rewrites the
//! pinned values. `audit --replay` re-runs the runs a report lists.

use crate::error::CliError;
use crate::output::write_output;
use crate::replicate::RunRecord;
use crate::report::Report;
use kernel::trace::{JsonLines, NoTrace, Summary};
use kernel::{Config, PolicyKind, RunOptions};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Loads a config file with `key=value` overrides (the CLI's loader).
pub type ConfigLoader = dyn Fn(&Path, &[String]) -> Result<Config, String>;

/// One golden record.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Golden {
    pub case: String,
    pub description: String,
    /// Config file, relative to the record's directory.
    pub base: String,
    /// Overrides applied to it, `key=value` with JSON values.
    #[serde(default)]
    pub set: Vec<String>,
    pub config_hash: String,
    pub policy: String,
    pub seed: u64,
    pub trace_body_sha256: String,
    pub trace_lines: usize,
    pub summary: Summary,
}

/// What a golden record's case gives today.
pub struct Outcome {
    pub config_hash: String,
    pub trace_body_sha256: String,
    pub trace_lines: usize,
    pub summary: Summary,
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Runs a case with a trace in memory and digests the trace body.
pub fn run_case(cfg: &Config, policy: PolicyKind, seed: u64) -> Result<Outcome, String> {
    let mut sink = JsonLines::new(Vec::new());
    let res = kernel::run_policy(cfg, policy, seed, &mut sink, RunOptions::default())
        .map_err(|e| e.to_string())?;
    let bytes = sink.finish().map_err(|e| e.to_string())?;
    let body_start = bytes.iter().position(|&b| b == b'\n').map_or(0, |k| k + 1);
    Ok(Outcome {
        config_hash: cfg.hash(),
        trace_body_sha256: hex(&Sha256::digest(&bytes[body_start..])),
        trace_lines: bytes.iter().filter(|&&b| b == b'\n').count(),
        summary: res.summary,
    })
}

/// The record files to audit: the given ones, or every `*.json` in `dir`.
pub fn record_files(given: &[PathBuf], dir: &Path) -> Result<Vec<PathBuf>, String> {
    if !given.is_empty() {
        return Ok(given.to_vec());
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(format!("{}: no golden records", dir.display()));
    }
    Ok(files)
}

/// Reads a record and the config it names.
pub fn load(
    path: &Path,
    load_config: &ConfigLoader,
) -> Result<(Golden, Config, PolicyKind), String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let golden: Golden = serde_json::from_str(&text)
        .map_err(|e| format!("{}: not a golden record: {e}", path.display()))?;
    let base = path.parent().unwrap_or(Path::new(".")).join(&golden.base);
    let cfg = load_config(&base, &golden.set).map_err(|e| format!("case {}: {e}", golden.case))?;
    let policy: PolicyKind = golden
        .policy
        .parse()
        .map_err(|e| format!("case {}: {e}", golden.case))?;
    Ok((golden, cfg, policy))
}

/// Every way today's outcome differs from the record, in words.
pub fn differences(g: &Golden, now: &Outcome) -> Vec<String> {
    let mut d = Vec::new();
    if g.config_hash != now.config_hash {
        d.push(format!(
            "config changed: record has config_hash {}, the config now hashes to {}",
            g.config_hash, now.config_hash
        ));
    }
    if g.trace_lines != now.trace_lines {
        d.push(format!(
            "trace has {} lines, record says {}",
            now.trace_lines, g.trace_lines
        ));
    }
    if g.trace_body_sha256 != now.trace_body_sha256 {
        d.push(format!(
            "trace body sha256 {} differs from the record's {}",
            now.trace_body_sha256, g.trace_body_sha256
        ));
    }
    d.extend(summary_differences(&g.summary, &now.summary));
    d
}

/// Field-by-field differences of two summaries (exact: these are replays).
pub fn summary_differences(want: &Summary, got: &Summary) -> Vec<String> {
    let a = serde_json::to_value(want).expect("serialises");
    let b = serde_json::to_value(got).expect("serialises");
    let (a, b) = (
        a.as_object().expect("object"),
        b.as_object().expect("object"),
    );
    a.iter()
        .filter(|(k, v)| b.get(*k) != Some(v))
        .map(|(k, v)| {
            format!(
                "{k} is {} now, was {v}",
                b.get(k).map_or("missing".into(), |x| x.to_string())
            )
        })
        .collect()
}

/// Picks `k` runs spread evenly over a report's runs (all when `k` is None).
pub fn sample(runs: &[RunRecord], k: Option<usize>) -> Vec<&RunRecord> {
    match k {
        Some(k) if k < runs.len() => (0..k).map(|i| &runs[i * runs.len() / k]).collect(),
        _ => runs.iter().collect(),
    }
}

/// The configs of a report, resolved against files on disk by label; a
/// config whose hash differs from the report's is refused.
pub fn report_configs(
    report: &Report,
    files: &[PathBuf],
    load_config: &ConfigLoader,
) -> Result<Vec<(String, Config)>, String> {
    let mut out = Vec::new();
    for info in &report.manifest.configs {
        let stem = info.label.split('[').next().unwrap_or(&info.label);
        let file = files
            .iter()
            .find(|f| f.file_stem().is_some_and(|s| s.to_string_lossy() == stem))
            .ok_or_else(|| {
                format!(
                    "the report's config {} needs --config {stem}.json (the file it was made from)",
                    info.label
                )
            })?;
        let cfg = load_config(file, &info.overrides)?;
        if cfg.hash() != info.hash {
            return Err(format!(
                "{}: config hash {} does not match the report's {} ({}): the config on disk changed",
                file.display(),
                cfg.hash(),
                info.hash,
                info.label
            ));
        }
        out.push((info.label.clone(), cfg));
    }
    Ok(out)
}

/// The CLI's config loader, as [`ConfigLoader`] wants it.
fn config_loader(path: &Path, sets: &[String]) -> Result<Config, String> {
    crate::config_file::load_config_with(path, sets).map_err(|e| e.to_string())
}

/// The `audit` command: every golden record re-run, PASS or FAIL per case
/// (or, with `bless`, the records rewritten from today's runs).
pub fn command(records: &[PathBuf], bless: bool) -> Result<(), CliError> {
    let files = record_files(records, Path::new("fixtures/audit")).map_err(CliError::Input)?;
    let start = Instant::now();
    let mut failed = 0;
    for file in &files {
        let (golden, cfg, policy) = match load(file, &config_loader) {
            Ok(x) => x,
            Err(e) => {
                println!("FAIL {e}");
                failed += 1;
                continue;
            }
        };
        let now = run_case(&cfg, policy, golden.seed)
            .map_err(|e| CliError::Failed(format!("case {}: {e}", golden.case)))?;
        if bless {
            let blessed = Golden {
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
        let diffs = differences(&golden, &now);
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

/// `audit --replay`: the runs a report lists re-run, each measure compared.
pub fn replay(report: &Path, configs: &[PathBuf], count: Option<usize>) -> Result<(), CliError> {
    let text = std::fs::read_to_string(report)
        .map_err(|e| CliError::Input(format!("--replay {}: {e}", report.display())))?;
    let report: Report = serde_json::from_str(&text).map_err(|e| {
        CliError::Input(format!("--replay {}: not a report: {e}", report.display()))
    })?;
    let cfgs = report_configs(&report, configs, &config_loader).map_err(CliError::Input)?;
    let runs = sample(&report.per_run, count);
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
                Ok(summary_differences(&r.summary, &res.summary))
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
