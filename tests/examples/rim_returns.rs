//! What the kernel's deliveries meet at the rim, beside the model's
//! threading scenes (docs/model.md §13.6, "What the returns meet").
//!
//! From the kernel's traces: the crowd standing on the waiting ring (robots
//! in Wait or Deposit, at rest within 0.15 m inside the rim) at each
//! delivery's approach (its centre crossing 0.3 m beyond the rim inwards,
//! where the scenes start theirs) and when its trip left the rim. Then:
//! - every approach run again by `kernel::scene::rim_arrival` against that
//!   crowd standing still (the scenes' static crowd), and again with the
//!   other robots homing in front of it standing too, beside whether the
//!   kernel's delivery took over 30 s (the scenes' horizon) to get in, and
//!   the seconds it took where neither was held;
//! - for those home by their own gap (approach within 0.3 m of the exit
//!   point along the rim, as `analysis legs` counts them): whether a robot
//!   stands within a body width of the spot they left, by the deliveries
//!   that got in elsewhere while they were away, beside the model's
//!   chance from `threading::spot_share`;
//! - the uniform arrivals the chain's crowds hold, at each crowd size;
//! - the robots on the ring over time, as trips leave and as deliveries
//!   approach.
//!
//! cargo run --release -p swarm-tests --example rim_returns -- fixtures/paper-L4.json [runs] [rtsm|artm|frtm] [design world]

use kernel::geometry::Vec2;
use kernel::scene::rim_arrival;
use kernel::trace::{Record, Segment, TraceSink};
use kernel::world::State;
use kernel::{Config, PolicyKind, RunOptions};
use model::geometry::arrival_depth;
use model::threading::{spot_share, ReturnLag, Scenes, Threading, HORIZON, START};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::TAU;

/// A robot at rest this far inside the rim stands on the ring (m).
const RING_DEPTH: f64 = 0.15;
/// Home by its own gap: approach within this arc of the exit (m).
const OWN_GAP_ARC: f64 = 0.30;
/// Approaches before this (s) are the start-up's, left out.
const SETTLED: f64 = 120.0;

/// One delivery's approach: when and where it crossed `START` beyond the
/// rim, where and when its trip left the rim, how long until it deposited.
#[derive(Clone)]
struct Approach {
    robot: usize,
    t: f64,
    at: [f64; 2],
    exit: Option<(f64, f64)>,
    took_s: f64,
}

/// Collects the robots at rest and the deliveries' approaches.
struct Rim {
    centre: [f64; 2],
    rim: f64,
    at_rest: Vec<(f64, f64, [f64; 2])>,
    /// Loaded or empty robots' segments on their way home.
    homing: Vec<Segment>,
    exit: Vec<Option<(f64, f64)>>,
    /// Whether each robot is on a trip, and when trips began.
    searching: Vec<bool>,
    departures: Vec<f64>,
    /// Each robot's approach under way (its `took_s` set at its deposit).
    pending: Vec<Option<Approach>>,
    approaches: Vec<Approach>,
}

impl Rim {
    fn bearing(&self, p: [f64; 2]) -> f64 {
        (p[1] - self.centre[1]).atan2(p[0] - self.centre[0])
    }

    /// The robots on their way home other than `robot` in front of the
    /// ring at `t` (from 0.15 m inside the rim to `START` beyond it), the
    /// held ones among them, that overlap none of `crowd`, nor the spot
    /// `at`.
    fn in_front_at(&self, t: f64, robot: usize, crowd: &[Vec2], at: Vec2, body: f64) -> Vec<Vec2> {
        let c = Vec2::from(self.centre);
        let mut front: Vec<Vec2> = Vec::new();
        for h in &self.homing {
            if h.robot == robot || t < h.t0 || t >= h.t1 {
                continue;
            }
            let p = Vec2::new(h.p0[0] + h.v[0] * (t - h.t0), h.p0[1] + h.v[1] * (t - h.t0));
            let d = (p - c).norm();
            let clear = crowd
                .iter()
                .chain(&front)
                .chain([&at])
                .all(|q| (q - p).norm() > body);
            if d > self.rim - RING_DEPTH && d < self.rim + START && clear {
                front.push(p);
            }
        }
        front
    }

