//! `model`: a mean-field (macroscopic) model of the foraging swarm, in the
//! style of Lerman & Galstyan (2002) and Liu & Winfield (2010).
//!
//! It predicts, without simulating robots, how many robots are in each of
//! Fig. 1's states over time and how much food the nest holds, for RTSM,
//! ARTM and FRTM, from the very parameters the simulator uses. Every rate
//! is derived from geometry (docs/model.md §13); none is fitted to
//! simulation output. The policies' formulas are `kernel::allocation`'s.
//! Its V_f (eq. 9), a measure of each run's fluctuations rather than of
//! the mean, comes from [`finite`], the same rates sampled for N_T abstract
//! robots (docs/model.md §13.4).
//!
//! Module map, one concept each:
//! - [`geometry`]: travel-time laws by quadrature over the arena.
//! - [`trip`]: one trip's state law by age.
//! - [`encounter`]: avoidance rates from kinetic theory, and the crowd on
//!   the nest's rim (who side-steps past it, who is trapped in it).
//! - [`pocket`]: one arrival trapped between two standing robots, followed
//!   with the controller's rules.
//! - [`threading`]: a loaded foot-bot threading the rim's crowd, followed
//!   with the kernel's own controller (`kernel::scene`).
//! - [`harvest`]: the sighting rate, items near the nest being taken first.
//! - [`competition`]: the chance that another robot takes a capturer's item.
//! - [`classes`]: exponent and threshold classes; ARTM's transfer matrix.
//! - [`dephase`]: one run's curve averaged over the runs' clock spread.
//! - [`future`]: the distributed-delay integrator.
//! - [`noise`]: expectations over Gaussian noise.
//! - [`steady`]: the steady state from energy balance (for the self-consistent rates).
//! - [`solver`]: the tick-by-tick equations.
//! - [`finite`]: the same rates for a finite swarm, sampled.
//! - [`validation`]: the model beside a simulated ensemble.
//! - [`targets`]: what the model is held to on every world, and Welch's test.
//! - [`design`]: the out-of-sample worlds it is judged on.

pub mod classes;
pub mod competition;
pub mod dephase;
pub mod design;
pub mod encounter;
pub mod finite;
pub mod future;
pub mod geometry;
pub mod harvest;
pub mod noise;
pub mod pocket;
pub mod solver;
pub mod steady;
pub mod targets;
pub mod threading;
pub mod trip;
pub mod validation;

pub use solver::{solve, Options, Solution};
