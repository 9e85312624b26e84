//! The replication report (docs/output.md): manifest, per-cell estimates,
//! pairwise comparisons, every run; and the tidy CSV of per-tick series.
//! Built from run records sorted into plan order, so a report merged from
//! shards is byte-identical (results, comparisons, per_run) to one computed
//! on a single machine.

use crate::replicate::{RunRecord, Seeding, MEASURES};
use crate::stats::{bootstrap95, estimate, welch};
use kernel::metrics::Series;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConfigInfo {
    pub label: String,
    pub arena_side: f64,
    pub hash: String,
    /// `--set` overrides applied to the config file (`key=value`), if any.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub overrides: Vec<String>,
}

/// The build this binary is: stamped on traces and reports.
pub fn build_manifest() -> kernel::trace::BuildManifest {
    kernel::trace::BuildManifest {
        crate_version: env!("CARGO_PKG_VERSION").into(),
        git_commit: env!("BUILD_GIT_COMMIT").into(),
        rustc: env!("BUILD_RUSTC_VERSION").into(),
        target: env!("BUILD_TARGET").into(),
    }
}

/// Where a report came from. `threads` is recorded, never used.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    pub crate_version: String,
    pub git_commit: String,
    pub rustc: String,
    pub target: String,
    pub configs: Vec<ConfigInfo>,
    pub policies: Vec<String>,
    /// "derived" or "consecutive" (see `replicate::Seeding`).
    pub seeding: String,
    pub base_seed: u64,
    pub runs: u64,
    pub threads: usize,
    /// "event", or "stepped dt=..." for the fixed-step reference. Reports
    /// written before it existed are event-driven.
    #[serde(default = "event_integrator")]
    pub integrator: String,
}

fn event_integrator() -> String {
    "event".into()
}

impl Manifest {
    pub fn new(
        configs: Vec<ConfigInfo>,
        policies: Vec<String>,
        seeding: Seeding,
        runs: u64,
        threads: usize,
        integrator: String,
    ) -> Self {
        let (mode, base) = match seeding {
            Seeding::Derived(b) => ("derived", b),
            Seeding::Consecutive(b) => ("consecutive", b),
        };
        Self {
            crate_version: env!("CARGO_PKG_VERSION").into(),
            git_commit: env!("BUILD_GIT_COMMIT").into(),
            rustc: env!("BUILD_RUSTC_VERSION").into(),
            target: env!("BUILD_TARGET").into(),
            configs,
            policies,
            seeding: mode.into(),
            base_seed: base,
            runs,
            threads,
            integrator,
        }
    }

