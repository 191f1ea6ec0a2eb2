//! The figures' data: each figure is built from a run folder's tables by a
//! function that returns its panels and series (`idmp::plots::*_figure`),
//! and these tests check that data against the tables, not the pixels.

use std::path::{Path, PathBuf};

use idmp::plots::chart::{Dash, Figure, Marker, Panel};
use idmp::tables::read_parquet;
use polars::prelude::*;

fn run(name: &str, dir: &Path, edit: impl FnOnce(&mut serde_json::Value)) -> PathBuf {
    let source = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("experiments/{name}.json"));
    let mut manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(source).unwrap()).unwrap();
    edit(&mut manifest);
    let path = dir.join(format!("{name}.json"));
    std::fs::write(&path, manifest.to_string()).unwrap();
    let out = dir.join(name);
    let output = super::common::idmp()
        .args([
            "run",
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    out
}

fn floats(frame: &DataFrame, name: &str) -> Vec<f64> {
    frame
        .column(name)
        .unwrap()
        .cast(&DataType::Float64)
        .unwrap()
        .f64()
        .unwrap()
        .iter()
        .map(|v| v.unwrap_or(f64::NAN))
        .collect()
}

/// Every point of every series lies inside its panel's axes, and labels
/// within a panel are distinct, so no two legend entries look alike.
fn assert_well_formed(figure: &Figure) {
    assert_eq!(figure.panels.len(), figure.grid.0 * figure.grid.1);
    for panel in &figure.panels {
        for series in &panel.series {
            for &(x, y) in series
                .points
                .iter()
                .filter(|p| p.0.is_finite() && p.1.is_finite())
            {
                assert!(
                    panel.x.contains(x) && panel.y.contains(y),
                    "{}: {} ({x}, {y}) outside",
                    panel.title,
                    series.label
                );
            }
            for &(x, low, high) in &series.error_bars {
                assert!(
                    panel.x.contains(x) && panel.y.contains(low) && panel.y.contains(high),
                    "{}: error bar",
                    panel.title
                );
            }
        }
        let labels = panel.labels();
        let mut distinct = labels.clone();
        distinct.sort();
        distinct.dedup();
        assert_eq!(distinct.len(), labels.len(), "{}: {labels:?}", panel.title);
        let mut ticks: Vec<&String> = panel
            .x
            .ticks
            .iter()
            .chain(&panel.y.ticks)
            .map(|t| &t.1)
            .collect();
        let n = ticks.len();
        ticks.dedup();
        assert_eq!(ticks.len(), n, "{}: repeated tick labels", panel.title);
    }
}

fn panel<'a>(figure: &'a Figure, title: &str) -> &'a Panel {
    figure
        .panels
        .iter()
        .find(|p| p.title.contains(title))
        .unwrap_or_else(|| panic!("no panel {title}"))
}

#[test]
fn learning_figure_says_p_equals_q_once_and_fits_a_constant_force() {
    let dir = tempfile::tempdir().unwrap();
    let out = run("fig2_master_slave", dir.path(), |_| {});
    let figure = idmp::plots::learning_figure(&out, "t").unwrap();
    assert_well_formed(&figure);
    let trials = read_parquet(&out.join("trials.parquet")).unwrap();
    let force = panel(&figure, "Peak spring force");
    // The pair's force is one series, its points the table's.
    assert_eq!(force.labels(), ["P = Q"]);
    let peak = floats(&trials, "peak_force");
    let p_rows: Vec<f64> = peak.iter().step_by(2).copied().collect();
    let drawn: Vec<f64> = force.series[0].points.iter().map(|p| p.1).collect();
    assert_eq!(drawn, p_rows);
    // A force constant to 1e-5 N is not drawn as a fall: the axis spans ≥ 0.05 N.
    assert!(force.y.range.end - force.y.range.start >= 0.05);
    // ρ: P and Q told apart by colour.
    let rho = panel(&figure, "Interaction weight");
    let (p, q) = (rho.series("P: ρ_y").unwrap(), rho.series("Q: ρ_y").unwrap());
    assert_ne!(p.colour, q.colour);
    assert!(rho.note.contains("ρ_x, ρ_z stay 0"), "{}", rho.note);
    // Touch: counts from 0 with integer ticks.
    let touch = panel(&figure, "touching");
    assert!(touch.y.ticks.iter().all(|t| t.0.fract() == 0.0));
}

