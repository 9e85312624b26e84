//! The command line on good and bad input: bad input exits 2 with one line
//! on stderr naming the field or argument, and leaves no output file.

mod common;
use common::{bin, fixture};

fn scratch(name: &str) -> std::path::PathBuf {
    common::scratch("cli", name)
}

/// Runs `trace` on a config text; asserts exit 2, one stderr line containing
/// `needle`, and no output file.
fn rejects_config(text: &str, needle: &str) {
    let cfg = scratch(&format!(
        "cfg-{}.json",
        needle.replace(['$', '.', ' '], "_")
    ));
    std::fs::write(&cfg, text).unwrap();
    let out = scratch(&format!(
        "out-{}.jsonl",
        needle.replace(['$', '.', ' '], "_")
    ));
    let _ = std::fs::remove_file(&out);
    let o = bin()
        .args(["trace", "--config"])
        .arg(&cfg)
        .args(["--policy", "frtm", "--seed", "1", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{text}: stderr {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(err.contains(needle), "{needle} not in: {err}");
    assert!(!out.exists(), "no output on bad input");
}

#[test]
fn run_prints_the_measures() {
    let o = bin()
        .args(["run", "--config"])
        .arg(fixture("paper-L4.json"))
        .args(["--policy", "frtm", "--seed", "3", "--json"])
        .output()
        .unwrap();
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for key in [
        "V_f",
        "E_e",
        "m_v",
        "food_delivered",
        "avoidances",
        "events",
        "final_F",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
}

#[test]
fn trace_then_check_passes() {
    let out = scratch("good.jsonl");
    let o = bin()
        .args(["trace", "--config"])
        .arg(fixture("paper-L3.json"))
        .args(["--policy", "frtm", "--seed", "2", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = bin()
        .args(["check", "--config"])
        .arg(fixture("paper-L3.json"))
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("PASS"));
}

#[test]
fn bad_configs_exit_2_naming_the_field() {
    rejects_config(r#"{"arena_sid": 3}"#, "arena_sid");
    rejects_config(r#"{"arena_side": "four"}"#, "$.arena_side");
    rejects_config(r#"{"robot_radius": -0.1}"#, "$.robot_radius");
    rejects_config(r#"{"robot_radius": 0}"#, "$.robot_radius");
    rejects_config(r#"{"robot_speed": 0}"#, "$.robot_speed");
    rejects_config(r#"{"arena_side": 1.2}"#, "$.nest_radius");
    rejects_config(r#"{"n_robots": 500}"#, "$.n_robots");
    rejects_config(r#"{"n_min": 5, "n_max": 2}"#, "$.n_max");
    rejects_config(r#"{"frtm": {"theta": -1}}"#, "$.frtm.theta");
    rejects_config(r#"{"frtm": {"thet": 1}}"#, "thet");
    rejects_config("this is not json", "config");
    rejects_config(r#"{"buffer_food": 10}"#, "$.buffer_food");
    rejects_config(r#"{"n_robots": 0}"#, "$.n_robots");
    rejects_config(r#"{"t1_steps": -5}"#, "$.t1_steps");
    rejects_config(r#"{"t3_steps": 0}"#, "$.t3_steps");
    rejects_config(r#"{"artm": {"alpha": 1.5}}"#, "$.artm.alpha");
    rejects_config(
        r#"{"artm": {"theta_min": 5, "theta_max": 2}}"#,
        "$.artm.theta_max",
    );
    rejects_config(r#"{"artm": {"theta0": 20}}"#, "$.artm.theta0");
    rejects_config(r#"{"heading_margin": 1.0}"#, "$.heading_margin");
    rejects_config(r#"{"deadlock_retry": 0.05}"#, "$.deadlock_retry");
    rejects_config(r#"{"control_period": 1e308}"#, "$.mission_steps");
    rejects_config(r#"{"desired_food": NaN}"#, "$.desired_food");
    rejects_config(r#"{"n_food": 100000000}"#, "$.n_food");
    rejects_config("[4.0, 0.75]", "JSON object");
    // Several broken rules in one file are reported together, on one line.
    rejects_config(
        r#"{"robot_radius": -1, "robot_speed": 0, "artm": {"alpha": 2}}"#,
        "$.robot_speed = 0",
    );
}

#[test]
fn missing_file_and_unknown_policy_exit_2() {
    let out = scratch("never.jsonl");
    let _ = std::fs::remove_file(&out);
    let o = bin()
        .args(["trace", "--config", "/no/such/config.json", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        err.contains("--config") && err.trim_end().lines().count() == 1,
        "{err}"
    );
    assert!(!out.exists());

    let o = bin()
        .args(["run", "--config"])
        .arg(fixture("paper-L4.json"))
        .args(["--policy", "bogus"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2));
    assert!(err.contains("bogus") && err.contains("policy"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
}

#[test]
fn a_missing_argument_is_named() {
    common::rejects(&["run", "--policy", "rtsm"], "--config <CONFIG>", None);
    common::rejects(&["merge"], "<SHARDS>", None);
}

fn replicate(extra: &[&str]) -> std::process::Output {
    bin()
        .args(["replicate", "--config"])
        .arg(fixture("paper-L4.json"))
        .args(["--policy", "rtsm,artm", "--runs", "8"])
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn replicate_is_independent_of_thread_count() {
    let one = replicate(&["--threads", "1"]);
    let two = replicate(&["--threads", "2"]);
    assert!(one.status.success() && two.status.success());
    assert!(!one.stdout.is_empty());
    assert_eq!(
        one.stdout, two.stdout,
        "tables differ between 1 and 2 threads"
    );
    let text = String::from_utf8_lossy(&one.stdout);
    assert!(text.contains("rtsm vs artm V_f  Welch p = "), "{text}");
}

#[test]
fn replicate_rejects_bad_input_with_exit_2() {
    let cfg = fixture("paper-L4.json");
    let cfg = cfg.to_str().unwrap();
    for (args, needle) in [
        (vec!["--runs", "0"], "--runs"),
        (vec!["--set", "camera_range"], "--set"),
        (vec!["--set", "nonsense=1"], "nonsense"),
        (vec!["--set", "camera_range=-1"], "$.camera_range"),
        (vec!["--policy", "rtsm,nope"], "nope"),
    ] {
        let mut full = vec!["replicate", "--config", cfg];
        full.extend(args);
        common::rejects(&full, needle, None);
    }
}

#[test]
fn a_repeated_policy_runs_once() {
    let o = replicate(&["--policy", "rtsm,artm,rtsm"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    let cells = text
        .lines()
        .filter(|l| l.starts_with("paper-L4") && l.contains(" rtsm ") && !l.contains(" vs "))
        .count();
    assert_eq!(cells, 1, "{text}");
}

#[test]
fn stepped_integrator_runs_and_bad_steps_exit_2() {
    let o = bin()
        .args([
            "run",
            "--json",
            "--policy",
            "rtsm",
            "--integrator",
            "stepped",
            "--config",
        ])
        .arg(fixture("ideal-L4.json"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["events"].as_u64().unwrap() > 100);
    // The stepped reference models the contact robot only: the foot-bot
    // of paper-L4 is refused, not run wrongly.
    for bad in [
        &["--integrator", "stepped"][..],
        &["--integrator", "stepped", "--dt", "0"][..],
        &["--integrator", "stepped", "--dt", "nan"][..],
        &["--dt", "0.1"][..],
        &["--integrator", "rk4"][..],
    ] {
        let o = bin()
            .args(["run", "--config"])
            .arg(fixture("paper-L4.json"))
            .args(bad)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{bad:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{bad:?}: {err}");
        assert!(
            err.contains("dt") || err.contains("integrator"),
            "{bad:?}: {err}"
        );
    }
}

#[test]
fn meanfield_writes_its_keys_and_rejects_bad_input() {
    let out = scratch("mf.json");
    let l4 = common::fixture("paper-L4.json");
    let o = common::bin()
        .args(["meanfield", "--config"])
        .arg(&l4)
        .args([
            "--policy",
            "artm",
            "--runs",
            "4",
            "--threads",
            "2",
            "--json",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("wait") && text.contains("solved in"),
        "{text}"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    for key in [
        "times",
        "states",
        "model",
        "sim_mean",
        "sim_ci95_lo",
        "sim_ci95_hi",
        "F_model",
        "F_sim_mean",
        "V_f_model",
        "V_f_sim",
        "errors",
        "model_in_phase",
        "F_model_in_phase",
        "clock_sd_s",
        "errors_in_phase",
        "V_f_mean_field",
        "verdict",
        "targets",
        "mean_trip_sim",
    ] {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
    // Issue 16's errors: F in items of F_d, the measures relative.
    for key in ["F", "F_relative", "V_f", "E_e", "E_e_abs", "m_v"] {
        assert!(v["errors"][key].as_f64().unwrap() >= 0.0, "errors.{key}");
    }
    let (m, s) = (
        v["V_f_model"].as_f64().unwrap(),
        v["V_f_sim"]["mean"].as_f64().unwrap(),
    );
    let e = v["errors"]["V_f"].as_f64().unwrap();
    assert!((e - (m - s).abs() / s).abs() < 1e-12, "errors.V_f = {e}");
    assert_eq!(
        v["verdict"]["V_f"].as_bool().unwrap(),
        e <= v["targets"]["measures"].as_f64().unwrap()
    );
    let times = v["times"].as_array().unwrap().len();
    assert_eq!(times, 1200);
    for s in v["states"].as_array().unwrap() {
        let s = s.as_str().unwrap();
        assert_eq!(v["model"][s].as_array().unwrap().len(), times);
        assert_eq!(v["sim_ci95_hi"][s].as_array().unwrap().len(), times);
        assert!(v["errors"][s].as_f64().unwrap() >= 0.0);
    }
    assert!(v["V_f_sim"]["ci95"].as_array().unwrap().len() == 2);
    // The runs' clock spread accumulates: it never shrinks.
    let sd: Vec<f64> = v["clock_sd_s"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(sd.len(), times);
    assert!(sd.windows(2).all(|w| w[1] >= w[0]) && sd[times - 1] > 0.0);

    let bad = scratch("mf-bad.json");
    let l4 = l4.to_str().unwrap();
    common::rejects(
        &[
            "meanfield",
            "--config",
            l4,
            "--runs",
            "1",
            "--json",
            bad.to_str().unwrap(),
        ],
        "--runs",
        Some(&bad),
    );
    common::rejects(
        &[
            "meanfield",
            "--config",
            "nope.json",
            "--json",
            bad.to_str().unwrap(),
        ],
        "nope.json",
        Some(&bad),
    );
    common::rejects(
        &["meanfield", "--config", l4, "--policy", "xyz"],
        "xyz",
        None,
    );
    common::rejects(
        &[
            "meanfield",
            "--config",
            l4,
            "--design",
            "--world",
            "nowhere",
            "--json",
            bad.to_str().unwrap(),
        ],
        "--world",
        Some(&bad),
    );
}

#[test]
fn meanfield_compares_one_design_world_as_a_cell() {
    // `--world` without `--design`: the single-cell comparison, with its
    // curves, on that world of the design (lhs-09: 6 robots).
    let out = scratch("mf-world.json");
    let l4 = common::fixture("paper-L4.json");
    let o = common::bin()
        .args(["meanfield", "--config"])
        .arg(&l4)
        .args(["--world", "lhs-09", "--runs", "2", "--quiet", "--json"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.starts_with("lhs-09 (around paper-L4) rtsm"), "{text}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert!(v["model"]["wait"].as_array().is_some_and(|a| !a.is_empty()));
    let l4 = l4.to_str().unwrap();
    let bad = scratch("mf-world-bad.json");
    for extra in [
        &["--world", "nowhere"][..],
        &["--world", "lhs-01", "--world", "lhs-02"],
    ] {
        let mut args = vec!["meanfield", "--config", l4, "--runs", "2"];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--json", bad.to_str().unwrap()]);
        common::rejects(&args, "--world", Some(&bad));
    }
}

#[test]
fn meanfield_design_judges_every_cell_and_keeps_its_output() {
    let out = scratch("design.json");
    let l4 = common::fixture("paper-L4.json");
    let o = common::bin()
        .args(["meanfield", "--config"])
        .arg(&l4)
        .args([
            "--design", "--world", "saturate", "--world", "lhs-02", "--runs", "3", "--quiet",
            "--json",
        ])
        .arg(&out)
        .output()
        .unwrap();
    // Exit 0 if every target is met, 1 if not; either way the table and
    // the JSON are complete.
    let code = o.status.code();
    assert!(code == Some(0) || code == Some(1), "{o:?}");
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("cells meeting each target (of 6)"), "{text}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(v["design_seed"].as_u64(), Some(16));
    assert_eq!(v["worlds"].as_array().unwrap().len(), 2);
    let cells = v["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 6, "2 worlds x 3 policies");
    let mut all_met = true;
    for c in cells {
        for key in ["F", "V_f", "E_e", "m_v", "wait"] {
            assert!(c["errors"][key].as_f64().is_some(), "{key}");
        }
        all_met &= ["occupancy", "F", "V_f", "E_e", "m_v"]
            .iter()
            .all(|k| c["verdict"][k].as_bool().unwrap());
    }
    let signs_ok = v["signs"]
        .as_array()
        .unwrap()
        .iter()
        .all(|s| s["check"]["ok"].as_bool().unwrap());
    assert_eq!(code == Some(0), all_met && signs_ok);
}

#[test]
fn single_run_commands_take_set_overrides() {
    let l3 = fixture("paper-L3.json");
    let l3 = l3.to_str().unwrap();
    let run = |extra: &[&str]| {
        let o = bin()
            .args(["run", "--json", "--policy", "rtsm", "--config", l3])
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()
    };
    let plain = run(&[]);
    let more = run(&["--set", "n_robots=20"]);
    assert_ne!(plain["config_hash"], more["config_hash"]);
    // m_v is avoidances over N_T: the override reached the run.
    let (m_v, avoid) = (more["m_v"].as_f64().unwrap(), more["avoidances"].as_f64());
    assert_eq!(m_v, avoid.unwrap() / 20.0);

    // trace and check with the same overrides agree; without them the
    // check fails on the config hash.
    let out = scratch("set.jsonl");
    let sets = ["--set", "n_robots=20", "--set", "artm.alpha=0.5"];
    let o = bin()
        .args(["trace", "--policy", "artm", "--config", l3, "--out"])
        .arg(&out)
        .args(sets)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let check = |extra: &[&str]| {
        bin()
            .args(["check", "--config", l3])
            .args(extra)
            .arg(&out)
            .output()
            .unwrap()
    };
    let o = check(&sets);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
    let o = check(&[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stdout).contains("config_hash"));

    // A sweep is for replicate and plot; bad keys and values name themselves.
    let never = scratch("never-set.jsonl");
    let never_s = never.to_str().unwrap();
    for (args, needle) in [
        (
            vec![
                "trace",
                "--config",
                l3,
                "--set",
                "n_robots=5,10",
                "--out",
                never_s,
            ],
            "one value per key",
        ),
        (
            vec!["run", "--config", l3, "--set", "n_robots=5,10"],
            "sweep",
        ),
        (
            vec!["check", "--config", l3, "--set", "n_robots=5,10", never_s],
            "sweep",
        ),
        (
            vec!["meanfield", "--config", l3, "--set", "n_robots=5,10"],
            "sweep",
        ),
        (
            vec!["run", "--config", l3, "--set", "camera_range"],
            "--set",
        ),
        (
            vec!["run", "--config", l3, "--set", "nonsense=1"],
            "nonsense",
        ),
        (
            vec![
                "trace",
                "--config",
                l3,
                "--set",
                "camera_range=-1",
                "--out",
                never_s,
            ],
            "$.camera_range",
        ),
    ] {
        common::rejects(&args, needle, Some(&never));
    }
}

#[test]
fn legs_splits_every_state_by_zone_and_rejects_an_unknown_world() {
    let l4 = common::fixture("paper-L4.json");
    let o = common::bin()
        .args(["legs", "--config"])
        .arg(&l4)
        .args(["--world", "saturate", "--runs", "2", "--quiet"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    for needle in [
        "saturate rtsm: 2 runs",
        "search",
        "delivery",
        "rim band",
        "model: trip",
    ] {
        assert!(text.contains(needle), "'{needle}' not in {text}");
    }
    let l4 = l4.to_str().unwrap();
    common::rejects(
        &["legs", "--config", l4, "--world", "nowhere"],
        "--world",
        None,
    );
}
