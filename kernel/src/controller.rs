//! Fig. 1's state machine: what each event does to the robot it happens to.
//!
//! Cues, as implemented (docs/model.md sections 3 and 4 give the reasons):
//! - Wait -> Search: a successful per-tick Bernoulli(P_f) draw after T1.
//! - Search: straight legs; on an obstacle a new heading drawn uniformly
//!   among the free ones. An item in camera range -> Capture; T2 since the
//!   trip began -> Return.
//! - Capture: at the item; touching it grabs it -> Delivery. The item taken
//!   by another robot first (or, with `capture_gives_up`, out of camera
//!   range) -> Search; T2 without a grab (`capture_gives_up`) -> Return.
//! - Delivery, Return: at the nest centre (the light); after an obstacle a
//!   side-step for `side_step_time` along the free heading nearest the goal.
//!   Arriving in the nest -> Deposit (Delivery) or Wait (Return); the robot
//!   reports its avoidances on arrival.
//! - Deposit: stands for `deposit_time`, the item's energy is credited, -> Wait.
//! - No free heading (deadlock): stand still, try again after `deadlock_retry`.
//!
//! Two robots live here, chosen by `Config::sensing`:
//! - "ir", the ARGoS reference's controller on the foot-bot's IR ring: a
//!   manoeuvre starts when a front ray meets a body or a wall while the
//!   robot drives (or sweeps onto one while it turns toward its goal); it
//!   counts as an avoidance when a front ray meets a robot; new headings
//!   keep `ir_free_margin_deg` from every lit sensor; a robot leaves the
//!   nest on a uniformly random heading.
//! - "contact", the idealised robot: a contact disc of reach 2r + g between
//!   approaching robots, both of which avoid; new headings in the arc
//!   pointing away from every obstacle within the awareness band.
//!
//! Either way every heading change is an in-place rotation at
//! `Config::turn_rate` (instantaneous when `wheel_axis` is 0), except the
//! last `goal_rotate_deg` of a turn toward a goal, which the robot steers
//! (the stand-in for the reference's proportional steering, section 4).

use crate::event_queue::Event;
use crate::geometry::Vec2;
use crate::heading::{self, allowed, wrap, FreeSet};
use crate::ir_ring::Hits;
use crate::sim::Sim;
use crate::trace::{EventKind, EventRecord, FoodRecord, Record, ReportRecord};
use crate::world::{AfterTurn, Maneuver, State};
use nalgebra::Rotation2;
use rand::Rng;
use smallvec::SmallVec;
use std::f64::consts::FRAC_PI_4;

/// Bearing below which a steering robot is taken to face its goal and
/// drives straight at it (0.01 rad, 0.6 degrees: the last steering step's
/// chord would turn it by less than this).
pub(crate) const STEER_DONE: f64 = 0.01;

/// What a robot's motion is: a translation, a rotation in place, or neither.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Motion {
    pub v: Vec2,
    /// Heading at the start of the motion (for a translation, its direction).
    pub heading: f64,
    pub omega: f64,
    /// `Rotation2::new(heading)` when the caller already has it (see
    /// [`Motion::along`]), for the robot to keep (`Robot::set_turn_rotated`).
    pub rot: Option<Rotation2<f64>>,
}

impl Motion {
    /// Driving along `heading` at `speed`: `unit(heading) * speed`, with
    /// the heading's rotation, from one sine and cosine. `unit(h)` is
    /// `(cos h, sin h)` and `Rotation2::new(h)` is `[cos h, -sin h; sin h,
    /// cos h]` of the same `f64::sin` and `f64::cos`, so the rotation's
    /// first column is `unit(h)` bit for bit, and the robot need not take
    /// the sine and cosine again to keep its rotation.
    pub fn along(heading: f64, speed: f64) -> Self {
        let rot = Rotation2::new(heading);
        let m = rot.matrix();
        Motion {
            v: Vec2::new(m[(0, 0)], m[(1, 0)]) * speed,
            heading,
            omega: 0.0,
            rot: Some(rot),
        }
    }
}

/// What started a manoeuvre.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Trigger {
    /// A front ray, or the body, met this robot.
    Robot(usize),
    /// A front ray, or the body, met this wall.
    Wall(usize),
    /// A deadlocked robot's retry (not an avoidance).
    Retry,
}