#[test]
fn signals_figure_shows_the_chosen_trials_with_numbered_boundaries() {
    let dir = tempfile::tempdir().unwrap();
    let out = run("fig3", dir.path(), |_| {});
    let traces = read_parquet(&out.join("traces.parquet")).unwrap();
    let trials = floats(&traces, "trial").into_iter().fold(0.0, f64::max) as usize + 1;
    let selection = idmp::plots::TrialSelection::parse("0-1,last").unwrap();
    let figure = idmp::plots::signals_figure(&out, "t", Some(&selection)).unwrap();
    assert_well_formed(&figure);
    let expected = [0, 1, trials - 1];
    let texts: Vec<String> = figure.panels[0]
        .markings
        .iter()
        .map(|m| m.text.clone())
        .collect();
    assert_eq!(
        texts,
        [
            "control".to_string(),
            "trial 1".into(),
            format!("trial {}", trials - 1)
        ]
    );
    // Each panel holds the samples of exactly those trials, per coordinate
    // not identically 0; the others are named in the note.
    let samples = floats(&traces, "trial")
        .iter()
        .filter(|t| expected.contains(&(**t as usize)))
        .count()
        / 2;
    for p in &figure.panels {
        for s in &p.series {
            assert_eq!(
                s.points.iter().filter(|q| q.0.is_finite()).count(),
                samples,
                "{} {}",
                p.title,
                s.label
            );
        }
        let named = p.note.split(" stay").next().unwrap_or("");
        let zero = named
            .split([',', ' '])
            .filter(|w| ["x", "y", "z"].contains(w))
            .count();
        assert_eq!(p.series.len() + zero, 3, "{}: {}", p.title, p.note);
        let dashes: Vec<Dash> = p.series.iter().map(|s| s.dash).collect();
        let mut distinct = dashes.clone();
        distinct.dedup();
        assert_eq!(
            distinct.len(),
            dashes.len(),
            "coordinates differ in dash too"
        );
    }
    // By default a long run shows the control, four learning and the last two trials.
    assert_eq!(
        idmp::plots::TrialSelection::default_for(100),
        [0, 1, 2, 3, 4, 98, 99]
    );
}

#[test]
fn trajectories_figure_fits_each_agent_and_names_every_path() {
    let dir = tempfile::tempdir().unwrap();
    let out = run("fig1", dir.path(), |_| {});
    let figure = idmp::plots::trajectories_figure(&out, "t").unwrap();
    assert_well_formed(&figure);
    let traces = read_parquet(&out.join("traces.parquet")).unwrap();
    let last = floats(&traces, "trial").into_iter().fold(0.0, f64::max);
    for (j, name) in ["P", "Q"].iter().enumerate() {
        let p = &figure.panels[j];
        assert!(p.title.starts_with(name));
        assert_eq!(
            p.labels()[..3],
            [
                "planned y_p (control trial)",
                "control (trial 0)",
                &format!("after learning (trial {last})")
            ]
        );
        let colours: Vec<_> = p.series[..3].iter().map(|s| s.colour).collect();
        assert!(
            colours[0] != colours[1] && colours[1] != colours[2],
            "each path its own colour"
        );
        assert_eq!(p.series[0].dash, Dash::Dashed);
        // The y axis spans this agent's paths, not the 50 cm between the agents.
        assert!(p.y.range.end - p.y.range.start < 20.0, "{:?}", p.y.range);
    }
}

