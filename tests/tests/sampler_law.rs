//! Statistical check that `kernel::sampler::first_success` (thinning with
//! geometric skips over doubling windows) reproduces the per-tick Bernoulli
//! law of `first_success_naive`.
//!
//! Method, for every case: draw `N` = 20,000 first-success ticks with each
//! sampler, from separate streams
//! (`stream(SEED_FAST, case, Purpose::Decision)` and
//! `stream(SEED_NAIVE, case, Purpose::Decision)`), bin them, and run a
//! chi-square two-sample (homogeneity) test at `ALPHA` = 0.001:
//!
//!   X^2 = sum_i (R_i - S_i)^2 / (R_i + S_i)       (equal sample sizes),
//!
//! which under H0 (same law) is asymptotically chi-square with
//! `bins - 1` degrees of freedom. The threshold is the `1 - ALPHA` quantile
//! of that distribution (`statrs::distribution::ChiSquared`).
//!
//! Bins are fixed before sampling, from the exact law of the first success
//! (P(K = k) = p(k) prod_{j<k} (1 - p(j)), P(no success) = prod (1 - p(j))):
//! consecutive ticks are grouped until a bin holds at least 1/`TARGET_BINS`
//! of the probability; the category "no success before `until`" is a bin of
//! its own; then bins at the tail are merged into their predecessor while
//! their expected count `N * P(bin)` is below `MIN_EXPECTED` = 5. Every bin
//! so has expected count >= 5 in each sample (in practice >= 400).
//!
//! Each case also checks the fast sample alone against the exact law (a
//! chi-square goodness of fit, `bins - 1` degrees of freedom, same `ALPHA`).
//! The seeds are fixed, so the outcome is deterministic; with the 12 tests
//! at `ALPHA` below, a correct sampler would fail for about 1.2% of seed
//! choices.

use kernel::rng::{stream, Purpose};
use kernel::sampler::{first_success, first_success_lazy, first_success_naive};
use rand::RngCore;
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// Samples drawn from each sampler, per case.
const N: usize = 20_000;
/// Significance level of every test.
const ALPHA: f64 = 0.001;
/// Seed of the `first_success` streams.
const SEED_FAST: u64 = 0xFA57_0001;
/// Seed of the `first_success_naive` streams (distinct from `SEED_FAST`).
const SEED_NAIVE: u64 = 0x0A1E_0002;
/// Smallest allowed expected count in a bin.
const MIN_EXPECTED: f64 = 5.0;
/// Bins are built to hold about 1/TARGET_BINS of the probability each.
const TARGET_BINS: usize = 40;

/// Default decision window used by cases (a) to (d): ticks `[FROM, UNTIL)`.
const FROM: u64 = 50;
const UNTIL: u64 = 12_000;

type Sampler = Box<dyn Fn(&mut dyn RngCore) -> Option<u64>>;

/// Bins of the first-success outcome: `starts[i]` is the first tick of bin
/// `i` (bins are contiguous tick ranges covering `[from, until)`), and
/// `none_bin` is where "no success before `until`" is counted.
struct Bins {
    starts: Vec<u64>,
    none_bin: usize,
    /// Exact probability of each bin under the reference law.
    prob: Vec<f64>,
    /// Exact probability of no success before `until`.
    p_none: f64,
}

impl Bins {
    /// Bins from the exact law of the first success with per-tick `p`.
    fn from_law(from: u64, until: u64, p: &dyn Fn(u64) -> f64) -> Bins {
        let target = 1.0 / TARGET_BINS as f64;
        // (start tick, probability); the last entry is the "none" bin.
        let mut bins: Vec<(u64, f64)> = Vec::new();
        let mut survive = 1.0;
        let mut acc = 0.0;
        let mut start = from;
        for k in from..until {
            let pk = p(k).clamp(0.0, 1.0);
            acc += survive * pk;
            survive *= 1.0 - pk;
            if acc >= target {
                bins.push((start, acc));
                start = k + 1;
                acc = 0.0;
            }
        }
        if start < until {
            bins.push((start, acc));
        }
        let mut starts: Vec<u64> = bins.iter().map(|b| b.0).collect();
        let mut prob: Vec<f64> = bins.iter().map(|b| b.1).collect();
        // The "no success" category, then tail merging.
        prob.push(survive);
        let mut none_bin = prob.len() - 1;
        while prob.len() > 1 && N as f64 * prob[prob.len() - 1] < MIN_EXPECTED {
            let last = prob.pop().unwrap();
            *prob.last_mut().unwrap() += last;
            if none_bin == prob.len() {
                none_bin -= 1; // the "none" bin was merged into the last ticks
            } else {
                starts.pop(); // a tick bin was merged into its predecessor
            }
        }
        Bins {
            starts,
            none_bin,
            prob,
            p_none: survive,
        }
    }

