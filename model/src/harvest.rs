//! How soon a searcher sights an item: the search hazard by time since it
//! left the nest, with items near the nest harvested first.
//!
//! A searcher sweeps a band of width 2 r_c at speed v, so it sights items
//! at rate `2 r_c v rho` where rho is the item density where it is. A trip
//! starts with a straight leg outwards, from the nest to a wall, along a
//! uniform heading, and a second leg from that wall to the next, on a
//! heading uniform over the half-plane away from it (`SecondLeg`); after
//! that the searcher's position is taken uniform over where robot centres
//! can be, so it meets the mean density `n_food / A` (A: the robot-centre
//! square) whatever the items' layout.
//!
//! Items are not uniform once foraging runs: every outward leg crosses the
//! ground next to the nest, and a taken item reappears anywhere. In steady
//! state an item at distance d from the centre is taken at rate
//! `h(d) = D S(d) 2 r_c / (2 pi d) + b`: the outward legs (D trips per
//! second) still unsighted at d (S, a leg that sights turns home) plus the
//! roaming searchers' sweep `b = N_roam 2 r_c v / A`. The item density is
//! then proportional to 1 / h (docs/model.md §13), depleted near the nest,
//! which is exactly where the outward leg begins, averaged over a mission
//! that starts from uniform items (`lag`).

use crate::competition::Contest;
use crate::geometry::{arrival_depth, TickPmf, TravelLaws};
use kernel::Config;

/// Grid points per side of the quadrature over the item region.
const GRID: usize = 120;
/// Headings of the outward leg.
const HEADINGS: usize = 180;

/// The sighting rate per roaming searcher (1/s): the mean item density.
pub fn uniform_rate(cfg: &Config, laws: &TravelLaws) -> f64 {
    2.0 * cfg.camera_range * cfg.robot_speed * cfg.n_food as f64 / laws.robot_area
}

/// Angles (rad) between an outward leg and the radial where it leaves the
/// seeing circle: uniform over (-pi/2, pi/2), at `EXIT_ANGLES` midpoints. A
/// departure from the rim on a uniform heading leaves at once at such an
/// angle, or crosses the nest and leaves the far side at the angle it
/// entered at (a chord's two ends make the same angle with the radial).
const EXIT_ANGLES: usize = 4;

fn exit_angles() -> impl Iterator<Item = f64> {
    (0..EXIT_ANGLES).map(|k| ((k as f64 + 0.5) / EXIT_ANGLES as f64 - 0.5) * std::f64::consts::PI)
}

/// A searcher's outward leg: from the seeing circle of radius `seeing`,
/// where it leaves along heading `a` at exit angle `psi` to the radial, to
/// the wall of the robot-centre square. Positions are from the nest
/// centre.
#[derive(Clone, Copy, Debug)]
struct OutwardLeg {
    start: [f64; 2],
    dir: [f64; 2],
    length: f64,
}

impl OutwardLeg {
    fn new(cfg: &Config, seeing: f64, a: f64, psi: f64) -> Self {
        let dir = [a.cos(), a.sin()];
        let start = [seeing * (a - psi).cos(), seeing * (a - psi).sin()];
        let length = to_wall(start, dir, square_half(cfg));
        OutwardLeg { start, dir, length }
    }

    fn at(&self, along: f64) -> [f64; 2] {
        [
            self.start[0] + along * self.dir[0],
            self.start[1] + along * self.dir[1],
        ]
    }
}

/// Half the side of the robot-centre square `[r, L - r]^2`, where items
/// lie, about the nest centre.
pub(crate) fn square_half(cfg: &Config) -> f64 {
    0.5 * cfg.arena_side - cfg.robot_radius
}

/// How far (m) a straight line from `p` along unit `u` runs inside the
/// square of half side `half` centred on the nest.
fn to_wall(p: [f64; 2], u: [f64; 2], half: f64) -> f64 {
    let axis = |p: f64, u: f64| {
        if u > 1e-12 {
            (half - p) / u
        } else if u < -1e-12 {
            (-half - p) / u
        } else {
            f64::INFINITY
        }
    };
    axis(p[0], u[0]).min(axis(p[1], u[1])).max(0.0)
}

/// The path length (m) a leg leaving the seeing circle (radius `seeing`)
/// at exit angle `psi` has run when it is at distance `d` from the centre:
/// `sqrt(d^2 - R^2 sin^2 psi) - R cos psi` (`d - R` for a radial leg).
fn path_to(seeing: f64, psi: f64, d: f64) -> f64 {
    let (c, s) = (psi.cos(), psi.sin());
    ((d * d - seeing * seeing * s * s).max(0.0).sqrt() - seeing * c).max(0.0)
}

/// Traffic that shapes the item layout, averaged over the mission.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Traffic {
    /// Trips started per second.
    pub departures: f64,
    /// Searchers past their outward leg.
    pub roaming: f64,
}

/// Midpoints of a quarter of the camera's front half-circle: a moving
/// searcher sights an item when it enters its camera disc, through the
/// front half-circle, at angle phi from the heading with flux
/// `v cos phi` per unit of arc; so its sighting rate is
/// `v r_c int_{-pi/2}^{pi/2} rho(front point) cos phi dphi`
/// (`2 r_c v rho` where rho is uniform, the swept band). Read at the front
/// points, not at the searcher, a density that grows away from the nest
/// is met about `pi r_c / 4` sooner.
const FRONT: usize = 4;

/// The front half-circle's quadrature for one side: (cos phi, sin phi,
/// weight), the weights proportional to cos phi and summing to 1. Built
/// once: the hazard reads it for every leg at every tick.
fn front_arc() -> &'static [(f64, f64, f64); FRONT] {
    static ARC: std::sync::LazyLock<[(f64, f64, f64); FRONT]> =
        std::sync::LazyLock::new(front_quadrature);
    &ARC
}

fn front_quadrature() -> [(f64, f64, f64); FRONT] {
    let mut arc = [(0.0, 0.0, 0.0); FRONT];
    for (k, a) in arc.iter_mut().enumerate() {
        let phi = (k as f64 + 0.5) / FRONT as f64 * std::f64::consts::FRAC_PI_2;
        *a = (phi.cos(), phi.sin(), phi.cos());
    }
    let total: f64 = arc.iter().map(|a| a.2).sum();
    for a in &mut arc {
        a.2 /= total;
    }
    arc
}

/// Radial step (m) of the outward legs' survival table.
const SURVIVAL_STEP: f64 = 0.01;
/// Fixed-point iterations of the layout with its legs' survival, and the
/// change in survival at which they stop.
const LAYOUT_ITERATIONS: usize = 200;
const LAYOUT_TOLERANCE: f64 = 1e-6;

