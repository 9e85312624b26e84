//! The rate equations, integrated on the control-tick grid.
//!
//! Per tick `k` (t_k = k dt), in the kernel's order of events within an
//! instant: what happened during (t_{k-1}, t_k] (costs, avoidances,
//! arrivals, credits), then the decisions at t_k, then the T3 window.
//!
//! Waiting robots are kept per class (`classes`) and by how long they have
//! waited (a T1 delay line); robots on a trip are kept as the history of
//! departures, and each departure is pushed forward through the trip
//! kernels (`trip`). That is the distributed-delay form of the rate
//! equations (docs/model.md §13); the scheme is exact for the delay part
//! and first order in dt for the couplings through F, N_w and m.

use crate::classes::{artm_transfer, Classes};
use crate::dephase;
use crate::encounter::{side_step_cycle, Encounters};
use crate::future::Future;
use crate::geometry::TravelLaws;
use crate::harvest::{self, Traffic};
use crate::steady::Steady;
use crate::threading::ReturnLag;
use crate::trip::{Start, TripKernels, TripLegs};
use kernel::allocation::{artm_activity, p_sigmoid, p_threshold, rtsm_theta_real, stimulus};
use kernel::world::State;
use kernel::{Config, PolicyKind};

/// What to keep of a solution.
#[derive(Clone, Copy, Debug)]
pub struct Options {
    /// Keep the curves every `stride` ticks (10: once per second).
    pub stride: u64,
    /// Correct the sighting rate for items harvested near the nest
    /// (`harvest`); off, items are taken as uniform.
    pub depletion: bool,
    /// The crowd on the rim: arrivals side-step past it
    /// (`encounter::Encounters::per_arrival`) or are trapped in it until a
    /// neighbour leaves, and leaving robots are sent back across the nest;
    /// off, legs are straight lines and nobody is trapped.
    pub congestion: bool,
    /// Average each decision over F's spread (the trips' success lottery,
    /// see `v_f`) instead of taking F at its mean.
    pub food_spread: bool,
    /// The foot-bot's departures leave through the crowd on the rim by its
    /// exit scenes (`threading::CrowdExit`, docs/model.md 13.2 "Leaving
    /// through the crowd"), the finite version's at the crowd each leaves;
    /// off, by the reflecting rim. Off by default: on the design it trades
    /// trip success and V_f for E_e and m_v (13.6).
    pub crowd_exit: bool,
    /// The foot-bot's returns by the gap they left through may find their
    /// spot taken by one of the arrivals while they were away
    /// (`threading::ReturnLag`, docs/model.md 13.2 "The gap meanwhile");
    /// off, the spot is always free. Off by default, under trial (13.6).
    pub gap_fills: bool,
    /// The finite version's departures with an item in view race the
    /// earlier departures making for it one by one (`finite`'s chases,
    /// docs/model.md 13.2 "Chases"); off, by the same-tick race and the
    /// Poisson stream of takers. The rate equations keep the latter.
    pub chases: bool,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            stride: 10,
            depletion: true,
            congestion: true,
            food_spread: false,
            crowd_exit: false,
            gap_fills: false,
            chases: false,
        }
    }
}

/// The quantities that depend on the traffic the solution predicts, and
/// so are solved for self-consistently.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Feedback {
    /// The traffic that shapes the items' layout (`harvest`).
    pub traffic: Traffic,
    /// Robots standing at the rim (Wait and Deposit): the crowd that
    /// delays arrivals and sends leaving robots back; and the arrivals
    /// trapped in its pockets.
    pub standing: f64,
    pub trapped: f64,
    /// The arrivals that get in at the rim while a robot that comes back
    /// by its own gap is away (the mean of a Poisson count): one of them
    /// may have taken its spot by then (`threading::ReturnLag`).
    pub own_gap_lag: f64,
}

/// Fixed-point iterations for the self-consistent sighting rate, and the
/// relative change at which they stop.
const MAX_ITERATIONS: usize = 50;
const TOLERANCE: f64 = 1e-3;

