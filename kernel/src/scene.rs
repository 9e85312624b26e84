//! Scenes: a few robots placed by hand and run by the kernel's own
//! controller, for what the mean-field model must know of one robot's
//! manoeuvres and no closed form gives. The first scene is a loaded
//! foot-bot threading the crowd that stands on the nest's rim: its IR ring,
//! its in-place turns onto the reference's heading grid, its side-steps and
//! its ground sensors are the kernel's, so the model's rim (docs/model.md
//! §13.2, "Threading the crowd") is the robot's, not a sketch of it.
//!
//! A scene is a pure function of its inputs, like a run: the crowd does
//! not decide (F is held above F_d, where every P_f is 0), and nothing
//! moves but the one robot followed. The second scene sends one of the
//! crowd off on a trip with an item in view: its capture out through the
//! crowd. The third sends one off with nothing to see: how long it takes
//! to leave the nest past the others.

use crate::allocation::Policy;
use crate::config::Config;
use crate::geometry::Vec2;
use crate::sim::{RunError, RunOptions, Sim};
use crate::trace::{EventKind, NoTrace, Record, TraceSink};
use crate::world::{State, World};
use crate::PolicyKind;

/// What became of one arrival at the crowd.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arrival {
    /// When (s from the start) all its ground sensors were on the nest;
    /// `None` if not within the horizon.
    pub in_nest_s: Option<f64>,
    /// Avoidances it made until then (or until the horizon).
    pub avoidances: u64,
    /// Where it is then (in the nest, its centre is where it waits).
    pub at: Vec2,
}

/// One loaded robot of `cfg` starting at `start`, heading for the nest
/// centre, with robots of `cfg` standing (waiting) at `standing`, followed
/// until it is in the nest or `horizon` seconds have passed. `seed` feeds
/// the robots' streams (the foot-bot's turn slip); the crowd's places are
/// the caller's.
pub fn rim_arrival(
    cfg: &Config,
    standing: &[Vec2],
    start: Vec2,
    horizon: f64,
    seed: u64,
) -> Result<Arrival, RunError> {
    let mut c = scene_config(cfg, standing.len() + 1, horizon);
    // Once in, the arrival stays in Deposit, so its `since` is its arrival.
    c.deposit_time = 2.0 * horizon + 1.0;
    let mut world = World::new(&c, seed).ok_or(RunError::Placement(c.n_robots))?;
    let at: Vec<Vec2> = std::iter::once(start)
        .chain(standing.iter().copied())
        .collect();
    place(&mut world, &at);
    let policy: Box<dyn Policy> = PolicyKind::Frtm.build(&c, seed);
    let mut sink = NoTrace;
    let mut sim = Sim::with_world(&c, policy, world, &mut sink, RunOptions::default());
    sim.carry_home(0, 0);
    sim.start(seed);
    sim.run_loop()?;
    let r = &sim.world.robots[0];
    let in_nest_s = (r.state == State::Deposit).then_some(r.since);
    Ok(Arrival {
        in_nest_s,
        avoidances: r.avoidances,
        at: r.pos(in_nest_s.unwrap_or(horizon)),
    })
}

/// What became of one capture from the rim.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RimCapture {
    /// When (s from the start) the robot grabbed the item; `None` if not
    /// within the horizon.
    pub grab_s: Option<f64>,
    /// Its avoidances until then (or until the horizon).
    pub avoidances: u64,
}

/// Robot 0 of `standing` (all waiting on the rim) sets off on a trip as a
/// successful decision sends a robot off, with one item in view at
/// `item`; the others stay. Followed until it grabs the item or `horizon`
/// seconds have passed: how long a capture that starts in the crowd takes
/// to get out to its item.
pub fn rim_capture(
    cfg: &Config,
    standing: &[Vec2],
    item: Vec2,
    horizon: f64,
    seed: u64,
) -> Result<RimCapture, RunError> {
    let mut c = scene_config(cfg, standing.len(), horizon);
    c.n_food = 1;
    let mut sink = GrabWatch::default();
    depart_from_crowd(&c, standing, seed, |w| w.food[0].p = item, &mut sink)?;
    Ok(RimCapture {
        grab_s: sink.grab_s,
        avoidances: sink.avoidances,
    })
}

/// What became of one departure from the rim with nothing to see.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RimExit {
    /// When (s from the start) its centre was first beyond the radius
    /// asked; `None` if not within the horizon.
    pub out_s: Option<f64>,
    /// Its avoidances until then (or until the horizon).
    pub avoidances: u64,
}