/// Item density (per m^2) at distance `d` from the nest centre.
pub struct Layout {
    scale: f64,
    radial: f64,
    /// The share of outward legs still going, unsighted, at distance
    /// `k SURVIVAL_STEP` (from the seeing radius on; 1 inside it).
    survival: Vec<f64>,
    /// The share of outward legs whose sightings at distance
    /// `k SURVIVAL_STEP` come early enough in their T2 to take the item
    /// (`reach_by_t2`).
    reach: Vec<f64>,
    /// The share of departures with no item in view, the only ones that
    /// go out on a leg (`unsighted_departures`).
    on_a_leg: f64,
    /// The mission's length (s): items start uniform, and where they are
    /// taken slowly they have not reached their steady density by its end.
    mission: f64,
    background: f64,
    /// Departures per second (each takes the nearest item in view, if any,
    /// `InView`), and the circle of the spots they leave from, with the
    /// camera range that reaches from them.
    departures: f64,
    spot: f64,
    camera: f64,
    /// Where the outward legs begin (`TravelLaws::seeing_radius`), and
    /// half the side of the robot-centre square.
    seeing: f64,
    half: f64,
    keep_out: f64,
    uniform: f64,
    /// The take rate averaged over the items (weighted by the density):
    /// what a roaming searcher's sighting meets (`competition`).
    mean_take: f64,
}

impl Layout {
    /// The layout under `traffic`, with trips that leave an empty nest
    /// (`laws.exit_rim`).
    pub fn new(cfg: &Config, laws: &TravelLaws, traffic: Traffic) -> Self {
        Self::with_exit(cfg, laws, traffic, &laws.exit_rim)
    }

    /// The layout under `traffic`, with trips that take `exit` (ticks) to
    /// leave the nest: T2 runs from the trip's start, so the later a leg
    /// is out, the nearer the nest its search ends.
    pub fn with_exit(cfg: &Config, laws: &TravelLaws, traffic: Traffic, exit: &TickPmf) -> Self {
        let width = 2.0 * cfg.camera_range;
        let keep_out = cfg.nest_radius + cfg.food_radius;
        let (lo, hi) = (cfg.robot_radius, cfg.arena_side - cfg.robot_radius);
        let c = cfg.nest_center();
        let cell = (hi - lo) / GRID as f64;
        let distances: Vec<f64> = (0..GRID * GRID)
            .filter_map(|ij| {
                let x = lo + ((ij / GRID) as f64 + 0.5) * cell - c[0];
                let y = lo + ((ij % GRID) as f64 + 0.5) * cell - c[1];
                let d = (x * x + y * y).sqrt();
                (d > keep_out).then_some(d)
            })
            .collect();
        let area = distances.len() as f64 * cell * cell;
        let radial = traffic.departures.max(0.0) * width / std::f64::consts::TAU;
        let background = traffic.roaming.max(0.0) * width * cfg.robot_speed / laws.robot_area;
        let far = distances.iter().cloned().fold(keep_out, f64::max) + cell;
        // The cells binned into rings of the survival table's step: (mean
        // distance, area), which is all the normalisation needs.
        let mut rings = vec![(0.0, 0.0); (far / SURVIVAL_STEP).ceil() as usize + 1];
        for &d in &distances {
            let ring = &mut rings[(d / SURVIVAL_STEP) as usize];
            ring.0 += d * cell * cell;
            ring.1 += cell * cell;
        }
        let rings: Vec<(f64, f64)> = rings
            .into_iter()
            .filter(|r| r.1 > 0.0)
            .map(|(sum, area)| (sum / area, area))
            .collect();
        let steps = (far / SURVIVAL_STEP).ceil() as usize + 2;
        let mut layout = Layout {
            scale: 0.0,
            radial,
            survival: vec![1.0; steps],
            reach: reach_by_t2(cfg, laws, exit, steps),
            on_a_leg: 1.0,
            mission: cfg.duration(),
            background,
            departures: traffic.departures.max(0.0),
            spot: cfg.nest_radius - arrival_depth(cfg),
            camera: cfg.camera_range,
            seeing: laws.seeing_radius,
            half: square_half(cfg),
            keep_out,
            uniform: cfg.n_food as f64 / area,
            mean_take: 0.0,
        };
        if radial > 0.0 || background > 0.0 || layout.departures > 0.0 {
            // The legs' survival depends on the layout and the layout on
            // it: iterated to its fixed point, damped (docs/model.md §13,
            // "Searching").
            for _ in 0..LAYOUT_ITERATIONS {
                layout.normalise(&rings, cfg.n_food as f64);
                let next = layout.leg_survival();
                let mut change = 0.0f64;
                for (s, n) in layout.survival.iter_mut().zip(&next) {
                    let mixed = 0.5 * (*s + n);
                    change = change.max((mixed - *s).abs());
                    *s = mixed;
                }
                let on_a_leg = 0.5 * (layout.on_a_leg + layout.unsighted_departures(&rings));
                change = change.max((on_a_leg - layout.on_a_leg).abs());
                layout.on_a_leg = on_a_leg;
                if change < LAYOUT_TOLERANCE {
                    break;
                }
            }
            layout.normalise(&rings, cfg.n_food as f64);
            let (mut taken, mut items) = (0.0, 0.0);
            for &(d, area) in &rings {
                let n = area * layout.density(d);
                taken += n * layout.take_rate(d);
                items += n;
            }
            layout.mean_take = if items > 0.0 { taken / items } else { 0.0 };
        }
        layout
    }

    /// The take rate (1/s) of the item a roaming searcher sights: the
    /// layout's `take_rate` averaged over the items.
    pub fn mean_take_rate(&self) -> f64 {
        self.mean_take
    }

    /// Sets `scale` so that the item region (`rings` of (distance, area))
    /// holds `n_food` items on the mission's average (`density`).
    fn normalise(&mut self, rings: &[(f64, f64)], n_food: f64) {
        let (mut start, mut steady) = (0.0, 0.0);
        for &(d, area) in rings {
            let h = self.take_rate(d);
            start += area * self.uniform * lag(h * self.mission);
            steady += area * settled(h, self.mission);
        }
        self.scale = ((n_food - start) / steady).max(0.0);
    }

