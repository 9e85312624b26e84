//! Expected avoidances per second, from kinetic-theory encounter rates.
//!
//! Two discs sense each other at centre distance d = 2r + g, so a robot
//! sweeps a band of width 2d. Against a robot moving at the same speed in
//! an independent uniform direction the mean relative speed is 4v/pi;
//! against a standing one it is v. Positions are taken uniform over the
//! area robot centres can reach, except where the nest makes that false:
//! robots stand on the nest's rim (they stop as their centre crosses it),
//! so robots leaving through the rim and robots arriving at it meet the
//! standing crowd there; only on their first trip do robots leave from the
//! start lattice, spread over the nest's inside.

use crate::geometry::TravelLaws;
use crate::threading::{CaptureDelay, CrowdExit, ReturnLag, Scenes, Threading};
use kernel::Config;

/// A function of the crowd on the rim tabulated on a fine grid of crowd
/// sizes and read by linear interpolation: the solver asks for it at every
/// tick, and each exact value is a quadrature.
#[derive(Clone, Debug, Default)]
struct Table {
    step: f64,
    values: Vec<f64>,
}

impl Table {
    /// Values per robot of crowd: the interpolation error of a smooth
    /// function on this grid is far below the model's accuracy (tested).
    const PER_ROBOT: usize = 16;

    fn new(max: f64, f: impl Fn(f64) -> f64) -> Self {
        let step = 1.0 / Self::PER_ROBOT as f64;
        let len = (max / step).ceil() as usize + 2;
        Self {
            step,
            values: (0..len).map(|i| f(i as f64 * step)).collect(),
        }
    }

    fn at(&self, x: f64) -> f64 {
        let u = (x.max(0.0) / self.step).min((self.values.len() - 1) as f64);
        let i = (u.floor() as usize).min(self.values.len() - 2);
        let w = u - i as f64;
        self.values[i] * (1.0 - w) + self.values[i + 1] * w
    }
}

/// Pocket widths s in (d, 2d) (midpoints of 8 bins) with the avoidance
/// rate of an arrival trapped in each, averaged over 8 landing points across
/// the pocket, each followed for 30 s (`pocket::bounce`).
fn pocket_rates(cfg: &Config) -> Vec<(f64, f64)> {
    if cfg.sensing == kernel::config::SensingModel::Ir {
        // The foot-bot bounces once per side-step cycle, whatever the width.
        return vec![(blocking_reach(cfg), 1.0 / side_step_cycle(cfg))];
    }
    let rules = crate::pocket::Rules::new(cfg);
    let d = rules.reach;
    let bins = 8;
    (0..bins)
        .map(|i| {
            let s = d * (1.0 + (i as f64 + 0.5) / bins as f64);
            let (mut avoidances, mut seconds) = (0u32, 0.0);
            for j in 0..bins {
                let x = s * ((j as f64 + 0.5) / bins as f64 - 0.5);
                let b = crate::pocket::bounce(&rules, s, x, 30.0);
                if !b.escaped {
                    avoidances += b.avoidances;
                    seconds += b.seconds;
                }
            }
            (
                s,
                if seconds > 0.0 {
                    avoidances as f64 / seconds
                } else {
                    0.0
                },
            )
        })
        .collect()
}

/// Where arrivals at the rim end up (`Encounters::rim_crowd`).
#[derive(Clone, Copy, Debug, Default)]
struct RimCrowd {
    /// Share of arrivals trapped between a closed pair.
    trapped: f64,
    /// Share blocked that side-step past.
    sliding: f64,
}

#[derive(Clone, Debug)]
pub struct Encounters {
    /// Encounter rate of one pair of mobile robots (1/s); each encounter
    /// is two avoidances.
    pub mobile_pair: f64,
    /// Encounter rate of one pair of robots both on their way out across
    /// the nest (1/s): the same kinetic rate over the nest's area.
    pub nest_pair: f64,
    /// Rate at which one searcher meets one given standing robot (1/s).
    pub search_standing: f64,
    /// Avoidances of one robot leaving the start lattice, per standing robot.
    pub exit_start: f64,
    /// Share of rim departures that head inwards, across the nest.
    inwards: f64,
    /// The chance that a searcher blocked on its way out of the nest turns
    /// back inwards (`reflected_inwards`).
    reflected: f64,
    /// Standing robots per metre of rim, per standing robot (1 / 2 pi R).
    rim_density: f64,
    /// Band width 2d (m) and the sideways gain of one side-step (m).
    width: f64,
    side_step: f64,
    /// By crowd size, up to the most robots a rim holds: the blocked and
    /// the trapped share of arrivals, and a trapped one's avoidances per
    /// second.
    blocked: Table,
    pockets: Table,
    occupied: Table,
    trap_rate: Table,
    /// By crowd size: the chance that a departure heading outwards from
    /// the rim is clear of its neighbours (`outward_clear_exact`).
    outward_clear: Table,
    /// The foot-bot's front cone (rad): a neighbour beside a departure
    /// sweeps through it only if the heading tilts towards it by more than
    /// 90 deg minus the cone. None for the contact robot, whose departure
    /// heading is chosen clear of its neighbours.
    departure_cone: Option<f64>,
    /// The foot-bot's arrivals at the crowd, followed with the kernel's
    /// controller (`threading`); None for the contact robot, whose rim is
    /// the rods' pockets above.
    threading: Option<Threading>,
    /// The scenes under trial: departures leave through the crowd by the
    /// exit scenes (`Options::crowd_exit`), own-gap returns may find their
    /// spot taken by an arrival meanwhile (`Options::gap_fills`).
    scenes: Scenes,
    n_total: f64,
}