/// The derived rates, for the record (docs/model.md §13 derives each).
#[derive(Clone, Debug, serde::Serialize)]
pub struct Rates {
    /// Sighting rate of a roaming searcher (1/s), and the mean rate over
    /// the first minute out of the nest (self-consistent with the harvest
    /// near the nest).
    pub find_rate_uniform: f64,
    pub find_rate: f64,
    /// Mean sighting rate on the second leg, after the first wall (1/s).
    pub find_rate_second_leg: f64,
    /// Mean side-stepping of an arrival that slides past the crowd on the
    /// rim (s), self-consistent.
    pub arrival_delay_s: f64,
    /// Share of the deliveries that come home by the gap they left
    /// through (docs/model.md §13.2), and the share of those held at the
    /// rim, the gap having changed while they were away
    /// (`threading::ReturnLag`; the contact robot's never).
    pub own_gap_share: f64,
    pub own_gap_held: f64,
    /// Share of arrivals at the rim trapped there (own-gap returns
    /// included), and their mean stay (s), in the steady state (`steady`).
    pub trapped_share: f64,
    pub trap_s: f64,
    /// Fixed-point iterations it took.
    pub iterations: usize,
    /// Chance that a trip brings an item home.
    pub trip_success: f64,
    /// Captures per trip whose item another robot takes first
    /// (`competition`); the share of trips from the rim with an item in
    /// view at the start, and the chance such a capture is lost, and that
    /// a roaming searcher's is.
    pub losses_per_trip: f64,
    pub in_view_share: f64,
    pub in_view_lost: f64,
    pub roaming_lost: f64,
    /// The chance that two robots leaving the rim in one tick, both with
    /// an item in view, make for the same one; and the chance that a
    /// departure from the rim with an item in view loses it to a robot
    /// that left in its tick, averaged over the mission's departures
    /// (`competition`).
    pub same_target: f64,
    pub same_tick_lost: f64,
    /// Mean trip, departure to Wait (s), the hold of the trapped at the
    /// rim included (at the steady state).
    pub mean_trip_s: f64,
    /// Seconds the swarm takes to consume one item while it waits for F to
    /// drain to F_d: what one item more or less shifts a run's clock by
    /// (`dephase`).
    pub item_drain_s: f64,
    /// Mean legs (s).
    pub exit_rim_s: f64,
    pub exit_start_s: f64,
    pub delivery_s: f64,
    pub homing_s: f64,
    /// Encounter rate of a pair of mobile robots (1/s).
    pub mobile_pair_rate: f64,
}

/// The model's curves, at `times`.
#[derive(Clone, Debug)]
pub struct Solution {
    pub times: Vec<f64>,
    /// The ensemble's expected robots in each state, indexed like
    /// `State::ALL`: the in-phase curves averaged over the runs' clock
    /// spread (`dephase`).
    pub occupancy: [Vec<f64>; 6],
    pub food: Vec<f64>,
    pub m_v: Vec<f64>,
    /// The curves of the rate equations themselves: one run's course,
    /// with its clock at the mean (a relaxation cycle where the runs
    /// cycle).
    pub occupancy_in_phase: [Vec<f64>; 6],
    pub food_in_phase: Vec<f64>,
    /// Standard deviation of a run's clock around the curves' (s).
    pub clock_sd: Vec<f64>,
    /// Eq. 9 over every tick of the mission by the equations' own closure,
    /// E|F_d - F| with F spread around the in-phase curve by the trips'
    /// success lottery (docs/model.md §13.4; the model's V_f prediction is
    /// its finite version's, `validation`).
    pub v_f: f64,
    /// Eq. 10 and eq. 11 at the end.
    pub e_e: f64,
    pub m_v_final: f64,
    pub rates: Rates,
    /// The self-consistent sighting rate and rim delay this solution used.
    pub feedback: Feedback,
    /// The steady state they are consistent with (`steady`).
    pub steady: Steady,
    /// The options it was solved with.
    pub options: Options,
    /// The rim's encounters it was solved with (the foot-bot's hold the
    /// threading scenes), for the finite version to share.
    pub encounters: Encounters,
}

