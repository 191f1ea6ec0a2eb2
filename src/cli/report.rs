//! What `run` and `merge` print: a session's summary and a sweep's
//! summary table.

use anyhow::Result;

use idmp::sim::{AGENT_NAMES, SessionOutcome, StopReason};
use idmp::sweep::Plan;

/// Prints one session: its stop reason and per-agent figures.
pub fn print_summary(name: &str, outcome: &SessionOutcome) {
    let stop = match outcome.stop {
        StopReason::Converged => "both agents converged".to_string(),
        StopReason::MaxTrials => "trial cap reached".to_string(),
        StopReason::Diverged(d) => format!("DIVERGED in trial {} at sample {}", d.trial, d.sample),
    };
    println!(
        "{name}: {} learning trials run, {stop}",
        outcome.learning_trials_run()
    );
    println!(
        "{:<6} {:<14} {:>15} {:>18} {:>16} {:>14} {:>12}",
        "agent",
        "status",
        "trials_to_learn",
        "peak_force_control",
        "peak_force_final",
        "touch_control",
        "touch_final"
    );
    let control = outcome.control();
    let last = outcome.final_trial();
    let number = |v: Option<f64>| v.map(|v| format!("{v:.4}")).unwrap_or_else(|| "-".into());
    let count = |v: Option<u32>| v.map(|v| v.to_string()).unwrap_or_else(|| "-".into());
    for (j, agent) in AGENT_NAMES.iter().enumerate() {
        println!(
            "{:<6} {:<14} {:>15} {:>18} {:>16} {:>14} {:>12}",
            agent,
            outcome.status(j).as_str(),
            match outcome.status(j) {
                idmp::sim::AgentStatus::Converged =>
                    count(outcome.trials_to_learn[j].map(|t| t as u32)),
                _ => "-".into(),
            },
            number(control.map(|t| t.agents[j].peak_force)),
            number(last.map(|t| t.agents[j].peak_force)),
            count(control.map(|t| t.agents[j].touch_samples)),
            count(last.map(|t| t.agents[j].touch_samples)),
        );
    }
}

/// Prints summary.parquet as a table: grid values, agent, n, converged,
/// mean and CIs, the modal count, its share and that share's lower bound.
pub fn print_sweep_summary(plan: &Plan, summary: &polars::prelude::DataFrame) -> Result<()> {
    use idmp::tables::columns;
    use polars::prelude::DataType;
    let names = plan.grid_names();
    let text = |name: &str| -> Result<Vec<String>> {
        let column = summary.column(name)?;
        Ok(match column.dtype() {
            DataType::String => column
                .str()?
                .iter()
                .map(|v| v.unwrap_or("").to_string())
                .collect(),
            _ => column
                .cast(&DataType::Float64)?
                .f64()?
                .iter()
                .map(|v| v.map(|v| format!("{v}")).unwrap_or_else(|| "-".into()))
                .collect(),
        })
    };
    let float = |name: &str| -> Result<Vec<String>> {
        Ok(summary
            .column(name)?
            .cast(&DataType::Float64)?
            .f64()?
            .iter()
            .map(|v| v.map(|v| format!("{v:.3}")).unwrap_or_else(|| "-".into()))
            .collect())
    };
    let mut header: Vec<String> = names.clone();
    header.extend(
        [
            "agent",
            "n",
            "converged",
            "mean",
            "ci_low",
            "ci_high",
            "boot_low",
            "boot_high",
            "mode",
            "mode_share",
            "share_low",
        ]
        .map(String::from),
    );
    let mut columns: Vec<Vec<String>> = names.iter().map(|n| text(n)).collect::<Result<_>>()?;
    columns.push(text(columns::AGENT)?);
    columns.push(text(columns::N)?);
    columns.push(text(columns::N_CONVERGED)?);
    for name in [
        columns::MEAN,
        columns::CI_LOW,
        columns::CI_HIGH,
        columns::BOOTSTRAP_LOW,
        columns::BOOTSTRAP_HIGH,
    ] {
        columns.push(float(name)?);
    }
    // Where every count is equal the intervals above are 0 wide; the modal
    // share's lower bound says how many other counts could still hide.
    columns.push(text(columns::MODE)?);
    columns.push(float(columns::MODE_SHARE)?);
    columns.push(float(columns::MODE_SHARE_LOW)?);
    header.push("half_width".into());
    columns.push(float(columns::CI_HALF_WIDTH)?);
    // Adaptive replicates: the half width aimed at and whether the cell met it.
    let target_met = summary.column(columns::TARGET_MET)?.bool()?.clone();
    if target_met.null_count() < summary.height() {
        header.push("target".into());
        columns.push(float(columns::TARGET_HALF_WIDTH)?);
        header.push("met".into());
        columns.push(
            target_met
                .iter()
                .map(|m| match m {
                    Some(true) => "yes".to_string(),
                    Some(false) => "no (max)".to_string(),
                    None => "-".to_string(),
                })
                .collect(),
        );
    }
    let widths: Vec<usize> = header
        .iter()
        .zip(&columns)
        .map(|(h, c)| {
            c.iter()
                .map(String::len)
                .chain([h.len()])
                .max()
                .unwrap_or(0)
        })
        .collect();
    let line = |cells: Vec<&str>| -> String {
        cells
            .iter()
            .zip(&widths)
            .map(|(c, w)| format!("{c:>w$}"))
            .collect::<Vec<_>>()
            .join("  ")
    };
    println!("{}", line(header.iter().map(String::as_str).collect()));
    for r in 0..summary.height() {
        println!("{}", line(columns.iter().map(|c| c[r].as_str()).collect()));
    }
    Ok(())
}
