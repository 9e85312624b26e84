//! Cross-check of the fixed-step reference (`Integrator::Stepped`) against
//! the exact event kernel: as the step shrinks, the stepped measures must
//! approach the event kernel's.
//!
//! Method: the 4 m world with the idealised contact robot (`ideal-L4`;
//! the stepped reference does not model the IR robot), RTSM, `RUNS` = 40 runs per integrator
//! (seeds 1..=40; the two integrators diverge at once, so the samples are
//! treated as independent). For each measure (V_f, E_e, m_v) the statistic
//! is
//!
//!   z = |mean_stepped - mean_event| / sqrt(se_stepped^2 + se_event^2),
//!
//! with se the standard error of each sample mean. Asserted:
//! - at dt = 0.01 s every z is below `Z_AGREE` = 4 (under "same mean",
//!   z is about |N(0,1)|, so a correct stepper fails with probability
//!   about 2e-4 over the three measures);
//! - at dt = 1 s (ten control periods, 10 cm per step: contacts seen late,
//!   items passed over between steps) at least one z exceeds `Z_AGREE`,
//!   so the test can tell a coarse stepper from the exact kernel (it has
//!   power) and would fail if the stepper ignored dt.
//!
//! Fixed seeds: the outcome is deterministic.

use kernel::trace::NoTrace;
use kernel::{Integrator, PolicyKind, RunOptions};
use swarm_tests::fixture;

const RUNS: u64 = 40;
const Z_AGREE: f64 = 4.0;

fn measures(integrator: Integrator) -> Vec<[f64; 3]> {
    measures_of(&fixture("ideal-L4.json"), integrator)
}

fn measures_of(cfg: &kernel::Config, integrator: Integrator) -> Vec<[f64; 3]> {
    let opts = RunOptions {
        integrator,
        ..RunOptions::default()
    };
    (1..=RUNS)
        .map(|seed| {
            let s = kernel::run_policy(cfg, PolicyKind::Rtsm, seed, &mut NoTrace, opts)
                .unwrap_or_else(|e| panic!("seed {seed}: {e}"))
                .summary;
            [s.v_f, s.e_e, s.m_v]
        })
        .collect()
}

fn mean_se(xs: &[[f64; 3]], m: usize) -> (f64, f64) {
    let n = xs.len() as f64;
    let mean = xs.iter().map(|x| x[m]).sum::<f64>() / n;
    let var = xs.iter().map(|x| (x[m] - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

fn z_scores(a: &[[f64; 3]], b: &[[f64; 3]]) -> [f64; 3] {
    let mut z = [0.0; 3];
    for (m, zm) in z.iter_mut().enumerate() {
        let ((ma, sa), (mb, sb)) = (mean_se(a, m), mean_se(b, m));
        *zm = (ma - mb).abs() / (sa * sa + sb * sb).sqrt();
    }
    z
}

#[test]
fn stepped_measures_approach_the_event_kernel_as_dt_shrinks() {
    let event = measures(Integrator::Event);
    let fine = measures(Integrator::Stepped { dt: 0.01 });
    let coarse = measures(Integrator::Stepped { dt: 1.0 });
    let paper_step = measures(Integrator::Stepped { dt: 0.1 });
    let z_fine = z_scores(&fine, &event);
    let z_coarse = z_scores(&coarse, &event);
    // Reported, not asserted: where the paper's own step stands.
    let z_paper = z_scores(&paper_step, &event);
    eprintln!("z (V_f, E_e, m_v): dt = 0.01 {z_fine:?}, dt = 0.1 {z_paper:?}, dt = 1 {z_coarse:?}");
    assert!(
        z_fine.iter().all(|&z| z < Z_AGREE),
        "dt = 0.01 s disagrees with the event kernel: z = {z_fine:?}"
    );
    assert!(
        z_coarse.iter().any(|&z| z > Z_AGREE),
        "dt = 1 s is indistinguishable from the event kernel (no power): z = {z_coarse:?}"
    );
}

/// The same agreement with in-place rotation (the contact robot turning at
/// the foot-bot's 1.43 rad/s, `wheel_axis` = 0.14 m): the stepped
/// reference ends a turn at the first step past its end.
#[test]
fn stepped_turns_agree_with_the_event_kernel_at_a_fine_step() {
    let cfg = kernel::Config {
        wheel_axis: 0.14,
        ..fixture("ideal-L4.json")
    };
    let event = measures_of(&cfg, Integrator::Event);
    let fine = measures_of(&cfg, Integrator::Stepped { dt: 0.01 });
    let z = z_scores(&fine, &event);
    eprintln!("rotating robot, z (V_f, E_e, m_v) at dt = 0.01: {z:?}");
    assert!(
        z.iter().all(|&z| z < Z_AGREE),
        "dt = 0.01 s disagrees with the event kernel for a turning robot: z = {z:?}"
    );
}
