//! `analysis legs`: where a trip's time goes, from the kernel's traces.
//!
//! Every robot's timeline is a chain of trace segments, each a straight
//! motion (or an in-place turn) in one state, so the time a state spends
//! inside the nest disc, in the rim band beyond it (`metrics::RIM_BAND`)
//! and farther out is exact: the roots of |p0 + v t - c|^2 = rho^2 on each
//! segment. Per trip (Wait -> Search to back in Wait) it reports, by state
//! and zone, the time, the part of it spent rotating in place, and the
//! avoidances; and, apart, how long searchers stay inside the nest on the
//! trips that brought an item and on those that did not; and where each
//! delivery meets the rim band, as the arc along the rim from the point
//! where its trip left the nest (the trip's first outward crossing of the
//! rim), with how long the band held it and its avoidances there, and, for
//! those home by their own gap, whether another robot got in at the exit
//! point while they were away and how many got in anywhere; and how
//! often a departure from the rim avoids within 3 s of leaving, by whether
//! its first drive points outwards or inwards; and the search by phase
//! (in the nest and its band, on the outward leg, after the first wall:
//! the wall's slab crossing is exact too), with the sightings in each; and
//! the items lost during Capture, split into those another robot took (a
//! `Lost` at its `Grab`) and the rest, with the races by how the capture
//! began (in view at the trip's start or sighted while searching) and
//! where, and who won. Beside it, the mean-field model's trip (its mean
//! legs), sighting rates and losses (`model::competition`). This is the
//! decomposition the model's legs are derived against (docs/model.md
//! §13.6).

use crate::cli::LegsArgs;
use crate::config_file::load_config_single;
use crate::error::CliError;
use kernel::metrics::RIM_BAND;
use kernel::trace::{EventKind, Record, TraceSink};
use kernel::world::State;
use kernel::{Config, RunOptions};
use rayon::prelude::*;

/// Zones by distance from the nest centre.
const ZONES: [&str; 3] = ["nest", "rim band", "outside"];

/// Bins of the arc (m, along the rim) between where a trip left the nest
/// and where its delivery meets the rim band: the last is open-ended.
const LANDING_BINS: [f64; 3] = [0.15, 0.30, 0.45];

/// A delivery held in the rim band longer than this (s) counts as held.
const HELD_S: f64 = 20.0;

/// Deliveries that meet the rim band within this arc (m) of where their
/// trip left the nest (the first two `LANDING_BINS`) come home by their
/// own gap, as the model's own-gap returns do.
const OWN_GAP_ARC: f64 = 0.30;

/// A robot that stops within this far (m) inside the rim stands on the
/// ring (the foot-bot's stop at 0.063 m, with room to spare).
const RING_DEPTH: f64 = 0.15;

/// A searcher whose centre comes this close to a wall (m) has met it: the
/// foot-bot's front rays reach 0.185 m from its centre, so it is turning
/// away by then. Its search is on its outward leg until then, roaming after.
const WALL_MET: f64 = 0.3;

/// Bins of distance from the nest centre for the items' layout, from the
/// keep-out circle to the farthest corner, and the side of the grid that
/// gives each bin's area.
const LAYOUT_BINS: usize = 8;
const AREA_GRID: usize = 400;

/// Search phases: inside the nest or its rim band, on the outward leg
/// beyond it (before the first wall), and after the first wall.
const PHASES: [&str; 3] = ["nest and rim band", "outward leg", "after the first wall"];

/// Deliveries by landing bin: count, seconds in the band until the
/// deposit, how many were held longer than `HELD_S`, avoidances there.
#[derive(Clone, Copy, Debug, Default)]
struct Landings {
    count: u64,
    band_s: f64,
    held: u64,
    avoid: u64,
}

/// Sums over the trips of some runs.
#[derive(Clone, Debug, Default)]
struct Tally {
    /// [state][zone]: seconds, seconds rotating, avoidances.
    time: [[f64; 3]; 6],
    rotating: [[f64; 3]; 6],
    avoid: [[u64; 3]; 6],
    trips_ok: u64,
    trips_failed: u64,
    /// Searching inside the nest: each delivered trip's (for the median),
    /// and the sum over the empty ones.
    search_in_nest_ok: Vec<f64>,
    search_in_nest_failed: f64,
    trip_time_ok: f64,
    trip_time_failed: f64,
    landings: [Landings; LANDING_BINS.len() + 1],
    /// Departures from the rim, by whether they first drove outwards
    /// (index 1) or inwards (0): how many, and how many avoided within
    /// `BLOCKED_S` of leaving.
    departures: [u64; 2],
    departures_blocked: [u64; 2],
    /// Searching by phase (`PHASES`): seconds and sightings (a Search
    /// segment followed by Capture or Delivery); seconds after the first
    /// wall with the camera disc over a wall (centre within camera range).
    search_s: [f64; 3],
    sightings: [u64; 3],
    after_wall_at_wall_s: f64,
    /// Items lost during Capture (taken by another robot, or out of
    /// camera range), of them taken (a `Lost` at another robot's `Grab` of
    /// the item), and ended trips by [whether a loss happened][delivered].
    lost: u64,
    lost_taken: u64,
    /// The races (`Race`): captures begun, and captures lost to another
    /// robot, by how they began.
    races: Races,
    trips_by_loss: [[u64; 2]; 2],
    /// Item-seconds by distance bin (`Annuli`) over the whole mission
    /// (the model's layout is the mission's average), and the seconds
    /// counted.
    item_s: [f64; LAYOUT_BINS],
    layout_s: f64,
    /// Every delivery that entered the rim band (landed or not, whatever
    /// its exit): how many, how many were held there over `HELD_S`, and
    /// those held ones' seconds in the band.
    band_deliveries: u64,
    held: u64,
    held_s: f64,
    /// Deliveries home by their own gap (`OWN_GAP_ARC`), by whether
    /// another robot got in within a body width (arc 2r) of their exit
    /// point while they were away ([not, filled]), and of them those held
    /// over `HELD_S`; and the arrivals that got in anywhere at the rim
    /// meanwhile, summed (the kernel's `model::threading::ReturnLag`).
    own_gap: [u64; 2],
    own_gap_held: [u64; 2],
    own_gap_lag: u64,
    /// The chases for items and the departures' bunching (`chases`).
    chases: crate::chases::ChaseTally,
}

/// A departure that avoids within this long (s) of leaving counts as
/// blocked at the start.
const BLOCKED_S: f64 = 3.0;

impl Tally {
    fn add(&mut self, o: &Tally) {
        for s in 0..6 {
            for z in 0..3 {
                self.time[s][z] += o.time[s][z];
                self.rotating[s][z] += o.rotating[s][z];
                self.avoid[s][z] += o.avoid[s][z];
            }
        }
        self.trips_ok += o.trips_ok;
        self.trips_failed += o.trips_failed;
        self.search_in_nest_ok
            .extend_from_slice(&o.search_in_nest_ok);
        self.search_in_nest_failed += o.search_in_nest_failed;
        self.trip_time_ok += o.trip_time_ok;
        self.trip_time_failed += o.trip_time_failed;
        for k in 0..2 {
            self.departures[k] += o.departures[k];
            self.departures_blocked[k] += o.departures_blocked[k];
            for ok in 0..2 {
                self.trips_by_loss[k][ok] += o.trips_by_loss[k][ok];
            }
        }
        for k in 0..3 {
            self.search_s[k] += o.search_s[k];
            self.sightings[k] += o.sightings[k];
        }
        self.after_wall_at_wall_s += o.after_wall_at_wall_s;
        self.lost += o.lost;
        self.lost_taken += o.lost_taken;
        self.races.add(&o.races);
        for (a, b) in self.item_s.iter_mut().zip(&o.item_s) {
            *a += b;
        }
        self.layout_s += o.layout_s;
        self.band_deliveries += o.band_deliveries;
        self.held += o.held;
        self.held_s += o.held_s;
        for k in 0..2 {
            self.own_gap[k] += o.own_gap[k];
            self.own_gap_held[k] += o.own_gap_held[k];
        }
        self.own_gap_lag += o.own_gap_lag;
        self.chases.add(&o.chases);
        for (a, b) in self.landings.iter_mut().zip(&o.landings) {
            a.count += b.count;
            a.band_s += b.band_s;
            a.held += b.held;
            a.avoid += b.avoid;
        }
    }
}

