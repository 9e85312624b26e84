//! The spatial grid is a pure accelerator: a run the same, byte for byte,
//! whatever the number of cells (docs/model.md section 6), on the paper's
//! world scaled up and on 400 random worlds.
//!
//! Method: the 4 m paper scenario scaled to 150 robots (side 12.6 m, the
//! paper's density; the bench's scaling rule), 300 s, three policies and
//! two seeds, traced with one cell (every query scans everything, no
//! crossing events) and with the automatic grid (21 x 21 cells and
//! thousands of cell-crossing events), with every invariant re-verified
//! after every event (non-overlap, the decision bound, grid membership).
//! The traces must be identical.

use kernel::trace::JsonLines;
use kernel::{Config, GridChoice, PolicyKind, RunOptions};

fn scaled(n: usize) -> Config {
    let base = Config::default();
    let s = n as f64 / base.n_robots as f64;
    Config {
        n_robots: n,
        arena_side: base.arena_side * s.sqrt(),
        nest_radius: base.nest_radius * s.sqrt(),
        n_food: (base.n_food as f64 * s).round() as usize,
        initial_food: base.initial_food * s,
        desired_food: base.desired_food * s,
        buffer_food: base.buffer_food * s,
        swarm_cost_per_step: base.swarm_cost_per_step * s,
        mission_steps: 3000,
        ..base
    }
}

fn trace(
    cfg: &Config,
    policy: PolicyKind,
    seed: u64,
    grid: GridChoice,
    check_invariants: bool,
) -> (Vec<u8>, u64, usize) {
    let mut sink = JsonLines::new(Vec::new());
    let opts = RunOptions {
        check_invariants,
        grid,
        ..RunOptions::default()
    };
    let res = kernel::run_policy(cfg, policy, seed, &mut sink, opts)
        .unwrap_or_else(|e| panic!("{policy} seed {seed} {grid:?}: {e}"));
    (
        sink.finish().expect("in memory"),
        res.cell_crossings,
        res.grid_cells,
    )
}

/// Panics with the first differing line unless the run is the same with
/// one cell and with the automatic grid (which must really be a grid).
fn assert_grid_free(cfg: &Config, policy: PolicyKind, seed: u64) {
    let (one, c1, k1) = trace(cfg, policy, seed, GridChoice::Cells(1), true);
    let (auto, c2, k2) = trace(cfg, policy, seed, GridChoice::Auto, true);
    assert_eq!((c1, k1), (0, 1));
    assert!(
        k2 > 10 && c2 > 1000,
        "{policy} seed {seed}: {k2} cells, {c2} crossings"
    );
    if one != auto {
        let first = String::from_utf8_lossy(&one)
            .lines()
            .zip(String::from_utf8_lossy(&auto).lines())
            .enumerate()
            .find(|(_, (a, b))| a != b)
            .map(|(i, (a, b))| format!("line {}:\n  one cell: {a}\n  grid:     {b}", i + 1))
            .unwrap_or_else(|| "one trace is a prefix of the other".into());
        panic!("{policy} seed {seed}: traces differ with the grid at {first}");
    }
}

#[test]
fn traces_do_not_depend_on_the_grid() {
    let cfg = scaled(150);
    cfg.validate().expect("scaled config is valid");
    for policy in PolicyKind::ALL {
        for seed in [1, 2] {
            assert_grid_free(&cfg, policy, seed);
        }
    }
}

/// Cells are sized for the robots and food queries span the camera's
/// range in whole cells: one ring each way at a 0.15 m camera, three at
/// 1 m (0.35 m cells). Both stay exact.
#[test]
fn traces_do_not_depend_on_the_grid_at_any_camera_range() {
    for camera_range in [0.15, 1.0] {
        let cfg = Config {
            camera_range,
            ..scaled(150)
        };
        cfg.validate().expect("scaled config is valid");
        assert_grid_free(&cfg, PolicyKind::Rtsm, 3);
    }
}

/// The paper's own worlds (15 robots: 11 x 11 cells of 0.36 m in the 4 m
/// arena, 8 x 8 of 0.375 m in the 3 m one, since `GRID_MIN_ROBOTS` is 10),
/// the whole 1200 s mission, every policy: the same with one cell.
#[test]
fn the_paper_worlds_do_not_depend_on_the_grid() {
    for (name, cells) in [("paper-L4.json", 11), ("paper-L3.json", 8)] {
        let cfg = swarm_tests::fixture(name);
        for policy in PolicyKind::ALL {
            let (one, _, _) = trace(&cfg, policy, 1, GridChoice::Cells(1), true);
            let (auto, crossings, k) = trace(&cfg, policy, 1, GridChoice::Auto, true);
            assert_eq!(k, cells, "{name} {policy}");
            assert!(crossings > 500, "{name} {policy}: {crossings} crossings");
            assert!(one == auto, "{name} {policy}: traces differ with the grid");
        }
    }
}

/// Random worlds of 10-203 robots (arena side, nest, camera 0.15-1 m, food
/// count and policy drawn from `k`), 200 s each, one cell against the
/// automatic grid. Before a drawn decision candidate was kept until its
/// tick, 23 of 400 such worlds (then of 64-203 robots) differed: a waiting
/// robot re-predicted for a stale pair event in its slot drew afresh, and
/// which slot holds a pair event depends on the cell crossings
/// (docs/model.md section 6).
#[test]
fn random_worlds_do_not_depend_on_the_grid() {
    let mut differ = Vec::new();
    for k in 0..400u64 {
        let mut z = k.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(777);
        let mut next = || {
            z = z
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (z >> 11) as f64 / (1u64 << 53) as f64
        };
        let base = Config::default();
        let n = 10 + (next() * 194.0) as usize;
        let side =
            base.arena_side * (n as f64 / base.n_robots as f64).sqrt() * (0.7 + 0.6 * next());
        let cfg = Config {
            n_robots: n,
            arena_side: side,
            nest_radius: (base.nest_radius * (n as f64 / 15.0).sqrt()).min(0.4 * side),
            camera_range: 0.15 + 0.85 * next(),
            n_food: 5 + (next() * 60.0) as usize,
            mission_steps: 2000,
            ..base
        };
        if cfg.validate().is_err() {
            continue;
        }
        let policy = PolicyKind::ALL[(k % 3) as usize];
        let seed = k * 7919 + 13;
        let (one, _, _) = trace(&cfg, policy, seed, GridChoice::Cells(1), false);
        let (auto, _, _) = trace(&cfg, policy, seed, GridChoice::Auto, false);
        if one != auto {
            differ.push(k);
        }
    }
    assert!(
        differ.is_empty(),
        "{} worlds differ: {differ:?}",
        differ.len()
    );
}