/// How far to the side of a robot's path the centre of another may be and
/// still turn it aside (m). The contact robot: the sensing reach 2r + g.
/// The foot-bot: its front rays (within +-cone of the heading, from the
/// body surface out to `ir_range`) sweep a band of half-width
/// (r + ir_range) sin(cone) as it drives, and a body of radius r whose
/// centre is within that band plus r meets one of them (0.259 m for the
/// reference's foot-bot, against 0.2 m for the contact robot).
pub fn blocking_reach(cfg: &Config) -> f64 {
    match cfg.sensing {
        kernel::config::SensingModel::Ir => {
            let cone = cfg
                .ir_front_cone_deg
                .to_radians()
                .min(std::f64::consts::FRAC_PI_2);
            (cfg.robot_radius + cfg.ir_range) * cone.sin() + cfg.robot_radius
        }
        _ => cfg.sensing_reach(),
    }
}

/// Seconds one side-step of a goal-bound robot takes, from the avoidance to
/// heading for the goal again. The contact robot turns at once:
/// `side_step_time`. The foot-bot first rotates in place to the free heading
/// nearest the goal, which keeps the free margin (75 deg) from the lit
/// sensor: from a first-lit ray at bearing beta, uniform over the front
/// cone (+-70 deg), that is margin - |beta|, 40 deg on average; it drives
/// the side-step; it rotates back as far; and it senses again at the next
/// control tick.
pub fn side_step_cycle(cfg: &Config) -> f64 {
    match cfg.sensing {
        kernel::config::SensingModel::Ir => {
            let turn = (cfg.ir_free_margin_deg - 0.5 * cfg.ir_front_cone_deg)
                .max(0.0)
                .to_radians();
            cfg.side_step_time + 2.0 * turn / cfg.turn_rate() + cfg.control_period
        }
        _ => cfg.side_step_time,
    }
}

/// The chance that a searcher blocked by the standing crowd as it leaves
/// the nest takes a new heading back into it.
///
/// The contact robot takes a heading uniform among those pointing away
/// from the blocker (docs/model.md §4), which points inwards unless the
/// impact angle alpha tilts the allowed half circle outwards:
/// P = 1 - |alpha| / pi, alpha = asin(beta) for a uniform impact parameter
/// beta in [-1, 1], so 1 - (pi/2 - 1)/pi = 0.82.
///
/// The foot-bot takes a heading uniform over the free ones: all but those
/// within the free margin m (75 deg) of the lit ray, which meets the
/// blocker at a bearing b from its heading, taken uniform over the front
/// cone. It reaches the rim at an angle g to the outward normal uniform in
/// (-90, 90) deg (a chord across the disc meets the circle as it left it),
/// so a free heading h points back in when |g + h| > 90 deg. Quadrature
/// over g, b and h.
pub fn reflected_inwards(cfg: &Config) -> f64 {
    if cfg.sensing != kernel::config::SensingModel::Ir {
        return 1.0 - (std::f64::consts::FRAC_PI_2 - 1.0) / std::f64::consts::PI;
    }
    const N: usize = 60;
    let (pi, half) = (std::f64::consts::PI, std::f64::consts::FRAC_PI_2);
    let inward: f64 = (0..N)
        .map(|i| {
            let g = -half + pi * (i as f64 + 0.5) / N as f64;
            over_free_headings(cfg, N, |h| {
                let a = (g + h).rem_euclid(std::f64::consts::TAU);
                let a = if a > pi { a - std::f64::consts::TAU } else { a };
                if a.abs() > half {
                    1.0
                } else {
                    0.0
                }
            })
            .unwrap_or(1.0)
        })
        .sum();
    inward / N as f64
}

/// Seconds a searcher turned back by the standing crowd spends rotating
/// to its new heading: none for the contact robot (it turns at once); for
/// the foot-bot the rotation to a heading uniform over the free ones (all
/// but the margin either side of the lit ray, at a bearing uniform over
/// the front cone), the shorter way round, at the turning rate.
pub fn reflection_turn_s(cfg: &Config) -> f64 {
    if cfg.sensing != kernel::config::SensingModel::Ir {
        return 0.0;
    }
    let tau = std::f64::consts::TAU;
    let turn = over_free_headings(cfg, 200, |h| {
        let h = h.rem_euclid(tau);
        h.min(tau - h)
    });
    turn.unwrap_or(0.0) / cfg.turn_rate()
}

/// The mean of `f(h)` over the foot-bot's new heading h (relative to its
/// old one) after an avoidance: uniform over the free headings, all but
/// those within the free margin of the lit ray, whose bearing is uniform
/// over the front cone. Midpoint rule, `n` points each way; `None` when
/// the margin leaves no free heading.
fn over_free_headings(cfg: &Config, n: usize, f: impl Fn(f64) -> f64) -> Option<f64> {
    let (cone, margin) = (
        cfg.ir_front_cone_deg.to_radians(),
        cfg.ir_free_margin_deg.to_radians(),
    );
    let free = std::f64::consts::TAU - 2.0 * margin;
    if free <= 0.0 {
        return None;
    }
    let mut sum = 0.0;
    for j in 0..n {
        let b = -cone + 2.0 * cone * (j as f64 + 0.5) / n as f64;
        for k in 0..n {
            // Free headings: from b + m round to b + 2 pi - m.
            sum += f(b + margin + free * (k as f64 + 0.5) / n as f64);
        }
    }
    Some(sum / (n * n) as f64)
}

impl Encounters {
    pub fn new(cfg: &Config, laws: &TravelLaws) -> Self {
        Self::with_scenes(cfg, laws, Scenes::default())
    }

