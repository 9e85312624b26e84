//! Fig. 1's state machine: what each event does to the robot it happens to.
//!
//! Cues, as implemented (docs/model.md gives the reasons):
//! - Wait -> Search: a successful per-tick Bernoulli(P_f) draw after T1.
//! - Search: straight legs; on a robot or wall contact a new heading drawn
//!   uniformly among those pointing away from every obstacle in contact.
//!   An item in camera range -> Capture; T2 since the trip began -> Return.
//! - Capture: straight at the item; touching it grabs it -> Delivery. The
//!   item taken by another robot first -> Search, keeping its heading.
//! - Delivery, Return: straight at the nest centre; after an avoidance a
//!   side-step for `side_step_time` along the allowed heading nearest the
//!   goal. Entering the nest -> Deposit (Delivery) or Wait (Return); the
//!   robot reports its avoidances on arrival.
//! - Deposit: stands for `deposit_time`, the item's energy is credited, -> Wait.
//! - No allowed heading (deadlock): stand still, try again after `deadlock_retry`.

use crate::event_queue::Event;
use crate::geometry::Vec2;
use crate::heading::{self, allowed};
use crate::sim::Sim;
use crate::trace::{EventKind, EventRecord, FoodRecord, Record, ReportRecord};
use crate::world::{Maneuver, State};
use rand::Rng;

