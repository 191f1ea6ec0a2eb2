//! Bad manifests are rejected with the file and the field named.

use std::path::{Path, PathBuf};

use idmp::manifest::{RawExperiment, load_experiment, parse_json};
use serde_json::{Value, json};

fn fig2() -> Value {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("experiments/fig2.json");
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Validates `manifest` as if read from `bad.json`; returns the error's field and message.
fn rejection(manifest: &Value) -> (String, String) {
    let file = Path::new("bad.json");
    let result =
        parse_json::<RawExperiment>(file, &manifest.to_string()).and_then(|raw| raw.validate(file));
    let error = result.expect_err("manifest must be rejected");
    let message = error.to_string();
    assert!(
        message.starts_with("bad.json: "),
        "names the file: {message}"
    );
    (error.field, message)
}

/// Sets the field at `pointer` (object keys are created, array items must exist).
fn with(mut manifest: Value, pointer: &str, value: Value) -> Value {
    let mut target = &mut manifest;
    for part in pointer.trim_start_matches('/').split('/') {
        target = match part.parse::<usize>() {
            Ok(index) => &mut target[index],
            Err(_) => &mut target[part],
        };
    }
    *target = value;
    manifest
}

#[test]
fn the_shipped_manifests_are_valid() {
    for name in ["fig1", "fig2", "fig2_master_slave", "fig3"] {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("experiments")
            .join(format!("{name}.json"));
        let experiment = load_experiment(&path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(experiment.name, name);
    }
}

#[test]
fn out_of_range_values_name_their_field() {
    let cases = [
        ("/agents/P/mass", json!(-1.0), "agents.P.mass"),
        ("/agents/Q/mass", json!(0.0), "agents.Q.mass"),
        (
            "/agents/P/learning_rate",
            json!(-0.1),
            "agents.P.learning_rate[0]",
        ),
        (
            "/agents/Q/learning_rate",
            json!([0, -1, 0]),
            "agents.Q.learning_rate[1]",
        ),
        (
            "/obstacles/0/on_planned_path/agent",
            json!("R"),
            "obstacles[0].on_planned_path.agent",
        ),
        (
            "/obstacles/1/on_planned_path/fraction",
            json!(-0.5),
            "obstacles[1].on_planned_path.fraction",
        ),
        ("/max_learning_trials", json!(0), "max_learning_trials"),
    ];
    for (pointer, value, field) in cases {
        let (got, message) = rejection(&with(fig2(), pointer, value));
        assert_eq!(got, field, "{message}");
    }
    let mut m = fig2();
    m["parameters"] = json!({ "filter": 1.5 });
    assert_eq!(rejection(&m).0, "parameters.filter");
    m["parameters"] = json!({ "alpha": 0 });
    assert_eq!(rejection(&m).0, "parameters.alpha");
    m["parameters"] = json!({ "trial_samples": 0 });
    assert_eq!(rejection(&m).0, "parameters.trial_samples");
    let mut m = fig2();
    m["agents"]["P"]["weights"] = json!({ "y": { "values": [1, 2, 3] } });
    let (field, message) = rejection(&m);
    assert_eq!(field, "agents.P.weights.y.values");
    assert!(message.contains("one weight per kernel (10)"), "{message}");
    m["agents"]["P"]["weights"] = json!({ "y": { "values": [1,2,3,4,5,6,7,8,9,10], "bumps": [] } });
    assert_eq!(rejection(&m).0, "agents.P.weights.y");
    m["agents"]["P"]["weights"] =
        json!({ "y": { "bumps": [{ "height": 1, "centre": 0.5, "width": 0 }] } });
    assert_eq!(rejection(&m).0, "agents.P.weights.y.bumps[0].width");
    let mut m = fig2();
    m["obstacles"] =
        json!([{ "at": [1, 2, 3], "on_planned_path": { "agent": "P", "fraction": 0.1 } }]);
    assert_eq!(rejection(&m).0, "obstacles[0]");
    m["kernels"] = json!({ "count": 0 });
    assert_eq!(rejection(&m).0, "kernels.count");
    m["kernels"] = json!({ "centres": [0, 1], "widths": [0.1] });
    assert_eq!(rejection(&m).0, "kernels.widths");
}

#[test]
fn unknown_fields_and_wrong_types_name_their_path() {
    let mut m = fig2();
    m["agents"]["P"]["masss"] = json!(1.0);
    let (field, message) = rejection(&m);
    assert_eq!(field, "agents.P.masss");
    assert!(message.contains("unknown field"), "{message}");
    let (field, _) = rejection(&with(fig2(), "/agents/Q/start", json!([0, "a", 0])));
    assert_eq!(field, "agents.Q.start[1]");
    let (field, _) = rejection(&with(fig2(), "/traces", json!("yes")));
    assert_eq!(field, "traces");
    let mut m = fig2();
    m["agents"]["P"]["learns"] = json!(["w"]);
    assert_eq!(rejection(&m).0, "agents.P.learns[0]");
    let mut m = fig2();
    m.as_object_mut().unwrap().remove("agents");
    assert!(rejection(&m).1.contains("missing field `agents`"));
}

#[test]
fn broken_json_names_line_and_column() {
    let file = Path::new("broken.json");
    let error =
        parse_json::<RawExperiment>(file, "{\n  \"agents\": {\n    \"P\": { \"start\": [1, 2,\n")
            .unwrap_err();
    let message = error.to_string();
    assert!(message.starts_with("broken.json"), "{message}");
    assert!(message.contains("line 4"), "{message}");
    let missing = load_experiment(Path::new("/nonexistent/idmp.json")).unwrap_err();
    assert!(missing.to_string().contains("cannot read the manifest"));
}

#[test]
fn bad_obstacle_shapes_name_their_field() {
    let obstacle = |o: Value| with(fig2(), "/obstacles/0", o);
    let cases = [
        (
            json!({ "at": [1, 2, 3], "shape": "sphere", "radius": -1 }),
            "obstacles[0].radius",
        ),
        (
            json!({ "at": [1, 2, 3], "shape": "sphere" }),
            "obstacles[0].radius",
        ),
        (
            json!({ "at": [1, 2, 3], "shape": "box", "half_sizes": [1, -2, 3] }),
            "obstacles[0].half_sizes.y",
        ),
        (
            json!({ "at": [1, 2, 3], "shape": "box" }),
            "obstacles[0].half_sizes",
        ),
        (
            json!({ "at": [1, 2, 3], "shape": "cylinder", "radius": 2 }),
            "obstacles[0].half_height",
        ),
        (
            json!({ "at": [1, 2, 3], "shape": "cylinder", "radius": 2, "half_height": -0.5 }),
            "obstacles[0].half_height",
        ),
        (
            json!({ "at": [1, 2, 3], "radius": 2 }),
            "obstacles[0].radius",
        ),
        (
            json!({ "at": [1, 2, 3], "shape": "sphere", "radius": 1, "half_height": 1 }),
            "obstacles[0].half_height",
        ),
        (
            json!({ "at": [1, 2, 3], "offset": [0, 0, 1] }),
            "obstacles[0].offset",
        ),
    ];
    for (value, field) in cases {
        let (got, message) = rejection(&obstacle(value.clone()));
        assert_eq!(got, field, "{value}: {message}");
    }
    // An unknown shape is a parse error naming the field's path.
    let (_, message) = rejection(&obstacle(json!({ "at": [1, 2, 3], "shape": "cone" })));
    assert!(message.contains("obstacles"), "{message}");
}

#[test]
fn an_offset_moves_an_on_path_obstacle_by_exactly_the_offset() {
    let plain =
        load_experiment(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("experiments/fig2.json"))
            .unwrap();
    let manifest = with(fig2(), "/obstacles/0/offset", json!([1.5, -2.0, 4.0]));
    let file = Path::new("offset.json");
    let moved = parse_json::<RawExperiment>(file, &manifest.to_string())
        .and_then(|raw| raw.validate(file))
        .unwrap();
    let (a, b) = (plain.scenario.obstacles[0], moved.scenario.obstacles[0]);
    for (i, offset) in [1.5, -2.0, 4.0].into_iter().enumerate() {
        assert_eq!(b.centre[i], a.centre[i] + offset);
    }
    assert_eq!(moved.scenario.obstacles[1], plain.scenario.obstacles[1]);
}

#[test]
fn rigid_and_replay_agents_refuse_what_they_cannot_have() {
    let replay = json!({ "kind": "replay", "path": [[0, 25, 0], [1, 25, 0], [2, 25, 0]] });
    let cases = [
        (
            with(fig2(), "/agents/P/kind", json!("rigid")),
            "agents.P.learning_rate",
        ),
        (
            with(
                with(
                    with(fig2(), "/agents/P/kind", json!("rigid")),
                    "/agents/P/learning_rate",
                    json!(0),
                ),
                "/agents/P/learns",
                json!(["y"]),
            ),
            "agents.P.learns",
        ),
        (
            with(fig2(), "/agents/P", json!({ "kind": "replay" })),
            "agents.P.path",
        ),
        (
            with(
                fig2(),
                "/agents/P",
                json!({ "kind": "replay", "path": [[0, 25, 0]] }),
            ),
            "agents.P.path",
        ),
        (
            with(
                fig2(),
                "/agents/P",
                json!({ "kind": "replay", "path": [[0, 25, 0], [1, "x", 0]] }),
            ),
            "agents.P.path[1][1]",
        ),
        (
            with(
                with(fig2(), "/agents/P", replay.clone()),
                "/agents/P/goal",
                json!([1, 2, 3]),
            ),
            "agents.P.goal",
        ),
        (
            with(
                with(fig2(), "/agents/P", replay.clone()),
                "/agents/P/learning_rate",
                json!(0.1),
            ),
            "agents.P.learning_rate",
        ),
        (
            with(
                with(fig2(), "/agents/P", replay.clone()),
                "/agents/P/gamma_vision",
                json!(1),
            ),
            "agents.P.gamma_vision",
        ),
        (
            with(
                with(fig2(), "/agents/P", replay.clone()),
                "/agents/P/weights",
                json!({ "y": { "bumps": [{ "height": 1, "centre": 0.5, "width": 0.1 }] } }),
            ),
            "agents.P.weights",
        ),
        (
            with(fig2(), "/agents/P/path", json!([[0, 0, 0], [1, 1, 1]])),
            "agents.P.path",
        ),
    ];
    for (manifest, field) in cases {
        let file = Path::new("bad.json");
        let error = parse_json::<RawExperiment>(file, &manifest.to_string())
            .and_then(|raw| raw.validate(file))
            .expect_err("must be rejected");
        assert!(
            error.field == field || error.to_string().contains(field),
            "{field}: {error}"
        );
    }
    // A well-formed replay is valid, starts at its first row and has no goal of its own.
    let ok = with(fig2(), "/agents/P", replay);
    let file = Path::new("ok.json");
    let experiment = parse_json::<RawExperiment>(file, &ok.to_string())
        .and_then(|raw| raw.validate(file))
        .unwrap();
    assert_eq!(experiment.scenario.agents[0].start, [0.0, 25.0, 0.0]);
}