#[test]
fn summary_figure_marks_partial_cells_and_ticks_at_the_grid() {
    let dir = tempfile::tempdir().unwrap();
    // fig3d × a stiff spring where some sessions diverge.
    let out = run("fig3d", dir.path(), |m| {
        m["sweep"]["replicates"] = 6.into();
        m["sweep"]["grid"][0]["values"] = serde_json::json!([0.05, 0.2]);
        m["sweep"]["grid"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!({ "parameter": "parameters.spring_constant", "name": "k", "values": [0.95, 1.3] }));
    });
    let figure = idmp::plots::summary_figure(&out, "t").unwrap();
    assert_well_formed(&figure);
    let summary = read_parquet(&out.join("summary.parquet")).unwrap();
    let trials = &figure.panels[0];
    // Ticks at the grid values, log as the manifest asks, μ as a symbol.
    let ticks: Vec<f64> = trials.x.ticks.iter().map(|t| t.0).collect();
    assert_eq!(ticks, [0.05, 0.2]);
    assert!(trials.x.log && figure.panels.iter().all(|p| p.x.log));
    assert_eq!(trials.x.label, "μ [1/(sample²·N²)]");
    // One line per agent and k, labelled; one without a converged cell is
    // named in the note instead of silently vanishing.
    for label in ["P, k = 0.95", "Q, k = 0.95", "P, k = 1.3", "Q, k = 1.3"] {
        assert!(
            trials.series(label).is_some() || trials.note.contains(label),
            "{label}: {:?} / {}",
            trials.labels(),
            trials.note
        );
    }
    // The restricted mean of each learning row, a ring where fewer than
    // half converged (no median), a cross where none did (then it is τ).
    let (n, converged) = (floats(&summary, "n"), floats(&summary, "n_converged"));
    let (restricted, median) = (
        floats(&summary, "restricted_mean"),
        floats(&summary, "km_median"),
    );
    let estimated = floats(&summary, "restricted_mean_low");
    let none: Vec<usize> = (0..summary.height())
        .filter(|&r| converged[r] == 0.0 && estimated[r].is_finite())
        .collect();
    let few = (0..summary.height())
        .filter(|&r| converged[r] > 0.0 && median[r].is_nan())
        .count();
    assert!(
        (0..summary.height()).any(|r| converged[r] < n[r]),
        "the stiff spring makes some cells incomplete"
    );
    // A row without an interval is named, not drawn.
    for r in (0..summary.height()).filter(|&r| !estimated[r].is_finite()) {
        assert!(
            trials.note.contains("no estimate"),
            "row {r}: {}",
            trials.note
        );
    }
    let rings: usize = trials
        .series
        .iter()
        .filter(|s| s.marker == Marker::Ring && s.label.is_empty())
        .map(|s| s.points.len())
        .sum();
    assert_eq!(rings, few);
    let crosses = trials
        .series("none converged (= τ)")
        .map_or(Vec::new(), |s| s.points.clone());
    assert_eq!(crosses.len(), none.len());
    for (point, &r) in crosses.iter().zip(&none) {
        assert_eq!(point.1, restricted[r], "at its restricted mean, τ");
        assert_eq!(point.1, floats(&summary, "restricted_to")[r]);
    }
    // Every drawn mean has its interval.
    for series in trials.series.iter().filter(|s| s.marker == Marker::Dot) {
        let finite = series.points.iter().filter(|p| p.1.is_finite()).count();
        assert_eq!(series.error_bars.len(), finite, "{}", series.label);
    }
    // No target: no adaptive panel.
    assert_eq!(figure.panels.len(), 4);
    // The converged share on [0, 1], never above.
    let fraction = panel(&figure, "Converged share");
    assert!(fraction.y.ticks.iter().all(|t| (0.0..=1.0).contains(&t.0)));
    // Force: P = Q said once per k.
    let force = panel(&figure, "Peak spring force");
    assert!(
        force.labels().iter().all(|l| l.starts_with("P = Q")),
        "{:?}",
        force.labels()
    );
    // Touches: per agent, before and after.
    let touches = panel(&figure, "Touch samples");
    for label in ["P control, k = 0.95", "Q after learning, k = 0.95"] {
        assert!(touches.series(label).is_some(), "{:?}", touches.labels());
    }
}

