//! `analysis view` on the command line: both forms write one
//! self-contained page carrying the same replay; a file that is not a
//! whole trace is refused with one line and exit 2, and nothing is written.
//! (The page itself is tested in a browser: view_browser.rs.)

mod common;
use common::{bin, fixture, rejects, view};
use serde_json::Value;
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    common::scratch("view", name)
}

/// The replay JSON a page carries.
fn replay_of(page: &str) -> Value {
    let start = r#"<script id="replay-data" type="application/json">"#;
    let from = page.find(start).expect("data element") + start.len();
    let to = from + page[from..].find("</script>").unwrap();
    serde_json::from_str(&page[from..to]).unwrap()
}

fn trace(config: &str, policy: &str, extra: &[&str], out: &Path) {
    let o = bin()
        .args(["trace", "--config"])
        .arg(fixture(config))
        .args(["--policy", policy, "--seed", "1", "--out"])
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn both_forms_carry_the_same_replay_in_one_small_file() {
    for config in ["paper-L4.json", "paper-L3.json"] {
        for policy in ["rtsm", "artm"] {
            let cfg = fixture(config);
            let made = view(
                &[
                    "--config",
                    cfg.to_str().unwrap(),
                    "--policy",
                    policy,
                    "--seed",
                    "1",
                ],
                &scratch("made.html"),
            );
            let jsonl = scratch("run.jsonl");
            trace(config, policy, &[], &jsonl);
            let read = view(&["--trace", jsonl.to_str().unwrap()], &scratch("read.html"));
            eprintln!(
                "{config} {policy}: page {} bytes (trace {} bytes)",
                made.len(),
                std::fs::metadata(&jsonl).unwrap().len()
            );
            assert!(
                made.len() < 2_000_000,
                "{config} {policy}: {} bytes",
                made.len()
            );
            // One file: no script or style from elsewhere.
            for page in [&made, &read] {
                assert!(!page.contains("<script src") && !page.contains("<link"));
                assert!(page.contains("window.replay"));
            }
            let (mut a, mut b) = (replay_of(&made), replay_of(&read));
            assert!(a["source"].as_str().unwrap().starts_with("run of"));
            assert!(b["source"].as_str().unwrap().starts_with("trace "));
            for r in [&mut a, &mut b] {
                let o = r.as_object_mut().unwrap();
                o.remove("source");
                o["header"].as_object_mut().unwrap().remove("manifest");
            }
            assert_eq!(a, b, "{config} {policy}: the two forms differ");
            assert_eq!(a["header"]["policy"], policy);
            assert_eq!(a["trace_version"], 2);
            assert_eq!(a["ledger_source"], "trace header");
        }
    }
}

#[test]
fn view_takes_set_overrides_and_a_version_1_ledger_from_its_config() {
    let l4 = fixture("paper-L4.json");
    let l4 = l4.to_str().unwrap();
    let page = view(
        &[
            "--config",
            l4,
            "--policy",
            "frtm",
            "--set",
            "n_robots=20",
            "--set",
            "initial_food=7",
        ],
        &scratch("set.html"),
    );
    let r = replay_of(&page);
    assert_eq!(r["header"]["n_robots"], 20);
    assert_eq!(r["robots"]["offset"].as_array().unwrap().len(), 21);
    assert_eq!(r["ledger"]["initial_food"], 7.0);

    // A version-1 trace: the ledger comes from --config (with its
    // overrides) when given, else from the paper's defaults.
    let v2 = scratch("v2.jsonl");
    trace("paper-L4.json", "frtm", &[], &v2);
    let v1: String = std::fs::read_to_string(&v2)
        .unwrap()
        .lines()
        .map(|l| {
            let mut r: Value = serde_json::from_str(l).unwrap();
            if r["type"] == "header" {
                r["version"] = 1.into();
                r.as_object_mut().unwrap().remove("ledger");
            }
            r.to_string() + "\n"
        })
        .collect();
    let v1_path = scratch("v1.jsonl");
    std::fs::write(&v1_path, v1).unwrap();
    let v1_path = v1_path.to_str().unwrap();
    let r = replay_of(&view(&["--trace", v1_path], &scratch("v1.html")));
    assert!(r["ledger_source"]
        .as_str()
        .unwrap()
        .starts_with("paper defaults"));
    assert_eq!(r["ledger"]["food_energy"], 1500.0);
    let r = replay_of(&view(
        &[
            "--trace",
            v1_path,
            "--config",
            l4,
            "--set",
            "food_energy=1000",
        ],
        &scratch("v1c.html"),
    ));
    assert!(r["ledger_source"].as_str().unwrap().starts_with("--config"));
    assert_eq!(r["ledger"]["food_energy"], 1000.0);
}

#[test]
fn what_is_not_a_whole_trace_is_refused_and_nothing_is_written() {
    let good = scratch("good.jsonl");
    trace("paper-L3.json", "rtsm", &[], &good);
    let text = std::fs::read_to_string(&good).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let out = scratch("never.html");
    let _ = std::fs::remove_file(&out);
    let o = out.to_str().unwrap();
    let case = |name: &str, body: &str, needle: &str| {
        let p = scratch(name);
        std::fs::write(&p, body).unwrap();
        rejects(
            &["view", "--trace", p.to_str().unwrap(), "--out", o],
            needle,
            Some(&out),
        );
    };
    case("cut.jsonl", &text[..text.len() / 2], "truncated");
    case(
        "short.jsonl",
        &(lines[..lines.len() - 200].join("\n") + "\n"),
        "truncated",
    );
    case("empty.jsonl", "", "empty");
    case("words.jsonl", "hello, world\n", "not a valid trace");
    case(
        "config.jsonl",
        &std::fs::read_to_string(fixture("paper-L3.json")).unwrap(),
        "not a valid trace",
    );
    case(
        "v3.jsonl",
        &text.replacen(r#""version":2"#, r#""version":3"#, 1),
        "version 3",
    );
    case(
        "headless.jsonl",
        &(lines[1..].join("\n") + "\n"),
        "not a header",
    );
    case(
        "bad-segment.jsonl",
        &text.replacen(r#""state":"wait""#, r#""state":"sleep""#, 1),
        "not a valid trace",
    );
    rejects(
        &["view", "--trace", "/no/such/trace.jsonl", "--out", o],
        "/no/such/trace.jsonl",
        Some(&out),
    );

    // Arguments: one form or the other, overrides need a config, no sweeps.
    let g = good.to_str().unwrap();
    let l3 = fixture("paper-L3.json");
    let l3 = l3.to_str().unwrap();
    rejects(&["view", "--out", o], "--trace", Some(&out));
    rejects(
        &["view", "--trace", g, "--policy", "artm", "--out", o],
        "--policy",
        Some(&out),
    );
    rejects(
        &["view", "--trace", g, "--set", "n_robots=3", "--out", o],
        "--config",
        Some(&out),
    );
    rejects(
        &["view", "--config", l3, "--set", "n_robots=5,10", "--out", o],
        "sweep",
        Some(&out),
    );
    rejects(
        &[
            "view",
            "--config",
            l3,
            "--set",
            "camera_range=-1",
            "--out",
            o,
        ],
        "$.camera_range",
        Some(&out),
    );
    rejects(
        &["view", "--trace", g, "--out", "/no/such/dir/page.html"],
        "--out",
        None,
    );
}
