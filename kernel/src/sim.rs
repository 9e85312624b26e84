//! One run: the world, the calendar, the ledger, and the event loop.
//!
//! The loop is Fig. 1 driven by time: pop the earliest event; if it was
//! predicted from a trajectory that has since changed, re-predict and move
//! on; otherwise accrue the continuous costs up to its time, apply it to the
//! robot's state machine (`controller`), and re-predict only the robots it
//! touched (`prediction`). Two kinds of popped entries are bookkeeping, not
//! events: a cell crossing (the robot moves in the grid and is re-predicted)
//! and a rejected decision candidate (the robot draws its next candidate).
//!
//! The decision box (docs/model.md section 5): waiting robots draw decision
//! candidates against one bound `p_bar` that holds while F stays at or above
//! `f_low` and N_w at or below `nw_high` and the policy's thresholds do not
//! fall (a T3 window). Only leaving the box re-draws every waiting robot;
//! otherwise a drawn candidate stands until its tick, however often its
//! robot is re-predicted (which the grid decides).

use crate::allocation::{Observables, Policy};
use crate::config::Config;
use crate::energy::Ledger;
use crate::event_queue::{Calendar, Event, EventKey};
use crate::geometry::Vec2;
use crate::grid::Grid;
use crate::metrics::{
    energy_efficiency, mean_avoidances, Diagnostics, Occupancy, Series, TickSampler,
};
use crate::trace::{
    FoodRecord, Header, LedgerParams, Record, RobotRecord, Summary, ThetaRecord, TraceSink, VERSION,
};
use crate::world::{State, World};

/// How many events may share one instant before the run is declared Zeno
/// (a zero-time loop), at least; the limit is this or 10 per robot, whichever
/// is larger. Generous: a crowded instant touches each robot a few times
/// (and at one tick every waiting robot may decide).
const MAX_EVENTS_PER_INSTANT: u64 = 10_000;

/// Smallest width of the decision box in F (items): below `f_low = F - width`
/// the bound no longer holds and every waiting robot draws again.
const BOX_MIN_WIDTH: f64 = 0.25;
/// The box is at least this many control periods of F's current fall wide,
/// so that in a large swarm (F falling fast) it is not left at every event.
const BOX_PERIODS: f64 = 2.0;
/// How far (in eq. 5's theta) N_w may rise inside the box: `nw_high =
/// N_w + max(1, ceil(BOX_THETA L))` for policies that read N_w.
const BOX_THETA: f64 = 0.25;
/// How far above F_d (relative) the floor of a box set above F_d + width
/// lies: well clear of the 1e-12 by which `Sim::decision_bound` lowers a
/// floor, so the bound of such a box is exactly 0.
const ABOVE_FD_MARGIN: f64 = 1e-9;

/// Cell side the grid aims for (m), never below the robots' obstacle range
/// (food queries look as many cells further as the camera needs). Smaller
/// cells mean fewer neighbours per prediction and more crossings: at the
/// paper's density, 0.28-0.33 m were fastest at 1,500 and 15,000 robots,
/// and no faster than 0.4 at 150,000, where 0.28 m cells (2 M of them) cost
/// 2,090 bytes per robot against the 2,048 budget. 0.35 m keeps 150,000
/// robots near 1,950 (docs/perf.md, docs/model.md section 6).
pub const GRID_TARGET_CELL: f64 = 0.35;
/// Below this many robots the grid has one cell: a scan of a few robots
/// costs less than the cell-crossing events a finer grid adds. Measured
/// (cachegrind, instructions per event of `bench-point`, one cell against
/// 0.35 m cells, after round 8's cheaper cells): 5 robots 5,370 / 5,635, 8
/// robots 5,701 / 5,698, 10 robots 5,485 / 5,303, 15 robots 5,983 / 5,342,
/// 30 robots 8,466 / 5,451 (docs/perf.md, round 9; it was 64 before).
pub const GRID_MIN_ROBOTS: usize = 10;

/// How the spatial index is laid out. It never changes what a run
/// computes (tested: identical traces for any choice), only its speed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum GridChoice {
    /// One cell below `GRID_MIN_ROBOTS` robots, else cells of about
    /// `GRID_TARGET_CELL`.
    #[default]
    Auto,
    /// `k x k` cells (clamped so a cell is never smaller than the
    /// interaction range).
    Cells(usize),
}

/// How a run advances time.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Integrator {
    /// Exact, event to event (the kernel).
    #[default]
    Event,
    /// The fixed-step reference (`stepped`): every `dt` seconds, move and
    /// test. Not exact; a baseline and a cross-check.
    Stepped { dt: f64 },
}

/// A run applying more events than this per robot per simulated second is
/// stopped: a safety net against accumulating (Zeno) cascades, far above
/// any real run (the paper's scenarios apply about 0.15).
const MAX_EVENTS_PER_ROBOT_SECOND: f64 = 200.0;

