//! Every parameter of a run, its paper default, and the rules it must obey.
//!
//! A config is JSON; unknown fields are rejected, missing ones take the
//! paper's value (Section 3.1), and [`Config::validate`] reports every broken
//! rule at once, each naming its field. Step-counted parameters stay in steps,
//! as the paper gives them, and convert with `control_period`.

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::fmt;

/// Parameters of the fixed-threshold baseline (eq. 6 with a constant theta).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FrtmConfig {
    /// The fixed threshold. Default 3.3, ARTM's starting value, so FRTM is
    /// ARTM with adaptation switched off.
    pub theta: f64,
}

impl Default for FrtmConfig {
    fn default() -> Self {
        Self { theta: 3.3 }
    }
}

/// Parameters of ARTM's attractor-selection update (a reconstruction:
/// docs/model.md, "ARTM"). Paper values: theta(0) = 3.3, Delta = 1,
/// alpha = 0.25, theta in [1, 10].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ArtmConfig {
    pub theta0: f64,
    /// Noise size Delta.
    pub delta: f64,
    /// Drift rate alpha toward the current attractor, per update.
    pub alpha: f64,
    pub theta_min: f64,
    pub theta_max: f64,
}

impl Default for ArtmConfig {
    fn default() -> Self {
        Self {
            theta0: 3.3,
            delta: 1.0,
            alpha: 0.25,
            theta_min: 1.0,
            theta_max: 10.0,
        }
    }
}

/// How a robot senses obstacles and steers around them (docs/model.md
/// section 4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SensingModel {
    /// The foot-bot's IR ring and the ARGoS reference's controller: a
    /// manoeuvre starts when a front-cone ray meets a body or a wall; new
    /// headings keep clear of every lit sensor.
    Ir,
    /// The idealised robot: a contact disc of reach 2r + `sensing_gap`
    /// (approaching pairs only), new headings in the arc pointing away from
    /// every obstacle within the awareness band.
    Contact,
}

/// Where robots stand at t = 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StartPlacement {
    /// Uniform, non-overlapping (centre distance at least 2r +
    /// `start_clearance`), bodies inside the nest: the ARGoS reference.
    Random,
    /// Distinct random sites of a hexagonal lattice of spacing
    /// 2 (r + `sensing_gap`).
    Lattice,
}

