//! The model beside a simulated ensemble: the same config and policy run
//! `runs` times in the kernel (seeds `first_seed..first_seed + runs`), the
//! ensemble's mean curves with pointwise 95 % Student-t intervals, and the
//! model's errors against them.
//!
//! Used by `analysis meanfield` and by the statistical suite in `tests/`,
//! so both judge the model the same way.

use crate::solver::{solve, Options, Solution};
use kernel::trace::NoTrace;
use kernel::world::State;
use kernel::{Config, PolicyKind, RunOptions};
use rayon::prelude::*;
use serde::Serialize;
use statrs::distribution::{ContinuousCDF, StudentsT};
use std::collections::BTreeMap;

/// Samples of the model's finite version (`finite`) behind its
/// fluctuation measures (V_f), whatever the size of the simulated ensemble:
/// the model's prediction should not depend on what it is compared with,
/// and its own sampling error should be small beside the ensemble's
/// interval: with a run-to-run sd of V_f of 0.17-0.65, 1000 samples give
/// a standard error of 0.005-0.02, against 99 % half-widths of 0.04-0.14
/// for 200 simulated runs.
pub const FINITE_SAMPLES: usize = 1000;

/// Mean and two-sided interval of a sample.
#[derive(Clone, Debug, Serialize)]
pub struct Estimate {
    pub mean: f64,
    /// 95 % Student-t interval for the mean.
    pub ci95: [f64; 2],
    /// 99 % Student-t interval for the mean.
    pub ci99: [f64; 2],
    pub sd: f64,
    pub n: usize,
}

impl Estimate {
    pub fn of(xs: &[f64]) -> Self {
        let n = xs.len();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = if n > 1 {
            xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64
        } else {
            0.0
        };
        let sd = var.sqrt();
        let half = |level: f64| {
            if n < 2 {
                return 0.0;
            }
            let t = StudentsT::new(0.0, 1.0, (n - 1) as f64).expect("n > 1");
            t.inverse_cdf(0.5 + level / 2.0) * sd / (n as f64).sqrt()
        };
        let (h95, h99) = (half(0.95), half(0.99));
        Self {
            mean,
            ci95: [mean - h95, mean + h95],
            ci99: [mean - h99, mean + h99],
            sd,
            n,
        }
    }
}

/// Curves by state name, in `State::ALL` order.
pub type ByState = BTreeMap<&'static str, Vec<f64>>;

