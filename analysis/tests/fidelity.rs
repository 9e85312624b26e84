//! The kernel's robot against the ARGoS physics reference (issue 13).
//!
//! Sample: every cell of `fixtures/argos/` (RTSM and ARTM; L = 4 m and
//! L = 3 m with a 0.5 m camera, 100 reference runs each; the camera sweep
//! at 0.15 m (100 reference runs each) and 1.0 m (41 each) in both arenas:
//! 12 cells)
//! beside 100 kernel runs per cell, seeds 1..=100, on
//! `fixtures/argos-L4.json` / `argos-L3.json` (the sweep by
//! `camera_range`). Eleven quantities per cell: V_f, E_e, m_v, mean trip,
//! trips per run, share of successful trips, Wait share, rotating share of
//! moving time, avoidances in the nest / rim band (0.75-1.0 m from the
//! centre) / outside.
//!
//! Statistic, per quantity and cell: d = kernel mean - reference mean and
//! z = |d| / sqrt(se_kernel^2 + se_reference^2) (Welch). A quantity fails
//! when |d| exceeds its tolerance (10 % of the reference mean; E_e 0.01
//! absolute) *and* z > 3. Fixed seeds: the outcome is deterministic.
//!
//! Power: the same rule on the idealised contact robot (`ideal-L4.json`,
//! instant turns) must fail the L = 4 m, 0.5 m cells, so the test can tell
//! a robot that does not turn like a foot-bot from one that does.

mod common;
use common::{bin, fixture, root, scratch};

fn fidelity(configs: &[&str], extra: &[&str], json: &std::path::Path) -> std::process::Output {
    let mut cmd = bin();
    cmd.current_dir(root()).arg("fidelity");
    for c in configs {
        cmd.arg("--config").arg(fixture(c));
    }
    cmd.args(["--runs", "100", "--quiet"])
        .args(extra)
        .arg("--json")
        .arg(json)
        .output()
        .unwrap()
}

fn cells(json: &std::path::Path) -> Vec<serde_json::Value> {
    let text = std::fs::read_to_string(json).expect("fidelity wrote its JSON");
    serde_json::from_str::<Vec<serde_json::Value>>(&text).unwrap()
}

#[test]
fn every_reference_cell_within_tolerance() {
    let json = scratch("fidelity", "all.json");
    let o = fidelity(&["argos-L4.json", "argos-L3.json"], &[], &json);
    let table = String::from_utf8_lossy(&o.stdout);
    let cells = cells(&json);
    assert_eq!(cells.len(), 12, "{table}");
    let mut failures = Vec::new();
    for c in &cells {
        let rows = c["rows"].as_array().unwrap();
        assert_eq!(rows.len(), 11);
        assert_eq!(c["kernel_runs"], 100);
        for r in rows.iter().filter(|r| !r["pass"].as_bool().unwrap()) {
            failures.push(format!(
                "{}: {} reference {:.4} kernel {:.4} ({:+.1} %, z {:.1})",
                c["cell"].as_str().unwrap(),
                r["quantity"].as_str().unwrap(),
                r["reference"].as_f64().unwrap(),
                r["kernel"].as_f64().unwrap(),
                100.0 * r["relative"].as_f64().unwrap(),
                r["z"].as_f64().unwrap()
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} quantities beyond tolerance and 3 standard errors:\n{}\n{table}",
        failures.len(),
        failures.join("\n")
    );
    // The command's own verdict is the same rule.
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn the_idealised_robot_fails_the_reference() {
    let json = scratch("fidelity", "ideal.json");
    let o = fidelity(
        &["ideal-L4.json", "ideal-L3.json"],
        &["--camera", "0.5", "--set", "camera_range=0.5"],
        &json,
    );
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let cells = cells(&json);
    assert_eq!(cells.len(), 4);
    for c in cells.iter().filter(|c| c["arena_side"] == 4.0) {
        let failed: Vec<&str> = c["rows"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|r| !r["pass"].as_bool().unwrap())
            .map(|r| r["quantity"].as_str().unwrap())
            .collect();
        assert!(
            failed.contains(&"rotating_share") && failed.contains(&"mean_trip_s"),
            "{}: {failed:?}",
            c["cell"]
        );
    }
}