/// One robot's trip so far.
#[derive(Clone, Copy, Debug, Default)]
struct Trip {
    on: bool,
    loaded: bool,
    search_in_nest: f64,
    length: f64,
    /// The time and bearing (from the nest centre) where the search first
    /// crossed the rim outwards; and the time and bearing at which the
    /// delivery entered the rim band, with its avoidances there since.
    exit: Option<(f64, f64)>,
    entry: Option<(f64, f64)>,
    band_avoid: u64,
    /// A trip from the rim (the robot stood within `RIM_BAND` inside it):
    /// when it left, whether its first drive pointed outwards, and whether
    /// it avoided within `BLOCKED_S`.
    from_rim: Option<f64>,
    outwards: Option<bool>,
    blocked_at_start: bool,
    /// Whether the search has met a wall (`WALL_MET`), and whether an item
    /// was lost to another robot on this trip.
    met_wall: bool,
    lost: bool,
}

/// The interval of t (unclipped) in which p0 + v t is within distance
/// `rho` of `centre`; a standing robot is inside for all t or none.
fn within(centre: [f64; 2], p0: [f64; 2], v: [f64; 2], rho: f64) -> Option<(f64, f64)> {
    let (x, y) = (p0[0] - centre[0], p0[1] - centre[1]);
    let a = v[0] * v[0] + v[1] * v[1];
    let b = x * v[0] + y * v[1];
    let c = x * x + y * y - rho * rho;
    if a == 0.0 {
        return (c < 0.0).then_some((f64::NEG_INFINITY, f64::INFINITY));
    }
    let disc = b * b - a * c;
    if disc <= 0.0 {
        return None;
    }
    let root = disc.sqrt();
    Some(((-b - root) / a, (-b + root) / a))
}

/// The interval of t (unclipped) in which p0 + v t lies in the square
/// [lo, hi]^2: two slabs, each an interval of a linear motion.
fn in_square(p0: [f64; 2], v: [f64; 2], lo: f64, hi: f64) -> Option<(f64, f64)> {
    let (mut t1, mut t2) = (f64::NEG_INFINITY, f64::INFINITY);
    for k in 0..2 {
        if v[k] == 0.0 {
            if p0[k] < lo || p0[k] > hi {
                return None;
            }
        } else {
            let (a, b) = ((lo - p0[k]) / v[k], (hi - p0[k]) / v[k]);
            t1 = t1.max(a.min(b));
            t2 = t2.min(a.max(b));
        }
    }
    (t1 <= t2).then_some((t1, t2))
}

/// The length of [a, b] outside the interval `inside`.
fn outside_of(a: f64, b: f64, inside: Option<(f64, f64)>) -> f64 {
    let covered = inside.map_or(0.0, |(t1, t2)| (t2.min(b) - t1.max(a)).max(0.0));
    (b - a - covered).max(0.0)
}

/// The annuli about the nest centre where items can lie (item centres in
/// the robot-centre square, item discs outside the nest), in
/// `LAYOUT_BINS` equal widths from the keep-out radius to the farthest
/// corner.
struct Annuli {
    inner: f64,
    width: f64,
}

impl Annuli {
    fn new(cfg: &Config) -> Self {
        let c = cfg.nest_center();
        let (lo, hi) = (cfg.robot_radius, cfg.arena_side - cfg.robot_radius);
        let inner = cfg.nest_radius + cfg.food_radius;
        let far = (lo - c[0])
            .hypot(lo - c[1])
            .max((hi - c[0]).hypot(hi - c[1]));
        let width = (far - inner) / LAYOUT_BINS as f64;
        Self { inner, width }
    }

    fn bin(&self, d: f64) -> Option<usize> {
        (d > self.inner).then(|| (((d - self.inner) / self.width) as usize).min(LAYOUT_BINS - 1))
    }

    /// A bin's mid radius.
    fn mid(&self, k: usize) -> f64 {
        self.inner + (k as f64 + 0.5) * self.width
    }

    /// Each annulus' area where items can lie (m^2), by grid quadrature.
    fn areas(&self, cfg: &Config) -> [f64; LAYOUT_BINS] {
        let c = cfg.nest_center();
        let (lo, hi) = (cfg.robot_radius, cfg.arena_side - cfg.robot_radius);
        let cell = (hi - lo) / AREA_GRID as f64;
        let mut area = [0.0; LAYOUT_BINS];
        for i in 0..AREA_GRID {
            for j in 0..AREA_GRID {
                let x = lo + (i as f64 + 0.5) * cell - c[0];
                let y = lo + (j as f64 + 0.5) * cell - c[1];
                if let Some(k) = self.bin(x.hypot(y)) {
                    area[k] += cell * cell;
                }
            }
        }
        area
    }
}

/// The bearing from `centre` of p0 + v t.
fn bearing(centre: [f64; 2], p0: [f64; 2], v: [f64; 2], t: f64) -> f64 {
    (p0[1] + v[1] * t - centre[1]).atan2(p0[0] + v[0] * t - centre[0])
}

/// How a capture began: `at_start` if its item was in view as the trip
/// began (within `AT_START_S` of leaving Wait), else sighted while
/// searching; and the zone (nest, rim band, outside) the robot was in.
#[derive(Clone, Copy, Debug)]
struct CaptureStart {
    t: f64,
    at_start: bool,
    zone: usize,
}

/// A capture counts as begun at its trip's start within this (s).
pub(crate) const AT_START_S: f64 = 0.05;

/// Captures and their losses to another robot by [at_start][zone]; of the
/// losses, the winners' captures that began at their trip's start, the
/// seconds by which the winner's capture began before the loser's, and the
/// loser's seconds in Capture.
#[derive(Clone, Debug, Default)]
struct Races {
    begun: [[u64; 3]; 2],
    lost: [[u64; 3]; 2],
    winner_at_start: u64,
    winner_lead_s: f64,
    loser_capture_s: f64,
    /// Losses whose winner's capture began within 1 s of the loser's; and
    /// those where both began at their trip's start, in the same tick
    /// (the model's same-tick races, `competition`).
    close: u64,
    same_tick: u64,
}

impl Races {
    fn add(&mut self, o: &Races) {
        for k in 0..2 {
            for z in 0..3 {
                self.begun[k][z] += o.begun[k][z];
                self.lost[k][z] += o.lost[k][z];
            }
        }
        self.winner_at_start += o.winner_at_start;
        self.winner_lead_s += o.winner_lead_s;
        self.loser_capture_s += o.loser_capture_s;
        self.close += o.close;
        self.same_tick += o.same_tick;
    }
}

