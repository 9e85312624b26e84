//! `analysis check`: every property of `kernel::trace_check` re-derived
//! from a trace file and the config it was made with.

use crate::config_file::load_config_single;
use crate::error::CliError;
use kernel::trace_check::{self, Limits};
use std::path::Path;

/// The `check` command: PASS with the measured margins, or the first 20
/// violations (exit 1).
pub fn command(config: &Path, sets: &[String], trace: &Path) -> Result<(), CliError> {
    let cfg = load_config_single(config, sets)?;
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
