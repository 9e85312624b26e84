//! Travel-time laws from the arena's geometry, by deterministic quadrature.
//!
//! Every distance the model needs (leaving the nest, carrying an item home,
//! coming home empty-handed) is a straight leg at `robot_speed`, so its law
//! is the law of a distance between a start point and the nest circle. The
//! start points are spread uniformly over a region (docs/model.md §13 says
//! which region for which leg); the law is computed on a regular midpoint
//! grid, not by sampling, so it is the same on every call and machine.

use kernel::Config;

/// A probability mass function over whole control ticks: `p[k]` is the
/// probability that a delay lasts `k` ticks.
#[derive(Clone, Debug, PartialEq)]
pub struct TickPmf {
    pub p: Vec<f64>,
}

impl TickPmf {
    /// A delay of exactly `k` ticks.
    pub fn fixed(k: usize) -> Self {
        let mut p = vec![0.0; k + 1];
        p[k] = 1.0;
        Self { p }
    }

    /// The law of `durations` (seconds, equally weighted), rounded to the
    /// nearest tick of length `dt`.
    pub fn from_durations(durations: impl Iterator<Item = f64>, dt: f64) -> Self {
        let mut p: Vec<f64> = Vec::new();
        let mut n = 0usize;
        for d in durations {
            let k = (d / dt).round().max(0.0) as usize;
            if p.len() <= k {
                p.resize(k + 1, 0.0);
            }
            p[k] += 1.0;
            n += 1;
        }
        assert!(n > 0, "a travel law needs at least one start point");
        p.iter_mut().for_each(|x| *x /= n as f64);
        Self { p }
    }

    /// The law of this delay plus `extra` seconds, the extra split between
    /// the two neighbouring whole ticks so that its mean is kept exactly.
    pub fn delayed(&self, extra: f64, dt: f64) -> Self {
        let ticks = (extra / dt).max(0.0);
        let whole = ticks.floor() as usize;
        let frac = ticks - whole as f64;
        let mut p = vec![0.0; self.p.len() + whole + 1];
        for (k, x) in self.p.iter().enumerate() {
            p[k + whole] += x * (1.0 - frac);
            p[k + whole + 1] += x * frac;
        }
        Self { p }
    }

    /// The law of the sum of two independent delays.
    pub fn plus(&self, other: &TickPmf) -> Self {
        let mut p = vec![0.0; self.p.len() + other.p.len() - 1];
        for (i, a) in self.p.iter().enumerate().filter(|(_, a)| **a != 0.0) {
            for (j, b) in other.p.iter().enumerate() {
                p[i + j] += a * b;
            }
        }
        Self { p }
    }

    /// This delay plus K more delays of law `again`, K geometric with
    /// P(K = k) = (1 - c) c^k: a leg retried with chance `c` each time.
    /// The retries' law G solves the renewal equation
    /// G = (1 - c) delta_0 + c (again * G), computed tick by tick until
    /// all but 1e-9 of its mass is placed.
    pub fn retried(&self, again: &TickPmf, c: f64) -> Self {
        if c <= 0.0 {
            return self.clone();
        }
        let c = c.min(1.0 - 1e-9);
        let a0 = again.p.first().copied().unwrap_or(0.0);
        let mut g: Vec<f64> = Vec::new();
        let mut placed = 0.0;
        while placed < 1.0 - 1e-9 && g.len() < 1 << 20 {
            let t = g.len();
            let mut x = if t == 0 { 1.0 - c } else { 0.0 };
            for (j, aj) in again.p.iter().enumerate().skip(1).take(t) {
                x += c * aj * g[t - j];
            }
            // A zero-length retry lands in the same tick: solve for it.
            x /= 1.0 - c * a0;
            placed += x;
            g.push(x);
        }
        let mut out = self.plus(&TickPmf { p: g });
        let mass: f64 = out.p.iter().sum();
        out.p.iter_mut().for_each(|x| *x /= mass);
        out
    }

    /// Mean delay in ticks.
    pub fn mean(&self) -> f64 {
        self.p.iter().enumerate().map(|(k, p)| k as f64 * p).sum()
    }

    /// P(delay > k).
    pub fn survival(&self, k: usize) -> f64 {
        self.p.iter().skip(k + 1).sum()
    }
}

/// Grid points per side of the square quadrature grids; headings per circle.
const GRID: usize = 200;
const HEADINGS: usize = 720;

/// The nest in coordinates centred on it.
struct Nest {
    radius: f64,
}

