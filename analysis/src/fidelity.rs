//! The kernel beside the ARGoS reference (`fixtures/argos/`): the paper's
//! controller run in ARGoS 3 on foot-bots, the kernel's physics reference.
//!
//! What it owns: the reference's per-run records, grouped in cells
//! (policy, arena side, camera range); the same quantities from kernel
//! runs of the matching config; and the fidelity rule, per quantity and
//! cell: a quantity fails when the kernel's mean differs from the
//! reference's by more than its tolerance (10 % of the reference, or one
//! point of E_e) *and* by more than 3 standard errors of the difference
//! (Welch's, from both samples), so neither noise alone nor a difference
//! within tolerance fails it.

use crate::cli::FidelityArgs;
use crate::config_file::load_config_single;
use crate::error::CliError;
use crate::output::write_output;
use crate::stats::estimate;
use crate::study::set_threads;
use kernel::trace::NoTrace;
use kernel::{Config, PolicyKind, RunOptions};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// How close a kernel mean must be to the reference's.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Tolerance {
    /// A share of the reference's mean.
    Relative(f64),
    /// An absolute difference.
    Absolute(f64),
}

impl Tolerance {
    fn allowed(self, reference: f64) -> f64 {
        match self {
            Tolerance::Relative(r) => r * reference.abs(),
            Tolerance::Absolute(a) => a,
        }
    }
}

/// The quantities compared, in table order: name, what it is, tolerance.
pub const QUANTITIES: [(&str, &str, Tolerance); 11] = [
    ("V_f", "eq. 9", Tolerance::Relative(0.10)),
    ("E_e", "eq. 10", Tolerance::Absolute(0.01)),
    ("m_v", "eq. 11", Tolerance::Relative(0.10)),
    (
        "mean_trip_s",
        "mean trip, leaving Wait to arriving back (s)",
        Tolerance::Relative(0.10),
    ),
    ("trips", "trips per run", Tolerance::Relative(0.10)),
    (
        "success",
        "share of trips that deliver",
        Tolerance::Relative(0.10),
    ),
    (
        "wait_share",
        "share of robot time in Wait",
        Tolerance::Relative(0.10),
    ),
    (
        "rotating_share",
        "share of moving time rotating in place",
        Tolerance::Relative(0.10),
    ),
    (
        "avoid_nest",
        "avoidances in the nest",
        Tolerance::Relative(0.10),
    ),
    (
        "avoid_rim",
        "avoidances in the rim band (0.25 m beyond the nest)",
        Tolerance::Relative(0.10),
    ),
    (
        "avoid_outside",
        "avoidances farther out",
        Tolerance::Relative(0.10),
    ),
];

/// Standard errors of the difference beyond which a difference outside
/// tolerance fails.
pub const Z_FAIL: f64 = 3.0;

/// One run's quantities, in [`QUANTITIES`] order.
pub type Values = [f64; 11];

/// One reference run, the columns this module reads (README of fixtures/argos).
#[derive(Debug, Deserialize)]
struct ReferenceRow {
    policy: String,
    #[serde(rename = "L")]
    arena_side: f64,
    camera_range: f64,
    seed: u64,
    #[serde(rename = "Vf")]
    v_f: f64,
    #[serde(rename = "Ee")]
    e_e: f64,
    mv: f64,
    trips: f64,
    trips_ok: f64,
    mean_trip_s: f64,
    rot_frac_moving: f64,
    frac_wait: f64,
    avoid_in_nest: f64,
    avoid_rim: f64,
    avoid_outside: f64,
}

/// A reference cell and its runs.
#[derive(Clone, Debug)]
pub struct Cell {
    pub policy: PolicyKind,
    pub arena_side: f64,
    pub camera_range: f64,
    pub runs: Vec<Values>,
}

impl Cell {
    pub fn label(&self) -> String {
        format!(
            "{} L = {} m, camera {} m",
            self.policy, self.arena_side, self.camera_range
        )
    }
}

/// Reads reference CSV files into cells, in a fixed order (policy, arena
/// side descending, camera range).
pub fn load_reference(paths: &[&Path]) -> Result<Vec<Cell>, String> {
    let mut sources = Vec::new();
    for path in paths {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        sources.push((path.display().to_string(), text));
    }
    let named: Vec<(&str, &str)> = sources
        .iter()
        .map(|(n, t)| (n.as_str(), t.as_str()))
        .collect();
    parse_reference(&named)
}

