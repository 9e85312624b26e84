//! Figures (plotters): the paper's Figs. 5 and 6 (net food F(t), ensemble
//! mean with its 95 % band, every policy, F_d marked), Figs. 7 and 8 (m_v(t)),
//! and sweep curves (a measure against a swept parameter, with 95 % CIs).
//! Each figure is written as SVG and PNG. PNG text needs a TrueType font:
//! the first of `ANALYSIS_FONT` and the usual DejaVu/Liberation paths.

use crate::cli::StudyArgs;
use crate::error::CliError;
use crate::output::write_output;
use crate::report::{CellSeries, Report};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

const SIZE: (u32, u32) = (1000, 640);
const COLORS: [RGBColor; 4] = [
    RGBColor(0, 90, 181),
    RGBColor(220, 50, 32),
    RGBColor(0, 140, 70),
    RGBColor(120, 60, 160),
];

/// Registers a TrueType font for PNG text; an error names where it looked.
pub fn init_font() -> Result<(), String> {
    let mut candidates: Vec<PathBuf> = std::env::var_os("ANALYSIS_FONT")
        .map(PathBuf::from)
        .into_iter()
        .collect();
    candidates.extend(
        [
            "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
            "/usr/share/fonts/TTF/DejaVuSans.ttf",
            "/usr/share/fonts/dejavu/DejaVuSans.ttf",
            "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
            "/Library/Fonts/Arial.ttf",
        ]
        .map(PathBuf::from),
    );
    for path in &candidates {
        if let Ok(bytes) = std::fs::read(path) {
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                return Ok(());
            }
        }
    }
    Err(format!(
        "no TrueType font for PNG text (set ANALYSIS_FONT; looked in {})",
        candidates
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    ))
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// One time-series figure: mean and band per policy, optional reference line.
struct SeriesFigure<'a> {
    title: String,
    y_label: &'a str,
    cells: Vec<(&'a str, &'a [[f64; 3]])>,
    dt: f64,
    reference: Option<(f64, &'a str)>,
}

fn draw_series<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, f: &SeriesFigure) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let ticks = f.cells.iter().map(|c| c.1.len()).max().unwrap_or(0);
    let t_max = ticks as f64 * f.dt;
    let mut y_lo = f.reference.map_or(f64::INFINITY, |r| r.0);
    let mut y_hi = f.reference.map_or(f64::NEG_INFINITY, |r| r.0);
    for (_, s) in &f.cells {
        for v in s.iter() {
            y_lo = y_lo.min(v[1]);
            y_hi = y_hi.max(v[2]);
        }
    }
    let pad = 0.05 * (y_hi - y_lo).max(1e-9);
    let mut chart = ChartBuilder::on(&root)
        .caption(&f.title, ("sans-serif", 26))
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..t_max, (y_lo - pad)..(y_hi + pad))?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc(f.y_label)
        .label_style(("sans-serif", 18))
        .axis_desc_style(("sans-serif", 20))
        .draw()?;
    for (k, (name, s)) in f.cells.iter().enumerate() {
        let color = COLORS[k % COLORS.len()];
        // Thin the series for drawing: one point per second is plenty.
        let step = ((1.0 / f.dt).round() as usize).max(1);
        let pts: Vec<(f64, [f64; 3])> = s
            .iter()
            .enumerate()
            .step_by(step)
            .map(|(i, v)| ((i + 1) as f64 * f.dt, *v))
            .collect();
        let mut band: Vec<(f64, f64)> = pts.iter().map(|(t, v)| (*t, v[2])).collect();
        band.extend(pts.iter().rev().map(|(t, v)| (*t, v[1])));
        chart.draw_series(std::iter::once(Polygon::new(band, color.mix(0.2).filled())))?;
        chart
            .draw_series(LineSeries::new(
                pts.iter().map(|(t, v)| (*t, v[0])),
                color.stroke_width(2),
            ))?
            .label(format!("{name} (mean, 95 % band)"))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(3))
            });
    }
    if let Some((y, name)) = f.reference {
        chart
            .draw_series(LineSeries::new(
                [(0.0, y), (t_max, y)],
                BLACK.stroke_width(1),
            ))?
            .label(name)
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
    }
    chart
        .configure_series_labels()
        .label_font(("sans-serif", 18))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::LowerRight)
        .draw()?;
    root.present()?;
    Ok(())
}

