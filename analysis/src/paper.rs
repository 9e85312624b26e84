//! The paper's Section 4: its published numbers, its fixtures, and its
//! claims (RTSM better than ARTM on V_f, E_e and m_v in both arenas),
//! judged against a replication at p < 0.01, with the ARGoS physics
//! reference (`fixtures/argos/`) beside both where it ran the same world.

use crate::cli::StudyArgs;
use crate::error::CliError;
use crate::fidelity::{parse_reference, Cell, BUILT_IN_REFERENCE};
use crate::replicate::Scenario;
use crate::report::Report;
use crate::stats::{estimate, welch};
use kernel::Config;

/// The fixtures, compiled in so `analysis paper` runs from any directory.
pub const FIXTURES: [(&str, &str); 2] = [
    ("paper-L4", include_str!("../../fixtures/paper-L4.json")),
    ("paper-L3", include_str!("../../fixtures/paper-L3.json")),
];

/// Published means: (config label, policy, V_f, E_e as a fraction, m_v).
pub const PUBLISHED: [(&str, &str, f64, f64, f64); 4] = [
    ("paper-L4", "rtsm", 2.3022, 0.1509, 50.5707),
    ("paper-L4", "artm", 2.7583, 0.1311, 70.7933),
    ("paper-L3", "rtsm", 1.6902, 0.193, 50.3093),
    ("paper-L3", "artm", 2.0439, 0.159, 82.8973),
];

/// Significance level at which a claim is judged.
pub const ALPHA: f64 = 0.01;

fn published(config: &str, policy: &str, metric: &str) -> Option<f64> {
    PUBLISHED
        .iter()
        .find(|p| p.0 == config && p.1 == policy)
        .map(|p| match metric {
            "V_f" => p.2,
            "E_e" => p.3,
            _ => p.4,
        })
}

/// The ARGoS reference's runs for a result, where it has that cell: the
/// result's config is a built-in paper fixture, unchanged (same hash, no
/// overrides), and the reference ran its arena side and camera range.
fn reference_runs<'a>(
    report: &Report,
    built_in: &[Scenario],
    reference: &'a [Cell],
    config: &str,
    policy: &str,
) -> Option<&'a Cell> {
    let sc = built_in.iter().find(|sc| sc.label == config)?;
    let info = report.manifest.configs.iter().find(|c| c.label == config)?;
    if !info.overrides.is_empty() || info.hash != sc.hash {
        return None;
    }
    reference.iter().find(|c| {
        c.policy.name() == policy
            && c.arena_side == sc.config.arena_side
            && c.camera_range == sc.config.camera_range
    })
}

/// A measure's column in the reference's runs (V_f, E_e, m_v).
fn reference_column(cell: &Cell, metric: &str) -> Vec<f64> {
    let k = match metric {
        "V_f" => 0,
        "E_e" => 1,
        _ => 2,
    };
    cell.runs.iter().map(|v| v[k]).collect()
}

