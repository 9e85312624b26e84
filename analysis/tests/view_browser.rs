//! The replay page (`analysis view`) in a real browser: Debian's chromium,
//! headless. The page must show every robot where the trace puts it, in
//! the state the trace gives, with the panel's counts and F(t) right, and
//! play when asked.
//!
//! How the browser is driven: the `headless_chrome` crate, which starts the
//! browser and speaks the Chrome DevTools Protocol to it. Chosen over the
//! alternatives because it is a maintained crate with a blocking API (no
//! async runtime in a test), it launches the binary we name (its browser
//! download, the `fetch` feature, stays off) and it gives what the test
//! needs in one call each: evaluate JavaScript, press keys, click a point,
//! capture a PNG. WebDriver (chromium-driver) would add a second process
//! and an HTTP client; playwright-core would add Node.js and npm to the
//! Rust test; a hand-written DevTools client over a websocket is the
//! protocol code the crate already is.
//!
//! No browser is a failure, never a skip: `scripts/test` (and so `.ci/run`)
//! installs chromium with apt-get when it is missing. `CHROMIUM=/path`
//! picks another binary. `VIEW_PNG=docs/view.png` also writes the
//! screenshot there, relative to the repository's root (how the README's
//! picture is made).

mod common;

use common::{bin, fixture};
use headless_chrome::protocol::cdp::Page::CaptureScreenshotFormatOption;
use headless_chrome::{Browser, LaunchOptions, Tab};
use kernel::trace::{EventKind, Header, LedgerParams, Record, Segment};
use kernel::world::State;
use serde_json::Value;
use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The test's tolerance on a shown position (m).
const POSITION_TOL: f64 = 1e-6;

fn scratch(name: &str) -> PathBuf {
    common::scratch("view-browser", name)
}

// ------------------------------------------------------------ the oracle

/// A trace as the test reads it, to know what the page should show.
struct Trace {
    header: Header,
    ledger: LedgerParams,
    /// Each robot's segments in time order.
    segs: Vec<Vec<Segment>>,
    avoids: Vec<(f64, usize)>,
    deposits: Vec<f64>,
    /// RTSM: (time, report count) and window times, in applied order.
    reports: Vec<(f64, u64)>,
    windows: Vec<f64>,
    /// Each robot's exponent n; ARTM/FRTM: its threshold at 0 and changes.
    exponent: Vec<Option<u32>>,
    theta0: Vec<Option<f64>>,
    theta_changes: Vec<(f64, usize, f64)>,
}

impl Trace {
    fn read(path: &Path, fallback: Option<LedgerParams>) -> Trace {
        let text = std::fs::read_to_string(path).unwrap();
        let records = kernel::trace::parse(&text).unwrap();
        let Record::Header(header) = records[0].clone() else {
            panic!("no header")
        };
        let n = header.n_robots;
        let mut t = Trace {
            ledger: header.ledger.clone().or(fallback).expect("a ledger"),
            segs: vec![Vec::new(); n],
            avoids: Vec::new(),
            deposits: Vec::new(),
            reports: Vec::new(),
            windows: Vec::new(),
            exponent: vec![None; n],
            theta0: vec![None; n],
            theta_changes: Vec::new(),
            header: *header,
        };
        for r in &records {
            match r {
                Record::Segment(s) => t.segs[s.robot].push(s.clone()),
                Record::Event(e) => match e.kind {
                    EventKind::Avoid => t.avoids.push((e.t, e.robot.unwrap())),
                    EventKind::Deposit => t.deposits.push(e.t),
                    EventKind::Window => t.windows.push(e.t),
                    _ => {}
                },
                Record::Report(r) => t.reports.push((r.t, r.count)),
                Record::Robot(r) => {
                    t.exponent[r.robot] = Some(r.n);
                    t.theta0[r.robot] = r.theta;
                }
                Record::Theta(c) => t.theta_changes.push((c.t, c.robot, c.theta)),
                _ => {}
            }
        }
        for s in &mut t.segs {
            s.sort_by(|a, b| a.t0.total_cmp(&b.t0));
        }
        t
    }

    /// Robot i's segment at t: the last one starting at or before t.
    fn segment(&self, i: usize, t: f64) -> &Segment {
        let s = &self.segs[i];
        &s[s.partition_point(|s| s.t0 <= t).max(1) - 1]
    }

