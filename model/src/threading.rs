//! A loaded foot-bot threading the crowd that waits on the nest's rim,
//! run by the kernel's own controller (`kernel::scene::rim_arrival`): its
//! IR ring, its in-place turns onto the reference's heading grid, its
//! side-steps, its ground sensors. This is the foot-bot's `pocket`: the
//! contact robot's rules fit in a page of geometry, the foot-bot's do not,
//! so its arrivals are followed with the controller itself (docs/model.md
//! §13.2, "Threading the crowd"). Nothing is fitted: each number below is
//! an average over arrivals of the exact robot at crowds laid out as
//! arrivals lay them out.
//!
//! **The crowd.** Robots wait where they stopped, so the crowd is what
//! arrivals leave: a chain at fixed size n, each step removing a robot at
//! random (a departure) and adding the next arrival that gets in (from a
//! uniform bearing) where it stopped. The chain starts from hard rods of
//! the blocking reach (`encounter::blocking_reach`), the model's crowd
//! elsewhere, and runs 2n + 8 steps before it is measured.
//!
//! **The arrivals.** Each starts `START` beyond the rim heading for the
//! centre and is followed for `HORIZON`: one that is not in by then is
//! **held**, bouncing off the crowd until a neighbour leaves (the solver's
//! trapped pool). For those that get in: the time beyond driving straight
//! in, and the avoidances; for the held: avoidances per second.
//!
//! **The gap meanwhile** (with `Options::gap_fills`, under trial). A robot
//! is away for a whole trip before it comes back by its gap, and meanwhile
//! other robots get in at the rim where their own bearing takes them: one
//! that stops within a body width of the spot it left has taken it. So
//! each departure measured also comes back after another robot got in
//! there (an arrival from a bearing within that reach of the spot, the
//! first of [`ATTEMPTS`] to get in there), its landing still between the
//! neighbours it left; the solver and the finite version mix the two
//! returns by the chance that one of the arrivals since it left stopped
//! there ([`ReturnLag::taken`]). Without the option a return always meets
//! its spot free.
//!
//! **The trapped in front.** Held robots do not go away: they bounce in
//! front of the crowd until a neighbour leaves, and a robot coming back by
//! the gap it left through meets them there (the uniform arrivals are held
//! by the crowd itself already). So each own-gap arrival is also run with
//! 1, 2, 4 and 8 of the chain's held arrivals standing where they were
//! when their horizon ended (the latest that overlap nobody; fewer when
//! the chain has held fewer, and a level with no more than the one below
//! takes that one's arrival), and the solver reads the own-gap outcome at
//! its trapped pool's size, by the mean number actually present.
//!
//! **The leavers.** The robot each step removes sets off too: for an item
//! in view (`CaptureDelay`), and, with `Options::crowd_exit`, with nothing
//! in view, to see how long it takes to get past its neighbours
//! (`CrowdExit`).

use crate::encounter::blocking_reach;
use crate::geometry::arrival_depth;
use kernel::geometry::Vec2;
use kernel::scene::{rim_arrival, rim_capture, rim_exit, Arrival, RimCapture, RimExit};
use kernel::Config;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::f64::consts::TAU;

/// Where arrivals start beyond the rim (m): past the rim band, so their
/// avoidances on the way in are counted.
pub const START: f64 = 0.3;
/// How long an arrival is followed (s); a static crowd either lets an
/// arrival in within seconds or not at all (over 99 % of those in by 60 s
/// were in by 20 s at paper-L4), so the split is not sensitive to it.
pub const HORIZON: f64 = 30.0;
/// Arrivals measured per crowd size.
const ARRIVALS: usize = 64;
/// Attempts per chain step before the crowd is left as it was (a jammed
/// rim lets nobody in).
const ATTEMPTS: usize = 8;
const SEED: u64 = 0x7468_7265_6164;
/// The own-gap arrivals' runs with trapped robots in front draw from a
/// stream of their own, so the chain and its other arrivals are as they
/// were without them.
const TRAPPED_SEED: u64 = 0x0074_7261_7070_6564;
/// The returns to a taken spot (and their takers) draw from a stream of
/// their own, so the chain and its other arrivals are as they were
/// without them.
const RETURN_SEED: u64 = 0x7265_7475_726e;
/// How many held robots stand in front of the crowd in the own-gap
/// arrivals' runs with trapped robots (level 0 is the plain own gap).
pub const TRAPPED_LEVELS: [usize; 4] = [1, 2, 4, 8];
/// The captures from the rim draw from a stream of their own, so the
/// chain and its arrivals are as they were without them.
const CAPTURE_SEED: u64 = 0x0063_6170_7475_7265;
/// Departures with nothing in view per measured chain step (on their own
/// seeds): the law's tail needs more than one per crowd.
const EXITS_PER_STEP: usize = 4;
/// The departures with nothing in view draw from a stream of their own.
const EXIT_SEED: u64 = 0x0000_0065_7869_7473;
/// Quantiles kept of a capture's delay by the crowd.
pub const CAPTURE_QUANTILES: usize = 16;
/// Quantiles kept of a departure's time to leave through the crowd: its
/// tail (a departure held for most of a trip) is what matters.
pub const EXIT_QUANTILES: usize = 32;