/// The quantities the equations read back from the departures so far,
/// as channels of one [`Future`].
const CHANNELS: usize = 7;
/// Reaching the rim with an item at a point of the crowd (not by the gap
/// the robot left through), and empty-handed.
const LOADED_AT_RIM: usize = 0;
const EMPTY_AT_RIM: usize = 1;
const SEARCHING: usize = 2;
/// Search, Capture, Delivery, Return on their legs: the robots that move
/// and avoid.
const MOBILE: usize = 3;
/// Searchers still crossing the nest on their way out.
const EXITING: usize = 4;
/// Searchers whose T2 ends inside the nest: in at once, no rim.
const EMPTY_INSIDE: usize = 5;
/// Reaching the rim with an item by the gap the robot left through: the
/// crowd neither traps nor blocks it (docs/model.md §13.2).
const LOADED_OWN_GAP: usize = 6;

/// A trip's kernels as [`Future`] channels.
fn packed(k: &TripKernels) -> Vec<[f64; CHANNELS]> {
    (0..k.len())
        .map(|a| {
            let mut row = [0.0; CHANNELS];
            row[LOADED_AT_RIM] = k.loaded_at_rim[a] - k.loaded_own_gap[a];
            row[LOADED_OWN_GAP] = k.loaded_own_gap[a];
            row[EMPTY_AT_RIM] = k.empty_at_rim[a];
            row[EMPTY_INSIDE] = k.empty_inside[a];
            row[SEARCHING] = k.occupancy[State::Search.index()][a];
            row[EXITING] = k.exiting[a];
            row[MOBILE] = State::ALL
                .iter()
                .filter(|s| s.is_mobile())
                .map(|s| k.occupancy[s.index()][a])
                .sum();
            row
        })
        .collect()
}

/// Departures of one tick, by where they leave from.
#[derive(Clone, Copy, Default)]
struct Departures {
    rim: f64,
    start: f64,
}

/// The Wait pool, per class.
struct WaitPool {
    /// Robots that arrived within the last T1, by tick of arrival mod T1.
    young: Vec<Vec<f64>>,
    /// Robots that have waited more than T1 and draw at every tick.
    old: Vec<f64>,
    /// Robots that have never left (their first trip starts on the lattice).
    start: Vec<f64>,
    /// Robots away on a trip (their class mix, for the robots coming back).
    away: Vec<f64>,
}

impl WaitPool {
    /// Applies the class transfer `m` (per theta, within each n) to every pool.
    fn transfer(&mut self, classes: &Classes, m: &[Vec<f64>]) {
        let g = classes.theta.len();
        let apply = |v: &mut Vec<f64>| {
            let mut out = vec![0.0; v.len()];
            for block in 0..v.len() / g {
                for from in 0..g {
                    let x = v[block * g + from];
                    if x == 0.0 {
                        continue;
                    }
                    for (to, w) in m[from].iter().enumerate() {
                        out[block * g + to] += x * w;
                    }
                }
            }
            *v = out;
        };
        self.young.iter_mut().for_each(apply);
        apply(&mut self.old);
        apply(&mut self.start);
        apply(&mut self.away);
    }
}