    /// Robot i's position p0 + v (t - t0) and state at t.
    fn at(&self, i: usize, t: f64) -> ([f64; 2], State) {
        let s = self.segment(i, t);
        let p = [s.p0[0] + s.v[0] * (t - s.t0), s.p0[1] + s.v[1] * (t - s.t0)];
        (p, s.state)
    }

    /// F(t) straight from docs/model.md section 7's identity (a direct sum,
    /// not the page's breakpoints): initial energy, plus deposits, minus
    /// avoidances, active robot-seconds and the swarm's cost, in items.
    fn food(&self, t: f64) -> f64 {
        let l = &self.ledger;
        let deposits = self.deposits.iter().filter(|&&d| d <= t).count() as f64;
        let avoids = self.avoids.iter().filter(|a| a.0 <= t).count() as f64;
        let active: f64 = self
            .segs
            .iter()
            .flatten()
            .filter(|s| s.state != State::Wait)
            .map(|s| (s.t1.min(t) - s.t0).max(0.0))
            .sum();
        let e = l.initial_food * l.food_energy + l.food_energy * deposits
            - l.avoidance_cost * avoids
            - l.robot_cost_per_step / l.control_period * active
            - l.swarm_cost_per_step / l.control_period * t;
        e / l.food_energy
    }

    /// RTSM's eq. 5 at t: (N_T - N_w) / L + m / N_T, m the reports since
    /// the last window.
    fn rtsm_theta(&self, t: f64, n_wait: usize) -> f64 {
        let since = self
            .windows
            .iter()
            .copied()
            .filter(|&w| w <= t)
            .fold(f64::NEG_INFINITY, f64::max);
        let m: u64 = self
            .reports
            .iter()
            .filter(|r| r.0 <= t && r.0 >= since)
            .map(|r| r.1)
            .sum();
        let n = self.header.n_robots as f64;
        (n - n_wait as f64) / self.header.arena_side + m as f64 / n
    }

    /// A robot's own threshold at t (ARTM, FRTM).
    fn own_theta(&self, i: usize, t: f64) -> Option<f64> {
        self.theta_changes
            .iter()
            .rfind(|c| c.1 == i && c.0 <= t)
            .map(|c| c.2)
            .or(self.theta0[i])
    }

    /// `t` moved off any segment start by at least 1e-5 s (so that the
    /// page's microsecond times and the trace agree on the state).
    fn clear_of_boundaries(&self, mut t: f64) -> f64 {
        while self
            .segs
            .iter()
            .flatten()
            .any(|s| (s.t0 - t).abs() < 1e-5 || (s.t1 - t).abs() < 1e-5)
            && t > 0.0
        {
            t += 1.37e-3;
        }
        t
    }
}

// ----------------------------------------------------------- the browser

/// Debian's chromium, headless, with the flags this machine's closed
/// network needs and a fresh profile. Panics (fails the test) when no
/// browser starts.
fn browser() -> Browser {
    let path = std::env::var_os("CHROMIUM")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/usr/bin/chromium"));
    assert!(
        path.exists(),
        "no browser at {} (install Debian's chromium: scripts/test does, or set CHROMIUM)",
        path.display()
    );
    let profile = scratch(&format!(
        "profile-{}",
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_nanos()
    ));
    let flags: Vec<&OsStr> = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
    ]
    .iter()
    .map(OsStr::new)
    .collect();
    let opts = LaunchOptions::default_builder()
        .path(Some(path.clone()))
        .headless(true)
        .sandbox(false)
        .user_data_dir(Some(profile))
        .window_size(Some((1400, 900)))
        .idle_browser_timeout(Duration::from_secs(300))
        .args(flags)
        .build()
        .expect("launch options");
    Browser::new(opts)
        .unwrap_or_else(|e| panic!("chromium at {} did not start: {e}", path.display()))
}

