//! A trace turned into what the page replays: checked, sorted, and packed
//! into columnar integer arrays (the JSON embedded in the page, described
//! in docs/output.md, "Replay page").
//!
//! Units of the packed arrays, chosen so that the page stays exact to the
//! test's tolerance (1e-6 m) while the file stays small: times in
//! microseconds, lengths in 1e-7 m, headings in 1e-6 rad, turn rates in
//! 1e-6 rad/s, F in 1e-9 items. The page interpolates each robot's position
//! linearly between the rounded points that start its segments (a segment
//! is a straight line, and the next segment starts where it ends), so a
//! shown position is within about 2e-7 m of the trace's p0 + v (t - t0).
//! Columns that accumulate (times, positions, headings) are written as
//! differences from the previous entry of the same column; the page sums
//! them back.

use kernel::trace::{
    EventKind, EventRecord, FoodRecord, Header, LedgerParams, Record, Segment, Summary,
    READABLE_VERSIONS,
};
use kernel::world::State;
use serde::Serialize;

/// Length tolerance of the trace's own contract (trace_check's default is
/// 1e-9; a reader accepts a little more, and refuses a visible jump).
const JOIN_TOL_M: f64 = 1e-6;
/// Time tolerance for segments that should meet.
const JOIN_TOL_S: f64 = 1e-9;

const US: f64 = 1e6;
const LENGTH_UNIT: f64 = 1e7;
const ANGLE_UNIT: f64 = 1e6;
const F_UNIT: f64 = 1e9;

fn us(t: f64) -> i64 {
    (t * US).round() as i64
}

fn length(x: f64) -> i64 {
    (x * LENGTH_UNIT).round() as i64
}

fn angle(a: f64) -> i64 {
    (a * ANGLE_UNIT).round() as i64
}

/// Differences of consecutive entries (the first against 0).
fn deltas(values: &[i64]) -> Vec<i64> {
    let mut prev = 0;
    values
        .iter()
        .map(|&v| {
            let d = v - prev;
            prev = v;
            d
        })
        .collect()
}

/// Where the ledger's parameters came from.
#[derive(Clone, Debug)]
pub struct Ledger {
    pub params: LedgerParams,
    /// Shown on the page: "trace header", "--config F", "paper defaults ...".
    pub source: String,
}

/// Every robot's segments, one row per segment start plus one closing row
/// per robot (its position at the mission end).
#[derive(Serialize)]
struct Robots {
    /// Row offsets: robot i's rows are `offset[i] .. offset[i + 1]`.
    offset: Vec<usize>,
    t: Vec<i64>,
    x: Vec<i64>,
    y: Vec<i64>,
    heading: Vec<i64>,
    omega: Vec<i64>,
    state: Vec<u8>,
    /// Each robot's exponent n (version 2), or absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    n: Option<Vec<u32>>,
    /// Each robot's own threshold at t = 0 (version 2, ARTM and FRTM).
    #[serde(skip_serializing_if = "Option::is_none")]
    theta0: Option<Vec<f64>>,
}

#[derive(Serialize)]
struct Events {
    kinds: Vec<&'static str>,
    t: Vec<i64>,
    kind: Vec<u8>,
    robot: Vec<i64>,
    other: Vec<i64>,
}

#[derive(Serialize)]
struct Food {
    x: Vec<i64>,
    y: Vec<i64>,
    t_spawn: Vec<i64>,
    /// -1: never taken.
    t_taken: Vec<i64>,
}

/// A step function: `value[k]` holds from `t[k]` on (right-continuous).
#[derive(Serialize)]
struct Steps<V> {
    t: Vec<i64>,
    value: V,
}

/// F(t) at its breakpoints: after the breakpoint at `t[k]`, F falls from
/// `f[k]` at (robot_cost * active[k] + swarm_cost) / (control_period *
/// food_energy) items per second until the next one.
#[derive(Serialize)]
struct FoodLevel {
    t: Vec<i64>,
    f: Vec<i64>,
    active: Vec<u32>,
}

/// Per-robot threshold changes (ARTM at T3 windows).
#[derive(Serialize)]
struct ThetaChanges {
    t: Vec<i64>,
    robot: Vec<usize>,
    theta: Vec<f64>,
}