impl Sim<'_> {
    /// Applies a robot event to robot `i` at `self.now.t`.
    pub(crate) fn apply(&mut self, i: usize, event: Event) {
        let t = self.now.t;
        let ir = self.ir();
        match event {
            Event::RobotContact { other, .. } => {
                // Lower id first, whichever of the two held the prediction.
                let (a, b) = (i.min(other), i.max(other));
                self.avoid(a, b);
                self.avoid(b, a);
            }
            Event::BodyContact { other, .. } => {
                // Bodies touch (when the rays did not see it coming, mostly a
                // capturing robot's dash): physics, not the controller. Each
                // robot driving into the other slides along it until the next
                // control tick, when its controller looks again.
                for (a, b) in [(i.min(other), i.max(other)), (i.max(other), i.min(other))] {
                    let (ra, rb) = (&self.world.robots[a], &self.world.robots[b]);
                    let n = rb.pos(t) - ra.pos(t);
                    if ra.v.dot(&n) > 0.0 {
                        self.diag.body_contacts += 1;
                        self.slide(a, n);
                    }
                }
            }
            Event::RaySees { other, reverse, .. } => {
                let (seer, seen) = if reverse { (other, i) } else { (i, other) };
                self.touched.push(seer);
                self.obstacle(seer, Trigger::Robot(seen));
            }
            Event::RayWall { wall } => self.obstacle(i, Trigger::Wall(wall)),
            Event::WallContact { wall } => {
                if ir {
                    self.diag.body_contacts += 1;
                    let out = -Vec2::from(crate::geometry::WALL_NORMALS[wall]);
                    self.slide(i, out);
                } else {
                    self.evade(i);
                }
            }
            Event::FoodSeen { slot, item } => {
                let r = &mut self.world.robots[i];
                r.target = Some((slot, item));
                self.capturers[slot].push(i as u32);
                self.set_state(i, State::Capture);
                self.seek_goal(i);
            }
            Event::FoodTouched { slot, .. } => self.grab(i, slot),
            Event::FoodOutOfRange { slot, item } => {
                self.drop_target(i, slot);
                self.trace_event(EventKind::Lost, Some(i), Some(item));
                self.after_capture(i);
            }
            Event::NestEntered => self.arrive(i),
            Event::TurnEnd => {
                if let Maneuver::Turn { target, then, .. } = self.world.robots[i].maneuver {
                    if then != AfterTurn::Goal {
                        self.world.robots[i].turn_ended = t;
                    }
                    self.after_turn(i, then, wrap(target));
                }
            }
            Event::SideStepEnd => {
                // The side-step's leg is over, a slide, or a steering period:
                // the controller heads for its goal again (Search walks on).
                if let Maneuver::Steer { dash, .. } = self.world.robots[i].maneuver {
                    self.steer_on(i, dash);
                    return;
                }
                self.world.robots[i].maneuver = Maneuver::Cruise;
                if ir && !self.world.robots[i].state.is_goal_directed() {
                    self.walk_on(i);
                } else {
                    self.seek_goal(i);
                }
            }
            Event::Poll => {
                if self.target_reachable(i) {
                    self.dash(i);
                }
            }
            Event::Retry => {
                self.world.robots[i].maneuver = Maneuver::Cruise;
                if ir {
                    self.retry(i);
                } else {
                    self.evade(i);
                }
            }
            Event::SearchTimeout => {
                let r = &self.world.robots[i];
                if let (State::Capture, Some((slot, _))) = (r.state, r.target) {
                    // Giving up the item is Fig. 1's Capture -> Search, at
                    // the instant Search times out.
                    self.drop_target(i, slot);
                    self.set_state(i, State::Search);
                }
                self.trace_event(EventKind::Timeout, Some(i), None);
                self.head_home(i);
            }
            Event::DepositDone => {
                self.ledger.credit_item();
                self.inputs_changed = true;
                self.trace_event(EventKind::Deposit, Some(i), None);
                self.world.robots[i].carrying = None;
                self.stand(i, State::Wait, Maneuver::Cruise);
                if self.cfg.abort_above_buffer && self.ledger.food() > self.cfg.buffer_food {
                    self.abort_searches();
                }
            }
            Event::Decision { .. } => {
                self.trace_event(EventKind::Decision, Some(i), None);
                self.diag.trips += 1;
                self.world.robots[i].trip_start = t;
                self.depart(i);
            }
            Event::CellCross { .. }
            | Event::Window { .. }
            | Event::FoodLevel
            | Event::MissionEnd => {
                unreachable!("bookkeeping and global events are handled by the loop")
            }
        }
    }

    pub(crate) fn ir(&self) -> bool {
        self.cfg.sensing == crate::config::SensingModel::Ir
    }

    // ----- The idealised contact robot -----

    /// Robot `i` senses robot `other`: if `i` is mobile it pays, counts and reacts.
    fn avoid(&mut self, i: usize, other: usize) {
        if !self.world.robots[i].state.is_mobile() {
            return;
        }
        self.count_avoidance(i, other);
        self.evade(i);
    }

    /// New heading after an obstacle contact (or a retry): a random allowed
    /// heading in Search, the allowed heading nearest the goal for a
    /// side-step otherwise; standing still if nothing is allowed, or if the
    /// robot already turned less than `min_turn_interval` ago (boxed in).
    fn evade(&mut self, i: usize) {
        let t = self.now.t;
        let (mut near, mut normals) = (
            std::mem::take(&mut self.evade_near),
            std::mem::take(&mut self.evade_normals),
        );
        near.clear();
        near.extend(
            self.grid
                .robots_near(self.grid.robot_cell(i))
                .filter(|&j| j != i),
        );
        // Id order, so the normals (and their rounding) do not depend on
        // how the grid lists its cells.
        near.sort_unstable();
        let reach = self.reach + self.cfg.obstacle_awareness;
        self.world.contact_normals(i, t, reach, &near, &mut normals);
        let ok = allowed(&normals, self.cfg.heading_margin);
        (self.evade_near, self.evade_normals) = (near, normals);
        let state = self.world.robots[i].state;
        let boxed_in = self.boxed_in(i);
        let choice = if boxed_in {
            None
        } else if state.is_goal_directed() {
            heading::nearest(ok, self.goal_heading(i)).map(|h| (h, AfterTurn::SideStep))
        } else {
            let u: f64 = self.world.streams[i].heading.random();
            heading::uniform(ok, u).map(|h| (h, AfterTurn::Walk))
        };
        match choice {
            Some((h, then)) => self.turn(i, h, then),
            None => self.stall(i),
        }
    }

    /// Whether robot `i` must stall rather than turn: with instantaneous
    /// turns, a robot that would turn again less than `min_turn_interval`
    /// after its last turn is boxed in (no Zeno cascade of ever shorter
    /// legs). With finite turns every turn takes time and no guard is needed.
    fn boxed_in(&mut self, i: usize) -> bool {
        let t = self.now.t;
        let r = &mut self.world.robots[i];
        let boxed = self.turn_rate.is_infinite() && t - r.last_turn < self.cfg.min_turn_interval;
        r.last_turn = t;
        boxed
    }

    // ----- The reference's controller on the IR ring -----

    /// A front ray of driving robot `i` met an obstacle (or, sweeping while
    /// it turns toward its goal, swept onto one). A capturing robot that can
    /// touch its item before anything it sees goes for it; anyone else
    /// manoeuvres.
    fn obstacle(&mut self, i: usize, trigger: Trigger) {
        if self.world.robots[i].state == State::Capture && self.target_reachable(i) {
            self.dash(i);
        } else {
            self.manoeuvre(i, trigger);
        }
    }

    /// The onset of an obstacle manoeuvre (not counted on a retry): read the
    /// ring, pay and count an avoidance if a front ray meets a robot, and
    /// turn to a free heading (uniform in Search, nearest the goal for a
    /// side-step), or stall if none is free.
    pub(crate) fn manoeuvre(&mut self, i: usize, trigger: Trigger) {
        let mut hits = Hits::new();
        self.read_ring(i, &mut hits);
        self.manoeuvre_on(i, trigger, &mut hits);
    }

    /// [`Sim::manoeuvre`] on the ring's reading `hits`, read now (by a
    /// caller that read it to decide to manoeuvre: the same reading, as
    /// nothing moved since).
    fn manoeuvre_on(&mut self, i: usize, trigger: Trigger, hits: &mut Hits) {
        let t = self.now.t;
        let (p, h) = {
            let r = &self.world.robots[i];
            (r.pos(t), r.body_heading(t))
        };
        if !hits.iter().any(|x| self.ring.is_front(x.sensor)) {
            // The event found the obstacle on a front ray; rounding may hide
            // it from the instant reading by a hair. Light the front ray
            // nearest to it, so the manoeuvre always turns away.
            let dir = match trigger {
                Trigger::Robot(j) => {
                    let d = self.world.robots[j].pos(t) - p;
                    Some((d.y.atan2(d.x), Some(j)))
                }
                Trigger::Wall(w) => Some((crate::ir_ring::Ring::wall_direction(w), None)),
                Trigger::Retry => None,
            };
            if let Some((dir, robot)) = dir {
                let k = *self
                    .ring
                    .front
                    .iter()
                    .min_by(|&&a, &&b| {
                        let da = wrap(h + self.ring.angles[a] - dir).abs();
                        let db = wrap(h + self.ring.angles[b] - dir).abs();
                        da.total_cmp(&db)
                    })
                    .expect("the front cone has a sensor");
                hits.push(crate::ir_ring::Hit {
                    sensor: k,
                    distance: 0.0,
                    robot,
                });
            }
        }
        if trigger != Trigger::Retry && self.world.robots[i].state.is_mobile() {
            let ahead = hits
                .iter()
                .filter(|x| self.ring.is_front(x.sensor))
                .filter_map(|x| x.robot.map(|j| (x.distance, j)))
                .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            if let Some((_, j)) = ahead {
                self.count_avoidance(i, j);
            }
        }
        let boxed_in = self.boxed_in(i);
        let goal_directed = self.world.robots[i].state.is_goal_directed();
        let choice = if boxed_in {
            None
        } else if let Some(grid) = &self.heading_grid {
            // The reference's grid, relative to the heading: the free heading
            // nearest the goal, or a uniformly chosen free one jittered
            // within its grid cell.
            let free = || grid.free(hits.iter().map(|x| x.sensor));
            if goal_directed {
                let goal = wrap(self.goal_heading(i) - h);
                heading::ReferenceGrid::nearest(free(), goal).map(|r| (h + r, AfterTurn::SideStep))
            } else {
                let n_free = free().count();
                (n_free > 0).then(|| {
                    let half = grid.half_step();
                    let rng = &mut self.world.streams[i].heading;
                    let k = ((rng.random::<f64>() * n_free as f64) as usize).min(n_free - 1);
                    let jitter = (2.0 * rng.random::<f64>() - 1.0) * half;
                    let free_k = free().nth(k).expect("k is below the free count");
                    (wrap(h + free_k + jitter), AfterTurn::Walk)
                })
            }
        } else {
            let lit: SmallVec<[f64; 24]> = hits
                .iter()
                .map(|x| h + self.ring.angles[x.sensor])
                .collect();
            let free = FreeSet::new(&lit, self.free_margin);
            if goal_directed {
                free.nearest(self.goal_heading(i))
                    .map(|h| (h, AfterTurn::SideStep))
            } else {
                let u: f64 = self.world.streams[i].heading.random();
                free.uniform(u).map(|h| (h, AfterTurn::Walk))
            }
        };
        match choice {
            Some((h, then)) => self.turn(i, h, then),
            None => self.stall(i),
        }
    }

    /// The ring of robot `i` now, against every robot near enough to be
    /// seen, into `hits` (the caller's, so the reading is not copied out).
    fn read_ring(&self, i: usize, hits: &mut Hits) {
        let t = self.now.t;
        let r = &self.world.robots[i];
        let p = r.pos(t);
        let reach2 = self.ring.reach() * self.ring.reach();
        // On the stack: a ring's reach holds a dozen bodies at most.
        // Extended in place: `collect` built the vector and then moved it.
        let mut others = SmallVec::<[(usize, Vec2); 16]>::new();
        others.extend(
            self.grid
                .members_near(self.grid.robot_cell(i))
                .filter(|m| m.id as usize != i)
                .map(|m| (m.id as usize, m.pos(t)))
                .filter(|(_, c)| (c - p).norm_squared() <= reach2 * (1.0 + 1e-12)),
        );
        others.sort_unstable_by_key(|o| o.0);
        self.ring
            .read_into(p, &r.body_rotation_at(t), &others, self.world.side, hits);
    }

    /// Whether a front sensor of robot `i` is lit now, by its ring's
    /// reading into `hits` (kept for the manoeuvre that follows, if any).
    fn front_lit(&self, i: usize, hits: &mut Hits) -> bool {
        self.read_ring(i, hits);
        hits.iter().any(|x| self.ring.is_front(x.sensor))
    }

    /// The reference's "target reachable": a capturing robot can touch its
    /// item before anything its ring sees in the item's direction (the item
    /// within 45 degrees of the heading, and no lit ray within 30 degrees of
    /// it reading less than the remaining distance plus 1 cm). The reference
    /// turns a reading into a distance as `-ln(reading)`, while the
    /// foot-bot's sensor reads `0.0100527 / (d + 0.000163144)` (1 within
    /// 0.0099 m); the test is kept as the reference computes it, so only
    /// an obstacle within a centimetre or two of the sensor blocks
    /// (docs/model.md section 4).
    fn target_reachable(&self, i: usize) -> bool {
        let t = self.now.t;
        let r = &self.world.robots[i];
        let Some((slot, _)) = r.target else {
            return false;
        };
        let d = self.world.food[slot].p - r.pos(t);
        let need = d.norm() - self.touch;
        if need <= 0.0 {
            return true;
        }
        let h = r.body_heading(t);
        let bearing = wrap(d.y.atan2(d.x) - h);
        if bearing.abs() > FRAC_PI_4 {
            return false;
        }
        let window = std::f64::consts::PI / 6.0;
        let mut hits = Hits::new();
        self.read_ring(i, &mut hits);
        !hits.iter().any(|x| {
            let reading = crate::ir_ring::foot_bot_reading(x.distance);
            wrap(self.ring.angles[x.sensor] - bearing).abs() <= window
                && -reading.ln() < need + 0.01
        })
    }

    /// At the item, obstacles ignored until the grab.
    fn dash(&mut self, i: usize) {
        self.head_for_goal(i, true, true);
    }

    /// A robot whose body meets another's (or a wall) at `toward` (from its
    /// centre to the other's) slides along it until the next tick: its
    /// velocity loses the part pointing into the other body (the rest is
    /// tangent, plus a millionth of the speed outward, so the bodies part at
    /// once), its heading stays. Wedged (the slide would push into another
    /// body or a wall it touches), it stands meanwhile.
    fn slide(&mut self, i: usize, toward: Vec2) {
        let t = self.now.t;
        let r = &self.world.robots[i];
        let n = toward / toward.norm();
        let tangent = r.v - n * r.v.dot(&n);
        // A hair outward (a millionth of the speed), so rounding cannot leave
        // the pair approaching, even head-on where the tangent part is nil.
        let mut v = tangent - n * (1e-6 * self.world.speed);
        let p = r.pos(t);
        let touching = 2.0 * self.world.robot_r + crate::world::CONTACT_TOL;
        let wedged = self
            .grid
            .members_near(self.grid.robot_cell(i))
            .filter(|m| m.id as usize != i)
            .map(|m| m.pos(t) - p)
            .chain(
                (0..4)
                    .filter(|&w| {
                        crate::geometry::wall_distance(w, self.world.side, p)
                            <= self.world.robot_r + crate::world::CONTACT_TOL
                    })
                    .map(|w| -Vec2::from(crate::geometry::WALL_NORMALS[w])),
            )
            .any(|d| d.norm() <= touching && v.dot(&d) > 0.0);
        if wedged {
            v = Vec2::zeros();
        }
        let m = Motion {
            v,
            heading: wrap(r.heading_at(self.now.t)),
            omega: 0.0,
            rot: None,
        };
        let until = crate::sim::tick_after(t, self.cfg.control_period);
        let state = r.state;
        self.set_motion(i, m, state, Maneuver::Slide { until });
    }

    /// A deadlocked robot tries again: if its front cone is still lit it
    /// manoeuvres (not a new avoidance), otherwise it goes on.
    fn retry(&mut self, i: usize) {
        let mut hits = Hits::new();
        if self.front_lit(i, &mut hits) {
            self.manoeuvre_on(i, Trigger::Retry, &mut hits);
        } else if self.world.robots[i].state.is_goal_directed() {
            self.steer_or_dash(i);
        } else {
            self.walk_on(i);
        }
    }

    /// The next control period of steering toward the goal (the end of a
    /// steering chord): a reachable item is dashed for, else the front cone
    /// is watched by the predictions and the robot steers on.
    fn steer_on(&mut self, i: usize, dash: bool) {
        if dash || self.world.robots[i].state == State::Capture && self.target_reachable(i) {
            self.head_for_goal(i, true, true);
        } else {
            self.head_for_goal(i, false, true);
        }
    }

    /// Heads for the goal after a change of task or a side-step (the
    /// reference's goal seeking): straight for a reachable item; a
    /// manoeuvre if the front cone is lit; otherwise steer at the goal.
    fn seek_goal(&mut self, i: usize) {
        if !self.ir() {
            self.steer(i);
            return;
        }
        if self.world.robots[i].state == State::Capture && self.target_reachable(i) {
            self.dash(i);
        } else if !self.manoeuvre_if_lit(i) {
            self.steer(i);
        }
    }

    /// If robot `i`'s front cone is lit now, manoeuvres for what lights it
    /// (on that one reading); whether it did.
    fn manoeuvre_if_lit(&mut self, i: usize) -> bool {
        let mut hits = Hits::new();
        if !self.front_lit(i, &mut hits) {
            return false;
        }
        let cause = self.front_cause(&hits);
        self.manoeuvre_on(i, cause, &mut hits);
        true
    }

    fn steer_or_dash(&mut self, i: usize) {
        if self.world.robots[i].state == State::Capture && self.target_reachable(i) {
            self.dash(i);
        } else {
            self.steer(i);
        }
    }

    /// What lights a robot's front cone in its reading `hits` (the nearest
    /// robot, else a wall).
    fn front_cause(&self, hits: &Hits) -> Trigger {
        let front = hits.iter().filter(|x| self.ring.is_front(x.sensor));
        match front
            .filter_map(|x| x.robot.map(|j| (x.distance, j)))
            .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
        {
            Some((_, j)) => Trigger::Robot(j),
            None => Trigger::Wall(0),
        }
    }

    /// Search goes on straight ahead (after a retry, or having lost its
    /// item), unless its front cone is lit.
    fn walk_on(&mut self, i: usize) {
        if !self.manoeuvre_if_lit(i) {
            let h = wrap(self.world.robots[i].body_heading(self.now.t));
            self.drive(i, h, Maneuver::Cruise);
        }
    }

    /// Robot `i` is home (every ground sensor on the nest): Deposit with
    /// an item, else Wait; its trip ends and it reports its avoidances.
    fn arrive(&mut self, i: usize) {
        let t = self.now.t;
        let next = match self.world.robots[i].state {
            State::Delivery => {
                self.diag.trips_ok += 1;
                State::Deposit
            }
            _ => State::Wait,
        };
        let r = &self.world.robots[i];
        self.diag.trips_ended += 1;
        self.diag.trip_time += t - r.trip_start;
        self.stand(i, next, Maneuver::Cruise);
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
        // so the decision box still holds whatever it changed. A
        // sampled controller's tick reads the reports made before it.
        if self.cfg.sampled_control {
            self.held_reports.push((i, report, t));
        } else {
            self.policy.on_report(i, report, t);
        }
    }

    /// Robot `i` gives up its trip (T2, or F above the buffer) and heads
    /// home. One already home arrives at once: the reference's controller
    /// checks its ground sensors before its front rays, so a robot timing
    /// out among the waiting crowd does not first avoid one of them.
    fn head_home(&mut self, i: usize) {
        self.set_state(i, State::Return);
        if self.home(i) {
            self.arrive(i);
        } else {
            self.seek_goal(i);
        }
    }

    /// Whether every ground sensor of robot `i` is on the nest now.
    fn home(&self, i: usize) -> bool {
        let r = &self.world.robots[i];
        let t = self.now.t;
        let (p, rot) = (r.pos(t), r.rotation_at(t));
        let (c, nest_r) = (self.world.nest_c, self.world.nest_r);
        self.ground
            .iter()
            .all(|o| (p + rot * o - c).norm() < nest_r)
    }

    /// A capturing robot lost its item (taken, or out of camera range):
    /// back to Search, or, past T2 with `capture_gives_up`, home.
    fn after_capture(&mut self, i: usize) {
        let r = &self.world.robots[i];
        let timed_out = self.cfg.capture_gives_up && self.now.t >= r.trip_start + self.t2;
        self.set_state(i, State::Search);
        if timed_out {
            self.head_home(i);
        } else if self.ir() {
            self.walk_on(i);
        }
    }

    // ----- Motion, shared by both robots -----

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

    /// Turns toward the goal while it is more than `goal_rotate_deg` off
    /// the heading (an in-place turn that senses, in the IR robot), then
    /// steers at it.
    fn steer(&mut self, i: usize) {
        self.head_for_goal(i, false, true);
    }

    /// The reference's `SteerTowards`: an in-place turn while the goal is
    /// more than `goal_rotate_deg` off the body's heading; within it, the
    /// proportional steer (turn rate bearing / `steer_tau`, at most the
    /// in-place rate) for one control period, the wheels' arc replaced by
    /// its chord; once the bearing is below `STEER_DONE`, straight at the
    /// goal. `dash`: a capturing robot going for a reachable item, blind.
    /// `may_turn`: false right after the turn toward the goal (rounding may
    /// leave the bearing a hair beyond `goal_rotate_deg`).
    fn head_for_goal(&mut self, i: usize, dash: bool, may_turn: bool) {
        let t = self.now.t;
        let h = self.world.robots[i].body_heading(t);
        let goal = self.goal_heading(i);
        let bearing = wrap(goal - h);
        let straight = if dash {
            Maneuver::Dash
        } else {
            Maneuver::Cruise
        };
        if may_turn && bearing.abs() > self.goal_rotate && self.turn_rate.is_finite() {
            let then = if dash {
                AfterTurn::Dash
            } else {
                AfterTurn::Goal
            };
            self.turn(i, goal - bearing.signum() * self.goal_rotate, then);
        } else if self.cfg.steer_tau > 0.0
            && bearing.abs() > STEER_DONE
            && self.turn_rate.is_finite()
        {
            let until = crate::sim::tick_after(t, self.cfg.control_period);
            let rate = (bearing / self.cfg.steer_tau).clamp(-self.turn_rate, self.turn_rate);
            // The reference's physics (dynamics2d) sets a body's velocity once
            // per step, along its heading at the step's start, and turns the
            // body meanwhile: the robot drives straight along `h` at full
            // speed for the period while its body turns by rate * dt.
            let dir = wrap(h);
            let state = self.world.robots[i].state;
            let m = Motion::along(dir, self.world.speed);
            let from = wrap(h);
            self.set_motion(
                i,
                m,
                state,
                Maneuver::Steer {
                    until,
                    since: t,
                    from,
                    rate,
                    dash,
                },
            );
        } else {
            self.aim(i, straight, goal);
        }
    }

    /// Straight at the goal (an obstacle on the way is met at once by the
    /// predictions). `heading` is the caller's `goal_heading`, the `atan2`
    /// of this very `d` (same goal, same position now): not taken twice.
    fn aim(&mut self, i: usize, maneuver: Maneuver, heading: f64) {
        let p = self.world.robots[i].pos(self.now.t);
        let d = self.goal(i) - p;
        let dist = d.norm();
        let state = self.world.robots[i].state;
        if dist > 0.0 {
            let m = Motion {
                v: d * (self.world.speed / dist),
                heading,
                omega: 0.0,
                rot: None,
            };
            self.set_motion(i, m, state, maneuver);
        } else {
            self.stand(i, state, maneuver);
        }
    }

    /// Rotates robot `i` in place to `target`, then does `then`. With
    /// instantaneous turns (or none needed) it faces `target` at once.
    fn turn(&mut self, i: usize, target: f64, then: AfterTurn) {
        let t = self.now.t;
        let h = wrap(self.world.robots[i].heading_at(t));
        let delta = wrap(target - h);
        if self.turn_rate.is_infinite() || delta == 0.0 {
            self.after_turn(i, then, wrap(target));
            return;
        }
        // The physics' slip: the body falls short of the commanded turn
        // (`TurnSlip`, measured on the reference's engine).
        let slip = if self.cfg.turn_slip_deg > 0.0 && self.turn_rate.is_finite() {
            let steps = delta.abs() / (self.turn_rate * self.cfg.control_period);
            let p = crate::turn_slip::probability(then, steps);
            if p > 0.0 && self.world.streams[i].slip.random::<f64>() < p {
                self.cfg.turn_slip_deg.to_radians().min(0.5 * delta.abs())
            } else {
                0.0
            }
        } else {
            0.0
        };
        let state = self.world.robots[i].state;
        let mut until = t + delta.abs() / self.turn_rate;
        let mut rate = self.turn_rate;
        if self.cfg.sampled_control {
            // The reference shortens its last step to land on the heading
            // at a tick: the turn takes whole control steps.
            let period = self.cfg.control_period;
            let steps = crate::sim::ceil(delta.abs() / (self.turn_rate * period) - 1e-9).max(1.0);
            until = (crate::sim::tick_index(t, period) + steps) * period;
            rate = delta.abs() / (until - t);
        }
        rate *= (delta.abs() - slip) / delta.abs();
        let m = Motion {
            v: Vec2::zeros(),
            heading: h,
            omega: delta.signum() * rate,
            rot: None,
        };
        let target = h + delta - delta.signum() * slip;
        self.set_motion(
            i,
            m,
            state,
            Maneuver::Turn {
                target,
                until,
                then,
            },
        );
    }

    /// What robot `i` does once it faces its new heading `h` (at the end
    /// of an in-place turn, or at once when turns are instantaneous).
    fn after_turn(&mut self, i: usize, then: AfterTurn, h: f64) {
        match then {
            AfterTurn::Walk => self.drive(i, h, Maneuver::Cruise),
            AfterTurn::SideStep => {
                let until = self.timer_end(self.cfg.side_step_time);
                self.drive(i, h, Maneuver::SideStep { until });
            }
            AfterTurn::Goal => {
                if !(self.ir() && self.manoeuvre_if_lit(i)) {
                    self.head_for_goal(i, false, false);
                }
            }
            AfterTurn::Dash => self.head_for_goal(i, true, false),
        }
    }

    /// Drives straight on heading `h`.
    fn drive(&mut self, i: usize, h: f64, maneuver: Maneuver) {
        let state = self.world.robots[i].state;
        let m = Motion::along(h, self.world.speed);
        self.set_motion(i, m, state, maneuver);
    }

    /// Stands still in `state`, keeping the current heading.
    fn stand(&mut self, i: usize, state: State, maneuver: Maneuver) {
        let h = self.world.robots[i].heading_at(self.now.t);
        let m = Motion {
            v: Vec2::zeros(),
            heading: wrap(h),
            omega: 0.0,
            rot: None,
        };
        self.set_motion(i, m, state, maneuver);
    }

    /// When a timer of `duration` started now ends: whole control steps
    /// later under a sampled controller.
    pub(crate) fn timer_end(&self, duration: f64) -> f64 {
        if self.cfg.sampled_control {
            crate::sim::ticks_later(self.now.t, duration, self.cfg.control_period)
        } else {
            self.now.t + duration
        }
    }

    /// Deadlock: stand still and try again after `deadlock_retry`.
    fn stall(&mut self, i: usize) {
        let until = self.timer_end(self.cfg.deadlock_retry);
        let state = self.world.robots[i].state;
        self.stand(i, state, Maneuver::Stalled { until });
    }

    /// Robot `i` performs an avoidance of robot `other`: it pays, counts it
    /// (m_T of eq. 11, RTSM's m once reported) and it is traced.
    fn count_avoidance(&mut self, i: usize, other: usize) {
        self.ledger.charge_avoidance();
        self.inputs_changed = true;
        let t = self.now.t;
        let r = &mut self.world.robots[i];
        r.avoidances += 1;
        r.unreported += 1;
        let dist = (r.pos(t) - self.world.nest_c).norm();
        if r.turn_ended == t {
            self.diag.avoid_after_turn += 1;
        }
        let state = r.state;
        let standing = !self.world.robots[other].state.is_mobile();
        self.diag
            .count_avoidance(state, dist, self.world.nest_r, standing);
        self.trace_event(EventKind::Avoid, Some(i), Some(other as u64));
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
        self.carry_home(i, taken.id);
        let mut losers = std::mem::take(&mut self.capturers[slot]);
        losers.retain(|&j| j as usize != i);
        losers.sort_unstable();
        for &j in &losers {
            let j = j as usize;
            self.world.robots[j].target = None;
            self.trace_event(EventKind::Lost, Some(j), Some(taken.id));
            self.after_capture(j);
        }
        // Every searcher that could reach the new item before leaving its
        // cell may see it first.
        for j in self.grid.robots_near_food(cell) {
            if self.world.robots[j].state == State::Search {
                self.touched.push(j);
            }
        }
    }

    /// Robot `i` leaves Wait on a trip (its decision succeeded).
    pub(crate) fn depart(&mut self, i: usize) {
        self.set_state(i, State::Search);
        if self.ir() {
            // The reference leaves on a uniformly random heading (an
            // in-place turn), then looks ahead.
            let u: f64 = self.world.streams[i].heading.random();
            self.turn(i, wrap(std::f64::consts::TAU * u), AfterTurn::Walk);
        } else {
            self.evade(i);
        }
    }

    /// Robot `i` has item `id`: Delivery, heading for the nest.
    pub(crate) fn carry_home(&mut self, i: usize, id: u64) {
        let r = &mut self.world.robots[i];
        r.carrying = Some(id);
        r.target = None;
        self.set_state(i, State::Delivery);
        self.seek_goal(i);
    }

    /// Robot `i` no longer heads for the item in `slot`.
    fn drop_target(&mut self, i: usize, slot: usize) {
        self.world.robots[i].target = None;
        self.capturers[slot].retain(|&j| j as usize != i);
    }

    /// With F above the buffer, searching robots give up (option).
    fn abort_searches(&mut self) {
        for j in 0..self.world.robots.len() {
            if self.world.robots[j].state == State::Search {
                self.head_home(j);
            }
        }
    }

    /// Changes state, keeping the current motion.
    fn set_state(&mut self, i: usize, state: State) {
        let r = &self.world.robots[i];
        let m = Motion {
            v: r.v,
            heading: r.heading_at(self.now.t),
            omega: r.omega,
            rot: None,
        };
        let maneuver = r.maneuver;
        self.set_motion(i, m, state, maneuver);
    }

    /// The one place a robot's motion or state changes: closes its trace
    /// segment, re-bases its trajectory, keeps the Wait/active counts and
    /// the time shares, and marks it for re-prediction.
    pub(crate) fn set_motion(&mut self, i: usize, m: Motion, state: State, maneuver: Maneuver) {
        let t = self.now.t;
        self.touched.push(i);
        let r = &mut self.world.robots[i];
        // Whether the robot senses (and so what others' predictions about
        // it assumed) changed with the manoeuvre alone.
        let senses_changed = self.cfg.sensing == crate::config::SensingModel::Ir
            && r.maneuver.sensing() != maneuver.sensing();
        r.maneuver = maneuver;
        if r.v == m.v && r.omega == m.omega && r.state == state {
            if senses_changed {
                r.epoch += 1;
            }
            return;
        }
        let old_state = r.state;
        self.diag.close_segment(r, t);
        if self.trace.enabled() {
            self.trace.write(&Record::Segment(r.segment(i, t)));
        }
        let p = r.pos(t);
        r.p = p;
        r.t_ref = t;
        r.seg_t0 = t;
        r.seg_p0 = p;
        r.v = m.v;
        self.grid.set_motion(i, p, m.v, t);
        r.set_turn_rotated(m.heading, m.omega, m.rot);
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