/// Options that change what a run records, never what it computes.
#[derive(Clone, Copy, Debug, Default)]
pub struct RunOptions {
    /// Keep F(t), m_v(t) and the state counts at every control tick.
    pub series: bool,
    /// Re-verify the world after every event (slow; for tests): the Wait
    /// count the policies see (N_w of eq. 5), non-overlap, walls, ledger.
    pub check_invariants: bool,
    /// Spatial index layout (speed only).
    pub grid: GridChoice,
    /// Event-driven (default) or the fixed-step reference. Unlike the
    /// other options this changes what a run computes.
    pub integrator: Integrator,
}

/// What a run produced.
#[derive(Clone, Debug)]
pub struct RunResult {
    pub summary: Summary,
    /// Trips, time shares, rotation and where avoidances happened: the
    /// ARGoS reference's diagnostics (`metrics::Diagnostics`).
    pub diagnostics: Diagnostics,
    /// Predictions found stale when popped (re-predicted, not applied).
    pub stale_events: u64,
    /// (incremental net energy, closed-form net energy) at the end.
    pub ledger_identity: (f64, f64),
    pub series: Option<Series>,
    /// Bookkeeping entries popped besides events: cell crossings, rejected
    /// decision candidates, and how often the decision box was left.
    pub cell_crossings: u64,
    pub rejected_candidates: u64,
    pub box_resets: u64,
    /// Grid cells per side used.
    pub grid_cells: usize,
}

/// Why a run could not finish.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("invariant broken at t = {t} s: {what}")]
    Invariant { t: f64, what: String },
    #[error("event rate runaway: {events} events by t = {t} s")]
    Runaway { t: f64, events: u64 },
    #[error("could not place {0} robots in the nest at random (the nest is too full)")]
    Placement(usize),
    #[error("the fixed-step reference models the contact robot only (sensing = \"contact\")")]
    SteppedNeedsContact,
    #[error("zero-time loop: {count} events at t = {t} s (last: {event:?} of slot {slot})")]
    Zeno {
        t: f64,
        count: u64,
        event: Event,
        slot: usize,
    },
}

/// The state of one run. Fields are crate-visible so that the controller and
/// the predictor, each in its own module, work on the same world.
pub(crate) struct Sim<'a> {
    pub cfg: &'a Config,
    pub world: World,
    pub ledger: Ledger,
    pub ticks: TickSampler,
    pub calendar: Calendar,
    pub policy: Box<dyn Policy>,
    pub trace: &'a mut dyn TraceSink,
    /// The event being applied: decides which ticks are already drawn.
    pub now: EventKey,
    pub n_wait: usize,
    /// The swarm at the start of the current instant (sampled control).
    pub tick_view: TickView,
    /// Reports to the nest made at the current instant, handed to the
    /// policy when the next instant begins (sampled control: the reference
    /// sums them after its robots have stepped).
    pub held_reports: Vec<(usize, u64, f64)>,
    /// Robots in each state (`State::index`), for the occupancy series.
    pub occupancy: Occupancy,
    /// Robots to re-predict once the current event is applied.
    pub touched: Vec<usize>,
    /// The stepped integrator's neighbour buffer (kept to reuse its storage).
    pub(crate) stepped_near: Vec<usize>,
    /// An avoidance's neighbours and their normals (`evade`), kept to reuse
    /// their storage: an avoidance allocates nothing.
    pub(crate) evade_near: Vec<usize>,
    pub(crate) evade_normals: Vec<crate::geometry::Vec2>,
    /// F's level or slope, or N_w, changed during this event: the box is
    /// checked and the F-level clock re-aimed.
    pub inputs_changed: bool,
    /// The policy's thresholds may have fallen (a T3 window): the box is left.
    pub box_invalid: bool,
    /// The spatial index.
    pub grid: Grid,
    /// Each robot's earliest non-decision prediction from its last full
    /// prediction (a waiting robot's decision is re-drawn without it).
    pub geo: Vec<Option<(f64, Event)>>,
    /// Each waiting robot's drawn candidate, kept until its tick comes or
    /// the box is left: a robot re-predicted for any other reason (a stale
    /// pair event in its slot, which the grid's crossings decide) reuses it
    /// instead of drawing again, so runs do not depend on how often robots
    /// are re-predicted (`prediction::next_decision`).
    pub drawn: Vec<Option<crate::prediction::Drawn>>,
    /// Robots in Wait (any order) and each robot's place in that list.
    pub waiting: Vec<u32>,
    pub wait_pos: Vec<u32>,
    /// Robots in Capture heading for each food slot.
    pub capturers: Vec<Vec<u32>>,
    pub dbox: DecisionBox,
    pub events: u64,
    pub stale: u64,
    pub crossings: u64,
    pub rejected: u64,
    pub box_resets: u64,
    pub bound_violations: u64,
    pub check_invariants: bool,
    // Derived constants.
    pub reach: f64,
    pub t1: f64,
    pub t2: f64,
    pub camera: f64,
    pub touch: f64,
    /// In-place turning rate (infinite: instantaneous turns).
    pub turn_rate: f64,
    /// `goal_rotate_deg` and `ir_free_margin_deg`, in radians.
    pub goal_rotate: f64,
    pub free_margin: f64,
    /// The ground sensors (body frame) that must all be on the nest for a
    /// returning robot to have arrived.
    pub ground: Vec<Vec2>,
    /// The IR ring's layout (sensing "ir").
    pub ring: crate::ir_ring::Ring,
    /// The reference's grid of new headings (`ir_heading_grid_deg` > 0).
    pub heading_grid: Option<crate::heading::ReferenceGrid>,
    /// Trips, time shares and avoidance places (`metrics::Diagnostics`).
    pub diag: Diagnostics,
}