    fn len(&self) -> usize {
        self.prob.len()
    }

    fn index(&self, outcome: Option<u64>) -> usize {
        match outcome {
            None => self.none_bin,
            Some(k) => {
                assert!(k >= self.starts[0], "success at tick {k} before `from`");
                self.starts.partition_point(|&s| s <= k) - 1
            }
        }
    }

    fn counts(&self, outcomes: &[Option<u64>]) -> Vec<u64> {
        let mut c = vec![0; self.len()];
        for &o in outcomes {
            c[self.index(o)] += 1;
        }
        c
    }
}

/// Outcome of one chi-square test.
struct ChiSquare {
    statistic: f64,
    df: usize,
    threshold: f64,
    p_value: f64,
    min_expected: f64,
}

impl ChiSquare {
    fn new(statistic: f64, df: usize, min_expected: f64) -> ChiSquare {
        let dist = ChiSquared::new(df as f64).expect("df > 0");
        ChiSquare {
            statistic,
            df,
            threshold: dist.inverse_cdf(1.0 - ALPHA),
            p_value: dist.sf(statistic),
            min_expected,
        }
    }

    fn describe(&self) -> String {
        format!(
            "X^2 = {:.2}, df = {}, threshold chi2_{{1-{ALPHA}}}({}) = {:.2}, p = {:.4}, \
             N = {N} per sample, min expected count = {:.1}",
            self.statistic, self.df, self.df, self.threshold, self.p_value, self.min_expected
        )
    }
}

/// Two-sample chi-square homogeneity test of binned counts `r` and `s`.
fn two_sample(r: &[u64], s: &[u64]) -> ChiSquare {
    let (n1, n2) = (r.iter().sum::<u64>() as f64, s.iter().sum::<u64>() as f64);
    let (k1, k2) = ((n2 / n1).sqrt(), (n1 / n2).sqrt());
    let mut stat = 0.0;
    let mut bins = 0;
    let mut min_expected = f64::INFINITY;
    for (&ri, &si) in r.iter().zip(s) {
        let pooled = (ri + si) as f64;
        if pooled == 0.0 {
            continue;
        }
        bins += 1;
        min_expected = min_expected.min(pooled * n1.min(n2) / (n1 + n2));
        stat += (k1 * ri as f64 - k2 * si as f64).powi(2) / pooled;
    }
    ChiSquare::new(stat, bins - 1, min_expected)
}

/// One-sample chi-square goodness of fit of counts `r` to probabilities `prob`.
fn goodness_of_fit(r: &[u64], prob: &[f64]) -> ChiSquare {
    let n = r.iter().sum::<u64>() as f64;
    let mut stat = 0.0;
    let mut min_expected = f64::INFINITY;
    for (&ri, &pi) in r.iter().zip(prob) {
        let e = n * pi;
        min_expected = min_expected.min(e);
        stat += (ri as f64 - e).powi(2) / e;
    }
    ChiSquare::new(stat, r.len() - 1, min_expected)
}

/// A law to test: the per-tick success probability the naive sampler
/// visits tick by tick, and the fast sampling procedure that must match it.
struct Case {
    name: &'static str,
    /// Stream owner id, distinct per case.
    id: u32,
    from: u64,
    until: u64,
    /// Per-tick p of the reference (naive) law.
    p: Box<dyn Fn(u64) -> f64>,
    fast: Sampler,
}

struct Outcome {
    homogeneity: ChiSquare,
    fit: ChiSquare,
    mean_fast: f64,
    mean_naive: f64,
    none_fast: usize,
    none_naive: usize,
}

fn draw(
    rng: &mut dyn RngCore,
    sampler: &dyn Fn(&mut dyn RngCore) -> Option<u64>,
) -> Vec<Option<u64>> {
    (0..N).map(|_| sampler(rng)).collect()
}

