//! The spatial grid is a pure accelerator: a run is the same, byte for
//! byte, whatever the number of cells (docs/model.md section 6).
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

fn trace(cfg: &Config, policy: PolicyKind, seed: u64, grid: GridChoice) -> (Vec<u8>, u64, usize) {
    let mut sink = JsonLines::new(Vec::new());
    let opts = RunOptions {
        check_invariants: true,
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
    let (one, c1, k1) = trace(cfg, policy, seed, GridChoice::Cells(1));
    let (auto, c2, k2) = trace(cfg, policy, seed, GridChoice::Auto);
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
