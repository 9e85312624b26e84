//! `analysis view`: a run rendered as one self-contained HTML page that
//! replays it in the browser (docs/output.md, "Replay page").
//!
//! Two forms: `--config F [--set k=v] --policy P --seed S` makes the run
//! and renders it; `--trace FILE` renders an existing trace (version 1 or
//! 2; a version-1 trace has no ledger in its header, so it is taken from
//! `--config` if given, else the paper's defaults, and the page says so).
//!
//! The Rust side ([`replay`]) checks the trace and packs it into columnar
//! JSON; the page (`page.html`, `replay.css`, `replay.js`, all inlined, no
//! network) interpolates the trace's own segments, never re-simulating.

mod replay;

use crate::cli::{IntegratorArgs, RunArgs, ViewArgs};
use crate::config_file::load_config_single;
use crate::error::CliError;
use crate::output::write_atomic;
use kernel::trace::{LedgerParams, Record, TraceSink};
use kernel::Config;
use replay::{Ledger, Replay};

const PAGE: &str = include_str!("page.html");
const STYLE: &str = include_str!("replay.css");
const SCRIPT: &str = include_str!("replay.js");

/// Collects a run's trace records in memory, as the page needs them.
struct Collect(Vec<Record>);

impl TraceSink for Collect {
    fn enabled(&self) -> bool {
        true
    }
    fn write(&mut self, record: &Record) {
        self.0.push(record.clone());
    }
}

/// The `view` command.
pub fn command(args: &ViewArgs) -> Result<(), CliError> {
    let replay = match &args.trace {
        Some(path) => {
            let label = path.display().to_string();
            let bad = |e: String| CliError::Input(format!("{label}: {e}"));
            let text = std::fs::read_to_string(path).map_err(|e| bad(e.to_string()))?;
            let records = parse_trace(&text).map_err(bad)?;
            let config = match &args.config {
                Some(c) => Some((c, load_config_single(c, &args.set)?)),
                None => None,
            };
            let fallback = || match config {
                Some((path, cfg)) => Ledger {
                    params: LedgerParams::from(&cfg),
                    source: format!("--config {} (the trace has none)", path.display()),
                },
                None => Ledger {
                    // Config::default() is fixtures/paper-L4.json (a kernel unit test).
                    params: LedgerParams::from(&Config::default()),
                    source: "paper defaults, fixtures/paper-L4.json (the trace has none)".into(),
                },
            };
            replay::build(&records, format!("trace {label}"), fallback).map_err(bad)?
        }
        None => {
            let config = args.config.clone().ok_or_else(|| {
                CliError::Input("view: give --trace FILE, or --config FILE to make a run".into())
            })?;
            let run = RunArgs {
                config,
                set: args.set.clone(),
                policy: args.policy,
                seed: args.seed,
                check_invariants: false,
                integrator: IntegratorArgs::default(),
            };
            let mut sink = Collect(Vec::new());
            crate::run::run_one(&run, &mut sink)?;
            let mut label = format!(
                "run of {} --policy {} --seed {}",
                run.config.display(),
                run.policy,
                run.seed
            );
            for kv in &run.set {
                label.push_str(&format!(" --set {kv}"));
            }
            replay::build(&sink.0, label, || {
                unreachable!("the kernel writes the ledger")
            })
            .map_err(|e| CliError::Failed(format!("the run's own trace: {e}")))?
        }
    };
    let html = render(&replay);
    write_atomic(&args.out, html.as_bytes())
        .map_err(|e| CliError::Input(format!("--out {}: {e}", args.out.display())))?;
    eprintln!(
        "wrote {} ({} bytes, {} robots, {} segments)",
        args.out.display(),
        html.len(),
        replay.n_robots(),
        replay.n_segments()
    );
    Ok(())
}

/// Parses a whole trace, telling a cut-off file from a corrupt one.
fn parse_trace(text: &str) -> Result<Vec<Record>, String> {
    let records = kernel::trace::parse(text).map_err(|e| {
        let last = text.lines().filter(|l| !l.trim().is_empty()).count();
        let cut = !text.ends_with('\n');
        match e.strip_prefix("trace line ") {
            Some(rest) if cut && rest.starts_with(&format!("{last}:")) => {
                format!("truncated: line {last} is cut off")
            }
            _ => format!("not a valid trace: {e}"),
        }
    })?;
    if records.is_empty() {
        return Err("empty: not a trace".into());
    }
    Ok(records)
}

/// The page: the template with the style, the data and the script inlined.
fn render(replay: &Replay) -> String {
    let title = replay.title();
    fill(
        PAGE,
        &[
            ("{{TITLE}}", &html_escape(&title)),
            ("{{STYLE}}", STYLE),
            ("{{DATA}}", &replay.to_json()),
            ("{{SCRIPT}}", SCRIPT),
        ],
    )
}

/// Replaces each marker (once, in order of appearance in the template);
/// inserted text is never scanned again, so it may contain anything.
fn fill(template: &str, parts: &[(&str, &str)]) -> String {
    let mut out =
        String::with_capacity(template.len() + parts.iter().map(|p| p.1.len()).sum::<usize>());
    let mut rest = template;
    for (marker, text) in parts {
        let at = rest
            .find(marker)
            .unwrap_or_else(|| panic!("page.html lacks {marker}"));
        out.push_str(&rest[..at]);
        out.push_str(text);
        rest = &rest[at + marker.len()..];
    }
    out.push_str(rest);
    out
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markers_are_filled_once_and_inserted_text_is_left_alone() {
        let out = fill("a {{X}} b {{Y}} c", &[("{{X}}", "{{Y}}"), ("{{Y}}", "2")]);
        assert_eq!(out, "a {{Y}} b 2 c");
    }

    #[test]
    fn the_page_is_self_contained() {
        for part in [PAGE, STYLE, SCRIPT] {
            for needle in ["http://", "https://", "src=\"", "@import", "fetch("] {
                assert!(!part.contains(needle), "{needle} in the page");
            }
        }
        for marker in ["{{TITLE}}", "{{STYLE}}", "{{DATA}}", "{{SCRIPT}}"] {
            assert_eq!(PAGE.matches(marker).count(), 1, "{marker}");
            assert!(!STYLE.contains(marker) && !SCRIPT.contains(marker));
        }
    }

    #[test]
    fn truncation_is_told_from_corruption() {
        let event = r#"{"type":"event","t":1.0,"kind":"window","robot":null,"other":null}"#;
        let cut = format!("{event}\n{event}\n{}", &event[..20]);
        let cut = cut.as_str();
        assert!(parse_trace(cut)
            .unwrap_err()
            .starts_with("truncated: line 3"));
        let bad = "{\"type\":\"segment\",\"robot\":\"x\"}\n";
        assert!(parse_trace(bad)
            .unwrap_err()
            .starts_with("not a valid trace"));
        assert!(parse_trace("\n").unwrap_err().contains("empty"));
        // Whole lines, cut after one: parsed here, refused by the builder.
        assert_eq!(parse_trace(&format!("{event}\n")).unwrap().len(), 1);
    }
}