fn mean_tick(o: &[Option<u64>]) -> f64 {
    let ticks: Vec<u64> = o.iter().flatten().copied().collect();
    ticks.iter().sum::<u64>() as f64 / ticks.len().max(1) as f64
}

/// Runs `case`, comparing its fast sampler with the naive sampler of
/// `naive_p` (the case's own `p`, except in the power test).
fn run(case: &Case, naive_p: &dyn Fn(u64) -> f64) -> Outcome {
    let bins = Bins::from_law(case.from, case.until, &*case.p);
    let mut fast_rng = stream(SEED_FAST, case.id, Purpose::Decision);
    let mut naive_rng = stream(SEED_NAIVE, case.id, Purpose::Decision);
    let fast = draw(&mut fast_rng, &*case.fast);
    let naive = draw(&mut naive_rng, &|r: &mut dyn RngCore| {
        first_success_naive(r, case.from, case.until, naive_p)
    });
    for o in fast.iter().flatten() {
        assert!(
            (case.from..case.until).contains(o),
            "{}: tick {o} outside [{}, {})",
            case.name,
            case.from,
            case.until
        );
    }
    let (rf, rn) = (bins.counts(&fast), bins.counts(&naive));
    let out = Outcome {
        homogeneity: two_sample(&rf, &rn),
        fit: goodness_of_fit(&rf, &bins.prob),
        mean_fast: mean_tick(&fast),
        mean_naive: mean_tick(&naive),
        none_fast: fast.iter().filter(|o| o.is_none()).count(),
        none_naive: naive.iter().filter(|o| o.is_none()).count(),
    };
    println!(
        "{}: {} bins (P(no success) = {:.4}); two-sample: {}; fast vs exact law: {}; \
         mean success tick fast {:.2} / naive {:.2}; no success fast {} / naive {}",
        case.name,
        bins.len(),
        bins.p_none,
        out.homogeneity.describe(),
        out.fit.describe(),
        out.mean_fast,
        out.mean_naive,
        out.none_fast,
        out.none_naive,
    );
    out
}

/// Asserts the case passes both the two-sample test (the one the suite is
/// about) and the fit of the fast sample to the exact law.
fn check(case: Case) {
    let out = run(&case, &*case.p);
    let h = &out.homogeneity;
    assert!(
        h.min_expected >= MIN_EXPECTED,
        "{}: a bin has expected count {:.1} < {MIN_EXPECTED}",
        case.name,
        h.min_expected
    );
    // Reject H0 (same law) iff X^2 > chi2_{1-alpha}(bins - 1).
    assert!(
        h.statistic <= h.threshold,
        "{}: first_success and first_success_naive differ (chi-square two-sample test \
         at alpha = {ALPHA}): {}",
        case.name,
        h.describe()
    );
    let f = &out.fit;
    assert!(
        f.statistic <= f.threshold,
        "{}: first_success does not fit the exact first-success law \
         (chi-square goodness of fit at alpha = {ALPHA}): {}",
        case.name,
        f.describe()
    );
}

// ---- The laws ---------------------------------------------------------------

/// Case (a): constant p.
const P_CONST: f64 = 0.02;

/// Case (b): a logistic response to a stimulus rising as food drains,
/// s(k) = 0.001 k, p = 1 / (1 + exp(4 (3.3 - s))). Increasing in k.
fn p_logistic(k: u64) -> f64 {
    let s = 0.001 * k as f64;
    1.0 / (1.0 + (4.0 * (3.3 - s)).exp())
}

/// Case (c): eq. 6's response threshold, p = s^n / (s^n + theta^n) with
/// s(k) = 0.0005 k, n = 5, theta = 3.3. Increasing in k.
fn p_threshold(k: u64) -> f64 {
    kernel::allocation::p_threshold(0.0005 * k as f64, 3.3, 5)
}

/// Case (d): the tick at which an event changes the law, and the law after
/// it (the logistic of case (b), doubled and capped at 1).
const CUT: u64 = 1_800;
fn p_after_cut(k: u64) -> f64 {
    (2.0 * p_logistic(k)).min(1.0)
}
fn p_piecewise(k: u64) -> f64 {
    if k < CUT {
        p_logistic(k)
    } else {
        p_after_cut(k)
    }
}