/// The comparison, with the JSON keys `analysis meanfield` writes.
#[derive(Clone, Debug, Serialize)]
#[allow(non_snake_case)]
pub struct Comparison {
    pub policy: &'static str,
    pub runs: usize,
    pub first_seed: u64,
    /// Seconds, every `stride` ticks.
    pub times: Vec<f64>,
    pub states: Vec<&'static str>,
    pub model: ByState,
    pub sim_mean: ByState,
    pub sim_ci95_lo: ByState,
    pub sim_ci95_hi: ByState,
    pub F_model: Vec<f64>,
    pub F_sim_mean: Vec<f64>,
    pub F_sim_ci95_lo: Vec<f64>,
    pub F_sim_ci95_hi: Vec<f64>,
    pub m_v_model: Vec<f64>,
    pub m_v_sim_mean: Vec<f64>,
    /// Eq. 9, a measure of each run's fluctuations, as the model predicts
    /// it: the mean over the finite version's samples (`V_f_finite`). The
    /// deterministic equations' own closure is `V_f_mean_field`.
    pub V_f_model: f64,
    pub V_f_mean_field: f64,
    pub V_f_sim: Estimate,
    /// Eqs. 10 and 11 as the model predicts them, like V_f from its finite
    /// version (`E_e_finite`, `m_v_final_finite`); the rate equations' own
    /// values are `E_e_mean_field` and `m_v_final_mean_field`.
    pub E_e_model: f64,
    pub E_e_mean_field: f64,
    pub E_e_sim: Estimate,
    pub m_v_final_model: f64,
    pub m_v_final_mean_field: f64,
    pub m_v_final_sim: Estimate,
    /// The errors of the model's prediction, its finite version for N_T
    /// robots (`finite_mean`, `F_finite_mean`, `V_f_model`, `E_e_model`,
    /// `m_v_final_model`; docs/model.md §13.4), which `targets::verdict`
    /// judges. Per state: time-averaged |model - sim mean| / N_T. "F": the
    /// time-averaged |F_model - F_sim| / F_d after the first 120 s, in
    /// items, meaningful when F crosses zero (issue 16); "F_relative": the
    /// same divided by |F_sim| instead (issue 5's, only meaningful where F
    /// stays well above zero). "V_f", "m_v": |model - sim| / |sim| of the
    /// measures (eqs. 9 and 11); "E_e": the same for eq. 10 and "E_e_abs"
    /// its absolute difference (judged instead where |E_e| < 0.1).
    pub errors: BTreeMap<&'static str, f64>,
    /// Which way the prediction errs: per state the time-averaged
    /// (model - sim mean) / N_T, and "F" the same after 120 s over F_d
    /// (signed `errors`, for reading which state the model over- or
    /// under-fills).
    pub bias: BTreeMap<&'static str, f64>,
    /// The same errors for the deterministic rate equations: their curves
    /// averaged over the runs' clock spread (`model`, `F_model`,
    /// `dephase`), their E_e and m_v, and the finite version's V_f.
    pub errors_mean_field: BTreeMap<&'static str, f64>,
    /// The rate equations' own curves, one run's course with its clock at
    /// the mean (`model` is these averaged over the runs' clock spread
    /// `clock_sd_s`, `dephase`), and the same errors for them.
    pub model_in_phase: ByState,
    pub F_model_in_phase: Vec<f64>,
    pub clock_sd_s: Vec<f64>,
    pub errors_in_phase: BTreeMap<&'static str, f64>,
    /// The same rates for a swarm of N_T robots (`finite`), over
    /// [`FINITE_SAMPLES`] sampled runs: mean curves (judged: `errors`).
    pub finite_mean: ByState,
    pub F_finite_mean: Vec<f64>,
    pub V_f_finite: Estimate,
    pub m_v_final_finite: Estimate,
    pub E_e_finite: Estimate,
    /// The simulated runs' mean trip, departure to back in the nest (s),
    /// and share of trips that delivered, beside the model's
    /// (`rates.mean_trip_s`, `rates.trip_success`): where the model's
    /// legs and the kernel's robot part ways (docs/model.md §13.5).
    pub mean_trip_sim: Estimate,
    pub trip_success_sim: Estimate,
    pub rates: crate::solver::Rates,
    pub feedback: crate::solver::Feedback,
}

impl Comparison {
    /// Share of the output times after [`F_ERROR_FROM`] at which `pred`
    /// holds for the ensemble's mean F: how long a world starves
    /// (`|f| f < 0.0`) or saturates (`|f| f >= F_d - 1.0`).
    pub fn late_food_share(&self, pred: impl Fn(f64) -> bool) -> f64 {
        let late: Vec<f64> = self
            .times
            .iter()
            .zip(&self.F_sim_mean)
            .filter(|(t, _)| **t > F_ERROR_FROM)
            .map(|(_, f)| *f)
            .collect();
        late.iter().filter(|f| pred(**f)).count() as f64 / late.len().max(1) as f64
    }
}

/// When the F error starts counting (s): the "after the first 120 s".
pub const F_ERROR_FROM: f64 = 120.0;

/// Why a comparison could not be made.
#[derive(Debug)]
pub struct ValidationError(pub String);

impl std::fmt::Display for ValidationError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ValidationError {}

/// One run's curves, sampled every `stride` ticks.
pub(crate) struct RunCurves {
    occupancy: [Vec<f64>; 6],
    food: Vec<f64>,
    m_v: Vec<f64>,
    v_f: f64,
    e_e: f64,
    m_v_final: f64,
    /// The run's mean trip (s) and share of trips that delivered (kernel
    /// runs only; the finite version's are NaN).
    mean_trip: f64,
    trip_success: f64,
}