    /// The share of outward legs that reach each step of the table
    /// unsighted: a leg from the seeing radius sights at `leg_rate` per
    /// metre of its path (the hazard `SearchHazard` integrates along it),
    /// so it is still going at d with chance exp(-int leg_rate ds) along
    /// its path to d (`path_to`), averaged over the exit angles.
    fn leg_survival(&self) -> Vec<f64> {
        let (seeing, steps) = (self.seeing, self.survival.len());
        let rates: Vec<f64> = (0..steps)
            .map(|k| self.leg_rate(((k as f64 - 0.5) * SURVIVAL_STEP).max(seeing)))
            .collect();
        let mut mean = vec![0.0; steps];
        for psi in exit_angles() {
            let mut integral = 0.0;
            let mut before = 0.0;
            for (k, m) in mean.iter_mut().enumerate() {
                let d = k as f64 * SURVIVAL_STEP;
                if d > seeing {
                    let path = path_to(seeing, psi, d);
                    integral += rates[k] * (path - before);
                    before = path;
                }
                *m += (-integral).exp() / EXIT_ANGLES as f64;
            }
        }
        mean
    }

    /// Sightings per metre of a searcher at distance `x` from the centre
    /// heading straight out (`FRONT`): `2 r_c` times the density on its
    /// camera's front half-circle, weighted by `cos phi`. Averaged over
    /// headings, a front point at distance D lies inside the item square
    /// for the share of headings `inside_share(D)`.
    pub fn leg_rate(&self, x: f64) -> f64 {
        let rc = self.camera;
        2.0 * rc
            * front_arc()
                .iter()
                .map(|&(c, s, w)| {
                    let d = (x + rc * c).hypot(rc * s);
                    w * self.density(d) * inside_share(d, self.half)
                })
                .sum::<f64>()
    }

    /// The legs' survival at distance `d` (linear between steps).
    fn survival_at(&self, d: f64) -> f64 {
        interpolate(&self.survival, SURVIVAL_STEP, d)
    }

    /// The share of departures whose outward leg reaches distance `x`
    /// still searching: nothing in view at the start, no sighting on the
    /// way, T2 not over.
    pub fn searching_at(&self, x: f64) -> f64 {
        self.on_a_leg * self.survival_at(x) * interpolate(&self.reach, SURVIVAL_STEP, x)
    }

    /// The share of departures with no item in view from their spot: a
    /// departure that sees one captures it and sweeps no leg. An item at
    /// distance d is in view of the share psi / pi of the spots
    /// (`seen_from`), so one spot sees mu = sum over rings of items x psi /
    /// pi, and items are a Poisson field: none in view with chance e^-mu
    /// (`InView` takes the same field on its own quadrature).
    fn unsighted_departures(&self, rings: &[(f64, f64)]) -> f64 {
        let mu: f64 = rings
            .iter()
            .map(|&(d, area)| area * self.density(d) * self.seen_from(d))
            .sum();
        (-mu).exp()
    }

    /// The share of the departures' spots that have an item at distance
    /// `d` in camera range. Spots are uniform on a circle of radius R_s;
    /// an item at distance d is within r_c of the share psi / pi of them,
    /// cos psi = (d^2 + R_s^2 - r_c^2) / (2 d R_s).
    fn seen_from(&self, d: f64) -> f64 {
        let cos = (d * d + self.spot * self.spot - self.camera * self.camera)
            / (2.0 * d * self.spot).max(1e-12);
        cos.clamp(-1.0, 1.0).acos() / std::f64::consts::PI
    }

    /// Rate at which an item at distance `d` is taken (1/s): by the outward
    /// legs still searching there (those of departures with nothing in
    /// view, unsighted so far, before their T2), the roaming searchers,
    /// and the departures that see it from where they stood (`seen_from`;
    /// in a harvested band an item in view is nearly always the only one,
    /// so each of those departures takes it).
    ///
    /// A leg sights the item when it enters the camera's front
    /// half-circle (`FRONT`): at lateral offset `b = r_c sin phi` from the
    /// leg, legs lie `D / (2 pi d)` per metre of offset, and the one at
    /// offset b is at `x = sqrt(d^2 - b^2) - r_c cos phi` then; so the legs
    /// take it at `D / (2 pi d) 2 r_c` times the front arc's mean of the
    /// legs still searching at x (no nearer than the seeing radius, where
    /// legs begin).
    pub fn take_rate(&self, d: f64) -> f64 {
        self.searchers_take_rate(d) + self.departures * self.seen_from(d)
    }

    /// `take_rate` less the departures that see the item from where they
    /// stood: the rate at which searchers (outward legs and roaming) take
    /// an item at distance `d`. The finite version's chases
    /// (`Options::chases`) race those departures one by one instead.
    pub fn searchers_take_rate(&self, d: f64) -> f64 {
        let rc = self.camera;
        let searching: f64 = front_arc()
            .iter()
            .map(|&(c, s, w)| {
                let b = rc * s;
                let x = ((d * d - b * b).max(0.0).sqrt() - rc * c).max(self.seeing);
                w * self.searching_at(x)
            })
            .sum();
        self.radial * searching / d + self.background
    }

    pub fn density(&self, d: f64) -> f64 {
        if d <= self.keep_out {
            0.0
        } else if self.scale == 0.0 {
            self.uniform
        } else {
            // Taken at rate h and replaced uniformly: from the uniform
            // start the density relaxes to its steady scale / h at rate h,
            // so over a mission of length T its mean is
            // scale / h + (uniform - scale / h) g(h T).
            let h = self.take_rate(d);
            self.uniform * lag(h * self.mission) + self.scale * settled(h, self.mission)
        }
    }
}

/// How long a searcher's capture of a sighted item takes (s): from the
/// camera's range to touching it, at the robot's speed.
pub fn capture_s(cfg: &Config) -> f64 {
    let touch = cfg.robot_radius + cfg.food_radius;
    (cfg.camera_range - touch).max(0.0) / cfg.robot_speed
}

/// The share of outward legs whose sightings at distance
/// `k SURVIVAL_STEP` from the nest centre, k < `steps`, take their item:
/// T2 counts from the trip's start, and a capture still going at T2 is
/// given up (`controller`, `capture_gives_up`), so the sighting must come
/// a capture's time (`capture_s`) before it. A leg that left the nest
/// after `a` ticks (law `exit`) at the seeing radius reaches d after a
/// further path_to(d) / v (`path_to`, by exit angle), so it takes what it
/// sights there with chance P(exit <= T2 - capture - path / v) (the CDF
/// read linearly between ticks), averaged over the exit angles.
fn reach_by_t2(cfg: &Config, laws: &TravelLaws, exit: &TickPmf, steps: usize) -> Vec<f64> {
    let per_tick = cfg.robot_speed * cfg.control_period;
    let k2 = cfg.t2_steps as f64 - capture_s(cfg) / cfg.control_period;
    let mut cdf = Vec::with_capacity(exit.p.len());
    let mut sum = 0.0;
    for p in &exit.p {
        sum += p;
        cdf.push(sum);
    }
    let cdf_at = |x: f64| -> f64 {
        if x < 0.0 || cdf.is_empty() {
            return 0.0;
        }
        let k = x.floor() as usize;
        match (cdf.get(k), cdf.get(k + 1)) {
            (Some(a), Some(b)) => a + (b - a) * (x - k as f64),
            _ => sum,
        }
    };
    (0..steps)
        .map(|k| {
            let d = k as f64 * SURVIVAL_STEP;
            exit_angles()
                .map(|psi| cdf_at(k2 - path_to(laws.seeing_radius, psi, d) / per_tick))
                .sum::<f64>()
                / EXIT_ANGLES as f64
        })
        .collect()
}

