//! Nothing lost: SIGKILL at random moments and resume, Ctrl-C, a write
//! failure, a foreign manifest, shards from the cluster environment.
use super::common::{assert_same_tables, idmp, run};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

/// fig3d with `replicates` per μ, written to `dir`.
fn write_manifest(dir: &Path, replicates: usize) -> PathBuf {
    let base = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("experiments/fig3d.json");
    let mut m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(base).unwrap()).unwrap();
    m["sweep"]["replicates"] = serde_json::json!(replicates);
    let path = dir.join(format!("fig3d-{replicates}.json"));
    std::fs::write(&path, m.to_string()).unwrap();
    path
}

/// Every chunk of every ledger line (a line may commit several: `chunk`
/// and `more_chunks`).
fn ledger_chunks(dir: &Path) -> Vec<u64> {
    std::fs::read_to_string(dir.join("ledger.jsonl"))
        .unwrap()
        .lines()
        .flat_map(|l| {
            let line = serde_json::from_str::<serde_json::Value>(l).unwrap();
            let more: Vec<u64> = line["more_chunks"]
                .as_array()
                .map(|m| m.iter().map(|k| k.as_u64().unwrap()).collect())
                .unwrap_or_default();
            std::iter::once(line["chunk"].as_u64().unwrap()).chain(more)
        })
        .collect()
}

/// Runs `idmp run MANIFEST --out OUT --chunk-size CHUNK --resume` again and
/// again, SIGKILLing it at moments a fixed LCG seeded with `seed` picks
/// (80–330 ms after each start), at most `most` times, then lets the last
/// resume finish. Checks that no kill lost a committed chunk; returns the
/// kills that landed.
fn kill_and_resume(manifest: &str, out: &Path, chunk: &str, seed: u64, most: usize) -> usize {
    let o = out.to_str().unwrap();
    let mut state = seed;
    let mut kills = 0;
    let mut committed_before = 0;
    loop {
        let mut child = idmp()
            .args([
                "run",
                manifest,
                "--out",
                o,
                "--chunk-size",
                chunk,
                "--resume",
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        std::thread::sleep(Duration::from_millis(80 + (state >> 33) % 250));
        if kills < most && child.try_wait().unwrap().is_none() {
            child.kill().unwrap(); // SIGKILL
            child.wait().unwrap();
            kills += 1;
            let committed = idmp::sweep::committed_chunks(out).len();
            assert!(
                committed >= committed_before,
                "a kill lost committed chunks"
            );
            committed_before = committed;
            continue;
        }
        assert!(
            child.wait().unwrap().success(),
            "the final resume must finish"
        );
        return kills;
    }
}

#[test]
fn sigkill_at_random_moments_then_resume_loses_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let manifest = write_manifest(dir.path(), 2000); // 10,000 sessions
    let m = manifest.to_str().unwrap();
    let out = dir.path().join("killed");
    // A fixed LCG picks the moments, so the test is repeatable in intent.
    let kills = kill_and_resume(m, &out, "128", 2013, 12);
    assert!(
        kills >= 10,
        "only {kills} kills landed before the run finished"
    );
    // Every chunk committed exactly once: nothing recomputed, nothing lost.
    let mut chunks = ledger_chunks(&out);
    let total = chunks.len();
    chunks.sort_unstable();
    chunks.dedup();
    assert_eq!(chunks.len(), total, "a committed chunk was computed twice");
    assert_eq!(total, 10_000usize.div_ceil(128));
    let clean = dir.path().join("clean");
    let output = run(&["run", m, "--out", clean.to_str().unwrap()]);
    assert!(output.status.success());
    assert_same_tables(&out, &clean);
}

#[test]
fn ctrl_c_commits_and_says_how_to_resume() {
    let dir = tempfile::tempdir().unwrap();
    let manifest = write_manifest(dir.path(), 2000);
    let m = manifest.to_str().unwrap();
    let out = dir.path().join("interrupted");
    let o = out.to_str().unwrap();
    let child = idmp()
        .args(["run", m, "--out", o, "--chunk-size", "128"])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Interrupt once the first chunk is committed (a fixed sleep raced a
    // fast build: the whole sweep could finish first).
    let started = std::time::Instant::now();
    while std::fs::read_to_string(out.join("parts/ledger.jsonl")).map_or(true, |l| l.is_empty()) {
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "no chunk committed"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let output = child.wait_with_output().unwrap();
    assert_eq!(output.status.code(), Some(4), "interrupted exit code");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("--resume"), "{stderr}");
    let committed = idmp::sweep::committed_chunks(&out).len();
    assert!(committed > 0, "finished chunks are committed");
    // A rerun without --resume is refused and says what to do.
    let again = run(&["run", m, "--out", o]);
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("--resume"));
    // Another manifest may not resume this folder.
    let other = write_manifest(dir.path(), 3);
    let foreign = run(&["run", other.to_str().unwrap(), "--out", o, "--resume"]);
    assert_eq!(foreign.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&foreign.stderr).contains("different manifest"));
    let resumed = run(&["run", m, "--out", o, "--resume"]);
    assert!(
        resumed.status.success(),
        "{}",
        String::from_utf8_lossy(&resumed.stderr)
    );
    let chunks = ledger_chunks(&out);
    assert_eq!(chunks.len(), 10_000usize.div_ceil(128), "each chunk once");
}

