//! The things in the arena: robots, food items and the nest. The world owns
//! every position; a position is always `p + v (t - t_ref)`, a straight line
//! from the robot's last change of motion.

use crate::config::{Config, StartPlacement};
use crate::geometry::{wall_distance, Vec2, WALL_NORMALS};
use crate::rng::{stream, Purpose, GLOBAL};
use rand::seq::SliceRandom;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Attempts per robot before the random start placement gives up.
const PLACEMENT_ATTEMPTS: u32 = 100_000;

/// Uniform random start places, one robot after the other (random
/// sequential placement, as the reference does): a centre uniform in the
/// disc where the body fits inside the nest, rejected if closer than
/// 2r + `start_clearance` to one already placed. A cell list over the nest
/// keeps each test to the few neighbours that can clash.
fn random_start(cfg: &Config, rng: &mut ChaCha8Rng) -> Option<Vec<[f64; 2]>> {
    let c = Vec2::from(cfg.nest_center());
    let reach = cfg.nest_radius - cfg.robot_radius;
    let gap = 2.0 * cfg.robot_radius + cfg.start_clearance;
    let k = ((2.0 * reach / gap).floor() as usize).clamp(1, 4096);
    let h = 2.0 * reach / k as f64;
    let cell = |p: Vec2| -> (usize, usize) {
        let f = |x: f64| (((x + reach) / h).floor().max(0.0) as usize).min(k - 1);
        (f(p.x), f(p.y))
    };
    let mut cells: Vec<Vec<u32>> = vec![Vec::new(); k * k];
    let mut placed: Vec<Vec2> = Vec::with_capacity(cfg.n_robots);
    for _ in 0..cfg.n_robots {
        let mut ok = false;
        for _ in 0..PLACEMENT_ATTEMPTS {
            let p = Vec2::new(
                rng.random_range(-reach..=reach),
                rng.random_range(-reach..=reach),
            );
            if p.norm_squared() > reach * reach {
                continue;
            }
            let (cx, cy) = cell(p);
            let clash = (cx.saturating_sub(1)..=(cx + 1).min(k - 1)).any(|x| {
                (cy.saturating_sub(1)..=(cy + 1).min(k - 1)).any(|y| {
                    cells[y * k + x]
                        .iter()
                        .any(|&j| (placed[j as usize] - p).norm_squared() < gap * gap)
                })
            });
            if !clash {
                cells[cy * k + cx].push(placed.len() as u32);
                placed.push(p);
                ok = true;
                break;
            }
        }
        if !ok {
            return None;
        }
    }
    Some(placed.iter().map(|p| [c.x + p.x, c.y + p.y]).collect())
}

/// Fig. 1's six states.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum State {
    Wait,
    Search,
    Capture,
    Delivery,
    Return,
    Deposit,
}

impl State {
    pub const ALL: [State; 6] = [
        State::Wait,
        State::Search,
        State::Capture,
        State::Delivery,
        State::Return,
        State::Deposit,
    ];

    /// Position in [`State::ALL`], for per-state tables.
    pub fn index(self) -> usize {
        self as usize
    }

    /// Lower-case name, as in traces.
    pub fn name(self) -> &'static str {
        match self {
            State::Wait => "wait",
            State::Search => "search",
            State::Capture => "capture",
            State::Delivery => "delivery",
            State::Return => "return",
            State::Deposit => "deposit",
        }
    }

    /// Whether Fig. 1 has an arrow `self -> to`.
    pub fn may_become(self, to: State) -> bool {
        use State::*;
        matches!(
            (self, to),
            (Wait, Search)
                | (Search, Capture)
                | (Search, Return)
                | (Capture, Delivery)
                | (Capture, Search)
                | (Delivery, Deposit)
                | (Delivery, Search)
                | (Return, Wait)
                | (Deposit, Wait)
        )
    }

    /// States that move about the arena and react to obstacles (and so
    /// count and pay avoidances). Wait and Deposit stand still in the nest.
    pub fn is_mobile(self) -> bool {
        matches!(
            self,
            State::Search | State::Capture | State::Delivery | State::Return
        )
    }

    /// States whose heading aims at a goal (an item or the nest centre).
    pub fn is_goal_directed(self) -> bool {
        matches!(self, State::Capture | State::Delivery | State::Return)
    }
}