/// The swarm as it stood when the current instant began.
#[derive(Clone, Copy, Debug)]
pub struct TickView {
    pub t: f64,
    pub n_wait: usize,
    pub food: f64,
}

/// The box of swarm states in which each waiting robot's bound `p_bar`
/// holds: F >= `f_low` (so S <= F_d - f_low) and N_w <= `nw_high`, within
/// one T3 window. `f_ref` is F when the box was set: a rise of F beyond
/// `f_ref + 2 width` re-tightens it.
#[derive(Clone, Copy, Debug)]
pub struct DecisionBox {
    pub f_low: f64,
    pub f_ref: f64,
    pub width: f64,
    pub nw_high: usize,
}

impl<'a> Sim<'a> {
    pub fn slot_window(&self) -> usize {
        self.world.robots.len()
    }
    pub fn slot_level(&self) -> usize {
        self.world.robots.len() + 1
    }
    pub fn slot_end(&self) -> usize {
        self.world.robots.len() + 2
    }

    pub fn observables(&self) -> Observables {
        Observables {
            n_total: self.world.robots.len(),
            n_wait: self.n_wait,
            arena_side: self.world.side,
        }
    }

    fn new(
        cfg: &'a Config,
        policy: Box<dyn Policy>,
        seed: u64,
        trace: &'a mut dyn TraceSink,
        opts: RunOptions,
    ) -> Result<Self, RunError> {
        let world = World::new(cfg, seed).ok_or(RunError::Placement(cfg.n_robots))?;
        Ok(Self::with_world(cfg, policy, world, trace, opts))
    }

    /// A run over a world already laid out (`World::new`'s, or a scene's
    /// with its robots moved: `scene`), every robot in Wait.
    pub(crate) fn with_world(
        cfg: &'a Config,
        policy: Box<dyn Policy>,
        world: World,
        trace: &'a mut dyn TraceSink,
        opts: RunOptions,
    ) -> Self {
        let n = world.robots.len();
        let mut ledger = Ledger::new(cfg);
        ledger.n_active = 0;
        // A hair above the ranges, so cells are strictly wider than the
        // robots' and food queries reach strictly beyond the items'.
        let widen = |x: f64| x * (1.0 + 1e-9) + 1e-9;
        let range = widen(cfg.obstacle_range());
        let k = match opts.grid {
            GridChoice::Auto if n < GRID_MIN_ROBOTS => 1,
            GridChoice::Auto => Grid::cells_per_side(cfg.arena_side, range, GRID_TARGET_CELL),
            GridChoice::Cells(k) => k.min(Grid::cells_per_side(cfg.arena_side, range, range)),
        };
        let food_reach = widen(cfg.food_range());
        let mut grid = Grid::new(cfg.arena_side, k, n, world.food.len(), food_reach);
        for (i, r) in world.robots.iter().enumerate() {
            grid.insert_robot(i, grid.cell_of(r.p), (r.p, r.v, r.t_ref));
        }
        for (slot, f) in world.food.iter().enumerate() {
            grid.insert_food(slot, grid.cell_of(f.p));
        }
        Sim {
            cfg,
            ledger,
            ticks: TickSampler::new(
                cfg.mission_steps,
                cfg.control_period,
                cfg.desired_food,
                n,
                opts.series,
            ),
            calendar: Calendar::new(n + 3),
            policy,
            trace,
            now: EventKey::at(0.0, 0, 0),
            n_wait: n,
            tick_view: TickView {
                t: f64::NEG_INFINITY,
                n_wait: n,
                food: cfg.initial_food,
            },
            held_reports: Vec::new(),
            occupancy: {
                let mut o = [0; 6];
                o[State::Wait.index()] = n as u32;
                o
            },
            touched: Vec::with_capacity(n),
            stepped_near: Vec::new(),
            evade_near: Vec::new(),
            evade_normals: Vec::new(),
            inputs_changed: false,
            box_invalid: false,
            grid,
            geo: vec![None; n],
            drawn: vec![None; n],
            waiting: (0..n as u32).collect(),
            wait_pos: (0..n as u32).collect(),
            capturers: vec![Vec::new(); world.food.len()],
            dbox: DecisionBox {
                f_low: f64::INFINITY,
                f_ref: f64::INFINITY,
                width: BOX_MIN_WIDTH,
                nw_high: n,
            },
            events: 0,
            stale: 0,
            crossings: 0,
            rejected: 0,
            box_resets: 0,
            bound_violations: 0,
            check_invariants: opts.check_invariants,
            reach: cfg.sensing_reach(),
            t1: cfg.tick_time(cfg.t1_steps),
            t2: cfg.tick_time(cfg.t2_steps),
            camera: cfg.camera_range,
            touch: cfg.robot_radius + cfg.food_radius,
            turn_rate: cfg.turn_rate(),
            goal_rotate: cfg.goal_rotate_deg.to_radians(),
            free_margin: cfg.ir_free_margin_deg.to_radians(),
            ground: cfg.ground_sensors.iter().map(|&o| Vec2::from(o)).collect(),
            ring: crate::ir_ring::Ring::new(cfg),
            heading_grid: (cfg.ir_heading_grid_deg > 0.0).then(|| {
                crate::heading::ReferenceGrid::new(
                    cfg.ir_sensors as usize,
                    cfg.ir_heading_grid_deg,
                    cfg.ir_free_margin_deg,
                )
            }),
            diag: Diagnostics::default(),
            world,
        }
    }