    /// [`Encounters::new`] with the foot-bot's scenes under trial that
    /// `scenes` asks for (`Options::crowd_exit`, `Options::gap_fills`).
    pub fn with_scenes(cfg: &Config, laws: &TravelLaws, scenes: Scenes) -> Self {
        let width = 2.0 * blocking_reach(cfg);
        let v = cfg.robot_speed;
        let nest_area = std::f64::consts::PI * cfg.nest_radius * cfg.nest_radius;
        let rim = std::f64::consts::TAU * cfg.nest_radius;
        let mut enc = Self {
            mobile_pair: width * 4.0 * v / std::f64::consts::PI / laws.robot_area,
            nest_pair: width * 4.0 * v / std::f64::consts::PI / nest_area,
            search_standing: width * v / laws.robot_area,
            exit_start: width * laws.exit_path_start / nest_area,
            inwards: 1.0 - laws.exit_rim.p[0],
            reflected: reflected_inwards(cfg),
            rim_density: 1.0 / rim,
            width,
            side_step: cfg.robot_speed * cfg.side_step_time,
            blocked: Table::default(),
            pockets: Table::default(),
            occupied: Table::default(),
            trap_rate: Table::default(),
            outward_clear: Table::default(),
            departure_cone: match cfg.sensing {
                kernel::config::SensingModel::Ir => Some(
                    cfg.ir_front_cone_deg
                        .to_radians()
                        .min(std::f64::consts::FRAC_PI_2),
                ),
                _ => None,
            },
            threading: (cfg.sensing == kernel::config::SensingModel::Ir)
                .then(|| Threading::new(cfg, scenes)),
            scenes,
            n_total: cfg.n_robots as f64,
        };
        // At most C / d robots fit on the rim; no more than N_T stand there.
        let most = (rim / blocking_reach(cfg)).min(enc.n_total);
        enc.blocked = Table::new(most, |n| enc.blocked_exact(n));
        enc.pockets = Table::new(most, |n| enc.trapped_exact(n));
        enc.occupied = Table::new(most, |n| enc.occupied_exact(n));
        let bounces = pocket_rates(cfg);
        enc.trap_rate = Table::new(most, |n| enc.trap_rate_exact(n, &bounces));
        enc.outward_clear = Table::new(most, |n| enc.outward_clear_exact(n));
        enc
    }

    /// The chance that a foot-bot leaving the rim on an outward heading,
    /// at alpha to the outward normal (uniform in +-90 deg), is clear of
    /// the neighbour on the side it tilts to. That neighbour is s along the
    /// rim (s = d + g, the Tonks spacing of `blocked_exact`, the departing
    /// robot counted among the `n`), so the path passes its centre at
    /// s cos(alpha) with the neighbour ahead of the robot; it sweeps
    /// through the front cone c only if alpha > 90 deg - c, and then blocks
    /// the path if s cos(alpha) < d: clear with chance
    /// P(s >= d / cos(alpha)) = exp(-d (1 / cos(alpha) - 1) / mu).
    fn outward_clear_exact(&self, n: f64) -> f64 {
        let Some(cone) = self.departure_cone else {
            return 1.0;
        };
        if n <= 1.0 {
            return 1.0;
        }
        let (d, mu) = (0.5 * self.width, self.mean_gap(n));
        let k = 360;
        let half = std::f64::consts::FRAC_PI_2;
        (0..k)
            .map(|i| {
                let a = (i as f64 + 0.5) / k as f64 * half;
                if a <= half - cone {
                    1.0
                } else {
                    (-d * (1.0 / a.cos() - 1.0) / mu).exp()
                }
            })
            .sum::<f64>()
            / k as f64
    }

    /// The chance that a foot-bot leaving the rim for an item in view is
    /// blocked at once by a neighbour: it heads outwards, towards the item,
    /// so this is the outward departure's chance (`outward_clear`, its
    /// heading taken uniform in +-90 deg as there). Never for the contact
    /// robot.
    pub fn in_view_start_blocked(&self, standing: f64) -> f64 {
        1.0 - self.outward_clear.at(standing)
    }

    /// The chance that a departure from the rim is blocked at once by a
    /// neighbour (it headed outwards, `outward_clear`), with `standing`
    /// robots on the rim. It then turns to a new heading and leaves again.
    pub fn rim_start_blocked(&self, standing: f64) -> f64 {
        (1.0 - self.inwards) * (1.0 - self.outward_clear.at(standing))
    }

    /// Avoidances per second among `mobile` robots, of which `searching`
    /// search and `exiting` of those are still crossing the nest on their
    /// way out, with `standing` robots in the nest. Every trip starts and
    /// ends at the nest, so movers are not uniform: the exiting ones are
    /// taken uniform over the nest's disc, the others over the arena (and
    /// the two groups do not meet). E[M (M - 1)] is taken as
    /// M^2 (1 - 1/N_T), its value when M is binomial over the N_T robots.
    /// The exiting robots' encounters with the standing crowd are those of
    /// [`Encounters::per_rim_departure`].
    pub fn rate(&self, mobile: f64, searching: f64, exiting: f64, standing: f64) -> f64 {
        let pairs = |m: f64| m * m * (1.0 - 1.0 / self.n_total);
        let roaming = (mobile - exiting).max(0.0);
        self.mobile_pair * pairs(roaming)
            + self.nest_pair * pairs(exiting)
            + self.search_standing * (searching - exiting).max(0.0) * standing
    }