impl Nest {
    /// Length of the part of the ray from `p` (relative to the centre)
    /// along the unit heading `u` that lies inside the circle of radius `r`:
    /// the path a leaving robot drives through the nest, where it can see
    /// no item. A robot on the rim heading inwards crosses a whole chord.
    fn path_inside(p: [f64; 2], u: [f64; 2], r: f64) -> f64 {
        let pp = p[0] * p[0] + p[1] * p[1];
        let pu = p[0] * u[0] + p[1] * u[1];
        let disc = pu * pu - pp + r * r;
        if disc <= 0.0 {
            return 0.0;
        }
        let root = disc.sqrt();
        let (enter, leave) = (-pu - root, -pu + root);
        (leave.max(0.0) - enter.max(0.0)).max(0.0)
    }

    /// Straight-line distance from `p` to the circle, 0 inside.
    fn distance_to_rim(&self, p: [f64; 2]) -> f64 {
        ((p[0] * p[0] + p[1] * p[1]).sqrt() - self.radius).max(0.0)
    }
}

/// Midpoints of a `GRID` x `GRID` grid over the square `[lo, hi]^2`,
/// relative to the nest centre `c`.
fn square_grid(lo: f64, hi: f64, c: [f64; 2]) -> impl Iterator<Item = [f64; 2]> {
    let h = (hi - lo) / GRID as f64;
    (0..GRID).flat_map(move |i| {
        (0..GRID).map(move |j| {
            [
                lo + (i as f64 + 0.5) * h - c[0],
                lo + (j as f64 + 0.5) * h - c[1],
            ]
        })
    })
}

fn headings() -> impl Iterator<Item = [f64; 2]> {
    (0..HEADINGS).map(|k| {
        let a = (k as f64 + 0.5) * std::f64::consts::TAU / HEADINGS as f64;
        [a.cos(), a.sin()]
    })
}

/// The turning rate of the robot's in-place turns (rad/s), infinite for
/// the contact robot, which turns at once.
fn turn_rate(cfg: &Config) -> f64 {
    match cfg.sensing {
        kernel::config::SensingModel::Ir => cfg.turn_rate(),
        _ => f64::INFINITY,
    }
}

/// The first turn of a departure from the rim (`TravelLaws::turn_out`,
/// `turn_in`). The foot-bot arrives heading for the light at the centre
/// and stands so; it leaves on a uniform heading (`controller::depart`),
/// turning in place the shorter way, |angle to the centre| / omega:
/// nothing for a heading straight in, pi / omega straight out. The
/// headings that leave at once are the outward ones, so their turns are
/// the long ones.
fn departure_turns(cfg: &Config, spot: f64, seeing: f64) -> (TickPmf, TickPmf) {
    let dt = cfg.control_period;
    let omega = turn_rate(cfg);
    let (mut out, mut inward) = (Vec::new(), Vec::new());
    for u in headings() {
        // At (spot, 0) facing (-1, 0).
        let turn = (-u[0]).clamp(-1.0, 1.0).acos() / omega;
        // Split as `exit_rim` is: out at once when the path rounds to
        // no tick.
        if (Nest::path_inside([spot, 0.0], u, seeing) / cfg.robot_speed / dt).round() > 0.0 {
            inward.push(turn);
        } else {
            out.push(turn);
        }
    }
    let law = |turns: Vec<f64>| {
        if turns.is_empty() {
            TickPmf::fixed(0)
        } else {
            TickPmf::from_durations(turns.into_iter(), dt)
        }
    };
    (law(out), law(inward))
}

/// The travel laws of one configuration.
#[derive(Clone, Debug)]
pub struct TravelLaws {
    /// Leaving the nest, from the rim where robots stop on arrival, with
    /// nobody in the way.
    pub exit_rim: TickPmf,
    /// A crossing of the nest from the rim on a uniform inward heading:
    /// what a robot sent back from the rim drives again.
    pub crossing: TickPmf,
    /// The in-place turn a departure from the rim makes first, from facing
    /// the centre (as it arrived) to its uniform heading, for the headings
    /// that leave at once (`exit_rim`'s tick 0) and for those that cross
    /// the nest; zero ticks for the contact robot (`departure_turns`).
    pub turn_out: TickPmf,
    pub turn_in: TickPmf,
    /// Leaving the nest, from the start lattice (the first trip of each
    /// robot), its first turn included (from a uniform heading to another:
    /// a turn uniform over [0, pi], independent of the path).
    pub exit_start: TickPmf,
    /// From an item (uniform over where items are placed) to the nest rim.
    pub delivery: TickPmf,
    /// From a searcher's position at T2 (uniform over where robot centres
    /// can be) to the nest rim.
    pub homing: TickPmf,
    /// Mean path length inside the nest of a robot leaving from the rim and
    /// from the start lattice (m), for the encounter model.
    pub exit_path_rim: f64,
    pub exit_path_start: f64,
    /// Area where robot centres can be, (L - 2r)^2 (m^2).
    pub robot_area: f64,
    /// Radius beyond which a leaving robot can see items (m).
    pub seeing_radius: f64,
}