    pub(crate) fn start(&mut self, seed: u64) {
        self.write_header(seed);
        let end = self.cfg.duration();
        self.calendar
            .schedule(self.slot_end(), end, Event::MissionEnd);
        self.schedule_window(1);
        self.set_box();
        for i in 0..self.world.robots.len() {
            self.predict(i);
        }
    }

    pub(crate) fn write_header(&mut self, seed: u64) {
        if self.trace.enabled() {
            let c = self.cfg;
            self.trace.write(&Record::Header(Box::new(Header {
                version: VERSION,
                arena_side: c.arena_side,
                robot_radius: c.robot_radius,
                robot_speed: c.robot_speed,
                nest_center: c.nest_center(),
                nest_radius: c.nest_radius,
                food_radius: c.food_radius,
                n_robots: c.n_robots,
                duration: c.duration(),
                seed,
                policy: self.policy.name().to_string(),
                config_hash: c.hash(),
                ledger: Some(LedgerParams::from(c)),
                turn_rate: c.turn_rate().is_finite().then(|| c.turn_rate()),
                camera_range: Some(c.camera_range),
                manifest: None,
            })));
            for (i, r) in self.world.robots.iter().enumerate() {
                self.trace.write(&Record::Robot(RobotRecord {
                    robot: i,
                    n: r.n,
                    theta: self.policy.own_theta(i),
                }));
            }
        }
    }

    /// A T3 window starts now: the policy adapts (RTSM's m restarts, ARTM's
    /// thresholds move); the trace gets the window and every changed
    /// threshold. Returns whether the policy's state changed.
    pub(crate) fn apply_window(&mut self) -> bool {
        let n = self.world.robots.len();
        let before: Vec<Option<f64>> = if self.trace.enabled() {
            (0..n).map(|i| self.policy.own_theta(i)).collect()
        } else {
            Vec::new()
        };
        let changed = self.policy.on_window(self.now.t, self.ledger.food());
        self.trace_event(crate::trace::EventKind::Window, None, None);
        for (i, old) in before.iter().enumerate() {
            let now = self.policy.own_theta(i);
            if let (Some(theta), true) = (now, now != *old) {
                self.trace.write(&Record::Theta(ThetaRecord {
                    t: self.now.t,
                    robot: i,
                    theta,
                }));
            }
        }
        changed
    }

    /// Sets the decision box around the swarm as it is now and aims the
    /// F-level clock at its floor. Does not re-draw anyone (`reset_box` does).
    fn set_box(&mut self) {
        let mut f = self.ledger.food_at(self.now.t);
        if self.cfg.sampled_control && self.tick_view.t == self.now.t {
            // This instant's decisions read F as it was when it began.
            f = f.min(self.tick_view.food);
        }
        let fd = self.cfg.desired_food;
        let width = BOX_MIN_WIDTH
            .max(BOX_PERIODS * self.ledger.food_slope().abs() * self.cfg.control_period);
        // Well above F_d no draw can succeed (S <= 0): the floor sits just
        // above F_d and the bound is 0 (no candidates) until F falls to it.
        // Not at F_d itself: eq. 8 jumps at S = 0+ to 1 / (1 + e^(n theta)),
        // so a bound taken a rounding below F_d would be that, not 0.
        let f_low = if f >= fd + width {
            fd + ABOVE_FD_MARGIN * fd.abs().max(1.0)
        } else {
            f - width
        };
        let n = self.world.robots.len();
        let nw_high = if self.policy.reads_n_wait() {
            let dn = ((BOX_THETA * self.world.side).ceil() as usize).max(1);
            (self.n_wait.max(self.tick_view.n_wait) + dn).min(n)
        } else {
            n
        };
        self.dbox = DecisionBox {
            f_low,
            f_ref: f,
            width,
            nw_high,
        };
        self.schedule_food_level();
    }