/// How a mobile robot is moving within its state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Maneuver {
    /// Straight on: a random-walk leg, or straight at the goal.
    Cruise,
    /// Rotating in place (standing) to heading `target` (unwrapped, reached
    /// at `until`); `then` is what the robot does once it faces it.
    Turn {
        target: f64,
        until: f64,
        then: AfterTurn,
    },
    /// Moving along a separating heading after an avoidance, until `until`.
    SideStep { until: f64 },
    /// Capture: driving at an item it can touch before any obstacle it sees
    /// (the reference's "target reachable"); obstacles are ignored.
    Dash,
    /// Goal-directed: one control period of the reference's proportional
    /// steering (turn rate `rate` = clamp(bearing / steer_tau), the wheels'
    /// arc over the period replaced by its chord). The body turns from
    /// `from` at `rate` while the robot moves straight along the chord
    /// (`Robot::heading` is the chord's direction); at `until` (a tick) the
    /// controller steers again. `dash`: going for a reachable item, blind.
    Steer {
        until: f64,
        /// The chord's start, when the body faced `from` (kept here, not
        /// read from the trajectory's reference time: a chord that goes on
        /// along the same velocity as the motion before it does not start
        /// a new trajectory).
        since: f64,
        from: f64,
        rate: f64,
        dash: bool,
    },
    /// Capture: a dash met a body on its flank; the robot slides along it
    /// (the part of its velocity tangent to the body) until `until`, then
    /// goes for the item again. The physics engine's push, not a manoeuvre.
    Slide { until: f64 },
    /// Deadlocked: standing, will try again at `until`.
    Stalled { until: f64 },
}

/// What follows an in-place turn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AfterTurn {
    /// Search: drive straight on the new heading (a random-walk leg).
    Walk,
    /// Drive the side-step leg on the new heading.
    SideStep,
    /// The goal is now within `goal_rotate_deg`: steer straight at it. The
    /// front cone senses during this turn (the reference's controller checks
    /// it at every step while turning toward its goal).
    Goal,
    /// Capture: straight at a reachable item, obstacles ignored.
    Dash,
}

/// What a mobile robot's IR ring watches for during a manoeuvre.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sensing {
    /// Driving: the front rays against every body and wall.
    Rays,
    /// Turning toward the goal: the sweeping front rays against standing
    /// bodies and walls.
    Sweep,
    /// Nothing starts a manoeuvre (turning away, side-stepping's turn,
    /// dashing at an item, stalled).
    Blind,
}

impl Maneuver {
    /// What the ring watches for (sensing "ir"), if the robot is mobile.
    pub fn sensing(&self) -> Sensing {
        match self {
            Maneuver::Cruise | Maneuver::SideStep { .. } => Sensing::Rays,
            Maneuver::Steer { dash: false, .. } => Sensing::Rays,
            Maneuver::Turn {
                then: AfterTurn::Goal,
                ..
            } => Sensing::Sweep,
            _ => Sensing::Blind,
        }
    }
}

/// A food item currently in the arena.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Food {
    pub id: u64,
    pub p: Vec2,
    pub t_spawn: f64,
}