/// The reference's cells from CSV texts, each named for its errors.
pub fn parse_reference(sources: &[(&str, &str)]) -> Result<Vec<Cell>, String> {
    let mut cells: Vec<Cell> = Vec::new();
    for (name, text) in sources {
        let mut reader = csv::Reader::from_reader(text.as_bytes());
        for (line, row) in reader.deserialize::<ReferenceRow>().enumerate() {
            let r = row.map_err(|e| format!("{name} row {}: {e}", line + 2))?;
            let policy: PolicyKind = r
                .policy
                .parse()
                .map_err(|e| format!("{name} row {}: {e}", line + 2))?;
            let values = [
                r.v_f,
                r.e_e,
                r.mv,
                r.mean_trip_s,
                r.trips,
                if r.trips > 0.0 {
                    r.trips_ok / r.trips
                } else {
                    0.0
                },
                r.frac_wait,
                r.rot_frac_moving,
                r.avoid_in_nest,
                r.avoid_rim,
                r.avoid_outside,
            ];
            let _ = r.seed;
            match cells.iter_mut().find(|c| {
                c.policy == policy
                    && c.arena_side == r.arena_side
                    && c.camera_range == r.camera_range
            }) {
                Some(c) => c.runs.push(values),
                None => cells.push(Cell {
                    policy,
                    arena_side: r.arena_side,
                    camera_range: r.camera_range,
                    runs: vec![values],
                }),
            }
        }
    }
    cells.sort_by(|a, b| {
        (a.policy, -a.arena_side, a.camera_range)
            .partial_cmp(&(b.policy, -b.arena_side, b.camera_range))
            .expect("finite cell keys")
    });
    Ok(cells)
}

/// The shipped reference (`fixtures/argos/`), built into the binary for
/// `analysis paper`'s ARGoS column.
pub const BUILT_IN_REFERENCE: [(&str, &str); 3] = [
    (
        "fixtures/argos/runs-L4.csv",
        include_str!("../../fixtures/argos/runs-L4.csv"),
    ),
    (
        "fixtures/argos/runs-more.csv",
        include_str!("../../fixtures/argos/runs-more.csv"),
    ),
    (
        "fixtures/argos/runs-sweep-more.csv",
        include_str!("../../fixtures/argos/runs-sweep-more.csv"),
    ),
];

/// The same quantities from one kernel run.
pub fn kernel_values(res: &kernel::RunResult) -> Values {
    let s = &res.summary;
    let d = &res.diagnostics;
    [
        s.v_f,
        s.e_e,
        s.m_v,
        d.mean_trip(),
        d.trips as f64,
        d.success(),
        d.wait_share(),
        d.rotating_share(),
        d.avoid_in_nest as f64,
        d.avoid_rim as f64,
        d.avoid_outside as f64,
    ]
}

/// One quantity of one cell, both sides.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    pub quantity: &'static str,
    pub reference: f64,
    pub reference_se: f64,
    pub kernel: f64,
    pub kernel_se: f64,
    /// Kernel minus reference, and as a share of the reference.
    pub difference: f64,
    pub relative: f64,
    pub tolerance: Tolerance,
    /// |difference| over its standard error.
    pub z: f64,
    pub pass: bool,
}

/// A cell's comparison.
#[derive(Clone, Debug, Serialize)]
pub struct CellReport {
    pub cell: String,
    pub policy: String,
    pub arena_side: f64,
    pub camera_range: f64,
    pub reference_runs: usize,
    pub kernel_runs: usize,
    pub rows: Vec<Row>,
}

impl CellReport {
    pub fn pass(&self) -> bool {
        self.rows.iter().all(|r| r.pass)
    }
}

fn mean_se(xs: &[f64]) -> (f64, f64) {
    let e = estimate(xs);
    (e.mean, e.sd / (xs.len().max(1) as f64).sqrt())
}

/// Compares the kernel's runs of a cell with the reference's.
pub fn compare(cell: &Cell, kernel: &[Values]) -> CellReport {
    let rows = QUANTITIES
        .iter()
        .enumerate()
        .map(|(q, &(name, _, tolerance))| {
            let r: Vec<f64> = cell.runs.iter().map(|v| v[q]).collect();
            let k: Vec<f64> = kernel.iter().map(|v| v[q]).collect();
            let (rm, rse) = mean_se(&r);
            let (km, kse) = mean_se(&k);
            let difference = km - rm;
            let se = (rse * rse + kse * kse).sqrt();
            let z = if se > 0.0 {
                difference.abs() / se
            } else if difference == 0.0 {
                0.0
            } else {
                f64::INFINITY
            };
            let within = difference.abs() <= tolerance.allowed(rm);
            Row {
                quantity: name,
                reference: rm,
                reference_se: rse,
                kernel: km,
                kernel_se: kse,
                difference,
                relative: if rm != 0.0 { difference / rm } else { 0.0 },
                tolerance,
                z,
                pass: within || z <= Z_FAIL,
            }
        })
        .collect();
    CellReport {
        cell: cell.label(),
        policy: cell.policy.name().into(),
        arena_side: cell.arena_side,
        camera_range: cell.camera_range,
        reference_runs: cell.runs.len(),
        kernel_runs: kernel.len(),
        rows,
    }
}