/// Robot 0 of `standing` (all waiting on the rim) sets off on a trip as a
/// successful decision sends a robot off, in an arena with no items; the
/// others stay. Followed until its centre is beyond `radius` of the nest
/// centre or `horizon` seconds have passed: how long a departure takes to
/// leave the nest through the crowd on its rim.
pub fn rim_exit(
    cfg: &Config,
    standing: &[Vec2],
    radius: f64,
    horizon: f64,
    seed: u64,
) -> Result<RimExit, RunError> {
    let mut c = scene_config(cfg, standing.len(), horizon);
    c.n_food = 0;
    let mut sink = ExitWatch {
        centre: Vec2::from(c.nest_center()),
        radius,
        out_s: None,
        avoid_times: Vec::new(),
    };
    depart_from_crowd(&c, standing, seed, |_| {}, &mut sink)?;
    // A segment is traced when it ends, after the avoidances in it.
    let out_s = sink.out_s;
    let until = out_s.unwrap_or(f64::INFINITY);
    Ok(RimExit {
        out_s,
        avoidances: sink.avoid_times.iter().filter(|&&t| t <= until).count() as u64,
    })
}

/// Robot 0's first time beyond `radius` of `centre`, from its segments,
/// and the times of its avoidances.
struct ExitWatch {
    centre: Vec2,
    radius: f64,
    out_s: Option<f64>,
    avoid_times: Vec<f64>,
}

impl TraceSink for ExitWatch {
    fn enabled(&self) -> bool {
        true
    }

    fn write(&mut self, record: &Record) {
        match record {
            Record::Event(e) if e.robot == Some(0) && e.kind == EventKind::Avoid => {
                self.avoid_times.push(e.t)
            }
            Record::Segment(g) if g.robot == 0 && self.out_s.is_none() => {
                let q = Vec2::from(g.p0) - self.centre;
                let v = Vec2::from(g.v);
                let c = q.norm_squared() - self.radius * self.radius;
                if c > 0.0 {
                    self.out_s = Some(g.t0);
                    return;
                }
                // |q + v s| = radius for s >= 0, within the segment.
                let (a, b) = (v.norm_squared(), q.dot(&v));
                if a > 0.0 {
                    let s = (-b + (b * b - a * c).max(0.0).sqrt()) / a;
                    if g.t0 + s <= g.t1 {
                        self.out_s = Some(g.t0 + s);
                    }
                }
            }
            _ => {}
        }
    }
}

/// Robot 0's first grab, and its avoidances before it.
#[derive(Default)]
struct GrabWatch {
    grab_s: Option<f64>,
    avoidances: u64,
}

impl TraceSink for GrabWatch {
    fn enabled(&self) -> bool {
        true
    }

    fn write(&mut self, record: &Record) {
        if let Record::Event(e) = record {
            if e.robot != Some(0) || self.grab_s.is_some() {
                return;
            }
            match e.kind {
                EventKind::Grab => self.grab_s = Some(e.t),
                EventKind::Avoid => self.avoidances += 1,
                _ => {}
            }
        }
    }
}

/// Robot 0 of a crowd placed by hand at `standing` (all waiting, facing
/// the centre) sets off as a successful decision sends a robot off, the
/// world's items as `items` leaves them; run to the end of `c`'s mission
/// with `sink` watching.
fn depart_from_crowd(
    c: &Config,
    standing: &[Vec2],
    seed: u64,
    items: impl FnOnce(&mut World),
    sink: &mut dyn TraceSink,
) -> Result<(), RunError> {
    // Placed by hand: a crowd larger than the start's random placement
    // fits in the nest still stands where the chain put it.
    let sites: Vec<[f64; 2]> = standing.iter().map(|p| [p.x, p.y]).collect();
    let mut world = World::at_sites(c, seed, &sites);
    place(&mut world, standing);
    items(&mut world);
    let policy: Box<dyn Policy> = PolicyKind::Frtm.build(c, seed);
    let mut sim = Sim::with_world(c, policy, world, sink, RunOptions::default());
    sim.depart(0);
    sim.start(seed);
    sim.run_loop()
}

/// A scene's config: `n` robots, a mission of `horizon`, and F held so
/// far above F_d that nobody decides (S <= 0 throughout).
fn scene_config(cfg: &Config, n: usize, horizon: f64) -> Config {
    let mut c = cfg.clone();
    c.n_robots = n;
    c.mission_steps = (horizon / c.control_period).ceil().max(1.0) as u64;
    c.initial_food = c.desired_food.max(c.buffer_food) + 1e6;
    c
}