/// What became of the arrivals of one kind at one crowd size.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Outcome {
    /// Share of arrivals held (not in within the horizon).
    pub held: f64,
    /// Mean seconds beyond the straight drive in, of those that got in.
    pub extra_s: f64,
    /// Mean avoidances of those that got in.
    pub avoidances: f64,
    /// Avoidances per second of the held ones.
    pub held_rate: f64,
}

/// What the crowd costs a robot that leaves it for an item in view (the
/// capture's time and avoidances with the crowd beyond the same capture's
/// alone: `kernel::scene::rim_capture`, the leaver at a spot the chain
/// vacates, its item uniform over the ground in camera range).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CaptureDelay {
    /// Mean extra seconds, and their quantiles at (j + 1/2) /
    /// CAPTURE_QUANTILES (a capture not done within the horizon counts the
    /// horizon).
    pub extra_s: f64,
    pub extra_quantiles: [f64; CAPTURE_QUANTILES],
    /// Mean extra avoidances.
    pub avoidances: f64,
}

impl CaptureDelay {
    fn mix(self, o: CaptureDelay, w: f64) -> CaptureDelay {
        let m = |p: f64, q: f64| p * (1.0 - w) + q * w;
        CaptureDelay {
            extra_s: m(self.extra_s, o.extra_s),
            extra_quantiles: mix_each(&self.extra_quantiles, &o.extra_quantiles, w),
            avoidances: m(self.avoidances, o.avoidances),
        }
    }

    /// From the scenes' extra seconds and avoidances.
    fn from_runs(extra: &[f64], avoidances: f64) -> Self {
        let n = extra.len();
        if n == 0 {
            return Self::default();
        }
        CaptureDelay {
            extra_s: extra.iter().sum::<f64>() / n as f64,
            extra_quantiles: midpoint_quantiles(extra),
            avoidances: avoidances / n as f64,
        }
    }
}

/// The quantiles of `xs` (not empty) at (j + 1/2) / Q, j = 0..Q.
fn midpoint_quantiles<const Q: usize>(xs: &[f64]) -> [f64; Q] {
    let mut sorted = xs.to_vec();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    std::array::from_fn(|j| sorted[((j as f64 + 0.5) / Q as f64 * n as f64) as usize])
}

/// `a` and `b` mixed element by element, with weight `w` on `b`.
fn mix_each<const Q: usize>(a: &[f64; Q], b: &[f64; Q], w: f64) -> [f64; Q] {
    std::array::from_fn(|j| a[j] * (1.0 - w) + b[j] * w)
}

/// Own-gap returns of one kind (their spot free, or taken): without held
/// robots in front of the crowd, and with [`TRAPPED_LEVELS`] of them (the
/// mean number present, and what became of them).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct OwnGap {
    pub plain: Outcome,
    pub trapped: [(f64, Outcome); TRAPPED_LEVELS.len()],
}

impl OwnGap {
    fn mix(self, o: OwnGap, w: f64) -> OwnGap {
        OwnGap {
            plain: self.plain.mix(o.plain, w),
            trapped: mix_levels(self.trapped, &o.trapped, w, Outcome::mix),
        }
    }

    /// With `trapped` held robots in front of the crowd (`with_held`).
    pub fn with(&self, trapped: f64) -> Outcome {
        with_held(self.plain, &self.trapped, trapped, Outcome::mix)
    }
}

/// How many arrivals got in at the rim between a robot's departure and
/// its return by the gap it left through: counted (the finite version
/// knows), or Poisson with a mean (the rate equations and the steady
/// state: the arrivals' rate times the own-gap trips' mean length).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ReturnLag {
    Counted(usize),
    Poisson(f64),
}

impl ReturnLag {
    /// No arrival meanwhile: the gap as the robot left it.
    pub const NONE: ReturnLag = ReturnLag::Counted(0);

    /// The chance that one of the arrivals meanwhile stopped on the spot,
    /// each with chance `share` ([`spot_share`]): 1 - (1 - share)^n
    /// counted, 1 - exp(-share mean) for a Poisson n.
    pub fn taken(self, share: f64) -> f64 {
        match self {
            ReturnLag::Counted(n) => 1.0 - (1.0 - share).powi(n.min(i32::MAX as usize) as i32),
            ReturnLag::Poisson(mean) => -(-share * mean).exp_m1(),
        }
    }
}

/// The share of the rim an arrival must come in on to stop within a body
/// width of a given spot on the waiting ring: the arc of 2 r either side
/// of it over the ring's circumference (docs/model.md §13.2, "The gap
/// meanwhile"). Arrivals head for the centre, so they stop near the
/// bearing they came in on.
pub fn spot_share(cfg: &Config) -> f64 {
    let ring = cfg.nest_radius - arrival_depth(cfg);
    (2.0 * cfg.robot_radius / (std::f64::consts::PI * ring)).min(1.0)
}

/// The scenes measured under trial, beside those always measured.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Scenes {
    /// Departures with nothing in view ([`CrowdExit`];
    /// `Options::crowd_exit`).
    pub crowd_exit: bool,
    /// Own-gap returns to a spot another robot took meanwhile
    /// (`Options::gap_fills`); without them a return always meets its spot
    /// free.
    pub gap_fills: bool,
}

