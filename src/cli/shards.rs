//! `--shard`: which shard of a sweep a run computes, from the flag or,
//! when asked, from a job array's environment; and why a shard would get
//! no session.

use anyhow::Result;

use idmp::sweep::{Plan, Shard};

use super::BadFlag;

/// `--shard`: `I/N`, or `slurm` (from SLURM_ARRAY_TASK_ID and
/// SLURM_ARRAY_TASK_COUNT) or `indexed` (from JOB_COMPLETION_INDEX and
/// IDMP_SHARD_COUNT, a Kubernetes indexed job). The environment shards a
/// run only when asked: without `--shard`, variables left set (say, from
/// an interactive Slurm shell) give a notice and the whole sweep runs.
/// Returns the shard and the notice, if any.
pub fn shard_from(flag: Option<&str>) -> Result<(Option<Shard>, Option<String>)> {
    let bad = |source: &str, reason: String| {
        BadFlag(format!(
            "{source}: {reason}; give --shard I/N with 0 <= I < N, or --shard slurm in a job array"
        ))
    };
    let var = |name: &str| std::env::var(name).ok().filter(|v| !v.is_empty());
    let (index, count) = match flag {
        None => {
            let set: Vec<&str> = ["SLURM_ARRAY_TASK_ID", "JOB_COMPLETION_INDEX"]
                .into_iter()
                .filter(|v| var(v).is_some())
                .collect();
            let notice = (!set.is_empty()).then(|| {
                format!(
                    "note: {} is set, but the run is not sharded without --shard (pass --shard {} to run this task's shard)",
                    set.join(" and "),
                    if set[0].starts_with("SLURM") { "slurm" } else { "indexed" }
                )
            });
            return Ok((None, notice));
        }
        Some("slurm") => ("SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_COUNT"),
        Some("indexed") => ("JOB_COMPLETION_INDEX", "IDMP_SHARD_COUNT"),
        Some(text) => {
            return Ok((
                Some(Shard::parse(text).map_err(|r| bad("--shard", r))?),
                None,
            ));
        }
    };
    let slurm = index == "SLURM_ARRAY_TASK_ID";
    match (var(index), var(count)) {
        (Some(i), Some(n)) => {
            if slurm && let Some(min) = var("SLURM_ARRAY_TASK_MIN").filter(|m| m != "0") {
                return Err(BadFlag(format!(
                    "SLURM_ARRAY_TASK_MIN is {min}: the job array does not start at 0, so shard 0 would never run; submit it as --array=0-{} (shards are numbered 0..N-1), or pass --shard I/N",
                    n.parse::<u64>().map_or("N-1".into(), |n| n.saturating_sub(1).to_string())
                ))
                .into());
            }
            let shard = Shard::parse(&format!("{i}/{n}")).map_err(|r| {
                let hint = if slurm {
                    "; a Slurm array for N shards is --array=0-(N-1) (it starts at 0)"
                } else {
                    ""
                };
                bad(&format!("{index}/{count}"), format!("{r}{hint}"))
            })?;
            Ok((Some(shard), None))
        }
        (Some(_), None) => {
            let reason = if slurm {
                "is set but SLURM_ARRAY_TASK_COUNT is not (the whole sweep would run in every task): submit a job array with sbatch --array=0-(N-1)"
            } else {
                "is set but IDMP_SHARD_COUNT (the number of completions) is not"
            };
            Err(bad(index, reason.into()).into())
        }
        (None, _) => Err(bad(
            &format!("--shard {}", flag.unwrap_or_default()),
            format!("{index} is not set (this is not a task of a job array)"),
        )
        .into()),
    }
}

/// Why shard `shard` of `plan` gets no session, and what to do.
pub fn empty_shard(plan: &Plan, shard: Shard, chunk_size: u64) -> String {
    match &plan.adaptive {
        Some(_) => format!(
            "shard {}/{} gets no grid cell: with adaptive replicates shards own cells, and the plan has {} cells; use at most {} shards",
            shard.index,
            shard.count,
            plan.cell_count(),
            plan.cell_count()
        ),
        None => format!(
            "shard {}/{} gets no session: {} sessions in chunks of {chunk_size} make {} chunk(s) for {} shards; give every shard work with --chunk-size {} (on every shard)",
            shard.index,
            shard.count,
            plan.sessions(),
            plan.sessions().div_ceil(chunk_size),
            shard.count,
            plan.chunk_size_for(shard.count)
        ),
    }
}
