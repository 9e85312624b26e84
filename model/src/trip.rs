//! One foraging trip as a function of its age: where a robot that left the
//! nest `a` ticks ago is, in law.
//!
//! Nothing on a trip depends on the robot's threshold or exponent, so one
//! set of kernels serves every robot. A trip is Fig. 1's chain of legs:
//! leave the nest (`exit` law), search with a constant per-tick chance of
//! sighting an item until T2 from the start, capture, deliver (`delivery`
//! law), deposit (`deposit_time`), back in Wait; or, at T2, return empty
//! (`homing` law) to Wait.

use crate::encounter::{reflection_turn_s, side_step_cycle, Encounters};
use crate::geometry::{arrival_depth, TickPmf, TravelLaws};
use crate::harvest::{InView, Layout, SearchHazard};
use crate::solver::Feedback;
use kernel::world::State;
use kernel::Config;

/// The parameters of one trip, in ticks and per tick.
#[derive(Clone, Debug)]
pub struct TripLegs {
    /// Leaving the nest from the rim, and on a robot's first trip from the
    /// start lattice.
    pub exit_rim: TickPmf,
    pub exit_start: TickPmf,
    /// Chance of a sighting in each tick out of the nest.
    pub search: SearchHazard,
    /// An item already in view as a trip from the rim starts: captured and
    /// delivered at once, no search (outcomes in ticks, `harvest::InView`).
    pub in_view: InView,
    /// The chance that a sighting in tick `tau` out (`own_gap[tau - 1]`)
    /// is on the outward leg and brings the robot home inside the gap it
    /// left through (`own_gap_by_tick`); past the end, 0. And the same
    /// chance for the deliveries of `in_view`.
    pub own_gap: Vec<f64>,
    pub in_view_own_gap: f64,
    /// T2 in ticks.
    pub timeout: usize,
    pub capture: usize,
    pub delivery: TickPmf,
    pub deposit: usize,
    /// Searchers whose T2 ends inside the nest: they are in at once and
    /// meet no rim (the kernel's Return leg is empty for them).
    pub homing_inside: f64,
    /// The way home of the others, to the rim.
    pub homing: TickPmf,
}

/// Leaving from the rim: robots heading outwards are out at once unless a
/// neighbour blocks them at the start (chance `start_blocked` of all
/// departures, `encounter::rim_start_blocked`; never for the contact robot,
/// whose heading is chosen clear of its neighbours); a blocked one turns
/// (`turn_s`) and leaves again as a fresh departure. Robots heading
/// inwards cross the nest and meet the standing crowd on the far rim,
/// which sends each attempt back across with chance `reflect`
/// (`encounter::rim_reflection`) after a turn of `turn_s`
/// (`encounter::reflection_turn_s`).
fn rim_exit(laws: &TravelLaws, start_blocked: f64, reflect: f64, turn_s: f64, dt: f64) -> TickPmf {
    let outwards = laws.exit_rim.p[0];
    let q = start_blocked.clamp(0.0, outwards.min(1.0 - 1e-9));
    // Each time it is sent back it first turns (the foot-bot: in place).
    let again = laws.crossing.delayed(turn_s, dt);
    let across = laws.crossing.retried(&again, reflect);
    // A departure not blocked at the start: out at once, or across.
    let mut p: Vec<f64> = across
        .p
        .iter()
        .map(|x| x * (1.0 - outwards) / (1.0 - q))
        .collect();
    p[0] += (outwards - q) / (1.0 - q);
    let unblocked = TickPmf { p };
    if q <= 0.0 {
        return unblocked;
    }
    let turn = TickPmf::fixed(0).delayed(turn_s, dt);
    unblocked.retried(&turn, q)
}

/// Midpoints of `n` equal parts of (-pi/2, pi/2).
fn half_turn(n: usize) -> impl Iterator<Item = f64> {
    (0..n).map(move |k| ((k as f64 + 0.5) / n as f64 - 0.5) * std::f64::consts::PI)
}