fn case_constant() -> Case {
    Case {
        name: "(a) constant p = 0.02 on [50, 12000)",
        id: 1,
        from: FROM,
        until: UNTIL,
        p: Box::new(|_| P_CONST),
        fast: Box::new(|r: &mut dyn RngCore| {
            first_success(r, FROM, UNTIL, |_| P_CONST, |_, _| P_CONST)
        }),
    }
}

#[test]
fn constant_p_matches_naive_law() {
    check(case_constant());
}

#[test]
fn logistic_rising_p_matches_naive_law() {
    check(Case {
        name: "(b) logistic p = 1/(1+exp(4(3.3-0.001k))) on [50, 12000), bound p(b)",
        id: 2,
        from: FROM,
        until: UNTIL,
        p: Box::new(p_logistic),
        fast: Box::new(|r: &mut dyn RngCore| {
            first_success(r, FROM, UNTIL, p_logistic, |_, b| p_logistic(b))
        }),
    });
}

#[test]
fn response_threshold_p_matches_naive_law() {
    check(Case {
        name: "(c) threshold p = s^5/(s^5+3.3^5), s = 0.0005k, on [50, 12000), bound p(b)",
        id: 3,
        from: FROM,
        until: UNTIL,
        p: Box::new(p_threshold),
        fast: Box::new(|r: &mut dyn RngCore| {
            first_success(r, FROM, UNTIL, p_threshold, |_, b| p_threshold(b))
        }),
    });
}

/// Case (c) on a window short enough that "no success before `until`" has
/// real mass (about 4%), so that bin is exercised rather than merged away.
#[test]
fn response_threshold_p_with_frequent_no_success_matches_naive_law() {
    const SHORT_UNTIL: u64 = 2_500;
    check(Case {
        name: "(c') threshold p as (c) on [50, 2500)",
        id: 4,
        from: FROM,
        until: SHORT_UNTIL,
        p: Box::new(p_threshold),
        fast: Box::new(|r: &mut dyn RngCore| {
            first_success(r, FROM, SHORT_UNTIL, p_threshold, |_, b| p_threshold(b))
        }),
    });
}

/// Case (d): the prediction is cut at tick `CUT` by an event that changes
/// p; the sampler is re-run from `CUT` with the new law. First variant, as
/// the brief states it: sample on `[from, CUT)` first, and only if that
/// finds nothing sample `[CUT, until)` with the new p.
#[test]
fn restart_at_cut_matches_naive_piecewise_law() {
    check(Case {
        name:
            "(d) restart at tick 1800: logistic p on [50, 1800), then min(2p, 1) on [1800, 12000)",
        id: 5,
        from: FROM,
        until: UNTIL,
        p: Box::new(p_piecewise),
        fast: Box::new(|r: &mut dyn RngCore| {
            first_success(r, FROM, CUT, p_logistic, |_, b| p_logistic(b))
                .or_else(|| first_success(r, CUT, UNTIL, p_after_cut, |_, b| p_after_cut(b)))
        }),
    });
}

/// Case (d), second variant, the way the kernel meets it: a prediction over
/// the whole window `[from, until)` was made with the old p; the event at
/// `CUT` keeps it if it falls before `CUT` and otherwise discards it (some
/// of the draws it consumed concern ticks >= `CUT`) and re-predicts from
/// `CUT` with the new p.
#[test]
fn invalidated_prediction_matches_naive_piecewise_law() {
    check(Case {
        name: "(d') discard a prediction >= 1800 and re-predict with min(2p, 1)",
        id: 6,
        from: FROM,
        until: UNTIL,
        p: Box::new(p_piecewise),
        fast: Box::new(|r: &mut dyn RngCore| {
            match first_success(&mut *r, FROM, UNTIL, p_logistic, |_, b| p_logistic(b)) {
                Some(k) if k < CUT => Some(k),
                _ => first_success(r, CUT, UNTIL, p_after_cut, |_, b| p_after_cut(b)),
            }
        }),
    });
}