    /// How many robots are at rest in the nest at `t` off the ring.
    fn inside_at(&self, t: f64) -> usize {
        let c = Vec2::from(self.centre);
        self.at_rest
            .iter()
            .filter(|(t0, t1, p)| {
                *t0 <= t && t < *t1 && (Vec2::from(*p) - c).norm() <= self.rim - RING_DEPTH
            })
            .count()
    }

    /// The robots at rest on the ring at `t`.
    fn crowd_at(&self, t: f64) -> Vec<Vec2> {
        let c = Vec2::from(self.centre);
        self.at_rest
            .iter()
            .filter(|(t0, t1, p)| {
                let d = (Vec2::from(*p) - c).norm();
                *t0 <= t && t < *t1 && d > self.rim - RING_DEPTH && d <= self.rim
            })
            .map(|s| Vec2::from(s.2))
            .collect()
    }
}

/// The first time in the segment its centre crosses the circle of
/// `radius` about `c`, inwards or outwards.
fn crossing(c: [f64; 2], s: &Segment, radius: f64, inward: bool) -> Option<f64> {
    let (dx, dy) = (s.p0[0] - c[0], s.p0[1] - c[1]);
    let a = s.v[0] * s.v[0] + s.v[1] * s.v[1];
    let b = 2.0 * (dx * s.v[0] + dy * s.v[1]);
    let disc = b * b - 4.0 * a * (dx * dx + dy * dy - radius * radius);
    if a == 0.0 || disc < 0.0 {
        return None;
    }
    let sign = if inward { -1.0 } else { 1.0 };
    let r = (-b + sign * disc.sqrt()) / (2.0 * a);
    (r >= 0.0 && s.t0 + r <= s.t1).then_some(s.t0 + r)
}

impl TraceSink for Rim {
    fn enabled(&self) -> bool {
        true
    }

    fn write(&mut self, record: &Record) {
        let Record::Segment(s) = record else {
            return;
        };
        if matches!(s.state, State::Wait | State::Deposit) && s.v == [0.0, 0.0] {
            self.at_rest.push((s.t0, s.t1, s.p0));
        }
        if matches!(s.state, State::Delivery | State::Return) {
            self.homing.push(s.clone());
        }
        let at = |t: f64| [s.p0[0] + s.v[0] * (t - s.t0), s.p0[1] + s.v[1] * (t - s.t0)];
        match s.state {
            State::Wait => {
                self.exit[s.robot] = None;
                self.searching[s.robot] = false;
            }
            State::Search if self.exit[s.robot].is_none() => {
                if !self.searching[s.robot] {
                    self.searching[s.robot] = true;
                    self.departures.push(s.t0);
                }
                if let Some(t) = crossing(self.centre, s, self.rim, false) {
                    self.exit[s.robot] = Some((self.bearing(at(t)), t));
                }
            }
            State::Delivery | State::Return => {
                if let Some(t) = crossing(self.centre, s, self.rim + START, true) {
                    self.pending[s.robot] = Some(Approach {
                        robot: s.robot,
                        t,
                        at: at(t),
                        exit: self.exit[s.robot],
                        took_s: 0.0,
                    });
                }
            }
            State::Deposit => {
                if let Some(mut a) = self.pending[s.robot].take() {
                    a.took_s = s.t0 - a.t;
                    self.approaches.push(a);
                }
            }
            _ => {}
        }
    }
}

/// Counts, and a share as a percentage.
fn pct(k: usize, n: usize) -> f64 {
    100.0 * k as f64 / n.max(1) as f64
}