/// One robot.
#[derive(Clone, Debug)]
pub struct Robot {
    pub state: State,
    pub maneuver: Maneuver,
    /// Position at `t_ref`.
    pub p: Vec2,
    pub v: Vec2,
    /// Heading at `t_ref` (radians, unwrapped), and the in-place turning
    /// rate: heading at t is `heading + omega (t - t_ref)`. A robot either
    /// translates (`omega` = 0) or rotates in place (`v` = 0).
    pub heading: f64,
    pub omega: f64,
    pub t_ref: f64,
    /// `Rotation2::new(heading)` while `omega` is 0, kept by
    /// [`Robot::set_turn`]: the predictor turns a neighbour's rays by it
    /// for every pair it tests, and a sine and cosine there cost more than
    /// the test.
    rot: nalgebra::Rotation2<f64>,
    /// Bumped at every change of trajectory or state; predictions made by
    /// other robots about this one carry it and are stale when it differs.
    pub epoch: u64,
    /// When the current state was entered.
    pub since: f64,
    /// When the robot last turned or stalled in reaction to an obstacle.
    pub last_turn: f64,
    /// When the robot's last in-place turn ended.
    pub turn_ended: f64,
    /// When the current trip (Wait -> Search) started; T2 counts from here.
    pub trip_start: f64,
    /// The item a capturing robot heads for: (food slot, item id).
    pub target: Option<(usize, u64)>,
    /// The item being carried (its id).
    pub carrying: Option<u64>,
    /// Response exponent n, fixed for the run.
    pub n: u32,
    /// Avoidances performed so far, and those not yet reported to the nest.
    pub avoidances: u64,
    pub unreported: u64,
    /// Start of the trace segment in progress.
    pub seg_t0: f64,
    pub seg_p0: Vec2,
}

/// A robot's random streams, kept apart from [`Robot`]: three ChaCha
/// generators are about 1 KB, five times the rest of the robot, and the
/// predictor reads every neighbour's kinematics on every prediction, so
/// the streams would otherwise fill the cache lines it walks.
#[derive(Clone, Debug)]
pub struct RobotStreams {
    pub heading: ChaCha8Rng,
    pub slip: ChaCha8Rng,
    pub decision: ChaCha8Rng,
}

/// Where a trajectory (at `p` at `t_ref`, velocity `v`) is at `t`: the one
/// formula every copy of a trajectory evaluates, so copies agree bit for bit.
#[inline]
pub fn position_at(p: Vec2, v: Vec2, t_ref: f64, t: f64) -> Vec2 {
    p + v * (t - t_ref)
}

impl Robot {
    /// Position at time `t`.
    #[inline]
    pub fn pos(&self, t: f64) -> Vec2 {
        position_at(self.p, self.v, self.t_ref, t)
    }

    /// Heading of the trajectory at time `t` (unwrapped): the direction of
    /// motion, or of a rotation in place.
    #[inline]
    pub fn heading_at(&self, t: f64) -> f64 {
        self.heading + self.omega * (t - self.t_ref)
    }

    /// Sets the heading at `t_ref` and the turning rate (and, for a robot
    /// that does not turn, the heading's rotation).
    #[inline]
    pub fn set_turn(&mut self, heading: f64, omega: f64) {
        self.set_turn_rotated(heading, omega, None);
    }

    /// [`Robot::set_turn`], given `Rotation2::new(heading)` when the caller
    /// has it already (a drive's velocity is that rotation's first column):
    /// kept as it is, so no second sine and cosine of the same angle.
    #[inline]
    pub(crate) fn set_turn_rotated(
        &mut self,
        heading: f64,
        omega: f64,
        rot: Option<nalgebra::Rotation2<f64>>,
    ) {
        // The kept rotation is already `Rotation2::new(heading)` when the
        // robot did not turn and keeps the same heading, bit for bit (a
        // change of state, a stop).
        let same = self.omega == 0.0 && self.heading.to_bits() == heading.to_bits();
        self.heading = heading;
        self.omega = omega;
        if omega == 0.0 {
            match rot {
                Some(rot) => self.rot = rot,
                None if same => {}
                None => self.rot = nalgebra::Rotation2::new(heading),
            }
            debug_assert_eq!(self.rot, nalgebra::Rotation2::new(heading));
        }
    }

