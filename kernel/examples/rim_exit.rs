//! How long a departure takes to leave the nest past a crowd standing on
//! its rim (`kernel::scene::rim_exit`), by crowd size: m robots and the
//! leaver evenly spaced on the ring where arrivals stand, no items, no
//! other searchers, 200 seeds each, followed until the leaver's centre is
//! a body width beyond that ring (past the crowd) or T2 has passed. Usage:
//! `cargo run --release -p kernel --example rim_exit -- CONFIG.json`
//! (docs/model.md 13.6).

use kernel::geometry::Vec2;
fn main() {
    let Some(path) = std::env::args().nth(1) else {
        eprintln!("usage: rim_exit CONFIG.json");
        std::process::exit(2);
    };
    let cfg = match std::fs::read_to_string(&path)
        .map_err(|e| e.to_string())
        .and_then(|t| kernel::Config::from_json(&t).map_err(|e| e.to_string()))
    {
        Ok(cfg) => cfg,
        Err(e) => {
            eprintln!("{path}: {e}");
            std::process::exit(2);
        }
    };
    let c = Vec2::from(cfg.nest_center());
    let ring = cfg.nest_radius - cfg.ground_sensors[0][0];
    let t2 = cfg.t2_steps as f64 * cfg.control_period;
    for m in [0usize, 2, 4, 8, 12, 16] {
        // Neighbours on the ring no closer than two bodies and the start's
        // clearance, or the crowd does not fit.
        let chord = 2.0 * ring * (std::f64::consts::PI / (m + 1) as f64).sin();
        if m > 0 && chord < 2.0 * cfg.robot_radius + cfg.start_clearance {
            println!("standing {m:2}: does not fit on the ring ({chord:.3} m apart)");
            continue;
        }
        let mut out = Vec::new();
        let mut av = 0u64;
        for seed in 1..=200u64 {
            // m standing plus the leaver, evenly spaced, rotated by the seed.
            let phase = seed as f64 * 0.618;
            let sites: Vec<Vec2> = (0..=m)
                .map(|k| {
                    let a = phase + k as f64 * std::f64::consts::TAU / (m + 1) as f64;
                    c + Vec2::new(a.cos(), a.sin()) * ring
                })
                .collect();
            let e = match kernel::scene::rim_exit(
                &cfg,
                &sites,
                ring + 2.0 * cfg.robot_radius,
                t2,
                seed,
            ) {
                Ok(e) => e,
                Err(e) => {
                    eprintln!("{m} standing, seed {seed}: {e}");
                    std::process::exit(1);
                }
            };
            out.push(e.out_s.unwrap_or(f64::INFINITY));
            av += e.avoidances;
        }
        let n = out.len() as f64;
        let p = |x: f64| out.iter().filter(|&&t| t > x).count() as f64 / n;
        let mut s = out.clone();
        s.sort_by(f64::total_cmp);
        println!(
            "standing {m:2}: median {:.1} s, P(>10) {:.3}, P(>40) {:.3}, P(>100) {:.3}, never {:.3}, avoidances {:.2}",
            s[s.len() / 2], p(10.0), p(40.0), p(100.0), p(t2 - 1e-9), av as f64 / n
        );
    }
}
