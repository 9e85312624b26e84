//! Predicting each robot's next event: the earliest of its contacts (from
//! `geometry`, against the robots of its 3 x 3 grid cells and the items
//! in camera reach of its cell), its next cell crossing, its timers, and,
//! in Wait, its next candidate decision (from `sampler`). Nothing here
//! changes the world; only the calendar and the robot's decision stream
//! move.
//!
//! With the IR ring, sensing is not symmetric (robot a's rays may meet b
//! long before b's meet a), so for each neighbour the prediction looks both
//! ways: this robot's front rays against the neighbour's body, and the
//! neighbour's against this one's (held here with `reverse`). Whichever of
//! the pair was predicted last then holds the pair's next sensing event in
//! either direction, as it holds their next contact.
//!
//! Every geometric prediction is computed from the two trajectories as
//! they are, at a reference instant fixed by them (the later of the two
//! trajectories' start times, or of the trajectory and the item's spawn),
//! never from "now": re-predicting a robot whose motion has not changed
//! gives the same times bit for bit. So the extra re-predictions the grid
//! causes (at cell crossings) cannot change a run, and a run is the same
//! whatever the number of cells. Ties between candidates break by time,
//! then kind rank, then partner id, never by the order the grid lists them.

use crate::config::SensingModel;
use crate::event_queue::{Event, EventKey};
use crate::geometry::{
    all_in_disc_lower_bound, all_in_disc_span, angle_span, below_span, box_entry, capsule_span,
    disc_contact, disc_span, entry_lower_bound, point_enters_disc, ray_disc_half_width,
    ray_wall_half_width, turning_all_in_disc_span, wall_contact, wall_distance, Span, Vec2,
    WALL_NORMALS,
};
use crate::grid::Member;
use crate::ir_ring::Ring;
use crate::sampler::next_candidate;
use crate::sim::Sim;
use crate::world::{Maneuver, Robot, Sensing, State};

/// How a robot's ring is watching, for predictions: its front rays fixed
/// (driving), sweeping (turning toward its goal), or not at all.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Watch {
    Rays,
    Sweep,
    Off,
}

fn watch(r: &Robot) -> Watch {
    if !r.state.is_mobile() {
        return Watch::Off;
    }
    match r.maneuver.sensing() {
        Sensing::Rays if r.v != Vec2::zeros() => Watch::Rays,
        Sensing::Sweep if r.omega != 0.0 => Watch::Sweep,
        _ => Watch::Off,
    }
}

/// When a robot's controller acts on a cue that holds over a span of time:
/// at the span's start (exact), or, with `sampled_control`, at the first
/// control tick within it (the reference's 10 Hz controller reads its
/// sensors at ticks; a cue that comes and goes between two ticks is never
/// seen). Never before `now`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Cues {
    pub period: f64,
    pub sampled: bool,
    pub now: f64,
}

impl Cues {
    /// The action time for a cue holding on `span`, measured from `t0`.
    /// Exact: the span's start, if any of it is still to come (a cue that
    /// only grazes, for an instant, is not acted on). Sampled: the first
    /// tick in it.
    pub fn when(&self, t0: f64, span: Span) -> Option<f64> {
        let start = (t0 + span.start).max(self.now);
        let end = t0 + span.end;
        if !self.sampled {
            return (start < end).then_some(start);
        }
        let t = crate::sim::tick_at_or_after(start, self.period);
        (t <= end).then_some(t)
    }

    /// How far before a span's start the controller may act on it: a
    /// sampled controller's tick within `TICK_SLACK` of a tick is that
    /// tick (`sim::tick_index`), so ten of those slacks (none when exact).
    pub fn slack(&self) -> f64 {
        if self.sampled {
            10.0 * crate::sim::TICK_SLACK * self.period
        } else {
            0.0
        }
    }

    /// When the controller finds that a cue holding until `end` (from
    /// `t0`) is over: at `end` (exact) or the first tick after it.
    pub fn after(&self, t0: f64, end: f64) -> Option<f64> {
        let end = t0 + end;
        if !end.is_finite() {
            return None;
        }
        let t = if self.sampled {
            crate::sim::tick_after(end, self.period)
        } else {
            end
        };
        Some(t.max(self.now))
    }
}