/// The chance, by tick out, that a searcher sights on its outward leg and
/// comes home inside the gap it left through (docs/model.md §13.2, "Home
/// by the gap it left through"). It crosses the rim at E on a heading at
/// alpha to the outward normal, uniform in +-90 deg (a uniform heading
/// from the rim, straight out or across the nest: a chord meets the circle
/// at the same angle at both ends); at a sighting it is max(0, r - R)
/// along it (r the leg's distance from the centre in `SearchHazard`), and
/// its item lies `capture` ahead of it at a bearing beta from its heading
/// (items enter the camera disc across its front, with density cos(beta)
/// / 2). It carries the item straight to the centre, so it meets the rim
/// at the item's angle, R Delta along the rim from E, and is inside its
/// gap with `Encounters::in_own_gap`.
fn own_gap_by_tick(
    cfg: &Config,
    laws: &TravelLaws,
    enc: &Encounters,
    standing: f64,
    search: &SearchHazard,
) -> Vec<f64> {
    let (radius, v, dt) = (cfg.nest_radius, cfg.robot_speed, cfg.control_period);
    let capture = (cfg.camera_range - cfg.robot_radius - cfg.food_radius).max(0.0);
    let bearings: Vec<(f64, f64)> = if capture > 0.0 {
        let b: Vec<f64> = half_turn(24).collect();
        let total: f64 = b.iter().map(|x| x.cos()).sum();
        b.iter().map(|x| (*x, x.cos() / total)).collect()
    } else {
        vec![(0.0, 1.0)]
    };
    let headings: Vec<f64> = half_turn(48).collect();
    (1..=search.on_leg.len())
        .map(|tau| {
            let on_leg = search.on_leg_at(tau);
            if on_leg == 0.0 {
                return 0.0;
            }
            let r = laws.seeing_radius + v * (tau as f64 - 0.5) * dt;
            let along = (r - radius).max(0.0);
            let mut inside = 0.0;
            for a in &headings {
                for (b, w) in &bearings {
                    let x = radius + along * a.cos() + capture * (a + b).cos();
                    let y = along * a.sin() + capture * (a + b).sin();
                    inside += w * enc.in_own_gap(standing, radius * y.atan2(x));
                }
            }
            on_leg * inside / headings.len() as f64
        })
        .collect()
}

/// The chance that an item in view as a trip starts brings its robot home
/// inside the gap it left: the item uniform over the camera disc around
/// the waiting spot, outside the keep-out circle (`harvest::InView`), home
/// straight to the centre.
fn in_view_own_gap(cfg: &Config, enc: &Encounters, standing: f64) -> f64 {
    let (radius, rc) = (cfg.nest_radius, cfg.camera_range);
    let spot = radius - arrival_depth(cfg);
    let keep = radius + cfg.food_radius;
    let n = 64;
    let (mut inside, mut area) = (0.0, 0.0);
    for i in 0..n {
        let rho = (i as f64 + 0.5) / n as f64 * rc;
        for k in 0..2 * n {
            let phi = (k as f64 + 0.5) / (2 * n) as f64 * std::f64::consts::TAU;
            let (x, y) = (spot + rho * phi.cos(), rho * phi.sin());
            if x.hypot(y) > keep {
                inside += rho * enc.in_own_gap(standing, radius * y.atan2(x));
                area += rho;
            }
        }
    }
    if area > 0.0 {
        inside / area
    } else {
        1.0
    }
}

/// The law of a duration given that it is not zero ticks.
fn outside(pmf: &TickPmf) -> TickPmf {
    let rest = 1.0 - pmf.p[0];
    if rest <= 0.0 {
        return TickPmf::fixed(0);
    }
    let mut p: Vec<f64> = pmf.p.iter().map(|x| x / rest).collect();
    p[0] = 0.0;
    TickPmf { p }
}

/// Where a trip starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Start {
    Rim,
    Lattice,
}

