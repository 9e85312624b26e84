//! How soon a searcher sights an item: the search hazard by time since it
//! left the nest, with items near the nest harvested first.
//!
//! A searcher sweeps a band of width 2 r_c at speed v, so it sights items
//! at rate `2 r_c v rho` where rho is the item density where it is. A trip
//! starts with a straight leg outwards, from the nest to a wall, along a
//! uniform heading; after the first wall the searcher's position is taken
//! uniform over where robot centres can be, so it meets the mean density
//! `n_food / A` (A: the robot-centre square) whatever the items' layout.
//!
//! Items are not uniform once foraging runs: every outward leg crosses the
//! ground next to the nest, and a taken item reappears anywhere. In steady
//! state an item at distance d from the centre is taken at rate
//! `h(d) = D 2 r_c / (2 pi d) + b`: the outward legs (D trips per second)
//! plus the roaming searchers' sweep `b = N_roam 2 r_c v / A`. The item
//! density is then proportional to 1 / h (docs/model.md §13), depleted near
//! the nest, which is exactly where the outward leg begins.

use crate::geometry::{arrival_depth, TravelLaws};
use kernel::Config;

/// Grid points per side of the quadrature over the item region.
const GRID: usize = 120;
/// Headings of the outward leg.
const HEADINGS: usize = 180;

/// The sighting rate per roaming searcher (1/s): the mean item density.
pub fn uniform_rate(cfg: &Config, laws: &TravelLaws) -> f64 {
    2.0 * cfg.camera_range * cfg.robot_speed * cfg.n_food as f64 / laws.robot_area
}

/// Length of the outward leg (m) from the seeing radius to the wall of the
/// robot-centre square, along heading `a` from the centre.
fn leg(cfg: &Config, laws: &TravelLaws, a: f64) -> f64 {
    let half = 0.5 * cfg.arena_side - cfg.robot_radius;
    (half / a.cos().abs().max(a.sin().abs()) - laws.seeing_radius).max(0.0)
}

/// Traffic that shapes the item layout, averaged over the mission.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Traffic {
    /// Trips started per second.
    pub departures: f64,
    /// Searchers past their outward leg.
    pub roaming: f64,
}

/// Item density (per m^2) at distance `d` from the nest centre.
pub struct Layout {
    scale: f64,
    radial: f64,
    background: f64,
    /// Departures per second (each takes the nearest item in view, if any,
    /// `InView`), and the circle of the spots they leave from, with the
    /// camera range that reaches from them.
    departures: f64,
    spot: f64,
    camera: f64,
    keep_out: f64,
    uniform: f64,
}

impl Layout {
    pub fn new(cfg: &Config, laws: &TravelLaws, traffic: Traffic) -> Self {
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
        let mut layout = Layout {
            scale: 0.0,
            radial,
            background,
            departures: traffic.departures.max(0.0),
            spot: cfg.nest_radius - arrival_depth(cfg),
            camera: cfg.camera_range,
            keep_out,
            uniform: cfg.n_food as f64 / area,
        };
        if radial > 0.0 || background > 0.0 || layout.departures > 0.0 {
            let inverse: f64 = distances
                .iter()
                .map(|&d| cell * cell / layout.hazard(d))
                .sum();
            layout.scale = cfg.n_food as f64 / inverse;
        }
        layout
    }

    /// Rate at which an item at distance `d` is taken (1/s): by the outward
    /// legs, the roaming searchers, and the departures that see it from
    /// where they stood. Departures leave from spots uniform on a circle of
    /// radius R_s; an item at distance d is within camera range r_c of the
    /// share psi / pi of them, cos psi = (d^2 + R_s^2 - r_c^2) / (2 d R_s),
    /// and in a harvested band an item in view is nearly always the only
    /// one, so each of those departures takes it.
    fn hazard(&self, d: f64) -> f64 {
        let cos = (d * d + self.spot * self.spot - self.camera * self.camera)
            / (2.0 * d * self.spot).max(1e-12);
        let seen_from = cos.clamp(-1.0, 1.0).acos() / std::f64::consts::PI;
        self.radial / d + self.background + self.departures * seen_from
    }

    pub fn density(&self, d: f64) -> f64 {
        if d <= self.keep_out {
            0.0
        } else if self.scale == 0.0 {
            self.uniform
        } else {
            self.scale / self.hazard(d)
        }
    }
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
    pub outcomes: Vec<(usize, usize, f64)>,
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
            let cells: Vec<(f64, usize, usize)> = (0..VIEW_DIRECTIONS)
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
                    (items > 0.0).then_some((items, ticks(capture), ticks(delivery)))
                })
                .collect();
            let ring: f64 = cells.iter().map(|c| c.0).sum();
            if ring <= 0.0 {
                continue;
            }
            // Nearest in this ring: beyond the rings inside, not beyond this one.
            let p = (-seen).exp() - (-(seen + ring)).exp();
            for (items, capture, delivery) in cells {
                outcomes.push((capture, delivery, p * items / ring));
            }
            seen += ring;
        }
        Self { outcomes }
    }

    /// The chance that an item is in view as the trip starts.
    pub fn chance(&self) -> f64 {
        self.outcomes.iter().map(|o| o.2).sum()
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
}