fn earliest(times: impl Iterator<Item = Option<f64>>) -> Option<f64> {
    times.flatten().min_by(f64::total_cmp)
}

/// When (from `t0`) driving robot `a`'s controller acts on its front rays
/// meeting robot `b`'s body, positions and `a`'s heading taken at `t0`;
/// `None` also when that comes after `limit` (the caller's best so far).
///
/// A ray's capsule lies inside the box about it (`geometry::ray_box`, no square
/// root), and every front ray's box inside the ring's front box, so a pair
/// whose front box is entered after `limit`, and then a ray whose box is
/// entered after `limit` or after the earliest ray found so far, is
/// skipped without its capsule query: the answer is the same, bit for bit,
/// whenever it is at most `limit`.
fn rays_meet_body(
    ring: &Ring,
    cues: Cues,
    a: &Robot,
    b: &Robot,
    t0: f64,
    limit: f64,
) -> Option<f64> {
    let q = b.pos(t0) - a.pos(t0);
    let w = b.v - a.v;
    let rot = a.rotation_at(t0);
    // The boxes are gates, taken in the ring's frame: one rotation of the
    // relative motion instead of one per ray, and no ray is turned into
    // the world unless its capsule is asked.
    let (qr, wr) = (
        rot.inverse_transform_vector(&q),
        rot.inverse_transform_vector(&w),
    );
    let (along, half) = ring.front_box;
    let front = box_entry(qr, wr, along, half)?;
    if (t0 + front).max(cues.now) > limit {
        return None;
    }
    // A cue is acted on at or after its span's start, and not before now,
    // so a ray matters only if the body enters its box by `first.min(limit)`:
    // while that is finite, only if the relative path up to then, a
    // segment (`path_to`), meets the box.
    let path_to = |bound: f64| {
        // Widened by a relative 1e-9: the box's margin covers what is left.
        let dt = (bound - t0).max(0.0) * (1.0 + 1e-9);
        dt.is_finite().then(|| qr + wr * dt)
    };
    let mut first = f64::INFINITY;
    let mut end = path_to(limit);
    for &k in &ring.front {
        let met = match end {
            Some(to) => ring.ray_box_met(k, qr, to),
            None => ring.ray_box_entry(k, qr, wr).is_some(),
        };
        if !met {
            continue;
        }
        let u = ring.dir(k, &rot);
        let (s, e) = ring.segment_along(u);
        if let Some(t) = capsule_span(q, w, s, e, ring.body).and_then(|c| cues.when(t0, c)) {
            if t < first.min(limit) {
                end = path_to(t);
            }
            first = first.min(t);
        }
    }
    (first.is_finite() && first <= limit).then_some(first)
}

/// When (from `t0`, before the turn ends at `until`) turning robot `a`'s
/// controller acts on its front rays sweeping onto standing robot `b`.
fn sweep_meets_body(
    ring: &Ring,
    cues: Cues,
    a: &Robot,
    b: &Robot,
    t0: f64,
    until: f64,
) -> Option<f64> {
    let d = b.pos(t0) - a.pos(t0);
    let half = ray_disc_half_width(d.norm(), ring.s0, ring.s1, ring.body)?;
    let beta = d.y.atan2(d.x);
    let h = a.heading_at(t0);
    earliest(ring.front.iter().map(|&k| {
        cues.when(
            t0,
            angle_span(h + ring.angles[k], a.omega, beta, half, until - t0)?,
        )
    }))
}

