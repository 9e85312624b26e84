//! The config loader never panics: arbitrary JSON and mutated valid configs,
//! 100,000 cases in all (proptest), each a clean `Ok` or `Err`. A config that
//! loads is also valid to build a world from. The longer, coverage-guided
//! `cargo fuzz` target is `fuzz/fuzz_targets/config.rs` (README).

use kernel::Config;
use proptest::prelude::*;
use serde_json::{Map, Value};

fn any_json() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::Bool),
        any::<i64>().prop_map(Value::from),
        any::<u64>().prop_map(Value::from),
        any::<f64>()
            .prop_map(|f| serde_json::Number::from_f64(f).map_or(Value::Null, Value::Number)),
        "[a-z_.]{0,12}".prop_map(Value::String),
    ];
    leaf.prop_recursive(3, 24, 6, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..6).prop_map(Value::Array),
            prop::collection::btree_map("[a-z_]{1,16}", inner, 0..6)
                .prop_map(|m| Value::Object(m.into_iter().collect::<Map<_, _>>())),
        ]
    })
}

fn field_names() -> Vec<String> {
    let v = serde_json::to_value(Config::default()).unwrap();
    v.as_object().unwrap().keys().cloned().collect()
}

/// A fixture with one field replaced by an arbitrary value (often the right
/// type with a wild value), or removed, or a nested field mutated.
fn mutated_fixture() -> impl Strategy<Value = String> {
    let names = field_names();
    let n = names.len();
    (0..n, any_json(), any::<f64>(), 0u8..4).prop_map(move |(k, json, x, mode)| {
        let mut v = serde_json::to_value(Config::default()).unwrap();
        let obj = v.as_object_mut().unwrap();
        let key = names[k].clone();
        match mode {
            0 => {
                obj.insert(key, json);
            }
            1 => {
                obj.remove(&key);
            }
            2 => {
                let num = serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number);
                obj.insert(key, num);
            }
            _ => {
                if let Some(Value::Object(inner)) = obj.get_mut("artm") {
                    inner.insert("theta0".into(), json);
                }
            }
        }
        v.to_string()
    })
}

fn loads_cleanly(text: &str) {
    match Config::from_json(text) {
        Ok(cfg) => {
            assert!(cfg.validate().is_ok());
            if cfg.start_placement == kernel::config::StartPlacement::Lattice {
                assert!(cfg.start_sites().len() >= cfg.n_robots);
            }
            if cfg.n_robots <= 1000 && cfg.n_food <= 1000 {
                // Random placement may fail (a clear error, RunError::Placement),
                // never panic; when it succeeds every robot is placed.
                if let Some(w) = kernel::world::World::new(&cfg, 1) {
                    assert_eq!(w.robots.len(), cfg.n_robots);
                }
            }
        }
        Err(e) => assert!(!e.to_string().is_empty()),
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 50_000, .. ProptestConfig::default() })]

    #[test]
    fn arbitrary_json_never_panics(v in any_json()) {
        loads_cleanly(&v.to_string());
    }

    #[test]
    fn mutated_valid_configs_never_panic(text in mutated_fixture()) {
        loads_cleanly(&text);
    }
}

#[test]
fn arbitrary_bytes_never_panic() {
    for text in [
        "",
        "{",
        "}",
        "[]",
        "null",
        "{\"n_robots\": 1e400}",
        "{\"n_robots\": -1}",
        "{\"arena_side\": 1e308, \"nest_radius\": 1e307}",
        "\u{feff}{}",
        "{\"robot_radius\": 1e-300, \"sensing_gap\": 0, \"nest_radius\": 1e6, \"arena_side\": 1e7}",
    ] {
        loads_cleanly(text);
    }
}