/// Solves the model for `policy` on `cfg`. The sighting rate and the
/// delay at the rim depend on the traffic the solution itself predicts
/// (`harvest`, `encounter`), so the equations are solved again with the
/// updated values until they stop changing (a damped fixed point).
pub fn solve(cfg: &Config, policy: PolicyKind, opts: Options) -> Solution {
    let laws = TravelLaws::new(cfg);
    let scenes = crate::threading::Scenes {
        crowd_exit: opts.crowd_exit,
        gap_fills: opts.gap_fills,
    };
    let enc = Encounters::with_scenes(cfg, &laws, scenes);
    let dt = cfg.control_period;
    let mut fb = Feedback::default();
    let mut iterations = 0;
    let mut steady = Steady::default();
    while iterations < MAX_ITERATIONS {
        iterations += 1;
        let legs = TripLegs::new(cfg, &laws, &enc, fb);
        steady = Steady::new(cfg, &enc, &TripKernels::new(&legs, Start::Rim));
        let mut next = fb;
        if opts.depletion {
            let outward = steady.departures * (legs.exit_rim.mean() * dt + legs.search.outward_s);
            // (the exit includes the crossings back from a crowded rim)
            next.traffic = Traffic {
                departures: steady.departures,
                roaming: (steady.searching - outward).max(0.0),
            };
        }
        if opts.congestion {
            next.standing = steady.standing;
            next.trapped = steady.trapped;
            next.own_gap_lag = steady.own_gap_lag;
        }
        let change = ((next.traffic.departures - fb.traffic.departures)
            / steady.departures.max(1e-9))
        .abs()
        .max((next.traffic.roaming - fb.traffic.roaming).abs() / steady.searching.max(1e-9))
        .max((next.standing - fb.standing).abs() / cfg.n_robots as f64);
        // Damped: traffic responds strongly to both, and the plain map can cycle.
        let mix = |a: f64, b: f64| 0.5 * (a + b);
        fb = Feedback {
            traffic: Traffic {
                departures: mix(fb.traffic.departures, next.traffic.departures),
                roaming: mix(fb.traffic.roaming, next.traffic.roaming),
            },
            standing: mix(fb.standing, next.standing),
            trapped: mix(fb.trapped, next.trapped),
            own_gap_lag: mix(fb.own_gap_lag, next.own_gap_lag),
        };
        if change <= TOLERANCE {
            break;
        }
    }
    let mut sol = integrate(cfg, policy, opts, (&laws, &enc), fb);
    sol.rates.iterations = iterations;
    // A trapped robot waits for one of the two beside it to leave, each at
    // rate D / N_w.
    sol.rates.trap_s = steady.waiting / (2.0 * steady.departures).max(1e-12);
    // The trip kernels leave the trapped robots to the solver; a held
    // robot is still on its trip (Delivery until it deposits), and by
    // Little's law the hold per trip is the trapped robots over D.
    sol.rates.mean_trip_s += steady.trapped / steady.departures.max(1e-12);
    sol.steady = steady;
    sol
}

