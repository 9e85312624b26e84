//! `analysis`: the command line over the `kernel` and `model` crates. A thin binary:
//! parse arguments, load and validate inputs, call the library, print.
//! Bad input exits with code 2 and one line on stderr naming what is wrong;
//! nothing is written to an output path unless the whole output is ready.

mod audit;
mod bench;
mod chases;
mod check;
mod cli;
mod config_file;
mod error;
mod fidelity;
mod journal;
mod legs;
mod meanfield;
mod merge;
mod output;
mod paper;
mod plot;
mod progress;
mod replicate;
mod report;
mod run;
mod stats;
mod study;
mod trace;
mod view;

use std::process::ExitCode;

fn main() -> ExitCode {
    match cli::main() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