fn simulate(
    cfg: &Config,
    policy: PolicyKind,
    seed: u64,
    stride: usize,
) -> Result<RunCurves, ValidationError> {
    let opts = RunOptions {
        series: true,
        ..RunOptions::default()
    };
    let res = kernel::run_policy(cfg, policy, seed, &mut NoTrace, opts)
        .map_err(|e| ValidationError(format!("simulation of seed {seed} failed: {e}")))?;
    let series = res.series.expect("series were asked for");
    // Tick k is series index k - 1; keep ticks stride, 2 stride, ...
    let keep =
        |v: &[f64]| -> Vec<f64> { v.iter().skip(stride - 1).step_by(stride).copied().collect() };
    let mut occupancy: [Vec<f64>; 6] = Default::default();
    for s in State::ALL {
        let counts: Vec<f64> = series
            .occupancy
            .iter()
            .map(|o| o[s.index()] as f64)
            .collect();
        occupancy[s.index()] = keep(&counts);
    }
    Ok(RunCurves {
        occupancy,
        food: keep(&series.food),
        m_v: keep(&series.m_v),
        v_f: res.summary.v_f,
        e_e: res.summary.e_e,
        m_v_final: res.summary.m_v,
        mean_trip: res.diagnostics.mean_trip(),
        trip_success: res.diagnostics.success(),
    })
}

/// Pointwise estimates over runs of the curve `get`.
fn pointwise(runs: &[RunCurves], get: impl Fn(&RunCurves) -> &Vec<f64>) -> Vec<Estimate> {
    let len = get(&runs[0]).len();
    (0..len)
        .map(|j| {
            let xs: Vec<f64> = runs.iter().map(|r| get(r)[j]).collect();
            Estimate::of(&xs)
        })
        .collect()
}

/// The occupancy error: the time average of |curve - mean| / N_T
/// over the common output times.
pub fn occupancy_error(curve: &[f64], mean: &[f64], n_total: f64) -> f64 {
    let sum: f64 = curve.iter().zip(mean).map(|(a, b)| (a - b).abs()).sum();
    sum / curve.len().max(1) as f64 / n_total
}

/// The time average of (curve - mean) / scale.
fn mean_difference(curve: &[f64], mean: &[f64], scale: f64) -> f64 {
    let sum: f64 = curve.iter().zip(mean).map(|(a, b)| a - b).sum();
    sum / curve.len().max(1) as f64 / scale
}

/// The time average after [`F_ERROR_FROM`] of `point(model, sim mean)`.
fn late_mean(
    times: &[f64],
    model: &[f64],
    sim: &[Estimate],
    point: impl Fn(f64, f64) -> f64,
) -> f64 {
    let late: Vec<f64> = times
        .iter()
        .zip(model.iter().zip(sim))
        .filter(|(t, _)| **t > F_ERROR_FROM)
        .map(|(_, (m, e))| point(*m, e.mean))
        .collect();
    late.iter().sum::<f64>() / late.len().max(1) as f64
}

/// Time-averaged |model - sim| / scale(sim) of F after [`F_ERROR_FROM`].
fn late_error(times: &[f64], model: &[f64], sim: &[Estimate], scale: impl Fn(f64) -> f64) -> f64 {
    late_mean(times, model, sim, |m, s| (m - s).abs() / scale(s))
}

/// Both F errors of a curve (see [`Comparison::errors`]).
fn insert_food_errors(
    errors: &mut BTreeMap<&'static str, f64>,
    times: &[f64],
    model: &[f64],
    sim: &[Estimate],
    desired: f64,
) {
    errors.insert("F", late_error(times, model, sim, |_| desired));
    errors.insert("F_relative", late_error(times, model, sim, f64::abs));
}

