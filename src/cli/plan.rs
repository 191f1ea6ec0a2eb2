//! `idmp plan`: a sweep's plan and an estimate of its run time.

use anyhow::Result;

use idmp::runner::Runner;
use idmp::sweep::{Plan, run_specs};

/// Prints `plan` and an estimate of its run time on `threads` threads.
pub fn run(plan: &Plan, threads: usize) -> Result<()> {
    match &plan.adaptive {
        None => println!(
            "{}: {} = {} x {}, master seed {}",
            plan.name,
            counted(plan.sessions(), "session"),
            counted(plan.cell_count() as u64, "grid cell"),
            counted(plan.replicates as u64, "replicate"),
            plan.seed
        ),
        Some(rule) => {
            let cells = plan.cell_count() as u64;
            println!(
                "{}: {} to {} = {} x {}..{} (adaptive replicates), master seed {}",
                plan.name,
                cells * rule.min,
                counted(cells * rule.max, "session"),
                counted(cells, "grid cell"),
                rule.min,
                rule.max,
                plan.seed
            );
            let ends: Vec<String> = rule.round_ends().iter().map(u64::to_string).collect();
            if rule.min == rule.max {
                println!(
                    "  rounds: one, of {} sessions per cell (min = max); the table says per cell whether it met {}",
                    rule.min,
                    target_phrase(rule)
                );
            } else {
                println!(
                    "  rounds: every cell runs {} sessions, then more (its total after each round: {}) while the {:.0} % interval of a learning agent's restricted mean trials-to-learn (censoring-aware) is wider than {}, unless an agent's converged share is below {} (futile); session k of cell c is session c x {} + k",
                    rule.min,
                    ends.join(", "),
                    idmp::sweep::ADAPTIVE_LEVEL * 100.0,
                    target_phrase(rule),
                    rule.futility,
                    rule.max
                );
            }
        }
    }
    for g in &plan.grid {
        let values: Vec<String> = g
            .values
            .iter()
            .map(|v| abbreviated(&v.to_string()))
            .collect();
        println!(
            "  grid   {} ({}): {} values: {}",
            g.axis.name,
            g.axis.parameter,
            g.values.len(),
            values.join(", ")
        );
    }
    for r in &plan.random {
        println!(
            "  random {} ({}): {}",
            r.axis.name, r.axis.parameter, r.draw
        );
    }
    if let Some(s) = plan.session_shift {
        println!(
            "  session shift: start ±{} cm, goal ±{} cm, per agent: {}",
            s.start, s.goal, s.per_agent
        );
    }
    // The stability pre-check: the sampled system and FP1 of every cell,
    // and a short learning probe.
    let checks = plan.stability()?;
    let unstable: Vec<_> = checks.iter().filter(|c| c.unstable()).collect();
    let probed = checks.iter().filter(|c| c.probe.is_some()).count();
    let probes = if probed == checks.len() {
        "each with a learning probe".to_string()
    } else {
        format!("{probed} of them with a learning probe")
    };
    if unstable.is_empty() {
        println!(
            "stability: all {} checked cells stable (sampled one-sample update and Appendix A's FP1; {probes} of up to {} learning trials: no divergence, no growing force)",
            checks.len(),
            idmp::sweep::PROBE_TRIALS
        );
    } else {
        println!(
            "stability: {} of {} checked cells will oscillate with growing forces or diverge ({probes}):",
            unstable.len(),
            checks.len()
        );
        for c in unstable.iter().take(20) {
            println!(
                "  cell {}: {}: {}",
                c.cell,
                if c.description.is_empty() {
                    "(the base)"
                } else {
                    &c.description
                },
                c.reason()
            );
        }
        if unstable.len() > 20 {
            println!("  … and {} more", unstable.len() - 20);
        }
    }
    // Estimate from one lane-full of sessions spread over the plan, run here
    // at this CPU's widest lanes on one thread (as a sweep runs them).
    let runner = Runner::widest(1);
    let lanes = runner.width.lanes() as u64;
    let probes: Vec<u64> = (0..lanes)
        .map(|k| k * plan.sessions() / lanes)
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    let specs = probes
        .iter()
        .map(|&i| plan.session(i))
        .collect::<Result<Vec<_>, _>>()?;
    let started = std::time::Instant::now();
    let outcomes = run_specs(&specs, plan.seed, &runner);
    let elapsed = started.elapsed();
    // What the geometry and the probe sessions say about learning.
    let mut warnings = super::report::geometry_lines(plan);
    for (spec, outcome) in specs.iter().zip(&outcomes) {
        for line in super::report::session_findings(&spec.experiment.scenario, outcome) {
            if !warnings.contains(&line) {
                warnings.push(line);
            }
        }
    }
    for line in &warnings {
        println!("warning: {line}");
    }
    let trials: usize = outcomes.iter().map(|o| o.trials.len()).sum();
    let per_session = elapsed.as_secs_f64() / probes.len() as f64;
    let seconds = |sessions: u64| per_session * sessions as f64 / threads as f64;
    let estimate = match &plan.adaptive {
        None => format!("about {:.1} s", seconds(plan.sessions())),
        Some(rule) if rule.min == rule.max => {
            format!("about {:.2} s", seconds(plan.sessions()))
        }
        Some(rule) => {
            let cells = plan.cell_count() as u64;
            format!(
                "between {:.2} s (every cell meets the target after {} sessions) and {:.2} s (every cell runs to {})",
                seconds(cells * rule.min),
                rule.min,
                seconds(cells * rule.max),
                rule.max
            )
        }
    };
    println!(
        "estimate: {:.2} ms per session ({:.1} trials on average in {} probe sessions), {estimate} on {} threads (this build: {})",
        per_session * 1e3,
        trials as f64 / probes.len() as f64,
        probes.len(),
        threads,
        super::build_description()
    );
    Ok(())
}

/// "1 session", "2 sessions".
fn counted(n: u64, noun: &str) -> String {
    format!("{n} {noun}{}", if n == 1 { "" } else { "s" })
}

/// `text`, cut to 60 characters with an ellipsis (an axis over objects,
/// such as whole agents with recorded paths, would fill the screen).
fn abbreviated(text: &str) -> String {
    const MAX: usize = 60;
    match text.char_indices().nth(MAX) {
        Some((cut, _)) => format!("{}…", &text[..cut]),
        None => text.to_string(),
    }
}

/// "until the 95 % interval of both agents' mean trials-to-learn is within
/// ±0.5 trials" (or "±5 % of the mean").
pub fn describe_target(rule: &idmp::sweep::Adaptive) -> String {
    let within = target_phrase(rule);
    format!(
        "until the {:.0} % interval of every learning agent's restricted mean trials-to-learn is within {within}, or the cell is futile (an agent's converged share below {})",
        idmp::sweep::ADAPTIVE_LEVEL * 100.0,
        rule.futility
    )
}

/// "±0.5 trials", "±5 % of the mean".
pub fn target_phrase(rule: &idmp::sweep::Adaptive) -> String {
    match rule.target {
        idmp::sweep::Target::HalfWidth(h) => format!("±{h} trials"),
        idmp::sweep::Target::Relative(r) => {
            format!("±{} % of the restricted mean", r * 100.0)
        }
    }
}