/// A trace sink that keeps the tally, not the records.
struct LegSink {
    centre: [f64; 2],
    radii: [f64; 2],
    /// Arena side and camera range, for the search phases; the items'
    /// annuli, and the run's end.
    side: f64,
    camera: f64,
    annuli: Annuli,
    end: f64,
    tally: Tally,
    trips: Vec<Trip>,
    /// Each robot's last segment's state.
    prev: Vec<State>,
    /// A segment is traced when it ends, so an event names a segment not
    /// yet written: each robot's avoidances and lost race wait for it
    /// (the kernel traces the event, then closes the segment at once).
    pending_avoid: Vec<Vec<f64>>,
    pending_race: Vec<Option<usize>>,
    /// A capture's end (item, time, grabbed) waits for its segment too.
    pending_chase: Vec<Option<(u64, f64, bool)>>,
    /// This run's chases and departure times (`chases`).
    chase_log: Vec<crate::chases::Chase>,
    departure_log: Vec<f64>,
    /// The last grab (time, item, winner): the kernel traces the losers'
    /// `Lost` right after the winner's `Grab`.
    last_grab: Option<(f64, u64, usize)>,
    /// Each robot's trip start (its last Wait -> Search) and current
    /// capture's start.
    departed: Vec<f64>,
    capture: Vec<Option<CaptureStart>>,
    /// Arrivals that got in at the rim (entered Deposit, or Wait from
    /// Return, on the ring): time, bearing, robot.
    got_in: Vec<(f64, f64, usize)>,
    /// The angle (rad) a body width spans on the rim.
    body_angle: f64,
}

impl LegSink {
    fn new(cfg: &Config) -> Self {
        Self {
            centre: cfg.nest_center(),
            radii: [cfg.nest_radius, cfg.nest_radius + RIM_BAND],
            side: cfg.arena_side,
            camera: cfg.camera_range,
            annuli: Annuli::new(cfg),
            end: cfg.duration(),
            tally: Tally::default(),
            trips: vec![Trip::default(); cfg.n_robots],
            prev: vec![State::Wait; cfg.n_robots],
            pending_avoid: vec![Vec::new(); cfg.n_robots],
            pending_race: vec![None; cfg.n_robots],
            pending_chase: vec![None; cfg.n_robots],
            chase_log: Vec::new(),
            departure_log: Vec::new(),
            last_grab: None,
            departed: vec![0.0; cfg.n_robots],
            capture: vec![None; cfg.n_robots],
            got_in: Vec::new(),
            body_angle: 2.0 * cfg.robot_radius / cfg.nest_radius,
        }
    }

    fn zone_of(&self, p: [f64; 2]) -> usize {
        let d = (p[0] - self.centre[0]).hypot(p[1] - self.centre[1]);
        self.radii.iter().filter(|r| d >= **r).count()
    }

    /// Time within distance `rho` of the centre along p0 + v t, t in [0, dur].
    fn time_within(&self, p0: [f64; 2], v: [f64; 2], dur: f64, rho: f64) -> f64 {
        within(self.centre, p0, v, rho).map_or(0.0, |(t1, t2)| (t2.min(dur) - t1.max(0.0)).max(0.0))
    }

    /// Where a trip leaves the nest and where its delivery meets the rim,
    /// and the delivery's landing once it deposits (`Landings`).
    fn follow_landing(&mut self, s: &kernel::trace::Segment, prev: State) {
        let dur = s.t1 - s.t0;
        let (rim, band, centre) = (self.radii[0], self.radii[1], self.centre);
        let trip = &mut self.trips[s.robot];
        if !trip.on {
            return;
        }
        match s.state {
            State::Search if trip.exit.is_none() => {
                // Inside at the start, out by the end: the outward root.
                if let Some((t1, t2)) = within(centre, s.p0, s.v, rim) {
                    if t1 <= 0.0 && t2 >= 0.0 && t2 < dur {
                        trip.exit = Some((s.t0 + t2, bearing(centre, s.p0, s.v, t2)));
                    }
                }
            }
            State::Delivery if trip.entry.is_none() => {
                if let Some((t1, t2)) = within(centre, s.p0, s.v, band) {
                    if t1 <= dur && t2 >= 0.0 {
                        let t = t1.max(0.0);
                        trip.entry = Some((s.t0 + t, bearing(centre, s.p0, s.v, t)));
                    }
                }
            }
            State::Deposit if prev == State::Delivery => {
                if let Some((t, _)) = trip.entry {
                    let tally = &mut self.tally;
                    tally.band_deliveries += 1;
                    if s.t0 - t > HELD_S {
                        tally.held += 1;
                        tally.held_s += s.t0 - t;
                    }
                }
                if let (Some((left, exit)), Some((t, at))) = (trip.exit, trip.entry) {
                    let arc = rim * kernel::heading::wrap(at - exit).abs();
                    if arc < OWN_GAP_ARC {
                        // Who got in at the rim while it was away, and
                        // whether one did at its exit point.
                        let meanwhile = self
                            .got_in
                            .iter()
                            .filter(|g| g.2 != s.robot && g.0 > left && g.0 < s.t0);
                        let (mut lag, mut filled) = (0, false);
                        for g in meanwhile {
                            lag += 1;
                            filled |= kernel::heading::wrap(g.1 - exit).abs() < self.body_angle;
                        }
                        let tally = &mut self.tally;
                        tally.own_gap[usize::from(filled)] += 1;
                        tally.own_gap_held[usize::from(filled)] += u64::from(s.t0 - t > HELD_S);
                        tally.own_gap_lag += lag;
                    }
                    let bin = LANDING_BINS.iter().filter(|b| arc >= **b).count();
                    let l = &mut self.tally.landings[bin];
                    l.count += 1;
                    l.band_s += s.t0 - t;
                    l.held += u64::from(s.t0 - t > HELD_S);
                    l.avoid += trip.band_avoid;
                }
                trip.entry = None;
            }
            State::Search | State::Capture => trip.entry = None,
            _ => {}
        }
        if trip.entry.is_none() {
            trip.band_avoid = 0;
        }
    }

    /// A search segment's time by phase (`PHASES`), and the first wall.
    fn follow_search(&mut self, s: &kernel::trace::Segment) {
        let dur = s.t1 - s.t0;
        let (side, camera) = (self.side, self.camera);
        let in_band = within(self.centre, s.p0, s.v, self.radii[1]);
        let beyond = |a: f64, b: f64| outside_of(a, b, in_band);
        let trip = &mut self.trips[s.robot];
        let met_at = if trip.met_wall {
            0.0
        } else {
            // The first instant outside the square WALL_MET from the walls.
            match in_square(s.p0, s.v, WALL_MET, side - WALL_MET) {
                Some((t1, t2)) if t1 <= 0.0 => t2.clamp(0.0, dur),
                _ => 0.0,
            }
        };
        let met = trip.met_wall || met_at < dur;
        trip.met_wall = met;
        let (leg, after) = (
            beyond(0.0, met_at),
            if met { beyond(met_at, dur) } else { 0.0 },
        );
        self.tally.search_s[0] += (dur - leg - after).max(0.0);
        self.tally.search_s[1] += leg;
        self.tally.search_s[2] += after;
        if met {
            let clear = in_square(s.p0, s.v, camera, side - camera);
            // Inside the band the search is the nest's phase, not this one.
            let at_wall = outside_of(met_at, dur, clear);
            self.tally.after_wall_at_wall_s += at_wall.min(after);
        }
    }

