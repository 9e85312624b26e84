//! Shared helpers for the cross-crate suites: run a mission with a trace
//! in memory and check it.

use kernel::trace::{self, JsonLines};
use kernel::trace_check::{self, Limits, Stats};
use kernel::{Config, PolicyKind, RunOptions, RunResult};

/// The paper's fixtures, by name, as shipped in `fixtures/`.
pub fn fixture(name: &str) -> Config {
    let path = format!("{}/../fixtures/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    Config::from_json(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// Runs with a trace kept in memory; returns the result and the trace bytes.
pub fn traced_run(cfg: &Config, policy: PolicyKind, seed: u64) -> (RunResult, Vec<u8>) {
    let mut sink = JsonLines::new(Vec::new());
    let opts = RunOptions {
        check_invariants: true,
        ..RunOptions::default()
    };
    let res = kernel::run_policy(cfg, policy, seed, &mut sink, opts)
        .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
    (res, sink.finish().expect("in-memory trace"))
}

/// Runs, traces and checks every trace property; panics with every violation.
pub fn run_and_check(cfg: &Config, policy: PolicyKind, seed: u64) -> (RunResult, Stats) {
    let (res, bytes) = traced_run(cfg, policy, seed);
    let text = std::str::from_utf8(&bytes).expect("utf-8 trace");
    let records = trace::parse(text).expect("trace parses");
    match trace_check::check(&records, cfg, Limits::default()) {
        Ok(stats) => (res, stats),
        // The whole config, so a failure drawn at random can be re-run.
        Err(errs) => panic!(
            "policy {policy}, seed {seed}: {} violations, first: {:#?}\nconfig: {}",
            errs.len(),
            &errs[..errs.len().min(5)],
            serde_json::to_string(cfg).unwrap_or_else(|e| format!("(unprintable: {e})"))
        ),
    }
}