/// What the page is given, `format` 1.
#[derive(Serialize)]
pub struct Replay {
    format: u32,
    /// What was rendered (a trace file, or a run's config, policy, seed).
    source: String,
    trace_version: u32,
    header: Header,
    ledger: LedgerParams,
    ledger_source: String,
    /// "trace" (version 2) or "velocity" (version 1: derived from v, held while standing).
    headings: &'static str,
    states: Vec<&'static str>,
    units: Units,
    robots: Robots,
    events: Events,
    food: Food,
    food_level: FoodLevel,
    /// RTSM: m of eq. 5 (reports since the last window), or absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    rtsm_m: Option<Steps<Vec<u64>>>,
    theta_changes: ThetaChanges,
    summary: Summary,
}

#[derive(Serialize)]
struct Units {
    time: f64,
    length: f64,
    angle: f64,
    food: f64,
}

impl Replay {
    /// The JSON embedded in the page (`<` escaped, so it can sit in a
    /// `<script>` element whatever the strings hold).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self)
            .expect("replay serialises")
            .replace('<', "\\u003c")
    }

    pub fn n_segments(&self) -> usize {
        self.robots.state.len() - self.header.n_robots
    }

    pub fn n_robots(&self) -> usize {
        self.header.n_robots
    }

    /// The page's title: policy, seed, robots, and what was rendered.
    pub fn title(&self) -> String {
        format!(
            "{} seed {}, {} robots: {}",
            self.header.policy.to_uppercase(),
            self.header.seed,
            self.header.n_robots,
            self.source
        )
    }
}