    /// The standing crowd on the rim as hard rods (a Tonks gas): `n` robots
    /// at random on the circle of length C = 2 pi R, no two centres closer
    /// than d (they avoided each other while arriving), so the spacing of
    /// neighbours is s = d + g with g exponential of mean
    /// mu = (C - n d) / n. A path across the rim is blocked where it passes
    /// within d of a centre; the blocked share is `n E[min(s, 2d)] / C`.
    /// An arrival aimed between the centres of a *closed* pair (s < 2d: no
    /// path passes) bounces between the two, **trapped** until one of them
    /// leaves (`pocket` follows it with the controller's rules): share
    /// `n E[s; s < 2d] / C` of the pockets' width. A pocket holds one
    /// trapped robot, which bounces above it: a later arrival aimed there
    /// meets it first and is turned aside, so each of the `trapped` robots
    /// takes the width of the pocket it is in out of the share, and arrivals
    /// land in pockets by width, so that is the length-biased width
    /// E[s^2; s < 2d] / E[s; s < 2d]. The rest of the blocked ones
    /// side-step past.
    fn rim_crowd(&self, standing: f64, trapped: f64) -> RimCrowd {
        // Tabulated once (`Encounters::new`): the solver asks at every tick.
        let n = standing.max(0.0);
        let blocked = self.blocked.at(n);
        let free = self.pockets.at(n) - trapped.max(0.0) * self.occupied.at(n);
        let trapped = free.clamp(0.0, blocked);
        RimCrowd {
            trapped,
            sliding: blocked - trapped,
        }
    }

    /// Mean spacing of neighbours beyond d (m), with `n` on the rim.
    fn mean_gap(&self, n: f64) -> f64 {
        let rim = 1.0 / self.rim_density;
        ((rim - n * 0.5 * self.width) / n).max(1e-9)
    }

    /// The blocked share `n E[min(s, 2d)] / C = n (d + mu P(g < d)) / C`.
    fn blocked_exact(&self, n: f64) -> f64 {
        if n <= 0.0 {
            return 0.0;
        }
        let (d, mu) = (0.5 * self.width, self.mean_gap(n));
        (n * (d - mu * (-d / mu).exp_m1()) * self.rim_density).min(1.0)
    }

    /// The trapped share `n E[s; g < d] / C`, with
    /// E[s; g < d] = d P(g < d) + E[g; g < d] = (d + mu) P(g < d) - d P(g >= d).
    fn trapped_exact(&self, n: f64) -> f64 {
        if n <= 0.0 {
            return 0.0;
        }
        let (d, mu) = (0.5 * self.width, self.mean_gap(n));
        let open = (-d / mu).exp();
        (n * ((d + mu) * (1.0 - open) - d * open) * self.rim_density).min(1.0)
    }

    /// The share of the rim one trapped robot takes out of the pockets:
    /// the length-biased pocket width over C, with
    /// E[s^2; g < d] = d^2 P + 2d E[g; g < d] + E[g^2; g < d],
    /// E[g^2; g < d] = 2 mu^2 - e^{-d/mu} (d^2 + 2 d mu + 2 mu^2).
    fn occupied_exact(&self, n: f64) -> f64 {
        // Below a twentieth of a robot the pocket share is nil anyway, and
        // the moments below lose their digits to cancellation.
        let (d, mu) = (0.5 * self.width, self.mean_gap(n.max(0.05)));
        let open = (-d / mu).exp();
        let closed = 1.0 - open;
        let g1 = mu * closed - d * open;
        let g2 = 2.0 * mu * mu - open * (d * d + 2.0 * d * mu + 2.0 * mu * mu);
        let s1 = d * closed + g1;
        let s2 = d * d * closed + 2.0 * d * g1 + g2;
        if s1 > 0.0 {
            s2 / s1 * self.rim_density
        } else {
            0.0
        }
    }

    /// A trapped arrival's avoidances per second with `n` on the rim: the
    /// bounce rate of each pocket width (`pocket_rates`), weighted by how
    /// often an arrival lands in a pocket that wide (its width times the
    /// density of s).
    fn trap_rate_exact(&self, n: f64, bounces: &[(f64, f64)]) -> f64 {
        let (d, mu) = (0.5 * self.width, self.mean_gap(n.max(1e-9)));
        let (mut sum, mut weight) = (0.0, 0.0);
        for &(s, rate) in bounces {
            let w = s * (-(s - d) / mu).exp();
            sum += w * rate;
            weight += w;
        }
        if weight > 0.0 {
            sum / weight
        } else {
            0.0
        }
    }

    /// Avoidances (one per side-step of `v side_step_time`, taken straight
    /// across) of an arrival that is blocked but not trapped, taken as for
    /// the outer half band of a robot: from a uniform point of it there is
    /// u ~ U(0, d) to go, so E[ceil(u / step)] = sum_{k >= 0} (1 - k step / d)^+.
    fn slide_steps(&self) -> f64 {
        let x = 0.5 * self.width / self.side_step;
        (0..=x.floor() as usize)
            .map(|k| (1.0 - k as f64 / x).max(0.0))
            .sum()
    }

    /// Avoidances of one robot arriving at the rim with `standing` robots on
    /// it and `trapped` ones bouncing in its pockets, not counting those of
    /// the arrivals trapped in turn (they depend on how long they stay,
    /// [`Encounters::trapped_share`]).
    /// The foot-bot's: those of its arrivals that get in (`threading`).
    pub fn per_arrival(&self, standing: f64, trapped: f64) -> f64 {
        if let Some(t) = &self.threading {
            let a = t.at(standing).uniform;
            return (1.0 - a.held) * a.avoidances;
        }
        self.rim_crowd(standing, trapped).sliding * self.slide_steps()
    }

    /// Mean seconds one arrival at the rim spends getting past the crowd,
    /// not counting the arrivals trapped (held by the solver): the contact
    /// robot side-steps [`Encounters::per_arrival`] times, each `cycle`
    /// long; the foot-bot's time is its arrivals' that get in (`threading`).
    pub fn sliding_s(&self, standing: f64, trapped: f64, cycle: f64) -> f64 {
        if let Some(t) = &self.threading {
            let a = t.at(standing).uniform;
            return (1.0 - a.held) * a.extra_s;
        }
        self.per_arrival(standing, trapped) * cycle
    }