/// When robot `r`'s controller acts on its front rays meeting wall `w`:
/// driving, the rays' reach toward the wall is fixed and the distance to it
/// linear; turning, the rays sweep onto it. Driving, `None` also for a wall
/// that cannot be met before `bound` (the caller's best so far).
fn rays_meet_wall(
    ring: &Ring,
    cues: Cues,
    r: &Robot,
    watch: Watch,
    (w, side): (usize, f64),
    until: f64,
    bound: f64,
) -> Option<f64> {
    let n_in = Vec2::from(WALL_NORMALS[w]);
    let d = wall_distance(w, side, r.p);
    match watch {
        Watch::Rays => {
            let rate = r.v.dot(&n_in);
            // No front ray reaches beyond `s1`: a wall further away that the
            // robot is not closing on is never met (the query would say so).
            if d > ring.s1 && rate >= 0.0 {
                return None;
            }
            // Closing from beyond `s1`, the rays' reach is met no earlier
            // than the time the wall comes within `s1` (widened by a
            // relative 1e-9 over the reach's rounding): the division and the
            // sum round monotonically, so this is a lower bound in floating
            // point too, and a sampled controller acts at most a tick's
            // slack before it. Such a wall spares
            // the ten rays' reach below.
            let far = ring.s1 * (1.0 + 1e-9);
            if d > far && rate < 0.0 && r.t_ref + (far - d) / rate > bound + cues.slack() {
                return None;
            }
            let reach = ring.front_extent(&r.rotation_at(r.t_ref), -n_in);
            cues.when(r.t_ref, below_span(d, rate, reach)?)
        }
        Watch::Sweep => {
            let half = ray_wall_half_width(d, ring.s1)?;
            let beta = Ring::wall_direction(w);
            earliest(ring.front.iter().map(|&k| {
                let span = angle_span(
                    r.heading + ring.angles[k],
                    r.omega,
                    beta,
                    half,
                    until - r.t_ref,
                )?;
                cues.when(r.t_ref, span)
            }))
        }
        Watch::Off => None,
    }
}

fn turn_end(r: &Robot) -> f64 {
    match r.maneuver {
        Maneuver::Turn { until, .. } => until,
        _ => r.t_ref,
    }
}

/// The earliest candidate so far, by (time, tie rank, actor, partner):
/// the calendar's order ([`EventKey`]), with the partner standing for the
/// slot (a wall, an item, another robot).
struct Earliest {
    slot: usize,
    best: Option<(f64, Event, u64)>,
}

impl Earliest {
    fn new(slot: usize) -> Self {
        Earliest { slot, best: None }
    }

    /// Whether a candidate at `t` or later could still become the earliest
    /// (one at exactly the best time may win its tie).
    fn may_beat(&self, t: f64) -> bool {
        t <= self.bound()
    }

    /// The latest time a candidate may have and still become the earliest.
    fn bound(&self) -> f64 {
        self.best.map_or(f64::INFINITY, |(bt, _, _)| bt)
    }

    /// Inlined: called for every candidate (a dozen per prediction), and
    /// most calls lose on their time alone.
    #[inline(always)]
    fn offer(&mut self, t: f64, ev: Event, partner: u64) {
        let slot = self.slot;
        // A reverse ray contact's actor is the other robot, not the slot's.
        let order = |e: &Event, p: u64| (e.rank(), e.actor_partner(slot).0, p);
        let better = match self.best {
            None => true,
            Some((bt, be, bp)) => t < bt || (t == bt && order(&ev, partner) < order(&be, bp)),
        };
        if better {
            self.best = Some((t, ev, partner));
        }
    }
}

/// Whether anything of the pair (`a`, `b`), motions taken at `t0`, can
/// come before `best`: every pair event of the IR robot (a body contact at
/// two radii, a ray meeting a body) needs the centres within the rays'
/// reach, so the first time the relative motion brings them there bounds
/// them all from below. The reach is widened by a relative 1e-9, far above
/// the rounding of the queries it bounds, so the bound never cuts a
/// candidate that would have won: skipping keeps runs bit for bit.
fn pair_may_beat(ring: &Ring, best: &Earliest, now: f64, a: &Robot, b: &Member, t0: f64) -> bool {
    let q = b.pos(t0) - a.pos(t0);
    let gate = ring.reach() * (1.0 + 1e-9);
    // Most pairs are told apart without the square root: never within
    // reach, or not before `best`. (A pair outside reach and parting may
    // still have a span, in the past: nothing of it can come, either.)
    match entry_lower_bound(q, b.v - a.v, Vec2::zeros(), gate) {
        Some(dt) if best.may_beat((t0 + dt).max(now)) => {}
        _ => return false,
    }
    match disc_span(q, b.v - a.v, Vec2::zeros(), gate) {
        None => false,
        Some(span) => best.may_beat((t0 + span.start).max(now)),
    }
}

