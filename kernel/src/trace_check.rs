//! The properties every trace must satisfy, re-derived from the trace alone
//! (plus the config it names by hash). The kernel's tests run every trace
//! through [`check`]; `analysis check` exposes it to anyone holding a trace.
//!
//! Checked: a header first and a summary last, matching the config; each
//! robot's segments contiguous, continuous and covering `[0, duration]`;
//! bodies never closer than 2r (exact minimum of each pair's relative linear
//! motion over every overlapping pair of segments, not sampled); every body
//! inside the walls; event times non-decreasing; state changes only along
//! Fig. 1's arrows, and Wait left only after more than T1; waiting and
//! depositing robots still and inside the nest; grabs within touching reach;
//! no robot leaving Wait while S <= 0 or F is above the buffer;
//! the summary's counts, the ledger identity and V_f recomputed from
//! segments and events; a bounded number of events per simulated second.

use crate::config::Config;
use crate::geometry::Vec2;
use crate::trace::{EventKind, EventRecord, FoodRecord, Header, Record, Segment, Summary};
use crate::world::State;

/// Tolerances and bounds of the check.
#[derive(Clone, Copy, Debug)]
pub struct Limits {
    /// Absolute length tolerance (m) for distances, walls, nest, continuity.
    pub length_tol: f64,
    /// Relative tolerance of the ledger identity and of V_f.
    pub ledger_rel_tol: f64,
    /// Upper bound on events per robot per simulated second.
    pub events_per_robot_second: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            length_tol: 1e-9,
            ledger_rel_tol: 1e-9,
            events_per_robot_second: 10.0,
        }
    }
}

/// What was measured while checking.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Stats {
    pub segments: usize,
    pub events: usize,
    pub pairs_checked: u64,
    /// Smallest centre-to-centre distance between two robots over the run.
    pub min_pair_distance: f64,
    /// |trace ledger - summary final energy| / scale.
    pub ledger_rel_error: f64,
    pub v_f_recomputed: f64,
}

/// Checks `records` against `cfg`; all violations are returned, not just the first.
pub fn check(records: &[Record], cfg: &Config, limits: Limits) -> Result<Stats, Vec<String>> {
    let mut errs = Vec::new();
    let mut stats = Stats {
        min_pair_distance: f64::INFINITY,
        ..Stats::default()
    };
    let header = match records.first() {
        Some(Record::Header(h)) => (**h).clone(),
        _ => return Err(vec!["first record is not a header".into()]),
    };
    let summary = match records.last() {
        Some(Record::Summary(s)) => s.clone(),
        _ => return Err(vec!["last record is not a summary".into()]),
    };
    check_header(&header, cfg, &mut errs);
    let n = header.n_robots;
    let mut segs: Vec<Vec<Segment>> = vec![Vec::new(); n];
    let mut events: Vec<EventRecord> = Vec::new();
    let mut food: Vec<FoodRecord> = Vec::new();
    for r in &records[1..records.len() - 1] {
        match r {
            Record::Segment(s) if s.robot < n => segs[s.robot].push(s.clone()),
            Record::Segment(s) => errs.push(format!("segment of unknown robot {}", s.robot)),
            Record::Event(e) => events.push(e.clone()),
            Record::Food(f) => food.push(f.clone()),
            Record::Header(_) | Record::Summary(_) => {
                errs.push("header or summary in the middle of the trace".into())
            }
            Record::Robot(_) | Record::Theta(_) | Record::Report(_) | Record::Unknown => {}
        }
    }
    stats.segments = segs.iter().map(Vec::len).sum();
    stats.events = events.len();

    for (i, s) in segs.iter().enumerate() {
        check_robot(i, s, &header, cfg, limits, &mut errs);
    }
    for w in events.windows(2) {
        if w[1].t < w[0].t {
            errs.push(format!("event times decrease: {} then {}", w[0].t, w[1].t));
        }
    }
    check_pairs(&segs, &header, limits, &mut stats, &mut errs);
    check_grabs(&events, &food, &segs, &header, limits, &mut errs);
    check_ledger(&segs, &events, &summary, cfg, limits, &mut stats, &mut errs);
    let bound = limits.events_per_robot_second * n as f64 * header.duration;
    if summary.events as f64 > bound {
        errs.push(format!(
            "{} events exceed the bound {bound} ({} per robot per second)",
            summary.events, limits.events_per_robot_second
        ));
    }
    if errs.is_empty() {
        Ok(stats)
    } else {
        Err(errs)
    }
}

