//! One foraging trip as a function of its age: where a robot that left the
//! nest `a` ticks ago is, in law.
//!
//! Nothing on a trip depends on the robot's threshold or exponent, so one
//! set of kernels serves every robot. A trip is Fig. 1's chain of legs:
//! leave the nest (`exit` law), search with a constant per-tick chance of
//! sighting an item until T2 from the start, capture, deliver (`delivery`
//! law), deposit (`deposit_time`), back in Wait; or, at T2, return empty
//! (`homing` law) to Wait.

use crate::competition::{Contest, ViewField};
use crate::encounter::{reflection_turn_s, side_step_cycle, Encounters};
use crate::geometry::{arrival_depth, TickPmf, TravelLaws};
use crate::harvest::{InView, Layout, Outcome, SearchHazard};
use crate::solver::Feedback;
use crate::threading::ReturnLag;
use kernel::world::State;
use kernel::Config;

/// The parameters of one trip, in ticks and per tick.
#[derive(Clone, Debug)]
pub struct TripLegs {
    /// Leaving the nest from the rim, and on a robot's first trip from the
    /// start lattice.
    pub exit_rim: TickPmf,
    pub exit_start: TickPmf,
    /// Chance of a sighting in each tick out of the nest.
    pub search: SearchHazard,
    /// An item already in view as a trip from the rim starts: captured and
    /// delivered at once, no search (outcomes in ticks, `harvest::InView`).
    pub in_view: InView,
    /// The chance that a sighting in tick `tau` out (`own_gap[tau - 1]`)
    /// is on the outward leg and brings the robot home inside the gap it
    /// left through (`own_gap_by_tick`); past the end, 0. And the same
    /// chance for the deliveries of `in_view`.
    pub own_gap: Vec<f64>,
    pub in_view_own_gap: f64,
    /// T2 in ticks.
    pub timeout: usize,
    pub capture: usize,
    /// The race for the item of a capture begun by a sighting in tick
    /// `tau` out (`contests[tau - 1]`; past the end, the roaming
    /// searchers' `roaming_contest`), with its loss time in ticks
    /// (`competition`).
    pub contests: Vec<(Contest, usize)>,
    pub roaming_contest: (Contest, usize),
    /// The items two robots standing on the rim can see, and from them
    /// (sampled once, when first asked: the steady state's iterations never
    /// ask) the chance that two robots leaving the rim in one tick, each
    /// with an item in view, make for the same one
    /// (`competition::ViewField`); and the in-view captures' lengths
    /// ((ticks, chance)) that a same-tick race's loss time is read from.
    pub view_field: ViewField,
    same_target: std::sync::OnceLock<f64>,
    beside_a_target: std::sync::OnceLock<(f64, f64)>,
    pub in_view_captures: Vec<(usize, f64)>,
    pub delivery: TickPmf,
    pub deposit: usize,
    /// Searchers whose T2 ends inside the nest: they are in at once and
    /// meet no rim (the kernel's Return leg is empty for them).
    pub homing_inside: f64,
    /// The way home of the others, to the rim.
    pub homing: TickPmf,
}

/// Leaving from the rim: robots heading outwards are out at once unless a
/// neighbour blocks them at the start (chance `start_blocked` of all
/// departures, `encounter::rim_start_blocked`; never for the contact robot,
/// whose heading is chosen clear of its neighbours); a blocked one turns
/// (`turn_s`) and leaves again as a fresh departure. Robots heading
/// inwards cross the nest and meet the standing crowd on the far rim,
/// which sends each attempt back across with chance `reflect`
/// (`encounter::rim_reflection`) after a turn of `turn_s`
/// (`encounter::reflection_turn_s`).
fn rim_exit(laws: &TravelLaws, start_blocked: f64, reflect: f64, turn_s: f64, dt: f64) -> TickPmf {
    let outwards = laws.exit_rim.p[0];
    let q = start_blocked.clamp(0.0, outwards.min(1.0 - 1e-9));
    // Each time it is sent back it first turns (the foot-bot: in place).
    let again = laws.crossing.delayed(turn_s, dt);
    let across = laws.crossing.retried(&again, reflect);
    // A departure not blocked at the start turns to its heading
    // (`TravelLaws::turn_out`, `turn_in`), then is out at once, or across.
    let across = laws.turn_in.plus(&across);
    let len = across.p.len().max(laws.turn_out.p.len());
    let mut p = vec![0.0; len];
    for (k, x) in across.p.iter().enumerate() {
        p[k] += x * (1.0 - outwards) / (1.0 - q);
    }
    for (k, x) in laws.turn_out.p.iter().enumerate() {
        p[k] += x * (outwards - q) / (1.0 - q);
    }
    let unblocked = TickPmf { p };
    if q <= 0.0 {
        return unblocked;
    }
    let turn = TickPmf::fixed(0).delayed(turn_s, dt);
    unblocked.retried(&turn, q)
}

/// Midpoints of `n` equal parts of (-pi/2, pi/2).
fn half_turn(n: usize) -> impl Iterator<Item = f64> {
    (0..n).map(move |k| ((k as f64 + 0.5) / n as f64 - 0.5) * std::f64::consts::PI)
}