/// A waiting robot's drawn candidate decision: the wait it belongs to (its
/// start), the bound it was drawn under (its acceptance divides by it), and
/// its tick (`None`: none before the mission ends).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Drawn {
    since: f64,
    pub(crate) p_bar: f64,
    tick: Option<u64>,
}

impl Sim<'_> {
    /// Replaces robot `i`'s pending event with its earliest prediction.
    pub(crate) fn predict(&mut self, i: usize) {
        let now = self.now.t;
        let mut best = Earliest::new(i);
        let r = &self.world.robots[i];
        let v = r.v;
        let cell = self.grid.robot_cell(i);

        if v != Vec2::zeros() {
            for w in 0..4 {
                if let Some(dt) = wall_contact(w, self.world.side, self.world.robot_r, r.p, v) {
                    best.offer(
                        (r.t_ref + dt).max(now),
                        Event::WallContact { wall: w },
                        w as u64,
                    );
                }
            }
            if let Some((tc, to)) = self.grid.next_crossing(cell, r.p, v, r.t_ref) {
                best.offer(tc.max(now), Event::CellCross { to }, 0);
            }
        }
        match r.maneuver {
            Maneuver::SideStep { until } => best.offer(until.max(now), Event::SideStepEnd, 0),
            Maneuver::Stalled { until } => best.offer(until.max(now), Event::Retry, 0),
            Maneuver::Turn { until, .. } => best.offer(until.max(now), Event::TurnEnd, 0),
            Maneuver::Slide { until } | Maneuver::Steer { until, .. } => {
                best.offer(until.max(now), Event::SideStepEnd, 0)
            }
            Maneuver::Cruise | Maneuver::Dash => {}
        }
        // A sampled controller checks, at every tick of a side-step in
        // Capture, whether its item has become reachable (the reference
        // does so before going on with the side-step).
        if let (State::Capture, Maneuver::SideStep { .. }, true) =
            (r.state, r.maneuver, self.cfg.sampled_control)
        {
            best.offer(self.next_poll(i), Event::Poll, 0);
        }
        let gives_up = self.cfg.capture_gives_up;
        if r.state == State::Search || r.state == State::Capture && gives_up {
            let t2 = if self.cfg.sampled_control {
                crate::sim::ticks_later(r.trip_start, self.t2, self.cfg.control_period)
            } else {
                r.trip_start + self.t2
            };
            best.offer(t2.max(now), Event::SearchTimeout, 0);
        }
        // The rays' walls after the timers, whose times bound them (see
        // `rays_meet_wall`; the order of offers never decides a tie).
        if self.cfg.sensing == SensingModel::Ir {
            let mine = watch(r);
            if mine != Watch::Off {
                let cues = self.cues();
                let until = turn_end(r);
                for w in 0..4 {
                    let wall = (w, self.world.side);
                    let bound = best.bound();
                    if let Some(t) = rays_meet_wall(&self.ring, cues, r, mine, wall, until, bound) {
                        best.offer(t.max(now), Event::RayWall { wall: w }, w as u64);
                    }
                }
            }
        }
        let ir = self.cfg.sensing == SensingModel::Ir;
        let cues = self.cues();
        // When the controller acts on a cue holding on a span (the IR robot:
        // sampled or exact), or when the cue starts (the contact robot).
        let enters = |p: Vec2, v: Vec2, c: Vec2, radius: f64, t0: f64| -> Option<f64> {
            if ir {
                cues.when(t0, disc_span(p, v, c, radius)?)
            } else {
                point_enters_disc(p, v, c, radius).map(|dt| (t0 + dt).max(now))
            }
        };
        match r.state {
            State::Search => {
                // The item that enters camera range first; among items already
                // in range, the nearest; then the lowest slot.
                let mut seen: Option<(f64, f64, usize)> = None;
                for k in self.grid.food_near(cell) {
                    let f = &self.world.food[k];
                    let t0 = r.t_ref.max(f.t_spawn);
                    // An item entered after both the earliest so far and
                    // the best candidate can neither be seen first nor win.
                    let limit = seen.map_or(best.bound(), |s| s.0.min(best.bound()));
                    let p = r.pos(t0);
                    match entry_lower_bound(p, v, f.p, self.camera) {
                        Some(dt) if (t0 + dt).max(now) <= limit => {}
                        _ => continue,
                    }
                    if let Some(te) = enters(p, v, f.p, self.camera, t0) {
                        let d2 = (f.p - r.pos(te)).norm_squared();
                        if seen.is_none_or(|s| (te, d2, k) < s) {
                            seen = Some((te, d2, k));
                        }
                    }
                }
                if let Some((te, _, k)) = seen {
                    let item = self.world.food[k].id;
                    best.offer(te, Event::FoodSeen { slot: k, item }, k as u64);
                }
            }
            State::Capture => {
                if let Some((slot, item)) = r.target {
                    let f = &self.world.food[slot];
                    let t0 = r.t_ref.max(f.t_spawn);
                    if let Some(t) = enters(r.pos(t0), v, f.p, self.touch, t0) {
                        best.offer(t, Event::FoodTouched { slot, item }, slot as u64);
                    }
                    // Out of range once the camera's span ends (a robot that
                    // does not move keeps what it saw).
                    let left = disc_span(r.pos(t0), v, f.p, self.camera).map_or(0.0, |s| s.end);
                    let gone = cues.after(t0, left);
                    if let (true, Some(t)) = (gives_up, gone) {
                        best.offer(t, Event::FoodOutOfRange { slot, item }, slot as u64);
                    }
                }
            }
            State::Delivery | State::Return => {
                // Arrived: every ground sensor on the nest.
                let (c, nest_r) = (self.world.nest_c, self.world.nest_r);
                let arrival = if let (false, [o]) = (ir, self.ground.as_slice()) {
                    let p = r.p + r.rotation_at(r.t_ref) * o;
                    point_enters_disc(p, v, c, nest_r).map(|dt| (r.t_ref + dt).max(now))
                } else {
                    let span = if r.omega != 0.0 {
                        let horizon = turn_end(r) - r.t_ref;
                        let g = &self.ground;
                        turning_all_in_disc_span(r.p, g, r.heading, r.omega, c, nest_r, horizon)
                    } else {
                        let rot = r.rotation_at(r.t_ref);
                        // Extended in place: `collect` built the vector
                        // and then moved it (a `memcpy`).
                        let mut points = smallvec::SmallVec::<[Vec2; 8]>::new();
                        points.extend(self.ground.iter().map(|o| r.p + rot * o));
                        // Gated: an arrival is acted on no earlier than
                        // its span's start, less a tick's slack, so one
                        // whose bound is after the best candidate (mostly
                        // the steering tick or a cell crossing) cannot win
                        // and its four square roots are spared.
                        match all_in_disc_lower_bound(&points, v, c, nest_r) {
                            Some(dt) if (r.t_ref + dt).max(now) <= best.bound() + cues.slack() => {
                                all_in_disc_span(&points, v, c, nest_r)
                            }
                            _ => None,
                        }
                    };
                    span.and_then(|s| cues.when(r.t_ref, s))
                };
                if let Some(t) = arrival {
                    best.offer(t, Event::NestEntered, 0);
                }
            }
            State::Deposit => best.offer(
                if self.cfg.sampled_control {
                    let period = self.cfg.control_period;
                    crate::sim::ticks_later(r.since, self.cfg.deposit_time, period).max(now)
                } else {
                    (r.since + self.cfg.deposit_time).max(now)
                },
                Event::DepositDone,
                0,
            ),
            State::Wait => {}
        }
        // Robot pairs last: the robot's own candidates above bound them, and
        // most pairs cannot beat that bound (see `pair_may_beat`).
        self.predict_pairs(i, &mut best);
        self.geo[i] = best.best.map(|(t, ev, _)| (t, ev));
        if self.world.robots[i].state == State::Wait {
            self.predict_decision(i);
        } else {
            self.schedule_best(i, None);
        }
    }

    /// Offers robot `i`'s pair candidates (contacts, and with the IR ring
    /// rays meeting bodies either way) to `best`.
    fn predict_pairs(&self, i: usize, best: &mut Earliest) {
        let now = self.now.t;
        let r = &self.world.robots[i];
        let v = r.v;
        let cell = self.grid.robot_cell(i);
        // Robot pairs: one of the two robots always holds the pair's next
        // contact (the one predicted last); the grid lists every robot that
        // can be reached before this one leaves its cell.
        if self.cfg.sensing == SensingModel::Contact {
            for m in self.grid.members_near(cell) {
                let j = m.id as usize;
                if j == i || m.v == v {
                    continue;
                }
                let t0 = r.t_ref.max(m.t_ref);
                let (p, q) = (r.pos(t0), m.pos(t0));
                match entry_lower_bound(q - p, m.v - v, Vec2::zeros(), self.reach) {
                    Some(dt) if best.may_beat((t0 + dt).max(now)) => {}
                    _ => continue,
                }
                if let Some(dt) = disc_contact(p, v, q, m.v, self.reach) {
                    best.offer(
                        (t0 + dt).max(now),
                        Event::RobotContact {
                            other: j,
                            other_epoch: self.world.robots[j].epoch,
                        },
                        j as u64,
                    );
                }
            }
        } else {
            let ring = &self.ring;
            let cues = self.cues();
            let mine = watch(r);
            for m in self.grid.members_near(cell) {
                let j = m.id as usize;
                if j == i {
                    continue;
                }
                let t0 = r.t_ref.max(m.t_ref);
                if !pair_may_beat(ring, best, now, r, m, t0) {
                    continue;
                }
                let o = &self.world.robots[j];
                let body = if o.v == v {
                    None
                } else {
                    disc_contact(r.pos(t0), v, o.pos(t0), o.v, 2.0 * self.world.robot_r)
                        .map(|dt| t0 + dt)
                };
                if let Some(t) = body {
                    let ev = Event::BodyContact {
                        other: j,
                        other_epoch: o.epoch,
                    };
                    best.offer(t.max(now), ev, j as u64);
                }
                let theirs = watch(o);
                for (seer, seen, w, reverse) in [(r, o, mine, false), (o, r, theirs, true)] {
                    let t = match w {
                        Watch::Rays => rays_meet_body(ring, cues, seer, seen, t0, best.bound()),
                        Watch::Sweep if seen.v == Vec2::zeros() => {
                            sweep_meets_body(ring, cues, seer, seen, t0, turn_end(seer))
                        }
                        _ => None,
                    };
                    if let Some(t) = t {
                        let ev = Event::RaySees {
                            other: j,
                            other_epoch: o.epoch,
                            reverse,
                        };
                        best.offer(t.max(now), ev, j as u64);
                    }
                }
            }
        }
    }

    /// The first tick at which robot `i` has not yet polled (later than
    /// the current event in the total order).
    fn next_poll(&self, i: usize) -> f64 {
        let period = self.cfg.control_period;
        let k = crate::sim::tick_index(self.now.t, period);
        let key = EventKey::at(k * period, Event::POLL_RANK, i);
        if key > self.now {
            k * period
        } else {
            (k + 1.0) * period
        }
    }

    /// How this robot's controller turns cue spans into action times now.
    pub(crate) fn cues(&self) -> Cues {
        Cues {
            period: self.cfg.control_period,
            sampled: self.cfg.sampled_control,
            now: self.now.t,
        }
    }

    /// Draws waiting robot `i`'s next candidate decision against the
    /// current box bound and schedules the earlier of it and the robot's
    /// geometric prediction (kept from its last full prediction: the robot
    /// has not moved since, so that prediction still stands).
    pub(crate) fn predict_decision(&mut self, i: usize) {
        let decision = self.next_decision(i);
        self.schedule_best(
            i,
            decision.map(|k| (self.cfg.tick_time(k), Event::Decision { tick: k })),
        );
    }

    fn schedule_best(&mut self, i: usize, decision: Option<(f64, Event)>) {
        let mut best = Earliest::new(i);
        if let Some((t, ev)) = self.geo[i] {
            best.offer(t, ev, 0);
        }
        if let Some((t, ev)) = decision {
            best.offer(t, ev, 0);
        }
        match best.best {
            Some((te, ev, _)) => self.calendar.schedule(i, te, ev),
            None => self.calendar.cancel(i),
        }
    }

    /// The first tick not yet drawn by waiting robot `i`: later than the
    /// current event in the total order of events (a decision at the current
    /// instant is drawn at [`Event::DECISION_RANK`] in slot order).
    fn first_undrawn_tick(&self, i: usize) -> u64 {
        let dt = self.cfg.control_period;
        // `as u64` floors whatever the sign (negatives, NaN: 0), with no
        // library call.
        let mut k = ((self.now.t / dt) as u64).saturating_sub(1);
        loop {
            let key = EventKey::at(self.cfg.tick_time(k), Event::DECISION_RANK, i);
            if key > self.now {
                return k;
            }
            k += 1;
        }
    }

    /// The next candidate tick of waiting robot `i`: Bernoulli(`p_bar`)
    /// thinning from the first undrawn tick after T1 (draws start once the
    /// robot has waited more than T1), with `p_bar` the box bound of this
    /// robot (`Sim::decision_bound`). The candidate is accepted or not when
    /// its tick comes (`Sim::try_decision`).
    fn next_decision(&mut self, i: usize) -> Option<u64> {
        let since = self.world.robots[i].since;
        let mut k_t1 = ((since + self.t1) / self.cfg.control_period) as u64;
        while self.cfg.tick_time(k_t1) - since <= self.t1 {
            k_t1 += 1;
        }
        let from = k_t1.max(self.first_undrawn_tick(i));
        let until = self.cfg.mission_steps;
        if from >= until {
            return None;
        }
        let p_bar = self.decision_bound(i);
        // The candidate already drawn in this wait stands while its bound
        // still holds (the new bound is no higher: reports only lower it),
        // and is accepted against that bound. Thinning is memoryless, so a
        // fresh draw would be as valid; keeping it makes the decision
        // stream independent of how often the robot is re-predicted.
        if let Some(d) = self.drawn[i] {
            let holds = d.since == since && p_bar <= d.p_bar;
            if holds && d.tick.is_none_or(|k| k >= from) {
                return d.tick;
            }
        }
        let tick = next_candidate(&mut self.world.streams[i].decision, from, until, p_bar);
        self.drawn[i] = Some(Drawn { since, p_bar, tick });
        tick
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;
    use nalgebra::Rotation2;
    use rand::{Rng, SeedableRng};

    /// The driving wall gate of `rays_meet_wall` bounds the rays' own
    /// answer from below, in floating point: on 200,000 random approaches
    /// from beyond the rays' reach (a third of them from just beyond it),
    /// at any heading and time, `t_ref + (s1 (1 + 1e-9) - d) / rate` is at
    /// most the time the query's span starts.
    #[test]
    fn the_wall_gate_is_a_lower_bound() {
        let ring = Ring::new(&Config::default());
        let far = ring.s1 * (1.0 + 1e-9);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        for k in 0..200_000 {
            let w = rng.random_range(0..4);
            let n_in = Vec2::from(WALL_NORMALS[w]);
            let rot = Rotation2::new(rng.random_range(-4.0..4.0));
            let d = if k % 3 == 0 {
                far * (1.0 + rng.random_range(0.0..1e-12))
            } else {
                far + rng.random_range(0.0..50.0)
            };
            let rate = -rng.random_range(1e-9..0.5);
            let t_ref = rng.random_range(0.0..5e3);
            let reach = ring.front_extent(&rot, -n_in);
            let Some(span) = below_span(d, rate, reach) else {
                continue;
            };
            assert!(
                t_ref + (far - d) / rate <= t_ref + span.start,
                "{d} {rate} {reach}"
            );
        }
    }
}