/// The whole world and controller. Lengths in metres, times in seconds
/// unless the name says `_steps`, energy in the paper's units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Side L of the square arena.
    pub arena_side: f64,
    /// Nest radius (the paper's d = 1.5 m is a diameter); the nest is at the centre.
    pub nest_radius: f64,
    /// N_T.
    pub n_robots: usize,
    /// marXbot radius (diameter 0.17 m).
    pub robot_radius: f64,
    /// Cruise speed.
    pub robot_speed: f64,
    /// Centre-to-centre distance at which a searching robot sees food
    /// (the omnidirectional camera; at least the touching distance).
    pub camera_range: f64,
    /// Obstacle sensing and steering rules.
    pub sensing: SensingModel,
    /// IR ring (sensing "ir"): each sensor's ray runs from the body surface
    /// out to this range (foot-bot: 0.1 m).
    pub ir_range: f64,
    /// IR ring: number of sensors, evenly spaced, the first half a spacing
    /// off the heading (foot-bot: 24, at 7.5 + 15 k degrees).
    pub ir_sensors: u32,
    /// IR ring: sensors within this angle of the heading form the front
    /// cone that starts a manoeuvre (reference: 70 degrees).
    pub ir_front_cone_deg: f64,
    /// IR ring: a new heading must be at least this far from every lit
    /// sensor (reference: 75 degrees, so the front cone is clear after the turn).
    pub ir_free_margin_deg: f64,
    /// IR ring: new headings are chosen on a grid of this step relative to
    /// the current heading (the reference's 2.5 degrees, a Search turn then
    /// jittered by half a step); 0: from the continuous free set.
    pub ir_heading_grid_deg: f64,
    /// Distance between the wheels; in-place turns run at 2 v / wheel_axis
    /// (foot-bot: 0.14 m, 1.43 rad/s). 0: instantaneous turns.
    pub wheel_axis: f64,
    /// A goal-directed robot turns in place while its goal is more than this
    /// off its heading; within it, it steers straight at the goal (docs/model.md
    /// section 4: the stand-in for the reference's proportional steering).
    pub goal_rotate_deg: f64,
    /// An in-place turn falls this far short of its heading as often as the
    /// reference's physics engine makes it (`turn_slip`, measured; 0.6
    /// degrees); 0: turns are exact.
    pub turn_slip_deg: f64,
    /// Time constant of the reference's proportional steering toward a goal
    /// within `goal_rotate_deg` (turn rate bearing / tau, at most the in-place
    /// rate), applied once per control period; 0: straight at the goal at once.
    pub steer_tau: f64,
    /// The ground sensors that tell the nest's floor, as offsets (m) in the
    /// body frame (x along the heading). A robot has arrived when all of them
    /// are on the nest (foot-bot: the four motor ground sensors at
    /// (+-0.063, +-0.0116); one at (0, 0) is the centre crossing the rim).
    pub ground_sensors: Vec<[f64; 2]>,
    /// Start layout.
    pub start_placement: StartPlacement,
    /// Random start: smallest gap between two bodies (reference: 0.03 m).
    pub start_clearance: f64,
    /// The controller reads its sensors and acts at control ticks only (the
    /// reference's 10 Hz controller): a cue is acted on at the first tick at
    /// which it holds, and an in-place turn ends on a tick. False: at the
    /// instant the cue appears. Sensing "ir" only.
    pub sampled_control: bool,
    /// A capturing robot gives up at T2 and loses its item when it leaves
    /// camera range (the reference's Capture rules).
    pub capture_gives_up: bool,
    /// Sensing "contact": gap between bodies at which an avoidance fires.
    pub sensing_gap: f64,
    /// Extra distance beyond the sensing reach within which robots constrain
    /// a new heading (choice): a robot turning away from one neighbour does not
    /// turn into another it already sees.
    pub obstacle_awareness: f64,
    /// Duration of a Capture/Delivery/Return side-step after an avoidance (choice).
    pub side_step_time: f64,
    /// Time spent unloading in Deposit (choice).
    pub deposit_time: f64,
    /// Delay before a deadlocked robot tries to move again (choice).
    pub deadlock_retry: f64,
    /// A robot that would have to turn again sooner than this after its last
    /// turn is boxed in and stalls instead (choice: one control period, the
    /// controller cannot turn twice within one). This bounds the event rate:
    /// no geometric cascade of ever shorter legs (Zeno) is possible.
    pub min_turn_interval: f64,
    /// Minimum angle by which a new heading must point away from every
    /// obstacle in contact (choice; keeps separation strict).
    pub heading_margin: f64,
    /// Food items present at all times.
    pub n_food: usize,
    /// Food item radius (choice).
    pub food_radius: f64,
    /// One control step (the paper's 10 steps per second).
    pub control_period: f64,
    /// Minimum waiting time before the first decision.
    pub t1_steps: u64,
    /// Maximum search time.
    pub t2_steps: u64,
    /// Avoidance-count window of RTSM.
    pub t3_steps: u64,
    /// Mission length T.
    pub mission_steps: u64,
    /// Energy of one food item.
    pub food_energy: f64,
    /// Energy paid by each robot not in Wait, per step.
    pub robot_cost_per_step: f64,
    /// Energy paid per avoidance, by each robot that avoids.
    pub avoidance_cost: f64,
    /// Energy paid by the swarm per step.
    pub swarm_cost_per_step: f64,
    /// F(0), in food items.
    pub initial_food: f64,
    /// F_d.
    pub desired_food: f64,
    /// Above this F no robot starts a trip.
    pub buffer_food: f64,
    /// Whether searching robots give up and return while F is above the buffer.
    pub abort_above_buffer: bool,
    /// Range of the per-robot response exponent n (integers, inclusive).
    pub n_min: u32,
    pub n_max: u32,
    pub frtm: FrtmConfig,
    pub artm: ArtmConfig,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            arena_side: 4.0,
            nest_radius: 0.75,
            n_robots: 15,
            robot_radius: 0.085,
            robot_speed: 0.1,
            camera_range: 0.5,
            sensing: SensingModel::Ir,
            ir_range: 0.1,
            ir_sensors: 24,
            ir_front_cone_deg: 70.0,
            ir_free_margin_deg: 75.0,
            ir_heading_grid_deg: 2.5,
            wheel_axis: 0.14,
            goal_rotate_deg: 45.0,
            turn_slip_deg: 0.6,
            steer_tau: 0.5,
            ground_sensors: vec![
                [0.063, 0.0116],
                [-0.063, 0.0116],
                [-0.063, -0.0116],
                [0.063, -0.0116],
            ],
            start_placement: StartPlacement::Random,
            start_clearance: 0.03,
            sampled_control: true,
            capture_gives_up: true,
            sensing_gap: 0.03,
            obstacle_awareness: 0.05,
            side_step_time: 1.0,
            deposit_time: 1.0,
            deadlock_retry: 1.0,
            min_turn_interval: 0.1,
            heading_margin: 0.1,
            n_food: 25,
            food_radius: 0.05,
            control_period: 0.1,
            t1_steps: 50,
            t2_steps: 600,
            t3_steps: 300,
            mission_steps: 12000,
            food_energy: 1500.0,
            robot_cost_per_step: 1.0,
            avoidance_cost: 10.0,
            swarm_cost_per_step: 5.0,
            initial_food: 5.0,
            desired_food: 20.0,
            buffer_food: 21.0,
            abort_above_buffer: false,
            n_min: 2,
            n_max: 9,
            frtm: FrtmConfig::default(),
            artm: ArtmConfig::default(),
        }
    }
}