/// Opens `page` and waits until its script is ready.
fn open(browser: &Browser, page: &Path) -> Arc<Tab> {
    let tab = browser.new_tab().unwrap();
    tab.set_default_timeout(Duration::from_secs(120));
    let url = format!("file://{}", page.canonicalize().unwrap().display());
    tab.navigate_to(&url)
        .unwrap()
        .wait_until_navigated()
        .unwrap();
    let start = Instant::now();
    while !eval::<bool>(&tab, "!!(window.replay && window.replay.ready)") {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "page never ready"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    tab
}

/// Evaluates `expr` in the page; its value comes back through JSON.
fn eval<T: serde::de::DeserializeOwned>(tab: &Tab, expr: &str) -> T {
    let out = tab
        .evaluate(&format!("JSON.stringify({expr})"), false)
        .unwrap_or_else(|e| panic!("{expr}: {e}"));
    match out.value {
        Some(Value::String(s)) => serde_json::from_str(&s).unwrap_or_else(|e| panic!("{s}: {e}")),
        other => panic!("{expr} gave {other:?}"),
    }
}

/// What the page shows at t, read back from the page: the last frame's
/// robots, and the panel's numbers from the DOM.
#[derive(serde::Deserialize)]
struct Shown {
    t: f64,
    x: Vec<f64>,
    y: Vec<f64>,
    heading: Vec<f64>,
    state: Vec<String>,
    panel_t: f64,
    panel_f: f64,
    panel_f_text: String,
    panel_mv: f64,
    counts: std::collections::BTreeMap<String, usize>,
    theta: String,
}

fn seek(tab: &Tab, t: f64) -> Shown {
    eval(
        tab,
        &format!(
            "(() => {{
                replay.seek({t});
                const s = replay.shown();
                const v = (id) => document.getElementById(id).dataset.value;
                const counts = {{}};
                for (const td of document.querySelectorAll('#counts td')) counts[td.dataset.state] = Number(td.dataset.value);
                return Object.assign(s, {{
                    panel_t: Number(v('t')), panel_f: Number(v('F')),
                    panel_f_text: document.getElementById('F').textContent,
                    panel_mv: Number(v('mv')), counts, theta: v('theta'),
                }});
            }})()"
        ),
    )
}

/// Seeks to each time and compares everything shown with the trace.
fn assert_matches(tab: &Tab, trace: &Trace, times: &[f64]) {
    let n = trace.header.n_robots;
    for &t0 in times {
        let t = trace.clear_of_boundaries(t0);
        let shown = seek(tab, t);
        assert_eq!(shown.t, t, "the frame is at the time asked");
        assert_eq!(shown.panel_t, t);
        assert_eq!(shown.x.len(), n);
        let mut counts = std::collections::BTreeMap::new();
        let mut worst: f64 = 0.0;
        for i in 0..n {
            let (p, state) = trace.at(i, t);
            let d = (shown.x[i] - p[0]).abs().max((shown.y[i] - p[1]).abs());
            worst = worst.max(d);
            assert!(
                d <= POSITION_TOL,
                "t = {t}: robot {i} shown at ({}, {}), trace has ({}, {})",
                shown.x[i],
                shown.y[i],
                p[0],
                p[1]
            );
            assert_eq!(shown.state[i], state.name(), "t = {t}: robot {i}'s state");
            if let Some(h) = trace.segment(i, t).heading_at(t) {
                assert!(
                    (shown.heading[i] - h).abs() < 1e-5,
                    "t = {t}: robot {i}'s heading"
                );
            }
            *counts.entry(state.name().to_string()).or_insert(0) += 1;
        }
        for s in State::ALL {
            let want = counts.get(s.name()).copied().unwrap_or(0);
            assert_eq!(
                shown.counts[s.name()],
                want,
                "t = {t}: count in {}",
                s.name()
            );
        }
        let f = trace.food(t);
        assert!(
            (shown.panel_f - f).abs() < 1e-6,
            "t = {t}: panel F = {}, trace F = {f}",
            shown.panel_f
        );
        let text: f64 = shown.panel_f_text.parse().unwrap();
        assert!(
            (text - f).abs() <= 5e-5 + 1e-9,
            "t = {t}: F shown as {text}"
        );
        let avoids = trace.avoids.iter().filter(|a| a.0 <= t).count();
        assert_eq!(shown.panel_mv, avoids as f64 / n as f64, "t = {t}: m_v");
        // RTSM's theta needs the reports, which version 1 lacks.
        if trace.header.policy == "rtsm" && trace.header.version >= 2 {
            let want = trace.rtsm_theta(t, counts.get("wait").copied().unwrap_or(0));
            let got: f64 = shown.theta.parse().unwrap();
            assert!((got - want).abs() < 1e-12, "t = {t}: theta {got} vs {want}");
        }
        eprintln!("t = {t:9.4}: {n} robots within {worst:.1e} m of the trace, F = {f:.6}");
    }
}

