//! Bad input never panics: every truncation of a manifest, random values
//! at every field, random types, random bytes and huge sizes. Each yields an
//! error naming the field (or the line and column of broken JSON), and none
//! panics or runs.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

use proptest::prelude::*;
use serde_json::{Value, json};

use idmp::sweep::plan_from_text;

fn fig3d_text() -> String {
    std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("experiments/fig3d.json"),
    )
    .unwrap()
}

/// Plans `text` (never runs it); panics of the planner fail the test. On
/// error, the field must be named.
fn check(text: &str) -> Result<(), String> {
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        plan_from_text(Path::new("fuzz.json"), text)
    }));
    match outcome {
        Err(_) => Err(format!("panic on input: {text:.300}")),
        Ok(Ok(plan)) => {
            assert!(plan.sessions() <= idmp::sweep::MAX_SESSIONS);
            Ok(())
        }
        Ok(Err(e)) => {
            if e.field.is_empty() || e.reason.is_empty() {
                Err(format!("error without a field or reason: {e}"))
            } else {
                Ok(())
            }
        }
    }
}

#[test]
fn every_truncation_is_rejected_with_a_position() {
    let text = fig3d_text();
    for end in (0..text.len()).filter(|&i| text.is_char_boundary(i)) {
        let prefix = &text[..end];
        let result = plan_from_text(Path::new("cut.json"), prefix);
        let error = result.expect_err("a truncated manifest must not plan");
        assert!(
            error.reason.contains("line") || end == 0,
            "no position at {end}: {error}"
        );
    }
}

/// Every leaf path of a JSON value, as (pointer, value).
fn leaves(value: &Value, pointer: String, out: &mut Vec<String>) {
    match value {
        Value::Object(map) => {
            out.push(pointer.clone());
            for (k, v) in map {
                leaves(v, format!("{pointer}/{k}"), out);
            }
        }
        Value::Array(items) => {
            out.push(pointer.clone());
            for (i, v) in items.iter().enumerate() {
                leaves(v, format!("{pointer}/{i}"), out);
            }
        }
        _ => out.push(pointer),
    }
}

fn any_json() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::from),
        any::<i64>().prop_map(Value::from),
        any::<u64>().prop_map(Value::from),
        prop_oneof![
            Just(1e308),
            Just(-1e308),
            Just(5e-324),
            Just(0.0),
            Just(-0.0),
            -1e6f64..1e6
        ]
        .prop_map(Value::from),
        "[a-zA-Z*.\\[\\]0-9_]{0,12}".prop_map(Value::from),
    ];
    leaf.prop_recursive(3, 24, 4, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..4).prop_map(Value::Array),
            prop::collection::btree_map("[a-z_]{1,8}", inner, 0..4)
                .prop_map(|m| Value::Object(m.into_iter().collect())),
        ]
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1500, ..ProptestConfig::default() })]

    #[test]
    fn a_random_value_at_any_field_never_panics(pick in any::<prop::sample::Index>(), value in any_json()) {
        let base: Value = serde_json::from_str(&fig3d_text()).unwrap();
        let mut paths = Vec::new();
        leaves(&base, String::new(), &mut paths);
        let pointer = &paths[pick.index(paths.len())];
        let mut mutated = base.clone();
        if pointer.is_empty() {
            mutated = value;
        } else if let Some(slot) = mutated.pointer_mut(pointer) {
            *slot = value;
        }
        prop_assert!(check(&mutated.to_string()).is_ok(), "{}", check(&mutated.to_string()).unwrap_err());
    }

    #[test]
    fn random_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..200)) {
        let text = String::from_utf8_lossy(&bytes);
        prop_assert!(check(&text).is_ok());
    }

    #[test]
    fn random_sweep_sections_never_panic(sweep in any_json()) {
        let mut base: Value = serde_json::from_str(&fig3d_text()).unwrap();
        base["sweep"] = sweep;
        prop_assert!(check(&base.to_string()).is_ok());
    }
}

#[test]
fn sizes_that_would_not_fit_are_refused_with_an_estimate() {
    let mut m: Value = serde_json::from_str(&fig3d_text()).unwrap();
    m["sweep"]["grid"] = json!([
        { "parameter": "agents.P.mass", "range": { "start": 1, "stop": 2, "steps": 1000000 } },
        { "parameter": "agents.Q.mass", "range": { "start": 1, "stop": 2, "steps": 1000000 } }
    ]);
    let e = plan_from_text(Path::new("huge.json"), &m.to_string()).unwrap_err();
    assert!(
        e.reason.contains("1000000000000") && e.reason.contains("sessions"),
        "{e}"
    );
    // A trace request of terabytes, in a single experiment.
    let mut single: Value = serde_json::from_str(&fig3d_text()).unwrap();
    single.as_object_mut().unwrap().remove("sweep");
    single["traces"] = json!(true);
    single["max_learning_trials"] = json!(100000);
    single["parameters"] = json!({ "trial_samples": 1000000 });
    let e = plan_from_text(Path::new("traces.json"), &single.to_string()).unwrap_err();
    assert_eq!(e.field, "traces");
    assert!(e.reason.contains("GB"), "{e}");
    // Forcing tables that would not fit in memory.
    let mut long: Value = serde_json::from_str(&fig3d_text()).unwrap();
    long["parameters"] = json!({ "trial_samples": 1000000 });
    long["sweep"]["grid"][0]["values"] = json!([
        0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.7, 1.8,
        1.9, 2.0, 2.1, 2.2, 2.3, 2.4, 2.5, 2.6, 2.7, 2.8, 2.9, 3.0, 3.1, 3.2, 3.3, 3.4, 3.5, 3.6,
        3.7, 3.8, 3.9, 4.0, 4.1, 4.2, 4.3, 4.4, 4.5, 4.6, 4.7, 4.8, 4.9, 5.0
    ]);
    let e = plan_from_text(Path::new("long.json"), &long.to_string()).unwrap_err();
    assert!(e.reason.contains("GiB"), "{e}");
}