impl TripLegs {
    /// The legs of `cfg`, with the self-consistent item layout and crowd at
    /// the rim of `fb`, and the rim's encounters `enc` (built once by the
    /// caller: its tables are not free). Every duration is rounded to whole
    /// ticks.
    pub fn new(cfg: &Config, laws: &TravelLaws, enc: &Encounters, fb: Feedback) -> Self {
        let dt = cfg.control_period;
        let touch = cfg.robot_radius + cfg.food_radius;
        let ticks = |seconds: f64| (seconds / dt).round().max(0.0) as usize;
        // Getting past the crowd at the rim takes time (the contact robot's
        // side-steps, the foot-bot's threading); the trapped ones are held
        // by the solver. Past the rim, the foot-bot drives on until its
        // ground sensors are in. Deliveries that come home by the gap they
        // left through (the in-view ones, and the share of the searches
        // that sight on the outward leg) take an open gap's time
        // (docs/model.md §13.2); the in-view ones include the depth already.
        let cycle = side_step_cycle(cfg);
        let sliding_s = enc.sliding_s(fb.standing, fb.trapped, cycle);
        let own_gap_s = enc.own_gap_sliding_s(fb.standing, fb.trapped, cycle);
        let layout = Layout::new(cfg, laws, fb.traffic);
        let mut in_view = InView::new(cfg, &layout);
        let in_view_own_gap = in_view_own_gap(cfg, enc, fb.standing);
        let slide = ticks(in_view_own_gap * own_gap_s + (1.0 - in_view_own_gap) * sliding_s);
        for o in &mut in_view.outcomes {
            o.1 += slide;
        }
        let search = SearchHazard::with_layout(cfg, laws, &layout);
        let exit_rim = rim_exit(
            laws,
            enc.rim_start_blocked(fb.standing),
            enc.rim_reflection(fb.standing),
            reflection_turn_s(cfg),
            dt,
        );
        let own_gap = own_gap_by_tick(cfg, laws, enc, fb.standing, &search);
        let searching = (cfg.t2_steps as usize).saturating_sub(exit_rim.mean().round() as usize);
        let by_own_gap = search.share(&own_gap, searching.max(1));
        let arrival_delay = (1.0 - by_own_gap) * sliding_s
            + by_own_gap * own_gap_s
            + arrival_depth(cfg) / cfg.robot_speed;
        Self {
            own_gap,
            in_view_own_gap,
            exit_rim,
            exit_start: laws.exit_start.clone(),
            search,
            in_view,
            timeout: cfg.t2_steps as usize,
            capture: ticks((cfg.camera_range - touch).max(0.0) / cfg.robot_speed),
            delivery: laws.delivery.delayed(arrival_delay, dt),
            deposit: ticks(cfg.deposit_time),
            homing_inside: laws.homing.p[0],
            homing: outside(&laws.homing).delayed(arrival_delay, dt),
        }
    }

    /// The chance that a sighting in tick `tau >= 1` out brings the robot
    /// home inside the gap it left through.
    pub fn own_gap_at(&self, tau: usize) -> f64 {
        self.own_gap
            .get(tau.saturating_sub(1))
            .copied()
            .unwrap_or(0.0)
    }

    pub fn exit(&self, start: Start) -> &TickPmf {
        match start {
            Start::Rim => &self.exit_rim,
            Start::Lattice => &self.exit_start,
        }
    }
}

/// Law of a trip by age in ticks. `occupancy[s][a]` is the probability of
/// being in state `s` (index of `State::ALL`) at age `a`; the flux arrays
/// give the probability that a transition happens at age `a`.
#[derive(Clone, Debug)]
pub struct TripKernels {
    pub occupancy: [Vec<f64>; 6],
    /// Enters Wait (Return arrives, or Deposit ends).
    pub to_wait: Vec<f64>,
    /// Deposit ends: one item credited.
    pub credit: Vec<f64>,
    /// Reaches the rim with an item, and empty-handed (the solver decides
    /// there which arrivals the crowd traps, `encounter::trapped_share`).
    pub loaded_at_rim: Vec<f64>,
    /// Of `loaded_at_rim`, those back by the gap they left through (the
    /// item sighted on the outward leg, or in view at the start): the
    /// contact robot's crowd never traps them, the foot-bot's seldom
    /// (`threading`).
    pub loaded_own_gap: Vec<f64>,
    pub empty_at_rim: Vec<f64>,
    /// Enters the nest at T2 from inside it (no rim on the way).
    pub empty_inside: Vec<f64>,
    /// Still on the way out, inside the disc where no item can be seen
    /// (a part of Search).
    pub exiting: Vec<f64>,
}

impl TripKernels {
    pub fn len(&self) -> usize {
        self.to_wait.len()
    }

    pub fn is_empty(&self) -> bool {
        self.to_wait.is_empty()
    }