/// Case (e), the kernel's own path (the decision box): one bound `p_bar`
/// over the whole window, candidates drawn ahead with it, each accepted
/// with probability p(k)/p_bar evaluated lazily at its tick. p rises
/// inside the box with no re-draw at all (as when N_w rises or F falls):
/// 0.001 on [50, 1800), 0.004 on [1800, 12000); p_bar = 0.02 bounds both.
#[test]
fn lazy_box_thinning_matches_naive_law() {
    const P_BAR: f64 = 0.02;
    fn p_box(k: u64) -> f64 {
        if k < CUT {
            0.001
        } else {
            0.004
        }
    }
    check(Case {
        name: "(e) lazy thinning against one bound 0.02, p stepping up 0.001 -> 0.004 at 1800",
        id: 9,
        from: FROM,
        until: UNTIL,
        p: Box::new(p_box),
        fast: Box::new(|r: &mut dyn RngCore| first_success_lazy(r, FROM, UNTIL, P_BAR, p_box)),
    });
}

/// Power check: the same two-sample test, on case (a), must reject when the
/// naive sampler runs with p multiplied by 1.2 (0.024 instead of 0.02).
#[test]
fn test_detects_a_twenty_percent_change_in_p() {
    let case = case_constant();
    let out = run(&case, &|_| 1.2 * P_CONST);
    let h = &out.homogeneity;
    assert!(
        h.statistic > h.threshold,
        "power check: the two-sample test failed to tell p = 0.02 from p = 0.024 \
         (chi-square two-sample test at alpha = {ALPHA}): {}",
        h.describe()
    );
}

// ---- The kernel's own P_f(t) -------------------------------------------------
//
// The laws a waiting robot really meets: F drains linearly from F_d at the
// rate of 5 active robots plus the swarm, (5 x 10 + 50) / 1500 items per
// second, so S(t_k) = F_d - F(t_k) rises; P_f comes from the kernel's own
// `kernel::allocation` functions (one source of truth), and theta jumps at
// tick `CUT` as an event would make it (RTSM: two robots leave, m grows;
// ARTM: the threshold adapts at a window).

const DRAIN_PER_TICK: f64 = (5.0 * 10.0 + 50.0) / 1500.0 * 0.1;

fn stimulus_at(k: u64) -> f64 {
    kernel::allocation::stimulus(20.0, 20.0 - DRAIN_PER_TICK * k as f64)
}

fn p_rtsm_before(k: u64) -> f64 {
    let theta = kernel::allocation::rtsm_theta(15, 10, 4.0, 20);
    kernel::allocation::p_sigmoid(stimulus_at(k), theta, 5)
}

fn p_rtsm_after(k: u64) -> f64 {
    let theta = kernel::allocation::rtsm_theta(15, 8, 4.0, 35);
    kernel::allocation::p_sigmoid(stimulus_at(k), theta, 5)
}

fn p_rtsm(k: u64) -> f64 {
    if k < CUT {
        p_rtsm_before(k)
    } else {
        p_rtsm_after(k)
    }
}

fn p_artm_before(k: u64) -> f64 {
    kernel::allocation::p_threshold(stimulus_at(k), 3.3, 3)
}

fn p_artm_after(k: u64) -> f64 {
    kernel::allocation::p_threshold(stimulus_at(k), 2.1, 3)
}

fn p_artm(k: u64) -> f64 {
    if k < CUT {
        p_artm_before(k)
    } else {
        p_artm_after(k)
    }
}

#[test]
fn rtsm_real_p_with_theta_jump_matches_naive_law() {
    check(Case {
        name: "(e) RTSM eq. 8, theta from eq. 5 jumping at tick 1800, F draining",
        id: 7,
        from: FROM,
        until: UNTIL,
        p: Box::new(p_rtsm),
        fast: Box::new(|r: &mut dyn RngCore| {
            match first_success(&mut *r, FROM, UNTIL, p_rtsm_before, |_, b| p_rtsm_before(b)) {
                Some(k) if k < CUT => Some(k),
                _ => first_success(r, CUT, UNTIL, p_rtsm_after, |_, b| p_rtsm_after(b)),
            }
        }),
    });
}

#[test]
fn artm_real_p_with_theta_jump_matches_naive_law() {
    check(Case {
        name: "(f) ARTM eq. 6, theta adapting 3.3 -> 2.1 at tick 1800, F draining",
        id: 8,
        from: FROM,
        until: UNTIL,
        p: Box::new(p_artm),
        fast: Box::new(|r: &mut dyn RngCore| {
            match first_success(&mut *r, FROM, UNTIL, p_artm_before, |_, b| p_artm_before(b)) {
                Some(k) if k < CUT => Some(k),
                _ => first_success(r, CUT, UNTIL, p_artm_after, |_, b| p_artm_after(b)),
            }
        }),
    });
}