    /// Whether two manifests describe the same study (build facts and
    /// thread count aside).
    pub fn same_study(&self, other: &Manifest) -> bool {
        self.configs == other.configs
            && self.policies == other.policies
            && self.seeding == other.seeding
            && self.base_seed == other.base_seed
            && self.runs == other.runs
            && self.integrator == other.integrator
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    pub mean: f64,
    pub sd: f64,
    pub ci95: [f64; 2],
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub bootstrap95: Option<[f64; 2]>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CellResult {
    pub config: String,
    pub arena_side: f64,
    pub policy: String,
    pub runs: usize,
    #[serde(rename = "V_f")]
    pub v_f: Interval,
    #[serde(rename = "E_e")]
    pub e_e: Interval,
    pub m_v: Interval,
}

impl CellResult {
    pub fn get(&self, metric: &str) -> &Interval {
        match metric {
            "V_f" => &self.v_f,
            "E_e" => &self.e_e,
            _ => &self.m_v,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    pub config: String,
    pub a: String,
    pub b: String,
    pub metric: String,
    pub p_value: f64,
    /// Cohen's d of a minus b (pooled standard deviation).
    pub effect_size: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Report {
    pub manifest: Manifest,
    pub results: Vec<CellResult>,
    pub comparisons: Vec<Comparison>,
    pub per_run: Vec<RunRecord>,
}

impl Report {
    /// The first value that is not a finite number, by JSON path: no NaN or
    /// infinity may reach an output (serde_json would silently write null).
    pub fn non_finite(&self) -> Option<String> {
        for (i, c) in self.results.iter().enumerate() {
            for (m, v) in [("V_f", &c.v_f), ("E_e", &c.e_e), ("m_v", &c.m_v)] {
                let all = [v.mean, v.sd, v.ci95[0], v.ci95[1]];
                if all.iter().any(|x| !x.is_finite()) {
                    return Some(format!("results[{i}].{m}"));
                }
            }
        }
        for (i, c) in self.comparisons.iter().enumerate() {
            if !c.p_value.is_finite() || !c.effect_size.is_finite() {
                return Some(format!("comparisons[{i}] ({} {})", c.config, c.metric));
            }
        }
        self.per_run.iter().enumerate().find_map(|(i, r)| {
            summary_non_finite(&r.summary).map(|f| format!("per_run[{i}].summary.{f}"))
        })
    }
}

/// The first non-finite field of a run summary.
pub fn summary_non_finite(s: &kernel::trace::Summary) -> Option<&'static str> {
    [
        ("V_f", s.v_f),
        ("E_e", s.e_e),
        ("m_v", s.m_v),
        ("final_F", s.final_f),
    ]
    .into_iter()
    .find(|(_, x)| !x.is_finite())
    .map(|(n, _)| n)
}

/// Sorts records into plan order and checks each plan run appears once.
pub fn order_runs(manifest: &Manifest, mut runs: Vec<RunRecord>) -> Result<Vec<RunRecord>, String> {
    let pos = |r: &RunRecord| -> Option<(usize, usize, u64)> {
        let c = manifest.configs.iter().position(|c| c.label == r.config)?;
        let p = manifest.policies.iter().position(|p| *p == r.policy)?;
        (r.run < manifest.runs).then_some((c, p, r.run))
    };
    for r in &runs {
        if pos(r).is_none() {
            return Err(format!(
                "run {} of {} {} is not part of this study",
                r.run, r.config, r.policy
            ));
        }
    }
    runs.sort_by_key(|r| pos(r).expect("checked"));
    for w in runs.windows(2) {
        if pos(&w[0]) == pos(&w[1]) {
            return Err(format!(
                "run {} of {} {} appears twice",
                w[0].run, w[0].config, w[0].policy
            ));
        }
    }
    let expected = manifest.configs.len() * manifest.policies.len() * manifest.runs as usize;
    if runs.len() != expected {
        return Err(format!(
            "{} of the study's {expected} runs are present; some shards are missing",
            runs.len()
        ));
    }
    Ok(runs)
}

/// Builds the report from runs already in plan order.
pub fn build(manifest: Manifest, per_run: Vec<RunRecord>, bootstrap: Option<usize>) -> Report {
    let mut results = Vec::new();
    let mut comparisons = Vec::new();
    for cfg in &manifest.configs {
        let cells: Vec<(&String, Vec<&RunRecord>)> = manifest
            .policies
            .iter()
            .map(|p| {
                let runs = per_run
                    .iter()
                    .filter(|r| r.config == cfg.label && r.policy == *p)
                    .collect();
                (p, runs)
            })
            .collect();
        let values = |runs: &[&RunRecord], k: usize| -> Vec<f64> {
            runs.iter().map(|r| (MEASURES[k].1)(&r.summary)).collect()
        };
        for (policy, runs) in &cells {
            let interval = |k: usize| {
                let xs = values(runs, k);
                let e = estimate(&xs);
                Interval {
                    mean: e.mean,
                    sd: e.sd,
                    ci95: [e.ci95.0, e.ci95.1],
                    bootstrap95: bootstrap.map(|b| bootstrap95(&xs, b, &cfg.hash, policy, k)),
                }
            };
            results.push(CellResult {
                config: cfg.label.clone(),
                arena_side: cfg.arena_side,
                policy: (*policy).clone(),
                runs: runs.len(),
                v_f: interval(0),
                e_e: interval(1),
                m_v: interval(2),
            });
        }
        for i in 0..cells.len() {
            for j in i + 1..cells.len() {
                for (k, (name, _, _)) in MEASURES.iter().enumerate() {
                    let (p_value, effect_size) =
                        welch(&values(&cells[i].1, k), &values(&cells[j].1, k));
                    comparisons.push(Comparison {
                        config: cfg.label.clone(),
                        a: cells[i].0.clone(),
                        b: cells[j].0.clone(),
                        metric: name.to_string(),
                        p_value,
                        effect_size,
                    });
                }
            }
        }
    }
    Report {
        manifest,
        results,
        comparisons,
        per_run,
    }
}

/// A human table of a report: per cell mean, sd and 95 % CI (E_e in %),
/// then the comparisons.
pub fn table(report: &Report) -> String {
    let mut out = format!(
        "{:<28} {:<6} {:>5}  {:<38} {:<38} {:<38}\n",
        "config",
        "policy",
        "runs",
        "V_f  mean sd [95% CI]",
        "E_e %  mean sd [95% CI]",
        "m_v  mean sd [95% CI]"
    );
    for c in &report.results {
        let col = |i: &Interval, scale: f64| {
            format!(
                "{:>8.4} {:>8.4} [{:.4}, {:.4}]",
                i.mean * scale,
                i.sd * scale,
                i.ci95[0] * scale,
                i.ci95[1] * scale
            )
        };
        out.push_str(&format!(
            "{:<28} {:<6} {:>5}  {:<38} {:<38} {:<38}\n",
            c.config,
            c.policy,
            c.runs,
            col(&c.v_f, 1.0),
            col(&c.e_e, 100.0),
            col(&c.m_v, 1.0)
        ));
    }
    for c in &report.results {
        let boot: Vec<String> = [
            ("V_f", &c.v_f, 1.0),
            ("E_e %", &c.e_e, 100.0),
            ("m_v", &c.m_v, 1.0),
        ]
        .iter()
        .filter_map(|(name, i, scale)| {
            i.bootstrap95
                .map(|b| format!("{name} [{:.4}, {:.4}]", b[0] * scale, b[1] * scale))
        })
        .collect();
        if !boot.is_empty() {
            out.push_str(&format!(
                "{:<28} {:<6} bootstrap 95%: {}\n",
                c.config,
                c.policy,
                boot.join(", ")
            ));
        }
    }
    for c in &report.comparisons {
        out.push_str(&format!(
            "{:<28} {} vs {} {:<4} Welch p = {}, d = {:+.3}\n",
            c.config,
            c.a,
            c.b,
            c.metric,
            crate::stats::fmt_p(c.p_value),
            c.effect_size
        ));
    }
    out
}

/// Per-tick ensemble mean and 95 % t-band of the mean, for one cell.
pub struct CellSeries {
    pub config: String,
    pub policy: String,
    pub food: Vec<[f64; 3]>,
    pub m_v: Vec<[f64; 3]>,
}

/// Aggregates the series of the runs of each cell (runs in plan order).
pub fn aggregate_series(runs: &[(RunRecord, Option<Series>)]) -> Vec<CellSeries> {
    let mut cells: Vec<CellSeries> = Vec::new();
    let mut start = 0;
    while start < runs.len() {
        let (c, p) = (&runs[start].0.config, &runs[start].0.policy);
        let end = runs[start..]
            .iter()
            .position(|(r, _)| &r.config != c || &r.policy != p)
            .map_or(runs.len(), |k| start + k);
        let series: Vec<&Series> = runs[start..end]
            .iter()
            .filter_map(|(_, s)| s.as_ref())
            .collect();
        let ticks = series.iter().map(|s| s.food.len()).min().unwrap_or(0);
        let band = |get: fn(&Series) -> &Vec<f64>| -> Vec<[f64; 3]> {
            (0..ticks)
                .map(|k| {
                    let xs: Vec<f64> = series.iter().map(|s| get(s)[k]).collect();
                    let e = estimate(&xs);
                    [e.mean, e.ci95.0, e.ci95.1]
                })
                .collect()
        };
        cells.push(CellSeries {
            config: c.clone(),
            policy: p.clone(),
            food: band(|s| &s.food),
            m_v: band(|s| &s.m_v),
        });
        start = end;
    }
    cells
}

/// Tidy CSV of the series: one row per (config, policy, tick).
pub fn series_csv(cells: &[CellSeries], dt: f64) -> String {
    let mut out = String::from("config,policy,tick,t,F_mean,F_lo,F_hi,m_v_mean,m_v_lo,m_v_hi\n");
    for c in cells {
        for (k, (f, m)) in c.food.iter().zip(&c.m_v).enumerate() {
            let tick = k + 1;
            out.push_str(&format!(
                "{},{},{},{},{},{},{},{},{},{}\n",
                c.config,
                c.policy,
                tick,
                tick as f64 * dt,
                f[0],
                f[1],
                f[2],
                m[0],
                m[1],
                m[2]
            ));
        }
    }
    out
}

/// Tidy CSV of every run's measures.
pub fn runs_csv(runs: &[RunRecord]) -> String {
    let mut out = String::from(
        "config,policy,run,seed,V_f,E_e,m_v,food_delivered,avoidances,events,final_F\n",
    );
    for r in runs {
        let s = &r.summary;
        out.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{}\n",
            r.config,
            r.policy,
            r.run,
            r.seed,
            s.v_f,
            s.e_e,
            s.m_v,
            s.food_delivered,
            s.avoidances,
            s.events,
            s.final_f
        ));
    }
    out
}