/// The measures' errors (see [`Comparison::errors`]).
fn insert_measure_errors(
    errors: &mut BTreeMap<&'static str, f64>,
    v_f: (f64, f64),
    e_e: (f64, f64),
    m_v: (f64, f64),
) {
    let relative = |(model, sim): (f64, f64)| (model - sim).abs() / sim.abs();
    errors.insert("V_f", relative(v_f));
    errors.insert("E_e", relative(e_e));
    errors.insert("E_e_abs", (e_e.0 - e_e.1).abs());
    errors.insert("m_v", relative(m_v));
}

/// Solves the model and simulates `runs` runs, in parallel on the current
/// rayon pool (results do not depend on the thread count).
pub fn compare(
    cfg: &Config,
    policy: PolicyKind,
    runs: usize,
    first_seed: u64,
    opts: Options,
) -> Result<Comparison, ValidationError> {
    let solution = solve(cfg, policy, opts);
    compare_solution(
        cfg,
        policy,
        &solution,
        runs,
        first_seed,
        opts.stride,
        &|| {},
    )
}

/// Compares an already solved model (solved with curves every `stride`
/// ticks) with `runs` simulated runs; `on_run` is called as each run ends
/// (progress; in any order).
pub fn compare_solution(
    cfg: &Config,
    policy: PolicyKind,
    solution: &Solution,
    runs: usize,
    first_seed: u64,
    stride: u64,
    on_run: &(dyn Fn() + Sync),
) -> Result<Comparison, ValidationError> {
    if runs < 2 {
        return Err(ValidationError(format!(
            "runs = {runs}: an ensemble needs at least 2 runs"
        )));
    }
    let stride = stride.max(1) as usize;
    let sims: Vec<RunCurves> = (0..runs as u64)
        .into_par_iter()
        .map(|r| {
            let curves = simulate(cfg, policy, first_seed.wrapping_add(r), stride);
            on_run();
            curves
        })
        .collect::<Result<_, _>>()?;

    let setup = crate::finite::Setup::new(
        cfg,
        solution.feedback,
        solution.encounters.clone(),
        solution.options.congestion,
    )
    .with_chases(solution.options.chases);
    let finite: Vec<RunCurves> = (0..FINITE_SAMPLES as u64)
        .into_par_iter()
        .map(|r| {
            let f = crate::finite::run(cfg, policy, &setup, stride, first_seed.wrapping_add(r));
            RunCurves {
                occupancy: f.occupancy,
                food: f.food,
                m_v: f.m_v,
                v_f: f.v_f,
                e_e: f.e_e,
                m_v_final: f.m_v_final,
                mean_trip: f64::NAN,
                trip_success: f64::NAN,
            }
        })
        .collect();
    let n_total = cfg.n_robots as f64;
    let names: Vec<&'static str> = State::ALL.iter().map(|s| s.name()).collect();
    let mut model = ByState::new();
    let (mut mean, mut lo, mut hi) = (ByState::new(), ByState::new(), ByState::new());
    let mut errors_mean_field = BTreeMap::new();
    let (mut model_in_phase, mut errors_in_phase) = (ByState::new(), BTreeMap::new());
    for s in State::ALL {
        let est = pointwise(&sims, |r| &r.occupancy[s.index()]);
        let sim: Vec<f64> = est.iter().map(|e| e.mean).collect();
        let m = solution.occupancy[s.index()].clone();
        errors_mean_field.insert(s.name(), occupancy_error(&m, &sim, n_total));
        model.insert(s.name(), m);
        let m = solution.occupancy_in_phase[s.index()].clone();
        errors_in_phase.insert(s.name(), occupancy_error(&m, &sim, n_total));
        model_in_phase.insert(s.name(), m);
        mean.insert(s.name(), sim);
        lo.insert(s.name(), est.iter().map(|e| e.ci95[0]).collect());
        hi.insert(s.name(), est.iter().map(|e| e.ci95[1]).collect());
    }
    let food = pointwise(&sims, |r| &r.food);
    let (times, desired) = (&solution.times, cfg.desired_food);
    insert_food_errors(
        &mut errors_mean_field,
        times,
        &solution.food,
        &food,
        desired,
    );
    insert_food_errors(
        &mut errors_in_phase,
        times,
        &solution.food_in_phase,
        &food,
        desired,
    );
    let mut finite_mean = ByState::new();
    let (mut errors, mut bias) = (BTreeMap::new(), BTreeMap::new());
    for s in State::ALL {
        let fin: Vec<f64> = pointwise(&finite, |r| &r.occupancy[s.index()])
            .iter()
            .map(|e| e.mean)
            .collect();
        errors.insert(s.name(), occupancy_error(&fin, &mean[s.name()], n_total));
        bias.insert(s.name(), mean_difference(&fin, &mean[s.name()], n_total));
        finite_mean.insert(s.name(), fin);
    }
    let finite_food: Vec<f64> = pointwise(&finite, |r| &r.food)
        .iter()
        .map(|e| e.mean)
        .collect();
    insert_food_errors(&mut errors, times, &finite_food, &food, desired);
    let f_bias = late_mean(times, &finite_food, &food, |m, s| (m - s) / desired);
    bias.insert("F", f_bias);
    let m_v = pointwise(&sims, |r| &r.m_v);
    let per_run =
        |get: fn(&RunCurves) -> f64| Estimate::of(&sims.iter().map(get).collect::<Vec<_>>());

    let v_f_finite = Estimate::of(&finite.iter().map(|r| r.v_f).collect::<Vec<_>>());
    let m_v_finite = Estimate::of(&finite.iter().map(|r| r.m_v_final).collect::<Vec<_>>());
    let e_e_finite = Estimate::of(&finite.iter().map(|r| r.e_e).collect::<Vec<_>>());
    let (v_f_sim, e_e_sim) = (per_run(|r| r.v_f), per_run(|r| r.e_e));
    let m_v_sim = per_run(|r| r.m_v_final);
    // The equations' measures: V_f from the finite version (a fluctuation
    // measure, which mean equations do not carry; docs/model.md §13.4).
    insert_measure_errors(
        &mut errors_mean_field,
        (v_f_finite.mean, v_f_sim.mean),
        (solution.e_e, e_e_sim.mean),
        (solution.m_v_final, m_v_sim.mean),
    );
    insert_measure_errors(
        &mut errors,
        (v_f_finite.mean, v_f_sim.mean),
        (e_e_finite.mean, e_e_sim.mean),
        (m_v_finite.mean, m_v_sim.mean),
    );
    let comparison = Comparison {
        policy: policy.name(),
        runs,
        first_seed,
        times: solution.times.clone(),
        states: names,
        model,
        sim_mean: mean,
        sim_ci95_lo: lo,
        sim_ci95_hi: hi,
        F_model: solution.food.clone(),
        F_sim_mean: food.iter().map(|e| e.mean).collect(),
        F_sim_ci95_lo: food.iter().map(|e| e.ci95[0]).collect(),
        F_sim_ci95_hi: food.iter().map(|e| e.ci95[1]).collect(),
        m_v_model: solution.m_v.clone(),
        m_v_sim_mean: m_v.iter().map(|e| e.mean).collect(),
        V_f_model: v_f_finite.mean,
        V_f_mean_field: solution.v_f,
        V_f_sim: v_f_sim,
        E_e_model: e_e_finite.mean,
        E_e_mean_field: solution.e_e,
        E_e_sim: e_e_sim,
        E_e_finite: e_e_finite,
        m_v_final_model: m_v_finite.mean,
        m_v_final_mean_field: solution.m_v_final,
        m_v_final_sim: m_v_sim,
        errors,
        bias,
        errors_mean_field,
        model_in_phase,
        F_model_in_phase: solution.food_in_phase.clone(),
        clock_sd_s: solution.clock_sd.clone(),
        errors_in_phase,
        finite_mean,
        F_finite_mean: finite_food,
        V_f_finite: v_f_finite,
        m_v_final_finite: m_v_finite,
        mean_trip_sim: per_run(|r| r.mean_trip),
        trip_success_sim: per_run(|r| r.trip_success),
        rates: solution.rates.clone(),
        feedback: solution.feedback,
    };
    Ok(comparison)
}