/// What arrivals meet with a given number of robots standing: those from
/// a uniform bearing, and those coming back by the gap they left through
/// (a bearing uniform between its two neighbours, the crowd as the chain
/// has it when it left), its spot free and taken.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AtCrowd {
    pub uniform: Outcome,
    pub own_gap: OwnGap,
    /// With another robot in at the spot (when measured:
    /// [`Scenes::gap_fills`]; else the free spot's).
    pub own_gap_taken: OwnGap,
    /// [`spot_share`].
    pub spot_share: f64,
    /// A capture of an item in view by a robot leaving this crowd, and
    /// the same with [`TRAPPED_LEVELS`] held robots in front of the crowd
    /// (the mean number present, and the delay).
    pub capture: CaptureDelay,
    pub capture_trapped: [(f64, CaptureDelay); TRAPPED_LEVELS.len()],
    /// A departure with nothing in view leaving through this crowd (when
    /// measured: [`Scenes::crowd_exit`]).
    pub exit: CrowdExit,
}

/// How a departure with nothing in view leaves the nest through the crowd
/// (`kernel::scene::rim_exit`, the leaver at a spot the chain vacates).
/// The model's search begins once the robot's centre is beyond the ring
/// robots wait on (`TravelLaws::seeing_radius`), but a robot there is still
/// between its neighbours, which can turn it back: so each departure is
/// followed until it is a body width past the ring (past them), and the
/// same departure alone (same seed, so the same heading) both to there and
/// to the ring. Its time to leave is the alone time to the ring plus what
/// the crowd added (no less than zero): the free law's turn and crossing
/// for this heading, and the crowd's cost on top. The crowd stands still
/// throughout: a robot that no gap lets out is out at T2 (the trip's end),
/// where in a run one of its neighbours would have left before (an upper
/// bound on the tail; docs/model.md 13.6).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CrowdExit {
    /// The time to leave (s) at quantiles (j + 1/2) / EXIT_QUANTILES.
    pub quantiles_s: [f64; EXIT_QUANTILES],
    /// Mean avoidances until past the crowd.
    pub avoidances: f64,
}

impl CrowdExit {
    fn mix(self, o: CrowdExit, w: f64) -> CrowdExit {
        CrowdExit {
            quantiles_s: mix_each(&self.quantiles_s, &o.quantiles_s, w),
            avoidances: self.avoidances * (1.0 - w) + o.avoidances * w,
        }
    }

    fn from_runs(times: &[f64], avoidances: f64) -> Self {
        let n = times.len();
        if n == 0 {
            return Self::default();
        }
        CrowdExit {
            quantiles_s: midpoint_quantiles(times),
            avoidances: avoidances / n as f64,
        }
    }
}

impl Outcome {
    fn mix(self, o: Outcome, w: f64) -> Outcome {
        let m = |p: f64, q: f64| p * (1.0 - w) + q * w;
        Outcome {
            held: m(self.held, o.held),
            extra_s: m(self.extra_s, o.extra_s),
            avoidances: m(self.avoidances, o.avoidances),
            held_rate: m(self.held_rate, o.held_rate),
        }
    }
}

impl AtCrowd {
    /// The capture's delay with `trapped` held robots in front of the
    /// crowd (`with_held`).
    pub fn capture_with(&self, trapped: f64) -> CaptureDelay {
        with_held(
            self.capture,
            &self.capture_trapped,
            trapped,
            CaptureDelay::mix,
        )
    }

    /// The own-gap outcome with `trapped` held robots in front of the
    /// crowd (`with_held`), `lag` arrivals having got in since the robot
    /// left: the free spot's and the taken one's, mixed by the chance it
    /// was taken.
    pub fn own_gap_with(&self, trapped: f64, lag: ReturnLag) -> Outcome {
        let free = self.own_gap.with(trapped);
        match lag.taken(self.spot_share) {
            0.0 => free,
            p => free.mix(self.own_gap_taken.with(trapped), p),
        }
    }
}

/// Two crowd sizes' held-robot levels (mean number present, outcome),
/// mixed with weight `w` on `b`.
fn mix_levels<T: Copy, const L: usize>(
    mut a: [(f64, T); L],
    b: &[(f64, T); L],
    w: f64,
    mix: fn(T, T, f64) -> T,
) -> [(f64, T); L] {
    for (x, y) in a.iter_mut().zip(b) {
        *x = (x.0 * (1.0 - w) + y.0 * w, mix(x.1, y.1, w));
    }
    a
}

/// A scene's outcome with `trapped` held robots in front of the crowd,
/// from `none` (without them) and the `levels` run (mean number present,
/// outcome): linear in the number present between the levels, the last
/// level's beyond it.
fn with_held<T: Copy>(none: T, levels: &[(f64, T)], trapped: f64, mix: fn(T, T, f64) -> T) -> T {
    let mut below = (0.0, none);
    for &(present, outcome) in levels {
        if present <= below.0 {
            continue;
        }
        if trapped <= present {
            let w = ((trapped - below.0) / (present - below.0)).max(0.0);
            return mix(below.1, outcome, w);
        }
        below = (present, outcome);
    }
    below.1
}

