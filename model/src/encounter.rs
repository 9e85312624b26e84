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
    /// Standing robots per metre of rim, per standing robot (1 / 2 pi R).
    rim_density: f64,
    /// Band width 2d (m) and the sideways gain of one side-step (m).
    width: f64,
    side_step: f64,
    /// Seconds per avoidance of a trapped arrival.
    trap_period: f64,
    /// Distance within which a neighbour shapes a robot's headings (m).
    aware: f64,
    /// The blocked and the trapped share by crowd size, up to the most
    /// robots a rim holds.
    blocked: Table,
    pockets: Table,
    n_total: f64,
}

impl Encounters {
    pub fn new(cfg: &Config, laws: &TravelLaws) -> Self {
        let width = 2.0 * cfg.sensing_reach();
        let v = cfg.robot_speed;
        let nest_area = std::f64::consts::PI * cfg.nest_radius * cfg.nest_radius;
        let rim = std::f64::consts::TAU * cfg.nest_radius;
        let mut enc = Self {
            mobile_pair: width * 4.0 * v / std::f64::consts::PI / laws.robot_area,
            nest_pair: width * 4.0 * v / std::f64::consts::PI / nest_area,
            search_standing: width * v / laws.robot_area,
            exit_start: width * laws.exit_path_start / nest_area,
            inwards: 1.0 - laws.exit_rim.p[0],
            rim_density: 1.0 / rim,
            width,
            side_step: cfg.robot_speed * cfg.side_step_time,
            trap_period: cfg.side_step_time * (1.0 + cfg.heading_margin.sin()),
            aware: cfg.sensing_reach() + cfg.obstacle_awareness,
            blocked: Table::default(),
            pockets: Table::default(),
            n_total: cfg.n_robots as f64,
        };
        // At most C / d robots fit on the rim; no more than N_T stand there.
        let most = (rim / cfg.sensing_reach()).min(enc.n_total);
        enc.blocked = Table::new(most, |n| enc.blocked_exact(n));
        enc.pockets = Table::new(most, |n| enc.trapped_exact(n));
        enc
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
    /// What a blocked arrival does depends on where (docs/model.md §13.2):
    /// - Between the centres of a *closed* pair (s < 2d: no path through),
    ///   it meets the nearer one, A, at lateral offset x from it. If the
    ///   other, B, is then beyond the awareness range a = d + awareness,
    ///   only A shapes the side-step, which turns it into the pocket
    ///   towards B; from then on it bounces between the two, **trapped**
    ///   until one of them leaves. If B is already within a, the allowed
    ///   headings point away from both and the side-step takes it over A
    ///   and out of the pocket. B at (s - x, sqrt(d^2 - x^2)) from A is
    ///   beyond a for x < x* = (s^2 + d^2 - a^2) / (2s), so a pocket traps
    ///   over 2 x* = s - (a^2 - d^2) / s of its width.
    /// - Anywhere else it side-steps past and goes in ("sliding").
    fn rim_crowd(&self, standing: f64) -> RimCrowd {
        // Tabulated once (`Encounters::new`): the solver asks at every tick.
        let n = standing.max(0.0);
        let blocked = self.blocked.at(n);
        let trapped = self.pockets.at(n).min(blocked);
        RimCrowd {
            trapped,
            sliding: blocked - trapped,
        }
    }

    /// The blocked share `n E[min(s, 2d)] / C = n (d + mu P(g < d)) / C`.
    fn blocked_exact(&self, n: f64) -> f64 {
        if n <= 0.0 {
            return 0.0;
        }
        let rim = 1.0 / self.rim_density;
        let d = 0.5 * self.width;
        let mu = ((rim - n * d) / n).max(1e-9);
        (n * (d - mu * (-d / mu).exp_m1()) / rim).min(1.0)
    }

    /// The trapped share `n E[2 x*(s); g < d] / C` of [`Self::rim_crowd`],
    /// by the midpoint rule over g in [0, d).
    fn trapped_exact(&self, n: f64) -> f64 {
        if n <= 0.0 {
            return 0.0;
        }
        let rim = 1.0 / self.rim_density;
        let d = 0.5 * self.width;
        let mu = ((rim - n * d) / n).max(1e-9);
        let excess = self.aware * self.aware - d * d;
        let nodes = 32;
        let h = d / nodes as f64;
        let pocket: f64 = (0..nodes)
            .map(|i| {
                let g = (i as f64 + 0.5) * h;
                let s = d + g;
                (s - excess / s).max(0.0) * (-g / mu).exp() / mu * h
            })
            .sum();
        (n * pocket / rim).min(1.0)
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
    /// it, not counting the trapped ones' (those depend on how long they
    /// stay, [`Encounters::trapped_share`]).
    pub fn per_arrival(&self, standing: f64) -> f64 {
        self.rim_crowd(standing).sliding * self.slide_steps()
    }

    /// The chance that an arrival at the rim is trapped between two
    /// standing robots until one of them leaves.
    pub fn trapped_share(&self, standing: f64) -> f64 {
        self.rim_crowd(standing).trapped
    }

    /// Avoidances per second of one trapped robot: one per side-step, plus
    /// the way back to the goal line, which the side-step left at the
    /// heading margin: a period of side_step_time (1 + sin(margin)).
    pub fn trapped_rate(&self) -> f64 {
        1.0 / self.trap_period
    }

    /// The chance that a robot crossing the rim meets a standing robot
    /// within reach of its path.
    pub fn rim_blocked(&self, standing: f64) -> f64 {
        let c = self.rim_crowd(standing);
        c.trapped + c.sliding
    }

    /// The chance that a robot leaving through the rim is sent back across
    /// the nest: blocked by a standing robot ahead, it takes a heading
    /// uniform among those pointing away from it (docs/model.md §4), which
    /// points inwards unless the impact angle alpha tilts the allowed half
    /// circle outwards: P(inwards) = 1 - |alpha| / pi, alpha = asin(beta)
    /// for a uniform impact parameter beta in [-1, 1], so
    /// E = 1 - (pi/2 - 1)/pi.
    pub fn rim_reflection(&self, standing: f64) -> f64 {
        let inwards = 1.0 - (std::f64::consts::FRAC_PI_2 - 1.0) / std::f64::consts::PI;
        self.rim_blocked(standing) * inwards
    }

    /// Avoidances of one robot leaving from the rim: those heading inwards
    /// reach the rim again across the nest, and every attempt to cross it is
    /// blocked with chance b; a blocked robot is sent back with chance c
    /// ([`Encounters::rim_reflection`]), so it makes 1/(1 - c) attempts.
    pub fn per_rim_departure(&self, standing: f64) -> f64 {
        let c = self.rim_reflection(standing);
        self.inwards * self.rim_blocked(standing) / (1.0 - c)
    }

    /// Avoidances of robots leaving the nest (`from_rim` and `from_start`
    /// of them) and arriving at its rim, with `standing` robots on the rim
    /// (the trapped arrivals' are [`Encounters::trapped_rate`] per second).
    pub fn at_nest(&self, from_rim: f64, from_start: f64, arriving: f64, standing: f64) -> f64 {
        self.per_rim_departure(standing) * from_rim
            + self.exit_start * from_start * standing
            + self.per_arrival(standing) * arriving
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn encounters(awareness: f64) -> Encounters {
        let cfg = Config {
            obstacle_awareness: awareness,
            ..Config::default()
        };
        Encounters::new(&cfg, &TravelLaws::new(&cfg))
    }

    /// With no awareness band every arrival between the centres of a
    /// closed pair is trapped: the share is n E[s; g < d] / C in closed
    /// form, E[s; g < d] = d P(g < d) + mu P(g < d) - d P(g >= d).
    #[test]
    fn without_awareness_every_pocket_traps() {
        let enc = encounters(0.0);
        let (rim, d) = (1.0 / enc.rim_density, 0.5 * enc.width);
        for n in [2.0, 5.0, 8.0, 12.0] {
            let mu: f64 = (rim - n * d) / n;
            let open = (-d / mu).exp();
            let closed_form = n * (d * (1.0 - open) + mu * (1.0 - open) - d * open) / rim;
            let exact = enc.trapped_exact(n);
            assert!(
                (exact - closed_form).abs() < 1e-4 * closed_form,
                "n {n}: {exact} vs {closed_form}"
            );
            // The table the solver reads agrees to well below that.
            assert!((enc.rim_crowd(n).trapped - exact).abs() < 1e-6);
            let c = enc.rim_crowd(n);
            assert!((c.trapped + c.sliding - enc.blocked_exact(n)).abs() < 1e-6);
        }
    }

    #[test]
    fn awareness_lets_part_of_each_pocket_out() {
        let (none, paper) = (encounters(0.0), encounters(0.05));
        for n in [3.0, 8.0, 12.0] {
            let (a, b) = (none.rim_crowd(n), paper.rim_crowd(n));
            // The blocked share is geometry alone; the band only moves
            // arrivals from trapped to sliding.
            assert!((a.trapped + a.sliding - b.trapped - b.sliding).abs() < 1e-12);
            assert!(b.trapped < a.trapped && b.trapped > 0.0);
        }
        assert_eq!(paper.rim_crowd(0.0).trapped, 0.0);
    }

    #[test]
    fn the_table_interpolates_the_quadrature() {
        let enc = encounters(0.05);
        // Off the grid points, over every crowd the rim can hold (N_T = 15).
        for i in 0..=298 {
            let n = i as f64 * 0.0503;
            let (table, exact) = (enc.rim_crowd(n).trapped, enc.trapped_exact(n));
            assert!((table - exact).abs() < 2e-5, "n {n}: {table} vs {exact}");
            let c = enc.rim_crowd(n);
            let blocked = enc.blocked_exact(n);
            assert!(
                (c.trapped + c.sliding - blocked).abs() < 2e-5,
                "n {n}: blocked"
            );
        }
    }
}