/// The chance, by tick out, that a searcher sights on its outward leg and
/// comes home inside the gap it left through (docs/model.md §13.2, "Home
/// by the gap it left through"). It crosses the rim at E on a heading at
/// alpha to the outward normal, uniform in +-90 deg (a uniform heading
/// from the rim, straight out or across the nest: a chord meets the circle
/// at the same angle at both ends); at a sighting it is max(0, r - R)
/// along it (r the leg's distance from the centre in `SearchHazard`), and
/// its item lies `capture` ahead of it at a bearing beta from its heading
/// (items enter the camera disc across its front, with density cos(beta)
/// / 2). It carries the item straight to the centre, so it meets the rim
/// at the item's angle, R Delta along the rim from E, and is inside its
/// gap with `Encounters::in_own_gap`.
fn own_gap_by_tick(
    cfg: &Config,
    laws: &TravelLaws,
    enc: &Encounters,
    standing: f64,
    search: &SearchHazard,
) -> Vec<f64> {
    let (radius, v, dt) = (cfg.nest_radius, cfg.robot_speed, cfg.control_period);
    let capture = (cfg.camera_range - cfg.robot_radius - cfg.food_radius).max(0.0);
    let bearings: Vec<(f64, f64)> = if capture > 0.0 {
        let b: Vec<f64> = half_turn(24).collect();
        let total: f64 = b.iter().map(|x| x.cos()).sum();
        b.iter().map(|x| (*x, x.cos() / total)).collect()
    } else {
        vec![(0.0, 1.0)]
    };
    let headings: Vec<f64> = half_turn(48).collect();
    (1..=search.on_leg.len())
        .map(|tau| {
            let on_leg = search.on_leg_at(tau);
            if on_leg == 0.0 {
                return 0.0;
            }
            let r = laws.seeing_radius + v * (tau as f64 - 0.5) * dt;
            let along = (r - radius).max(0.0);
            let mut inside = 0.0;
            for a in &headings {
                for (b, w) in &bearings {
                    let x = radius + along * a.cos() + capture * (a + b).cos();
                    let y = along * a.sin() + capture * (a + b).sin();
                    inside += w * enc.in_own_gap(standing, radius * y.atan2(x));
                }
            }
            on_leg * inside / headings.len() as f64
        })
        .collect()
}

/// The chance that an item in view as a trip starts brings its robot home
/// inside the gap it left: the item uniform over the camera disc around
/// the waiting spot, outside the keep-out circle (`harvest::InView`), home
/// straight to the centre.
fn in_view_own_gap(cfg: &Config, enc: &Encounters, standing: f64) -> f64 {
    let (radius, rc) = (cfg.nest_radius, cfg.camera_range);
    let spot = radius - arrival_depth(cfg);
    let keep = radius + cfg.food_radius;
    let n = 64;
    let (mut inside, mut area) = (0.0, 0.0);
    for i in 0..n {
        let rho = (i as f64 + 0.5) / n as f64 * rc;
        for k in 0..2 * n {
            let phi = (k as f64 + 0.5) / (2 * n) as f64 * std::f64::consts::TAU;
            let (x, y) = (spot + rho * phi.cos(), rho * phi.sin());
            if x.hypot(y) > keep {
                inside += rho * enc.in_own_gap(standing, radius * y.atan2(x));
                area += rho;
            }
        }
    }
    if area > 0.0 {
        inside / area
    } else {
        1.0
    }
}

/// The race for the items that searchers sight (`competition`), by tick
/// out while the outward leg may still be going, and past it. A sighting
/// on the outward leg at distance r from the centre is of an item about
/// r + r_c pi / 4 out (it enters the camera disc across its front, at a
/// bearing beta of density cos(beta) / 2, so E[cos beta] = pi / 4), taken
/// at the layout's rate there; any other sighting is of an item drawn
/// from the whole layout, at its mean take rate. Both need the model's
/// capture time.
fn search_contests(
    cfg: &Config,
    laws: &TravelLaws,
    layout: &Layout,
    search: &SearchHazard,
    capture_s: f64,
) -> (Vec<(Contest, usize)>, (Contest, usize)) {
    let dt = cfg.control_period;
    let with_ticks = |c: Contest| (c, c.lost_after_ticks(dt));
    let roaming = Contest::new(layout.mean_take_rate(), capture_s);
    let ahead = cfg.camera_range * std::f64::consts::FRAC_PI_4;
    let by_tick = (1..=search.on_leg.len())
        .map(|tau| {
            let on = search.on_leg_at(tau);
            let r = laws.seeing_radius + cfg.robot_speed * (tau as f64 - 0.5) * dt;
            let leg = Contest::new(layout.take_rate(r + ahead), capture_s);
            let lost = on * leg.lost + (1.0 - on) * roaming.lost;
            let lost_after_s = if lost > 0.0 {
                (on * leg.lost * leg.lost_after_s
                    + (1.0 - on) * roaming.lost * roaming.lost_after_s)
                    / lost
            } else {
                0.5 * capture_s
            };
            with_ticks(Contest { lost, lost_after_s })
        })
        .collect();
    (by_tick, with_ticks(roaming))
}