/// One pass of the equations with a given sighting rate (1/s).
fn integrate(
    cfg: &Config,
    policy: PolicyKind,
    opts: Options,
    (laws, enc): (&TravelLaws, &Encounters),
    fb: Feedback,
) -> Solution {
    let dt = cfg.control_period;
    let n_total = cfg.n_robots as f64;
    let steps = cfg.mission_steps as usize;
    let stride = opts.stride.max(1) as usize;
    let legs = TripLegs::new(cfg, laws, enc, fb);
    let from_rim = TripKernels::new(&legs, Start::Rim);
    let from_start = TripKernels::new(&legs, Start::Lattice);
    // Robots that leave the rim in one tick race from the same start for
    // the items nearest in view of several of them (`competition`).
    let same_tick = legs.same_target() * legs.in_view.chance();
    let lost_in_tick = TripKernels::lost_in_same_tick(&legs);

    let classes = match policy {
        PolicyKind::Artm => Classes::artm(cfg.n_min, cfg.n_max, &cfg.artm),
        PolicyKind::Frtm => Classes::fixed(cfg.n_min, cfg.n_max, cfg.frtm.theta),
        PolicyKind::Rtsm => Classes::fixed(cfg.n_min, cfg.n_max, f64::NAN),
    };
    let theta0 = match policy {
        PolicyKind::Artm => cfg.artm.theta0,
        PolicyKind::Frtm => cfg.frtm.theta,
        PolicyKind::Rtsm => 0.0,
    };
    let t1 = cfg.t1_steps as usize;
    let mut pool = WaitPool {
        young: vec![vec![0.0; classes.len()]; t1],
        old: vec![0.0; classes.len()],
        start: classes
            .initial_shares(theta0)
            .into_iter()
            .map(|s| s * n_total)
            .collect(),
        away: vec![0.0; classes.len()],
    };

    // What departures so far imply for every later tick.
    let horizon = steps + from_rim.len().max(from_start.len()).max(lost_in_tick.len()) + 1;
    let mut future = Future::<CHANNELS>::new(horizon);
    let outputs = steps / stride;
    let mut trip_occupancy: [Vec<f64>; 6] = Default::default();
    trip_occupancy
        .iter_mut()
        .for_each(|o| *o = vec![0.0; outputs + 1]);

    let own_gap: f64 = from_rim.loaded_own_gap.iter().sum();
    let loaded: f64 = from_rim.loaded_at_rim.iter().sum();
    let at_rim = loaded + from_rim.empty_at_rim.iter().sum::<f64>();
    let own_gap_lag = ReturnLag::Poisson(fb.own_gap_lag);
    let own_gap_held = enc.own_gap_held_share(fb.standing, fb.trapped, own_gap_lag);
    let mut sol = Solution {
        times: Vec::with_capacity(outputs),
        occupancy: Default::default(),
        food: Vec::with_capacity(outputs),
        m_v: Vec::with_capacity(outputs),
        occupancy_in_phase: Default::default(),
        food_in_phase: Vec::new(),
        clock_sd: Vec::new(),
        v_f: 0.0,
        e_e: 0.0,
        m_v_final: 0.0,
        feedback: fb,
        steady: Steady::default(),
        options: opts,
        encounters: enc.clone(),
        rates: Rates {
            find_rate_uniform: harvest::uniform_rate(cfg, laws),
            find_rate: legs.search.mean_rate(60.0, dt),
            find_rate_second_leg: legs.search.second_leg_rate,
            arrival_delay_s: enc.sliding_s(fb.standing, fb.trapped, side_step_cycle(cfg)),
            own_gap_share: own_gap / loaded.max(1e-12),
            own_gap_held,
            trapped_share: if enc.gap_fills() {
                (enc.trapped_share(fb.standing, fb.trapped) * (at_rim - own_gap)
                    + own_gap_held * own_gap)
                    / at_rim.max(1e-12)
            } else {
                enc.trapped_share(fb.standing, fb.trapped) * (1.0 - own_gap / at_rim.max(1e-12))
            },
            trap_s: 0.0,
            iterations: 1,
            trip_success: from_rim.success(),
            losses_per_trip: from_rim.losses,
            in_view_share: legs.in_view.chance(),
            in_view_lost: legs
                .in_view
                .outcomes
                .iter()
                .map(|o| o.p * o.contest.lost)
                .sum::<f64>()
                / legs.in_view.chance().max(1e-12),
            roaming_lost: legs.roaming_contest.0.lost,
            same_target: legs.same_target(),
            same_tick_lost: 0.0,
            mean_trip_s: from_rim.mean_length() * dt,
            item_drain_s: 0.0,
            exit_rim_s: legs.exit_rim.mean() * dt,
            exit_start_s: laws.exit_start.mean() * dt,
            delivery_s: legs.delivery.mean() * dt,
            homing_s: legs.homing.mean() * dt,
            mobile_pair_rate: enc.mobile_pair,
        },
    };

    let (mobile_rim, mobile_start) = (packed(&from_rim), packed(&from_start));
    let mobile_lost = packed(&lost_in_tick);
    // Departures from the rim, and their expected same-tick losses.
    let (mut rim_departures, mut lost_in_ticks) = (0.0, 0.0);
    let mut food = cfg.initial_food;
    let mut n_wait = n_total;
    let mut last = Departures::default();
    let (mut m_window, mut unreported, mut avoidances, mut credited) = (0.0, 0.0, 0.0, 0.0);
    let mut deviation = 0.0;
    let trip_ticks = from_rim.mean_length().round() as usize;
    let (mut recent, mut credits) = (0.0, vec![0.0; steps + 1]);
    let nodes = crate::noise::normal_nodes(16, 4.0);
    // Each credit ends a trip that brought an item with chance s.
    let (success, mut credit_variance) = (from_rim.success(), 0.0);
    let mut variance_at = Vec::with_capacity(outputs);
    // The rim: arrivals trapped there (with and without an item), and the
    // robots depositing, by tick of arrival mod the deposit time.
    let (mut trapped_loaded, mut trapped_empty) = (0.0, 0.0);
    let mut depositing = vec![0.0; legs.deposit.max(1)];
    // The arrivals that got in at the rim over the last own-gap trip (its
    // mean length in ticks): those an own-gap return finds in its gap's
    // place, in expectation (`threading::ReturnLag`).
    let own_gap_ticks = from_rim.own_gap_length().round() as usize;
    let mut got_in = vec![0.0; own_gap_ticks.max(1)];
    let mut got_in_window = 0.0f64;

    for k in 1..=steps {
        // (t_{k-1}, t_k]: costs, avoidances, arrivals, credits.
        let (before, now_) = (future.at(k - 1), future.at(k));
        // The crowd on the rim: robots back from a trip, waiting or
        // depositing (those still on the start lattice stand inside).
        let lattice: f64 = pool.start.iter().sum();
        let waiting_on_rim = (n_wait - lattice).max(0.0);
        let standing = waiting_on_rim + depositing.iter().sum::<f64>();
        let trapped = trapped_loaded + trapped_empty;
        let lag = ReturnLag::Poisson(got_in_window.max(0.0));
        let contacts = (
            now_[LOADED_AT_RIM] + now_[EMPTY_AT_RIM],
            &[(now_[LOADED_OWN_GAP], lag)][..],
        );
        let avoid = dt * enc.rate(before[MOBILE], before[SEARCHING], before[EXITING], standing)
            + enc.at_nest((last.rim, last.start), contacts, standing, trapped)
            + dt * enc.trapped_rate(standing) * trapped;

        // The rim traps a share of the arrivals; a trapped robot is freed
        // when one of the two waiting robots beside it leaves, each at the
        // waiting robots' rate of leaving (last tick's departures from the
        // rim over the robots that waited there).
        let p_trap = if opts.congestion {
            enc.trapped_share(standing, trapped)
        } else {
            0.0
        };
        let freed = if last.rim > 0.0 {
            (2.0 * last.rim / (waiting_on_rim + last.rim)).min(1.0)
        } else {
            0.0
        };
        // An arrival by its own gap is never trapped by the contact robot's
        // crowd; the foot-bot's is, less often (`threading`).
        let p_own = if opts.congestion {
            enc.own_gap_held_share(standing, trapped, lag)
        } else {
            0.0
        };
        let (free_loaded, free_empty) = (trapped_loaded * freed, trapped_empty * freed);
        trapped_loaded += p_trap * now_[LOADED_AT_RIM] + p_own * now_[LOADED_OWN_GAP] - free_loaded;
        trapped_empty += p_trap * now_[EMPTY_AT_RIM] - free_empty;
        let to_deposit = (1.0 - p_trap) * now_[LOADED_AT_RIM]
            + free_loaded
            + (1.0 - p_own) * now_[LOADED_OWN_GAP];
        let empty_home = (1.0 - p_trap) * now_[EMPTY_AT_RIM] + free_empty + now_[EMPTY_INSIDE];
        // A robot that reached the nest at t_k is credited deposit_time later.
        let credit = if legs.deposit == 0 {
            to_deposit
        } else {
            let slot = k % legs.deposit;
            std::mem::replace(&mut depositing[slot], to_deposit)
        };
        let arriving = to_deposit + empty_home;
        if own_gap_ticks > 0 {
            let slot = k % own_gap_ticks;
            // An own-gap return fills the gap it left; the crowd changes
            // by the others (and the freed), as the chain's steps change it.
            let rim_in = (1.0 - p_trap) * (now_[LOADED_AT_RIM] + now_[EMPTY_AT_RIM])
                + free_loaded
                + free_empty;
            got_in_window += rim_in - std::mem::replace(&mut got_in[slot], rim_in);
        }

        let active = n_total - n_wait;
        food -= (cfg.robot_cost_per_step * active + cfg.swarm_cost_per_step) / cfg.food_energy;
        food -= avoid * cfg.avoidance_cost / cfg.food_energy;
        food += credit;
        credited += credit;
        credit_variance += credit * (1.0 - success);
        avoidances += avoid;
        // Arriving robots report what the robots out there carry, pro rata.
        unreported += avoid;
        let out = (before[MOBILE] + trapped).max(arriving);
        if out > 0.0 {
            let reported = unreported * (arriving / out);
            m_window += reported;
            unreported -= reported;
        }

        // Robots back in Wait, in the class mix of those away.
        let back = credit + empty_home;
        let away: f64 = pool.away.iter().sum();
        let slot = if t1 > 0 { k % t1 } else { 0 };
        for c in 0..classes.len() {
            let inflow = if away > 0.0 {
                back * pool.away[c] / away
            } else {
                0.0
            };
            pool.away[c] -= inflow;
            if t1 > 0 {
                // The robots that arrived T1 ago may now draw.
                pool.old[c] += pool.young[slot][c];
                pool.young[slot][c] = inflow;
            } else {
                pool.old[c] += inflow;
            }
        }
        n_wait += back;

        // Decisions at t_k (the robots still on the lattice have waited
        // since t = 0, so they draw from the first tick after T1).
        credits[k] = credit;
        recent += credit - credits[k.saturating_sub(trip_ticks)];
        let spread = (recent.max(0.0) * (1.0 - success)).sqrt();
        let s = stimulus(cfg.desired_food, food);
        let stimuli: Vec<(f64, f64)> = if opts.food_spread {
            nodes
                .iter()
                .map(|(z, w)| (s + spread * z, *w))
                .filter(|(s, _)| *s > 0.0)
                .collect()
        } else if s > 0.0 && food <= cfg.buffer_food {
            vec![(s, 1.0)]
        } else {
            Vec::new()
        };
        let mut now = Departures::default();
        let pool_before: f64 = pool.old.iter().sum();
        if !stimuli.is_empty() {
            let rtsm_theta = rtsm_theta_real(n_total, n_wait, cfg.arena_side, m_window);
            let first_trip_open = k > t1;
            for c in 0..classes.len() {
                let (n, theta) = classes.of(c);
                if pool.old[c] == 0.0 && (pool.start[c] == 0.0 || !first_trip_open) {
                    continue;
                }
                let p: f64 = stimuli
                    .iter()
                    .map(|&(s, w)| {
                        w * match policy {
                            PolicyKind::Rtsm => p_sigmoid(s, rtsm_theta, n),
                            PolicyKind::Artm | PolicyKind::Frtm => p_threshold(s, theta, n),
                        }
                    })
                    .sum();
                let rim = pool.old[c] * p;
                pool.old[c] -= rim;
                let start = if first_trip_open {
                    pool.start[c] * p
                } else {
                    0.0
                };
                pool.start[c] -= start;
                pool.away[c] += rim + start;
                now.rim += rim;
                now.start += start;
            }
        }
        n_wait -= now.rim + now.start;
        // A robot that leaves the rim has pool - 1 others beside it, of
        // which (D - p) leave with it in expectation (D = now.rim, p = D /
        // pool its own chance); each makes for its item with `same_tick`.
        let rivals = now.rim * (1.0 - 1.0 / pool_before.max(1.0));
        let win = crate::competition::same_tick_win_poisson(rivals * same_tick);
        rim_departures += now.rim;
        lost_in_ticks += now.rim * (1.0 - win);
        for (kernels, moving, w) in [
            (&from_rim, &mobile_rim, now.rim * win),
            (&lost_in_tick, &mobile_lost, now.rim * (1.0 - win)),
            (&from_start, &mobile_start, now.start),
        ] {
            if w == 0.0 {
                continue;
            }
            future.push(k, w, moving);
            // Wait and Deposit are the solver's (the rim decides when a trip
            // reaches them).
            for s in State::ALL.into_iter().filter(|s| s.is_mobile()) {
                let occ = &kernels.occupancy[s.index()];
                let first = (stride - k % stride) % stride;
                for a in (first..occ.len()).step_by(stride) {
                    let j = (k + a) / stride;
                    if j <= outputs {
                        trip_occupancy[s.index()][j] += w * occ[a];
                    }
                }
            }
        }
        last = now;

        // The T3 window closes after the decisions of its instant.
        if cfg.t3_steps > 0 && (k as u64).is_multiple_of(cfg.t3_steps) {
            m_window = 0.0;
            if policy == PolicyKind::Artm {
                let a = artm_activity(cfg.desired_food, food);
                let m = artm_transfer(&cfg.artm, &classes.theta, a);
                pool.transfer(&classes, &m);
            }
        }

        // Eq. 9. A run's F is the curve plus the noise of the trips'
        // success lottery: the swarm corrects F no faster than one trip, so
        // Var F ~ (1 - s) x the items credited within the last mean trip.
        deviation += mean_abs_normal(cfg.desired_food - food, spread);
        if k % stride == 0 {
            let j = k / stride;
            trip_occupancy[State::Delivery.index()][j] += trapped_loaded;
            trip_occupancy[State::Return.index()][j] += trapped_empty;
            trip_occupancy[State::Deposit.index()][j] += depositing.iter().sum::<f64>();
            sol.times.push(cfg.tick_time(k as u64));
            sol.food.push(food);
            sol.m_v.push(avoidances / n_total);
            sol.occupancy[State::Wait.index()].push(n_wait);
            variance_at.push(credit_variance);
        }
    }

    for s in State::ALL.into_iter().filter(|s| *s != State::Wait) {
        sol.occupancy[s.index()] = trip_occupancy[s.index()][1..=outputs].to_vec();
    }
    sol.v_f = deviation / steps as f64;
    sol.rates.same_tick_lost = lost_in_ticks / rim_departures.max(1e-12);
    sol.m_v_final = avoidances / n_total;

    // From one run's course to the ensemble's mean (`dephase`).
    sol.rates.item_drain_s = item_drain_s(cfg, &sol);
    sol.clock_sd = dephase::clock_spread(&variance_at, sol.rates.item_drain_s);
    let [wait, search, capture, delivery, ret, deposit, food_mean, m_v_mean] =
        dephase::ensemble_means(
            &sol.times,
            [
                &sol.occupancy[0][..],
                &sol.occupancy[1],
                &sol.occupancy[2],
                &sol.occupancy[3],
                &sol.occupancy[4],
                &sol.occupancy[5],
                &sol.food,
                &sol.m_v,
            ],
            &sol.clock_sd,
        );
    let occupancy = [wait, search, capture, delivery, ret, deposit];
    sol.occupancy_in_phase = std::mem::replace(&mut sol.occupancy, occupancy);
    sol.food_in_phase = std::mem::replace(&mut sol.food, food_mean);
    sol.m_v = m_v_mean;
    // Eq. 10 of the ensemble: its mean F at the end over the items credited.
    let food_end = sol.food.last().copied().unwrap_or(food);
    sol.e_e = if credited > 0.0 {
        food_end / credited
    } else {
        0.0
    };
    sol
}