/// The foot-bot's arrivals with 0 to `n_robots - 1` robots standing.
#[derive(Clone, Debug)]
pub struct Threading {
    pub by_crowd: Vec<AtCrowd>,
}

/// Sums over arrivals, for an [`Outcome`].
#[derive(Default)]
struct Tally {
    tried: usize,
    got_in: usize,
    extra_s: f64,
    avoidances: f64,
    held_avoidances: f64,
}

impl Tally {
    fn add(&mut self, a: &Arrival, straight_s: f64) {
        self.tried += 1;
        match a.in_nest_s {
            Some(t) => {
                self.got_in += 1;
                self.extra_s += (t - straight_s).max(0.0);
                self.avoidances += a.avoidances as f64;
            }
            None => self.held_avoidances += a.avoidances as f64,
        }
    }

    fn outcome(&self) -> Outcome {
        let held = self.tried - self.got_in;
        let per = |x: f64, n: usize| if n > 0 { x / n as f64 } else { 0.0 };
        Outcome {
            held: per(held as f64, self.tried),
            extra_s: per(self.extra_s, self.got_in),
            avoidances: per(self.avoidances, self.got_in),
            held_rate: per(self.held_avoidances, held) / HORIZON,
        }
    }
}

impl Threading {
    /// The scenes at every crowd size, those under trial as `scenes` asks.
    /// The crowd sizes run in parallel on the current rayon pool: each has
    /// its own seeded streams, so the result does not depend on the
    /// threads.
    pub fn new(cfg: &Config, scenes: Scenes) -> Self {
        let most = cfg.n_robots.saturating_sub(1);
        Self {
            by_crowd: (0..=most)
                .into_par_iter()
                .map(|n| at_crowd(cfg, n, scenes))
                .collect(),
        }
    }

    /// Linear in the number standing between the integers measured.
    pub fn at(&self, standing: f64) -> AtCrowd {
        let last = self.by_crowd.len() - 1;
        let u = standing.clamp(0.0, last as f64);
        let i = (u.floor() as usize).min(last.saturating_sub(1));
        let (a, b) = (self.by_crowd[i], self.by_crowd[(i + 1).min(last)]);
        let w = u - i as f64;
        let capture_trapped =
            mix_levels(a.capture_trapped, &b.capture_trapped, w, CaptureDelay::mix);
        AtCrowd {
            uniform: a.uniform.mix(b.uniform, w),
            own_gap: a.own_gap.mix(b.own_gap, w),
            own_gap_taken: a.own_gap_taken.mix(b.own_gap_taken, w),
            spot_share: a.spot_share,
            capture: a.capture.mix(b.capture, w),
            capture_trapped,
            exit: a.exit.mix(b.exit, w),
        }
    }
}

/// The ring robots wait on, and the point at `bearing` on a circle of
/// `radius` about the nest centre.
fn on_circle(cfg: &Config, radius: f64, bearing: f64) -> Vec2 {
    Vec2::from(cfg.nest_center()) + Vec2::new(bearing.cos(), bearing.sin()) * radius
}

/// The bearing of `p` about the nest centre (`on_circle`'s inverse).
fn bearing_of(cfg: &Config, p: Vec2) -> f64 {
    let d = p - Vec2::from(cfg.nest_center());
    d.y.atan2(d.x)
}

/// `n` hard rods of length `d` at random on the waiting ring (shortened
/// if they do not fit).
fn rods(cfg: &Config, rng: &mut ChaCha8Rng, n: usize, ring: f64) -> Vec<Vec2> {
    let circumference = TAU * ring;
    let d = blocking_reach(cfg).min(0.95 * circumference / n.max(1) as f64);
    let free = circumference - n as f64 * d;
    let mut u: Vec<f64> = (0..n).map(|_| rng.random_range(0.0..free)).collect();
    u.sort_by(f64::total_cmp);
    let offset = rng.random_range(0.0..TAU);
    u.iter()
        .enumerate()
        .map(|(k, x)| on_circle(cfg, ring, offset + (x + k as f64 * d) / ring))
        .collect()
}

/// The gap the spot `left` was vacated from: the bearings between its two
/// neighbours, as (first, width), where a robot coming back by the gap it
/// left through lands, anywhere between the same two centres
/// (docs/model.md §13.2). With fewer than two neighbours, anywhere.
#[derive(Clone, Copy)]
struct Gap {
    first: f64,
    width: f64,
}

impl Gap {
    fn left_from(cfg: &Config, crowd: &[Vec2], left: Vec2) -> Gap {
        let home = bearing_of(cfg, left);
        if crowd.len() < 2 {
            return Gap {
                first: home,
                width: TAU,
            };
        }
        // Angles of the others from the vacated spot, counter-clockwise in
        // (0, 2 pi): the nearest on each side bound the gap.
        let ahead = |p: &Vec2| (bearing_of(cfg, *p) - home).rem_euclid(TAU);
        let next = crowd.iter().map(ahead).fold(TAU, f64::min);
        let previous = crowd.iter().map(ahead).fold(0.0, f64::max) - TAU;
        Gap {
            first: home + previous,
            width: next - previous,
        }
    }