    /// [`Encounters::sliding_s`] for an arrival by the gap it left through,
    /// `lag` arrivals having got in since it left.
    pub fn own_gap_sliding_s(
        &self,
        standing: f64,
        trapped: f64,
        lag: ReturnLag,
        cycle: f64,
    ) -> f64 {
        if let Some(t) = &self.threading {
            let a = t.at(standing).own_gap_with(trapped, self.lag(lag));
            return (1.0 - a.held) * a.extra_s;
        }
        self.per_own_gap_arrival(standing, trapped, lag) * cycle
    }

    /// The chance that an arrival by the gap it left through is held at the
    /// rim, `trapped` robots being held in front of the crowd already:
    /// never for the contact robot (its gap is open), the foot-bot's from
    /// `threading` (its IR ring reacts to the gap's edges and to the held
    /// robots in front of it, and to what got in since it left: `lag`).
    pub fn own_gap_held_share(&self, standing: f64, trapped: f64, lag: ReturnLag) -> f64 {
        self.threading.as_ref().map_or(0.0, |t| {
            t.at(standing).own_gap_with(trapped, self.lag(lag)).held
        })
    }

    /// Whether own-gap returns meet the gap as the arrivals meanwhile left
    /// it (`Options::gap_fills`, the foot-bot's).
    pub fn gap_fills(&self) -> bool {
        self.scenes.gap_fills && self.threading.is_some()
    }

    /// `lag` if the gap fills meanwhile, else the gap as its robot left it.
    fn lag(&self, lag: ReturnLag) -> ReturnLag {
        if self.scenes.gap_fills {
            lag
        } else {
            ReturnLag::NONE
        }
    }

    /// The chance that an arrival landing `offset` metres along the rim
    /// from the point where it left lands between the same two neighbours,
    /// with `standing` robots on the rim. It left through an open gap
    /// (spacing s = d + g, g >= d); departures pass where no neighbour is
    /// within d of their path, so they pick a gap by its passable width
    /// s - 2d and a point uniformly across it. With g exponential (mean mu)
    /// that width is Gamma(2, mu), and the landing stays inside the pair
    /// with chance 1 for |offset| <= d, else E[(1 - a / W)^+] with
    /// a = |offset| - d, which is exp(-a / mu).
    pub fn in_own_gap(&self, standing: f64, offset: f64) -> f64 {
        let (d, mu) = (0.5 * self.width, self.mean_gap(standing.max(1e-9)));
        let excess = offset.abs() - d;
        if excess <= 0.0 {
            1.0
        } else {
            (-excess / mu).exp()
        }
    }

    /// Avoidances of one robot arriving at the rim by the gap it left
    /// through: that gap is open (the robot went out through it), so the
    /// crowd never traps it, and it is blocked as often as an arrival that
    /// lands in an open gap: the sliding share given no trap. The
    /// foot-bot's from `threading`, `lag` arrivals having got in since it
    /// left.
    pub fn per_own_gap_arrival(&self, standing: f64, trapped: f64, lag: ReturnLag) -> f64 {
        if let Some(t) = &self.threading {
            let a = t.at(standing).own_gap_with(trapped, self.lag(lag));
            return (1.0 - a.held) * a.avoidances;
        }
        let crowd = self.rim_crowd(standing, trapped);
        if crowd.trapped < 1.0 {
            crowd.sliding / (1.0 - crowd.trapped) * self.slide_steps()
        } else {
            0.0
        }
    }

    /// The chance that an arrival at the rim is trapped between two
    /// standing robots until one of them leaves, `trapped` others being
    /// trapped already.
    /// The foot-bot's: the share of its arrivals held (`threading`).
    pub fn trapped_share(&self, standing: f64, trapped: f64) -> f64 {
        if let Some(t) = &self.threading {
            return t.at(standing).uniform.held;
        }
        self.rim_crowd(standing, trapped).trapped
    }

    /// What the crowd adds to the capture of an item in view by a robot
    /// leaving it, with `standing` robots on the rim and `trapped` held in
    /// front of it: the foot-bot's capture scenes (`threading`); `None`
    /// for the contact robot, whose block is geometric
    /// ([`in_view_start_blocked`](Self::in_view_start_blocked)).
    pub fn in_view_capture(&self, standing: f64, trapped: f64) -> Option<CaptureDelay> {
        self.threading
            .as_ref()
            .map(|t| t.at(standing).capture_with(trapped))
    }

    /// How a departure with nothing in view leaves through `standing`
    /// robots on the rim: the foot-bot's exit scenes (`threading`), with
    /// `Options::crowd_exit`; `None` without them and for the contact
    /// robot, whose exit is the reflecting rim of `TripLegs::rim_exit`.
    pub fn crowd_exit(&self, standing: f64) -> Option<CrowdExit> {
        if !self.scenes.crowd_exit {
            return None;
        }
        self.threading.as_ref().map(|t| t.at(standing).exit)
    }

    /// Avoidances per second of one trapped robot, with `standing` robots
    /// on the rim.
    pub fn trapped_rate(&self, standing: f64) -> f64 {
        if let Some(t) = &self.threading {
            return t.at(standing).uniform.held_rate;
        }
        self.trap_rate.at(standing)
    }

    /// The chance that a robot crossing the rim meets a standing robot
    /// within reach of its path.
    pub fn rim_blocked(&self, standing: f64) -> f64 {
        self.blocked.at(standing.max(0.0))
    }