/// Runs `runs` kernel missions (seeds 1, 2, ...) of each cell, on the
/// config whose arena side matches the cell's, with the cell's camera
/// range, in parallel; reports in cell order.
pub fn run_cells(
    cells: &[Cell],
    configs: &[Config],
    runs: u64,
    progress: &indicatif::ProgressBar,
) -> Result<Vec<CellReport>, String> {
    let mut reports = Vec::with_capacity(cells.len());
    for cell in cells {
        let base = configs
            .iter()
            .find(|c| c.arena_side == cell.arena_side)
            .ok_or_else(|| {
                format!(
                    "no config with arena_side = {} for reference cell {}",
                    cell.arena_side,
                    cell.label()
                )
            })?;
        let mut cfg = base.clone();
        cfg.camera_range = cell.camera_range;
        cfg.validate().map_err(|e| e.to_string())?;
        let values = (1..=runs)
            .into_par_iter()
            .map(|seed| {
                let res = kernel::run_policy(
                    &cfg,
                    cell.policy,
                    seed,
                    &mut NoTrace,
                    RunOptions::default(),
                )
                .map(|res| kernel_values(&res))
                .map_err(|e| format!("{} seed {seed}: {e}", cell.label()));
                progress.inc(1);
                res
            })
            .collect::<Result<Vec<Values>, String>>()?;
        reports.push(compare(cell, &values));
    }
    Ok(reports)
}

/// The human table: per cell, every quantity on both sides.
pub fn table(reports: &[CellReport]) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    for r in reports {
        let verdict = if r.pass() { "PASS" } else { "FAIL" };
        let _ = writeln!(
            out,
            "{verdict} {} ({} reference runs, {} kernel runs)",
            r.cell, r.reference_runs, r.kernel_runs
        );
        let _ = writeln!(
            out,
            "  {:<15} {:>18} {:>18} {:>8} {:>6}  verdict",
            "quantity", "ARGoS (se)", "kernel (se)", "diff", "z"
        );
        for row in &r.rows {
            let diff = match row.tolerance {
                Tolerance::Absolute(_) => format!("{:+.4}", row.difference),
                Tolerance::Relative(_) => format!("{:+.1}%", 100.0 * row.relative),
            };
            let _ = writeln!(
                out,
                "  {:<15} {:>18} {:>18} {:>8} {:>6.1}  {}",
                row.quantity,
                format!("{:.4} ({:.4})", row.reference, row.reference_se),
                format!("{:.4} ({:.4})", row.kernel, row.kernel_se),
                diff,
                row.z,
                if row.pass { "ok" } else { "FAIL" }
            );
        }
    }
    out
}

/// `analysis fidelity`: every reference cell (or those `--policy` and
/// `--camera` pick) beside the kernel; exit 1 if any cell fails.
pub fn command(args: &FidelityArgs) -> Result<(), CliError> {
    set_threads(args.threads)?;
    let configs = args
        .config
        .iter()
        .map(|p| load_config_single(p, &args.set))
        .collect::<Result<Vec<_>, _>>()?;
    let refs: Vec<&Path> = args.reference.iter().map(|p| p.as_path()).collect();
    let cells: Vec<Cell> = load_reference(&refs)
        .map_err(CliError::Input)?
        .into_iter()
        .filter(|c| args.policy.is_empty() || args.policy.contains(&c.policy))
        .filter(|c| args.camera.is_none_or(|r| c.camera_range == r))
        .collect();
    if cells.is_empty() {
        return Err(CliError::Input(
            "--policy/--camera: no reference cell matches".into(),
        ));
    }
    let pb = crate::progress::runs(cells.len() as u64 * args.runs, args.quiet);
    let reports = run_cells(&cells, &configs, args.runs, &pb).map_err(CliError::Failed)?;
    pb.finish_and_clear();
    print!("{}", table(&reports));
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&reports).expect("serialisable") + "\n";
        write_output(path, text.as_bytes())?;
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