#[test]
fn summary_figure_shows_the_sessions_each_adaptive_cell_used() {
    let dir = tempfile::tempdir().unwrap();
    let out = run("fig3d", dir.path(), |m| {
        m["sweep"]["replicates"] = serde_json::json!({ "min": 6, "max": 40, "ci_half_width": 3 });
        m["sweep"]["grid"][0]["values"] = serde_json::json!([0.002, 0.2, 0.8]);
        m["max_learning_trials"] = 30.into();
    });
    let figure = idmp::plots::summary_figure(&out, "t").unwrap();
    assert_well_formed(&figure);
    let summary = read_parquet(&out.join("summary.parquet")).unwrap();
    let (mu, n) = (floats(&summary, "mu"), floats(&summary, "n"));
    let stop: Vec<String> = summary
        .column("adaptive_stop")
        .unwrap()
        .str()
        .unwrap()
        .iter()
        .map(|s| s.unwrap_or("").to_string())
        .collect();
    let used = panel(&figure, "sessions each cell used");
    let p_rows: Vec<usize> = (0..summary.height()).step_by(2).collect();
    let expected: Vec<(f64, f64)> = p_rows.iter().map(|&r| (mu[r], n[r])).collect();
    assert_eq!(used.series("sessions used").unwrap().points, expected);
    let futile: Vec<(f64, f64)> = p_rows
        .iter()
        .filter(|&&r| stop[r] == "futile")
        .map(|&r| (mu[r], n[r]))
        .collect();
    assert!(!futile.is_empty(), "μ = 0.002 never converges: futile");
    assert_eq!(
        used.series("futile: hardly any converge").unwrap().points,
        futile
    );
    let at_max = p_rows.iter().filter(|&&r| stop[r] == "max").count();
    assert_eq!(
        used.series("at max, target not met")
            .map_or(0, |s| s.points.len()),
        at_max
    );
}

#[test]
fn distributions_figure_draws_each_cells_quartiles_and_its_lost_share() {
    let dir = tempfile::tempdir().unwrap();
    let out = run("obstacle_position", dir.path(), |m| {
        m["sweep"]["replicates"] = 4.into();
    });
    let figure = idmp::plots::distributions_figure(&out, "t").unwrap();
    assert_well_formed(&figure);
    let summary = read_parquet(&out.join("summary.parquet")).unwrap();
    let (q1, q3, median) = (
        floats(&summary, "converged_q1"),
        floats(&summary, "converged_q3"),
        floats(&summary, "converged_median"),
    );
    let (n, converged) = (floats(&summary, "n"), floats(&summary, "n_converged"));
    let boxes = &figure.panels[0];
    let lost = &figure.panels[1];
    assert!(boxes.title.contains("given convergence"), "{}", boxes.title);
    assert_eq!(
        boxes.x.ticks.len(),
        summary.height() / 2,
        "one tick per cell"
    );
    for (j, name) in ["P", "Q"].iter().enumerate() {
        let rows: Vec<usize> = (0..summary.height()).filter(|r| r % 2 == j).collect();
        // The share that did not converge, for every cell.
        let share = lost.series(name).unwrap();
        let expected: Vec<f64> = rows.iter().map(|&r| 1.0 - converged[r] / n[r]).collect();
        assert_eq!(
            share.points.iter().map(|p| p.1).collect::<Vec<_>>(),
            expected
        );
        // A box's corners at q1 and q3 for every cell with a converged session.
        let outline = boxes.series(name).unwrap();
        for &r in rows.iter().filter(|&&r| median[r].is_finite()) {
            let x = (r / 2) as f64 + if j == 0 { -0.2 } else { 0.2 };
            for y in [q1[r], q3[r]] {
                assert!(
                    outline
                        .points
                        .iter()
                        .any(|p| (p.0 - x).abs() < 0.2 && p.1 == y),
                    "{name} cell {}: no box edge at {y}",
                    r / 2
                );
            }
        }
    }
}