    /// Leaves the box: a new one around the swarm as it is, and every
    /// waiting robot draws its next candidate against the new bound (its
    /// pending candidate is discarded; the geometric law is memoryless).
    fn reset_box(&mut self) {
        self.box_resets += 1;
        self.set_box();
        for w in 0..self.waiting.len() {
            let i = self.waiting[w] as usize;
            self.drawn[i] = None;
            self.predict_decision(i);
        }
    }

    /// Bound on waiting robot `i`'s P_f over the box: P_f is non-decreasing
    /// in S and in N_w, and reports only raise thresholds (the `Policy`
    /// contract), so its value at S = F_d - f_low and N_w = nw_high bounds
    /// every tick inside the box. `f_low` is lowered by a relative 1e-12 so
    /// that F computed at the exact crossing tick (rounded) stays above it.
    pub(crate) fn decision_bound(&self, i: usize) -> f64 {
        let b = &self.dbox;
        let f_low = b.f_low - 1e-12 * b.f_low.abs().max(1.0);
        let s = crate::allocation::stimulus(self.cfg.desired_food, f_low);
        let obs = Observables {
            n_wait: b.nw_high,
            ..self.observables()
        };
        self.policy
            .p_forage(i, self.world.robots[i].n, s, &obs)
            .clamp(0.0, 1.0)
    }

    /// P_f of waiting robot `i` at tick `tick`, from the swarm as it is.
    pub(crate) fn p_now(&self, i: usize, tick: u64) -> f64 {
        let t = self.cfg.tick_time(tick);
        let f = if self.cfg.sampled_control && t == self.tick_view.t {
            self.tick_view.food
        } else {
            self.ledger.food_at(t)
        };
        if f > self.cfg.buffer_food {
            return 0.0;
        }
        let s = crate::allocation::stimulus(self.cfg.desired_food, f);
        self.policy
            .p_forage(i, self.world.robots[i].n, s, &self.decision_view(t))
    }

    /// What a decision at `t` observes of the swarm. A sampled controller
    /// (the reference's step) reads N_w and F as they stood at the start of
    /// the tick, before any robot moved at it; otherwise, as they are.
    fn decision_view(&self, t: f64) -> Observables {
        let mut obs = self.observables();
        if self.cfg.sampled_control && t == self.tick_view.t {
            obs.n_wait = self.tick_view.n_wait;
        }
        obs
    }

    /// A new instant `t` begins: the swarm as it stands now is what a tick's
    /// decisions read (sampled control), and the reports held since the
    /// previous instant reach the policy.
    fn begin_instant(&mut self, t: f64) {
        for (i, count, at) in std::mem::take(&mut self.held_reports) {
            self.policy.on_report(i, count, at);
        }
        self.tick_view = TickView {
            t,
            n_wait: self.n_wait,
            food: self.ledger.food_at(t),
        };
    }

    /// A candidate decision of robot `i` at `tick` has come: kept with
    /// probability P_f(now) / p_bar (then it is a decision event), else the
    /// robot draws its next candidate.
    fn try_decision(&mut self, i: usize, tick: u64) -> bool {
        let p = self.p_now(i, tick);
        // This candidate is spent, whatever the draw. (Only a drawn one is
        // ever scheduled; a bound of 1 would make the tick's law exact.)
        let drawn = self.drawn[i].take();
        debug_assert!(drawn.is_some(), "robot {i}'s candidate was not drawn");
        let p_bar = drawn.map_or(1.0, |d| d.p_bar);
        if p > p_bar * (1.0 + 1e-9) {
            self.bound_violations += 1;
        }
        let keep = crate::sampler::accept(&mut self.world.streams[i].decision, p, p_bar);
        if !keep {
            self.rejected += 1;
            self.predict_decision(i);
        }
        keep
    }

    /// Schedules the start of T3 window `index`, if it falls within the mission.
    pub fn schedule_window(&mut self, index: u64) {
        let t = self.cfg.tick_time(index * self.cfg.t3_steps);
        if t < self.cfg.duration() {
            self.calendar
                .schedule(self.slot_window(), t, Event::Window { index });
        }
    }