/// Outcomes whose capture is delayed by `delay` (independent of the
/// outcome), each race run again for its longer capture, merged by their
/// (capture, delivery) ticks (their races averaged by weight); delays
/// less likely than 1e-12 are dropped and their share given back to the
/// outcome's undelayed capture, so the outcomes keep their total.
fn delay_captures(outcomes: &[Outcome], delay: &TickPmf, dt: f64) -> Vec<Outcome> {
    let delays: Vec<(usize, f64)> = delay
        .p
        .iter()
        .copied()
        .enumerate()
        .filter(|(_, pd)| *pd > 1e-12)
        .collect();
    let longest = delays.last().map_or(0, |d| d.0);
    let captures = outcomes.iter().map(|o| o.capture).max().unwrap_or(0) + longest + 1;
    let deliveries = outcomes.iter().map(|o| o.delivery).max().unwrap_or(0) + 1;
    // (p, p lost, p lost x seconds to the loss, p x take rate, p x the
    // searchers' take rate) by (capture, delivery) ticks, dense: the
    // merge's order is the ticks'.
    let mut merged = vec![[0.0f64; 5]; captures * deliveries];
    let mut add = |o: &Outcome, capture: usize, p: f64| {
        let c = Contest::new(o.take_rate, capture as f64 * dt);
        let m = &mut merged[capture * deliveries + o.delivery];
        m[0] += p;
        m[1] += p * c.lost;
        m[2] += p * c.lost * c.lost_after_s;
        m[3] += p * o.take_rate;
        m[4] += p * o.searcher_rate;
    };
    for o in outcomes {
        let mut kept = 0.0;
        for &(d, pd) in &delays {
            add(o, o.capture + d, o.p * pd);
            kept += pd;
        }
        add(o, o.capture, o.p * (1.0 - kept));
    }
    merged
        .into_iter()
        .enumerate()
        .filter(|(_, m)| m[0] > 0.0)
        .map(|(k, m)| {
            let (capture, delivery) = (k / deliveries, k % deliveries);
            let contest = Contest {
                lost: m[1] / m[0],
                lost_after_s: if m[1] > 0.0 {
                    m[2] / m[1]
                } else {
                    0.5 * capture as f64 * dt
                },
            };
            Outcome {
                capture,
                delivery,
                p: m[0],
                contest,
                lost_after: contest.lost_after_ticks(dt),
                take_rate: m[3] / m[0],
                searcher_rate: m[4] / m[0],
            }
        })
        .collect()
}

/// The law of a duration given that it is not zero ticks.
fn outside(pmf: &TickPmf) -> TickPmf {
    let rest = 1.0 - pmf.p[0];
    if rest <= 0.0 {
        return TickPmf::fixed(0);
    }
    let mut p: Vec<f64> = pmf.p.iter().map(|x| x / rest).collect();
    p[0] = 0.0;
    TickPmf { p }
}

/// Where a trip starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Start {
    Rim,
    Lattice,
}