/// The size of the page `analysis view args` writes to `out`.
fn view(args: &[&str], out: &Path) -> u64 {
    common::view(args, out).len() as u64
}

fn trace_of(config: &str, policy: &str, seed: &str, out: &Path) {
    let o = bin()
        .args(["trace", "--config"])
        .arg(fixture(config))
        .args(["--policy", policy, "--seed", seed, "--out"])
        .arg(out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

const TIMES: [f64; 8] = [0.0, 5.05, 37.3, 150.77, 419.9, 600.123, 873.5, 1199.99];

// ------------------------------------------------------------- the tests

#[test]
fn paper_runs_are_shown_exactly_and_play() {
    let started = Instant::now();
    let browser = browser();

    // The run form on paper-L4 (RTSM), checked against the same run's trace.
    let page = scratch("l4.html");
    let size = view(
        &[
            "--config",
            "fixtures/paper-L4.json",
            "--policy",
            "rtsm",
            "--seed",
            "1",
        ],
        &page,
    );
    assert!(size < 2_000_000, "paper-L4 page is {size} bytes");
    let jsonl = scratch("l4.jsonl");
    trace_of("paper-L4.json", "rtsm", "1", &jsonl);
    let trace = Trace::read(&jsonl, None);
    let tab = open(&browser, &page);
    // Self-contained: the page loaded nothing besides itself.
    let loaded: usize = eval(&tab, "performance.getEntriesByType('resource').length");
    assert_eq!(loaded, 0, "the page fetched something");
    assert_matches(&tab, &trace, &TIMES);

    // Stepping lands on the next instant something happens.
    let t = trace.clear_of_boundaries(300.0);
    seek(&tab, t);
    let next: f64 = eval(&tab, "replay.nextEvent()");
    let want = trace
        .segs
        .iter()
        .flatten()
        .map(|s| s.t0)
        .filter(|&s| s > t)
        .fold(f64::INFINITY, f64::min);
    assert!(
        next > t && next <= want + 1e-6,
        "next event at {next}, a segment starts at {want}"
    );
    let back: f64 = eval(&tab, "replay.prevEvent()");
    assert!(back < next, "previous event {back} before {next}");

    // Clicking a robot shows its story.
    let t = trace.clear_of_boundaries(420.0);
    seek(&tab, t);
    let i = 3;
    let (p, state) = trace.at(i, t);
    let at: Value = eval(&tab, &format!("replay.toPage({}, {})", p[0], p[1]));
    tab.click_point(headless_chrome::browser::tab::point::Point {
        x: at["x"].as_f64().unwrap(),
        y: at["y"].as_f64().unwrap(),
    })
    .unwrap();
    let selected: i64 = eval(&tab, "replay.selected()");
    assert_eq!(selected, i as i64, "the click selects the robot under it");
    let robot: Value = eval(
        &tab,
        "(() => { replay.seek(replay.time()); const v = (id) => document.getElementById(id).dataset.value;
          return { id: v('robot-id'), state: v('robot-state'), n: v('robot-n'), theta: v('robot-theta'),
                   avoid: v('robot-avoid'), history: document.querySelectorAll('#robot-history li').length }; })()",
    );
    assert_eq!(robot["id"], i.to_string());
    assert_eq!(robot["state"], state.name());
    let mine = trace.avoids.iter().filter(|a| a.1 == i && a.0 <= t).count();
    assert_eq!(robot["avoid"], mine.to_string());
    assert_eq!(robot["n"], trace.exponent[i].unwrap().to_string());
    let changes = {
        let segs = &trace.segs[i];
        let upto: Vec<_> = segs.iter().filter(|s| s.t0 <= t).collect();
        1 + upto.windows(2).filter(|w| w[0].state != w[1].state).count()
    };
    assert_eq!(robot["history"].as_u64().unwrap() as usize, changes.min(41));
    // A click where no robot is lets go of it.
    let corner = [0.1, trace.header.arena_side - 0.1];
    assert!((0..trace.header.n_robots).all(|j| {
        let (q, _) = trace.at(j, t);
        (q[0] - corner[0]).hypot(q[1] - corner[1]) > 0.5
    }));
    let at: Value = eval(
        &tab,
        &format!("replay.toPage({}, {})", corner[0], corner[1]),
    );
    tab.click_point(headless_chrome::browser::tab::point::Point {
        x: at["x"].as_f64().unwrap(),
        y: at["y"].as_f64().unwrap(),
    })
    .unwrap();
    assert_eq!(eval::<i64>(&tab, "replay.selected()"), -1);
    let id: String = eval(&tab, "document.getElementById('robot-id').dataset.value");
    assert_eq!(id, "", "the robot panel is cleared");

    // Play for about a second at 10x: time advances, frames are drawn.
    seek(&tab, 100.0);
    let frames0: u64 = eval(&tab, "replay.frames()");
    eval::<Value>(&tab, "(replay.setSpeed(10), replay.play(), null)");
    std::thread::sleep(Duration::from_millis(1000));
    let (t1, frames1): (f64, u64) = eval(
        &tab,
        "(() => { replay.pause(); return [replay.time(), replay.frames()]; })()",
    );
    assert!(
        t1 > 102.0 && t1 < 100.0 + 10.0 * 3.0,
        "after 1 s at 10x, t = {t1}"
    );
    assert!(
        frames1 > frames0 + 5,
        "{} frames drawn in a second",
        frames1 - frames0
    );
    // The keyboard: space plays and pauses, the arrows step.
    tab.press_key(" ").unwrap();
    assert!(eval::<bool>(&tab, "replay.playing()"), "space plays");
    tab.press_key(" ").unwrap();
    assert!(!eval::<bool>(&tab, "replay.playing()"), "space pauses");
    let before: f64 = eval(&tab, "replay.time()");
    tab.press_key("ArrowRight").unwrap();
    let after: f64 = eval(&tab, "replay.time()");
    assert!(after > before, "the right arrow steps to the next event");
    // Jump to a typed time.
    tab.find_element("#goto").unwrap().click().unwrap();
    tab.type_str("777.5").unwrap().press_key("Enter").unwrap();
    assert_eq!(eval::<f64>(&tab, "replay.time()"), 777.5);

    // The picture (the README's): a busy moment early in the run, robot 3
    // selected, trails on.
    eval::<Value>(
        &tab,
        "(document.getElementById('goto').value = '', document.activeElement.blur(),
          replay.select(3), replay.setTrails(true), replay.seek(90), null)",
    );
    let png = tab
        .capture_screenshot(CaptureScreenshotFormatOption::Png, None, None, true)
        .unwrap();
    assert!(
        png.starts_with(b"\x89PNG") && png.len() > 20_000,
        "a real picture"
    );
    std::fs::write(scratch("view.png"), &png).unwrap();
    if let Some(dest) = std::env::var_os("VIEW_PNG") {
        // Relative to the repository's root, wherever cargo runs the test.
        let dest = common::root().join(dest);
        std::fs::write(&dest, &png).unwrap();
        eprintln!("screenshot written to {}", dest.display());
    }

    // The trace form on paper-L3 (ARTM): own thresholds in the robot panel.
    let jsonl = scratch("l3.jsonl");
    trace_of("paper-L3.json", "artm", "2", &jsonl);
    let page = scratch("l3.html");
    let size = view(&["--trace", jsonl.to_str().unwrap()], &page);
    assert!(size < 2_000_000, "paper-L3 page is {size} bytes");
    let trace = Trace::read(&jsonl, None);
    let tab = open(&browser, &page);
    assert_matches(&tab, &trace, &TIMES);
    for (i, t) in [(0, 10.0), (7, 500.5), (14, 1100.25)] {
        eval::<Value>(
            &tab,
            &format!("(replay.select({i}), replay.seek({t}), null)"),
        );
        let shown: String = eval(&tab, "document.getElementById('robot-theta').dataset.value");
        let want = trace.own_theta(i, t).expect("ARTM robots have thresholds");
        assert_eq!(
            shown.parse::<f64>().unwrap(),
            want,
            "robot {i}'s theta at {t}"
        );
    }
    eprintln!("browser test: {:.1} s", started.elapsed().as_secs_f64());
}