    /// Schedules the next time F(t) falls to the box floor `f_low`.
    pub fn schedule_food_level(&mut self) {
        let slot = self.slot_level();
        let f = self.ledger.food_at(self.now.t);
        let slope = self.ledger.food_slope();
        let l = self.dbox.f_low;
        if slope < 0.0 && f > l {
            let t = self.now.t + (f - l) / -slope;
            if t.is_finite() && t <= self.cfg.duration() {
                self.calendar.schedule(slot, t, Event::FoodLevel);
                return;
            }
        }
        self.calendar.cancel(slot);
    }

    /// Whether an event still describes the world as it is.
    fn is_current(&self, event: &Event) -> bool {
        match *event {
            Event::RobotContact { other, other_epoch }
            | Event::BodyContact { other, other_epoch }
            | Event::RaySees {
                other, other_epoch, ..
            } => self.world.robots[other].epoch == other_epoch,
            Event::FoodSeen { slot, item }
            | Event::FoodTouched { slot, item }
            | Event::FoodOutOfRange { slot, item } => self.world.food[slot].id == item,
            _ => true,
        }
    }

    pub(crate) fn run_loop(&mut self) -> Result<(), RunError> {
        let mut instant = (f64::NEG_INFINITY, 0u64);
        let per_instant = MAX_EVENTS_PER_INSTANT.max(10 * self.world.robots.len() as u64);
        while let Some((key, event)) = self.calendar.pop() {
            self.now = key;
            if key.t == instant.0 {
                instant.1 += 1;
                if instant.1 > per_instant {
                    return Err(RunError::Zeno {
                        t: key.t,
                        count: instant.1,
                        event,
                        slot: key.slot,
                    });
                }
            } else {
                instant = (key.t, 1);
                self.begin_instant(key.t);
            }
            if !self.is_current(&event) {
                self.stale += 1;
                self.predict(key.slot);
                continue;
            }
            match event {
                Event::CellCross { to } => {
                    self.crossings += 1;
                    self.grid.move_robot(key.slot, to);
                    self.predict(key.slot);
                    continue;
                }
                Event::Decision { tick } if !self.try_decision(key.slot, tick) => continue,
                _ => {}
            }
            self.ticks.before(key.t, &self.ledger, &self.occupancy);
            self.ledger.advance(key.t);
            self.events += 1;
            let cap = MAX_EVENTS_PER_ROBOT_SECOND * self.world.robots.len() as f64 * (key.t + 10.0);
            if self.events as f64 > cap {
                return Err(RunError::Runaway {
                    t: key.t,
                    events: self.events,
                });
            }
            match event {
                Event::MissionEnd => return Ok(()),
                Event::Window { index } => {
                    if self.apply_window() {
                        self.box_invalid = true;
                    }
                    self.schedule_window(index + 1);
                }
                Event::FoodLevel => {
                    // F fell to the box floor: the bound no longer holds.
                    self.box_invalid = true;
                }
                robot_event => {
                    // The robot whose slot this was has no pending event now.
                    self.touched.push(key.slot);
                    self.apply(key.slot, robot_event)
                }
            }
            self.repredict();
            if self.check_invariants {
                self.verify()
                    .map_err(|what| RunError::Invariant { t: key.t, what })?;
            }
        }
        Ok(())
    }

    /// The invariants `RunOptions::check_invariants` re-verifies.
    fn verify(&self) -> Result<(), String> {
        let t = self.now.t;
        let robots = &self.world.robots;
        let waiting = robots.iter().filter(|r| r.state == State::Wait).count();
        if waiting != self.n_wait || self.observables().n_wait != waiting {
            return Err(format!("N_w is {} but {waiting} robots wait", self.n_wait));
        }
        for s in State::ALL {
            let count = robots.iter().filter(|r| r.state == s).count();
            if count != self.occupancy[s.index()] as usize {
                return Err(format!("occupancy of {} is off", s.name()));
            }
        }
        if self.ledger.n_active != robots.len() - waiting {
            return Err("active count disagrees with the states".into());
        }
        let (r, side) = (self.world.robot_r, self.world.side);
        let tol = 1e-9;
        for (i, a) in robots.iter().enumerate() {
            let p = a.pos(t);
            if p.x < r - tol || p.y < r - tol || p.x > side - r + tol || p.y > side - r + tol {
                return Err(format!("robot {i} outside the walls"));
            }
            for (j, b) in robots.iter().enumerate().skip(i + 1) {
                if (p - b.pos(t)).norm() < 2.0 * r - tol {
                    return Err(format!("robots {i} and {j} overlap"));
                }
            }
        }
        let (inc, closed) = self.ledger.identity();
        // Relative to what has flowed through it: a long mission's net is
        // a small difference of large sums.
        if (inc - closed).abs() > 1e-9 * self.ledger.gross_flow().max(self.cfg.food_energy) {
            return Err(format!("ledger {inc} vs {closed}"));
        }
        if self.bound_violations > 0 {
            return Err("a decision probability exceeded its box bound".into());
        }
        if self.waiting.len() != waiting {
            return Err("the waiting list disagrees with the states".into());
        }
        for (i, r) in robots.iter().enumerate() {
            let c = self.grid.cell_of(r.pos(t));
            let held = self.grid.robot_cell(i);
            let k = self.grid.k as i64;
            let (dx, dy) = (
                (c as i64 % k - held as i64 % k).abs(),
                (c as i64 / k - held as i64 / k).abs(),
            );
            if dx > 1 || dy > 1 {
                return Err(format!("robot {i} is far from its grid cell"));
            }
            let m = self.grid.member(i);
            if (m.p, m.v, m.t_ref) != (r.p, r.v, r.t_ref) {
                return Err(format!(
                    "robot {i}'s trajectory in its grid cell is not its own"
                ));
            }
        }
        Ok(())
    }

