//! Reports: thread independence, shards merged equal to one machine, and
//! bad input to replicate/merge (exit 2, one line, no partial output).

mod common;
use common::{bin, fixture, rejects};

fn scratch(name: &str) -> std::path::PathBuf {
    common::scratch("report", name)
}

use std::path::PathBuf;
use std::process::Output;

fn replicate(extra: &[&str]) -> Output {
    bin()
        .args(["replicate", "--quiet", "--config"])
        .arg(fixture("paper-L4.json"))
        .arg("--config")
        .arg(fixture("paper-L3.json"))
        .args(["--policy", "rtsm,artm,frtm", "--runs", "12"])
        .args(extra)
        .output()
        .unwrap()
}

fn json(path: &PathBuf) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn one_and_two_threads_give_identical_reports() {
    let (a, b) = (scratch("t1.json"), scratch("t2.json"));
    assert!(
        replicate(&["--threads", "1", "--json", a.to_str().unwrap()])
            .status
            .success()
    );
    assert!(
        replicate(&["--threads", "2", "--json", b.to_str().unwrap()])
            .status
            .success()
    );
    let (mut ja, mut jb) = (json(&a), json(&b));
    assert_eq!(ja["manifest"]["threads"], 1);
    assert_eq!(jb["manifest"]["threads"], 2);
    ja["manifest"]["threads"] = 0.into();
    jb["manifest"]["threads"] = 0.into();
    assert_eq!(ja, jb);
    // The documented shape (docs/output.md).
    let r = &ja["results"][0];
    for k in ["config", "arena_side", "policy", "runs"] {
        assert!(!r[k].is_null(), "results lack {k}");
    }
    for m in ["V_f", "E_e", "m_v"] {
        assert!(r[m]["mean"].is_f64() && r[m]["sd"].is_f64() && r[m]["ci95"].is_array());
    }
    let c = &ja["comparisons"][0];
    for k in ["a", "b", "metric", "p_value", "effect_size"] {
        assert!(!c[k].is_null(), "comparisons lack {k}");
    }
    assert_eq!(ja["per_run"].as_array().unwrap().len(), 2 * 3 * 12);
    assert!(
        r["E_e"]["mean"].as_f64().unwrap() < 1.0,
        "E_e is a fraction"
    );
}

#[test]
fn shards_merged_equal_the_single_machine_report() {
    let single = scratch("single.json");
    assert!(replicate(&["--json", single.to_str().unwrap()])
        .status
        .success());
    let mut shards = Vec::new();
    for i in 0..3 {
        let s = scratch(&format!("shard{i}.jsonl"));
        let o = replicate(&["--shard", &format!("{i}/3"), "--json", s.to_str().unwrap()]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        shards.push(s);
    }
    let merged = scratch("merged.json");
    let o = bin()
        .arg("merge")
        .args(&shards)
        .arg("--json")
        .arg(&merged)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (a, b) = (
        std::fs::read_to_string(&single).unwrap(),
        std::fs::read_to_string(&merged).unwrap(),
    );
    let section = |s: &str, key: &str| -> String {
        let v: serde_json::Value = serde_json::from_str(s).unwrap();
        serde_json::to_string(&v[key]).unwrap()
    };
    for key in ["results", "comparisons", "per_run"] {
        assert_eq!(section(&a, key), section(&b, key), "{key} differ");
    }
    // A missing shard is refused.
    let o = bin().arg("merge").args(&shards[..2]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing"));
}

#[test]
fn bad_study_input_exits_2() {
    let cfg = fixture("paper-L4.json");
    let cfg = cfg.to_str().unwrap();
    let out = scratch("never.json");
    let _ = std::fs::remove_file(&out);
    let o = out.to_str().unwrap();
    rejects(
        &[
            "replicate",
            "--config",
            cfg,
            "--policy",
            "rtsm,xyz",
            "--json",
            o,
        ],
        "xyz",
        Some(&out),
    );
    rejects(
        &["replicate", "--config", cfg, "--runs", "0", "--json", o],
        "--runs",
        Some(&out),
    );
    for bad in ["3", "3/3", "a/b", "1/0", "-1/2", "1/2/3"] {
        let arg = format!("--shard={bad}");
        rejects(
            &["replicate", "--config", cfg, &arg, "--json", o],
            "--shard",
            Some(&out),
        );
    }
    rejects(&["paper", "--runs", "0"], "--runs", None);

    // Shards of different studies: different seeds, different configs.
    let s1 = scratch("a.jsonl");
    let s2 = scratch("b.jsonl");
    let s3 = scratch("c.jsonl");
    let run = |extra: &[&str], path: &PathBuf, config: &str| {
        let o = bin()
            .args(["replicate", "--quiet", "--config"])
            .arg(fixture(config))
            .args(["--runs", "4", "--shard"])
            .args(extra)
            .arg("--json")
            .arg(path)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    // The idealised robot: the one the stepped reference also runs.
    run(&["0/2"], &s1, "ideal-L4.json");
    run(&["1/2", "--seed", "7"], &s2, "ideal-L4.json");
    run(&["1/2"], &s3, "ideal-L3.json");
    let s4 = scratch("bad-s4.jsonl");
    run(
        &["1/2", "--integrator", "stepped", "--dt", "0.1"],
        &s4,
        "ideal-L4.json",
    );
    let merged = scratch("bad-merge.json");
    let m = merged.to_str().unwrap();
    rejects(
        &[
            "merge",
            s1.to_str().unwrap(),
            s2.to_str().unwrap(),
            "--json",
            m,
        ],
        "different study",
        Some(&merged),
    );
    rejects(
        &[
            "merge",
            s1.to_str().unwrap(),
            s3.to_str().unwrap(),
            "--json",
            m,
        ],
        "different study",
        Some(&merged),
    );
    // An event-driven shard and a stepped one are different studies.
    rejects(
        &[
            "merge",
            s1.to_str().unwrap(),
            s4.to_str().unwrap(),
            "--json",
            m,
        ],
        "different study",
        Some(&merged),
    );
    rejects(&["merge", cfg], "not a shard line", None);
}

#[test]
fn plot_writes_figures_5_to_8_and_sweep_curves() {
    let dir = scratch("figs");
    std::fs::create_dir_all(&dir).unwrap();
    let o = bin()
        .args(["plot", "--quiet", "--config"])
        .arg(fixture("paper-L3.json"))
        .args([
            "--policy",
            "rtsm,artm",
            "--runs",
            "4",
            "--set",
            "n_robots=5,10",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let listed = String::from_utf8_lossy(&o.stdout);
    for stem in [
        "paper-L3[n_robots=5]-food",
        "paper-L3[n_robots=10]-avoidance",
        "sweep-n_robots-V_f",
        "sweep-n_robots-m_v",
    ] {
        let svg = std::fs::read_to_string(dir.join(format!("{stem}.svg"))).unwrap();
        assert!(svg.contains("<svg") && svg.contains("rtsm"), "{stem}.svg");
        let png = std::fs::read(dir.join(format!("{stem}.png"))).unwrap();
        assert_eq!(&png[1..4], b"PNG", "{stem}.png");
        assert!(listed.contains(stem));
    }
}