fn check_header(h: &Header, cfg: &Config, errs: &mut Vec<String>) {
    if !crate::trace::READABLE_VERSIONS.contains(&h.version) {
        errs.push(format!(
            "trace version {} is not one of {:?}",
            h.version,
            crate::trace::READABLE_VERSIONS
        ));
    }
    if h.config_hash != cfg.hash() {
        errs.push("header config_hash does not match the config".into());
    }
    if h.n_robots != cfg.n_robots || h.duration != cfg.duration() {
        errs.push("header n_robots or duration does not match the config".into());
    }
}

fn at(s: &Segment, t: f64) -> Vec2 {
    Vec2::from(s.p0) + Vec2::from(s.v) * (t - s.t0)
}

fn check_robot(
    i: usize,
    segs: &[Segment],
    h: &Header,
    cfg: &Config,
    lim: Limits,
    errs: &mut Vec<String>,
) {
    let tol = lim.length_tol;
    let Some(first) = segs.first() else {
        errs.push(format!("robot {i} has no segment"));
        return;
    };
    if first.t0 != 0.0 || first.state != State::Wait {
        errs.push(format!("robot {i} does not start waiting at t = 0"));
    }
    if segs.last().map(|s| s.t1) != Some(h.duration) {
        errs.push(format!("robot {i}'s segments do not reach the mission end"));
    }
    let c = Vec2::from(h.nest_center);
    let lo = h.robot_radius - tol;
    let hi = h.arena_side - h.robot_radius + tol;
    let t1 = cfg.tick_time(cfg.t1_steps);
    let mut wait_since = 0.0;
    for (k, s) in segs.iter().enumerate() {
        if s.t1 < s.t0 {
            errs.push(format!("robot {i} segment {k} runs backwards in time"));
        }
        let speed = Vec2::from(s.v).norm();
        if speed > h.robot_speed * (1.0 + 1e-12) {
            errs.push(format!("robot {i} segment {k} faster than the robot speed"));
        }
        for p in [at(s, s.t0), at(s, s.t1)] {
            if p.x < lo || p.x > hi || p.y < lo || p.y > hi {
                errs.push(format!(
                    "robot {i} outside the walls at [{}, {}] in t = [{}, {}]",
                    p.x, p.y, s.t0, s.t1
                ));
            }
        }
        if matches!(s.state, State::Wait | State::Deposit) {
            let off = (Vec2::from(s.p0) - c).norm() - h.nest_radius;
            if speed != 0.0 || off > tol {
                errs.push(format!(
                    "robot {i} in {} at t = {} is moving or outside the nest",
                    s.state.name(),
                    s.t0
                ));
            }
        }
        check_rotation(i, k, s, h, cfg, errs);
        if let Some(prev) = k.checked_sub(1).map(|j| &segs[j]) {
            check_heading_continuity(i, prev, s, h, cfg, errs);
            if s.t0 != prev.t1 {
                errs.push(format!(
                    "robot {i}: gap between segments at t = {}",
                    prev.t1
                ));
            }
            if (at(prev, prev.t1) - Vec2::from(s.p0)).norm() > tol {
                errs.push(format!("robot {i} jumps at t = {}", s.t0));
            }
            if prev.state != s.state {
                if !prev.state.may_become(s.state) {
                    errs.push(format!(
                        "robot {i}: {} -> {} at t = {} is not an arrow of Fig. 1",
                        prev.state.name(),
                        s.state.name(),
                        s.t0
                    ));
                }
                if s.state == State::Wait {
                    wait_since = s.t0;
                }
                if prev.state == State::Wait && s.t0 - wait_since <= t1 {
                    errs.push(format!(
                        "robot {i} left Wait at t = {} after only {} s (T1 = {t1})",
                        s.t0,
                        s.t0 - wait_since
                    ));
                }
            }
        }
    }
}