    /// The bearing a share `u` in [0, 1) across it.
    fn at(&self, u: f64) -> f64 {
        self.first + self.width * u
    }
}

/// Up to `k` of the `held` spots (latest first) that overlap neither the
/// crowd nor each other: held robots standing in front of the crowd. The
/// choice is greedy, so fewer robots are a prefix of more.
fn in_front(cfg: &Config, crowd: &[Vec2], held: &[Vec2], k: usize) -> Vec<Vec2> {
    let apart = 2.0 * cfg.robot_radius * (1.0 + 1e-6);
    let mut chosen: Vec<Vec2> = Vec::with_capacity(k);
    for &h in held.iter().rev() {
        if chosen.len() == k {
            break;
        }
        if crowd.iter().chain(&chosen).all(|c| (c - h).norm() > apart) {
            chosen.push(h);
        }
    }
    chosen
}

/// An item uniform over the ground within camera range of `at` where the
/// kernel places items (robot-centre square, item disc outside the nest).
fn item_in_view(cfg: &Config, at: Vec2, rng: &mut ChaCha8Rng) -> Vec2 {
    let c = Vec2::from(cfg.nest_center());
    let (lo, hi) = (cfg.robot_radius, cfg.arena_side - cfg.robot_radius);
    let clear = cfg.nest_radius + cfg.food_radius;
    for _ in 0..10_000 {
        let (r, a) = (
            cfg.camera_range * rng.random::<f64>().sqrt(),
            rng.random_range(0.0..TAU),
        );
        let p = at + Vec2::new(a.cos(), a.sin()) * r;
        if p.x >= lo && p.x <= hi && p.y >= lo && p.y <= hi && (p - c).norm() > clear {
            return p;
        }
    }
    // A camera that barely reaches past the rim: the nearest such ground.
    let out = (at - c) / (at - c).norm();
    c + out * (clear + 1e-6)
}

/// Own-gap returns of one kind, without and with held robots in front
/// ([`TRAPPED_LEVELS`]: how many were present, and the tally).
#[derive(Default)]
struct ReturnTally {
    returns: usize,
    plain: Tally,
    trapped: [(usize, Tally); TRAPPED_LEVELS.len()],
}

impl ReturnTally {
    fn outcome(&self) -> OwnGap {
        OwnGap {
            plain: self.plain.outcome(),
            trapped: std::array::from_fn(|j| {
                let (present, tally) = &self.trapped[j];
                (
                    *present as f64 / self.returns.max(1) as f64,
                    tally.outcome(),
                )
            }),
        }
    }
}

/// The crowd and one more robot.
fn with(crowd: &[Vec2], one: Vec2) -> Vec<Vec2> {
    crowd.iter().copied().chain([one]).collect()
}

/// Extra seconds and avoidances of captures through the crowd over the
/// same capture alone, and the held robots present, by level (none, then
/// [`TRAPPED_LEVELS`]).
type CaptureRuns = [(Vec<f64>, f64, usize); TRAPPED_LEVELS.len() + 1];

/// The robot leaving from `left` sets off for an item in view, alone,
/// through the `crowd`, and through it with the first 1, 2, 4, 8 of the
/// held robots in `front` (a level with no more of them than the one
/// below takes that one's run).
fn measure_capture(
    cfg: &Config,
    crowd: &[Vec2],
    left: Vec2,
    front: &[Vec2],
    rng: &mut ChaCha8Rng,
    captures: &mut CaptureRuns,
) {
    let item = item_in_view(cfg, left, rng);
    let seed = rng.random();
    let Ok(RimCapture {
        grab_s: Some(alone),
        avoidances: alone_avoidances,
    }) = rim_capture(cfg, &[left], item, HORIZON, seed)
    else {
        return;
    };
    let mut below: Option<(usize, RimCapture)> = None;
    for (level, k) in std::iter::once(0).chain(TRAPPED_LEVELS).enumerate() {
        let n = k.min(front.len());
        let run = match below {
            Some((m, run)) if m == n => Ok(run),
            _ => {
                let scene: Vec<Vec2> = std::iter::once(left)
                    .chain(crowd.iter().copied())
                    .chain(front[..n].iter().copied())
                    .collect();
                rim_capture(cfg, &scene, item, HORIZON, seed)
            }
        };
        if let Ok(t) = run {
            let c = &mut captures[level];
            c.0.push(t.grab_s.unwrap_or(HORIZON) - alone);
            c.1 += t.avoidances as f64 - alone_avoidances as f64;
            c.2 += n;
            below = Some((n, t));
        }
    }
}