    /// The rotation by the trajectory's heading at `t`: the kept one when
    /// the robot does not turn, bit for bit `Rotation2::new(heading_at(t))`.
    #[inline]
    pub fn rotation_at(&self, t: f64) -> nalgebra::Rotation2<f64> {
        if self.omega == 0.0 {
            debug_assert_eq!(self.rot, nalgebra::Rotation2::new(self.heading));
            self.rot
        } else {
            nalgebra::Rotation2::new(self.heading_at(t))
        }
    }

    /// The rotation by [`Robot::body_heading`] at `t`, bit for bit
    /// `Rotation2::new(body_heading(t))`.
    #[inline]
    pub fn body_rotation_at(&self, t: f64) -> nalgebra::Rotation2<f64> {
        match self.maneuver {
            Maneuver::Steer { .. } => nalgebra::Rotation2::new(self.body_heading(t)),
            _ => self.rotation_at(t),
        }
    }

    /// Where the body (and its sensors) faces at `t`: the trajectory's
    /// heading, except while steering, when the body turns along the arc
    /// whose chord the robot drives.
    #[inline]
    pub fn body_heading(&self, t: f64) -> f64 {
        match self.maneuver {
            Maneuver::Steer {
                since, from, rate, ..
            } => from + rate * (t - since),
            _ => self.heading_at(t),
        }
    }

    /// The trace segment in progress, closed at `t1`.
    pub fn segment(&self, robot: usize, t1: f64) -> crate::trace::Segment {
        crate::trace::Segment {
            robot,
            t0: self.seg_t0,
            t1,
            p0: [self.seg_p0.x, self.seg_p0.y],
            v: [self.v.x, self.v.y],
            state: self.state,
            heading: Some(self.heading),
            omega: Some(self.omega),
        }
    }
}

/// Robots, food and the nest.
pub struct World {
    pub side: f64,
    pub nest_c: Vec2,
    pub nest_r: f64,
    pub robot_r: f64,
    pub speed: f64,
    pub food_r: f64,
    pub robots: Vec<Robot>,
    /// Each robot's random streams (same index as `robots`).
    pub streams: Vec<RobotStreams>,
    pub food: Vec<Food>,
    next_food_id: u64,
    food_rng: ChaCha8Rng,
}

/// Distance tolerance for "in contact" when collecting obstacle normals.
pub const CONTACT_TOL: f64 = 1e-9;

impl World {
    /// All robots waiting in the nest (`start_placement`: uniform random
    /// places, or random sites of the start lattice) with uniform random
    /// headings; food uniform outside the nest. `None` if the random
    /// placement ran out of attempts (validation keeps the nest far from
    /// full, so this does not happen in practice).
    pub fn new(cfg: &Config, seed: u64) -> Option<Self> {
        let mut placement = stream(seed, GLOBAL, Purpose::Placement);
        let sites = match cfg.start_placement {
            StartPlacement::Lattice => {
                let mut sites = cfg.start_sites();
                assert!(sites.len() >= cfg.n_robots, "config validated");
                sites.shuffle(&mut placement);
                sites
            }
            StartPlacement::Random => random_start(cfg, &mut placement)?,
        };
        Some(Self::on_sites(cfg, seed, &sites, placement))
    }

    /// A world whose robots stand at `sites` (a scene's, placed by hand;
    /// one per robot), the rest as [`World::new`] makes it.
    pub(crate) fn at_sites(cfg: &Config, seed: u64, sites: &[[f64; 2]]) -> Self {
        Self::on_sites(cfg, seed, sites, stream(seed, GLOBAL, Purpose::Placement))
    }