/// Seconds per item consumed while the swarm waits for F to fall to F_d:
/// the swarm's cost plus that of the robots still out, averaged over the
/// outputs where F is within one item of F_d or above (all robots waiting
/// if there are none). Within an item, not above F_d: a curve that settles
/// just below F_d is in its drain phase all the same, and the drain must
/// not jump as the curve crosses F_d by a hair.
fn item_drain_s(cfg: &Config, sol: &Solution) -> f64 {
    let n_total = cfg.n_robots as f64;
    let draining: Vec<f64> = sol
        .food
        .iter()
        .zip(&sol.occupancy[State::Wait.index()])
        .filter(|(f, _)| **f >= cfg.desired_food - 1.0)
        .map(|(_, w)| n_total - w)
        .collect();
    let out = if draining.is_empty() {
        0.0
    } else {
        draining.iter().sum::<f64>() / draining.len() as f64
    };
    let per_tick = cfg.swarm_cost_per_step + cfg.robot_cost_per_step * out;
    cfg.food_energy / per_tick * cfg.control_period
}

/// E|Y| for Y ~ N(mean, sd^2) (the folded normal's mean).
fn mean_abs_normal(mean: f64, sd: f64) -> f64 {
    if sd <= 0.0 {
        return mean.abs();
    }
    let z = mean / sd;
    let phi = (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt();
    sd * 2.0 * phi + mean * (1.0 - 2.0 * normal_cdf(-z))
}

/// Standard normal CDF, from statrs.
fn normal_cdf(x: f64) -> f64 {
    use statrs::distribution::{ContinuousCDF, Normal};
    Normal::standard().cdf(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn folded_normal_mean() {
        assert!((mean_abs_normal(0.0, 1.0) - (2.0 / std::f64::consts::PI).sqrt()).abs() < 1e-12);
        assert_eq!(mean_abs_normal(-3.0, 0.0), 3.0);
        // Far from 0 the fold does not matter.
        assert!((mean_abs_normal(10.0, 1.0) - 10.0).abs() < 1e-12);
    }

    #[test]
    fn robots_are_conserved() {
        for policy in PolicyKind::ALL {
            let sol = solve(&Config::default(), policy, Options::default());
            for curves in [&sol.occupancy, &sol.occupancy_in_phase] {
                for j in 0..sol.times.len() {
                    let total: f64 = curves.iter().map(|o| o[j]).sum();
                    assert!(
                        (total - 15.0).abs() < 1e-6,
                        "{policy} t = {}: {total}",
                        sol.times[j]
                    );
                }
            }
        }
    }
}