/// The share of headings from the centre along which the point at
/// distance `d` lies inside the square of half side `half`: all up to
/// `half`, none past the corner, else those within `pi / 4 - acos(half /
/// d)` of a diagonal.
fn inside_share(d: f64, half: f64) -> f64 {
    if d <= half {
        1.0
    } else if d >= half * std::f64::consts::SQRT_2 {
        0.0
    } else {
        1.0 - (half / d).acos() / std::f64::consts::FRAC_PI_4
    }
}

/// (1 - g(hT)) / h: the steady density's weight in the mission's mean;
/// T / 2 as h goes to 0 (ground no leg reaches before T2 and no roaming
/// searcher sweeps is never taken).
fn settled(h: f64, mission: f64) -> f64 {
    let x = h * mission;
    if x < 1e-6 {
        0.5 * mission * (1.0 - x / 3.0)
    } else {
        (1.0 - lag(x)) / h
    }
}

/// The mean over [0, T] of exp(-h t), as a function of x = h T:
/// (1 - e^-x) / x (1 at x = 0).
fn lag(x: f64) -> f64 {
    if x < 1e-9 {
        1.0
    } else {
        -(-x).exp_m1() / x
    }
}

/// Second legs per outward heading (midpoints of the half-plane).
const SECOND_LEGS: usize = 12;

/// A searcher's second leg (docs/model.md §13, "Searching"): from where
/// its outward leg met the wall of the robot-centre square, on a heading
/// uniform over the half-plane away from that wall (the contact robot
/// takes a uniform allowed heading; the foot-bot a uniform free one, and
/// one pointing back at the wall meets it again at once), to the next
/// wall. Positions are from the nest centre.
#[derive(Clone, Copy, Debug)]
struct SecondLeg {
    start: [f64; 2],
    dir: [f64; 2],
    length: f64,
    /// The sine of the angle between this leg and the outward leg
    /// reversed, when the two run back along each other (else 1: no
    /// overlap), and twice the camera range: the first leg's band.
    overlap_sin: f64,
    band: f64,
    /// Half the side of the robot-centre square, where items lie.
    half: f64,
}

impl SecondLeg {
    /// The second legs after an outward leg along unit `dir` that met the
    /// wall at `start`.
    fn fan(cfg: &Config, start: [f64; 2], dir: [f64; 2]) -> Vec<SecondLeg> {
        let half = square_half(cfg);
        let [c, s] = dir;
        let normal = if start[0].abs() >= start[1].abs() {
            [-start[0].signum(), 0.0]
        } else {
            [0.0, -start[1].signum()]
        };
        let base = normal[1].atan2(normal[0]);
        (0..SECOND_LEGS)
            .map(|j| {
                let phi = ((j as f64 + 0.5) / SECOND_LEGS as f64 - 0.5) * std::f64::consts::PI;
                let (dx, dy) = ((base + phi).cos(), (base + phi).sin());
                let length = to_wall(start, [dx, dy], half);
                // Running back along the outward leg (towards -(c, s)).
                let back = -(dx * c + dy * s) > 0.0;
                let overlap_sin = if back { (dx * s - dy * c).abs() } else { 1.0 };
                SecondLeg {
                    start,
                    dir: [dx, dy],
                    length,
                    overlap_sin,
                    band: 2.0 * cfg.camera_range,
                    half,
                }
            })
            .collect()
    }

    /// The sighting rate `along` metres into the leg (None past its end):
    /// the sweep of the items there, of which the share within its own
    /// outward band is already seen (none was sighted).
    fn rate(&self, along: f64, sweep: f64, table: &DensityTable) -> Option<f64> {
        if along > self.length {
            return None;
        }
        let along = along.max(0.0);
        let p = [
            self.start[0] + along * self.dir[0],
            self.start[1] + along * self.dir[1],
        ];
        let fresh = (along * self.overlap_sin / self.band).min(1.0);
        Some(sweep * ahead(p, self.dir, 0.5 * self.band, self.half, table) * fresh)
    }
}

/// The mean density on the front half-circle (`FRONT`, weights by
/// `cos phi`, both sides) of a camera of range `rc` at `p` heading `u`
/// (unit), from the nest centre; no items beyond the walls of the
/// robot-centre square of half side `half`.
fn ahead(p: [f64; 2], u: [f64; 2], rc: f64, half: f64, table: &DensityTable) -> f64 {
    let at = |x: f64, y: f64| {
        if x.abs() <= half && y.abs() <= half {
            table.at(x.hypot(y))
        } else {
            0.0
        }
    };
    front_arc()
        .iter()
        .map(|&(c, s, w)| {
            let (fx, fy) = (p[0] + rc * c * u[0], p[1] + rc * c * u[1]);
            let (sx, sy) = (-rc * s * u[1], rc * s * u[0]);
            0.5 * w * (at(fx + sx, fy + sy) + at(fx - sx, fy - sy))
        })
        .sum()
}

/// The layout's density tabulated by distance (linear between steps):
/// the second legs read it at points off the radial legs.
struct DensityTable {
    step: f64,
    values: Vec<f64>,
}

impl DensityTable {
    const STEP: f64 = 0.005;

    fn new(layout: &Layout, max: f64) -> Self {
        let n = (max / Self::STEP).ceil() as usize + 2;
        let values = (0..n)
            .map(|i| layout.density(i as f64 * Self::STEP))
            .collect();
        Self {
            step: Self::STEP,
            values,
        }
    }

    fn at(&self, d: f64) -> f64 {
        interpolate(&self.values, self.step, d)
    }
}

/// `values` tabulated at `k step` (at least two of them), read at `d`:
/// linear between steps, held at the last step's far value past the end,
/// the first value before 0.
fn interpolate(values: &[f64], step: f64, d: f64) -> f64 {
    let x = (d / step).max(0.0);
    let k = (x as usize).min(values.len() - 2);
    let f = (x - k as f64).min(1.0);
    values[k] * (1.0 - f) + values[k + 1] * f
}

/// Rings and directions of the quadrature around a starting searcher.
const VIEW_RINGS: usize = 40;
const VIEW_DIRECTIONS: usize = 90;

