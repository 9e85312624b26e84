//! The trace: a run written as JSON Lines, one record a line, `"type"` first
//! (design.md section 6; a public interface). The kernel writes version 2:
//! version 1's records plus each segment's heading and in-place rotation,
//! the ledger's parameters in the header, and three optional records (each
//! robot's exponent n, threshold changes, reports to the nest). Version 1
//! traces still parse; records of a type this reader does not know are
//! skipped, as the contract asks.
//!
//! Records are written as they become final: a segment when its robot next
//! changes motion or state, a food record when its item is taken (the rest
//! at the end), an event when it is applied, the summary last. The same
//! types deserialize, so readers (and `trace_check`) share them.

use serde::{Deserialize, Serialize};
use std::io::{self, Write};

/// The version the kernel writes.
pub const VERSION: u32 = 2;
/// The versions readers (`parse`, `trace_check`, `analysis view`) accept.
pub const READABLE_VERSIONS: [u32; 2] = [1, 2];

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Header {
    pub version: u32,
    pub arena_side: f64,
    pub robot_radius: f64,
    pub robot_speed: f64,
    pub nest_center: [f64; 2],
    pub nest_radius: f64,
    pub food_radius: f64,
    pub n_robots: usize,
    pub duration: f64,
    pub seed: u64,
    pub policy: String,
    pub config_hash: String,
    /// Version 2: what F(t) is made of, so a reader can rebuild the ledger
    /// from the trace alone.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ledger: Option<LedgerParams>,
    /// Version 2: the in-place turning rate (rad/s); null when turns are
    /// instantaneous.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub turn_rate: Option<f64>,
    /// Version 2: the camera's range, centre to centre (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera_range: Option<f64>,
    /// Who wrote the trace (crate version, git commit, rustc, target), when
    /// the writer was given it. Build facts only: everything that decides
    /// the run is in the fields above.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub manifest: Option<BuildManifest>,
}

/// The ledger's parameters (docs/model.md section 7), copied from the
/// config into a version-2 header.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LedgerParams {
    pub control_period: f64,
    pub food_energy: f64,
    pub initial_food: f64,
    pub desired_food: f64,
    pub buffer_food: f64,
    pub robot_cost_per_step: f64,
    pub swarm_cost_per_step: f64,
    pub avoidance_cost: f64,
}

impl From<&crate::config::Config> for LedgerParams {
    fn from(c: &crate::config::Config) -> Self {
        LedgerParams {
            control_period: c.control_period,
            food_energy: c.food_energy,
            initial_food: c.initial_food,
            desired_food: c.desired_food,
            buffer_food: c.buffer_food,
            robot_cost_per_step: c.robot_cost_per_step,
            swarm_cost_per_step: c.swarm_cost_per_step,
            avoidance_cost: c.avoidance_cost,
        }
    }
}

/// The build that wrote a trace.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BuildManifest {
    pub crate_version: String,
    pub git_commit: String,
    pub rustc: String,
    pub target: String,
}

/// A piece of one robot's trajectory: position `p0 + v (t - t0)` on `[t0, t1]`,
/// and (version 2) heading `heading + omega (t - t0)`: a robot either
/// translates (`omega` = 0) or rotates in place (`v` = 0), or stands.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Segment {
    pub robot: usize,
    pub t0: f64,
    pub t1: f64,
    pub p0: [f64; 2],
    pub v: [f64; 2],
    pub state: crate::world::State,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub omega: Option<f64>,
}

impl Segment {
    /// Heading at `t` (radians, not wrapped), if the trace has headings.
    pub fn heading_at(&self, t: f64) -> Option<f64> {
        Some(self.heading? + self.omega.unwrap_or(0.0) * (t - self.t0))
    }
}

/// Version 2, one per robot after the header: what the policy gave it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotRecord {
    pub robot: usize,
    /// Response exponent n of eqs. 6 and 8.
    pub n: u32,
    /// Its own threshold at t = 0 (ARTM, FRTM); null when theta is the
    /// swarm's (RTSM's eq. 5, rebuilt from N_w and the reports).
    pub theta: Option<f64>,
}

/// Version 2: a robot's own threshold changed (ARTM at a T3 window).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThetaRecord {
    pub t: f64,
    pub robot: usize,
    pub theta: f64,
}

/// Version 2: a robot arriving in the nest reported `count` avoidances
/// (RTSM's m of eq. 5 is their sum over the current T3 window).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReportRecord {
    pub t: f64,
    pub robot: usize,
    pub count: u64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FoodRecord {
    pub id: u64,
    pub p: [f64; 2],
    pub t_spawn: f64,
    pub t_taken: Option<f64>,
    pub robot: Option<usize>,
}

/// Event kinds written to the trace.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    /// An avoidance charged to `robot`; `other` is the robot it avoided.
    Avoid,
    /// `robot` grabbed an item; `other` is the item id.
    Grab,
    /// The item `robot` was heading for was taken by another robot; `other` is the item id.
    Lost,
    /// An item's energy is credited to the nest by `robot`.
    Deposit,
    /// `robot`'s foraging decision succeeded: it leaves Wait.
    Decision,
    /// T2 elapsed: `robot` gives up searching.
    Timeout,
    /// A T3 window starts (no robot).
    Window,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EventRecord {
    pub t: f64,
    pub kind: EventKind,
    pub robot: Option<usize>,
    pub other: Option<u64>,
}