    /// Re-predicts every robot the event touched; leaves the decision box
    /// if the swarm left it, else re-aims the F-level clock if F changed.
    fn repredict(&mut self) {
        if self.inputs_changed || self.box_invalid {
            self.inputs_changed = false;
            let f = self.ledger.food();
            let b = self.dbox;
            let left = self.box_invalid
                // At the floor itself (an event at the clock's instant, ordered
                // before it) the box is left too: F only falls from there.
                || f <= b.f_low
                || self.n_wait > b.nw_high
                || f > b.f_ref + 2.0 * b.width;
            self.box_invalid = false;
            if left {
                self.reset_box();
            } else {
                self.schedule_food_level();
            }
        }
        self.touched.sort_unstable();
        self.touched.dedup();
        let touched = std::mem::take(&mut self.touched);
        for &i in &touched {
            self.predict(i);
        }
        self.touched = touched;
        self.touched.clear();
    }

    fn finish(mut self) -> RunResult {
        let end = self.cfg.duration();
        for r in &self.world.robots {
            self.diag.close_segment(r, end);
        }
        if self.trace.enabled() {
            for (i, r) in self.world.robots.iter().enumerate() {
                self.trace.write(&Record::Segment(r.segment(i, end)));
            }
            for f in &self.world.food {
                self.trace.write(&Record::Food(FoodRecord {
                    id: f.id,
                    p: [f.p.x, f.p.y],
                    t_spawn: f.t_spawn,
                    t_taken: None,
                    robot: None,
                }));
            }
        }
        self.ticks.finish(&self.ledger, &self.occupancy);
        let summary = Summary {
            v_f: self.ticks.v_f(),
            e_e: energy_efficiency(self.ledger.energy, self.ledger.collected()),
            m_v: mean_avoidances(self.ledger.avoidances, self.world.robots.len()),
            food_delivered: self.ledger.delivered,
            avoidances: self.ledger.avoidances,
            events: self.events,
            final_f: self.ledger.food(),
        };
        if self.trace.enabled() {
            self.trace.write(&Record::Summary(summary.clone()));
        }
        RunResult {
            summary,
            diagnostics: self.diag,
            stale_events: self.stale,
            ledger_identity: self.ledger.identity(),
            series: self.ticks.take_series(),
            cell_crossings: self.crossings,
            rejected_candidates: self.rejected,
            box_resets: self.box_resets,
            grid_cells: self.grid.k,
        }
    }
}

/// How close (in periods) a time must be to a tick to count as that tick:
/// times built by adding durations to a tick drift from `k period` by
/// rounding, never by this much.
pub(crate) const TICK_SLACK: f64 = 1e-6;

/// Index of the first control tick at or after `t` (ticks at `k period`,
/// as `Config::tick_time` computes them; a time within `TICK_SLACK` of a
/// tick is that tick).
pub fn tick_index(t: f64, period: f64) -> f64 {
    let x = t / period;
    if x.partial_cmp(&4.5e15) != Some(std::cmp::Ordering::Less) {
        // Beyond 2^52 ticks (or infinite): no tick structure left.
        return x;
    }
    let k = round(x);
    if (x - k).abs() <= TICK_SLACK {
        k.max(0.0)
    } else {
        ceil(x).max(0.0)
    }
}

/// `x`'s integer part and the rest, both exact, for `0 < x < 2^52`; else
/// `None`. The build targets baseline x86-64, where `f64::round` and
/// `f64::ceil` are library calls (no SSE4.1 rounding instruction), and tick
/// arithmetic rounds at nearly every prediction; a truncating conversion
/// is one instruction, and a double's fractional part is representable.
#[inline]
fn split(x: f64) -> Option<(f64, f64)> {
    (x > 0.0 && x < 4.5e15).then(|| {
        let whole = x as u64 as f64;
        (whole, x - whole)
    })
}