#[test]
fn a_write_failure_keeps_committed_chunks_and_is_resumable() {
    let dir = tempfile::tempdir().unwrap();
    let manifest = write_manifest(dir.path(), 40); // 200 sessions, 10 chunks of 20
    let m = manifest.to_str().unwrap();
    let out = dir.path().join("failing");
    let o = out.to_str().unwrap();
    // Creating chunk 3's trials part fails (an injected permission error).
    let failed = idmp()
        .args(["run", m, "--out", o, "--chunk-size", "20"])
        .env("IDMP_FAULT", "eacces:trials-00000003.parquet")
        .output()
        .unwrap();
    assert_eq!(failed.status.code(), Some(3), "run failure exit code");
    let stderr = String::from_utf8_lossy(&failed.stderr);
    assert!(
        stderr.contains("trials-00000003.parquet") && stderr.contains("--resume"),
        "{stderr}"
    );
    let committed = idmp::sweep::committed_chunks(&out);
    assert_eq!(
        committed.iter().copied().collect::<Vec<_>>(),
        vec![0, 1, 2],
        "chunks before the failure are intact"
    );
    let resumed = run(&["run", m, "--out", o, "--resume"]);
    assert!(
        resumed.status.success(),
        "{}",
        String::from_utf8_lossy(&resumed.stderr)
    );
    let clean = dir.path().join("clean");
    assert!(
        run(&["run", m, "--out", clean.to_str().unwrap()])
            .status
            .success()
    );
    assert_same_tables(&out, &clean);
}

#[test]
fn shards_from_the_cluster_environment_merge_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let manifest = write_manifest(dir.path(), 30); // 150 sessions
    let m = manifest.to_str().unwrap();
    let mut shards = Vec::new();
    for i in 0..3 {
        let out = dir.path().join(format!("shard{i}"));
        let mut command = idmp();
        command.args([
            "run",
            m,
            "--out",
            out.to_str().unwrap(),
            "--chunk-size",
            "16",
        ]);
        if i < 2 {
            command
                .args(["--shard", "slurm"])
                .env("SLURM_ARRAY_TASK_ID", i.to_string())
                .env("SLURM_ARRAY_TASK_COUNT", "3");
        } else {
            command
                .args(["--shard", "indexed"])
                .env("JOB_COMPLETION_INDEX", "2")
                .env("IDMP_SHARD_COUNT", "3");
        }
        let output = command.output().unwrap();
        assert!(
            output.status.success(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
        let plan = idmp::sweep::read_folder_plan(&out).unwrap().unwrap();
        assert_eq!(plan.shard, Some(idmp::sweep::Shard { index: i, count: 3 }));
        shards.push(out);
    }
    let merged = dir.path().join("merged");
    let mut args = vec![
        "merge".to_string(),
        "--out".into(),
        merged.display().to_string(),
    ];
    args.extend(shards.iter().map(|s| s.display().to_string()));
    let output = idmp().args(&args).output().unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let clean = dir.path().join("clean");
    assert!(
        run(&["run", m, "--out", clean.to_str().unwrap()])
            .status
            .success()
    );
    assert_same_tables(&merged, &clean);
    assert!(merged.join("summary.png").exists());
    // A missing shard is named, not silently skipped.
    let partial = run(&[
        "merge",
        "--out",
        dir.path().join("partial").to_str().unwrap(),
        shards[0].to_str().unwrap(),
    ]);
    assert_eq!(partial.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&partial.stderr).contains("missing"));
    let compare = run(&["compare", merged.to_str().unwrap(), clean.to_str().unwrap()]);
    assert!(compare.status.success());
}

#[test]
fn sigkill_an_adaptive_sweep_mid_round_then_resume_loses_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let base = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("experiments/fig3d_adaptive.json");
    let manifest = dir.path().join("adaptive.json");
    std::fs::copy(&base, &manifest).unwrap();
    let m = manifest.to_str().unwrap();
    let out = dir.path().join("killed");
    let kills = kill_and_resume(m, &out, "64", 1848, 8);
    assert!(
        kills >= 4,
        "only {kills} kills landed before the run finished"
    );
    let mut chunks = ledger_chunks(&out);
    let total = chunks.len();
    chunks.sort_unstable();
    chunks.dedup();
    assert_eq!(chunks.len(), total, "a committed chunk was computed twice");
    let clean = dir.path().join("clean");
    let output = run(&[
        "run",
        m,
        "--out",
        clean.to_str().unwrap(),
        "--chunk-size",
        "64",
    ]);
    assert!(output.status.success());
    assert_same_tables(&out, &clean);
    let mut clean_chunks = ledger_chunks(&clean);
    clean_chunks.sort_unstable();
    assert_eq!(clean_chunks, chunks, "the same chunks");
}