impl TripLegs {
    /// The legs of `cfg`, with the self-consistent item layout and crowd at
    /// the rim of `fb`, and the rim's encounters `enc` (built once by the
    /// caller: its tables are not free). Every duration is rounded to whole
    /// ticks.
    pub fn new(cfg: &Config, laws: &TravelLaws, enc: &Encounters, fb: Feedback) -> Self {
        let dt = cfg.control_period;
        let ticks = |seconds: f64| (seconds / dt).round().max(0.0) as usize;
        // Getting past the crowd at the rim takes time (the contact robot's
        // side-steps, the foot-bot's threading); the trapped ones are held
        // by the solver. Past the rim, the foot-bot drives on until its
        // ground sensors are in. Deliveries that come home by the gap they
        // left through (the in-view ones, and the share of the searches
        // that sight on the outward leg) take an open gap's time
        // (docs/model.md §13.2); the in-view ones include the depth already.
        let cycle = side_step_cycle(cfg);
        let sliding_s = enc.sliding_s(fb.standing, fb.trapped, cycle);
        let lag = ReturnLag::Poisson(fb.own_gap_lag);
        let own_gap_s = enc.own_gap_sliding_s(fb.standing, fb.trapped, lag, cycle);
        let exit_rim = Self::rim_exit(cfg, laws, enc, fb.standing);
        let layout = Layout::with_exit(cfg, laws, fb.traffic, &exit_rim);
        let mut in_view = InView::new(cfg, &layout);
        let in_view_own_gap = in_view_own_gap(cfg, enc, fb.standing);
        let slide = ticks(in_view_own_gap * own_gap_s + (1.0 - in_view_own_gap) * sliding_s);
        for o in &mut in_view.outcomes {
            o.delivery += slide;
        }
        // Leaving the rim for the item, a robot meets its neighbours and
        // the held robots in front of them: the foot-bot's delay is its
        // capture scenes' (`threading`, docs/model.md 13.2, "Captures
        // through the crowd"); the contact robot meets its neighbour as an
        // outward departure does (`rim_exit`), side-steps and heads for
        // the item again, a geometric number of times.
        let held = match enc.in_view_capture(fb.standing, fb.trapped) {
            Some(d) => TickPmf::from_durations(d.extra_quantiles.iter().map(|q| q.max(0.0)), dt),
            None => {
                let again = TickPmf::fixed(0).delayed(cycle, dt);
                TickPmf::fixed(0).retried(&again, enc.in_view_start_blocked(fb.standing))
            }
        };
        in_view.outcomes = delay_captures(&in_view.outcomes, &held, dt);
        let view_field = if in_view.chance() > 0.0 {
            ViewField::new(cfg, cfg.nest_radius - arrival_depth(cfg), |d| {
                layout.density(d)
            })
        } else {
            ViewField::default()
        };
        let mut by_length = std::collections::BTreeMap::<usize, f64>::new();
        for o in &in_view.outcomes {
            *by_length.entry(o.capture).or_default() += o.p;
        }
        let in_view_captures = by_length.into_iter().collect();
        let search = SearchHazard::with_layout(cfg, laws, &layout);
        let own_gap = own_gap_by_tick(cfg, laws, enc, fb.standing, &search);
        let capture_s = crate::harvest::capture_s(cfg);
        let (contests, roaming_contest) = search_contests(cfg, laws, &layout, &search, capture_s);
        let searching = (cfg.t2_steps as usize).saturating_sub(exit_rim.mean().round() as usize);
        let by_own_gap = search.share(&own_gap, searching.max(1));
        let arrival_delay = (1.0 - by_own_gap) * sliding_s
            + by_own_gap * own_gap_s
            + arrival_depth(cfg) / cfg.robot_speed;
        Self {
            own_gap,
            in_view_own_gap,
            exit_rim,
            exit_start: laws.exit_start.clone(),
            search,
            in_view,
            timeout: cfg.t2_steps as usize,
            capture: ticks(capture_s),
            contests,
            roaming_contest,
            view_field,
            same_target: std::sync::OnceLock::new(),
            beside_a_target: std::sync::OnceLock::new(),
            in_view_captures,
            delivery: laws.delivery.delayed(arrival_delay, dt),
            deposit: ticks(cfg.deposit_time),
            homing_inside: laws.homing.p[0],
            homing: outside(&laws.homing).delayed(arrival_delay, dt),
        }
    }

    /// Leaving the nest from the rim with `standing` robots on it (`exit_rim`;
    /// the item layout reads it too, `Layout::with_exit`): by the
    /// reflecting rim of `rim_exit`, or, with `Options::crowd_exit`, the
    /// foot-bot's through its exit scenes (`threading::CrowdExit`).
    pub fn rim_exit(cfg: &Config, laws: &TravelLaws, enc: &Encounters, standing: f64) -> TickPmf {
        if let Some(exit) = enc.crowd_exit(standing) {
            return TickPmf::from_durations(exit.quantiles_s.into_iter(), cfg.control_period);
        }
        rim_exit(
            laws,
            enc.rim_start_blocked(standing),
            enc.rim_reflection(standing),
            reflection_turn_s(cfg),
            cfg.control_period,
        )
    }

    /// The chance that a sighting in tick `tau >= 1` out brings the robot
    /// home inside the gap it left through.
    pub fn own_gap_at(&self, tau: usize) -> f64 {
        self.own_gap
            .get(tau.saturating_sub(1))
            .copied()
            .unwrap_or(0.0)
    }

    /// The chance that a robot leaving the rim with an item in view wins
    /// the race with `rivals` robots that left in its tick
    /// (`competition::same_tick_win`): each has an item in view, and the
    /// same one, with chance `in_view.chance() x same_target()`.
    pub fn same_tick_win(&self, rivals: usize) -> f64 {
        // Alone in its tick there is no race: q is not sampled.
        if rivals == 0 {
            return 1.0;
        }
        crate::competition::same_tick_win(rivals, self.in_view.chance() * self.same_target())
    }

    /// `ViewField::same_target` of the trip's view field.
    pub fn same_target(&self) -> f64 {
        *self
            .same_target
            .get_or_init(|| self.view_field.same_target())
    }

    /// `ViewField::beside_a_target` of the trip's view field.
    pub fn beside_a_target(&self) -> (f64, f64) {
        *self
            .beside_a_target
            .get_or_init(|| self.view_field.beside_a_target())
    }

    /// The ticks into its capture at which a capture of `capture` ticks
    /// loses a same-tick race (`competition::same_tick_loss_after`).
    pub fn same_tick_loss_after(&self, capture: usize) -> usize {
        crate::competition::same_tick_loss_after(capture, &self.in_view_captures)
    }

    /// The race of a capture begun by a sighting in tick `tau >= 1` out,
    /// and its loss time in ticks.
    pub fn contest_at(&self, tau: usize) -> (Contest, usize) {
        self.contests
            .get(tau.saturating_sub(1))
            .copied()
            .unwrap_or(self.roaming_contest)
    }