    fn segment(&mut self, s: &kernel::trace::Segment) {
        let dur = s.t1 - s.t0;
        let state = s.state;
        let i = state.index();
        let prev = std::mem::replace(&mut self.prev[s.robot], state);
        if state == State::Search && prev == State::Wait {
            self.departed[s.robot] = s.t0;
            self.departure_log.push(s.t0);
        }
        if state == State::Capture && prev != State::Capture {
            let start = CaptureStart {
                t: s.t0,
                at_start: s.t0 - self.departed[s.robot] <= AT_START_S,
                zone: self.zone_of(s.p0),
            };
            self.tally.races.begun[usize::from(start.at_start)][start.zone] += 1;
            self.capture[s.robot] = Some(start);
        }
        if let Some((item, t, won)) = self.pending_chase[s.robot].take() {
            if let Some(c) = self.capture[s.robot] {
                self.chase_log.push(crate::chases::Chase {
                    item,
                    start: c.t,
                    end: t,
                    won,
                    at_start: c.at_start,
                });
            }
        }
        if let Some(winner) = self.pending_race[s.robot].take() {
            self.race_lost(s.robot, winner, s.t1);
        }
        let trip = &mut self.trips[s.robot];
        if state == State::Search && prev == State::Wait {
            let d = (s.p0[0] - self.centre[0]).hypot(s.p0[1] - self.centre[1]);
            *trip = Trip {
                on: true,
                from_rim: (d > self.radii[0] - RIM_BAND).then_some(s.t0),
                ..Trip::default()
            };
        }
        // The first drive of a trip from the rim (turns in place come first).
        if state == State::Search
            && trip.from_rim.is_some()
            && trip.outwards.is_none()
            && s.v != [0.0, 0.0]
        {
            let (x, y) = (s.p0[0] - self.centre[0], s.p0[1] - self.centre[1]);
            trip.outwards = Some(x * s.v[0] + y * s.v[1] > 0.0);
        }
        if state == State::Wait && prev != State::Wait && trip.on {
            let t = *trip;
            if let (Some(_), Some(out)) = (t.from_rim, t.outwards) {
                self.tally.departures[usize::from(out)] += 1;
                self.tally.departures_blocked[usize::from(out)] += u64::from(t.blocked_at_start);
            }
            self.tally.trips_by_loss[usize::from(t.lost)][usize::from(t.loaded)] += 1;
            if t.loaded {
                self.tally.trips_ok += 1;
                self.tally.search_in_nest_ok.push(t.search_in_nest);
                self.tally.trip_time_ok += t.length;
            } else {
                self.tally.trips_failed += 1;
                self.tally.search_in_nest_failed += t.search_in_nest;
                self.tally.trip_time_failed += t.length;
            }
            *trip = Trip::default();
        }
        // Got in at the rim: on the ring (not a search whose T2 ended
        // deep inside the nest), from a delivery or a return.
        let on_ring =
            (s.p0[0] - self.centre[0]).hypot(s.p0[1] - self.centre[1]) > self.radii[0] - RING_DEPTH;
        let back = matches!(
            (prev, state),
            (State::Delivery, State::Deposit) | (State::Return, State::Wait)
        );
        if back && on_ring {
            let at = bearing(self.centre, s.p0, s.v, 0.0);
            self.got_in.push((s.t0, at, s.robot));
        }
        self.follow_landing(s, prev);
        if self.trips[s.robot].on {
            if prev == State::Search && matches!(state, State::Capture | State::Delivery) {
                let phase = if self.zone_of(s.p0) < 2 {
                    0
                } else if self.trips[s.robot].met_wall {
                    2
                } else {
                    1
                };
                self.tally.sightings[phase] += 1;
            }
            if state == State::Search {
                self.follow_search(s);
            }
        }
        if dur <= 0.0 {
            return;
        }
        let inner = self.time_within(s.p0, s.v, dur, self.radii[0]);
        let band = self.time_within(s.p0, s.v, dur, self.radii[1]) - inner;
        let split = [inner, band.max(0.0), (dur - inner - band.max(0.0)).max(0.0)];
        let rotating = s.omega.unwrap_or(0.0) != 0.0;
        for (z, t) in split.iter().enumerate() {
            self.tally.time[i][z] += t;
            if rotating {
                self.tally.rotating[i][z] += t;
            }
        }
        let trip = &mut self.trips[s.robot];
        if trip.on && state.is_mobile() {
            trip.length += dur;
            if state == State::Delivery {
                trip.loaded = true;
            }
            if state == State::Search {
                trip.search_in_nest += inner;
            }
        }
        if trip.on && state == State::Deposit {
            trip.length += dur;
        }
        for t in std::mem::take(&mut self.pending_avoid[s.robot]) {
            self.avoidance(s, t);
        }
    }

    /// Robot `loser` lost its item at `t` to `winner`'s grab: the race by
    /// how each capture began.
    fn race_lost(&mut self, loser: usize, winner: usize, t: f64) {
        if let (Some(l), Some(w)) = (self.capture[loser], self.capture[winner]) {
            let r = &mut self.tally.races;
            r.lost[usize::from(l.at_start)][l.zone] += 1;
            r.winner_at_start += u64::from(w.at_start);
            r.winner_lead_s += l.t - w.t;
            r.loser_capture_s += t - l.t;
            r.close += u64::from((l.t - w.t).abs() < 1.0);
            r.same_tick += u64::from(l.at_start && w.at_start && (l.t - w.t).abs() < 1e-6);
        }
    }

    /// An avoidance at `t` on segment `s` (which holds t).
    fn avoidance(&mut self, s: &kernel::trace::Segment, t: f64) {
        let (robot, state) = (s.robot, s.state);
        let p = [s.p0[0] + s.v[0] * (t - s.t0), s.p0[1] + s.v[1] * (t - s.t0)];
        let z = self.zone_of(p);
        self.tally.avoid[state.index()][z] += 1;
        let trip = &mut self.trips[robot];
        if trip.on && state == State::Delivery && trip.entry.is_some() {
            trip.band_avoid += 1;
        }
        if trip.from_rim.is_some_and(|t0| t <= t0 + BLOCKED_S) {
            trip.blocked_at_start = true;
        }
    }
}

impl TraceSink for LegSink {
    fn enabled(&self) -> bool {
        true
    }

    fn write(&mut self, record: &Record) {
        match record {
            Record::Segment(s) => self.segment(s),
            Record::Event(e) if e.kind == EventKind::Avoid => {
                if let Some(robot) = e.robot {
                    self.pending_avoid[robot].push(e.t);
                }
            }
            Record::Food(f) => {
                let from = f.t_spawn;
                let to = f.t_taken.unwrap_or(self.end).min(self.end);
                let d = (f.p[0] - self.centre[0]).hypot(f.p[1] - self.centre[1]);
                if let (Some(k), true) = (self.annuli.bin(d), to > from) {
                    self.tally.item_s[k] += to - from;
                }
            }
            Record::Event(e) if e.kind == EventKind::Grab => {
                self.last_grab = e.other.zip(e.robot).map(|(item, r)| (e.t, item, r));
                if let (Some(item), Some(r)) = (e.other, e.robot) {
                    self.pending_chase[r] = Some((item, e.t, true));
                }
            }
            Record::Event(e) if e.kind == EventKind::Lost => {
                if let Some(robot) = e.robot {
                    self.tally.lost += 1;
                    match self.last_grab {
                        Some((t, item, winner)) if t == e.t && e.other == Some(item) => {
                            self.tally.lost_taken += 1;
                            self.pending_race[robot] = Some(winner);
                            self.pending_chase[robot] = Some((item, e.t, false));
                        }
                        _ => {}
                    }
                    self.trips[robot].lost |= self.trips[robot].on;
                }
            }
            _ => {}
        }
    }
}

