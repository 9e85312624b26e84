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
        // Each side-step of an arrival that slides past the crowd takes
        // `side_step_time`; the trapped ones are held by the solver. Past
        // the rim, the foot-bot drives on until its ground sensors are in.
        let sliding_s = enc.per_arrival(fb.standing, fb.trapped) * side_step_cycle(cfg);
        let arrival_delay = sliding_s + arrival_depth(cfg) / cfg.robot_speed;
        let layout = Layout::new(cfg, laws, fb.traffic);
        // The in-view deliveries include the depth already; they slide too.
        let mut in_view = InView::new(cfg, &layout);
        let slide = ticks(sliding_s);
        for o in &mut in_view.outcomes {
            o.1 += slide;
        }
        Self {
            exit_rim: rim_exit(
                laws,
                enc.rim_start_blocked(fb.standing),
                enc.rim_reflection(fb.standing),
                reflection_turn_s(cfg),
                dt,
            ),
            exit_start: laws.exit_start.clone(),
            search: SearchHazard::with_layout(cfg, laws, &layout),
            in_view,
            timeout: cfg.t2_steps as usize,
            capture: ticks((cfg.camera_range - touch).max(0.0) / cfg.robot_speed),
            delivery: laws.delivery.delayed(arrival_delay, dt),
            deposit: ticks(cfg.deposit_time),
            homing_inside: laws.homing.p[0],
            homing: outside(&laws.homing).delayed(arrival_delay, dt),
        }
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
        let mut delivering = searched;
        for a in 0..len {
            delivering[a] += grabbed_at_once[a];
            at_nest_loaded[a] += home_at_once[a];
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
                outward_s: 0.0,
            },
            in_view: InView::default(),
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
