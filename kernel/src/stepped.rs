//! The fixed-step reference integrator (`Integrator::Stepped`): the same
//! controller advanced the way ARGoS-like simulators do, as a baseline for
//! speed and a cross-check for the measures.
//!
//! What it owns: only the time loop. Every `dt` seconds it moves every
//! robot by `v dt` (positions are read at the step instant from the same
//! straight segments the event kernel uses), then tests, in the event
//! kernel's tie order and robot order within each kind: robot pairs within
//! sensing reach and approaching, walls touched while moving into them, the
//! capture target touched, items within camera range (the nearest), nest
//! entry, the side-step,
//! retry, T2 and deposit timers, then, for every control tick in the step,
//! the per-tick Bernoulli(P_f) draw of every waiting robot (the naive law,
//! one uniform per robot per tick) and the T3 window. Whatever fires is
//! applied by the very same `controller` code as in the event kernel (the
//! same Fig. 1 transitions, avoidance rule, headings, ledger).
//!
//! Neighbours come from the event kernel's grid (a fair baseline: no
//! all-pairs scan), with every robot re-binned by its position at each
//! step. Pairs are still tested in (lower id, higher id) order and items
//! in slot order, so the grid changes no result, only the cost.
//!
//! It is not exact, and is not meant to be: a contact is seen up to one
//! step late, so bodies can overlap by up to `2 v dt`, a robot can pass
//! through a small camera disc between two steps, and a robot can stand up
//! to `v dt` inside a wall or the nest. The exact-trace checker is not run
//! on it. As `dt` shrinks its measures approach the event kernel's
//! (`tests/tests/stepped_crosscheck.rs`).

use crate::event_queue::{Event, EventKey};
use crate::geometry::{wall_distance, Vec2, WALL_NORMALS};
use crate::sim::{RunError, Sim};
use crate::world::{Maneuver, State};
use rand::Rng;

/// Slack on timer comparisons, so a timer due at a step instant fires at
/// that step despite rounding of `k dt`.
const TIME_EPS: f64 = 1e-9;