/// Checks `records` (a whole trace, as `kernel::trace::parse` gives it) and
/// packs them. `ledger` is used when the trace's header has none (version 1).
/// Errors are one line naming what is wrong.
pub fn build(
    records: &[Record],
    source: String,
    fallback_ledger: impl FnOnce() -> Ledger,
) -> Result<Replay, String> {
    let header = match records.first() {
        Some(Record::Header(h)) => (**h).clone(),
        _ => return Err("not a trace: the first line is not a header".into()),
    };
    if !READABLE_VERSIONS.contains(&header.version) {
        return Err(format!(
            "trace version {} is not one of {READABLE_VERSIONS:?}",
            header.version
        ));
    }
    check_header(&header)?;
    let summary = match records.last() {
        Some(Record::Summary(s)) => s.clone(),
        _ => return Err("truncated: the last line is not the summary".into()),
    };
    let n = header.n_robots;
    let mut segs: Vec<Vec<Segment>> = vec![Vec::new(); n];
    let mut events: Vec<EventRecord> = Vec::new();
    let mut food: Vec<FoodRecord> = Vec::new();
    let mut exponents: Vec<Option<u32>> = vec![None; n];
    let mut theta0: Vec<Option<f64>> = vec![None; n];
    let mut theta_changes = Vec::new();
    // RTSM's m: reports add, windows reset, in the order they were applied.
    let mut m_steps: Vec<(f64, u64)> = vec![(0.0, 0)];
    let robot_ok = |r: usize, what: &str| {
        if r < n {
            Ok(())
        } else {
            Err(format!(
                "{what} of robot {r}, but the header has {n} robots"
            ))
        }
    };
    for r in &records[1..records.len() - 1] {
        match r {
            Record::Segment(s) => {
                robot_ok(s.robot, "segment")?;
                segs[s.robot].push(s.clone());
            }
            Record::Event(e) => {
                if let (Some(r), true) = (e.robot, e.kind != EventKind::Window) {
                    robot_ok(r, "event")?;
                }
                if e.kind == EventKind::Avoid {
                    if let Some(o) = e.other {
                        robot_ok(o as usize, "avoid event naming")?;
                    }
                }
                if !(e.t >= 0.0 && e.t <= header.duration) {
                    return Err(format!("event at t = {} outside the mission", e.t));
                }
                if e.kind == EventKind::Window {
                    m_steps.push((e.t, 0));
                }
                events.push(e.clone());
            }
            Record::Food(f) => food.push(f.clone()),
            Record::Robot(rr) => {
                robot_ok(rr.robot, "robot record")?;
                exponents[rr.robot] = Some(rr.n);
                theta0[rr.robot] = rr.theta;
            }
            Record::Theta(th) => {
                robot_ok(th.robot, "theta record")?;
                theta_changes.push((th.t, th.robot, th.theta));
            }
            Record::Report(rep) => {
                robot_ok(rep.robot, "report")?;
                let m = m_steps.last().map_or(0, |s| s.1) + rep.count;
                m_steps.push((rep.t, m));
            }
            Record::Header(_) | Record::Summary(_) => {
                return Err("a header or summary in the middle of the trace".into())
            }
            Record::Unknown => {}
        }
    }
    for (i, s) in segs.iter_mut().enumerate() {
        // Written as they close; a robot's own order is by start time (a
        // zero-length segment before the one that follows it at once).
        s.sort_by(|a, b| a.t0.total_cmp(&b.t0).then(a.t1.total_cmp(&b.t1)));
        check_robot(i, s, &header)?;
    }
    events.sort_by(|a, b| a.t.total_cmp(&b.t));
    food.sort_by(|a, b| a.t_spawn.total_cmp(&b.t_spawn));
    theta_changes.sort_by(|a, b| a.0.total_cmp(&b.0));

    let (ledger, ledger_source) = match &header.ledger {
        Some(l) => (l.clone(), "trace header".to_string()),
        None => {
            let l = fallback_ledger();
            (l.params, l.source)
        }
    };
    let version2 = header.version >= 2;
    if version2 {
        if let Some(s) = segs.iter().flatten().find(|s| s.heading.is_none()) {
            return Err(format!(
                "robot {}: a segment without a heading (t0 = {}) in a version-2 trace",
                s.robot, s.t0
            ));
        }
    }
    let robots = pack_robots(&segs, &header, version2, &exponents, &theta0);
    let food_level = food_level(&segs, &events, &ledger, header.duration);
    // RTSM's m is rebuilt from the reports, which only version 2 writes.
    let rtsm_m = (header.policy == "rtsm" && header.version >= 2).then(|| {
        let (t, value) = collapse(&m_steps)
            .into_iter()
            .unzip::<_, _, Vec<_>, Vec<_>>();
        Steps {
            t: deltas(&t),
            value,
        }
    });
    Ok(Replay {
        format: 1,
        source,
        trace_version: header.version,
        ledger,
        ledger_source,
        headings: if version2 { "trace" } else { "velocity" },
        states: State::ALL.iter().map(|s| s.name()).collect(),
        units: Units {
            time: 1.0 / US,
            length: 1.0 / LENGTH_UNIT,
            angle: 1.0 / ANGLE_UNIT,
            food: 1.0 / F_UNIT,
        },
        robots,
        events: pack_events(&events),
        food: Food {
            x: food.iter().map(|f| length(f.p[0])).collect(),
            y: food.iter().map(|f| length(f.p[1])).collect(),
            t_spawn: food.iter().map(|f| us(f.t_spawn)).collect(),
            t_taken: food.iter().map(|f| f.t_taken.map_or(-1, us)).collect(),
        },
        food_level,
        rtsm_m,
        theta_changes: ThetaChanges {
            t: theta_changes.iter().map(|c| us(c.0)).collect(),
            robot: theta_changes.iter().map(|c| c.1).collect(),
            theta: theta_changes.iter().map(|c| c.2).collect(),
        },
        summary,
        header,
    })
}

/// A step function's last value at each instant, in microseconds.
fn collapse(steps: &[(f64, u64)]) -> Vec<(i64, u64)> {
    let mut out: Vec<(i64, u64)> = Vec::new();
    for &(t, v) in steps {
        match out.last_mut() {
            Some(last) if last.0 == us(t) => last.1 = v,
            _ => out.push((us(t), v)),
        }
    }
    out
}