#[derive(Default)]
struct Held {
    n: usize,
    kernel: usize,
    scene: usize,
    /// Held by the scene with the robots homing in front standing too.
    fronted: usize,
    front: usize,
    crowd: usize,
    /// Of those both got in: how many, and their seconds from the
    /// approach to the deposit (kernel) and to getting in (scene).
    both_in: usize,
    kernel_s: f64,
    scene_s: f64,
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let Some(path) = args.get(1) else {
        eprintln!("usage: rim_returns <config.json> [runs] [rtsm|artm|frtm] [design world]");
        std::process::exit(2);
    };
    let cfg = std::fs::read_to_string(path)
        .map_err(|e| e.to_string())
        .and_then(|s| Config::from_json(&s).map_err(|e| e.to_string()))
        .unwrap_or_else(|e| {
            eprintln!("{path}: {e}");
            std::process::exit(2);
        });
    // A world of the design around the config, by name (`lhs-04`, ...).
    let cfg = match args.get(4) {
        None => cfg,
        Some(name) => match model::design::worlds(&cfg)
            .into_iter()
            .find(|w| &w.name == name)
        {
            Some(w) => w.cfg,
            None => {
                eprintln!("no world {name} in the design");
                std::process::exit(2);
            }
        },
    };
    let runs: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(30);
    let policy = match args.get(3).map(String::as_str) {
        Some("artm") => PolicyKind::Artm,
        Some("frtm") => PolicyKind::Frtm,
        _ => PolicyKind::Rtsm,
    };
    let c = Vec2::from(cfg.nest_center());
    let ring = cfg.nest_radius - arrival_depth(&cfg);
    let mut rng = ChaCha8Rng::seed_from_u64(0x0072_696d);
    // [elsewhere, own gap]; own gap by spot [free, taken] at the return.
    let (mut by_kind, mut by_spot) = (
        [Held::default(), Held::default()],
        [0, 1].map(|_| Held::default()),
    );
    // By deliveries that got in elsewhere meanwhile (0..=3, 4+): returns,
    // spot taken.
    let mut by_entries = [(0usize, 0usize); 5];
    // Approaches, and the robots at rest inside the nest off the ring then.
    let mut inside = (0usize, 0usize);
    // Robots on the ring: over time, at departures, at approaches.
    let mut weighted = [(0usize, 0usize); 3];
    let mut uniform_by_crowd: Vec<(usize, usize)> = vec![(0, 0); cfg.n_robots + 1];
    for seed in 1..=runs {
        let mut rim = Rim {
            centre: cfg.nest_center(),
            rim: cfg.nest_radius,
            at_rest: Vec::new(),
            homing: Vec::new(),
            searching: vec![false; cfg.n_robots],
            departures: Vec::new(),
            exit: vec![None; cfg.n_robots],
            pending: vec![None; cfg.n_robots],
            approaches: Vec::new(),
        };
        if let Err(e) = kernel::run_policy(&cfg, policy, seed, &mut rim, RunOptions::default()) {
            eprintln!("seed {seed}: {e}");
            std::process::exit(1);
        }
        let own_gap = |a: &Approach| {
            a.exit.is_some_and(|(e, _)| {
                let d = (rim.bearing(a.at) - e).rem_euclid(TAU);
                d.min(TAU - d) * cfg.nest_radius < OWN_GAP_ARC
            })
        };
        let elsewhere_in: Vec<f64> = rim
            .approaches
            .iter()
            .filter(|a| !own_gap(a))
            .map(|a| a.t + a.took_s)
            .collect();
        // The ring's crowd over time (each second) and as departures
        // leave it (the leaver not counted).
        let mut t = SETTLED;
        while t < cfg.duration() {
            weighted[0].0 += 1;
            weighted[0].1 += rim.crowd_at(t).len();
            t += 1.0;
        }
        for &t in rim.departures.iter().filter(|t| **t >= SETTLED) {
            weighted[1].0 += 1;
            weighted[1].1 += rim.crowd_at(t).len();
        }
        for a in rim.approaches.iter().filter(|a| a.t >= SETTLED) {
            weighted[2].0 += 1;
            weighted[2].1 += rim.crowd_at(a.t).len();
        }
        for a in rim.approaches.iter().filter(|a| a.t >= SETTLED) {
            let crowd = rim.crowd_at(a.t);
            inside.0 += 1;
            inside.1 += rim.inside_at(a.t);
            let Ok(scene) = rim_arrival(&cfg, &crowd, Vec2::from(a.at), HORIZON, rng.random())
            else {
                continue;
            };
            let (kernel_held, scene_held) = (a.took_s > HORIZON, scene.in_nest_s.is_none());
            let body = 2.0 * cfg.robot_radius * (1.0 + 1e-6);
            let front = rim.in_front_at(a.t, a.robot, &crowd, Vec2::from(a.at), body);
            let with_front: Vec<Vec2> = crowd.iter().chain(&front).copied().collect();
            let fronted = rim_arrival(&cfg, &with_front, Vec2::from(a.at), HORIZON, rng.random())
                .map_or(scene_held, |f| f.in_nest_s.is_none());
            if !own_gap(a) {
                let u = &mut uniform_by_crowd[crowd.len().min(cfg.n_robots)];
                u.0 += 1;
                u.1 += usize::from(scene_held);
            }
            let both_in = !kernel_held && !scene_held;
            let count = |h: &mut Held| {
                h.n += 1;
                if both_in {
                    h.both_in += 1;
                    h.kernel_s += a.took_s;
                    h.scene_s += scene.in_nest_s.unwrap_or(HORIZON);
                }
                h.kernel += usize::from(kernel_held);
                h.scene += usize::from(scene_held);
                h.fronted += usize::from(fronted);
                h.front += front.len();
                h.crowd += crowd.len();
            };
            count(&mut by_kind[usize::from(own_gap(a))]);
            let Some((exit, left_t)) = a.exit.filter(|_| own_gap(a)) else {
                continue;
            };
            let spot = c + Vec2::new(exit.cos(), exit.sin()) * ring;
            let taken = crowd
                .iter()
                .any(|p| (p - spot).norm() < 2.0 * cfg.robot_radius);
            count(&mut by_spot[usize::from(taken)]);
            let k = elsewhere_in
                .iter()
                .filter(|t| **t > left_t && **t < a.t)
                .count();
            by_entries[k.min(4)].0 += 1;
            by_entries[k.min(4)].1 += usize::from(taken);
        }
    }
    let world = args.get(4).map_or(String::new(), |w| format!(" {w}"));
    println!("{path}{world}, {policy:?}, {runs} runs: deliveries' approaches after {SETTLED} s, held over {HORIZON} s");
    let mean = |(n, sum): (usize, usize)| sum as f64 / n.max(1) as f64;
    println!(
        "  robots on the ring: {:.2} over time, {:.2} as a trip leaves, {:.2} as a delivery approaches",
        mean(weighted[0]),
        mean(weighted[1]),
        mean(weighted[2])
    );
    println!(
        "  at rest in the nest off the ring (deeper than {RING_DEPTH} m) at an approach: {:.2} robots",
        inside.1 as f64 / inside.0.max(1) as f64
    );
    for (h, name) in by_kind
        .iter()
        .zip(["landing elsewhere", "home by their own gap"])
    {
        println!(
            "  {name}: {}, {:.2} standing; kernel {:.1} %, the scene on the same crowd {:.1} %, with the {:.2} homing in front standing too {:.1} %",
            h.n,
            h.crowd as f64 / h.n.max(1) as f64,
            pct(h.kernel, h.n),
            pct(h.scene, h.n),
            h.front as f64 / h.n.max(1) as f64,
            pct(h.fronted, h.n)
        );
        let m = h.both_in.max(1) as f64;
        println!(
            "    of the {} in within {HORIZON} s in both: {:.1} s to deposit (kernel), {:.1} s to get in (scene)",
            h.both_in,
            h.kernel_s / m,
            h.scene_s / m
        );
    }
    for (h, name) in by_spot.iter().zip(["free", "taken"]) {
        println!(
            "  own gap, the spot {name} at the return: {} ({:.1} %); kernel {:.1} %, scene {:.1} %, with those in front {:.1} %",
            h.n,
            pct(h.n, by_spot[0].n + by_spot[1].n),
            pct(h.kernel, h.n),
            pct(h.scene, h.n),
            pct(h.fronted, h.n)
        );
    }
    let a = spot_share(&cfg);
    println!("  own gap, the spot taken at the return, by deliveries that got in elsewhere meanwhile (model: 1 - (1 - {a:.4})^n):");
    for (n, (returns, taken)) in by_entries.iter().enumerate() {
        let model = ReturnLag::Counted(n).taken(a);
        let plus = if n == 4 { "+" } else { "" };
        println!(
            "    {n}{plus}: {returns} returns, taken {:.1} % (model {:.1} %)",
            pct(*taken, *returns),
            100.0 * model
        );
    }
    let t = Threading::new(&cfg, Scenes::default());
    println!("  arrivals landing elsewhere held by the scene, the kernel's crowds / the chain's, by standing:");
    for (n, (tried, held)) in uniform_by_crowd
        .iter()
        .enumerate()
        .filter(|(_, u)| u.0 >= 20)
    {
        println!(
            "    {n:2}: {:.1} % of {tried} / {:.1} %",
            pct(*held, *tried),
            100.0 * t.at(n as f64).uniform.held
        );
    }
}
