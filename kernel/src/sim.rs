//! One run: the world, the calendar, the ledger, and the event loop.
//!
//! The loop is Fig. 1 driven by time: pop the earliest event; if it was
//! predicted from a trajectory that has since changed, re-predict and move
//! on; otherwise accrue the continuous costs up to its time, apply it to the
//! robot's state machine (`controller`), and re-predict only the robots it
//! touched (`prediction`).

use crate::allocation::{Observables, Policy};
use crate::config::Config;
use crate::energy::Ledger;
use crate::event_queue::{Calendar, Event, EventKey};
use crate::metrics::{energy_efficiency, mean_avoidances, Occupancy, Series, TickSampler};
use crate::trace::{FoodRecord, Header, Record, Segment, Summary, TraceSink, VERSION};
use crate::world::{State, World};

/// How many events may share one instant before the run is declared Zeno
/// (a zero-time loop). Generous: a crowded instant touches each robot a few times.
const MAX_EVENTS_PER_INSTANT: u64 = 10_000;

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
}

/// What a run produced.
#[derive(Clone, Debug)]
pub struct RunResult {
    pub summary: Summary,
    /// Predictions found stale when popped (re-predicted, not applied).
    pub stale_events: u64,
    /// (incremental net energy, closed-form net energy) at the end.
    pub ledger_identity: (f64, f64),
    pub series: Option<Series>,
}