fn check_header(h: &Header) -> Result<(), String> {
    let positive = [
        ("arena_side", h.arena_side),
        ("robot_radius", h.robot_radius),
        ("nest_radius", h.nest_radius),
        ("duration", h.duration),
    ];
    for (name, v) in positive {
        if !(v.is_finite() && v > 0.0) {
            return Err(format!("header {name} = {v}: must be a positive number"));
        }
    }
    if h.n_robots == 0 {
        return Err("header n_robots = 0: a trace has robots".into());
    }
    Ok(())
}

fn at(s: &Segment, t: f64) -> [f64; 2] {
    [s.p0[0] + s.v[0] * (t - s.t0), s.p0[1] + s.v[1] * (t - s.t0)]
}

fn check_robot(i: usize, segs: &[Segment], h: &Header) -> Result<(), String> {
    let (Some(first), Some(last)) = (segs.first(), segs.last()) else {
        return Err(format!("robot {i} has no segment"));
    };
    if first.t0.abs() > JOIN_TOL_S || (last.t1 - h.duration).abs() > JOIN_TOL_S {
        return Err(format!(
            "robot {i}'s segments cover [{}, {}], not the mission [0, {}] (truncated?)",
            first.t0, last.t1, h.duration
        ));
    }
    for (k, s) in segs.iter().enumerate() {
        if s.t1 < s.t0 {
            return Err(format!(
                "robot {i}: a segment runs backwards at t = {}",
                s.t0
            ));
        }
        if k > 0 {
            let prev = &segs[k - 1];
            let end = at(prev, prev.t1);
            let jump = (end[0] - s.p0[0]).hypot(end[1] - s.p0[1]);
            if (s.t0 - prev.t1).abs() > JOIN_TOL_S || jump > JOIN_TOL_M {
                return Err(format!(
                    "robot {i}: segments do not join at t = {} (gap or jump)",
                    s.t0
                ));
            }
        }
    }
    Ok(())
}

/// The heading of each segment at its start and its turn rate: the trace's
/// own (version 2), or (version 1) the direction of motion, held while the
/// robot stands (before its first move, the heading it first moves with).
fn headings(segs: &[Segment], version2: bool) -> Vec<(f64, f64)> {
    if version2 {
        return segs
            .iter()
            .map(|s| (s.heading.unwrap_or(0.0), s.omega.unwrap_or(0.0)))
            .collect();
    }
    let moving = |s: &Segment| s.v != [0.0, 0.0];
    let mut held = segs
        .iter()
        .find(|s| moving(s))
        .map_or(0.0, |s| s.v[1].atan2(s.v[0]));
    segs.iter()
        .map(|s| {
            if moving(s) {
                held = s.v[1].atan2(s.v[0]);
            }
            (held, 0.0)
        })
        .collect()
}

fn pack_robots(
    segs: &[Vec<Segment>],
    h: &Header,
    version2: bool,
    exponents: &[Option<u32>],
    theta0: &[Option<f64>],
) -> Robots {
    let rows: usize = segs.iter().map(|s| s.len() + 1).sum();
    let mut offset = Vec::with_capacity(segs.len() + 1);
    let (mut t, mut x, mut y) = (
        Vec::with_capacity(rows),
        Vec::with_capacity(rows),
        Vec::with_capacity(rows),
    );
    let (mut heading, mut omega, mut state) = (
        Vec::with_capacity(rows),
        Vec::with_capacity(rows),
        Vec::with_capacity(rows),
    );
    for robot in segs {
        offset.push(t.len());
        let turns = headings(robot, version2);
        for (s, &(h0, w)) in robot.iter().zip(&turns) {
            t.push(us(s.t0));
            x.push(length(s.p0[0]));
            y.push(length(s.p0[1]));
            heading.push(angle(h0));
            omega.push(angle(w));
            state.push(s.state.index() as u8);
        }
        // The closing row: where and how the robot ends.
        let last = robot.last().expect("checked: every robot has segments");
        let (h0, w) = *turns.last().expect("as many as segments");
        let end = at(last, h.duration);
        t.push(us(h.duration));
        x.push(length(end[0]));
        y.push(length(end[1]));
        heading.push(angle(h0 + w * (h.duration - last.t0)));
        omega.push(0);
        state.push(last.state.index() as u8);
    }
    offset.push(t.len());
    Robots {
        offset,
        t: deltas(&t),
        x: deltas(&x),
        y: deltas(&y),
        heading: deltas(&heading),
        omega,
        state,
        n: exponents.iter().copied().collect(),
        theta0: theta0.iter().copied().collect(),
    }
}

