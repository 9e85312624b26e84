//! `analysis merge`: shard files (`replicate --shard I/N --json F`) combined
//! into the very report one machine would have written, after checking they
//! belong to one study and that no run is missing or doubled.

use crate::error::CliError;
use crate::report::Manifest;
use crate::study::{finish_report, ShardLine};
use std::path::{Path, PathBuf};

/// The `merge` command.
pub fn command(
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