/// A rotating robot (trace v2) stands still and turns no faster than the
/// wheels allow, omega = 2 v / wheel_axis (the header's `turn_rate`).
fn check_rotation(
    i: usize,
    k: usize,
    s: &Segment,
    h: &Header,
    cfg: &Config,
    errs: &mut Vec<String>,
) {
    let Some(omega) = s.omega.filter(|w| *w != 0.0) else {
        return;
    };
    if Vec2::from(s.v).norm() != 0.0 {
        errs.push(format!(
            "robot {i} segment {k} rotates (omega = {omega}) while translating at t = {}",
            s.t0
        ));
    }
    let rate = h.turn_rate.unwrap_or(cfg.turn_rate());
    if omega.abs() > rate * (1.0 + 1e-9) {
        errs.push(format!(
            "robot {i} segment {k} turns at {omega} rad/s, above the turn rate {rate}"
        ));
    }
}

/// Headings (trace v2) are continuous across an in-place rotation's start
/// and end (of a rotation that lasts); elsewhere a heading may change between two segments only by
/// one control step of proportional steering (a chord of the arc, at most
/// `turn_rate x control_period`, plus the last bearing below which the
/// robot aims straight at its goal), or at once where turns are instant.
fn check_heading_continuity(
    i: usize,
    prev: &Segment,
    s: &Segment,
    h: &Header,
    cfg: &Config,
    errs: &mut Vec<String>,
) {
    let (Some(before), Some(after)) = (prev.heading_at(prev.t1), s.heading) else {
        return;
    };
    let rate = h.turn_rate.unwrap_or(cfg.turn_rate());
    if !rate.is_finite() {
        return;
    }
    let jump = crate::heading::wrap(after - before).abs();
    // A rotation abandoned at the instant it began (zero length) turned nothing.
    let turns = |x: &Segment| x.omega.unwrap_or(0.0) != 0.0 && x.t1 > x.t0;
    let rotating = turns(prev) || turns(s);
    let allowed = if rotating {
        1e-9
    } else {
        // One chord's turn, then at most the last bearing below which the
        // robot aims straight at its goal (`controller::STEER_DONE`).
        rate * cfg.control_period * (1.0 + 1e-9) + crate::controller::STEER_DONE + 1e-9
    };
    if jump > allowed {
        errs.push(format!(
            "robot {i}'s heading jumps by {jump} rad at t = {} (allowed {allowed})",
            s.t0
        ));
    }
}

/// Minimum over `[a, b]` of `|d0 + dv (t - a)|`.
fn min_distance(d0: Vec2, dv: Vec2, span: f64) -> f64 {
    let vv = dv.norm_squared();
    let tau = if vv > 0.0 {
        (-d0.dot(&dv) / vv).clamp(0.0, span)
    } else {
        0.0
    };
    (d0 + dv * tau).norm()
}

fn check_pairs(
    segs: &[Vec<Segment>],
    h: &Header,
    lim: Limits,
    stats: &mut Stats,
    errs: &mut Vec<String>,
) {
    let floor = 2.0 * h.robot_radius - lim.length_tol;
    for i in 0..segs.len() {
        for j in i + 1..segs.len() {
            let (a, b) = (&segs[i], &segs[j]);
            let (mut x, mut y) = (0, 0);
            while x < a.len() && y < b.len() {
                let (sa, sb) = (&a[x], &b[y]);
                let t0 = sa.t0.max(sb.t0);
                let t1 = sa.t1.min(sb.t1);
                if t1 >= t0 {
                    stats.pairs_checked += 1;
                    let d0 = at(sa, t0) - at(sb, t0);
                    let dv = Vec2::from(sa.v) - Vec2::from(sb.v);
                    let d = min_distance(d0, dv, t1 - t0);
                    stats.min_pair_distance = stats.min_pair_distance.min(d);
                    if d < floor {
                        errs.push(format!(
                            "robots {i} and {j} {d} m apart (< 2r) in t = [{t0}, {t1}]"
                        ));
                    }
                }
                if sa.t1 <= sb.t1 {
                    x += 1;
                } else {
                    y += 1;
                }
            }
        }
    }
}