/// How far inside the rim a robot stands once it has arrived (m): the
/// foot-bot stops when all its ground sensors see the nest, so its centre
/// is the sensors' forward offset past the rim (0.063 m); the contact robot
/// stops on the rim.
pub fn arrival_depth(cfg: &Config) -> f64 {
    match cfg.sensing {
        kernel::config::SensingModel::Ir => {
            cfg.ground_sensors.iter().map(|g| g[0]).fold(0.0, f64::max)
        }
        _ => 0.0,
    }
}

impl TravelLaws {
    pub fn new(cfg: &Config) -> Self {
        let dt = cfg.control_period;
        let v = cfg.robot_speed;
        let c = cfg.nest_center();
        let nest = Nest {
            radius: cfg.nest_radius,
        };
        let (lo, hi) = (cfg.robot_radius, cfg.arena_side - cfg.robot_radius);
        // A searcher can see an item once its centre is within the camera
        // range of the item's centre; items lie outside the nest, so the
        // robot "has left" once it is beyond this radius.
        // The foot-bot, whose camera sees much farther than the contact
        // robot's, waits in a ring just inside the rim (`arrival_depth`):
        // leaving inwards it crosses the nest to the ring's far side before
        // its search begins (what its camera sees from the ring as it starts
        // is `harvest::InView`; what it sees across the nest, over a disc
        // with no items, is neglected).
        let spot = cfg.nest_radius - arrival_depth(cfg);
        let seeing = match cfg.sensing {
            kernel::config::SensingModel::Ir => spot,
            _ => (cfg.nest_radius + cfg.food_radius - cfg.camera_range).max(0.0),
        };

        // Robots stop where they arrive and leave on a uniform heading.
        let rim_paths: Vec<f64> = headings()
            .map(|u| Nest::path_inside([spot, 0.0], u, seeing))
            .collect();
        // The start lattice fills the disc of radius R - r: uniform over it.
        let inner = cfg.nest_radius - cfg.robot_radius;
        let start_points: Vec<[f64; 2]> = square_grid(-inner, inner, [0.0, 0.0])
            .filter(|p| p[0] * p[0] + p[1] * p[1] <= inner * inner)
            .step_by(16)
            .collect();
        let start_paths: Vec<f64> = start_points
            .iter()
            .flat_map(|&p| {
                headings()
                    .step_by(8)
                    .map(move |u| Nest::path_inside(p, u, seeing))
            })
            .collect();

        // Items: uniform over the robot-centre square, outside the nest disc
        // enlarged by the item radius (docs/model.md §2).
        let keep_out = cfg.nest_radius + cfg.food_radius;
        let item_paths = square_grid(lo, hi, c)
            .filter(|p| p[0] * p[0] + p[1] * p[1] > keep_out * keep_out)
            .map(|p| nest.distance_to_rim(p));
        let homing_paths = square_grid(lo, hi, c).map(|p| nest.distance_to_rim(p));

        let mean = |xs: &[f64]| xs.iter().sum::<f64>() / xs.len() as f64;
        let (turn_out, turn_in) = departure_turns(cfg, spot, seeing);
        let omega = turn_rate(cfg);
        let start_turn = TickPmf::from_durations(
            (0..HEADINGS)
                .map(|k| (k as f64 + 0.5) / HEADINGS as f64 * std::f64::consts::PI / omega),
            dt,
        );
        TravelLaws {
            turn_out,
            turn_in,
            exit_rim: TickPmf::from_durations(rim_paths.iter().map(|d| d / v), dt),
            // A camera that sees past the far rim (r_c >= R + r_f) leaves no
            // blind disc to cross.
            crossing: if rim_paths.iter().any(|d| *d > 0.0) {
                TickPmf::from_durations(rim_paths.iter().filter(|d| **d > 0.0).map(|d| d / v), dt)
            } else {
                TickPmf::fixed(0)
            },
            exit_start: TickPmf::from_durations(start_paths.iter().map(|d| d / v), dt)
                .plus(&start_turn),
            delivery: TickPmf::from_durations(item_paths.map(|d| d / v), dt),
            homing: TickPmf::from_durations(homing_paths.map(|d| d / v), dt),
            exit_path_rim: mean(&rim_paths),
            exit_path_start: mean(&start_paths),
            robot_area: (hi - lo) * (hi - lo),
            seeing_radius: seeing,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> Config {
        Config::default()
    }

    #[test]
    fn laws_are_normalised() {
        let laws = TravelLaws::new(&paper());
        for pmf in [
            &laws.exit_rim,
            &laws.exit_start,
            &laws.delivery,
            &laws.homing,
        ] {
            let total: f64 = pmf.p.iter().sum();
            assert!((total - 1.0).abs() < 1e-12, "{total}");
        }
    }

    #[test]
    fn a_departure_turns_from_the_centre_to_its_heading() {
        // The foot-bot faces the centre: the outward headings (the half
        // plane away from it) need turns of pi/2..pi, mean 3 pi / 4; the
        // inward ones 0..pi/2, mean pi / 4; at the turning rate. The
        // contact robot turns at once. A first trip turns uniformly over
        // [0, pi] on top of its path.
        let cfg = paper();
        let laws = TravelLaws::new(&cfg);
        let (dt, omega) = (cfg.control_period, cfg.turn_rate());
        let pi = std::f64::consts::PI;
        let out = laws.turn_out.mean() * dt;
        let inward = laws.turn_in.mean() * dt;
        assert!((out - 0.75 * pi / omega).abs() < dt, "{out}");
        assert!((inward - 0.25 * pi / omega).abs() < dt, "{inward}");
        let first = laws.exit_start.mean() * dt - laws.exit_path_start / cfg.robot_speed;
        assert!((first - 0.5 * pi / omega).abs() < dt, "{first}");
        let contact = Config {
            sensing: kernel::config::SensingModel::Contact,
            wheel_axis: 0.0,
            ..paper()
        };
        let laws = TravelLaws::new(&contact);
        assert_eq!(laws.turn_out, TickPmf::fixed(0));
        assert_eq!(laws.turn_in, TickPmf::fixed(0));
    }

    #[test]
    fn rim_exit_matches_the_chord_law() {
        // From the rim, half the headings leave at once; the others cross a
        // chord 2 R cos(psi), psi uniform: mean path (1/2)(4R/pi) = 2R/pi.
        let cfg = Config {
            camera_range: 0.05,
            food_radius: 0.05,
            ..paper()
        };
        // camera_range = food_radius: the contact robot sees items once it
        // leaves the nest. The foot-bot waits arrival_depth inside the rim
        // and searches once across the ring it waits on: the same law on
        // the circle of radius R - depth.
        for (sensing, radius) in [
            (kernel::config::SensingModel::Contact, cfg.nest_radius),
            (
                kernel::config::SensingModel::Ir,
                cfg.nest_radius - arrival_depth(&cfg),
            ),
        ] {
            let laws = TravelLaws::new(&Config {
                sensing,
                ..cfg.clone()
            });
            let expected = 2.0 * radius / std::f64::consts::PI;
            assert!(
                (laws.exit_path_rim - expected).abs() < 1e-4,
                "{sensing:?}: {}",
                laws.exit_path_rim
            );
        }
    }

    #[test]
    fn homing_law_matches_a_direct_integral() {
        // Mean distance from a uniform point of the square to the rim,
        // against an independent coarser Riemann sum of the same integral.
        let cfg = paper();
        let laws = TravelLaws::new(&cfg);
        let (lo, hi, c) = (cfg.robot_radius, 4.0 - cfg.robot_radius, 2.0);
        let m = 400;
        let h = (hi - lo) / m as f64;
        let mut sum = 0.0;
        for i in 0..m {
            for j in 0..m {
                let x = lo + (i as f64 + 0.5) * h - c;
                let y = lo + (j as f64 + 0.5) * h - c;
                sum += ((x * x + y * y).sqrt() - 0.75).max(0.0);
            }
        }
        let direct = sum / (m * m) as f64 / cfg.robot_speed / cfg.control_period;
        assert!(
            (laws.homing.mean() - direct).abs() < 0.05,
            "{} vs {direct}",
            laws.homing.mean()
        );
    }

    #[test]
    fn retries_add_a_geometric_number_of_legs() {
        let first = TickPmf::fixed(2);
        let again = TickPmf {
            p: vec![0.0, 0.5, 0.5],
        };
        let c = 0.3;
        let r = first.retried(&again, c);
        // E = 2 + (c / (1 - c)) * 1.5, up to the series cut (1e-9 of the
        // mass, whose tail moves the mean by ~1e-8).
        let expected = 2.0 + c / (1.0 - c) * 1.5;
        assert!(
            (r.mean() - expected).abs() < 1e-6,
            "{} vs {expected}",
            r.mean()
        );
        assert!((r.p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!((r.p[2] - (1.0 - c)).abs() < 1e-8);
    }

    #[test]
    fn a_delay_keeps_its_mean_exactly() {
        let d = TickPmf {
            p: vec![0.25, 0.5, 0.25],
        };
        let e = d.delayed(0.37, 0.1);
        assert!((e.mean() - (d.mean() + 3.7)).abs() < 1e-12);
        assert!((e.p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn fixed_delay_and_survival() {
        let d = TickPmf::fixed(3);
        assert_eq!(d.mean(), 3.0);
        assert_eq!(d.survival(2), 1.0);
        assert_eq!(d.survival(3), 0.0);
    }
}