/// The side-by-side table (the paper, the ARGoS reference where it has
/// the cell, this kernel) and the verdict on each claim, in the kernel's
/// runs and in the reference's.
pub fn table(report: &Report) -> String {
    let reference = parse_reference(&BUILT_IN_REFERENCE).unwrap_or_default();
    let built_in = built_in_scenarios(&FIXTURES).unwrap_or_default();
    let mut out = String::from(
        "arena  policy measure     paper    ARGoS [95% CI]                 ours [95% CI]                    paper in CI\n",
    );
    for c in &report.results {
        let cell = reference_runs(report, &built_in, &reference, &c.config, &c.policy);
        for metric in ["V_f", "E_e", "m_v"] {
            let Some(paper) = published(&c.config, &c.policy, metric) else {
                continue;
            };
            let i = c.get(metric);
            let scale = if metric == "E_e" { 100.0 } else { 1.0 };
            let unit = if metric == "E_e" { " %" } else { "" };
            let inside = paper >= i.ci95[0] && paper <= i.ci95[1];
            let argos = match cell {
                Some(cell) => {
                    let e = estimate(&reference_column(cell, metric));
                    format!(
                        "{:>8.4} [{:.4}, {:.4}]{unit}",
                        e.mean * scale,
                        e.ci95.0 * scale,
                        e.ci95.1 * scale
                    )
                }
                None => "-".into(),
            };
            out.push_str(&format!(
                "{:<6} {:<6} {:<7}{:>9.4}{unit:<2} {argos:<30} {:>8.4} [{:.4}, {:.4}]{unit:<4} {}\n",
                format!("{} m", c.arena_side),
                c.policy,
                metric,
                paper * scale,
                i.mean * scale,
                i.ci95[0] * scale,
                i.ci95[1] * scale,
                if inside { "yes" } else { "no" }
            ));
        }
    }
    out.push_str(&format!(
        "\nclaim (RTSM better than ARTM), Welch two-sided, holds when p < {ALPHA} in the claimed direction\n"
    ));
    for cmp in &report.comparisons {
        if !matches!(
            (cmp.a.as_str(), cmp.b.as_str()),
            ("rtsm", "artm") | ("artm", "rtsm")
        ) {
            continue;
        }
        let mean = |p: &str| {
            report
                .results
                .iter()
                .find(|r| r.config == cmp.config && r.policy == p)
                .map(|r| r.get(&cmp.metric).mean)
                .unwrap_or(f64::NAN)
        };
        let scale = if cmp.metric == "E_e" { 100.0 } else { 1.0 };
        let (r, a) = (mean("rtsm") * scale, mean("artm") * scale);
        let holds = |r: f64, a: f64, p: f64| {
            let better = if cmp.metric == "E_e" { r > a } else { r < a };
            if better && p < ALPHA {
                "HOLDS"
            } else {
                "does not hold"
            }
        };
        let claim = match cmp.metric.as_str() {
            "V_f" => "RTSM keeps F closer to F_d (lower V_f)",
            "E_e" => "RTSM is more energy efficient (higher E_e)",
            _ => "RTSM avoids less (lower m_v)",
        };
        out.push_str(&format!(
            "{:<9} {:<44} ours: RTSM {:.4} vs ARTM {:.4}, p = {}: {}\n",
            cmp.config,
            claim,
            r,
            a,
            crate::stats::fmt_p(cmp.p_value),
            holds(r, a, cmp.p_value)
        ));
        let cells = (
            reference_runs(report, &built_in, &reference, &cmp.config, "rtsm"),
            reference_runs(report, &built_in, &reference, &cmp.config, "artm"),
        );
        if let (Some(rc), Some(ac)) = cells {
            let (rx, ax) = (
                reference_column(rc, &cmp.metric),
                reference_column(ac, &cmp.metric),
            );
            let (p, _) = welch(&rx, &ax);
            let (rm, am) = (estimate(&rx).mean * scale, estimate(&ax).mean * scale);
            out.push_str(&format!(
                "{:<9} {:<44} ARGoS: RTSM {:.4} vs ARTM {:.4}, p = {}: {}\n",
                "",
                "",
                rm,
                am,
                crate::stats::fmt_p(p),
                holds(rm, am, p)
            ));
        }
    }
    out
}

/// The `paper` command: the study over both built-in fixtures, reported
/// with the paper's numbers beside ours.
pub fn command(study: &StudyArgs) -> Result<(), CliError> {
    crate::study::report_study(built_in_scenarios(&FIXTURES)?, study, true)
}

/// Built-in fixtures `(label, JSON)` as scenarios with no overrides.
pub fn built_in_scenarios(fixtures: &[(&str, &str)]) -> Result<Vec<Scenario>, CliError> {
    fixtures
        .iter()
        .map(|(label, text)| {
            let cfg = Config::from_json(text)
                .map_err(|e| CliError::Failed(format!("built-in {label}: {e}")))?;
            Ok(Scenario::new(label.to_string(), cfg, Vec::new()))
        })
        .collect()
}