/// A version-1 trace (the v2 fields and records removed) is shown the same,
/// with headings from the velocity and the paper's ledger; a synthetic
/// version-2 trace with an in-place rotation shows the heading turning.
#[test]
fn version_1_traces_and_rotations_in_place() {
    let browser = browser();
    let v2 = scratch("v2.jsonl");
    trace_of("paper-L3.json", "rtsm", "3", &v2);
    let mut v1 = String::new();
    for line in std::fs::read_to_string(&v2).unwrap().lines() {
        let mut r: Value = serde_json::from_str(line).unwrap();
        match r["type"].as_str().unwrap() {
            "robot" | "theta" | "report" => continue,
            "header" => {
                let h = r.as_object_mut().unwrap();
                h.insert("version".into(), 1.into());
                for k in ["ledger", "turn_rate", "camera_range", "manifest"] {
                    h.remove(k);
                }
            }
            "segment" => {
                let s = r.as_object_mut().unwrap();
                s.remove("heading");
                s.remove("omega");
            }
            _ => {}
        }
        v1.push_str(&r.to_string());
        v1.push('\n');
    }
    let v1_path = scratch("v1.jsonl");
    std::fs::write(&v1_path, v1).unwrap();
    let page = scratch("v1.html");
    view(&["--trace", v1_path.to_str().unwrap()], &page);
    let paper = Trace::read(&v2, None).ledger;
    let trace = Trace::read(&v1_path, Some(paper));
    assert!(trace.header.ledger.is_none());
    let tab = open(&browser, &page);
    let note: String = eval(&tab, "document.getElementById('ledger-source').textContent");
    assert!(note.contains("paper defaults"), "{note}");
    assert_matches(&tab, &trace, &[0.0, 222.2, 901.7]);
    let theta_row: bool = eval(
        &tab,
        "document.getElementById('theta-row').style.display !== 'none'",
    );
    assert!(!theta_row, "no RTSM theta without the reports");
    // Headings follow the velocity while moving.
    let t = trace.clear_of_boundaries(37.3);
    let shown = seek(&tab, t);
    let mut moving = 0;
    for i in 0..trace.header.n_robots {
        let s = trace.segment(i, t);
        if s.v != [0.0, 0.0] {
            let want = s.v[1].atan2(s.v[0]);
            assert!((shown.heading[i] - want).abs() < 1e-5, "robot {i}");
            moving += 1;
        }
    }
    assert!(moving > 0, "some robot moves at {t}");

    // A robot that waits, turns in place at 1.43 rad/s, then drives.
    let rotating = scratch("rotating.jsonl");
    std::fs::write(&rotating, rotating_trace()).unwrap();
    let page = scratch("rotating.html");
    view(&["--trace", rotating.to_str().unwrap()], &page);
    let trace = Trace::read(&rotating, None);
    let tab = open(&browser, &page);
    assert_matches(&tab, &trace, &[0.0, 6.0, 10.5, 11.9, 15.0, 19.0]);
    let during = seek(&tab, 11.0);
    assert!(
        (during.heading[0] - 1.43).abs() < 1e-5,
        "{}",
        during.heading[0]
    );
    assert_eq!(
        (during.x[0], during.y[0]),
        (2.0, 2.0),
        "a rotation in place stands"
    );
    assert_eq!(during.state[0], "search");
}