    pub fn new(legs: &TripLegs, start: Start) -> Self {
        let exit = legs.exit(start);
        // Trips from the rim with an item in view skip the search; the rest
        // search as below (their share `searchers`).
        let no_view = InView::default();
        let in_view = match start {
            Start::Rim => &legs.in_view,
            Start::Lattice => &no_view,
        };
        let searchers = 1.0 - in_view.chance();
        let k2 = legs.timeout;
        let at_once = in_view
            .outcomes
            .iter()
            .map(|o| o.0 + o.1)
            .max()
            .unwrap_or(0);
        let len = (k2 + legs.delivery.p.len().max(legs.homing.p.len()) + legs.capture).max(at_once)
            + legs.deposit
            + 2;
        let out = legs.search.survival(k2);

        // Still searching at age a: exited at e and no sighting in (e, a].
        let mut searching = vec![0.0; len];
        let mut exiting = vec![0.0; len];
        let mut left = 0.0;
        for (a, s) in searching.iter_mut().enumerate().take(k2 + 1) {
            // Out by age a and not yet sighting, or still on the way out.
            left += exit.p.get(a).copied().unwrap_or(0.0);
            exiting[a] = (1.0 - left).max(0.0);
            let out_by: f64 = exit
                .p
                .iter()
                .take(a + 1)
                .enumerate()
                .map(|(e, pe)| pe * out[a - e])
                .sum();
            *s = out_by + (1.0 - left).max(0.0);
        }
        for a in 0..len {
            searching[a] *= searchers;
            exiting[a] *= searchers;
        }
        // Sightings at age a in 1..=T2, and the empty-handed rest at T2.
        let mut found = vec![0.0; len];
        for a in 1..=k2 {
            found[a] = searching[a - 1] - searching[a];
        }
        // Of those, the sightings on the outward leg: exited at e, sighted
        // tau = a - e ticks out.
        let mut found_on_leg = vec![0.0; len];
        for (a, f) in found_on_leg.iter_mut().enumerate().take(k2 + 1).skip(1) {
            *f = searchers
                * (1..=a)
                    .map(|tau| {
                        exit.p.get(a - tau).copied().unwrap_or(0.0)
                            * (out[tau - 1] - out[tau])
                            * legs.own_gap_at(tau)
                    })
                    .sum::<f64>();
        }
        let timed_out = searching[k2];
        searching[k2] = 0.0;
        // The items in view at once: into Capture at age 0, out of it and
        // home at their own times.
        let mut capture_in = found.clone();
        let mut grabbed_at_once = vec![0.0; len];
        let mut home_at_once = vec![0.0; len];
        for &(capture, delivery, p) in &in_view.outcomes {
            capture_in[0] += p;
            grabbed_at_once[capture] += p;
            home_at_once[capture + delivery] += p;
        }

        let shift = |src: &[f64], by: usize| -> Vec<f64> {
            let mut out = vec![0.0; len];
            for (a, x) in src.iter().enumerate() {
                if a + by < len {
                    out[a + by] += x;
                }
            }
            out
        };
        let convolve = |src: &[f64], pmf: &TickPmf| -> Vec<f64> {
            let mut out = vec![0.0; len];
            for (a, x) in src.iter().enumerate().filter(|(_, x)| **x != 0.0) {
                for (d, p) in pmf.p.iter().enumerate() {
                    if a + d < len {
                        out[a + d] += x * p;
                    }
                }
            }
            out
        };
        // Occupancy of a leg entered with flux `into` and left with `out`.
        let between = |into: &[f64], out: &[f64]| -> Vec<f64> {
            let mut occ = vec![0.0; len];
            let mut level = 0.0;
            for a in 0..len {
                level += into[a] - out[a];
                occ[a] = level.max(0.0);
            }
            occ
        };

        let searched = shift(&found, legs.capture);
        let mut at_nest_loaded = convolve(&searched, &legs.delivery);
        let mut own_gap = convolve(&shift(&found_on_leg, legs.capture), &legs.delivery);
        let mut delivering = searched;
        for a in 0..len {
            delivering[a] += grabbed_at_once[a];
            at_nest_loaded[a] += home_at_once[a];
            own_gap[a] += home_at_once[a] * legs.in_view_own_gap;
        }
        let credit = shift(&at_nest_loaded, legs.deposit);
        // At T2, searchers still on their way out are inside the nest; of
        // the others, the share whose position is inside it too.
        let still_in = exiting[k2].min(timed_out);
        let roaming = timed_out - still_in;
        let mut homing_start = vec![0.0; len];
        homing_start[k2] = roaming * (1.0 - legs.homing_inside);
        let at_nest_empty = convolve(&homing_start, &legs.homing);
        let mut empty_inside = vec![0.0; len];
        empty_inside[k2] = still_in + roaming * legs.homing_inside;

        let mut occupancy: [Vec<f64>; 6] = Default::default();
        occupancy[State::Search.index()] = searching;
        occupancy[State::Capture.index()] = between(&capture_in, &delivering);
        occupancy[State::Delivery.index()] = between(&delivering, &at_nest_loaded);
        occupancy[State::Deposit.index()] = between(&at_nest_loaded, &credit);
        occupancy[State::Return.index()] = between(&homing_start, &at_nest_empty);
        let to_wait: Vec<f64> = (0..len)
            .map(|a| credit[a] + at_nest_empty[a] + empty_inside[a])
            .collect();
        let mut wait = vec![0.0; len];
        let mut back = 0.0;
        for a in 0..len {
            back += to_wait[a];
            wait[a] = back;
        }
        occupancy[State::Wait.index()] = wait;
        TripKernels {
            occupancy,
            to_wait,
            credit,
            loaded_at_rim: at_nest_loaded,
            loaded_own_gap: own_gap,
            empty_at_rim: at_nest_empty,
            empty_inside,
            exiting,
        }
    }

