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

use crate::geometry::TravelLaws;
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
            keep_out,
            uniform: cfg.n_food as f64 / area,
        };
        if radial > 0.0 || background > 0.0 {
            let inverse: f64 = distances
                .iter()
                .map(|&d| cell * cell / layout.hazard(d))
                .sum();
            layout.scale = cfg.n_food as f64 / inverse;
        }
        layout
    }

    /// Rate at which an item at distance `d` is taken (1/s).
    fn hazard(&self, d: f64) -> f64 {
        self.radial / d + self.background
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

/// The chance of a sighting in tick `tau` after leaving the nest, given no
/// sighting before (`per_tick[tau - 1]`); past the end, the last value.
#[derive(Clone, Debug, PartialEq)]
pub struct SearchHazard {
    pub per_tick: Vec<f64>,
    /// Expected time a searcher spends on its outward leg (s): until the
    /// wall or a sighting, whichever comes first.
    pub outward_s: f64,
}

impl SearchHazard {
    pub fn new(cfg: &Config, laws: &TravelLaws, traffic: Traffic) -> Self {
        let dt = cfg.control_period;
        let v = cfg.robot_speed;
        let sweep = 2.0 * cfg.camera_range * v;
        let layout = Layout::new(cfg, laws, traffic);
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
        let mut hazard_sum = vec![0.0; HEADINGS];
        let mut survival = Vec::with_capacity(ticks + 1);
        survival.push(1.0);
        let mut outward_s = 0.0;
        for tau in 1..=ticks {
            let r = laws.seeing_radius + v * (tau as f64 - 0.5) * dt;
            for (k, l) in legs.iter().enumerate() {
                let rate = if v * tau as f64 * dt <= *l {
                    sweep * layout.density(r)
                } else {
                    roam
                };
                hazard_sum[k] += rate * dt;
            }
            let s = hazard_sum.iter().map(|h| (-h).exp()).sum::<f64>() / HEADINGS as f64;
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
            outward_s,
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
