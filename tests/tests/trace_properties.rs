//! Every kernel property (see `kernel::trace_check`) on the paper's
//! fixtures and on random worlds: random seeds, arena sides, robot counts
//! and crowded nests, for all three policies. Every run also re-verifies
//! the world after each event (`RunOptions::check_invariants`: N_w of
//! eq. 5 equals the robots in Wait, no overlap, walls, ledger).

use kernel::{Config, PolicyKind};
use proptest::prelude::*;
use swarm_tests::{fixture, run_and_check, traced_run};

#[test]
fn paper_fixtures_seeds_1_to_5_pass_every_property() {
    for name in ["paper-L4.json", "paper-L3.json"] {
        let cfg = fixture(name);
        for policy in PolicyKind::ALL {
            for seed in 1..=5 {
                let (res, stats) = run_and_check(&cfg, policy, seed);
                // Bodies touch (and slide) exactly at 2r, to rounding.
                let floor =
                    2.0 * cfg.robot_radius - kernel::trace_check::Limits::default().length_tol;
                assert!(stats.min_pair_distance >= floor, "{name} seed {seed}");
                let (inc, closed) = res.ledger_identity;
                assert!(
                    (inc - closed).abs() <= 1e-9 * closed.abs().max(cfg.food_energy),
                    "{name} seed {seed}: ledger {inc} vs {closed}"
                );
            }
        }
    }
}

#[test]
fn same_inputs_give_byte_identical_traces() {
    let cfg = fixture("paper-L3.json");
    for seed in [1, 99, u64::MAX] {
        let (_, a) = traced_run(&cfg, PolicyKind::Frtm, seed);
        let (_, b) = traced_run(&cfg, PolicyKind::Frtm, seed);
        assert!(a == b, "seed {seed}: traces differ");
    }
    let (_, a) = traced_run(&cfg, PolicyKind::Frtm, 1);
    let (_, b) = traced_run(&cfg, PolicyKind::Frtm, 2);
    assert!(a != b, "different seeds should give different runs");
}

/// A random world: arena side, robot count up to a full nest, sensing gap,
/// food count; missions shortened to 600 s to keep the suite fast.
fn world() -> impl Strategy<Value = Config> {
    (
        2.2f64..6.0,
        0.0f64..1.0,
        0.01f64..0.1,
        1usize..40,
        0.5f64..1.0,
    )
        .prop_map(|(side, fill, gap, food, nest_r)| {
            let mut c = Config {
                arena_side: side,
                sensing_gap: gap,
                n_food: food,
                nest_radius: nest_r.min(0.45 * side),
                mission_steps: 6000,
                ..Config::default()
            };
            let sites = c.start_sites().len().max(1);
            // fill near 1 gives crowded nests: every start site taken.
            c.n_robots = ((fill * sites as f64).ceil() as usize).clamp(1, sites);
            // Random placement fills a nest to 45 %; fuller ones start on the lattice.
            if c.validate().is_err() {
                c.start_placement = kernel::config::StartPlacement::Lattice;
            }
            c
        })
}

proptest! {
    // Failures are kept beside this file (trace_properties.regressions)
    // and re-run first; the panic message also prints the whole config.
    #![proptest_config(ProptestConfig {
        cases: 64,
        failure_persistence: Some(Box::new(
            proptest::test_runner::FileFailurePersistence::WithSource("regressions"),
        )),
        .. ProptestConfig::default()
    })]

    #[test]
    fn random_worlds_pass_every_property(
        cfg in world(),
        seed in any::<u64>(),
        policy in prop::sample::select(PolicyKind::ALL.to_vec()),
    ) {
        prop_assume!(cfg.validate().is_ok());
        run_and_check(&cfg, policy, seed);
    }

    #[test]
    fn crowded_nests_pass_every_property(
        side in 2.0f64..3.5,
        seed in any::<u64>(),
        policy in prop::sample::select(PolicyKind::ALL.to_vec()),
    ) {
        let cfg = crowded_nest(side);
        prop_assume!(cfg.validate().is_ok());
        run_and_check(&cfg, policy, seed);
    }
}

/// A crowded nest where a robot, sliding along a neighbour, grabs its item
/// at a tick 4e-8 s before touching it (the tick slack): found by a scan
/// of random crowded nests; the checker once called it a grab from afar.
#[test]
fn grab_at_a_tick_within_the_slack_is_a_touch() {
    run_and_check(
        &crowded_nest(2.835157634442207),
        PolicyKind::Rtsm,
        3461366845027071274,
    );
}