/// The run's measures, the last line of a trace and the output of `analysis run --json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Summary {
    #[serde(rename = "V_f")]
    pub v_f: f64,
    #[serde(rename = "E_e")]
    pub e_e: f64,
    pub m_v: f64,
    pub food_delivered: u64,
    pub avoidances: u64,
    pub events: u64,
    #[serde(rename = "final_F")]
    pub final_f: f64,
}

/// One trace line.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase")]
pub enum Record {
    /// Boxed: a header is large and comes once per trace.
    Header(Box<Header>),
    Segment(Segment),
    Food(FoodRecord),
    Event(EventRecord),
    Summary(Summary),
    Robot(RobotRecord),
    Theta(ThetaRecord),
    Report(ReportRecord),
    /// A record of a type this reader does not know (a later version's
    /// optional record): parsed, and ignored.
    #[serde(other)]
    Unknown,
}

/// Where the kernel sends trace records.
pub trait TraceSink {
    /// Whether records are wanted at all (lets the kernel skip building them).
    fn enabled(&self) -> bool;
    fn write(&mut self, record: &Record);
}

/// Discards everything: the fast path for runs without a trace.
pub struct NoTrace;

impl TraceSink for NoTrace {
    fn enabled(&self) -> bool {
        false
    }
    fn write(&mut self, _record: &Record) {}
}

/// Writes JSON Lines to any `Write`, keeping the first I/O error.
pub struct JsonLines<W: Write> {
    out: W,
    error: Option<io::Error>,
    manifest: Option<BuildManifest>,
}

impl<W: Write> JsonLines<W> {
    pub fn new(out: W) -> Self {
        Self {
            out,
            error: None,
            manifest: None,
        }
    }

    /// A writer that stamps the header with the build that wrote it.
    pub fn with_manifest(out: W, manifest: BuildManifest) -> Self {
        Self {
            manifest: Some(manifest),
            ..Self::new(out)
        }
    }

    /// Flushes and returns the writer, or the first error met.
    pub fn finish(mut self) -> io::Result<W> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        self.out.flush()?;
        Ok(self.out)
    }
}

impl<W: Write> TraceSink for JsonLines<W> {
    fn enabled(&self) -> bool {
        self.error.is_none()
    }

    fn write(&mut self, record: &Record) {
        if self.error.is_some() {
            return;
        }
        let stamped;
        let record = match (record, &self.manifest) {
            (Record::Header(h), Some(m)) => {
                stamped = Record::Header(Box::new(Header {
                    manifest: Some(m.clone()),
                    ..(**h).clone()
                }));
                &stamped
            }
            _ => record,
        };
        let res = serde_json::to_writer(&mut self.out, record)
            .map_err(io::Error::from)
            .and_then(|_| self.out.write_all(b"\n"));
        if let Err(e) = res {
            self.error = Some(e);
        }
    }
}

/// Parses a whole trace.
/// Parses a whole trace, version 1 or 2, dropping records of unknown types.
pub fn parse(text: &str) -> Result<Vec<Record>, String> {
    let mut out = Vec::new();
    for (i, l) in text.lines().enumerate() {
        if l.trim().is_empty() {
            continue;
        }
        match serde_json::from_str(l) {
            Ok(Record::Unknown) => {}
            Ok(r) => out.push(r),
            Err(e) => return Err(format!("trace line {}: {e}", i + 1)),
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn type_comes_first_and_roundtrips() {
        let r = Record::Event(EventRecord {
            t: 1.5,
            kind: EventKind::Avoid,
            robot: Some(3),
            other: Some(4),
        });
        let s = serde_json::to_string(&r).unwrap();
        assert!(
            s.starts_with(r#"{"type":"event","t":1.5,"kind":"avoid""#),
            "{s}"
        );
        assert_eq!(parse(&s).unwrap(), vec![r]);
        let sum = Record::Summary(Summary {
            v_f: 1.0,
            e_e: 0.1,
            m_v: 2.0,
            food_delivered: 3,
            avoidances: 4,
            events: 5,
            final_f: 20.0,
        });
        let s = serde_json::to_string(&sum).unwrap();
        assert!(
            s.contains(r#""V_f":1.0"#) && s.contains(r#""final_F":20.0"#),
            "{s}"
        );
    }

    #[test]
    fn unknown_record_types_are_skipped_and_v1_segments_parse() {
        let text = concat!(
            r#"{"type":"segment","robot":0,"t0":0.0,"t1":1.0,"p0":[1.0,1.0],"v":[0.0,0.0],"state":"wait"}"#,
            "\n",
            r#"{"type":"later_record","x":1}"#,
            "\n",
            r#"{"type":"report","t":2.0,"robot":1,"count":3}"#,
            "\n"
        );
        let r = parse(text).unwrap();
        assert_eq!(r.len(), 2);
        match &r[0] {
            Record::Segment(s) => assert_eq!((s.heading, s.heading_at(0.5)), (None, None)),
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            r[1],
            Record::Report(ReportRecord { count: 3, .. })
        ));
    }
}