    pub fn exit(&self, start: Start) -> &TickPmf {
        match start {
            Start::Rim => &self.exit_rim,
            Start::Lattice => &self.exit_start,
        }
    }
}

/// One search, by ticks `tau` since it began: still searching
/// (`searching[tau]`), and its sightings in tick tau whose capture grabs
/// the item and whose capture loses it (`competition`), the lost ones
/// searching again `TripLegs::contest_at(tau)`'s ticks later, their clock
/// since the start running on (the sighting hazard is by time out, and a
/// capture lost near the nest is still near it).
struct Cohort {
    searching: Vec<f64>,
    grabbed: Vec<f64>,
    lost: Vec<f64>,
}

impl Cohort {
    fn new(legs: &TripLegs, k2: usize) -> Self {
        let mut c = Cohort {
            searching: vec![0.0; k2 + 1],
            grabbed: vec![0.0; k2 + 1],
            lost: vec![0.0; k2 + 1],
        };
        let mut back = vec![0.0; k2 + 1];
        c.searching[0] = 1.0;
        for tau in 1..=k2 {
            let (contest, after) = legs.contest_at(tau);
            let sighted = c.searching[tau - 1] * legs.search.at(tau);
            c.grabbed[tau] = sighted * (1.0 - contest.lost);
            c.lost[tau] = sighted * contest.lost;
            if tau + after <= k2 {
                back[tau + after] += c.lost[tau];
            }
            c.searching[tau] = c.searching[tau - 1] - sighted + back[tau];
        }
        c
    }
}

/// Law of a trip by age in ticks. `occupancy[s][a]` is the probability of
/// being in state `s` (index of `State::ALL`) at age `a`; the flux arrays
/// give the probability that a transition happens at age `a`.
#[derive(Clone, Debug)]
pub struct TripKernels {
    pub occupancy: [Vec<f64>; 6],
    /// Enters Wait (Return arrives, or Deposit ends).
    pub to_wait: Vec<f64>,
    /// Deposit ends: one item credited.
    pub credit: Vec<f64>,
    /// Reaches the rim with an item, and empty-handed (the solver decides
    /// there which arrivals the crowd traps, `encounter::trapped_share`).
    pub loaded_at_rim: Vec<f64>,
    /// Of `loaded_at_rim`, those back by the gap they left through (the
    /// item sighted on the outward leg, or in view at the start): the
    /// contact robot's crowd never traps them, the foot-bot's seldom
    /// (`threading`).
    pub loaded_own_gap: Vec<f64>,
    pub empty_at_rim: Vec<f64>,
    /// Enters the nest at T2 from inside it (no rim on the way).
    pub empty_inside: Vec<f64>,
    /// Still on the way out, inside the disc where no item can be seen
    /// (a part of Search).
    pub exiting: Vec<f64>,
    /// Expected captures per trip lost to another robot (`competition`).
    pub losses: f64,
}

impl TripKernels {
    pub fn len(&self) -> usize {
        self.to_wait.len()
    }

    pub fn is_empty(&self) -> bool {
        self.to_wait.is_empty()
    }

    pub fn new(legs: &TripLegs, start: Start) -> Self {
        Self::build(legs, start, false)
    }

    /// The trips from the rim whose first look loses a same-tick race:
    /// the ones with an item in view lose it to a robot that left in their
    /// tick (`TripLegs::same_tick_loss_after` ticks in) and look again from
    /// there; the others are `new`'s. The rate equations mix the two by
    /// each tick's chance of winning (docs/model.md §13.2, "Same-tick
    /// races").
    pub fn lost_in_same_tick(legs: &TripLegs) -> Self {
        Self::build(legs, Start::Rim, true)
    }