/// The `legs` command.
pub fn command(args: &LegsArgs) -> Result<(), CliError> {
    let mut cfg = load_config_single(&args.config, &args.set)?;
    if let Some(name) = &args.world {
        cfg = crate::meanfield::design_world(&cfg, name)?;
    }
    crate::study::set_threads(args.threads)?;
    let policy = args.policy;
    let pb = crate::progress::runs(args.runs, args.quiet);
    let tallies: Vec<Tally> = (0..args.runs)
        .into_par_iter()
        .map(|r| {
            let seed = args.first_seed + r;
            let mut sink = LegSink::new(&cfg);
            let res = kernel::run_policy(&cfg, policy, seed, &mut sink, RunOptions::default());
            sink.tally.layout_s = cfg.duration();
            sink.tally.chases = crate::chases::ChaseTally::of_run(
                &sink.chase_log,
                &sink.departure_log,
                cfg.duration(),
            );
            pb.inc(1);
            res.map(|_| sink.tally)
                .map_err(|e| CliError::Failed(format!("seed {seed}: {e}")))
        })
        .collect::<Result<_, _>>()?;
    pb.finish_and_clear();
    let mut total = Tally::default();
    for t in &tallies {
        total.add(t);
    }
    let opts = model::Options {
        crowd_exit: args.crowd_exit,
        gap_fills: args.gap_fills,
        ..model::Options::default()
    };
    let solution = model::solve(&cfg, policy, opts);
    let laws = model::geometry::TravelLaws::new(&cfg);
    // The trip's own layout: its exit from the rim is the crowd's.
    let fb = solution.feedback;
    let exit = model::trip::TripLegs::rim_exit(&cfg, &laws, &solution.encounters, fb.standing);
    let items = model::harvest::Layout::with_exit(&cfg, &laws, fb.traffic, &exit);
    let trip_legs = model::trip::TripLegs::new(&cfg, &laws, &solution.encounters, fb);
    print!("{}", report(&cfg, args, &total, &solution.rates));
    print!("{}", total.chases.report(trip_legs.beside_a_target()));
    print!("{}", held_report(&cfg, args, &total, &solution));
    print!("{}", avoidance_report(&cfg, &total, &solution));
    print!("{}", layout_report(&cfg, &total, &items));
    Ok(())
}

fn report(cfg: &Config, args: &LegsArgs, t: &Tally, rates: &model::solver::Rates) -> String {
    let trips = (t.trips_ok + t.trips_failed).max(1) as f64;
    let mut out = format!(
        "{} {}: {} runs (seeds {}..{}), {} trips ended, {:.3} delivered; zones: nest (d < {:.2} m), rim band (< {:.2} m), outside\n",
        args.world.as_deref().unwrap_or("config"),
        args.policy.name(),
        args.runs,
        args.first_seed,
        args.first_seed + args.runs - 1,
        t.trips_ok + t.trips_failed,
        t.trips_ok as f64 / trips,
        cfg.nest_radius,
        cfg.nest_radius + RIM_BAND
    );
    out += &format!(
        "per trip: seconds (of which rotating) and avoidances\n{:<10}",
        "state"
    );
    for z in ZONES {
        out += &format!("{:>26}", z);
    }
    out += &format!("{:>10}\n", "total s");
    for s in State::ALL.iter().skip(1) {
        let i = s.index();
        out += &format!("{:<10}", s.name());
        for z in 0..3 {
            out += &format!(
                "{:>9.2} s ({:>5.2}) {:>5.2} av",
                t.time[i][z] / trips,
                t.rotating[i][z] / trips,
                t.avoid[i][z] as f64 / trips
            );
        }
        out += &format!("{:>10.2}\n", t.time[i].iter().sum::<f64>() / trips);
    }
    let mut ok = t.search_in_nest_ok.clone();
    ok.sort_by(f64::total_cmp);
    let pct = |q: f64| {
        ok.get(((ok.len() as f64 - 1.0) * q) as usize)
            .copied()
            .unwrap_or(0.0)
    };
    out += &format!(
        "searching inside the nest: delivered trips mean {:.2} s (median {:.2}, 90th percentile {:.2}), trip {:.1} s; empty trips mean {:.2} s, trip {:.1} s\n",
        ok.iter().sum::<f64>() / ok.len().max(1) as f64,
        pct(0.5),
        pct(0.9),
        t.trip_time_ok / t.trips_ok.max(1) as f64,
        t.search_in_nest_failed / t.trips_failed.max(1) as f64,
        t.trip_time_failed / t.trips_failed.max(1) as f64
    );
    let landed: u64 = t.landings.iter().map(|l| l.count).sum();
    out += "deliveries by the arc along the rim from where the trip left the nest to where it meets the rim band: share (seconds in the band, held there over 20 s, avoidances there)\n ";
    for (k, l) in t.landings.iter().enumerate() {
        let range = match k {
            0 => format!("< {:.2} m", LANDING_BINS[0]),
            k if k == LANDING_BINS.len() => format!(">= {:.2} m", LANDING_BINS[k - 1]),
            k => format!("{:.2}-{:.2} m", LANDING_BINS[k - 1], LANDING_BINS[k]),
        };
        let n = l.count.max(1) as f64;
        out += &format!(
            " {range} {:.1} % ({:.1} s, {:.1} %, {:.2} av);",
            100.0 * l.count as f64 / landed.max(1) as f64,
            l.band_s / n,
            100.0 * l.held as f64 / n,
            l.avoid as f64 / n
        );
    }
    out.pop();
    out += &format!(" {landed} deliveries\n");
    let share = |k: usize| 100.0 * t.departures_blocked[k] as f64 / t.departures[k].max(1) as f64;
    out += &format!(
        "departures from the rim: {:.1} % first drive outwards, {:.1} % of those avoid within {BLOCKED_S} s of leaving ({:.1} % of those driving inwards); {} departures\n",
        100.0 * t.departures[1] as f64 / (t.departures[0] + t.departures[1]).max(1) as f64,
        share(1),
        share(0),
        t.departures[0] + t.departures[1]
    );
    out += "searching by phase: seconds per trip, sightings per trip and per second\n ";
    for (k, name) in PHASES.iter().enumerate() {
        let secs = t.search_s[k];
        out += &format!(
            " {name} {:.2} s, {:.3} ({:.4}/s);",
            secs / trips,
            t.sightings[k] as f64 / trips,
            t.sightings[k] as f64 / secs.max(1e-9)
        );
    }
    out.pop();
    out += &format!(
        "; after the first wall, {:.0} % of the time within camera range of a wall\n",
        100.0 * t.after_wall_at_wall_s / t.search_s[2].max(1e-9)
    );
    let success = |k: usize| {
        let [failed, ok] = t.trips_by_loss[k];
        (ok + failed, ok as f64 / (ok + failed).max(1) as f64)
    };
    let ((clean, clean_ok), (lossy, lossy_ok)) = (success(0), success(1));
    out += &format!(
        "items lost during capture: {} ({:.3} per trip), of them {} taken by another robot ({:.3} per trip; model {:.3}); trips without a loss deliver {:.3} ({clean} trips), with one {:.3} ({lossy} trips)\n",
        t.lost,
        t.lost as f64 / trips,
        t.lost_taken,
        t.lost_taken as f64 / trips,
        rates.losses_per_trip,
        clean_ok,
        lossy_ok
    );
    let r = &t.races;
    let n = t.lost_taken.max(1) as f64;
    out += "captures begun and lost to another robot, by how they began (in view at the trip's start / sighted while searching) and zone (nest, rim band, outside):";
    for (k, name) in ["at start", "searching"].iter().enumerate() {
        let k = 1 - k;
        out += &format!(
            " {name} {} / {} / {} begun, {} / {} / {} lost;",
            r.begun[k][0], r.begun[k][1], r.begun[k][2], r.lost[k][0], r.lost[k][1], r.lost[k][2]
        );
    }
    out.pop();
    out += &format!(
        "; winners' captures began at their trip's start in {:.1} % of losses, {:.2} s before the loser's on average ({:.1} % within 1 s); the loser had been capturing {:.2} s\n",
        100.0 * r.winner_at_start as f64 / n,
        r.winner_lead_s / n,
        100.0 * r.close as f64 / n,
        r.loser_capture_s / n
    );
    out += &format!(
        "model: {:.3} lost per trip; {:.1} % of trips from the rim start with an item in view, {:.1} % of those captures lost; a roaming searcher's lost {:.1} %\n",
        rates.losses_per_trip,
        100.0 * rates.in_view_share,
        100.0 * rates.in_view_lost,
        100.0 * rates.roaming_lost
    );
    out += &format!(
        "same-tick races (both captures began at their trips' start, in one tick): kernel {} losses ({:.3} per trip); model: {:.3} of the in-view captures of departures from the rim lost, two robots leaving with an item in view make for the same one with chance {:.3}\n",
        r.same_tick,
        r.same_tick as f64 / trips,
        rates.same_tick_lost,
        rates.same_target
    );
    out += &format!(
        "model: sighting rate {:.4}/s over the first minute out, {:.4}/s on the second leg (after the first wall), {:.4}/s roaming past it (uniform items)\n",
        rates.find_rate, rates.find_rate_second_leg, rates.find_rate_uniform
    );
    out += &format!(
        "model: trip {:.1} s, delivered {:.3}; legs: exit {:.1} s (first trip {:.1} s), delivery {:.1} s, homing {:.1} s, sliding at the rim {:.2} s, {:.0} % of deliveries home by the gap they left through ({:.1} % of those held), {:.1} % of arrivals trapped for {:.1} s\n",
        rates.mean_trip_s,
        rates.trip_success,
        rates.exit_rim_s,
        rates.exit_start_s,
        rates.delivery_s,
        rates.homing_s,
        rates.arrival_delay_s,
        100.0 * rates.own_gap_share,
        100.0 * rates.own_gap_held,
        100.0 * rates.trapped_share,
        rates.trap_s
    );
    out
}