const EVENT_KINDS: [(EventKind, &str); 7] = [
    (EventKind::Avoid, "avoid"),
    (EventKind::Grab, "grab"),
    (EventKind::Lost, "lost"),
    (EventKind::Deposit, "deposit"),
    (EventKind::Decision, "decision"),
    (EventKind::Timeout, "timeout"),
    (EventKind::Window, "window"),
];

fn pack_events(events: &[EventRecord]) -> Events {
    let kind_index = |k: EventKind| {
        EVENT_KINDS
            .iter()
            .position(|(e, _)| *e == k)
            .expect("every kind listed") as u8
    };
    let t: Vec<i64> = events.iter().map(|e| us(e.t)).collect();
    Events {
        kinds: EVENT_KINDS.iter().map(|(_, name)| *name).collect(),
        t: deltas(&t),
        kind: events.iter().map(|e| kind_index(e.kind)).collect(),
        robot: events
            .iter()
            .map(|e| e.robot.map_or(-1, |r| r as i64))
            .collect(),
        other: events
            .iter()
            .map(|e| e.other.map_or(-1, |o| o as i64))
            .collect(),
    }
}

/// F(t)'s breakpoints from the segments and events alone: docs/model.md
/// section 7's identity, E(t) = E(0) + food_energy deposits - avoidance_cost
/// avoidances - robot cost x active robot-seconds - swarm cost x t, where a
/// robot is active when it is not in Wait (as `trace_check` rebuilds it).
fn food_level(
    segs: &[Vec<Segment>],
    events: &[EventRecord],
    l: &LedgerParams,
    duration: f64,
) -> FoodLevel {
    // Everything that changes F's value or slope, as (time, active change, energy jump).
    let mut changes: Vec<(f64, i64, f64)> = Vec::new();
    for s in segs.iter().flatten() {
        if s.state != State::Wait && s.t1 > s.t0 {
            changes.push((s.t0, 1, 0.0));
            changes.push((s.t1, -1, 0.0));
        }
    }
    for e in events {
        match e.kind {
            EventKind::Avoid => changes.push((e.t, 0, -l.avoidance_cost)),
            EventKind::Deposit => changes.push((e.t, 0, l.food_energy)),
            _ => {}
        }
    }
    changes.sort_by(|a, b| a.0.total_cmp(&b.0));
    let robot_rate = l.robot_cost_per_step / l.control_period;
    let swarm_rate = l.swarm_cost_per_step / l.control_period;
    let e0 = l.initial_food * l.food_energy;
    let (mut active, mut active_time, mut jumps, mut last_t) = (0i64, 0.0, 0.0, 0.0);
    let mut out = FoodLevel {
        t: Vec::new(),
        f: Vec::new(),
        active: Vec::new(),
    };
    let mut k = 0;
    let mut t = 0.0;
    loop {
        // Every change at `t` applied, F and the active count after them
        // are a breakpoint unless nothing but the slope's bookkeeping moved
        // (a robot leaving one active state for another).
        active_time += active as f64 * (t - last_t);
        last_t = t;
        let before = active;
        let mut jumped = false;
        while k < changes.len() && changes[k].0 <= t {
            active += changes[k].1;
            jumps += changes[k].2;
            jumped |= changes[k].2 != 0.0;
            k += 1;
        }
        if t == 0.0 || jumped || active != before {
            let f = (e0 + jumps - robot_rate * active_time - swarm_rate * t) / l.food_energy;
            out.t.push(us(t));
            out.f.push((f * F_UNIT).round() as i64);
            out.active.push(active.max(0) as u32);
        }
        match changes.get(k) {
            Some(c) if c.0 <= duration => t = c.0,
            _ => break,
        }
    }
    out.t = deltas(&out.t);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper_ledger() -> Ledger {
        Ledger {
            params: LedgerParams {
                control_period: 0.1,
                food_energy: 1500.0,
                initial_food: 5.0,
                desired_food: 20.0,
                buffer_food: 21.0,
                robot_cost_per_step: 1.0,
                swarm_cost_per_step: 5.0,
                avoidance_cost: 10.0,
            },
            source: "test".into(),
        }
    }

    fn parse(lines: &[&str]) -> Vec<Record> {
        kernel::trace::parse(&lines.join("\n")).unwrap()
    }

    const HEADER_V1: &str = r#"{"type":"header","version":1,"arena_side":4.0,"robot_radius":0.085,"robot_speed":0.1,"nest_center":[2.0,2.0],"nest_radius":0.75,"food_radius":0.05,"n_robots":1,"duration":20.0,"seed":1,"policy":"frtm","config_hash":"x"}"#;
    const SUMMARY: &str = r#"{"type":"summary","V_f":1.0,"E_e":0.0,"m_v":0.0,"food_delivered":0,"avoidances":0,"events":1,"final_F":4.0}"#;

    fn sum(deltas: &[i64]) -> Vec<i64> {
        deltas
            .iter()
            .scan(0, |acc, d| {
                *acc += d;
                Some(*acc)
            })
            .collect()
    }

    #[test]
    fn version_1_headings_follow_the_velocity_and_hold_while_standing() {
        let recs = parse(&[
            HEADER_V1,
            r#"{"type":"segment","robot":0,"t0":0.0,"t1":5.0,"p0":[2.0,2.0],"v":[0.0,0.0],"state":"wait"}"#,
            r#"{"type":"segment","robot":0,"t0":5.0,"t1":10.0,"p0":[2.0,2.0],"v":[0.0,0.1],"state":"search"}"#,
            r#"{"type":"segment","robot":0,"t0":10.0,"t1":12.0,"p0":[2.0,2.5],"v":[0.0,0.0],"state":"search"}"#,
            r#"{"type":"segment","robot":0,"t0":12.0,"t1":20.0,"p0":[2.0,2.5],"v":[-0.1,0.0],"state":"return"}"#,
            SUMMARY,
        ]);
        let r = build(&recs, "t".into(), paper_ledger).unwrap();
        assert_eq!(r.headings, "velocity");
        assert_eq!(r.ledger_source, "test");
        let h = sum(&r.robots.heading);
        let q = angle(std::f64::consts::FRAC_PI_2);
        // Standing at first: the heading it first moves with; standing later: held.
        assert_eq!(
            h,
            vec![
                q,
                q,
                q,
                angle(std::f64::consts::PI),
                angle(std::f64::consts::PI)
            ]
        );
        assert_eq!(
            sum(&r.robots.t),
            vec![0, 5_000_000, 10_000_000, 12_000_000, 20_000_000]
        );
        // The closing row is where the last segment ends: 2.5 - 0.1 x 8 = 1.2 m.
        assert_eq!(sum(&r.robots.x).last(), Some(&length(1.2)));
        assert!(r.robots.n.is_none() && r.rtsm_m.is_none());
    }

    #[test]
    fn version_2_rotations_keep_their_turn_rate() {
        let header = HEADER_V1.replace(r#""version":1"#, r#""version":2"#).replace(
            r#""config_hash":"x"}"#,
            r#""config_hash":"x","ledger":{"control_period":0.1,"food_energy":1500.0,"initial_food":5.0,"desired_food":20.0,"buffer_food":21.0,"robot_cost_per_step":1.0,"swarm_cost_per_step":5.0,"avoidance_cost":10.0},"turn_rate":1.43}"#,
        );
        let recs = parse(&[
            &header,
            r#"{"type":"robot","robot":0,"n":3,"theta":4.5}"#,
            r#"{"type":"segment","robot":0,"t0":0.0,"t1":10.0,"p0":[2.0,2.0],"v":[0.0,0.0],"state":"wait","heading":0.0,"omega":0.0}"#,
            r#"{"type":"segment","robot":0,"t0":10.0,"t1":12.0,"p0":[2.0,2.0],"v":[0.0,0.0],"state":"search","heading":0.0,"omega":1.43}"#,
            r#"{"type":"segment","robot":0,"t0":12.0,"t1":20.0,"p0":[2.0,2.0],"v":[-0.0413,0.0909],"state":"search","heading":2.86,"omega":0.0}"#,
            r#"{"type":"theta","t":15.0,"robot":0,"theta":5.5}"#,
            SUMMARY,
        ]);
        let r = build(&recs, "t".into(), || {
            unreachable!("no header ledger needed")
        })
        .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(r.headings, "trace");
        assert_eq!(r.robots.omega, vec![0, angle(1.43), 0, 0]);
        let h = sum(&r.robots.heading);
        assert_eq!(&h[..3], &[0, 0, angle(2.86)]);
        assert_eq!(r.robots.n, Some(vec![3]));
        assert_eq!(r.robots.theta0, Some(vec![4.5]));
        assert_eq!(r.theta_changes.theta, vec![5.5]);
    }

    #[test]
    fn bad_traces_are_refused_naming_the_problem() {
        let seg = r#"{"type":"segment","robot":0,"t0":0.0,"t1":20.0,"p0":[2.0,2.0],"v":[0.0,0.0],"state":"wait"}"#;
        let err = |lines: &[&str]| {
            build(&parse(lines), "t".into(), paper_ledger)
                .err()
                .unwrap()
        };
        assert!(err(&[seg, SUMMARY]).contains("not a header"));
        assert!(err(&[HEADER_V1, seg]).contains("truncated"));
        let short = seg.replace(r#""t1":20.0"#, r#""t1":19.0"#);
        assert!(err(&[HEADER_V1, &short, SUMMARY]).contains("robot 0's segments cover"));
        let v9 = HEADER_V1.replace(r#""version":1"#, r#""version":9"#);
        assert!(err(&[&v9, seg, SUMMARY]).contains("version 9"));
        let stranger = seg.replace(r#""robot":0"#, r#""robot":4"#);
        assert!(err(&[HEADER_V1, seg, &stranger, SUMMARY]).contains("robot 4"));
        let jump = [
            r#"{"type":"segment","robot":0,"t0":0.0,"t1":5.0,"p0":[2.0,2.0],"v":[0.0,0.0],"state":"wait"}"#,
            r#"{"type":"segment","robot":0,"t0":5.0,"t1":20.0,"p0":[2.5,2.0],"v":[0.0,0.0],"state":"search"}"#,
        ];
        assert!(err(&[HEADER_V1, jump[0], jump[1], SUMMARY]).contains("do not join"));
    }

    #[test]
    fn food_level_follows_the_ledger_identity() {
        // One robot out for [5, 20]: F falls at (10 + 50) / 1500 per second
        // from then on, 50 / 1500 before; one avoidance at 8, one deposit at 15.
        let recs = parse(&[
            HEADER_V1,
            r#"{"type":"segment","robot":0,"t0":0.0,"t1":5.0,"p0":[2.0,2.0],"v":[0.0,0.0],"state":"wait"}"#,
            r#"{"type":"segment","robot":0,"t0":5.0,"t1":20.0,"p0":[2.0,2.0],"v":[0.0,0.0],"state":"search"}"#,
            r#"{"type":"event","t":8.0,"kind":"avoid","robot":0,"other":null}"#,
            r#"{"type":"event","t":15.0,"kind":"deposit","robot":0,"other":null}"#,
            SUMMARY,
        ]);
        let r = build(&recs, "t".into(), paper_ledger).unwrap();
        let fl = &r.food_level;
        assert_eq!(
            sum(&fl.t),
            vec![0, 5_000_000, 8_000_000, 15_000_000, 20_000_000]
        );
        assert_eq!(fl.active, vec![0, 1, 1, 1, 0]);
        let f = |k: usize| fl.f[k] as f64 / F_UNIT;
        let at5 = 5.0 - 50.0 * 5.0 / 1500.0;
        assert!((f(1) - at5).abs() < 1e-9);
        let at8 = at5 - 60.0 * 3.0 / 1500.0 - 10.0 / 1500.0;
        assert!((f(2) - at8).abs() < 1e-9);
        let at15 = at8 - 60.0 * 7.0 / 1500.0 + 1.0;
        assert!((f(3) - at15).abs() < 1e-9);
    }
}