/// The state robot `i` is in at time `t` (the last segment starting at or before it).
fn segment_at(segs: &[Segment], t: f64) -> Option<&Segment> {
    let k = segs.partition_point(|s| s.t0 <= t);
    k.checked_sub(1).map(|k| &segs[k])
}

fn check_grabs(
    events: &[EventRecord],
    food: &[FoodRecord],
    segs: &[Vec<Segment>],
    h: &Header,
    lim: Limits,
    errs: &mut Vec<String>,
) {
    // A sampled controller acts on a cue at a tick up to `TICK_SLACK`
    // periods before the cue's span starts (a time that close to a tick is
    // that tick), so a grab may come that much driving short of touching.
    let early = h.ledger.as_ref().map_or(0.0, |l| {
        h.robot_speed * crate::sim::TICK_SLACK * l.control_period
    });
    let touch = h.robot_radius + h.food_radius + lim.length_tol + early;
    let c = Vec2::from(h.nest_center);
    for f in food {
        if (Vec2::from(f.p) - c).norm() <= h.nest_radius + h.food_radius {
            errs.push(format!("item {} lies in the nest", f.id));
        }
    }
    for e in events.iter().filter(|e| e.kind == EventKind::Grab) {
        let (Some(i), Some(id)) = (e.robot, e.other) else {
            errs.push(format!("grab at t = {} without robot or item", e.t));
            continue;
        };
        let Some(f) = food.iter().find(|f| f.id == id) else {
            errs.push(format!("grab of unrecorded item {id}"));
            continue;
        };
        if f.t_taken != Some(e.t) || f.robot != Some(i) {
            errs.push(format!("item {id}'s record disagrees with its grab"));
        }
        if let Some(s) = segs.get(i).and_then(|s| segment_at(s, e.t)) {
            if (at(s, e.t) - Vec2::from(f.p)).norm() > touch {
                errs.push(format!(
                    "robot {i} grabbed item {id} from afar at t = {}",
                    e.t
                ));
            }
        }
    }
}