/// Two robots: robot 0 waits, rotates in place for 2 s, then drives off;
/// robot 1 waits throughout.
fn rotating_trace() -> String {
    let w = 1.43_f64;
    let h1 = 2.0 * w;
    let (vx, vy) = (0.1 * h1.cos(), 0.1 * h1.sin());
    [
        r#"{"type":"header","version":2,"arena_side":4.0,"robot_radius":0.085,"robot_speed":0.1,"nest_center":[2.0,2.0],"nest_radius":0.75,"food_radius":0.05,"n_robots":2,"duration":20.0,"seed":1,"policy":"frtm","config_hash":"synthetic","ledger":{"control_period":0.1,"food_energy":1500.0,"initial_food":5.0,"desired_food":20.0,"buffer_food":21.0,"robot_cost_per_step":1.0,"swarm_cost_per_step":5.0,"avoidance_cost":10.0},"turn_rate":1.43,"camera_range":0.07}"#.to_string(),
        r#"{"type":"robot","robot":0,"n":3,"theta":3.3}"#.into(),
        r#"{"type":"robot","robot":1,"n":5,"theta":3.3}"#.into(),
        r#"{"type":"segment","robot":0,"t0":0.0,"t1":10.0,"p0":[2.0,2.0],"v":[0.0,0.0],"state":"wait","heading":0.0,"omega":0.0}"#.into(),
        r#"{"type":"event","t":10.0,"kind":"decision","robot":0,"other":null}"#.into(),
        format!(r#"{{"type":"segment","robot":0,"t0":10.0,"t1":12.0,"p0":[2.0,2.0],"v":[0.0,0.0],"state":"search","heading":0.0,"omega":{w}}}"#),
        format!(r#"{{"type":"segment","robot":0,"t0":12.0,"t1":20.0,"p0":[2.0,2.0],"v":[{vx},{vy}],"state":"search","heading":{h1},"omega":0.0}}"#),
        r#"{"type":"segment","robot":1,"t0":0.0,"t1":20.0,"p0":[2.3,2.0],"v":[0.0,0.0],"state":"wait","heading":3.0,"omega":0.0}"#.into(),
        r#"{"type":"summary","V_f":15.0,"E_e":0.0,"m_v":0.0,"food_delivered":0,"avoidances":0,"events":1,"final_F":4.0}"#.into(),
    ]
    .join("\n")
        + "\n"
}

/// The scaled scenario (fixtures/scaled-1500.json: the paper's density at
/// 1,500 robots, docs/model.md section 12) replays: its file size and the
/// frame rate while playing are measured and printed.
#[test]
fn a_1500_robot_run_stays_playable() {
    let browser = browser();
    let page = scratch("scaled.html");
    let made = Instant::now();
    let size = view(
        &[
            "--config",
            "fixtures/scaled-1500.json",
            "--policy",
            "rtsm",
            "--seed",
            "1",
        ],
        &page,
    );
    let made = made.elapsed().as_secs_f64();
    let loaded = Instant::now();
    let tab = open(&browser, &page);
    let loaded = loaded.elapsed().as_secs_f64();
    assert_eq!(eval::<usize>(&tab, "replay.robots"), 1500);
    let shown = seek(&tab, 600.0);
    assert_eq!(shown.counts.values().sum::<usize>(), 1500);
    // Play at 50x for three seconds and count the frames drawn.
    eval::<Value>(&tab, "(replay.setSpeed(50), replay.play(), null)");
    let (f0, w0): (u64, f64) = eval(&tab, "[replay.frames(), performance.now()]");
    std::thread::sleep(Duration::from_secs(3));
    let (f1, w1, t1, draw_ms): (u64, f64, f64, f64) = eval(
        &tab,
        "[replay.frames(), performance.now(), replay.time(), replay.drawMs()]",
    );
    eval::<Value>(&tab, "(replay.pause(), null)");
    let fps = (f1 - f0) as f64 / ((w1 - w0) / 1000.0);
    eprintln!(
        "1,500 robots: page {:.1} MB (made in {made:.1} s, ready in the browser in {loaded:.1} s), {fps:.1} frames/s while playing, last frame drawn in {draw_ms:.1} ms",
        size as f64 / 1e6
    );
    // The frame rate is printed, not asserted: it is wall-clock speed on a
    // shared machine (7.6-12 frames/s on one tree, idle and loaded), and
    // speed targets belong in benchmarks. Asserted is what load cannot
    // break: the player kept drawing and replay time moved on at 50x.
    assert!(f1 > f0 + 1, "{} frames drawn in three seconds", f1 - f0);
    assert!(t1 > 600.0 + 50.0, "time advanced to {t1}");
    assert!(
        draw_ms.is_finite() && draw_ms > 0.0,
        "last frame took {draw_ms} ms"
    );
}