    fn build(legs: &TripLegs, start: Start, first_look_lost: bool) -> Self {
        let exit = legs.exit(start);
        // Trips from the rim with an item in view skip the search; the rest
        // search as below (their share `searchers`).
        let no_view = InView::default();
        let in_view = match start {
            Start::Rim => &legs.in_view,
            Start::Lattice => &no_view,
        };
        let searchers = 1.0 - in_view.chance();
        let k2 = legs.timeout;
        let at_once = in_view
            .outcomes
            .iter()
            .map(|o| o.capture + o.delivery)
            .max()
            .unwrap_or(0);
        let cohort = Cohort::new(legs, k2);
        let latest_loss = in_view
            .outcomes
            .iter()
            .map(|o| o.lost_after)
            .chain((1..=k2).map(|tau| legs.contest_at(tau).1))
            .max()
            .unwrap_or(0);
        let len =
            (k2 + latest_loss + legs.delivery.p.len().max(legs.homing.p.len()) + legs.capture)
                .max(k2 + at_once)
                + legs.deposit
                + 2;

        // Where searches start, by age: the searchers' exits, and the
        // in-view captures lost to another robot, which search on from
        // where they lost it (`competition`); past T2, those go home.
        let mut starts = vec![0.0; len];
        let mut exiting = vec![0.0; len];
        let mut left = 0.0;
        for (a, x) in exiting.iter_mut().enumerate().take(k2 + 1) {
            let pe = exit.p.get(a).copied().unwrap_or(0.0);
            starts[a] += searchers * pe;
            left += pe;
            *x = searchers * (1.0 - left).max(0.0);
        }
        let mut capture_in = vec![0.0; len];
        let mut grabbed_at_once = vec![0.0; len];
        let mut home_at_once = vec![0.0; len];
        let mut leave_lost = vec![0.0; len];
        let mut late = vec![0.0; len];
        // The in-view captures, round after round: one lost to another
        // robot leaves its robot where it stood, and the items there are
        // the same Poisson field as at the start less the one taken, so
        // another is in view at once with the same chance (its outcomes
        // are the start's, turn included); if none is, it searches from
        // there. Past T2 it goes home.
        let chance = in_view.chance();
        // One look's outcomes by offset from it: grabbed after `capture`,
        // home after `capture + delivery`, lost after `lost_after`.
        let (mut grab_at, mut home_at, mut lose_at) =
            (vec![0.0; len], vec![0.0; len], vec![0.0; len]);
        for o in &in_view.outcomes {
            let kept = o.p * (1.0 - o.contest.lost);
            grab_at[o.capture] += kept;
            home_at[o.capture + o.delivery] += kept;
            lose_at[o.lost_after] += o.p * o.contest.lost;
        }
        let support = |v: &[f64]| -> Vec<(usize, f64)> {
            v.iter()
                .copied()
                .enumerate()
                .filter(|(_, x)| *x > 0.0)
                .collect()
        };
        // The first look of a same-tick loser: lost, whatever its race.
        let mut lose_first = vec![0.0; len];
        if first_look_lost {
            // By capture length, as `in_view_captures` holds them: one
            // loss time per length, not one per outcome.
            for &(capture, p) in &legs.in_view_captures {
                lose_first[legs.same_tick_loss_after(capture)] += p;
            }
        }
        let (grab_at, home_at, lose_at) = (support(&grab_at), support(&home_at), support(&lose_at));
        let lose_first = support(&lose_first);
        let mut looking = vec![0.0; len];
        looking[0] = 1.0;
        let mut losses = 0.0;
        for a in 0..len {
            let m = looking[a];
            if m <= 0.0 {
                continue;
            }
            if a > k2 {
                late[a] += m;
                continue;
            }
            if a > 0 {
                starts[a] += m * (1.0 - chance);
            }
            capture_in[a] += m * chance;
            let lost_at_once = first_look_lost && a == 0;
            let (grab_at, home_at, lose_at): (&[_], &[_], &[_]) = if lost_at_once {
                (&[], &[], &lose_first)
            } else {
                (&grab_at, &home_at, &lose_at)
            };
            for &(d, x) in grab_at {
                grabbed_at_once[a + d] += m * x;
            }
            for &(d, x) in home_at {
                home_at_once[a + d] += m * x;
            }
            for &(d, x) in lose_at {
                leave_lost[a + d] += m * x;
                looking[a + d] += m * x;
                losses += m * x;
            }
        }

        // Still searching at age a: started at e and searching tau = a - e
        // ticks later (`Cohort`), or still on the way out. Sightings at
        // ages 1..=T2, grabbed or lost; the lost ones leave Capture
        // `lost_after` ticks on, searching again (back in the cohort) or,
        // past T2, going home.
        let mut searching = vec![0.0; len];
        let mut found = vec![0.0; len];
        let mut found_on_leg = vec![0.0; len];
        for e in (0..=k2).filter(|&e| starts[e] > 0.0) {
            let x = starts[e];
            for tau in 0..=k2 - e {
                searching[e + tau] += x * cohort.searching[tau];
                if tau == 0 {
                    continue;
                }
                let a = e + tau;
                // A capture still going at T2 is given up then, and its
                // robot goes home (`controller`, `capture_gives_up`).
                let grabbed = x * cohort.grabbed[tau];
                if a + legs.capture <= k2 {
                    found[a] += grabbed;
                    found_on_leg[a] += grabbed * legs.own_gap_at(tau);
                } else {
                    capture_in[a] += grabbed;
                    leave_lost[k2] += grabbed;
                    late[k2] += grabbed;
                }
                let lost = x * cohort.lost[tau];
                if lost > 0.0 {
                    capture_in[a] += lost;
                    let back = a + legs.contest_at(tau).1;
                    if back <= k2 {
                        losses += lost;
                        leave_lost[back] += lost;
                    } else {
                        leave_lost[k2] += lost;
                        late[k2] += lost;
                    }
                }
            }
        }
        for a in 0..len {
            searching[a] += exiting[a];
            capture_in[a] += found[a];
        }
        let timed_out = searching[k2];
        searching[k2] = 0.0;

        let shift = |src: &[f64], by: usize| -> Vec<f64> {
            let mut out = vec![0.0; len];
            for (a, x) in src.iter().enumerate() {
                if a + by < len {
                    out[a + by] += x;
                }
            }
            out
        };
        let convolve = |src: &[f64], pmf: &TickPmf| -> Vec<f64> {
            let mut out = vec![0.0; len];
            for (a, x) in src.iter().enumerate().filter(|(_, x)| **x != 0.0) {
                for (d, p) in pmf.p.iter().enumerate() {
                    if a + d < len {
                        out[a + d] += x * p;
                    }
                }
            }
            out
        };
        // Occupancy of a leg entered with flux `into` and left with `out`.
        let between = |into: &[f64], out: &[f64]| -> Vec<f64> {
            let mut occ = vec![0.0; len];
            let mut level = 0.0;
            for a in 0..len {
                level += into[a] - out[a];
                occ[a] = level.max(0.0);
            }
            occ
        };

        let searched = shift(&found, legs.capture);
        let mut at_nest_loaded = convolve(&searched, &legs.delivery);
        let mut own_gap = convolve(&shift(&found_on_leg, legs.capture), &legs.delivery);
        let mut delivering = searched;
        for a in 0..len {
            delivering[a] += grabbed_at_once[a];
            at_nest_loaded[a] += home_at_once[a];
            own_gap[a] += home_at_once[a] * legs.in_view_own_gap;
        }
        let credit = shift(&at_nest_loaded, legs.deposit);
        // At T2, searchers still on their way out are inside the nest; of
        // the others, the share whose position is inside it too.
        let still_in = exiting[k2].min(timed_out);
        let roaming = timed_out - still_in;
        let mut homing_start = vec![0.0; len];
        let mut empty_inside = vec![0.0; len];
        late[k2] += roaming;
        for a in k2..len {
            homing_start[a] = late[a] * (1.0 - legs.homing_inside);
            empty_inside[a] = late[a] * legs.homing_inside;
        }
        empty_inside[k2] += still_in;
        let at_nest_empty = convolve(&homing_start, &legs.homing);

        let mut occupancy: [Vec<f64>; 6] = Default::default();
        occupancy[State::Search.index()] = searching;
        let left_capture: Vec<f64> = (0..len).map(|a| delivering[a] + leave_lost[a]).collect();
        occupancy[State::Capture.index()] = between(&capture_in, &left_capture);
        occupancy[State::Delivery.index()] = between(&delivering, &at_nest_loaded);
        occupancy[State::Deposit.index()] = between(&at_nest_loaded, &credit);
        occupancy[State::Return.index()] = between(&homing_start, &at_nest_empty);
        let to_wait: Vec<f64> = (0..len)
            .map(|a| credit[a] + at_nest_empty[a] + empty_inside[a])
            .collect();
        let mut wait = vec![0.0; len];
        let mut back = 0.0;
        for a in 0..len {
            back += to_wait[a];
            wait[a] = back;
        }
        occupancy[State::Wait.index()] = wait;
        TripKernels {
            occupancy,
            to_wait,
            credit,
            loaded_at_rim: at_nest_loaded,
            loaded_own_gap: own_gap,
            empty_at_rim: at_nest_empty,
            empty_inside,
            exiting,
            losses,
        }
    }