/// Why a run could not finish.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("invariant broken at t = {t} s: {what}")]
    Invariant { t: f64, what: String },
    #[error("event rate runaway: {events} events by t = {t} s")]
    Runaway { t: f64, events: u64 },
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
    /// Robots in each state (`State::index`), for the occupancy series.
    pub occupancy: Occupancy,
    /// Robots to re-predict once the current event is applied.
    pub touched: Vec<usize>,
    /// F's level or slope, or the policy's inputs, changed during this event.
    pub inputs_changed: bool,
    /// The F level last crossed by the F-level clock: only lower levels are
    /// looked for until a deposit lifts F again (without this, rounding
    /// could find the same crossing again at once).
    pub level_floor: f64,
    pub events: u64,
    pub stale: u64,
    pub check_invariants: bool,
    // Derived constants.
    pub reach: f64,
    pub t1: f64,
    pub t2: f64,
    pub camera: f64,
    pub touch: f64,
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
    ) -> Self {
        let world = World::new(cfg, seed);
        let n = world.robots.len();
        let mut ledger = Ledger::new(cfg);
        ledger.n_active = 0;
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
            now: EventKey {
                t: 0.0,
                rank: 0,
                slot: 0,
            },
            n_wait: n,
            occupancy: {
                let mut o = [0; 6];
                o[State::Wait.index()] = n as u32;
                o
            },
            touched: Vec::with_capacity(n),
            inputs_changed: false,
            level_floor: f64::INFINITY,
            events: 0,
            stale: 0,
            check_invariants: opts.check_invariants,
            reach: cfg.sensing_reach(),
            t1: cfg.tick_time(cfg.t1_steps),
            t2: cfg.tick_time(cfg.t2_steps),
            camera: cfg.camera_range,
            touch: cfg.robot_radius + cfg.food_radius,
            world,
        }
    }

    fn start(&mut self, seed: u64) {
        if self.trace.enabled() {
            let c = self.cfg;
            self.trace.write(&Record::Header(Header {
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
                manifest: None,
            }));
        }
        let end = self.cfg.duration();
        self.calendar
            .schedule(self.slot_end(), end, Event::MissionEnd);
        self.schedule_window(1);
        self.schedule_food_level();
        for i in 0..self.world.robots.len() {
            self.predict(i);
        }
    }

    /// Schedules the start of T3 window `index`, if it falls within the mission.
    pub fn schedule_window(&mut self, index: u64) {
        let t = self.cfg.tick_time(index * self.cfg.t3_steps);
        if t < self.cfg.duration() {
            self.calendar
                .schedule(self.slot_window(), t, Event::Window { index });
        }
    }

    /// The F levels the F-level clock watches, highest first.
    fn food_levels(&self) -> [f64; 2] {
        [self.cfg.buffer_food, self.cfg.desired_food]
    }

    /// Schedules the next time F(t) falls to the buffer or to F_d.
    pub fn schedule_food_level(&mut self) {
        let slot = self.slot_level();
        let f = self.ledger.food_at(self.now.t);
        let slope = self.ledger.food_slope();
        let below = f.min(self.level_floor);
        let level = self.food_levels().into_iter().find(|&l| l < below);
        match level {
            Some(l) if slope < 0.0 => {
                let t = self.now.t + (f - l) / -slope;
                if t.is_finite() && t <= self.cfg.duration() {
                    self.calendar.schedule(slot, t, Event::FoodLevel);
                    return;
                }
                self.calendar.cancel(slot);
            }
            _ => self.calendar.cancel(slot),
        }
    }

    /// Whether an event still describes the world as it is.
    fn is_current(&self, event: &Event) -> bool {
        match *event {
            Event::RobotContact { other, other_epoch } => {
                self.world.robots[other].epoch == other_epoch
            }
            Event::FoodSeen { slot, item } | Event::FoodTouched { slot, item } => {
                self.world.food[slot].id == item
            }
            _ => true,
        }
    }

    fn run_loop(&mut self) -> Result<(), RunError> {
        let mut instant = (f64::NEG_INFINITY, 0u64);
        while let Some((key, event)) = self.calendar.pop() {
            self.now = key;
            if key.t == instant.0 {
                instant.1 += 1;
                if instant.1 > MAX_EVENTS_PER_INSTANT {
                    return Err(RunError::Zeno {
                        t: key.t,
                        count: instant.1,
                        event,
                        slot: key.slot,
                    });
                }
            } else {
                instant = (key.t, 1);
            }
            if !self.is_current(&event) {
                self.stale += 1;
                self.predict(key.slot);
                continue;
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
                    if self.policy.on_window(key.t, self.ledger.food()) {
                        self.inputs_changed = true;
                    }
                    self.trace_event(crate::trace::EventKind::Window, None, None);
                    self.schedule_window(index + 1);
                }
                Event::FoodLevel => {
                    // Waiting robots wake up when F falls to F_d (see `prediction`).
                    let f = self.ledger.food();
                    self.level_floor = self
                        .food_levels()
                        .into_iter()
                        .min_by(|a, b| (a - f).abs().total_cmp(&(b - f).abs()))
                        .expect("two levels");
                    self.inputs_changed = true;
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
        if (inc - closed).abs() > 1e-9 * closed.abs().max(self.cfg.food_energy) {
            return Err(format!("ledger {inc} vs {closed}"));
        }
        Ok(())
    }

    /// Re-predicts every robot the event touched, and, when F or the policy's
    /// inputs changed, every waiting robot and the F-level clock.
    fn repredict(&mut self) {
        if self.inputs_changed {
            self.inputs_changed = false;
            self.schedule_food_level();
            for (i, r) in self.world.robots.iter().enumerate() {
                if r.state == State::Wait {
                    self.touched.push(i);
                }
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
        if self.trace.enabled() {
            for i in 0..self.world.robots.len() {
                let r = &self.world.robots[i];
                let seg = Segment {
                    robot: i,
                    t0: r.seg_t0,
                    t1: end,
                    p0: [r.seg_p0.x, r.seg_p0.y],
                    v: [r.v.x, r.v.y],
                    state: r.state,
                };
                self.trace.write(&Record::Segment(seg));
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
            stale_events: self.stale,
            ledger_identity: self.ledger.identity(),
            series: self.ticks.take_series(),
        }
    }
}

/// Runs one mission: a pure function of `(cfg, policy, seed)`.
pub fn run(
    cfg: &Config,
    policy: Box<dyn Policy>,
    seed: u64,
    trace: &mut dyn TraceSink,
    opts: RunOptions,
) -> Result<RunResult, RunError> {
    let mut sim = Sim::new(cfg, policy, seed, trace, opts);
    sim.start(seed);
    sim.run_loop()?;
    Ok(sim.finish())
}