    /// The chance that a robot leaving through the rim is sent back across
    /// the nest: blocked by a standing robot ahead, with chance
    /// [`rim_blocked`](Self::rim_blocked), it takes a new heading that points
    /// back inwards with chance `inwards` ([`reflected_inwards`]).
    pub fn rim_reflection(&self, standing: f64) -> f64 {
        self.rim_blocked(standing) * self.reflected
    }

    /// Avoidances of one robot leaving from the rim. A foot-bot heading
    /// outwards is blocked by its neighbour at once with chance q
    /// ([`Encounters::rim_start_blocked`]) and leaves again, so it is
    /// blocked q / (1 - q) times before it goes. Those heading inwards
    /// reach the rim again across the nest, and every attempt to cross it is
    /// blocked with chance b; a blocked robot is sent back with chance c
    /// ([`Encounters::rim_reflection`]), so it makes 1/(1 - c) attempts.
    /// The foot-bot's are its exit scenes' (`crowd_exit`).
    pub fn per_rim_departure(&self, standing: f64) -> f64 {
        if let Some(exit) = self.crowd_exit(standing) {
            return exit.avoidances;
        }
        let c = self.rim_reflection(standing);
        let q = self.rim_start_blocked(standing).min(1.0 - 1e-9);
        q / (1.0 - q) + self.inwards / (1.0 - q) * self.rim_blocked(standing) / (1.0 - c)
    }