fn check_ledger(
    segs: &[Vec<Segment>],
    events: &[EventRecord],
    summary: &Summary,
    cfg: &Config,
    lim: Limits,
    stats: &mut Stats,
    errs: &mut Vec<String>,
) {
    let count = |k: EventKind| events.iter().filter(|e| e.kind == k).count() as u64;
    let avoids = count(EventKind::Avoid);
    let deposits = count(EventKind::Deposit);
    if avoids != summary.avoidances {
        errs.push(format!(
            "summary avoidances {} but {avoids} avoid events",
            summary.avoidances
        ));
    }
    if deposits != summary.food_delivered {
        errs.push(format!(
            "summary food_delivered {} but {deposits} deposit events",
            summary.food_delivered
        ));
    }
    let robot_rate = cfg.robot_cost_per_step / cfg.control_period;
    let swarm_rate = cfg.swarm_cost_per_step / cfg.control_period;
    let e0 = cfg.initial_food * cfg.food_energy;
    // Changes in the number of active robots, as (time, +1/-1).
    let mut changes: Vec<(f64, f64)> = Vec::new();
    for s in segs.iter().flatten() {
        if s.state != State::Wait && s.t1 > s.t0 {
            changes.push((s.t0, 1.0));
            changes.push((s.t1, -1.0));
        }
    }
    changes.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut jumps: Vec<(f64, f64)> = events
        .iter()
        .filter_map(|e| match e.kind {
            EventKind::Avoid => Some((e.t, -cfg.avoidance_cost)),
            EventKind::Deposit => Some((e.t, cfg.food_energy)),
            _ => None,
        })
        .collect();
    jumps.sort_by(|a, b| a.0.total_cmp(&b.0));

    // Sweep the ticks, accruing active robot-time and jumps (right-continuous).
    let (mut ci, mut ji) = (0, 0);
    let (mut active, mut active_time, mut last_t, mut jump_sum) = (0.0, 0.0, 0.0, 0.0);
    let mut deviation = 0.0;
    let mut energy_at = |t: f64, ci: &mut usize, ji: &mut usize| {
        while *ci < changes.len() && changes[*ci].0 <= t {
            active_time += active * (changes[*ci].0 - last_t);
            last_t = changes[*ci].0;
            active += changes[*ci].1;
            *ci += 1;
        }
        active_time += active * (t - last_t);
        last_t = t;
        while *ji < jumps.len() && jumps[*ji].0 <= t {
            jump_sum += jumps[*ji].1;
            *ji += 1;
        }
        e0 + jump_sum - robot_rate * active_time - swarm_rate * t
    };
    // Decisions, in time order, are checked against F at their instant (as
    // the tick began, for a sampled controller): a robot may only leave when S = F_d - F > 0 (eqs. 6, 8) and F is not
    // above the buffer.
    let mut decisions = events
        .iter()
        .filter(|e| e.kind == EventKind::Decision)
        .map(|e| e.t)
        .peekable();
    for k in 1..=cfg.mission_steps {
        let tk = cfg.tick_time(k);
        while let Some(&td) = decisions.peek() {
            if td > tk {
                break;
            }
            let mut e = energy_at(td, &mut ci, &mut ji);
            if cfg.sampled_control {
                // A sampled controller reads F as the tick began: the
                // left limit, before the tick's own deliveries and avoidances.
                e -= jumps[..ji]
                    .iter()
                    .rev()
                    .take_while(|j| j.0 == td)
                    .map(|j| j.1)
                    .sum::<f64>();
            }
            let f = e / cfg.food_energy;
            if f >= cfg.desired_food + 1e-9 || f > cfg.buffer_food + 1e-9 {
                errs.push(format!(
                    "a robot left Wait at t = {td} with F = {f} (S <= 0 or above the buffer)"
                ));
            }
            decisions.next();
        }
        let f = energy_at(tk, &mut ci, &mut ji) / cfg.food_energy;
        deviation += (cfg.desired_food - f).abs();
    }
    let end = energy_at(cfg.duration(), &mut ci, &mut ji);
    let scale = end.abs().max(cfg.food_energy);
    let rel = (end - summary.final_f * cfg.food_energy).abs() / scale;
    stats.ledger_rel_error = rel;
    if rel > lim.ledger_rel_tol {
        errs.push(format!(
            "ledger identity fails: trace gives {end}, summary final_F x energy = {} (rel {rel:e})",
            summary.final_f * cfg.food_energy
        ));
    }
    let v_f = deviation / cfg.mission_steps as f64;
    stats.v_f_recomputed = v_f;
    if (v_f - summary.v_f).abs() > lim.ledger_rel_tol * v_f.abs().max(1.0) {
        errs.push(format!(
            "V_f recomputed from the trace is {v_f}, summary says {}",
            summary.v_f
        ));
    }
    let m_v = avoids as f64 / cfg.n_robots as f64;
    if m_v != summary.m_v {
        errs.push(format!(
            "m_v is {m_v} from events, summary says {}",
            summary.m_v
        ));
    }
    let collected = deposits as f64 * cfg.food_energy;
    let e_e = if collected > 0.0 {
        end / collected
    } else {
        0.0
    };
    if (e_e - summary.e_e).abs() > lim.ledger_rel_tol * e_e.abs().max(1.0) {
        errs.push(format!(
            "E_e recomputed is {e_e}, summary says {}",
            summary.e_e
        ));
    }
}