/// What a searcher sees the instant its trip starts: robots wait where they
/// arrived, just inside the rim, so an item within camera range of that
/// spot is in view at once and the search is over before it began (the
/// kernel: among items already in range, the nearest). With items a
/// Poisson field of the harvested density `rho` (`Layout`), the nearest
/// item is beyond `x` with chance exp(-Lambda(x)), Lambda(x) the expected
/// items within x of the spot (outside the nest's keep-out and inside the
/// robot-centre square). Each outcome is a capture (turn from facing the
/// centre, as the robot arrived, towards the item, at the turning rate;
/// then drive to touching distance) and a delivery (straight to the rim and
/// the arrival depth past it), in ticks, with its probability; the chance
/// of any outcome is 1 - exp(-Lambda(r_c)).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct InView {
    pub outcomes: Vec<Outcome>,
}

/// One way a trip with an item in view at its start goes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outcome {
    /// Capture and delivery, in ticks.
    pub capture: usize,
    pub delivery: usize,
    /// Its probability.
    pub p: f64,
    /// The race for the item with the other robots that take it
    /// (`competition`): lost with chance `contest.lost`, after
    /// `lost_after` ticks of Capture; its item is taken at `take_rate`
    /// per second (`Layout::take_rate`), by searchers alone at
    /// `searcher_rate` (`Layout::searchers_take_rate`).
    pub contest: Contest,
    pub lost_after: usize,
    pub take_rate: f64,
    pub searcher_rate: f64,
}

impl InView {
    /// What is in view with the items laid out as `layout`.
    pub fn new(cfg: &Config, layout: &Layout) -> Self {
        let (dt, v) = (cfg.control_period, cfg.robot_speed);
        let depth = arrival_depth(cfg);
        let spot = cfg.nest_radius - depth;
        let c = cfg.nest_center();
        let (lo, hi) = (cfg.robot_radius, cfg.arena_side - cfg.robot_radius);
        let touch = cfg.robot_radius + cfg.food_radius;
        let omega = cfg.turn_rate();
        let ticks = |seconds: f64| (seconds / dt).round().max(0.0) as usize;
        let dr = cfg.camera_range / VIEW_RINGS as f64;
        let dphi = std::f64::consts::TAU / VIEW_DIRECTIONS as f64;
        let mut outcomes = Vec::new();
        let mut seen = 0.0f64; // Lambda at the inner edge of the ring
        for k in 0..VIEW_RINGS {
            let rho = (k as f64 + 0.5) * dr;
            // The ring's cells: expected items, and each one's outcome.
            let cells: Vec<(f64, usize, usize, Contest, [f64; 2])> = (0..VIEW_DIRECTIONS)
                .filter_map(|j| {
                    let phi = (j as f64 + 0.5) * dphi;
                    // The spot at (spot, 0) from the centre; phi = 0 points outwards.
                    let (x, y) = (spot + rho * phi.cos(), rho * phi.sin());
                    let inside = [x + c[0], y + c[1]];
                    if inside.iter().any(|q| *q < lo || *q > hi) {
                        return None;
                    }
                    let d = x.hypot(y);
                    let items = layout.density(d) * rho * dr * dphi;
                    // Facing the centre (phi = pi): the turn is |phi - pi|.
                    let turn = (phi - std::f64::consts::PI).abs();
                    let capture = turn / omega + (rho - touch).max(0.0) / v;
                    let delivery = ((d - cfg.nest_radius).max(0.0) + depth) / v;
                    let take = layout.take_rate(d);
                    let contest = Contest::new(take, capture);
                    let rates = [take, layout.searchers_take_rate(d)];
                    (items > 0.0).then_some((
                        items,
                        ticks(capture),
                        ticks(delivery),
                        contest,
                        rates,
                    ))
                })
                .collect();
            let ring: f64 = cells.iter().map(|c| c.0).sum();
            if ring <= 0.0 {
                continue;
            }
            // Nearest in this ring: beyond the rings inside, not beyond this one.
            let p = (-seen).exp() - (-(seen + ring)).exp();
            for (items, capture, delivery, contest, [take_rate, searcher_rate]) in cells {
                outcomes.push(Outcome {
                    capture,
                    delivery,
                    p: p * items / ring,
                    contest,
                    lost_after: contest.lost_after_ticks(dt),
                    take_rate,
                    searcher_rate,
                });
            }
            seen += ring;
        }
        Self { outcomes }
    }

    /// The chance that an item is in view as the trip starts.
    pub fn chance(&self) -> f64 {
        self.outcomes.iter().map(|o| o.p).sum()
    }
}

/// The chance of a sighting in tick `tau` after leaving the nest, given no
/// sighting before (`per_tick[tau - 1]`); past the end, the last value.
#[derive(Clone, Debug, PartialEq)]
pub struct SearchHazard {
    pub per_tick: Vec<f64>,
    /// The chance that a sighting in tick `tau` after leaving happens on
    /// the outward leg (`on_leg[tau - 1]`); past the end, 0 (roaming).
    pub on_leg: Vec<f64>,
    /// Expected time a searcher spends on its outward leg (s): until the
    /// wall or a sighting, whichever comes first.
    pub outward_s: f64,
    /// The mean sighting rate of searchers on their second leg (1/s),
    /// weighted by the searchers still unsighted there: for the record.
    pub second_leg_rate: f64,
}

impl SearchHazard {
    pub fn new(cfg: &Config, laws: &TravelLaws, traffic: Traffic) -> Self {
        Self::with_layout(cfg, laws, &Layout::new(cfg, laws, traffic))
    }

