//! `analysis trace`: one run written as a JSON Lines trace (design.md
//! section 6), stamped with the build that wrote it.

use crate::cli::RunArgs;
use crate::error::CliError;
use crate::output::write_atomic;
use kernel::trace::JsonLines;
use std::path::Path;

/// The `trace` command.
pub fn command(args: &RunArgs, out: &Path) -> Result<(), CliError> {
    let mut sink = JsonLines::with_manifest(Vec::new(), crate::report::build_manifest());
    let (_, res) = crate::run::run_one(args, &mut sink)?;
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