impl SearchHazard {
    pub fn new(cfg: &Config, laws: &TravelLaws, traffic: Traffic) -> Self {
        Self::with_layout(cfg, laws, &Layout::new(cfg, laws, traffic))
    }

    /// The hazard with the items laid out as `layout` (built once by a
    /// caller that needs it for `InView` too: it is a grid quadrature).
    pub fn with_layout(cfg: &Config, laws: &TravelLaws, layout: &Layout) -> Self {
        let dt = cfg.control_period;
        let v = cfg.robot_speed;
        let sweep = 2.0 * cfg.camera_range * v;
        let roam = uniform_rate(cfg, laws);
        let legs: Vec<f64> = (0..HEADINGS)
            .map(|k| {
                leg(
                    cfg,
                    laws,
                    (k as f64 + 0.5) * std::f64::consts::TAU / HEADINGS as f64,
                )
            })
            .collect();
        let longest = legs.iter().cloned().fold(0.0, f64::max);
        let ticks = (longest / v / dt).ceil() as usize + 1;
        // Survival per heading, then of the mixture over headings.
        let mut hazard_sum = vec![0.0f64; HEADINGS];
        let mut survival = Vec::with_capacity(ticks + 1);
        survival.push(1.0);
        let mut outward_s = 0.0;
        let mut on_leg = Vec::with_capacity(ticks);
        for tau in 1..=ticks {
            let r = laws.seeing_radius + v * (tau as f64 - 0.5) * dt;
            let mut leg_sightings = 0.0;
            for (k, l) in legs.iter().enumerate() {
                let rate = if v * tau as f64 * dt <= *l {
                    sweep * layout.density(r)
                } else {
                    roam
                };
                if v * tau as f64 * dt <= *l {
                    leg_sightings += (-hazard_sum[k]).exp() * -(-rate * dt).exp_m1();
                }
                hazard_sum[k] += rate * dt;
            }
            let s = hazard_sum.iter().map(|h| (-h).exp()).sum::<f64>() / HEADINGS as f64;
            let sightings = survival[tau - 1] - s;
            on_leg.push(if sightings > 0.0 {
                (leg_sightings / HEADINGS as f64 / sightings).min(1.0)
            } else {
                0.0
            });
            survival.push(s);
            outward_s += dt
                * legs
                    .iter()
                    .zip(&hazard_sum)
                    .filter(|(l, _)| v * tau as f64 * dt <= **l)
                    .map(|(_, h)| (-h).exp())
                    .sum::<f64>()
                / HEADINGS as f64;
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

    /// The share of the sightings within `max` ticks out that happen on
    /// the outward leg.
    pub fn leg_share(&self, max: usize) -> f64 {
        self.share(&self.on_leg, max)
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
        for &(c, d, p) in &view.outcomes {
            assert!(p >= 0.0 && (c as f64) <= most_capture + 1.0);
            assert!((d as f64) <= (rc + arrival_depth(&cfg)) / cfg.robot_speed / dt + 1.0);
        }
    }

    #[test]
    fn the_leg_share_is_that_of_searchers_drawn_one_by_one() {
        // A Monte Carlo of the searcher the hazard describes: a uniform
        // heading, the local rate along its straight leg, the roaming rate
        // past its end; the share of the sightings within 30 s that fall
        // on the leg. 40,000 searchers: the share's sd is below 0.003.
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
        for _ in 0..40_000 {
            let a = rng.random::<f64>() * std::f64::consts::TAU;
            let l = leg(&cfg, &laws, a);
            for tau in 1..=max {
                let along = v * tau as f64 * dt <= l;
                let rate = if along {
                    sweep * layout.density(laws.seeing_radius + v * (tau as f64 - 0.5) * dt)
                } else {
                    roam
                };
                if rng.random::<f64>() < -(-rate * dt).exp_m1() {
                    sighted += 1;
                    on_leg += u32::from(along);
                    break;
                }
            }
        }
        let share = f64::from(on_leg) / f64::from(sighted);
        let expected = hazard.leg_share(max);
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
        let (cfg, laws) = setup();
        let hz = SearchHazard::new(&cfg, &laws, Traffic::default());
        // Outward leg: items uniform over the item region, 2 r_c v n / A_items.
        let keep_out = cfg.nest_radius + cfg.food_radius;
        let a_items =
            (4.0 - 2.0 * cfg.robot_radius).powi(2) - std::f64::consts::PI * keep_out * keep_out;
        let outward = 2.0 * cfg.camera_range * cfg.robot_speed * 25.0 / a_items;
        let tau = ((keep_out - laws.seeing_radius) / cfg.robot_speed / 0.1).ceil() as usize + 5;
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