/// Figs. 5 to 8 for every config of a report: F(t) and m_v(t).
pub fn series_figures(
    series: &[CellSeries],
    report: &Report,
    dt: f64,
    desired_food: f64,
    dir: &Path,
) -> Result<Vec<PathBuf>, String> {
    let mut written = Vec::new();
    for cfg in &report.manifest.configs {
        let cells: Vec<&CellSeries> = series.iter().filter(|c| c.config == cfg.label).collect();
        let runs = report
            .results
            .iter()
            .find(|r| r.config == cfg.label)
            .map_or(0, |r| r.runs);
        let food = SeriesFigure {
            title: format!(
                "Net food in the nest, L = {} m ({runs} runs per policy)",
                cfg.arena_side
            ),
            y_label: "F(t) (items)",
            cells: cells
                .iter()
                .map(|c| (c.policy.as_str(), c.food.as_slice()))
                .collect(),
            dt,
            reference: Some((desired_food, "F_d (desired food)")),
        };
        let avoid = SeriesFigure {
            title: format!(
                "Mean avoidances per robot, L = {} m ({runs} runs per policy)",
                cfg.arena_side
            ),
            y_label: "m_v(t)",
            cells: cells
                .iter()
                .map(|c| (c.policy.as_str(), c.m_v.as_slice()))
                .collect(),
            dt,
            reference: None,
        };
        for (name, fig) in [("food", &food), ("avoidance", &avoid)] {
            let stem = format!("{}-{name}", cfg.label);
            written.extend(write_figure(
                dir,
                &stem,
                |root| draw_series(root, fig),
                |root| draw_series(root, fig),
            )?);
        }
    }
    Ok(written)
}

/// Writes one figure as SVG and PNG.
fn write_figure<S, P>(dir: &Path, stem: &str, svg: S, png: P) -> Result<Vec<PathBuf>, String>
where
    S: FnOnce(DrawingArea<SVGBackend, Shift>) -> DrawResult,
    P: FnOnce(DrawingArea<BitMapBackend, Shift>) -> DrawResult,
{
    let svg_path = dir.join(format!("{stem}.svg"));
    let png_path = dir.join(format!("{stem}.png"));
    svg(SVGBackend::new(&svg_path, SIZE).into_drawing_area())
        .map_err(|e| format!("{}: {e}", svg_path.display()))?;
    png(BitMapBackend::new(&png_path, SIZE).into_drawing_area())
        .map_err(|e| format!("{}: {e}", png_path.display()))?;
    Ok(vec![svg_path, png_path])
}

/// One point of a sweep: swept value, policy, mean and 95 % CI of a measure.
pub struct SweepPoint {
    pub x: f64,
    pub policy: String,
    pub mean: f64,
    pub lo: f64,
    pub hi: f64,
}

fn draw_sweep<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    points: &[SweepPoint],
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for p in points {
        x0 = x0.min(p.x);
        x1 = x1.max(p.x);
        y0 = y0.min(p.lo);
        y1 = y1.max(p.hi);
    }
    let (px, py) = (0.05 * (x1 - x0).max(1e-9), 0.08 * (y1 - y0).max(1e-9));
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 26))
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d((x0 - px)..(x1 + px), (y0 - py)..(y1 + py))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", 18))
        .axis_desc_style(("sans-serif", 20))
        .draw()?;
    let mut policies: Vec<&str> = Vec::new();
    for p in points {
        if !policies.contains(&p.policy.as_str()) {
            policies.push(&p.policy);
        }
    }
    for (k, policy) in policies.iter().enumerate() {
        let color = COLORS[k % COLORS.len()];
        let mut pts: Vec<&SweepPoint> = points.iter().filter(|p| p.policy == *policy).collect();
        pts.sort_by(|a, b| a.x.total_cmp(&b.x));
        chart
            .draw_series(LineSeries::new(
                pts.iter().map(|p| (p.x, p.mean)),
                color.stroke_width(2),
            ))?
            .label(format!("{policy} (mean, 95 % CI)"))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(3))
            });
        chart.draw_series(
            pts.iter().map(|p| {
                ErrorBar::new_vertical(p.x, p.lo, p.mean, p.hi, color.stroke_width(2), 10)
            }),
        )?;
    }
    chart
        .configure_series_labels()
        .label_font(("sans-serif", 18))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}