/// Largest start lattice the kernel enumerates (and so the most robots).
pub const MAX_START_SITES: usize = 1_000_000;
/// Most food items and control ticks a config may ask for.
pub const MAX_FOOD: usize = 10_000_000;
pub const MAX_MISSION_STEPS: u64 = 10_000_000_000;

/// One broken rule: the field's JSON path, its value, and the rule.
#[derive(Clone, Debug, PartialEq)]
pub struct FieldError {
    pub path: String,
    pub value: String,
    pub rule: String,
}

impl fmt::Display for FieldError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} = {}: {}", self.path, self.value, self.rule)
    }
}

/// Why a config could not be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// Not JSON, a wrong type or an unknown field.
    #[error("config {path}: {message}")]
    Parse { path: String, message: String },
    /// Well-formed, but values break rules.
    #[error("config: {}", .0.iter().map(|e| e.to_string()).collect::<Vec<_>>().join("; "))]
    Invalid(Vec<FieldError>),
}

impl Config {
    /// Parses and validates a JSON config.
    pub fn from_json(text: &str) -> Result<Self, ConfigError> {
        // serde would also accept a positional array for a struct; a config
        // is an object with named fields.
        if !text.trim_start().starts_with('{') {
            return Err(ConfigError::Parse {
                path: "$".into(),
                message: "a config must be a JSON object of named fields".into(),
            });
        }
        let de = &mut serde_json::Deserializer::from_str(text);
        let cfg: Config = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            let inner = e.into_inner();
            // serde_json appends " at line L column C"; keep it, it helps.
            ConfigError::Parse {
                path: if path == "." {
                    "$".into()
                } else {
                    format!("$.{path}")
                },
                message: inner.to_string(),
            }
        })?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// The canonical JSON of this config (fields in declaration order).
    pub fn canonical_json(&self) -> String {
        serde_json::to_string(self).expect("config serialises")
    }

    /// SHA-256 of [`Self::canonical_json`], hex.
    pub fn hash(&self) -> String {
        let digest = Sha256::digest(self.canonical_json().as_bytes());
        digest.iter().map(|b| format!("{b:02x}")).collect()
    }

    /// Mission length in seconds.
    pub fn duration(&self) -> f64 {
        self.tick_time(self.mission_steps)
    }

    /// Time of control tick `k`. Every tick time in the kernel comes from here
    /// so that comparisons against it are exact.
    pub fn tick_time(&self, k: u64) -> f64 {
        k as f64 * self.control_period
    }

    /// Centre of the nest (the arena's centre).
    pub fn nest_center(&self) -> [f64; 2] {
        [0.5 * self.arena_side, 0.5 * self.arena_side]
    }

    /// Centre-to-centre distance at which two robots sense each other
    /// (sensing "contact").
    pub fn sensing_reach(&self) -> f64 {
        2.0 * self.robot_radius + self.sensing_gap
    }

    /// In-place turning rate (rad/s), `2 v / wheel_axis`; infinite for
    /// instantaneous turns (`wheel_axis` = 0).
    pub fn turn_rate(&self) -> f64 {
        if self.wheel_axis > 0.0 {
            2.0 * self.robot_speed / self.wheel_axis
        } else {
            f64::INFINITY
        }
    }

    /// The largest centre-to-centre distance at which two robots sense
    /// each other or constrain each other's headings: an IR ray's tip plus
    /// a body, or the contact reach plus the awareness band.
    pub fn obstacle_range(&self) -> f64 {
        match self.sensing {
            SensingModel::Ir => 2.0 * self.robot_radius + self.ir_range,
            SensingModel::Contact => self.sensing_reach() + self.obstacle_awareness,
        }
    }

    /// The largest distance from a robot's centre at which an item matters
    /// to it: camera range, or touching distance if that is longer. The
    /// grid's food queries reach that far (`grid`); its cells are only as
    /// wide as [`Config::obstacle_range`].
    pub fn food_range(&self) -> f64 {
        self.camera_range.max(self.robot_radius + self.food_radius)
    }

    /// Spacing of the hexagonal lattice robots start on: bodies a full
    /// sensing gap clear of each other's sensing reach.
    pub fn start_spacing(&self) -> f64 {
        2.0 * (self.robot_radius + self.sensing_gap)
    }

    /// Sites of the start lattice inside the nest, in a fixed order. Empty
    /// for degenerate geometry or a lattice over [`MAX_START_SITES`] (which
    /// validation reports instead of enumerating).
    pub fn start_sites(&self) -> Vec<[f64; 2]> {
        let s = self.start_spacing();
        let c = self.nest_center();
        let reach = self.nest_radius - self.robot_radius;
        let mut sites = Vec::new();
        if !s.is_finite() || !reach.is_finite() || s <= 0.0 || reach < 0.0 {
            return sites;
        }
        let rows = (reach / (s * 0.75f64.sqrt())).floor();
        let cols = (reach / s).floor() + 1.0;
        if (2.0 * rows + 1.0) * (2.0 * cols + 1.0) > 4.0 * MAX_START_SITES as f64 {
            return sites;
        }
        let (rows, cols) = (rows as i64, cols as i64);
        for j in -rows..=rows {
            let y = j as f64 * s * 0.75f64.sqrt();
            let shift = if j.rem_euclid(2) == 1 { 0.5 * s } else { 0.0 };
            for i in -cols..=cols {
                let x = i as f64 * s + shift;
                if x * x + y * y <= reach * reach {
                    sites.push([c[0] + x, c[1] + y]);
                }
            }
        }
        sites
    }

    /// Checks every rule and reports all the broken ones together.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let mut errs = Vec::new();
        let mut rule = |ok: bool, path: &str, value: String, text: &str| {
            if !ok {
                errs.push(FieldError {
                    path: format!("$.{path}"),
                    value,
                    rule: text.to_string(),
                });
            }
        };
        let pos = |x: f64| x.is_finite() && x > 0.0;
        let nonneg = |x: f64| x.is_finite() && x >= 0.0;
        let fin = |x: f64| x.is_finite();
        for (name, v) in [
            ("arena_side", self.arena_side),
            ("nest_radius", self.nest_radius),
            ("robot_radius", self.robot_radius),
            ("robot_speed", self.robot_speed),
            ("camera_range", self.camera_range),
            ("food_radius", self.food_radius),
            ("control_period", self.control_period),
            ("side_step_time", self.side_step_time),
            ("deadlock_retry", self.deadlock_retry),
            ("food_energy", self.food_energy),
        ] {
            rule(
                pos(v),
                name,
                format!("{v:?}"),
                "must be a finite number > 0",
            );
        }
        for (name, v) in [
            ("sensing_gap", self.sensing_gap),
            ("min_turn_interval", self.min_turn_interval),
            ("obstacle_awareness", self.obstacle_awareness),
            ("deposit_time", self.deposit_time),
            ("robot_cost_per_step", self.robot_cost_per_step),
            ("avoidance_cost", self.avoidance_cost),
            ("swarm_cost_per_step", self.swarm_cost_per_step),
        ] {
            rule(
                nonneg(v),
                name,
                format!("{v:?}"),
                "must be a finite number >= 0",
            );
        }
        for (name, v) in [
            ("initial_food", self.initial_food),
            ("desired_food", self.desired_food),
            ("buffer_food", self.buffer_food),
        ] {
            rule(fin(v), name, format!("{v:?}"), "must be a finite number");
        }
        rule(
            self.heading_margin.is_finite()
                && self.heading_margin >= 0.0
                && self.heading_margin < std::f64::consts::FRAC_PI_4,
            "heading_margin",
            format!("{:?}", self.heading_margin),
            "must be in [0, pi/4) radians",
        );
        rule(
            self.deadlock_retry >= self.min_turn_interval,
            "deadlock_retry",
            format!("{:?}", self.deadlock_retry),
            "must be >= min_turn_interval (a retry must be allowed to turn)",
        );
        rule(
            self.buffer_food >= self.desired_food,
            "buffer_food",
            format!("{:?}", self.buffer_food),
            "must be >= desired_food",
        );
        rule(
            self.mission_steps >= 1,
            "mission_steps",
            self.mission_steps.to_string(),
            "must be >= 1",
        );
        rule(
            self.duration().is_finite(),
            "mission_steps",
            self.mission_steps.to_string(),
            "mission_steps x control_period must be a finite duration",
        );
        rule(
            self.t3_steps >= 1,
            "t3_steps",
            self.t3_steps.to_string(),
            "must be >= 1",
        );
        rule(
            self.n_robots >= 1 && self.n_robots <= MAX_START_SITES,
            "n_robots",
            self.n_robots.to_string(),
            &format!("must be in [1, {MAX_START_SITES}]"),
        );
        rule(
            self.n_food <= MAX_FOOD,
            "n_food",
            self.n_food.to_string(),
            &format!("must be <= {MAX_FOOD}"),
        );
        rule(
            self.mission_steps <= MAX_MISSION_STEPS,
            "mission_steps",
            self.mission_steps.to_string(),
            &format!("must be <= {MAX_MISSION_STEPS}"),
        );
        rule(
            self.n_min >= 1,
            "n_min",
            self.n_min.to_string(),
            "must be >= 1",
        );
        rule(
            self.n_min <= self.n_max,
            "n_max",
            self.n_max.to_string(),
            "must be >= n_min",
        );
        rule(
            fin(self.frtm.theta) && self.frtm.theta > 0.0,
            "frtm.theta",
            format!("{:?}", self.frtm.theta),
            "must be a finite number > 0",
        );
        let a = &self.artm;
        rule(
            fin(a.theta_min) && a.theta_min > 0.0,
            "artm.theta_min",
            format!("{:?}", a.theta_min),
            "must be a finite number > 0",
        );
        rule(
            fin(a.theta_max) && a.theta_max > a.theta_min,
            "artm.theta_max",
            format!("{:?}", a.theta_max),
            "must be a finite number > artm.theta_min",
        );
        rule(
            fin(a.theta0) && a.theta0 >= a.theta_min && a.theta0 <= a.theta_max,
            "artm.theta0",
            format!("{:?}", a.theta0),
            "must lie in [artm.theta_min, artm.theta_max]",
        );
        rule(
            nonneg(a.delta),
            "artm.delta",
            format!("{:?}", a.delta),
            "must be a finite number >= 0",
        );
        rule(
            fin(a.alpha) && (0.0..=1.0).contains(&a.alpha),
            "artm.alpha",
            format!("{:?}", a.alpha),
            "must lie in [0, 1]",
        );
        if pos(self.arena_side) && pos(self.nest_radius) && pos(self.robot_radius) {
            rule(
                2.0 * self.nest_radius < self.arena_side,
                "nest_radius",
                format!("{:?}", self.nest_radius),
                "the nest (diameter 2 nest_radius) must lie inside the arena",
            );
            rule(
                self.robot_radius < self.nest_radius,
                "robot_radius",
                format!("{:?}", self.robot_radius),
                "must be < nest_radius",
            );
            if self.start_placement == StartPlacement::Lattice
                && nonneg(self.sensing_gap)
                && self.n_robots >= 1
                && self.n_robots <= MAX_START_SITES
            {
                let sites = self.start_sites().len();
                rule(
                    self.n_robots <= sites,
                    "n_robots",
                    self.n_robots.to_string(),
                    &format!(
                        "at most {sites} robots fit in the nest at the start (hexagonal lattice of spacing 2 (robot_radius + sensing_gap))"
                    ),
                );
            }
            if pos(self.food_radius) {
                // Food centres lie where a robot centre can reach, outside the
                // nest; keeping the nest (plus an item) within 95 % of that
                // square leaves at least 29 % of it for food, so placing items
                // by rejection always finishes quickly.
                let half = 0.5 * self.arena_side - self.robot_radius;
                rule(
                    self.nest_radius + self.food_radius <= 0.95 * half,
                    "food_radius",
                    format!("{:?}", self.food_radius),
                    "food must fit outside the nest: nest_radius + food_radius <= 0.95 (arena_side/2 - robot_radius)",
                );
            }
        }
        self.validate_robot(&mut rule);
        self.validate_run_bounds(&mut rule);
        if errs.is_empty() {
            Ok(())
        } else {
            Err(ConfigError::Invalid(errs))
        }
    }

    /// The foot-bot's sensing, turning and steering fields.
    fn validate_robot(&self, rule: &mut impl FnMut(bool, &str, String, &str)) {
        let within = |x: f64, lo: f64, hi: f64| x.is_finite() && x >= lo && x <= hi;
        rule(
            within(self.ir_range, 1e-4, 10.0) && self.ir_range > 0.0,
            "ir_range",
            format!("{:?}", self.ir_range),
            "must be a number of metres in (0, 10]",
        );
        rule(
            (3..=64).contains(&self.ir_sensors),
            "ir_sensors",
            self.ir_sensors.to_string(),
            "must be an integer in [3, 64]",
        );
        rule(
            within(self.ir_front_cone_deg, 1e-9, 180.0),
            "ir_front_cone_deg",
            format!("{:?}", self.ir_front_cone_deg),
            "must be an angle in (0, 180] degrees",
        );
        // The current heading must be forbidden by any lit front sensor, or a
        // manoeuvre could keep its heading and start again at once (a
        // zero-time loop): the margin exceeds every front sensor's angle.
        let n = self.ir_sensors.max(1) as f64;
        let widest_front = (0..self.ir_sensors)
            .map(|k| (k as f64 + 0.5) * 360.0 / n)
            .map(|a| if a > 180.0 { 360.0 - a } else { a })
            .filter(|&a| a < self.ir_front_cone_deg)
            .fold(0.0, f64::max);
        rule(
            within(self.ir_free_margin_deg, 0.0, 179.0) && self.ir_free_margin_deg > widest_front,
            "ir_free_margin_deg",
            format!("{:?}", self.ir_free_margin_deg),
            &format!(
                "must be an angle in ({widest_front}, 179] degrees: beyond every front-cone sensor, so a manoeuvre always turns"
            ),
        );
        let grid_ok = self.ir_heading_grid_deg == 0.0
            || within(self.ir_heading_grid_deg, 0.1, 45.0)
                && ((180.0 / self.ir_heading_grid_deg)
                    - (180.0 / self.ir_heading_grid_deg).round())
                .abs()
                    < 1e-9;
        rule(
            grid_ok,
            "ir_heading_grid_deg",
            format!("{:?}", self.ir_heading_grid_deg),
            "must be 0 (continuous) or a step in [0.1, 45] degrees dividing 180",
        );
        rule(
            self.wheel_axis == 0.0 || within(self.wheel_axis, 1e-4, 10.0),
            "wheel_axis",
            format!("{:?}", self.wheel_axis),
            "must be 0 (instantaneous turns) or a length in [0.0001, 10] metres",
        );
        rule(
            within(self.goal_rotate_deg, 0.0, 179.0),
            "goal_rotate_deg",
            format!("{:?}", self.goal_rotate_deg),
            "must be an angle in [0, 179] degrees",
        );
        rule(
            within(self.turn_slip_deg, 0.0, 10.0),
            "turn_slip_deg",
            format!("{:?}", self.turn_slip_deg),
            "must be an angle in [0, 10] degrees",
        );
        rule(
            within(self.steer_tau, 0.0, 1e3),
            "steer_tau",
            format!("{:?}", self.steer_tau),
            "must be a number of seconds in [0, 1000]",
        );
        rule(
            within(self.start_clearance, 0.0, 1e3),
            "start_clearance",
            format!("{:?}", self.start_clearance),
            "must be a length in [0, 1000] metres",
        );
        let sensors_ok = !self.ground_sensors.is_empty()
            && self.ground_sensors.len() <= 16
            && self.ground_sensors.iter().all(|o| {
                o.iter().all(|x| x.is_finite())
                    && (o[0] * o[0] + o[1] * o[1]).sqrt() <= self.robot_radius.abs()
            });
        rule(
            sensors_ok,
            "ground_sensors",
            format!("{:?}", self.ground_sensors),
            "must list 1 to 16 [x, y] offsets within the body (|offset| <= robot_radius)",
        );
        // The IR robot is the reference's 10 Hz controller: acting on its
        // rays between ticks would let a grazing ray re-trigger it without
        // end (a run that spins, measured), so it is sampled or refused.
        rule(
            self.sampled_control == (self.sensing == SensingModel::Ir),
            "sampled_control",
            self.sampled_control.to_string(),
            "must be true for sensing \"ir\" (the 10 Hz controller) and false for \"contact\"",
        );
        // Giving up a capture when the item leaves the camera is the
        // reference controller's rule; the contact robot, which sees and
        // loses an item at the same instant at the range's edge, would loop.
        rule(
            !self.capture_gives_up || self.sensing == SensingModel::Ir,
            "capture_gives_up",
            self.capture_gives_up.to_string(),
            "is modelled for sensing \"ir\" only",
        );
        if self.start_placement == StartPlacement::Random
            && self.robot_radius.is_finite()
            && self.robot_radius > 0.0
            && self.nest_radius > self.robot_radius
            && self.start_clearance.is_finite()
            && self.start_clearance >= 0.0
        {
            // Random sequential placement jams near 55 % of the area; below
            // 45 % it finishes in a few attempts per robot.
            let gap = 2.0 * self.robot_radius + self.start_clearance;
            let room = self.nest_radius - self.robot_radius + 0.5 * gap;
            let cap = (0.45 * room * room / (0.25 * gap * gap)).floor();
            rule(
                (self.n_robots as f64) <= cap,
                "n_robots",
                self.n_robots.to_string(),
                &format!(
                    "at most {cap} robots fit in the nest at the start (random placement, centre distance 2 robot_radius + start_clearance, 45 % packing)"
                ),
            );
        }
    }

    /// Bounds that keep a run finite and free of zero-time loops: every
    /// timer resolvable at the mission's end, every energy sum finite.
    fn validate_run_bounds(&self, rule: &mut impl FnMut(bool, &str, String, &str)) {
        const MAX_DURATION: f64 = 1e9;
        const MIN_TIMER: f64 = 1e-6;
        const MAX_ENERGY: f64 = 1e12;
        const MAX_FOOD_LEVEL: f64 = 1e9;
        let d = self.duration();
        rule(
            d.partial_cmp(&MAX_DURATION) != Some(std::cmp::Ordering::Greater),
            "control_period",
            format!("{:?}", self.control_period),
            &format!("mission_steps x control_period must be at most {MAX_DURATION} s (times must stay resolvable)"),
        );
        for (name, v) in [
            ("control_period", self.control_period),
            ("side_step_time", self.side_step_time),
            ("deadlock_retry", self.deadlock_retry),
        ] {
            rule(
                v.partial_cmp(&MIN_TIMER) != Some(std::cmp::Ordering::Less),
                name,
                format!("{v:?}"),
                &format!("must be at least {MIN_TIMER} s (a shorter timer vanishes in rounding)"),
            );
        }
        for (name, v) in [
            ("deposit_time", self.deposit_time),
            ("min_turn_interval", self.min_turn_interval),
        ] {
            rule(
                v == 0.0 || v.partial_cmp(&MIN_TIMER) != Some(std::cmp::Ordering::Less),
                name,
                format!("{v:?}"),
                &format!("must be 0 or at least {MIN_TIMER} s"),
            );
        }
        for (name, v) in [
            ("food_energy", self.food_energy),
            ("robot_cost_per_step", self.robot_cost_per_step),
            ("avoidance_cost", self.avoidance_cost),
            ("swarm_cost_per_step", self.swarm_cost_per_step),
        ] {
            rule(
                v.abs().partial_cmp(&MAX_ENERGY) != Some(std::cmp::Ordering::Greater),
                name,
                format!("{v:?}"),
                &format!("must be at most {MAX_ENERGY} (the ledger's sums must stay finite)"),
            );
        }
        for (name, v) in [
            ("initial_food", self.initial_food),
            ("desired_food", self.desired_food),
            ("buffer_food", self.buffer_food),
        ] {
            rule(
                v.abs().partial_cmp(&MAX_FOOD_LEVEL) != Some(std::cmp::Ordering::Greater),
                name,
                format!("{v:?}"),
                &format!("must lie in [-{MAX_FOOD_LEVEL}, {MAX_FOOD_LEVEL}] items"),
            );
        }
        for (name, v, max) in [
            ("arena_side", self.arena_side, 1e6),
            ("robot_speed", self.robot_speed, 1e3),
            ("camera_range", self.camera_range, 1e6),
        ] {
            rule(
                v.partial_cmp(&max) != Some(std::cmp::Ordering::Greater),
                name,
                format!("{v:?}"),
                &format!("must be at most {max}"),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_paper() {
        let c = Config::default();
        // The paper's 4 m world with the reference's foot-bot, as shipped;
        // the ARGoS fixtures are the same worlds (fixtures/argos/README.md).
        let paper = |text: &str| Config::from_json(text).expect("fixture parses");
        assert_eq!(paper(include_str!("../../fixtures/paper-L4.json")), c);
        assert_eq!(paper(include_str!("../../fixtures/argos-L4.json")), c);
        assert_eq!(
            paper(include_str!("../../fixtures/paper-L3.json")),
            paper(include_str!("../../fixtures/argos-L3.json"))
        );
        assert_eq!(c.duration(), 1200.0);
        assert_eq!(c.n_robots, 15);
        assert!(c.validate().is_ok());
        assert!(c.start_sites().len() >= 15);
    }

    #[test]
    fn empty_object_is_the_default() {
        assert_eq!(Config::from_json("{}").unwrap(), Config::default());
    }

    #[test]
    fn unknown_field_is_named() {
        let e = Config::from_json(r#"{"arena_sid": 3}"#).unwrap_err();
        let s = e.to_string();
        assert!(s.contains("arena_sid"), "{s}");
    }

    #[test]
    fn wrong_type_is_named_with_its_path() {
        let e = Config::from_json(r#"{"frtm": {"theta": "big"}}"#).unwrap_err();
        let s = e.to_string();
        assert!(s.contains("$.frtm.theta"), "{s}");
    }

    #[test]
    fn all_broken_rules_are_reported_together() {
        let e =
            Config::from_json(r#"{"robot_radius": -1, "robot_speed": 0, "n_max": 1}"#).unwrap_err();
        match e {
            ConfigError::Invalid(v) => {
                let paths: Vec<_> = v.iter().map(|e| e.path.as_str()).collect();
                assert!(paths.contains(&"$.robot_radius"), "{paths:?}");
                assert!(paths.contains(&"$.robot_speed"), "{paths:?}");
                assert!(paths.contains(&"$.n_max"), "{paths:?}");
            }
            other => panic!("{other}"),
        }
    }

    #[test]
    fn crowded_nest_is_rejected() {
        let e = Config::from_json(r#"{"n_robots": 200}"#).unwrap_err();
        assert!(e.to_string().contains("$.n_robots"));
    }

    #[test]
    fn nest_outside_arena_is_rejected() {
        let e = Config::from_json(r#"{"arena_side": 1.0}"#).unwrap_err();
        assert!(e.to_string().contains("$.nest_radius"), "{e}");
    }

    #[test]
    fn hash_is_stable_and_sensitive() {
        let a = Config::default();
        let mut b = a.clone();
        assert_eq!(a.hash(), b.hash());
        b.arena_side = 3.0;
        assert_ne!(a.hash(), b.hash());
        assert_eq!(a.hash().len(), 64);
    }
}