impl Sim<'_> {
    /// Applies a robot event to robot `i` at `self.now.t`.
    pub(crate) fn apply(&mut self, i: usize, event: Event) {
        let t = self.now.t;
        match event {
            Event::RobotContact { other, .. } => {
                // Lower id first, whichever of the two held the prediction.
                let (a, b) = (i.min(other), i.max(other));
                self.avoid(a, b);
                self.avoid(b, a);
            }
            Event::WallContact { .. } => self.evade(i),
            Event::FoodSeen { slot, item } => {
                let r = &mut self.world.robots[i];
                r.target = Some((slot, item));
                self.capturers[slot].push(i as u32);
                self.set_state(i, State::Capture);
                self.aim(i);
            }
            Event::FoodTouched { slot, .. } => self.grab(i, slot),
            Event::NestEntered => {
                let next = match self.world.robots[i].state {
                    State::Delivery => State::Deposit,
                    _ => State::Wait,
                };
                self.set_motion(i, Vec2::zeros(), next, Maneuver::Cruise);
                let r = &mut self.world.robots[i];
                let report = std::mem::take(&mut r.unreported);
                if self.trace.enabled() {
                    self.trace.write(&Record::Report(ReportRecord {
                        t,
                        robot: i,
                        count: report,
                    }));
                }
                // A report only raises thresholds (the `Policy` contract),
                // so the decision box still holds whatever it changed.
                self.policy.on_report(i, report, t);
            }
            Event::SideStepEnd => {
                self.world.robots[i].maneuver = Maneuver::Cruise;
                self.aim(i);
            }
            Event::Retry => {
                self.world.robots[i].maneuver = Maneuver::Cruise;
                self.evade(i);
            }
            Event::SearchTimeout => {
                self.trace_event(EventKind::Timeout, Some(i), None);
                self.set_state(i, State::Return);
                self.aim(i);
            }
            Event::DepositDone => {
                self.ledger.credit_item();
                self.inputs_changed = true;
                self.trace_event(EventKind::Deposit, Some(i), None);
                self.world.robots[i].carrying = None;
                self.set_motion(i, Vec2::zeros(), State::Wait, Maneuver::Cruise);
                if self.cfg.abort_above_buffer && self.ledger.food() > self.cfg.buffer_food {
                    self.abort_searches();
                }
            }
            Event::Decision { .. } => {
                self.trace_event(EventKind::Decision, Some(i), None);
                self.world.robots[i].trip_start = t;
                self.set_state(i, State::Search);
                self.evade(i);
            }
            Event::CellCross { .. }
            | Event::Window { .. }
            | Event::FoodLevel
            | Event::MissionEnd => {
                unreachable!("bookkeeping and global events are handled by the loop")
            }
        }
    }

    /// Robot `i` senses robot `other`: if `i` is mobile it pays, counts and reacts.
    fn avoid(&mut self, i: usize, other: usize) {
        if !self.world.robots[i].state.is_mobile() {
            return;
        }
        self.ledger.charge_avoidance();
        self.inputs_changed = true;
        let r = &mut self.world.robots[i];
        r.avoidances += 1;
        r.unreported += 1;
        self.trace_event(EventKind::Avoid, Some(i), Some(other as u64));
        self.evade(i);
    }

    /// New motion after an obstacle contact (or a retry): a random allowed
    /// heading in Search, the allowed heading nearest the goal for a
    /// side-step otherwise; standing still if nothing is allowed, or if the
    /// robot already turned less than `min_turn_interval` ago (boxed in).
    fn evade(&mut self, i: usize) {
        let t = self.now.t;
        let mut near: Vec<usize> = self
            .grid
            .robots_near(self.grid.robot_cell(i))
            .filter(|&j| j != i)
            .collect();
        // Id order, so the normals (and their rounding) do not depend on
        // how the grid lists its cells.
        near.sort_unstable();
        let normals =
            self.world
                .contact_normals(i, t, self.reach + self.cfg.obstacle_awareness, &near);
        let ok = allowed(&normals, self.cfg.heading_margin);
        let state = self.world.robots[i].state;
        let boxed_in = t - self.world.robots[i].last_turn < self.cfg.min_turn_interval;
        self.world.robots[i].last_turn = t;
        let choice = if boxed_in {
            None
        } else if state.is_goal_directed() {
            heading::nearest(ok, self.goal_heading(i)).map(|h| {
                (
                    h,
                    Maneuver::SideStep {
                        until: t + self.cfg.side_step_time,
                    },
                )
            })
        } else {
            let u: f64 = self.world.robots[i].heading_rng.random();
            heading::uniform(ok, u).map(|h| (h, Maneuver::Cruise))
        };
        match choice {
            Some((h, m)) => {
                let v = heading::unit(h) * self.world.speed;
                self.set_motion(i, v, state, m);
            }
            None => {
                let until = t + self.cfg.deadlock_retry;
                self.set_motion(i, Vec2::zeros(), state, Maneuver::Stalled { until });
            }
        }
    }

    /// Where a goal-directed robot heads: its item, or the nest centre.
    fn goal(&self, i: usize) -> Vec2 {
        let r = &self.world.robots[i];
        match (r.state, r.target) {
            (State::Capture, Some((slot, _))) => self.world.food[slot].p,
            _ => self.world.nest_c,
        }
    }

    fn goal_heading(&self, i: usize) -> f64 {
        let d = self.goal(i) - self.world.robots[i].pos(self.now.t);
        d.y.atan2(d.x)
    }

    /// Straight at the goal (if an obstacle is in the way, the contact is
    /// predicted at once and becomes an avoidance).
    fn aim(&mut self, i: usize) {
        let d = self.goal(i) - self.world.robots[i].pos(self.now.t);
        let dist = d.norm();
        let v = if dist > 0.0 {
            d * (self.world.speed / dist)
        } else {
            Vec2::zeros()
        };
        let state = self.world.robots[i].state;
        self.set_motion(i, v, state, Maneuver::Cruise);
    }

    /// Robot `i` grabs the item in `slot`; a new one appears; robots that
    /// were heading for the taken item go back to searching.
    fn grab(&mut self, i: usize, slot: usize) {
        let t = self.now.t;
        let taken = self.world.food[slot];
        if self.trace.enabled() {
            self.trace.write(&Record::Food(FoodRecord {
                id: taken.id,
                p: [taken.p.x, taken.p.y],
                t_spawn: taken.t_spawn,
                t_taken: Some(t),
                robot: Some(i),
            }));
        }
        self.trace_event(EventKind::Grab, Some(i), Some(taken.id));
        let fresh = self.world.new_food(t);
        self.world.food[slot] = fresh;
        let cell = self.grid.cell_of(fresh.p);
        self.grid.move_food(slot, cell);
        let r = &mut self.world.robots[i];
        r.carrying = Some(taken.id);
        r.target = None;
        self.set_state(i, State::Delivery);
        self.aim(i);
        let mut losers = std::mem::take(&mut self.capturers[slot]);
        losers.retain(|&j| j as usize != i);
        losers.sort_unstable();
        for &j in &losers {
            let j = j as usize;
            self.world.robots[j].target = None;
            self.trace_event(EventKind::Lost, Some(j), Some(taken.id));
            self.set_state(j, State::Search);
        }
        // Every searcher that could reach the new item before leaving its
        // cell may see it first.
        for j in self.grid.robots_near(cell) {
            if self.world.robots[j].state == State::Search {
                self.touched.push(j);
            }
        }
    }

    /// With F above the buffer, searching robots give up (option).
    fn abort_searches(&mut self) {
        for j in 0..self.world.robots.len() {
            if self.world.robots[j].state == State::Search {
                self.set_state(j, State::Return);
                self.aim(j);
            }
        }
    }

    /// Changes state, keeping the current velocity.
    fn set_state(&mut self, i: usize, state: State) {
        let r = &self.world.robots[i];
        let (v, m) = (r.v, r.maneuver);
        self.set_motion(i, v, state, m);
    }

    /// The one place a robot's motion or state changes: closes its trace
    /// segment, re-bases its trajectory, keeps the Wait/active counts, and
    /// marks it for re-prediction.
    pub(crate) fn set_motion(&mut self, i: usize, v: Vec2, state: State, maneuver: Maneuver) {
        let t = self.now.t;
        self.touched.push(i);
        let r = &mut self.world.robots[i];
        r.maneuver = maneuver;
        if r.v == v && r.state == state {
            return;
        }
        let old_state = r.state;
        if self.trace.enabled() {
            self.trace.write(&Record::Segment(r.segment(i, t)));
        }
        let p = r.pos(t);
        if v != Vec2::zeros() {
            r.heading = v.y.atan2(v.x);
        }
        r.p = p;
        r.t_ref = t;
        r.seg_t0 = t;
        r.seg_p0 = p;
        r.v = v;
        r.epoch += 1;
        if state != old_state {
            r.state = state;
            r.since = t;
            self.occupancy[old_state.index()] -= 1;
            self.occupancy[state.index()] += 1;
            let was_wait = old_state == State::Wait;
            let is_wait = state == State::Wait;
            if was_wait != is_wait {
                if is_wait {
                    self.n_wait += 1;
                    self.ledger.n_active -= 1;
                    self.wait_pos[i] = self.waiting.len() as u32;
                    self.waiting.push(i as u32);
                } else {
                    self.n_wait -= 1;
                    self.ledger.n_active += 1;
                    let at = self.wait_pos[i] as usize;
                    self.waiting.swap_remove(at);
                    if let Some(&moved) = self.waiting.get(at) {
                        self.wait_pos[moved as usize] = at as u32;
                    }
                }
                self.inputs_changed = true;
            }
        }
    }

    pub(crate) fn trace_event(
        &mut self,
        kind: EventKind,
        robot: Option<usize>,
        other: Option<u64>,
    ) {
        if self.trace.enabled() {
            self.trace.write(&Record::Event(EventRecord {
                t: self.now.t,
                kind,
                robot,
                other,
            }));
        }
    }
}