    /// The hazard with the items laid out as `layout` (built once by a
    /// caller that needs it for `InView` too: it is a grid quadrature).
    ///
    /// A searcher goes out on its leg (heading `a`, uniform), and at the
    /// wall turns onto a second leg (`SecondLeg`): a heading uniform over
    /// the half-plane away from that wall, straight to the next wall, where
    /// the roaming rate takes over. On the second leg it sees the layout's
    /// density where it is, less the band its own first leg swept.
    pub fn with_layout(cfg: &Config, laws: &TravelLaws, layout: &Layout) -> Self {
        let dt = cfg.control_period;
        let v = cfg.robot_speed;
        let sweep = 2.0 * cfg.camera_range * v;
        let roam = uniform_rate(cfg, laws);
        // The square about the centred nest looks the same from headings a
        // quarter turn apart, so one quadrant of the headings is their mixture.
        let quadrant = HEADINGS / 4;
        let headings: Vec<f64> = (0..quadrant)
            .map(|k| (k as f64 + 0.5) * std::f64::consts::TAU / HEADINGS as f64)
            .collect();
        let legs: Vec<OutwardLeg> = headings
            .iter()
            .flat_map(|&a| exit_angles().map(move |psi| (a, psi)))
            .map(|(a, psi)| OutwardLeg::new(cfg, laws.seeing_radius, a, psi))
            .collect();
        let seconds: Vec<Vec<SecondLeg>> = legs
            .iter()
            .map(|l| SecondLeg::fan(cfg, l.at(l.length), l.dir))
            .collect();
        let longest = legs.iter().map(|l| l.length).fold(0.0, f64::max);
        let longest_second = seconds
            .iter()
            .flatten()
            .map(|s| s.length)
            .fold(0.0, f64::max);
        let ticks = (((longest + longest_second) / v / dt).ceil() as usize + 1)
            .min(cfg.t2_steps as usize + 1)
            .max((longest / v / dt).ceil() as usize + 1);
        let table = DensityTable::new(layout, longest.max(1.0) * 2.0 + 1.0);
        let half = square_half(cfg);
        // Survival per (heading, second leg), then of the mixture.
        let fan = SECOND_LEGS as f64;
        let mut hazard_sum = vec![vec![0.0f64; SECOND_LEGS]; legs.len()];
        let mut survival = Vec::with_capacity(ticks + 1);
        survival.push(1.0);
        let mut outward_s = 0.0;
        let mut on_leg = Vec::with_capacity(ticks);
        // Second legs: unsighted searchers x rate, and unsighted searchers.
        let mut second = (0.0, 0.0);
        for tau in 1..=ticks {
            let along = v * (tau as f64 - 0.5) * dt;
            let out = v * tau as f64 * dt;
            let mut leg_sightings = 0.0;
            let mut still_out = 0.0;
            for (k, leg) in legs.iter().enumerate() {
                let l = leg.length;
                let on_first = if out <= l {
                    sweep * ahead(leg.at(along), leg.dir, cfg.camera_range, half, &table)
                } else {
                    0.0
                };
                for (j, h) in hazard_sum[k].iter_mut().enumerate() {
                    let rate = if out <= l {
                        leg_sightings += (-*h).exp() * -(-on_first * dt).exp_m1();
                        still_out += (-*h).exp();
                        on_first
                    } else {
                        let along = v * (tau as f64 - 0.5) * dt - l;
                        match seconds[k][j].rate(along, sweep, &table) {
                            Some(rate) => {
                                second.0 += (-*h).exp() * rate;
                                second.1 += (-*h).exp();
                                rate
                            }
                            None => roam,
                        }
                    };
                    *h += rate * dt;
                }
            }
            let n = legs.len() as f64 * fan;
            let s = hazard_sum.iter().flatten().map(|h| (-h).exp()).sum::<f64>() / n;
            let sightings = survival[tau - 1] - s;
            on_leg.push(if sightings > 0.0 {
                (leg_sightings / n / sightings).min(1.0)
            } else {
                0.0
            });
            survival.push(s);
            outward_s += dt * still_out / n;
        }
        let mut per_tick: Vec<f64> = survival
            .windows(2)
            .map(|w| if w[0] > 0.0 { 1.0 - w[1] / w[0] } else { 1.0 })
            .collect();
        per_tick.push(-(-roam * dt).exp_m1());
        Self {
            per_tick,
            on_leg,
            outward_s,
            second_leg_rate: if second.1 > 0.0 {
                second.0 / second.1
            } else {
                roam
            },
        }
    }

    /// The chance that a sighting in tick `tau >= 1` after leaving happens
    /// on the outward leg: the searcher then carries its item home along
    /// the leg it went out by (docs/model.md §13.2, "Home by the gap it
    /// left through").
    pub fn on_leg_at(&self, tau: usize) -> f64 {
        self.on_leg
            .get(tau.saturating_sub(1))
            .copied()
            .unwrap_or(0.0)
    }

    /// The share of the sightings within `max` ticks out that have the
    /// property whose chance in tick `tau` is `chance[tau - 1]` (0 past its
    /// end).
    pub fn share(&self, chance: &[f64], max: usize) -> f64 {
        let s = self.survival(max);
        let (mut leg, mut all) = (0.0, 0.0);
        for tau in 1..=max {
            let p = s[tau - 1] - s[tau];
            leg += p * chance.get(tau - 1).copied().unwrap_or(0.0);
            all += p;
        }
        if all > 0.0 {
            leg / all
        } else {
            0.0
        }
    }

    /// The chance of a sighting in tick `tau >= 1` after leaving.
    pub fn at(&self, tau: usize) -> f64 {
        let i = tau.saturating_sub(1).min(self.per_tick.len() - 1);
        self.per_tick[i]
    }

    /// P(no sighting in the first `tau` ticks out), for `tau` up to `max`.
    pub fn survival(&self, max: usize) -> Vec<f64> {
        let mut s = Vec::with_capacity(max + 1);
        let mut level = 1.0;
        s.push(level);
        for tau in 1..=max {
            level *= 1.0 - self.at(tau);
            s.push(level);
        }
        s
    }

