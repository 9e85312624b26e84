//! `kernel`: an exact, deterministic, event-driven simulator of a foraging
//! robot swarm with response-threshold task allocation (Pang et al., RTSM).
//!
//! Nothing is ever advanced by a time step. Every contact, food sighting,
//! nest crossing, timer and decision is predicted exactly and processed in
//! the total order of `event_queue`, so a run is a pure function of
//! `(config, policy, seed)`.
//!
//! Module map, one concept each:
//! - [`config`]: parameters, defaults, validation, hashing.
//! - [`rng`]: one named random stream per (seed, owner, purpose).
//! - [`geometry`]: time-of-impact predictions (parry2d-f64), nothing else.
//! - [`heading`]: which headings a robot may take after sensing obstacles.
//! - [`ir_ring`]: the foot-bot's IR ring: what its rays see at an instant.
//! - [`event_queue`]: the calendar, the tie order, stale predictions.
//! - `indexed_heap`: the calendar's storage, a 4-ary heap addressed by slot.
//! - [`grid`]: the uniform cell list behind every neighbour query.
//! - [`world`]: robots, food, nest; owns the positions.
//! - `controller`: Fig. 1's state machine, what each event does to a robot.
//! - `prediction`: each robot's next event.
//! - [`allocation`]: RTSM, ARTM, FRTM behind the [`allocation::Policy`] trait, eqs. 1, 5, 6, 8.
//! - [`sampler`]: the exact per-tick Bernoulli decision law.
//! - [`energy`]: the ledger; F(t) piecewise linear.
//! - [`metrics`]: V_f, E_e, m_v (eqs. 9 to 11) and their time series.
//! - [`trace`]: the JSON Lines trace format and writer.
//! - [`trace_check`]: the properties every trace must satisfy.
//! - [`sim`]: one run and its event loop.
//! - [`scene`]: a few robots placed by hand, run by the same controller (for the model).
//! - `stepped`: the fixed-step reference integrator (baseline, cross-check).

pub mod allocation;
pub mod config;
mod controller;
pub mod energy;
pub mod event_queue;
pub mod geometry;
pub mod grid;
pub mod heading;
mod indexed_heap;
pub mod ir_ring;
pub mod metrics;
mod prediction;
pub mod rng;
pub mod sampler;
pub mod scene;
pub mod sim;
mod stepped;
pub mod trace;
pub mod trace_check;
mod turn_slip;
pub mod world;

pub use config::{Config, ConfigError};
pub use sim::{run, GridChoice, Integrator, RunError, RunOptions, RunResult};

use allocation::{Artm, Frtm, Policy, Rtsm};
use std::fmt;
use std::str::FromStr;

/// The allocation policies the kernel knows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum PolicyKind {
    Rtsm,
    Artm,
    Frtm,
}

impl PolicyKind {
    pub const ALL: [PolicyKind; 3] = [PolicyKind::Rtsm, PolicyKind::Artm, PolicyKind::Frtm];

    pub fn name(self) -> &'static str {
        match self {
            PolicyKind::Rtsm => "rtsm",
            PolicyKind::Artm => "artm",
            PolicyKind::Frtm => "frtm",
        }
    }

    /// The policy, with its parameters from `cfg`, for a run with `seed`.
    pub fn build(self, cfg: &Config, seed: u64) -> Box<dyn Policy> {
        match self {
            PolicyKind::Rtsm => Box::new(Rtsm::default()),
            PolicyKind::Artm => Box::new(Artm::new(
                cfg.artm.clone(),
                cfg.desired_food,
                (0..cfg.n_robots)
                    .map(|i| rng::stream(seed, i as u32, rng::Purpose::Threshold))
                    .collect(),
            )),
            PolicyKind::Frtm => Box::new(Frtm {
                theta: cfg.frtm.theta,
            }),
        }
    }
}

impl fmt::Display for PolicyKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for PolicyKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        PolicyKind::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| {
                let names: Vec<_> = PolicyKind::ALL.iter().map(|p| p.name()).collect();
                format!(
                    "unknown policy '{s}' (expected one of: {})",
                    names.join(", ")
                )
            })
    }
}

/// Runs `policy` on `cfg` with `seed`, writing the trace to `sink`.
pub fn run_policy(
    cfg: &Config,
    policy: PolicyKind,
    seed: u64,
    sink: &mut dyn trace::TraceSink,
    opts: RunOptions,
) -> Result<RunResult, RunError> {
    run(cfg, policy.build(cfg, seed), seed, sink, opts)
}