/// The robots held at the rim: the kernel's deliveries that spent over
/// `HELD_S` in the rim band (how many at a time: their seconds there over
/// the runs' time; how long each) beside the model's trapped pool at its
/// steady state (how many at a time, and each one's stay).
fn held_report(cfg: &Config, args: &LegsArgs, t: &Tally, sol: &model::Solution) -> String {
    let run_s = (args.runs as f64 * cfg.duration()).max(1e-12);
    let own: u64 = t.own_gap.iter().sum();
    let held = |k: usize| 100.0 * t.own_gap_held[k] as f64 / t.own_gap[k].max(1) as f64;
    let model_lag = if sol.options.gap_fills {
        let lag = model::threading::ReturnLag::Poisson(sol.steady.own_gap_lag);
        let taken = lag.taken(model::threading::spot_share(cfg));
        format!(
            "{:.2}, its spot taken {:.1} %",
            sol.steady.own_gap_lag,
            100.0 * taken
        )
    } else {
        "not modelled without --gap-fills".to_string()
    };
    let gaps = format!(
        "deliveries home by their own gap (within {OWN_GAP_ARC} m of their exit): {own}; another robot got in within a body width of the exit point while away for {:.1} % (held over {HELD_S} s: {:.1} % of those, {:.1} % of the others); arrivals that got in at the rim meanwhile: {:.2} on average (model: {model_lag})\n",
        100.0 * t.own_gap[1] as f64 / own.max(1) as f64,
        held(1),
        held(0),
        t.own_gap_lag as f64 / own.max(1) as f64,
    );
    gaps + &format!(
        "held in the rim band over {HELD_S} s: kernel {} of {} deliveries, {:.1} s there on average, {:.2} robots at a time; model at its steady state {:.2} robots trapped at the rim, each for {:.1} s\n",
        t.held,
        t.band_deliveries,
        t.held_s / t.held.max(1) as f64,
        t.held_s / run_s,
        sol.steady.trapped,
        sol.rates.trap_s
    )
}

/// Avoidances per trip: the kernel's by zone beside the model's by source
/// (`encounter`), at the model's steady state (`steady::Steady`): what
/// m_v is made of.
fn avoidance_report(cfg: &Config, t: &Tally, sol: &model::Solution) -> String {
    let trips = (t.trips_ok + t.trips_failed).max(1) as f64;
    let zone = |z: usize| (0..6).map(|s| t.avoid[s][z]).sum::<u64>() as f64 / trips;
    let (nest, band, outside) = (zone(0), zone(1), zone(2));
    let sources = model_avoidances(cfg, sol);
    let mut out = format!(
        "avoidances per trip: kernel {:.2} (nest {nest:.2}, rim band {band:.2}, outside {outside:.2}); model at its steady state {:.2} (",
        nest + band + outside,
        sources.iter().map(|s| s.1).sum::<f64>()
    );
    for (name, x) in sources {
        out += &format!("{name} {x:.2}, ");
    }
    out.truncate(out.len() - 2);
    out += ")\n";
    out
}