    /// Mean sighting rate over the first `seconds` out (1/s), for the record.
    pub fn mean_rate(&self, seconds: f64, dt: f64) -> f64 {
        let n = (seconds / dt).round().max(1.0) as usize;
        let s = self.survival(n);
        -s[n].ln() / seconds
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_chance_of_an_item_in_view_is_the_poisson_law_of_the_items_in_view() {
        // Uniform items (no traffic): Lambda = density x the area of the
        // camera disc around the spot outside the keep-out, by a fine
        // Cartesian quadrature independent of InView's polar one.
        let cfg = Config::default();
        let laws = TravelLaws::new(&cfg);
        let layout = Layout::new(&cfg, &laws, Traffic::default());
        let view = InView::new(&cfg, &layout);
        let spot = cfg.nest_radius - arrival_depth(&cfg);
        let (rc, keep) = (cfg.camera_range, cfg.nest_radius + cfg.food_radius);
        let n = 800;
        let h = 2.0 * rc / n as f64;
        let mut area = 0.0;
        for i in 0..n {
            for j in 0..n {
                let (x, y) = (-rc + (i as f64 + 0.5) * h, -rc + (j as f64 + 0.5) * h);
                if x * x + y * y < rc * rc && (spot + x).hypot(y) > keep {
                    area += h * h;
                }
            }
        }
        let lambda = layout.density(keep + 0.1) * area;
        let expected = 1.0 - (-lambda).exp();
        assert!(
            (view.chance() - expected).abs() < 0.01,
            "{} against {expected}",
            view.chance()
        );
        // Captures: at most the turn (pi / omega) plus the drive from the
        // camera's edge; deliveries: at most the camera range plus the depth.
        let dt = cfg.control_period;
        let most_capture = (std::f64::consts::PI / cfg.turn_rate() + rc / cfg.robot_speed) / dt;
        for o in &view.outcomes {
            assert!(o.p >= 0.0 && (o.capture as f64) <= most_capture + 1.0);
            assert!((o.delivery as f64) <= (rc + arrival_depth(&cfg)) / cfg.robot_speed / dt + 1.0);
            // A loss happens inside the capture, if at all.
            assert!((0.0..1.0).contains(&o.contest.lost));
            assert!(o.contest.lost == 0.0 || o.lost_after <= o.capture.max(1));
        }
    }

    #[test]
    fn the_leg_share_is_that_of_searchers_drawn_one_by_one() {
        // A Monte Carlo of the searcher the hazard describes: a uniform
        // heading, the local rate along its straight leg; at the wall a
        // heading uniform over the half-plane away from it, the local rate
        // along that second leg less its outward band, walked step by step
        // until it leaves the square; the roaming rate past it. The local
        // rate is read at one front point per tick, at an angle phi
        // uniform over the front half-circle, as `pi cos phi` times the
        // density there (none past the walls): its mean is the front arc's
        // integral (`FRONT`), so a sighting with chance rate x dt per tick
        // is the hazard's. The share of the sightings within 30 s that fall
        // on the first leg, and the chance of none. 40,000 searchers: sds
        // below 0.003.
        use rand::{Rng, SeedableRng};
        let (cfg, laws) = setup();
        let traffic = Traffic {
            departures: 0.2,
            roaming: 2.0,
        };
        let layout = Layout::new(&cfg, &laws, traffic);
        let hazard = SearchHazard::with_layout(&cfg, &laws, &layout);
        let (dt, v) = (cfg.control_period, cfg.robot_speed);
        let (sweep, roam) = (2.0 * cfg.camera_range * v, uniform_rate(&cfg, &laws));
        let max = 300;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let (mut on_leg, mut sighted) = (0u32, 0u32);
        let half = 2.0 - cfg.robot_radius;
        let band = 2.0 * cfg.camera_range;
        let rc = cfg.camera_range;
        let ahead = |p: [f64; 2], u: [f64; 2], phi: f64| {
            let (c, s) = (phi.cos(), phi.sin());
            let q = [
                p[0] + rc * (c * u[0] - s * u[1]),
                p[1] + rc * (c * u[1] + s * u[0]),
            ];
            if q[0].abs() > half || q[1].abs() > half {
                0.0
            } else {
                0.5 * std::f64::consts::PI * c * layout.density(q[0].hypot(q[1]))
            }
        };
        for _ in 0..40_000 {
            let a = rng.random::<f64>() * std::f64::consts::TAU;
            let psi = (rng.random::<f64>() - 0.5) * std::f64::consts::PI;
            let u1 = [a.cos(), a.sin()];
            let p0 = [
                laws.seeing_radius * (a - psi).cos(),
                laws.seeing_radius * (a - psi).sin(),
            ];
            // Walked to the wall in steps of 1 mm.
            let mut l = 0.0;
            while (p0[0] + (l + 1e-3) * u1[0]).abs() <= half
                && (p0[1] + (l + 1e-3) * u1[1]).abs() <= half
            {
                l += 1e-3;
            }
            let w = [p0[0] + l * u1[0], p0[1] + l * u1[1]];
            let inward = if w[0].abs() >= w[1].abs() {
                [-w[0].signum(), 0.0]
            } else {
                [0.0, -w[1].signum()]
            };
            let phi = (rng.random::<f64>() - 0.5) * std::f64::consts::PI;
            let b = inward[1].atan2(inward[0]) + phi;
            let u2 = [b.cos(), b.sin()];
            let mut second_over = false;
            for tau in 1..=max {
                let along = v * tau as f64 * dt <= l;
                let phi = (rng.random::<f64>() - 0.5) * std::f64::consts::PI;
                let rate = if along {
                    let s1 = v * (tau as f64 - 0.5) * dt;
                    sweep * ahead([p0[0] + s1 * u1[0], p0[1] + s1 * u1[1]], u1, phi)
                } else if second_over {
                    roam
                } else {
                    let s2 = (v * (tau as f64 - 0.5) * dt - l).max(0.0);
                    let p = [w[0] + s2 * u2[0], w[1] + s2 * u2[1]];
                    if p[0].abs() > half || p[1].abs() > half {
                        second_over = true;
                        roam
                    } else {
                        // Distance from the outward leg's line, if behind the wall point.
                        let back = (w[0] - p[0]) * u1[0] + (w[1] - p[1]) * u1[1] > 0.0;
                        let off = ((p[0] - w[0]) * u1[1] - (p[1] - w[1]) * u1[0]).abs();
                        let fresh = if back { (off / band).min(1.0) } else { 1.0 };
                        sweep * ahead(p, u2, phi) * fresh
                    }
                };
                if rng.random::<f64>() < rate * dt {
                    sighted += 1;
                    on_leg += u32::from(along);
                    break;
                }
            }
        }
        let share = f64::from(on_leg) / f64::from(sighted);
        let expected = hazard.share(&hazard.on_leg, max);
        let none = 1.0 - f64::from(sighted) / 40_000.0;
        let survival = hazard.survival(max)[max];
        assert!(
            (none - survival).abs() < 0.012,
            "unsighted {none} against {survival}"
        );
        assert!(share > 0.05 && share < 0.95, "share {share}");
        assert!(
            (share - expected).abs() < 0.012,
            "{share} against {expected}"
        );
        // Past the longest leg every sighting is a roaming one.
        assert_eq!(hazard.on_leg_at(hazard.on_leg.len() + 1), 0.0);
    }

    fn setup() -> (Config, TravelLaws) {
        let cfg = Config::default();
        let laws = TravelLaws::new(&cfg);
        (cfg, laws)
    }

    #[test]
    fn legs_take_nothing_they_cannot_capture_before_t2() {
        // A leg out of the nest at once (no exit) takes what it sights at
        // d only while T2 leaves a capture's time after its path to d
        // (`path_to`, longer for an oblique leg): at each d the share of
        // the exit angles whose path is short enough; 1 near the nest, 0
        // far out. A slower exit shortens every path's allowance by its
        // own length.
        let cfg = Config {
            arena_side: 6.0,
            t2_steps: 200,
            ..Config::default()
        };
        let laws = TravelLaws::new(&cfg);
        let per_tick = cfg.robot_speed * cfg.control_period;
        let allowance = (cfg.t2_steps as f64 - capture_s(&cfg) / cfg.control_period) * per_tick;
        for (exit, spare) in [(0, allowance), (50, allowance - 50.0 * per_tick)] {
            let reach = reach_by_t2(&cfg, &laws, &TickPmf::fixed(exit), 800);
            let mut checked = 0;
            for (k, r) in reach.iter().enumerate() {
                let d = k as f64 * SURVIVAL_STEP;
                let paths: Vec<f64> = exit_angles()
                    .map(|psi| path_to(laws.seeing_radius, psi, d))
                    .collect();
                // Away from every angle's edge, where the CDF is linear.
                if paths.iter().any(|p| (p - spare).abs() < per_tick) {
                    continue;
                }
                let share =
                    paths.iter().filter(|p| **p < spare).count() as f64 / paths.len() as f64;
                assert!((r - share).abs() < 1e-12, "at {d} m: {r} against {share}");
                checked += 1;
            }
            assert!(reach[0] == 1.0 && reach[799] == 0.0 && checked > 700);
        }
        // Ground no leg reaches and no roamer sweeps keeps its items
        // (finite, not NaN): the layout still holds every item.
        let layout = Layout::with_exit(
            &cfg,
            &laws,
            Traffic {
                departures: 0.2,
                roaming: 0.0,
            },
            &TickPmf::fixed(0),
        );
        assert!(layout.take_rate(2.9) < 1e-12);
        assert!(layout.density(2.9).is_finite() && layout.density(2.9) > layout.density(1.0));
    }

    #[test]
    fn departures_with_an_item_in_view_sweep_no_leg() {
        // The share of departures on a leg is the chance that none of the
        // items is in camera range of the spot: e^-mu, mu the items in view.
        let (cfg, laws) = setup();
        let far = Config {
            camera_range: 1.0,
            ..cfg.clone()
        };
        let traffic = Traffic {
            departures: 0.2,
            roaming: 0.5,
        };
        let near = Layout::new(&cfg, &laws, traffic);
        let wide = Layout::new(&far, &TravelLaws::new(&far), traffic);
        assert!(near.on_a_leg > 0.0 && near.on_a_leg < 1.0);
        assert!(
            wide.on_a_leg < near.on_a_leg,
            "{} {}",
            wide.on_a_leg,
            near.on_a_leg
        );
        let view = InView::new(&cfg, &near);
        assert!(
            (1.0 - view.chance() - near.on_a_leg).abs() < 0.02,
            "in view {} against {}",
            view.chance(),
            1.0 - near.on_a_leg
        );
    }

    #[test]
    fn layout_holds_every_item() {
        let (cfg, laws) = setup();
        for traffic in [
            Traffic::default(),
            Traffic {
                departures: 0.2,
                roaming: 2.0,
            },
            Traffic {
                departures: 0.5,
                roaming: 0.0,
            },
        ] {
            let layout = Layout::new(&cfg, &laws, traffic);
            // Integrate the density over the item region on a finer grid.
            let (lo, hi, m) = (cfg.robot_radius, 4.0 - cfg.robot_radius, 400);
            let h = (hi - lo) / m as f64;
            let mut total = 0.0;
            for i in 0..m {
                for j in 0..m {
                    let x = lo + (i as f64 + 0.5) * h - 2.0;
                    let y = lo + (j as f64 + 0.5) * h - 2.0;
                    total += layout.density((x * x + y * y).sqrt()) * h * h;
                }
            }
            assert!((total - 25.0).abs() < 0.05, "{traffic:?}: {total}");
        }
    }

    #[test]
    fn the_legs_survival_is_that_of_the_layout_it_shapes() {
        // At the fixed point the survival table is the survival of a leg
        // through the final density (to the iteration's tolerance), falls
        // with distance, and a leg that sights turns home, so the far
        // items are taken more slowly than by legs that never stop.
        let (cfg, laws) = setup();
        let traffic = Traffic {
            departures: 0.2,
            roaming: 0.5,
        };
        let layout = Layout::new(&cfg, &laws, traffic);
        let again = layout.leg_survival();
        for (a, b) in layout.survival.iter().zip(&again) {
            assert!((a - b).abs() < 1e-4, "{a} against {b}");
        }
        assert!(layout.survival_at(1.0) > layout.survival_at(2.0));
        assert!(layout.survival_at(2.0) < 1.0);
        assert!(layout.take_rate(2.0) < layout.radial / 2.0 + layout.background + 1e-12);
    }

    #[test]
    fn the_mission_average_relaxes_from_the_uniform_start() {
        // g(x) = (1 - e^-x)/x: 1 at 0, e.g. 0.632 at 1, 1/x far out.
        assert_eq!(lag(0.0), 1.0);
        assert!((lag(1.0) - (1.0 - (-1.0f64).exp())).abs() < 1e-15);
        assert!((lag(1e4) - 1e-4).abs() < 1e-12);
        // An item barely taken keeps the uniform start's density; one taken
        // fast sits at its steady scale / h.
        let (cfg, laws) = setup();
        let layout = Layout::new(&cfg, &laws, Traffic::default());
        assert_eq!(layout.density(1.5), layout.uniform);
    }

    #[test]
    fn items_thin_out_near_the_nest_under_traffic() {
        let (cfg, laws) = setup();
        let layout = Layout::new(
            &cfg,
            &laws,
            Traffic {
                departures: 0.2,
                roaming: 2.0,
            },
        );
        assert!(layout.density(0.9) < layout.density(1.5));
        assert!(layout.density(1.5) < layout.density(2.5));
        assert_eq!(layout.density(0.5), 0.0);
    }

    #[test]
    fn without_traffic_the_hazard_is_the_sweep_of_uniform_items() {
        // An 8 m arena, so that every leg's camera disc is clear of the
        // nest and of the walls at once.
        let cfg = Config {
            arena_side: 8.0,
            ..Config::default()
        };
        let laws = TravelLaws::new(&cfg);
        let hz = SearchHazard::new(&cfg, &laws, Traffic::default());
        // Outward leg: items uniform over the item region, 2 r_c v n / A_items.
        let keep_out = cfg.nest_radius + cfg.food_radius;
        let a_items =
            (8.0 - 2.0 * cfg.robot_radius).powi(2) - std::f64::consts::PI * keep_out * keep_out;
        let outward = 2.0 * cfg.camera_range * cfg.robot_speed * 25.0 / a_items;
        // The most oblique leg's disc clears the nest's keep-out when its
        // robot is r_c beyond it (`path_to`).
        let psi = exit_angles().fold(0.0f64, |m, p| m.max(p.abs()));
        let clear = path_to(laws.seeing_radius, psi, keep_out + cfg.camera_range);
        let tau = (clear / cfg.robot_speed / 0.1).ceil() as usize + 2;
        let q = hz.at(tau);
        assert!(
            (q - (1.0 - (-outward * 0.1f64).exp())).abs() < 1e-2 * q,
            "{q}"
        );
        // Roaming: the uniform rate.
        let roam = uniform_rate(&cfg, &laws);
        assert!((hz.at(100_000) - (1.0 - (-roam * 0.1f64).exp())).abs() < 1e-12);
    }
}