/// `x.round()`, bit for bit (halves away from zero).
#[inline]
pub(crate) fn round(x: f64) -> f64 {
    match split(x) {
        Some((whole, rest)) => whole + if rest >= 0.5 { 1.0 } else { 0.0 },
        None => x.round(),
    }
}

/// `x.ceil()`, bit for bit.
#[inline]
pub(crate) fn ceil(x: f64) -> f64 {
    match split(x) {
        Some((whole, rest)) => whole + if rest > 0.0 { 1.0 } else { 0.0 },
        None => x.ceil(),
    }
}

/// The first control tick at or after `t`.
pub fn tick_at_or_after(t: f64, period: f64) -> f64 {
    tick_index(t, period) * period
}

/// The first control tick after `t` (`t` itself if it is one).
pub fn tick_after(t: f64, period: f64) -> f64 {
    let k = tick_index(t, period);
    let own = ((t / period) - k).abs() <= TICK_SLACK;
    (if own { k + 1.0 } else { k }) * period
}

/// The tick `duration` (rounded to whole periods, at least one) after the
/// tick at or after `t`: when a timer started at `t` ends under a sampled
/// controller, which counts its waits in control steps.
pub fn ticks_later(t: f64, duration: f64, period: f64) -> f64 {
    let n = round(duration / period).max(1.0);
    (tick_index(t, period) + n) * period
}

/// Runs one mission: a pure function of `(cfg, policy, seed)`.
pub fn run(
    cfg: &Config,
    policy: Box<dyn Policy>,
    seed: u64,
    trace: &mut dyn TraceSink,
    opts: RunOptions,
) -> Result<RunResult, RunError> {
    if matches!(opts.integrator, Integrator::Stepped { .. })
        && cfg.sensing != crate::config::SensingModel::Contact
    {
        return Err(RunError::SteppedNeedsContact);
    }
    let mut sim = Sim::new(cfg, policy, seed, trace, opts)?;
    if let Integrator::Stepped { dt } = opts.integrator {
        sim.write_header(seed);
        sim.run_stepped(dt)?;
        return Ok(sim.finish());
    }
    sim.start(seed);
    sim.run_loop()?;
    Ok(sim.finish())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trace::NoTrace;
    use crate::PolicyKind;

    /// The tick arithmetic's rounding agrees with the library's, bit for
    /// bit, on halves, near-integers, tiny and huge values and the signs.
    #[test]
    fn rounding_agrees_with_the_library() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let mut xs = vec![
            0.0,
            -0.0,
            0.5,
            1.5,
            2.5,
            -0.5,
            -1.5,
            0.49999999999999994,
            1e-300,
            4.4e15,
            4.5e15,
            4.6e15,
            1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            f64::MIN_POSITIVE,
        ];
        for _ in 0..200_000 {
            let k = rng.random_range(0..1_000_000u64) as f64;
            let x = match rng.random_range(0..4) {
                0 => k + 0.5,
                1 => (k + 0.5) * (1.0 + rng.random_range(-4..=4) as f64 * f64::EPSILON),
                2 => k * 0.1 + rng.random_range(-1e-6..1e-6),
                _ => rng.random::<f64>() * 10f64.powi(rng.random_range(-20..16)),
            };
            xs.extend([x, -x, k, k * 0.1]);
        }
        for x in xs {
            assert_eq!(round(x).to_bits(), x.round().to_bits(), "round {x}");
            assert_eq!(ceil(x).to_bits(), x.ceil().to_bits(), "ceil {x}");
        }
    }

    /// A box set while F stands above F_d + width must bound P_f by exactly
    /// 0 (no candidates at all): eq. 8 is 0 for S <= 0 but jumps to
    /// 1 / (1 + e^(n theta)) at S = 0+, so a floor on F_d itself, lowered
    /// by `decision_bound`'s rounding guard, would bound by that instead.
    #[test]
    fn a_box_above_the_desired_food_draws_no_candidates() {
        for policy in PolicyKind::ALL {
            let cfg = Config {
                initial_food: 20.9,
                ..Config::default()
            };
            let mut sink = NoTrace;
            let mut sim = Sim::new(
                &cfg,
                policy.build(&cfg, 1),
                1,
                &mut sink,
                RunOptions::default(),
            )
            .unwrap();
            sim.set_box();
            assert!(sim.dbox.f_low > cfg.desired_food, "{policy}");
            for i in 0..cfg.n_robots {
                assert_eq!(sim.decision_bound(i), 0.0, "{policy} robot {i}");
            }
            // The floor the box had before: F_d itself bounds RTSM above 0.
            sim.dbox.f_low = cfg.desired_food;
            if policy == PolicyKind::Rtsm {
                assert!(sim.decision_bound(0) > 1e-3);
            }
        }
    }
}