/// The model's avoidances per trip at its steady state, by source: the
/// terms of `Steady::avoidances` over the departures per second.
fn model_avoidances(cfg: &Config, sol: &model::Solution) -> [(&'static str, f64); 6] {
    let enc = &sol.encounters;
    let st = &sol.steady;
    let d = st.departures.max(1e-12);
    let pairs = |m: f64| m * m * (1.0 - 1.0 / cfg.n_robots as f64);
    let roaming = (st.mobile - st.exiting).max(0.0);
    let own_gap_lag = model::threading::ReturnLag::Poisson(st.own_gap_lag);
    [
        (
            "departures from the rim",
            enc.per_rim_departure(st.standing),
        ),
        (
            "arrivals at the rim",
            (enc.per_arrival(st.standing, st.trapped) * st.rim_arrivals
                + enc.per_own_gap_arrival(st.standing, st.trapped, own_gap_lag)
                    * st.own_gap_arrivals)
                / d,
        ),
        (
            "trapped at the rim",
            enc.trapped_rate(st.standing) * st.trapped / d,
        ),
        ("crossing the nest", enc.nest_pair * pairs(st.exiting) / d),
        (
            "searchers meeting the crowd",
            enc.search_standing * (st.searching - st.exiting).max(0.0) * st.standing / d,
        ),
        ("roaming pairs", enc.mobile_pair * pairs(roaming) / d),
    ]
}

/// The items' time-averaged density by distance from the nest centre,
/// the kernel's beside the model's layout (`harvest::Layout`) at the
/// traffic its solution predicts.
fn layout_report(cfg: &Config, t: &Tally, items: &model::harvest::Layout) -> String {
    let annuli = Annuli::new(cfg);
    let area = annuli.areas(cfg);
    let total: f64 = area.iter().sum();
    let mut out = format!(
        "items by distance from the nest centre over the mission, per m^2, kernel / model (uniform {:.3}):\n ",
        cfg.n_food as f64 / total
    );
    for (k, (items_s, a)) in t.item_s.iter().zip(&area).enumerate() {
        let kernel = items_s / t.layout_s.max(1e-9) / a.max(1e-12);
        out += &format!(
            " {:.2} m {:.3} / {:.3};",
            annuli.mid(k),
            kernel,
            items.density(annuli.mid(k))
        );
    }
    out.pop();
    out.push('\n');
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Robot 0's straight segment from `p0` at velocity `v` in `state`.
    fn seg(t0: f64, t1: f64, p0: [f64; 2], v: [f64; 2], state: State) -> Record {
        seg_of(0, t0, t1, p0, v, state)
    }

    fn seg1(t0: f64, t1: f64, p0: [f64; 2], v: [f64; 2], state: State) -> Record {
        seg_of(1, t0, t1, p0, v, state)
    }

    fn seg_of(robot: usize, t0: f64, t1: f64, p0: [f64; 2], v: [f64; 2], state: State) -> Record {
        Record::Segment(kernel::trace::Segment {
            robot,
            t0,
            t1,
            p0,
            v,
            state,
            heading: None,
            omega: None,
        })
    }

    fn sink() -> LegSink {
        LegSink::new(&Config::default())
    }

    #[test]
    fn time_within_a_circle_is_exact() {
        let s = sink();
        let c = s.centre;
        // Straight through the centre at 0.1 m/s from 1 m away: inside
        // radius 0.75 from t = 2.5 s to 17.5 s.
        let p0 = [c[0] - 1.0, c[1]];
        let t = s.time_within(p0, [0.1, 0.0], 30.0, 0.75);
        assert!((t - 15.0).abs() < 1e-12, "{t}");
        // Cut short by the segment's end, and a chord 0.6 m off centre:
        // half-length sqrt(0.75^2 - 0.6^2) = 0.45 m.
        assert!((s.time_within(p0, [0.1, 0.0], 10.0, 0.75) - 7.5).abs() < 1e-12);
        let off = [c[0] - 1.0, c[1] + 0.6];
        assert!((s.time_within(off, [0.1, 0.0], 30.0, 0.75) - 9.0).abs() < 1e-9);
        // Standing still: all or nothing.
        assert_eq!(s.time_within(c, [0.0, 0.0], 4.0, 0.75), 4.0);
        assert_eq!(s.time_within(p0, [0.0, 0.0], 4.0, 0.75), 0.0);
        // A miss.
        let far = [c[0] - 1.0, c[1] + 0.8];
        assert_eq!(s.time_within(far, [0.1, 0.0], 30.0, 0.75), 0.0);
    }

    #[test]
    fn the_models_avoidance_sources_add_up_to_its_steady_rate() {
        // The breakdown must hold every term of Steady::avoidances: a term
        // added there and not here fails this.
        let crowded = Config {
            n_robots: 25,
            nest_radius: 0.9,
            ..Config::default()
        };
        for cfg in [Config::default(), crowded] {
            let laws = model::geometry::TravelLaws::new(&cfg);
            let sol = model::solve(&cfg, kernel::PolicyKind::Rtsm, model::Options::default());
            let enc = model::encounter::Encounters::new(&cfg, &laws);
            let total: f64 = model_avoidances(&cfg, &sol).iter().map(|s| s.1).sum();
            let rate = sol.steady.avoidances(&enc) / sol.steady.departures;
            assert!(
                (total - rate).abs() <= 1e-9 * rate,
                "{total} against {rate}"
            );
        }
    }

    #[test]
    fn a_search_is_split_at_its_first_wall_and_its_sightings_by_phase() {
        // One robot, by hand, in the default arena (side 4, nest at (2, 2),
        // radius 0.75, band to 1.0, camera 0.5): out along +x from x = 2.7
        // (band left at x = 3.0, t = 13; the wall met at x = 3.7, t = 20)
        // to x = 3.9, along the wall to y = 3.0, sights (Capture), loses
        // the item to another robot, searches back inwards to x = 3.2
        // (within camera range of the wall until x = 3.5, t = 37), sights
        // again and delivers.
        let cfg = Config::default();
        let mut sink = LegSink::new(&cfg);
        let still = [0.0, 0.0];
        sink.write(&seg(0.0, 10.0, [2.7, 2.0], still, State::Wait));
        sink.write(&seg(10.0, 22.0, [2.7, 2.0], [0.1, 0.0], State::Search));
        sink.write(&seg(22.0, 32.0, [3.9, 2.0], [0.0, 0.1], State::Search));
        // In the kernel's order: the grab, the winner's capture segment
        // (robot 1, begun at 32.5), the loss, the loser's segment.
        sink.write(&Record::Event(kernel::trace::EventRecord {
            t: 33.0,
            kind: EventKind::Grab,
            robot: Some(1),
            other: Some(7),
        }));
        sink.write(&seg1(32.5, 33.0, [3.9, 3.2], [0.0, -0.1], State::Capture));
        sink.write(&Record::Event(kernel::trace::EventRecord {
            t: 33.0,
            kind: EventKind::Lost,
            robot: Some(0),
            other: Some(7),
        }));
        sink.write(&seg(32.0, 33.0, [3.9, 3.0], [0.0, 0.1], State::Capture));
        sink.write(&seg(33.0, 40.0, [3.9, 3.1], [-0.1, 0.0], State::Search));
        sink.write(&seg(40.0, 41.0, [3.2, 3.1], still, State::Capture));
        sink.write(&seg(
            41.0,
            60.0,
            [3.2, 3.1],
            [-0.05, -0.05],
            State::Delivery,
        ));
        sink.write(&seg(60.0, 61.0, [2.25, 2.15], still, State::Deposit));
        sink.write(&seg(61.0, 70.0, [2.25, 2.15], still, State::Wait));
        let t = &sink.tally;
        for (got, want) in t.search_s.iter().zip([3.0, 7.0, 19.0]) {
            assert!((got - want).abs() < 1e-9, "{:?}", t.search_s);
        }
        assert_eq!(t.sightings, [0, 0, 2]);
        assert!(
            (t.after_wall_at_wall_s - 16.0).abs() < 1e-9,
            "{}",
            t.after_wall_at_wall_s
        );
        assert_eq!((t.lost, t.lost_taken), (1, 1));
        assert_eq!(t.trips_by_loss, [[0, 0], [0, 1]]);
        // The race is the loser's one-segment capture, traced after the
        // loss: sighted while searching, outside, 1 s long, the winner's
        // begun 0.5 s after it.
        let r = &t.races;
        assert_eq!(r.lost, [[0, 0, 1], [0, 0, 0]]);
        assert!((r.loser_capture_s - 1.0).abs() < 1e-9, "{r:?}");
        assert!((r.winner_lead_s + 0.5).abs() < 1e-9, "{r:?}");
        assert_eq!((r.close, r.winner_at_start), (1, 0));
    }

    #[test]
    fn a_delivery_lands_where_its_band_entry_is_measured_from_its_exit() {
        // One robot, by hand: waits on the rim at bearing 0, searches out
        // through the rim at bearing 0, is carried (as a delivery from the
        // point at bearing 0.5 rad, 1.4 m out) straight back to the
        // centre, enters the rim band, avoids twice, is held there 25 s,
        // deposits. The arc is R x 0.5 = 0.375 m: the third bin.
        let cfg = Config::default();
        let mut sink = LegSink::new(&cfg);
        let c = sink.centre;
        let r = cfg.nest_radius;
        let band = r + RIM_BAND;
        let inside = [c[0] + r - 0.1, c[1]];
        sink.write(&seg(0.0, 10.0, inside, [0.0, 0.0], State::Wait));
        // Out along +x at 0.1 m/s: crosses the rim 1 s in.
        sink.write(&seg(10.0, 30.0, inside, [0.1, 0.0], State::Search));
        let (a, far) = (0.5f64, 1.4);
        let start = [c[0] + far * a.cos(), c[1] + far * a.sin()];
        let inward = [-0.1 * a.cos(), -0.1 * a.sin()];
        // Reaches the band's edge (far - band) / 0.1 s after t = 30.
        let entry = 30.0 + (far - band) / 0.1;
        sink.write(&seg(30.0, 31.0, start, inward, State::Delivery));
        let later = [start[0] + inward[0], start[1] + inward[1]];
        // The kernel traces an event before the segment that holds it.
        for t in [entry + 1.0, entry + 2.0] {
            sink.write(&Record::Event(kernel::trace::EventRecord {
                t,
                kind: EventKind::Avoid,
                robot: Some(0),
                other: Some(1),
            }));
        }
        sink.write(&seg(31.0, entry + 25.0, later, inward, State::Delivery));
        let home = [c[0] + (r - 0.05) * a.cos(), c[1] + (r - 0.05) * a.sin()];
        sink.write(&seg(
            entry + 25.0,
            entry + 26.0,
            home,
            [0.0, 0.0],
            State::Deposit,
        ));
        sink.write(&seg(
            entry + 26.0,
            entry + 40.0,
            home,
            [0.0, 0.0],
            State::Wait,
        ));
        // It left from the rim band's inner side, driving outwards, and
        // avoided only later than 3 s after leaving.
        assert_eq!(sink.tally.departures, [0, 1]);
        assert_eq!(sink.tally.departures_blocked, [0, 0]);
        let l = &sink.tally.landings;
        assert_eq!(l.iter().map(|b| b.count).sum::<u64>(), 1);
        assert_eq!(l[2].count, 1, "{l:?}");
        assert!((l[2].band_s - 25.0).abs() < 1e-9, "{}", l[2].band_s);
        assert_eq!((l[2].held, l[2].avoid), (1, 2));
        let t = &sink.tally;
        assert_eq!((t.band_deliveries, t.held), (1, 1));
        assert!((t.held_s - 25.0).abs() < 1e-9, "{}", t.held_s);
    }

    #[test]
    fn an_own_gap_return_sees_who_got_in_at_its_exit_point_meanwhile() {
        // Robot 0 leaves the rim at bearing 0 along +x and comes home at
        // bearing 0.1 rad (an arc of 0.075 m: its own gap), held 25 s in
        // the band. While it is away robot 1 gets in at bearing 0.05 rad
        // (within a body width of the exit point) and robot 2 at pi; robot
        // 1 gets in again after robot 0 is home (not counted).
        let cfg = Config::default();
        let mut sink = LegSink::new(&cfg);
        let c = sink.centre;
        let r = cfg.nest_radius;
        let on_ring = |a: f64| [c[0] + (r - 0.05) * a.cos(), c[1] + (r - 0.05) * a.sin()];
        let still = [0.0, 0.0];
        let gets_in = |sink: &mut LegSink, robot: usize, t: f64, a: f64| {
            sink.write(&seg_of(
                robot,
                t - 1.0,
                t,
                on_ring(a),
                still,
                State::Delivery,
            ));
            sink.write(&seg_of(
                robot,
                t,
                t + 1.0,
                on_ring(a),
                still,
                State::Deposit,
            ));
            sink.write(&seg_of(
                robot,
                t + 1.0,
                t + 2.0,
                on_ring(a),
                still,
                State::Wait,
            ));
        };
        let inside = [c[0] + r - 0.1, c[1]];
        sink.write(&seg(0.0, 10.0, inside, still, State::Wait));
        sink.write(&seg(10.0, 30.0, inside, [0.1, 0.0], State::Search));
        gets_in(&mut sink, 1, 20.0, 0.05);
        gets_in(&mut sink, 2, 25.0, std::f64::consts::PI);
        let (a, far) = (0.1f64, 1.4);
        let start = [c[0] + far * a.cos(), c[1] + far * a.sin()];
        let inward = [-0.1 * a.cos(), -0.1 * a.sin()];
        let entry = 30.0 + (far - r - RIM_BAND) / 0.1;
        sink.write(&seg(30.0, entry + 25.0, start, inward, State::Delivery));
        let home = on_ring(a);
        sink.write(&seg(
            entry + 25.0,
            entry + 26.0,
            home,
            still,
            State::Deposit,
        ));
        sink.write(&seg(entry + 26.0, entry + 40.0, home, still, State::Wait));
        gets_in(&mut sink, 1, entry + 50.0, 0.0);
        let t = &sink.tally;
        assert_eq!(t.landings[0].count, 1, "{:?}", t.landings);
        assert_eq!((t.own_gap, t.own_gap_held), ([0, 1], [0, 1]));
        assert_eq!(t.own_gap_lag, 2);
    }

    #[test]
    fn the_tally_accounts_for_every_second_of_a_run() {
        // The zones split each state's time without loss: their sum is the
        // kernel's own state time (Diagnostics), to rounding.
        let cfg = Config::default();
        let mut s = LegSink::new(&cfg);
        let res = kernel::run_policy(
            &cfg,
            kernel::PolicyKind::Rtsm,
            3,
            &mut s,
            RunOptions::default(),
        )
        .expect("runs");
        for st in State::ALL {
            let i = st.index();
            let ours: f64 = s.tally.time[i].iter().sum();
            let kernel = res.diagnostics.state_time[i];
            assert!(
                (ours - kernel).abs() <= 1e-6 * kernel.max(1.0),
                "{}: {ours} against {kernel}",
                st.name()
            );
        }
        let avoided: u64 = s.tally.avoid.iter().flatten().sum();
        let counted: u64 = res.diagnostics.avoid_by_state.iter().sum();
        assert_eq!(avoided, counted);
        let trips = s.tally.trips_ok + s.tally.trips_failed;
        assert!(trips > 0 && trips <= res.diagnostics.trips_ended);
        // Every delivery that left through the rim and deposited is in
        // one landing bin.
        let landed: u64 = s.tally.landings.iter().map(|l| l.count).sum();
        assert!(landed > 0 && landed <= s.tally.trips_ok, "{landed}");
        // Every search starts from Wait, so the phases split all of the
        // Search time; the trips that ended are split by their losses.
        let phases: f64 = s.tally.search_s.iter().sum();
        let search = res.diagnostics.state_time[State::Search.index()];
        assert!(
            (phases - search).abs() <= 1e-6 * search,
            "{phases} against {search}"
        );
        assert!(s.tally.sightings.iter().sum::<u64>() > 0);
        let by_loss: u64 = s.tally.trips_by_loss.iter().flatten().sum();
        assert_eq!(by_loss, trips);
    }
}