    fn on_sites(cfg: &Config, seed: u64, sites: &[[f64; 2]], mut placement: ChaCha8Rng) -> Self {
        let robots = (0..cfg.n_robots)
            .map(|i| {
                let mut exp = stream(seed, i as u32, Purpose::Exponent);
                let p = Vec2::from(sites[i]);
                let heading = placement.random_range(-PI..PI);
                Robot {
                    state: State::Wait,
                    maneuver: Maneuver::Cruise,
                    p,
                    v: Vec2::zeros(),
                    heading,
                    omega: 0.0,
                    t_ref: 0.0,
                    rot: nalgebra::Rotation2::new(heading),
                    epoch: 0,
                    since: 0.0,
                    last_turn: f64::NEG_INFINITY,
                    turn_ended: f64::NEG_INFINITY,
                    trip_start: 0.0,
                    target: None,
                    carrying: None,
                    n: exp.random_range(cfg.n_min..=cfg.n_max),
                    avoidances: 0,
                    unreported: 0,
                    seg_t0: 0.0,
                    seg_p0: p,
                }
            })
            .collect();
        let streams = (0..cfg.n_robots as u32)
            .map(|i| RobotStreams {
                heading: stream(seed, i, Purpose::Heading),
                slip: stream(seed, i, Purpose::Slip),
                decision: stream(seed, i, Purpose::Decision),
            })
            .collect();
        let mut w = World {
            side: cfg.arena_side,
            nest_c: Vec2::from(cfg.nest_center()),
            nest_r: cfg.nest_radius,
            robot_r: cfg.robot_radius,
            speed: cfg.robot_speed,
            food_r: cfg.food_radius,
            robots,
            streams,
            food: Vec::with_capacity(cfg.n_food),
            next_food_id: 0,
            food_rng: stream(seed, GLOBAL, Purpose::Food),
        };
        for _ in 0..cfg.n_food {
            let f = w.new_food(0.0);
            w.food.push(f);
        }
        w
    }

    /// A fresh item, uniform over the points a robot centre can reach
    /// (`[r, L - r]^2`) whose item disc lies outside the nest.
    pub fn new_food(&mut self, t: f64) -> Food {
        let lo = self.robot_r;
        let hi = self.side - self.robot_r;
        let clear = self.nest_r + self.food_r;
        let p = loop {
            let p = Vec2::new(
                self.food_rng.random_range(lo..hi),
                self.food_rng.random_range(lo..hi),
            );
            if (p - self.nest_c).norm_squared() > clear * clear {
                break p;
            }
        };
        let id = self.next_food_id;
        self.next_food_id += 1;
        Food { id, p, t_spawn: t }
    }

    /// Whether a point is inside the nest disc.
    pub fn in_nest(&self, p: Vec2) -> bool {
        (p - self.nest_c).norm_squared() <= self.nest_r * self.nest_r
    }

    /// Outward normals of every obstacle robot `i` touches at `t`: robots
    /// among `candidates` (every robot that can be within `reach`, in the
    /// order the normals are wanted) within sensing `reach`, and walls
    /// within the body radius, into `normals` (cleared first).
    pub fn contact_normals(
        &self,
        i: usize,
        t: f64,
        reach: f64,
        candidates: &[usize],
        normals: &mut Vec<Vec2>,
    ) {
        let p = self.robots[i].pos(t);
        normals.clear();
        for &j in candidates {
            if j == i {
                continue;
            }
            let other = &self.robots[j];
            let d = p - other.pos(t);
            // Far neighbours (most of them) skip the square root; the
            // margin leaves the exact test to decide every near case.
            let gate = (reach + CONTACT_TOL) * (1.0 + 1e-9);
            if d.norm_squared() > gate * gate {
                continue;
            }
            let dist = d.norm();
            if dist <= reach + CONTACT_TOL && dist > 0.0 {
                normals.push(d / dist);
            }
        }
        for (w, n) in WALL_NORMALS.iter().enumerate() {
            if wall_distance(w, self.side, p) <= self.robot_r + CONTACT_TOL {
                normals.push(Vec2::from(*n));
            }
        }
    }
}