    /// Probability that a trip brings an item home.
    pub fn success(&self) -> f64 {
        self.credit.iter().sum()
    }

    /// Mean trip length in ticks (departure to Wait).
    pub fn mean_length(&self) -> f64 {
        self.to_wait
            .iter()
            .enumerate()
            .map(|(a, p)| a as f64 * p)
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn legs(exit: TickPmf, delivery: TickPmf, homing: TickPmf) -> TripLegs {
        TripLegs {
            exit_rim: exit.clone(),
            exit_start: exit,
            search: SearchHazard {
                per_tick: vec![0.01],
                on_leg: vec![0.5; 100],
                outward_s: 0.0,
                second_leg_rate: 0.01,
            },
            in_view: InView::default(),
            own_gap: vec![0.5; 100],
            in_view_own_gap: 1.0,
            timeout: 600,
            capture: 2,
            delivery,
            deposit: 10,
            homing_inside: 0.0,
            homing,
        }
    }

    #[test]
    fn every_robot_is_somewhere_and_comes_back() {
        let exit = TickPmf {
            p: vec![0.5, 0.0, 0.25, 0.25],
        };
        let delivery = TickPmf {
            p: vec![0.0, 0.5, 0.5],
        };
        let homing = TickPmf {
            p: vec![0.2, 0.3, 0.5],
        };
        let k = TripKernels::new(&legs(exit, delivery, homing), Start::Rim);
        for a in 0..k.len() {
            let total: f64 = k.occupancy.iter().map(|o| o[a]).sum();
            assert!((total - 1.0).abs() < 1e-12, "age {a}: {total}");
        }
        let back: f64 = k.to_wait.iter().sum();
        assert!((back - 1.0).abs() < 1e-12);
    }

    #[test]
    fn success_is_the_sighting_chance_before_t2() {
        // Exit at once, then a sighting with chance q per tick for 600 ticks.
        let exit = TickPmf::fixed(0);
        let delivery = TickPmf::fixed(5);
        let homing = TickPmf::fixed(7);
        let k = TripKernels::new(&legs(exit, delivery, homing), Start::Lattice);
        let expected = 1.0 - 0.99f64.powi(600);
        assert!((k.success() - expected).abs() < 1e-12);
        // A successful trip of sighting age a returns at a + 2 + 5 + 10.
        assert!((k.credit[1 + 17] - 0.01).abs() < 1e-12);
        // Empty-handed robots come back at 600 + 7 (the rest of tick 607's
        // arrivals are loaded robots, credited as they arrive).
        assert!((k.to_wait[607] - k.credit[607] - 0.99f64.powi(600)).abs() < 1e-12);
    }
}