    /// Avoidances of robots leaving the nest (`from_rim` and `from_start`
    /// of them) and arriving at its rim (`at_crowd` at a point of the
    /// crowd, `by_own_gap` by the gap they left through: how many, and
    /// how many arrivals got in since they left), with `standing`
    /// robots on the rim and `trapped` in its pockets (whose own avoidances
    /// are [`Encounters::trapped_rate`] per second).
    pub fn at_nest(
        &self,
        (from_rim, from_start): (f64, f64),
        (at_crowd, by_own_gap): (f64, &[(f64, ReturnLag)]),
        standing: f64,
        trapped: f64,
    ) -> f64 {
        self.per_rim_departure(standing) * from_rim
            + self.exit_start * from_start * standing
            + self.per_arrival(standing, trapped) * at_crowd
            + by_own_gap
                .iter()
                .map(|&(n, lag)| n * self.per_own_gap_arrival(standing, trapped, lag))
                .sum::<f64>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_outward_departure_is_blocked_as_drawn_neighbours_say() {
        // Monte Carlo of the derivation's setting: the neighbour on the
        // side the heading tilts to at s = d + Exp(mu) along the rim, the
        // heading uniform over the outward half; blocked if the neighbour
        // sweeps through the front cone (tilt beyond 90 deg - cone) and
        // its centre passes within d of the path. 200,000 draws: sd below
        // 0.0012. The contact robot is never blocked at the start.
        use rand::{Rng, SeedableRng};
        let cfg = Config::default();
        let laws = TravelLaws::new(&cfg);
        let enc = Encounters::new(&cfg, &laws);
        let cone = cfg.ir_front_cone_deg.to_radians();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let mut last = 1.0;
        for standing in [4.0, 8.0, 12.0] {
            let (d, mu) = (0.5 * enc.width, enc.mean_gap(standing));
            let draws = 200_000;
            let mut clear = 0u32;
            for _ in 0..draws {
                let a = rng.random::<f64>() * std::f64::consts::FRAC_PI_2;
                let s = d - mu * rng.random::<f64>().ln();
                let blocked = a > std::f64::consts::FRAC_PI_2 - cone && s * a.cos() < d;
                clear += u32::from(!blocked);
            }
            let share = f64::from(clear) / f64::from(draws);
            let model = enc.outward_clear.at(standing);
            assert!(
                (share - model).abs() < 0.006,
                "{standing}: {share} against {model}"
            );
            assert!(model < last, "a denser rim blocks more");
            last = model;
        }
        let mut contact = cfg.clone();
        contact.sensing = kernel::config::SensingModel::Contact;
        let enc = Encounters::new(&contact, &TravelLaws::new(&contact));
        assert_eq!(enc.rim_start_blocked(8.0), 0.0);
    }

    /// The exit scenes stand in for the reflecting rim only when asked,
    /// and only for the foot-bot: their law then gives the exit and its
    /// avoidances.
    #[test]
    fn departures_leave_through_the_crowd_only_when_asked() {
        let cfg = Config::from_json(include_str!("../../fixtures/paper-L4.json")).unwrap();
        let laws = TravelLaws::new(&cfg);
        assert!(Encounters::new(&cfg, &laws).crowd_exit(8.0).is_none());
        let exits = Scenes {
            crowd_exit: true,
            ..Scenes::default()
        };
        let enc = Encounters::with_scenes(&cfg, &laws, exits);
        let exit = enc.crowd_exit(8.0).expect("the foot-bot's exit scenes");
        assert_eq!(enc.per_rim_departure(8.0), exit.avoidances);
        assert!(exit.avoidances > 0.5, "{exit:?}");
        let mut contact = cfg.clone();
        contact.sensing = kernel::config::SensingModel::Contact;
        let laws = TravelLaws::new(&contact);
        assert!(Encounters::with_scenes(&contact, &laws, exits)
            .crowd_exit(8.0)
            .is_none());
    }

    /// The spot may be taken while its robot is away only when asked, and
    /// only for the foot-bot: then a return after 64 arrivals (its spot
    /// all but surely taken) is held more often than one at once; without
    /// the option a return meets its spot free whatever the lag.
    #[test]
    fn own_gap_returns_meet_a_filled_gap_only_when_asked() {
        let cfg = Config::from_json(include_str!("../../fixtures/paper-L4.json")).unwrap();
        let laws = TravelLaws::new(&cfg);
        let (at_once, later) = (ReturnLag::NONE, ReturnLag::Counted(64));
        let plain = Encounters::new(&cfg, &laws);
        assert!(!plain.gap_fills());
        assert_eq!(
            plain.own_gap_held_share(10.0, 0.0, later),
            plain.own_gap_held_share(10.0, 0.0, at_once)
        );
        let fills = Scenes {
            gap_fills: true,
            ..Scenes::default()
        };
        let enc = Encounters::with_scenes(&cfg, &laws, fills);
        assert!(enc.gap_fills());
        let (now, after) = (
            enc.own_gap_held_share(10.0, 0.0, at_once),
            enc.own_gap_held_share(10.0, 0.0, later),
        );
        assert_eq!(now, plain.own_gap_held_share(10.0, 0.0, at_once));
        assert!(after > now + 0.15, "{now} -> {after}");
        let mut contact = cfg.clone();
        contact.sensing = kernel::config::SensingModel::Contact;
        let laws = TravelLaws::new(&contact);
        let enc = Encounters::with_scenes(&contact, &laws, fills);
        assert!(!enc.gap_fills());
        assert_eq!(enc.own_gap_held_share(10.0, 0.0, later), 0.0);
    }

    #[test]
    fn a_landing_stays_in_its_own_gap_as_drawn_gaps_say() {
        // Monte Carlo of the derivation's setting: gaps g = d + Exp(mu)
        // beyond the hard core (open ones), picked by passable width
        // g - d and crossed at a uniform point of it; the landing `offset`
        // along the rim stays between the same two centres. 200,000 draws
        // per offset: the chance's sd is below 0.0012.
        use rand::{Rng, SeedableRng};
        let cfg = Config::default();
        let laws = TravelLaws::new(&cfg);
        let enc = Encounters::new(&cfg, &laws);
        let standing = 8.0;
        let (d, mu) = (0.5 * enc.width, enc.mean_gap(standing));
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for offset in [0.0, 0.5 * d, d, 1.5 * d, 2.0 * d, 3.0 * d] {
            let mut inside = 0u32;
            let draws = 200_000;
            for _ in 0..draws {
                // Width by length bias: the sum of two exponentials.
                let w = -mu * (rng.random::<f64>().ln() + rng.random::<f64>().ln());
                let at = d + rng.random::<f64>() * w;
                let landing = at + offset;
                inside += u32::from(landing >= 0.0 && landing <= w + 2.0 * d);
            }
            let share = f64::from(inside) / f64::from(draws);
            let chance = enc.in_own_gap(standing, offset);
            assert!(
                (share - chance).abs() < 0.005,
                "offset {offset}: {share} against {chance}"
            );
        }
        assert_eq!(enc.in_own_gap(standing, -0.5 * d), 1.0);
    }

    #[test]
    fn the_foot_bots_blocking_reach_is_its_front_rays_sweep() {
        // Brute force: points along every front ray (24 sensors, 15 deg
        // apart, those within the cone), the farthest sideways of any of
        // them, plus the other body's radius.
        let cfg = Config::default();
        let (r, l) = (cfg.robot_radius, cfg.ir_range);
        let mut side: f64 = 0.0;
        for k in 0..cfg.ir_sensors {
            let a = (k as f64 * 360.0 / cfg.ir_sensors as f64).to_radians();
            let a = if a > std::f64::consts::PI {
                a - std::f64::consts::TAU
            } else {
                a
            };
            if a.abs() > cfg.ir_front_cone_deg.to_radians() + 1e-9 {
                continue;
            }
            for j in 0..=100 {
                side = side.max((r + l * j as f64 / 100.0) * a.sin().abs());
            }
        }
        // The cone's edge ray (70 deg) is not on the 15 deg grid: the
        // closed form bounds the sensors' own sweep from above, by < 2 cm.
        let reach = blocking_reach(&cfg);
        assert!(
            reach >= side + r - 1e-12 && reach - (side + r) < 0.02,
            "{reach} {side}"
        );
        assert!((reach - 0.2588).abs() < 1e-3);
        let contact = Config {
            sensing: kernel::config::SensingModel::Contact,
            ..Config::default()
        };
        assert_eq!(blocking_reach(&contact), contact.sensing_reach());
    }

    #[test]
    fn the_reflection_share_agrees_with_sampling_the_rule() {
        use rand::{Rng, SeedableRng};
        let cfg = Config::default();
        let (cone, m) = (
            cfg.ir_front_cone_deg.to_radians(),
            cfg.ir_free_margin_deg.to_radians(),
        );
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let n = 200_000;
        let inward = (0..n)
            .filter(|_| {
                let g = rng.random_range(-std::f64::consts::FRAC_PI_2..std::f64::consts::FRAC_PI_2);
                let b = rng.random_range(-cone..cone);
                let h = b + m + rng.random::<f64>() * (std::f64::consts::TAU - 2.0 * m);
                (g + h).cos() < 0.0
            })
            .count();
        let sampled = inward as f64 / n as f64;
        let q = reflected_inwards(&cfg);
        // The turn to the new heading, the shorter way round.
        let turned: f64 = (0..n)
            .map(|_| {
                let b = rng.random_range(-cone..cone);
                let h = (b + m + rng.random::<f64>() * (std::f64::consts::TAU - 2.0 * m))
                    .rem_euclid(std::f64::consts::TAU);
                h.min(std::f64::consts::TAU - h)
            })
            .sum::<f64>()
            / n as f64
            / cfg.turn_rate();
        let t = reflection_turn_s(&cfg);
        assert!(
            (t - turned).abs() < 0.01,
            "quadrature {t} s, sampled {turned} s"
        );
        // Binomial sd at n = 2e5 is ~0.001.
        assert!(
            (q - sampled).abs() < 0.005,
            "quadrature {q}, sampled {sampled}"
        );
        let contact = Config {
            sensing: kernel::config::SensingModel::Contact,
            ..Config::default()
        };
        assert!((reflected_inwards(&contact) - 0.8183).abs() < 1e-4);
        assert_eq!(reflection_turn_s(&contact), 0.0);
    }

    #[test]
    fn a_foot_bot_side_step_costs_its_turns() {
        let cfg = Config::default();
        // 2 x 40 deg at 2 v / wheel_axis = 1.43 rad/s, one 1 s step, one tick.
        let expected = 1.0 + 2.0 * 40f64.to_radians() / (2.0 * 0.1 / 0.14) + 0.1;
        assert!((side_step_cycle(&cfg) - expected).abs() < 1e-12);
        let contact = Config {
            sensing: kernel::config::SensingModel::Contact,
            ..Config::default()
        };
        assert_eq!(side_step_cycle(&contact), contact.side_step_time);
    }

    fn encounters() -> Encounters {
        let cfg = Config::default();
        Encounters::new(&cfg, &TravelLaws::new(&cfg))
    }

    /// The closed forms against a direct quadrature of the hard-rod
    /// spacings: E[min(s, 2d)], E[s; s < 2d] and E[s^2; s < 2d],
    /// s = d + g, g ~ Exp(mu).
    #[test]
    fn rim_shares_match_their_quadrature() {
        let enc = encounters();
        let (rim, d) = (1.0 / enc.rim_density, 0.5 * enc.width);
        for n in [1.0, 2.5, 5.0, 8.0, 12.0] {
            let mu: f64 = (rim - n * d) / n;
            // Bins end exactly at g = d, where s < 2d stops holding.
            let h = d / 2000.0;
            let steps = (20.0 * mu / h) as usize;
            let (mut blocked, mut trapped, mut square) = (0.0, 0.0, 0.0);
            for i in 0..steps {
                let g = (i as f64 + 0.5) * h;
                let density = (-g / mu).exp() / mu * h;
                let s = d + g;
                blocked += s.min(2.0 * d) * density;
                if g < d {
                    trapped += s * density;
                    square += s * s * density;
                }
            }
            let occupied = square / trapped / rim;
            let (blocked, trapped) = (n * blocked / rim, n * trapped / rim);
            assert!((enc.occupied_exact(n) - occupied).abs() < 1e-6, "n {n}");
            assert!(
                (enc.blocked_exact(n) - blocked).abs() < 1e-6,
                "n {n}: {} vs {blocked}",
                enc.blocked_exact(n)
            );
            assert!(
                (enc.trapped_exact(n) - trapped).abs() < 1e-6,
                "n {n}: {} vs {trapped}",
                enc.trapped_exact(n)
            );
        }
    }

    #[test]
    fn the_tables_interpolate_the_closed_forms() {
        let enc = encounters();
        // Off the grid points, over every crowd the rim can hold (N_T = 15).
        for i in 0..=298 {
            let n = i as f64 * 0.0503;
            let c = enc.rim_crowd(n, 0.0);
            assert!((c.trapped - enc.trapped_exact(n)).abs() < 2e-5, "n {n}");
            assert!(
                (c.trapped + c.sliding - enc.blocked_exact(n)).abs() < 2e-5,
                "n {n}"
            );
            assert!(
                (enc.occupied.at(n) - enc.occupied_exact(n)).abs() < 2e-5,
                "n {n}"
            );
        }
        assert_eq!(enc.rim_crowd(0.0, 0.0).trapped, 0.0);
    }

    /// The contact robot's pockets (the foot-bot's held arrivals are its
    /// `threading`'s, measured on a crowd without them).
    #[test]
    fn trapped_robots_fill_the_pockets() {
        let cfg = Config {
            sensing: kernel::config::SensingModel::Contact,
            wheel_axis: 0.0,
            ..Config::default()
        };
        let enc = Encounters::new(&cfg, &TravelLaws::new(&cfg));
        let n = 10.0;
        let empty = enc.trapped_share(n, 0.0);
        let one = enc.trapped_share(n, 1.0);
        assert!(one < empty && one > 0.0);
        // Enough of them leave no pocket free; the blocked share stays.
        assert_eq!(enc.trapped_share(n, 15.0), 0.0);
        let full = enc.rim_crowd(n, 15.0);
        assert!((full.sliding - enc.blocked_exact(n)).abs() < 2e-5);
    }

    #[test]
    fn trapped_robots_avoid_about_once_a_side_step() {
        // Each bounce is a side-step of side_step_time, cut short when it
        // runs into the other neighbour, plus the way back: between half
        // and twice the side-step rate.
        // That is the contact robot's (`pocket` follows it); the foot-bot
        // (`threading`, the kernel's controller) bounces about once per
        // side-step cycle, turns included.
        let cfg = Config {
            sensing: kernel::config::SensingModel::Contact,
            wheel_axis: 0.0,
            ..Config::default()
        };
        let enc = Encounters::new(&cfg, &TravelLaws::new(&cfg));
        for n in [3.0, 8.0, 12.0] {
            let r = enc.trapped_rate(n);
            assert!(
                r > 0.5 / cfg.side_step_time && r < 2.0 / cfg.side_step_time,
                "n {n}: {r}"
            );
        }
        let foot_bot = Config::default();
        let enc = encounters();
        let cycle = side_step_cycle(&foot_bot);
        for n in [6.0, 8.0, 12.0] {
            let r = enc.trapped_rate(n);
            assert!(r > 0.5 / cycle && r < 2.0 / cycle, "n {n}: {r}");
        }
    }
}
