//! Scenes: a few robots placed by hand and run by the kernel's own
//! controller, for what the mean-field model must know of one robot's
//! manoeuvres and no closed form gives. The one scene so far is a loaded
//! foot-bot threading the crowd that stands on the nest's rim: its IR ring,
//! its in-place turns onto the reference's heading grid, its side-steps and
//! its ground sensors are the kernel's, so the model's rim (docs/model.md
//! §13.2, "Threading the crowd") is the robot's, not a sketch of it.
//!
//! A scene is a pure function of its inputs, like a run: the crowd never
//! leaves (F is held above F_d, where every P_f is 0), nothing else moves.

use crate::allocation::Policy;
use crate::config::Config;
use crate::geometry::Vec2;
use crate::sim::{RunError, RunOptions, Sim};
use crate::trace::NoTrace;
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
    let mut c = cfg.clone();
    c.n_robots = standing.len() + 1;
    c.mission_steps = (horizon / c.control_period).ceil().max(1.0) as u64;
    // Nobody decides: S <= 0 everywhere in the scene's short mission.
    c.initial_food = c.desired_food.max(c.buffer_food) + 1e6;
    // Once in, the arrival stays in Deposit, so its `since` is its arrival.
    c.deposit_time = 2.0 * horizon + 1.0;
    let mut world = World::new(&c, seed).ok_or(RunError::Placement(c.n_robots))?;
    let centre = world.nest_c;
    for (r, &p) in world
        .robots
        .iter_mut()
        .zip(std::iter::once(&start).chain(standing))
    {
        let to_centre = centre - p;
        r.p = p;
        r.seg_p0 = p;
        r.set_turn(to_centre.y.atan2(to_centre.x), 0.0);
    }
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
}