/// The default world in an arena of `side`, 600 s, with every site of the
/// start lattice taken (random placement cannot fill a nest that full).
fn crowded_nest(side: f64) -> Config {
    let mut cfg = Config {
        arena_side: side,
        mission_steps: 6000,
        start_placement: kernel::config::StartPlacement::Lattice,
        ..Config::default()
    };
    cfg.n_robots = cfg.start_sites().len();
    cfg
}

/// The checker is not vacuous: each kind of corruption of a good trace is caught.
#[test]
fn checker_catches_corrupted_traces() {
    use kernel::trace::{self, Record};
    use kernel::trace_check::{check, Limits};
    let cfg = fixture("paper-L4.json");
    let (_, bytes) = traced_run(&cfg, PolicyKind::Rtsm, 3);
    let good = trace::parse(std::str::from_utf8(&bytes).unwrap()).unwrap();
    assert!(check(&good, &cfg, Limits::default()).is_ok());

    let fails = |name: &str, mutate: &dyn Fn(&mut Vec<Record>), needle: &str| {
        let mut bad = good.clone();
        mutate(&mut bad);
        let errs = check(&bad, &cfg, Limits::default()).expect_err(name);
        assert!(
            errs.iter().any(|e| e.contains(needle)),
            "{name}: no error mentions '{needle}': {errs:?}"
        );
    };
    let first_segment_of = |recs: &mut Vec<Record>, robot: usize| -> usize {
        recs.iter()
            .position(|r| matches!(r, Record::Segment(s) if s.robot == robot))
            .unwrap()
    };
    fails(
        "final F off by one item",
        &|r| {
            if let Some(Record::Summary(s)) = r.last_mut() {
                s.final_f += 1.0;
            }
        },
        "ledger identity",
    );
    fails(
        "robot 1 starts on robot 0",
        &|r| {
            let (a, b) = (first_segment_of(r, 0), first_segment_of(r, 1));
            let p = match &r[a] {
                Record::Segment(s) => s.p0,
                _ => unreachable!(),
            };
            if let Record::Segment(s) = &mut r[b] {
                s.p0 = [p[0] + 0.01, p[1]];
            }
        },
        "apart",
    );
    fails(
        "a robot through the wall",
        &|r| {
            let k = first_segment_of(r, 2);
            if let Record::Segment(s) = &mut r[k] {
                s.p0 = [-1.0, 2.0];
            }
        },
        "outside the walls",
    );
    fails(
        "an arrow Fig. 1 does not have",
        &|r| {
            let k = r
                .iter()
                .position(
                    |x| matches!(x, Record::Segment(s) if s.state == kernel::world::State::Deposit),
                )
                .unwrap();
            if let Record::Segment(s) = &mut r[k] {
                s.state = kernel::world::State::Search;
            }
        },
        "not an arrow",
    );
    fails(
        "events out of order",
        &|r| {
            let ks: Vec<usize> = r
                .iter()
                .enumerate()
                .filter(|(_, x)| matches!(x, Record::Event(_)))
                .map(|(i, _)| i)
                .take(40)
                .collect();
            r.swap(ks[5], ks[35]);
        },
        "decrease",
    );
    fails(
        "an extra avoidance",
        &|r| {
            if let Some(Record::Summary(s)) = r.last_mut() {
                s.avoidances += 1;
            }
        },
        "avoid events",
    );
    // Version 2: a rotation that lasts, given a velocity; one at twice
    // the wheels' rate; one whose heading no longer meets its neighbours'.
    let lasting_turn = |recs: &Vec<Record>| -> usize {
        recs.iter()
            .position(|x| {
                matches!(x, Record::Segment(s)
                    if s.omega.unwrap_or(0.0) != 0.0 && s.t1 > s.t0 + 0.05)
            })
            .expect("the foot-bot turns in place")
    };
    fails(
        "a rotating robot that moves",
        &|r| {
            let k = lasting_turn(r);
            if let Record::Segment(s) = &mut r[k] {
                s.v = [0.01, 0.0];
            }
        },
        "while translating",
    );
    fails(
        "a rotation too fast",
        &|r| {
            let k = lasting_turn(r);
            if let Record::Segment(s) = &mut r[k] {
                s.omega = s.omega.map(|w| w.signum() * 2.0 * cfg.turn_rate());
            }
        },
        "above the turn rate",
    );
    fails(
        "a heading that jumps at a rotation's end",
        &|r| {
            let k = lasting_turn(r);
            if let Record::Segment(s) = &mut r[k] {
                s.heading = s.heading.map(|h| h + 0.05);
            }
        },
        "heading jumps",
    );
}