impl Sim<'_> {
    /// Runs the whole mission in steps of `dt` seconds.
    pub(crate) fn run_stepped(&mut self, dt: f64) -> Result<(), RunError> {
        let end = self.cfg.duration();
        let steps = (end / dt - TIME_EPS).ceil().max(1.0) as u64;
        let period = self.cfg.control_period;
        let mut next_tick: u64 = 1;
        let mut next_window: u64 = 1;
        for s in 1..=steps {
            let t = (s as f64 * dt).min(end);
            self.now = EventKey::at(t, 0, 0);
            self.ticks.before(t, &self.ledger, &self.occupancy);
            self.ledger.advance(t);
            self.step_rebin(t);
            self.step_contacts();
            self.step_sensing(t);
            self.step_timers(t);
            // Every control tick that falls in this step.
            while next_tick <= self.cfg.mission_steps
                && self.cfg.tick_time(next_tick) <= t + TIME_EPS * period
            {
                self.step_decisions(next_tick);
                if next_tick == next_window * self.cfg.t3_steps {
                    self.apply_window();
                    next_window += 1;
                }
                next_tick += 1;
            }
            self.touched.clear();
            self.inputs_changed = false;
            self.box_invalid = false;
        }
        Ok(())
    }

    fn fire(&mut self, i: usize, event: Event) {
        self.events += 1;
        self.apply(i, event);
    }

    /// Puts every robot in the cell of its position at `t` (cells are at
    /// least the interaction range wide, so the 3 x 3 block around a robot
    /// holds everything within reach of it now).
    fn step_rebin(&mut self, t: f64) {
        for i in 0..self.world.robots.len() {
            let c = self.grid.cell_of(self.world.robots[i].pos(t));
            if c != self.grid.robot_cell(i) {
                self.grid.move_robot(i, c);
            }
        }
    }

    /// Every pair within sensing reach and approaching, tested by distance,
    /// in (i, j) order over the grid's neighbours.
    fn step_contacts(&mut self) {
        let n = self.world.robots.len();
        let t = self.now.t;
        let reach2 = self.reach * self.reach;
        let mut near = std::mem::take(&mut self.stepped_near);
        for i in 0..n {
            near.clear();
            let cell = self.grid.robot_cell(i);
            near.extend(self.grid.robots_near(cell).filter(|&j| j > i));
            near.sort_unstable();
            for &j in &near {
                let (a, b) = (&self.world.robots[i], &self.world.robots[j]);
                let dp = b.pos(t) - a.pos(t);
                if dp.norm_squared() <= reach2 && dp.dot(&(b.v - a.v)) < 0.0 {
                    let other_epoch = b.epoch;
                    self.fire(
                        i,
                        Event::RobotContact {
                            other: j,
                            other_epoch,
                        },
                    );
                }
            }
        }
        self.stepped_near = near;
    }

    /// Walls, the capture target, items in camera range, the nest.
    fn step_sensing(&mut self, t: f64) {
        let n = self.world.robots.len();
        let (side, radius) = (self.world.side, self.world.robot_r);
        for i in 0..n {
            let r = &self.world.robots[i];
            if r.v == Vec2::zeros() || !r.state.is_mobile() {
                continue;
            }
            let p = r.pos(t);
            let wall = (0..4).find(|&w| {
                wall_distance(w, side, p) <= radius && r.v.dot(&Vec2::from(WALL_NORMALS[w])) < 0.0
            });
            if let Some(w) = wall {
                self.fire(i, Event::WallContact { wall: w });
            }
        }
        for i in 0..n {
            let r = &self.world.robots[i];
            let p = r.pos(t);
            match r.state {
                State::Capture => {
                    if let Some((slot, item)) = r.target {
                        if (self.world.food[slot].p - p).norm() <= self.touch {
                            self.fire(i, Event::FoodTouched { slot, item });
                        }
                    }
                }
                State::Search => {
                    // The nearest item in range, the lowest slot on a tie.
                    let mut seen: Option<(f64, usize)> = None;
                    for k in self.grid.food_near(self.grid.robot_cell(i)) {
                        let d2 = (self.world.food[k].p - p).norm_squared();
                        if d2 <= self.camera * self.camera && seen.is_none_or(|s| (d2, k) < s) {
                            seen = Some((d2, k));
                        }
                    }
                    if let Some((_, slot)) = seen {
                        let item = self.world.food[slot].id;
                        self.fire(i, Event::FoodSeen { slot, item });
                    }
                }
                State::Delivery | State::Return if self.world.in_nest(p) => {
                    self.fire(i, Event::NestEntered);
                }
                _ => {}
            }
        }
    }

    /// Turn end, side-step (and steering chord) end, retry, T2, deposit
    /// end: due at or before this step.
    fn step_timers(&mut self, t: f64) {
        let due = |at: f64| at <= t + TIME_EPS;
        for i in 0..self.world.robots.len() {
            let r = &self.world.robots[i];
            match r.maneuver {
                Maneuver::SideStep { until }
                | Maneuver::Steer { until, .. }
                | Maneuver::Slide { until }
                    if due(until) =>
                {
                    self.fire(i, Event::SideStepEnd)
                }
                // An in-place turn ends at the first step at or after its
                // end (the robot then faces its target, a step late at most).
                Maneuver::Turn { until, .. } if due(until) => self.fire(i, Event::TurnEnd),
                Maneuver::Stalled { until } if due(until) => self.fire(i, Event::Retry),
                _ => {}
            }
            let r = &self.world.robots[i];
            match r.state {
                State::Search if due(r.trip_start + self.t2) => self.fire(i, Event::SearchTimeout),
                State::Deposit if due(r.since + self.cfg.deposit_time) => {
                    self.fire(i, Event::DepositDone)
                }
                _ => {}
            }
        }
    }

    /// Control tick `k`: one Bernoulli(P_f(t_k)) draw per waiting robot
    /// that has waited more than T1, in robot order, each seeing the swarm
    /// as the previous ones left it.
    fn step_decisions(&mut self, k: u64) {
        let tk = self.cfg.tick_time(k);
        for i in 0..self.world.robots.len() {
            let r = &self.world.robots[i];
            if r.state != State::Wait || tk - r.since <= self.t1 {
                continue;
            }
            let p = self.p_now(i, k);
            let u: f64 = self.world.streams[i].decision.random();
            if u < p {
                self.fire(i, Event::Decision { tick: k });
            }
        }
    }
}