/// The robot leaving from `left` sets off with nothing in view through
/// the `crowd` ([`CrowdExit`]): its time to leave, and its avoidances,
/// pushed onto `exits`.
fn measure_exit(
    cfg: &Config,
    crowd: &[Vec2],
    left: Vec2,
    rng: &mut ChaCha8Rng,
    exits: &mut (Vec<f64>, f64),
) {
    let ring = cfg.nest_radius - arrival_depth(cfg);
    let (past, horizon) = (
        ring + 2.0 * cfg.robot_radius,
        cfg.t2_steps as f64 * cfg.control_period,
    );
    let seed = rng.random();
    let alone = |radius: f64| match rim_exit(cfg, &[left], radius, horizon, seed) {
        Ok(RimExit { out_s: Some(t), .. }) => Some(t),
        _ => None,
    };
    // Just beyond the ring: a robot starting on it is not yet out.
    let (Some(to_ring), Some(to_past)) = (alone(ring + 1e-6), alone(past)) else {
        return;
    };
    if let Ok(e) = rim_exit(cfg, &with_first(left, crowd), past, horizon, seed) {
        let added = e.out_s.unwrap_or(horizon) - to_past;
        exits.0.push((to_ring + added).clamp(0.0, horizon));
        exits.1 += e.avoidances as f64;
    }
}

/// `first`, then the crowd.
fn with_first(first: Vec2, crowd: &[Vec2]) -> Vec<Vec2> {
    std::iter::once(first)
        .chain(crowd.iter().copied())
        .collect()
}

/// Seconds an arrival takes to drive straight in from `START` beyond the
/// rim to where it stops (`arrival_depth` inside it).
fn straight_in_s(cfg: &Config) -> f64 {
    (START + arrival_depth(cfg)) / cfg.robot_speed
}

/// A loaded robot arriving from `START` beyond the rim at `bearing`,
/// heading for the centre, followed for `HORIZON` (`None` if the scene
/// cannot be set).
fn arrive(cfg: &Config, crowd: &[Vec2], bearing: f64, seed: u64) -> Option<Arrival> {
    let start = on_circle(cfg, cfg.nest_radius + START, bearing);
    rim_arrival(cfg, crowd, start, HORIZON, seed).ok()
}

/// A robot back by its own `gap` at the `crowd`: plainly (its bearing
/// and seed `plain`), then with the first 1, 2, 4, 8 of the `held` robots
/// standing in front (bearings and seeds from `levels`; a level with no
/// more of them than the one below is the same setting and takes that
/// arrival instead of a run).
fn measure_return(
    cfg: &Config,
    crowd: &[Vec2],
    held: &[Vec2],
    gap: Gap,
    plain: (f64, u64),
    levels: &mut ChaCha8Rng,
    tally: &mut ReturnTally,
) {
    let straight_s = straight_in_s(cfg);
    tally.returns += 1;
    let first = arrive(cfg, crowd, gap.at(plain.0), plain.1);
    if let Some(a) = &first {
        tally.plain.add(a, straight_s);
    }
    let most = TRAPPED_LEVELS[TRAPPED_LEVELS.len() - 1];
    let front = in_front(cfg, crowd, held, most);
    let mut below: (usize, Option<Arrival>) = (0, first);
    for (&k, (present, level)) in TRAPPED_LEVELS.iter().zip(&mut tally.trapped) {
        let n = k.min(front.len());
        *present += n;
        if n != below.0 {
            let scene: Vec<Vec2> = crowd.iter().chain(&front[..n]).copied().collect();
            let bearing = gap.at(levels.random());
            below = (n, arrive(cfg, &scene, bearing, levels.random()));
        }
        if let Some(a) = &below.1 {
            level.add(a, straight_s);
        }
    }
}

/// Another robot's arrival that stops within a body width of the spot
/// `left` (from a bearing within [`spot_share`]'s reach of it, the first
/// of [`ATTEMPTS`] that stops there), where it stops.
fn take_spot(cfg: &Config, crowd: &[Vec2], left: Vec2, rng: &mut ChaCha8Rng) -> Option<Vec2> {
    let spot = bearing_of(cfg, left);
    let reach = 0.5 * TAU * spot_share(cfg);
    let body = 2.0 * cfg.robot_radius;
    (0..ATTEMPTS).find_map(|_| {
        let bearing = spot + rng.random_range(-reach..reach);
        let a = arrive(cfg, crowd, bearing, rng.random())?;
        (a.in_nest_s.is_some() && (a.at - left).norm() < body).then_some(a.at)
    })
}