    /// Probability that a trip brings an item home.
    pub fn success(&self) -> f64 {
        self.credit.iter().sum()
    }

    /// Mean trip length in ticks (departure to Wait).
    pub fn mean_length(&self) -> f64 {
        mean_age(&self.to_wait)
    }

    /// Mean ticks from departure to the rim of the trips that come home by
    /// the gap they left through (0 if none do).
    pub fn own_gap_length(&self) -> f64 {
        let share: f64 = self.loaded_own_gap.iter().sum();
        mean_age(&self.loaded_own_gap) / share.max(1e-12)
    }
}

/// sum_a a p(a) of a law by age in ticks.
fn mean_age(p: &[f64]) -> f64 {
    p.iter().enumerate().map(|(a, p)| a as f64 * p).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn legs(exit: TickPmf, delivery: TickPmf, homing: TickPmf) -> TripLegs {
        TripLegs {
            exit_rim: exit.clone(),
            exit_start: exit,
            search: SearchHazard {
                per_tick: vec![0.01],
                on_leg: vec![0.5; 100],
                outward_s: 0.0,
                second_leg_rate: 0.01,
            },
            in_view: InView::default(),
            own_gap: vec![0.5; 100],
            in_view_own_gap: 1.0,
            timeout: 600,
            capture: 2,
            contests: Vec::new(),
            roaming_contest: (Contest::default(), 1),
            view_field: ViewField::default(),
            same_target: std::sync::OnceLock::new(),
            beside_a_target: std::sync::OnceLock::new(),
            in_view_captures: Vec::new(),
            delivery,
            deposit: 10,
            homing_inside: 0.0,
            homing,
        }
    }

    #[test]
    fn every_robot_is_somewhere_and_comes_back() {
        let exit = TickPmf {
            p: vec![0.5, 0.0, 0.25, 0.25],
        };
        let delivery = TickPmf {
            p: vec![0.0, 0.5, 0.5],
        };
        let homing = TickPmf {
            p: vec![0.2, 0.3, 0.5],
        };
        let k = TripKernels::new(&legs(exit, delivery, homing), Start::Rim);
        for a in 0..k.len() {
            let total: f64 = k.occupancy.iter().map(|o| o[a]).sum();
            assert!((total - 1.0).abs() < 1e-12, "age {a}: {total}");
        }
        let back: f64 = k.to_wait.iter().sum();
        assert!((back - 1.0).abs() < 1e-12);
    }

    #[test]
    fn lost_captures_search_on_and_every_robot_still_comes_back() {
        // Every capture loses its item with chance 0.3 after 3 ticks, and
        // a third of the trips start with an item in view (lost with
        // chance 0.5 after 2 ticks): robots are conserved at every age,
        // every trip ends, and each sighting's expected losses add up to
        // the count the kernels report.
        let exit = TickPmf {
            p: vec![0.5, 0.0, 0.25, 0.25],
        };
        let mut l = legs(exit, TickPmf::fixed(4), TickPmf::fixed(6));
        l.timeout = 200;
        let lost = |p: f64| Contest {
            lost: p,
            lost_after_s: 0.0,
        };
        l.contests = vec![(lost(0.3), 3); 50];
        l.roaming_contest = (lost(0.3), 3);
        l.in_view.outcomes = vec![crate::harvest::Outcome {
            capture: 5,
            delivery: 7,
            p: 1.0 / 3.0,
            contest: lost(0.5),
            lost_after: 2,
            take_rate: 0.0,
            searcher_rate: 0.0,
        }];
        let k = TripKernels::new(&l, Start::Rim);
        for a in 0..k.len() {
            let total: f64 = k.occupancy.iter().map(|o| o[a]).sum();
            assert!((total - 1.0).abs() < 1e-12, "age {a}: {total}");
        }
        assert!((k.to_wait.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        // Losses: the in-view ones, and 0.3 of every sighting before T2.
        let no_loss = {
            let mut l0 = l.clone();
            l0.contests = vec![(lost(0.0), 3); 50];
            l0.roaming_contest = (lost(0.0), 3);
            l0.in_view.outcomes[0].contest = lost(0.0);
            TripKernels::new(&l0, Start::Rim)
        };
        assert_eq!(no_loss.losses, 0.0);
        assert!(k.losses > 1.0 / 6.0 && k.success() < no_loss.success());
        assert!(k.mean_length() > no_loss.mean_length());
    }

    #[test]
    fn a_delayed_capture_keeps_its_chance_and_loses_more() {
        // Two outcomes, blocked with chance 0.4 for 5 ticks a time: the
        // chances add up as before, the mean capture grows by
        // 5 x 0.4 / 0.6 ticks, and the longer races lose more.
        let o = |capture, delivery, p| crate::harvest::Outcome {
            capture,
            delivery,
            p,
            contest: Contest::new(0.05, capture as f64 * 0.1),
            lost_after: 1,
            take_rate: 0.05,
            searcher_rate: 0.02,
        };
        let before = [o(10, 3, 0.2), o(20, 4, 0.1)];
        let held = TickPmf::fixed(0).retried(&TickPmf::fixed(5), 0.4);
        let after = delay_captures(&before, &held, 0.1);
        let total: f64 = after.iter().map(|o| o.p).sum();
        assert!((total - 0.3).abs() < 1e-12, "{total}");
        let mean = |v: &[crate::harvest::Outcome]| {
            v.iter().map(|o| o.p * o.capture as f64).sum::<f64>() / 0.3
        };
        assert!((mean(&after) - mean(&before) - 5.0 * 0.4 / 0.6).abs() < 1e-6);
        let lost =
            |v: &[crate::harvest::Outcome]| v.iter().map(|o| o.p * o.contest.lost).sum::<f64>();
        assert!(lost(&after) > lost(&before));
        assert!(after.iter().all(|o| o.lost_after <= o.capture));
    }

    #[test]
    fn success_is_the_sighting_chance_before_t2() {
        // Exit at once, then a sighting with chance q per tick for 600
        // ticks; a capture (2 ticks) still going at T2 is given up, so only
        // the sightings of the first 598 ticks deliver.
        let exit = TickPmf::fixed(0);
        let delivery = TickPmf::fixed(5);
        let homing = TickPmf::fixed(7);
        let k = TripKernels::new(&legs(exit, delivery, homing), Start::Lattice);
        let expected = 1.0 - 0.99f64.powi(598);
        assert!((k.success() - expected).abs() < 1e-12);
        // A successful trip of sighting age a returns at a + 2 + 5 + 10.
        assert!((k.credit[1 + 17] - 0.01).abs() < 1e-12);
        // Empty-handed robots, the given-up captures among them, come back
        // at 600 + 7 (the rest of tick 607's arrivals are loaded robots,
        // credited as they arrive).
        assert!((k.to_wait[607] - k.credit[607] - 0.99f64.powi(598)).abs() < 1e-12);
    }
}