/// Robots at `at` (in order), each facing the nest centre.
fn place(world: &mut World, at: &[Vec2]) {
    let centre = world.nest_c;
    for (r, &p) in world.robots.iter_mut().zip(at) {
        let to_centre = centre - p;
        r.p = p;
        r.seg_p0 = p;
        r.set_turn(to_centre.y.atan2(to_centre.x), 0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn foot_bot() -> Config {
        Config::from_json(include_str!("../../fixtures/paper-L4.json")).unwrap()
    }

    /// Without a crowd the arrival drives straight in: the rim's distance
    /// plus the ground sensors' depth, at the robot's speed, to within a
    /// control tick or two (the controller acts on ticks).
    #[test]
    fn an_arrival_with_no_crowd_drives_straight_in() {
        let cfg = foot_bot();
        let c = Vec2::from(cfg.nest_center());
        let start = c + Vec2::new(cfg.nest_radius + 0.3, 0.0);
        let a = rim_arrival(&cfg, &[], start, 30.0, 1).unwrap();
        let depth = cfg.ground_sensors[0][0];
        let expected = (0.3 + depth) / cfg.robot_speed;
        let t = a.in_nest_s.expect("in the nest");
        assert!(
            (t - expected).abs() <= 2.0 * cfg.control_period,
            "{t} vs {expected}"
        );
        assert_eq!(a.avoidances, 0);
    }

    /// A robot standing on the line in, on the rim, turns the arrival aside
    /// (at least one avoidance), and it still gets in past it.
    #[test]
    fn a_robot_in_the_way_is_avoided() {
        let cfg = foot_bot();
        let c = Vec2::from(cfg.nest_center());
        let ring = cfg.nest_radius - cfg.ground_sensors[0][0];
        let start = c + Vec2::new(cfg.nest_radius + 0.3, 0.0);
        let a = rim_arrival(&cfg, &[c + Vec2::new(ring, 0.0)], start, 60.0, 1).unwrap();
        assert!(a.avoidances >= 1, "{a:?}");
        let t = a.in_nest_s.expect("in the nest");
        assert!(t > (0.3 + 0.063) / cfg.robot_speed, "{a:?}");
    }

    /// With nobody else on the rim a departure leaves the nest at once or
    /// after one crossing (its turn and its path inside, at the robot's
    /// speed), avoiding nobody, once 1 cm beyond where it stood; a ring of
    /// robots standing shoulder to
    /// shoulder on the rim, 0.2 m apart, keeps it in longer on some
    /// headings (and makes it avoid them).
    #[test]
    fn a_departure_leaves_the_nest_past_the_crowd() {
        let cfg = foot_bot();
        let c = Vec2::from(cfg.nest_center());
        let ring = cfg.nest_radius - cfg.ground_sensors[0][0];
        let site = |a: f64| c + Vec2::new(a.cos(), a.sin()) * ring;
        let crossing =
            (std::f64::consts::PI / cfg.turn_rate() + 2.0 * ring / cfg.robot_speed) * 1.1;
        let (mut alone, mut crowd) = (Vec::new(), Vec::new());
        for seed in 1..=20 {
            let a = rim_exit(&cfg, &[site(0.0)], ring + 0.01, 120.0, seed).unwrap();
            assert_eq!(a.avoidances, 0, "{a:?}");
            alone.push(a.out_s.expect("left"));
            let n = (std::f64::consts::TAU * ring / 0.2) as usize;
            let sites: Vec<Vec2> = (0..n)
                .map(|k| site(k as f64 * std::f64::consts::TAU / n as f64))
                .collect();
            crowd.push(rim_exit(&cfg, &sites, ring + 0.01, 120.0, seed).unwrap());
        }
        assert!(
            alone.iter().all(|&t| t <= crossing),
            "{alone:?} vs {crossing}"
        );
        let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
        let held: Vec<f64> = crowd.iter().map(|e| e.out_s.unwrap_or(120.0)).collect();
        assert!(mean(&held) > mean(&alone), "{held:?} vs {alone:?}");
        assert!(crowd.iter().any(|e| e.avoidances > 0), "{crowd:?}");
    }

    /// A robot leaving the rim for an item straight out grabs it after its
    /// departure's turn and the drive, avoiding nobody; a robot standing
    /// on its way (a held arrival in front of the crowd) costs it time and
    /// at least one avoidance.
    #[test]
    fn a_capture_out_of_the_crowd_goes_round_a_robot_in_front() {
        let cfg = foot_bot();
        let c = Vec2::from(cfg.nest_center());
        let ring = cfg.nest_radius - cfg.ground_sensors[0][0];
        let left = c + Vec2::new(ring, 0.0);
        let item = c + Vec2::new(cfg.nest_radius + 0.4, 0.0);
        let alone = rim_capture(&cfg, &[left], item, 60.0, 1).unwrap();
        let grab = alone.grab_s.expect("grabbed");
        assert_eq!(alone.avoidances, 0, "{alone:?}");
        // A half turn at most, then the drive to touching distance, to a
        // couple of control ticks.
        let turn = std::f64::consts::PI / cfg.turn_rate();
        let drive = (item - left).norm() / cfg.robot_speed;
        assert!(grab <= turn + drive + 0.3, "{grab} vs {turn} + {drive}");
        let held = c + Vec2::new(cfg.nest_radius + 0.15, 0.0);
        let around = rim_capture(&cfg, &[left, held], item, 60.0, 1).unwrap();
        assert!(around.avoidances >= 1, "{around:?}");
        assert!(
            around.grab_s.expect("grabbed") > grab,
            "{around:?} vs {alone:?}"
        );
    }
}