/// The chain at `standing + 1` robots: each step one leaves at random,
/// so `standing` stand when the arrivals come (measured as it leaves: for
/// an item in view, and, with `scenes.crowd_exit`, with nothing in view);
/// it comes back by its gap (measured, the crowd unchanged, then again
/// with held robots in front, and, with `scenes.gap_fills`, so again after
/// another robot took its spot), then arrivals from uniform bearings until
/// one gets in (measured, each), which stays where it stopped.
fn at_crowd(cfg: &Config, standing: usize, scenes: Scenes) -> AtCrowd {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED ^ standing as u64);
    let mut trapped_rng = ChaCha8Rng::seed_from_u64(TRAPPED_SEED ^ standing as u64);
    let mut capture_rng = ChaCha8Rng::seed_from_u64(CAPTURE_SEED ^ standing as u64);
    let mut exit_rng = ChaCha8Rng::seed_from_u64(EXIT_SEED ^ standing as u64);
    let mut return_rng = ChaCha8Rng::seed_from_u64(RETURN_SEED ^ standing as u64);
    let mut exits: (Vec<f64>, f64) = Default::default();
    // Extra seconds and avoidances of the captures, without and with
    // held robots in front (and how many were present).
    let mut captures: CaptureRuns = Default::default();
    let mut held: Vec<Vec2> = Vec::new();
    let (mut returns, mut taken) = (ReturnTally::default(), ReturnTally::default());
    let ring = cfg.nest_radius - arrival_depth(cfg);
    let straight_s = straight_in_s(cfg);
    let mut crowd = rods(cfg, &mut rng, standing + 1, ring);
    let burn_in = 2 * standing + 8;
    let mut uniform = Tally::default();
    for step in 0..burn_in + ARRIVALS {
        let measured = step >= burn_in;
        let left = crowd.swap_remove(rng.random_range(0..crowd.len()));
        if measured {
            let front = in_front(
                cfg,
                &with(&crowd, left),
                &held,
                TRAPPED_LEVELS[TRAPPED_LEVELS.len() - 1],
            );
            measure_capture(cfg, &crowd, left, &front, &mut capture_rng, &mut captures);
            for _ in 0..EXITS_PER_STEP * usize::from(scenes.crowd_exit) {
                measure_exit(cfg, &crowd, left, &mut exit_rng, &mut exits);
            }
            let gap = Gap::left_from(cfg, &crowd, left);
            let plain = (rng.random(), rng.random());
            measure_return(
                cfg,
                &crowd,
                &held,
                gap,
                plain,
                &mut trapped_rng,
                &mut returns,
            );
            let taker = scenes
                .gap_fills
                .then(|| take_spot(cfg, &crowd, left, &mut return_rng))
                .flatten();
            if let Some(taker) = taker {
                let filled = with(&crowd, taker);
                let plain = (return_rng.random(), return_rng.random());
                measure_return(cfg, &filled, &held, gap, plain, &mut return_rng, &mut taken);
            }
        }
        let mut stays = left;
        for _ in 0..ATTEMPTS {
            let bearing = rng.random_range(0.0..TAU);
            let Some(a) = arrive(cfg, &crowd, bearing, rng.random()) else {
                continue;
            };
            if measured {
                uniform.add(&a, straight_s);
            }
            if a.in_nest_s.is_some() {
                stays = a.at;
                break;
            }
            held.push(a.at);
        }
        crowd.push(stays);
    }
    let own_gap = returns.outcome();
    AtCrowd {
        uniform: uniform.outcome(),
        own_gap,
        own_gap_taken: if taken.returns > 0 {
            taken.outcome()
        } else {
            own_gap
        },
        spot_share: spot_share(cfg),
        capture: CaptureDelay::from_runs(&captures[0].0, captures[0].1),
        capture_trapped: std::array::from_fn(|j| {
            let (extra, avoidances, present) = &captures[j + 1];
            let runs = extra.len().max(1) as f64;
            (
                *present as f64 / runs,
                CaptureDelay::from_runs(extra, *avoidances),
            )
        }),
        exit: CrowdExit::from_runs(&exits.0, exits.1),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> Config {
        Config::from_json(include_str!("../../fixtures/paper-L4.json")).unwrap()
    }

    /// An empty rim holds nobody and costs nothing; a fuller one holds
    /// more of the arrivals (the chain's crowd, 64 arrivals each).
    #[test]
    fn a_fuller_rim_holds_more_arrivals() {
        let t = Threading::new(&paper(), Scenes::default());
        for empty in [t.by_crowd[0].uniform, t.by_crowd[0].own_gap.plain] {
            assert_eq!(empty.held, 0.0);
            assert_eq!(empty.avoidances, 0.0);
            assert!(empty.extra_s < 0.2, "{empty:?}");
        }
        let (few, many) = (t.at(4.0).uniform, t.at(12.0).uniform);
        assert!(many.held > few.held + 0.2, "{few:?} {many:?}");
        assert!(many.held_rate > 0.3 && many.held_rate < 1.0, "{many:?}");
        // Its own gap is open: an arrival there is held less often.
        let own = t.at(10.0);
        let at_once = ReturnLag::NONE;
        assert!(own.own_gap.plain.held < own.uniform.held, "{own:?}");
        // Unless held robots stand in front of it: more of them hold more
        // (the levels' mean presence grows, and 8 hold more than none).
        let present: Vec<f64> = own.own_gap.trapped.iter().map(|l| l.0).collect();
        assert!(present.windows(2).all(|w| w[0] <= w[1]), "{present:?}");
        assert!(present[3] > 3.0, "{present:?}");
        let (none, eight) = (
            own.own_gap_with(0.0, at_once),
            own.own_gap_with(present[3], at_once),
        );
        assert_eq!(none, own.own_gap.plain);
        assert!(eight.held > none.held + 0.1, "{none:?} {eight:?}");
        assert_eq!(own.own_gap_with(1e9, at_once), own.own_gap.trapped[3].1);
        // A capture leaving an empty rim costs nothing; leaving a crowd
        // with held robots in front of it, more than the crowd alone.
        assert_eq!(t.at(0.0).capture, CaptureDelay::default());
        let crowd = t.at(10.0);
        let held: Vec<f64> = crowd.capture_trapped.iter().map(|l| l.0).collect();
        assert!(
            held.windows(2).all(|w| w[0] <= w[1]) && held[3] > 3.0,
            "{held:?}"
        );
        let (none, eight) = (crowd.capture_with(0.0), crowd.capture_with(held[3]));
        assert_eq!(none, crowd.capture);
        assert!(eight.extra_s > none.extra_s + 1.0, "{none:?} {eight:?}");
        let q = eight.extra_quantiles;
        assert!(q.windows(2).all(|w| w[0] <= w[1]), "{q:?}");
    }

    /// A robot away while others get in comes back to a spot one of them
    /// may have taken: then it is held more often than with its spot free
    /// (64 returns each at a crowd of 10; the held shares' binomial sd is
    /// below 0.063 each). The chance it was taken: none without arrivals,
    /// 1 - (1 - a)^n after n of them, 1 - exp(-a m) for a Poisson count of
    /// mean m; the outcome mixes the two returns by it.
    #[test]
    fn a_gap_fills_while_its_robot_is_away() {
        let cfg = paper();
        let scenes = Scenes {
            gap_fills: true,
            ..Scenes::default()
        };
        let own = Threading::new(&cfg, scenes).at(10.0);
        let (free, taken) = (own.own_gap.plain.held, own.own_gap_taken.plain.held);
        assert!(taken > free + 0.15, "{free} -> {taken}");
        // The arc of a body width either side of the spot, over the ring.
        let a = spot_share(&cfg);
        let ring = cfg.nest_radius - arrival_depth(&cfg);
        assert!((a * TAU * ring - 4.0 * cfg.robot_radius).abs() < 1e-12);
        assert_eq!(ReturnLag::NONE.taken(a), 0.0);
        let three = 1.0 - (1.0 - a).powi(3);
        assert!((ReturnLag::Counted(3).taken(a) - three).abs() < 1e-15);
        assert_eq!(ReturnLag::Poisson(0.0).taken(a), 0.0);
        let two = 1.0 - (-2.0 * a).exp();
        assert!((ReturnLag::Poisson(2.0).taken(a) - two).abs() < 1e-15);
        let held = |lag: ReturnLag| own.own_gap_with(0.0, lag).held;
        assert_eq!(held(ReturnLag::NONE), free);
        let p = ReturnLag::Counted(4).taken(a);
        assert!((held(ReturnLag::Counted(4)) - (free + p * (taken - free))).abs() < 1e-12);
        assert!((held(ReturnLag::Poisson(1e9)) - taken).abs() < 1e-12);
        // With held robots in front, both kinds read their levels.
        let with_two = own.own_gap_with(2.0, ReturnLag::Counted(4));
        let (f2, t2) = (own.own_gap.with(2.0), own.own_gap_taken.with(2.0));
        assert!((with_two.held - (f2.held + p * (t2.held - f2.held))).abs() < 1e-12);
    }

    /// The crowd sizes run in parallel, each on its own streams: one
    /// thread or two give the same scenes.
    #[test]
    fn the_scenes_do_not_depend_on_the_threads() {
        let cfg = paper();
        let on = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("a rayon pool")
                .install(|| {
                    let every = Scenes {
                        crowd_exit: true,
                        gap_fills: true,
                    };
                    Threading::new(&cfg, every).by_crowd
                })
        };
        assert_eq!(on(1), on(2));
    }

    /// A departure from an empty rim leaves as the free law says (the
    /// turn, then out at once or across the nest), avoiding nobody; a
    /// fuller rim holds more departures for long, with more avoidances.
    #[test]
    fn a_fuller_rim_holds_more_departures() {
        let cfg = paper();
        let scenes = Scenes {
            crowd_exit: true,
            ..Scenes::default()
        };
        let t = Threading::new(&cfg, scenes);
        let laws = crate::geometry::TravelLaws::new(&cfg);
        // Out at once after the turn (`exit_rim`'s tick 0), or the turn
        // and a crossing.
        let outwards = laws.exit_rim.p[0];
        let free_ticks = outwards * laws.turn_out.mean()
            + (1.0 - outwards) * (laws.turn_in.mean() + laws.crossing.mean());
        let mean = |e: &CrowdExit| e.quantiles_s.iter().sum::<f64>() / EXIT_QUANTILES as f64;
        let over = |e: &CrowdExit, s: f64| {
            e.quantiles_s.iter().filter(|&&q| q > s).count() as f64 / EXIT_QUANTILES as f64
        };
        let empty = t.at(0.0).exit;
        assert_eq!(empty.avoidances, 0.0);
        // The same free law, the scene's run to the ring and the model's
        // chords rounded to ticks (32 quantiles of 256 runs).
        let free_s = free_ticks * cfg.control_period;
        assert!((mean(&empty) - free_s).abs() < 1.5, "{empty:?} {free_s}");
        assert_eq!(over(&empty, 40.0), 0.0, "{empty:?}");
        let (few, many) = (t.at(3.0).exit, t.at(12.0).exit);
        assert!(
            over(&many, 40.0) > over(&few, 40.0) + 0.05,
            "{few:?} {many:?}"
        );
        assert!(many.avoidances > few.avoidances + 0.5, "{few:?} {many:?}");
        let q = many.quantiles_s;
        assert!(q.windows(2).all(|w| w[0] <= w[1]), "{q:?}");
    }
}