/// A sweep figure per measure: `name.svg`/`.png` for each of V_f, E_e, m_v.
pub fn sweep_figures(
    key: &str,
    by_metric: &[(&str, Vec<SweepPoint>)],
    dir: &Path,
) -> Result<Vec<PathBuf>, String> {
    let mut written = Vec::new();
    for (metric, points) in by_metric {
        let title = format!("{metric} against {key}");
        let stem = format!("sweep-{}-{metric}", key.replace('.', "_"));
        let y = if *metric == "E_e" { "E_e (%)" } else { metric };
        written.extend(write_figure(
            dir,
            &stem,
            |r| draw_sweep(r, &title, key, y, points),
            |r| draw_sweep(r, &title, key, y, points),
        )?);
    }
    Ok(written)
}

/// The `plot` command: runs the study with per-tick series and writes
/// Figs. 5 to 8 (and, for one swept key, each measure against it) to `out`.
pub fn command(
    config: &[PathBuf],
    sets: &[String],
    out: &Path,
    args: &StudyArgs,
) -> Result<(), CliError> {
    if !out.is_dir() {
        return Err(CliError::Input(format!(
            "--out {}: not a directory",
            out.display()
        )));
    }
    init_font().map_err(CliError::Failed)?;
    let scenarios = crate::config_file::scenarios_from_files(config, sets)?;
    let study = crate::study::run_study(scenarios, args, true)?;
    let report = study.report.as_ref().expect("not sharded");
    let first = &study.plan.scenarios[0].config;
    let cells = crate::report::aggregate_series(&study.runs);
    let mut written = series_figures(
        &cells,
        report,
        first.control_period,
        first.desired_food,
        out,
    )
    .map_err(CliError::Failed)?;
    // A sweep over one key: the measure-against-parameter curves.
    let swept: Vec<(&str, Vec<&str>)> = sets
        .iter()
        .filter_map(|kv| kv.split_once('='))
        .map(|(k, v)| (k, v.split(',').collect::<Vec<_>>()))
        .filter(|(_, v)| v.len() > 1)
        .collect();
    if let [(key, values)] = swept.as_slice() {
        let xs: Option<Vec<f64>> = values.iter().map(|v| v.parse().ok()).collect();
        if let Some(xs) = xs {
            let by_metric: Vec<(&str, Vec<SweepPoint>)> = ["V_f", "E_e", "m_v"]
                .into_iter()
                .map(|metric| {
                    let scale = if metric == "E_e" { 100.0 } else { 1.0 };
                    let points = report
                        .results
                        .iter()
                        .filter_map(|r| {
                            let k = values
                                .iter()
                                .position(|v| r.config.contains(&format!("{key}={v}")))?;
                            let i = r.get(metric);
                            Some(SweepPoint {
                                x: xs[k],
                                policy: r.policy.clone(),
                                mean: i.mean * scale,
                                lo: i.ci95[0] * scale,
                                hi: i.ci95[1] * scale,
                            })
                        })
                        .collect();
                    (metric, points)
                })
                .collect();
            written.extend(sweep_figures(key, &by_metric, out).map_err(CliError::Failed)?);
        }
    }
    if let Some(p) = &args.json {
        let mut text = serde_json::to_string_pretty(report).expect("serialises");
        text.push('\n');
        write_output(p, text.as_bytes())?;
    }
    for p in &written {
        println!("{}", p.display());
    }
    eprintln!("{} runs in {:.2} s wall", study.runs.len(), study.wall);
    Ok(())
}
