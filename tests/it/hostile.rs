//! The storage promises under hostile conditions (issue 10): one writer
//! per folder, atomic files, checksummed chunks, plan.json checked against
//! the manifest, resume that finishes the job, nothing outside the folder
//! touched, nothing foreign removed, complete plan-time validation, and
//! `compare` of complete folders only. Each test is named after the row of
//! the table (or the weak case) it pins down.
use super::common::{assert_same_tables, binary, idmp, run, s, stderr};
use idmp::tables::read_parquet;
use serde_json::{Value, json};
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn run_with_fault(args: &[&str], fault: &str) -> Output {
    idmp()
        .args(args)
        .env("IDMP_FAULT", fault)
        .output()
        .expect("run idmp")
}

/// fig3d with `replicates` per μ (5 cells), edited by `edit`, in `dir`.
fn manifest(dir: &Path, name: &str, replicates: usize, edit: impl FnOnce(&mut Value)) -> PathBuf {
    let base = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("experiments/fig3d.json");
    let mut m: Value = serde_json::from_str(&std::fs::read_to_string(base).unwrap()).unwrap();
    m["sweep"]["replicates"] = json!(replicates);
    edit(&mut m);
    let path = dir.join(format!("{name}.json"));
    std::fs::write(&path, m.to_string()).unwrap();
    path
}

fn ledger_chunks(dir: &Path) -> Vec<u64> {
    std::fs::read_to_string(dir.join("ledger.jsonl"))
        .unwrap()
        .lines()
        .map(|l| {
            serde_json::from_str::<Value>(l).unwrap()["chunk"]
                .as_u64()
                .unwrap()
        })
        .collect()
}

/// A finished folder holds every table and plot, verifies, has no parts/,
/// and its ledger lists each of `chunks` chunks once.
fn assert_finished(dir: &Path, chunks: u64) {
    for file in
        super::common::SWEEP_TABLES
            .iter()
            .chain(&["summary.png", "manifest.json", "plan.json"])
    {
        let meta = std::fs::symlink_metadata(dir.join(file)).unwrap();
        assert!(
            meta.is_file() && meta.len() > 0,
            "{file} in {}",
            dir.display()
        );
    }
    assert!(
        !dir.join("parts").exists(),
        "parts/ is left in {}",
        dir.display()
    );
    let temporaries: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".tmp-"))
        .collect();
    assert!(
        temporaries.is_empty(),
        "temporary files left: {temporaries:?}"
    );
    idmp::run_folder::verify_outputs(dir).expect("complete and verified");
    let mut listed = ledger_chunks(dir);
    listed.sort_unstable();
    assert_eq!(listed, (0..chunks).collect::<Vec<_>>(), "each chunk once");
}

/// A clean reference run of `manifest` in `dir/clean-<name>`.
fn clean_run(dir: &Path, manifest: &Path, chunk_size: &str) -> PathBuf {
    let clean = dir.join(format!(
        "clean-{}",
        manifest.file_stem().unwrap().to_string_lossy()
    ));
    let output = run(&[
        "run",
        s(manifest),
        "--out",
        s(&clean),
        "--chunk-size",
        chunk_size,
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    clean
}

/// A folder whose chunks are all committed but not yet assembled: the run
/// is killed (SIGKILL) just before the final sessions.parquet is renamed.
fn unassembled(dir: &Path, manifest: &Path, name: &str, chunk_size: &str) -> PathBuf {
    let out = dir.join(name);
    let output = run_with_fault(
        &[
            "run",
            s(manifest),
            "--out",
            s(&out),
            "--chunk-size",
            chunk_size,
        ],
        "kill-before:sessions.parquet",
    );
    assert_eq!(output.status.signal(), Some(9), "{}", stderr(&output));
    assert!(!out.join("sessions.parquet").exists());
    out
}

/// Shards 0/2 and 1/2 of `manifest` (chunks of 4) in `dir/shard0`, `dir/shard1`.
fn two_shards(dir: &Path, manifest: &Path) -> Vec<PathBuf> {
    (0..2)
        .map(|i| {
            let out = dir.join(format!("shard{i}"));
            let shard = format!("{i}/2");
            let args = [
                "run",
                s(manifest),
                "--out",
                s(&out),
                "--chunk-size",
                "4",
                "--shard",
                &shard,
            ];
            let output = run(&args);
            assert!(output.status.success(), "{}", stderr(&output));
            out
        })
        .collect()
}

/// `idmp run <manifest> --out <out> --chunk-size 16 --resume`.
fn resume(manifest: &Path, out: &Path) -> Output {
    run(&[
        "run",
        s(manifest),
        "--out",
        s(out),
        "--chunk-size",
        "16",
        "--resume",
    ])
}

/// `--resume` of `out` succeeds, says it recomputes `chunk` (and names
/// `mention`), and ends with the tables of a clean run in `dir`.
fn resume_recomputes(dir: &Path, manifest: &Path, out: &Path, chunk: u64, mention: &str) {
    let resumed = resume(manifest, out);
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    let message = stderr(&resumed);
    assert!(
        message.contains(mention) && message.contains(&format!("chunk {chunk} is recomputed")),
        "{message}"
    );
    assert_same_tables(out, &clean_run(dir, manifest, "16"));
}

fn edit_json(path: &Path, edit: impl FnOnce(&mut Value)) {
    let mut value: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    edit(&mut value);
    std::fs::write(path, value.to_string()).unwrap();
}

/// Row 1: a `--force` run started while another writes the same folder is
/// refused at once, naming the holder; the first run's result is intact.
#[test]
fn row1_force_while_another_run_writes_is_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let a = manifest(dir.path(), "a", 2000, |_| {});
    let b = manifest(dir.path(), "b", 2000, |m| m["sweep"]["seed"] = json!(7));
    let out = dir.path().join("x");
    let mut first = idmp()
        .args(["run", s(&a), "--out", s(&out), "--chunk-size", "256"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the first run holds the folder (its lock file names it).
    let deadline = Instant::now() + Duration::from_secs(30);
    while !std::fs::read_to_string(out.join(".idmp.lock"))
        .unwrap_or_default()
        .contains(&format!("\"pid\":{}", first.id()))
    {
        assert!(
            Instant::now() < deadline,
            "the first run never locked the folder"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let started = Instant::now();
    let second = run(&["run", s(&b), "--out", s(&out), "--force"]);
    let waited = started.elapsed();
    assert_eq!(second.status.code(), Some(2), "{}", stderr(&second));
    let message = stderr(&second);
    assert!(
        message.contains("in use") && message.contains(&format!("PID {}", first.id())),
        "{message}"
    );
    assert!(
        waited < Duration::from_secs(20),
        "refused at once, not after a run"
    );
    assert!(first.wait().unwrap().success());
    assert_finished(&out, 10_000u64.div_ceil(256));
    assert_same_tables(&out, &clean_run(dir.path(), &a, "256"));
}

/// Row 2: of two `--resume`s of one folder, the second exits 2 at once and
/// the first finishes with every chunk computed and listed once.
#[test]
fn row2_two_resumes_of_one_folder_compute_each_chunk_once() {
    let dir = tempfile::tempdir().unwrap();
    let a = manifest(dir.path(), "a", 2000, |_| {});
    let out = dir.path().join("x");
    let args = [
        "run",
        s(&a),
        "--out",
        s(&out),
        "--chunk-size",
        "256",
        "--resume",
    ];
    let mut first = idmp()
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(30);
    while !std::fs::read_to_string(out.join(".idmp.lock"))
        .unwrap_or_default()
        .contains(&format!("\"pid\":{}", first.id()))
    {
        assert!(Instant::now() < deadline);
        std::thread::sleep(Duration::from_millis(20));
    }
    let second = run(&args);
    assert_eq!(second.status.code(), Some(2), "{}", stderr(&second));
    assert!(stderr(&second).contains("in use"));
    assert!(first.wait().unwrap().success());
    assert_finished(&out, 10_000u64.div_ceil(256));
}

/// Row 3: a kill while summary.parquet is written leaves no empty or half
/// file, and `--resume` finishes the folder.
#[test]
fn row3_kill_while_the_summary_is_written_leaves_no_empty_table() {
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), "m", 20, |_| {});
    let out = dir.path().join("x");
    let args = ["run", s(&m), "--out", s(&out), "--chunk-size", "16"];
    let killed = run_with_fault(&args, "kill-before:summary.parquet");
    assert_eq!(killed.status.signal(), Some(9));
    assert!(
        !out.join("summary.parquet").exists(),
        "no half summary in place"
    );
    let resumed = run(&[&args[..], &["--resume"]].concat());
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    assert_finished(&out, 100u64.div_ceil(16));
    assert_same_tables(&out, &clean_run(dir.path(), &m, "16"));
}

/// Row 3, the full disk: the error says to free space and resume; after
/// that the folder finishes.
#[test]
fn row3_a_full_disk_at_the_summary_says_what_to_do_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), "m", 20, |_| {});
    let out = dir.path().join("x");
    let args = ["run", s(&m), "--out", s(&out), "--chunk-size", "16"];
    let full = run_with_fault(&args, "enospc:summary.parquet");
    assert_eq!(full.status.code(), Some(3));
    let message = stderr(&full);
    assert!(
        message.contains("summary.parquet")
            && message.contains("free space")
            && message.contains("--resume"),
        "{message}"
    );
    let resumed = run(&[&args[..], &["--resume"]].concat());
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    assert_finished(&out, 100u64.div_ceil(16));
}

/// Row 4: an edited chunk size in plan.json is refused, naming the field.
#[test]
fn row4_an_edited_chunk_size_in_plan_json_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), "m", 20, |_| {});
    let out = unassembled(dir.path(), &m, "x", "16");
    edit_json(&out.join("plan.json"), |p| p["chunk_size"] = json!(8));
    let resumed = resume(&m, &out);
    assert_eq!(resumed.status.code(), Some(2), "{}", stderr(&resumed));
    assert!(
        stderr(&resumed).contains("`chunk_size` is 8"),
        "{}",
        stderr(&resumed)
    );
    // Without --chunk-size the folder's is taken, and checked against the ledger.
    let adopted = run(&["run", s(&m), "--out", s(&out), "--resume"]);
    assert_eq!(adopted.status.code(), Some(2), "{}", stderr(&adopted));
    assert!(
        stderr(&adopted).contains("`chunk_size` is 8, but its ledger"),
        "{}",
        stderr(&adopted)
    );
    assert!(
        !out.join("sessions.parquet").exists(),
        "nothing computed from it"
    );
}

/// Row 5: an edited session count in plan.json is refused (fewer or more).
#[test]
fn row5_an_edited_session_count_in_plan_json_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), "m", 20, |_| {});
    let out = unassembled(dir.path(), &m, "x", "16");
    for sessions in [30, 3000] {
        edit_json(&out.join("plan.json"), |p| p["sessions"] = json!(sessions));
        let resumed = resume(&m, &out);
        assert_eq!(resumed.status.code(), Some(2), "{}", stderr(&resumed));
        let message = stderr(&resumed);
        assert!(
            message.contains(&format!("`sessions` is {sessions}")) && message.contains("plans 100"),
            "{message}"
        );
    }
}

/// Row 6: a committed chunk copied over another is recomputed, not trusted.
#[test]
fn row6_a_chunk_copied_over_another_is_recomputed() {
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), "m", 20, |_| {});
    let out = unassembled(dir.path(), &m, "x", "16");
    for table in ["sessions", "trials"] {
        std::fs::copy(
            out.join(format!("parts/{table}-00000001.parquet")),
            out.join(format!("parts/{table}-00000003.parquet")),
        )
        .unwrap();
    }
    resume_recomputes(dir.path(), &m, &out, 3, "");
    assert_finished(&out, 100u64.div_ceil(16));
}

/// Row 7: four garbled bytes in the middle of a committed chunk are found
/// by its checksum; the chunk is recomputed.
#[test]
fn row7_garbled_bytes_in_a_chunk_are_found_and_recomputed() {
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), "m", 20, |_| {});
    let out = unassembled(dir.path(), &m, "x", "16");
    let part = out.join("parts/trials-00000002.parquet");
    let mut bytes = std::fs::read(&part).unwrap();
    let middle = bytes.len() / 2;
    for b in &mut bytes[middle..middle + 4] {
        *b ^= 0x5a;
    }
    std::fs::write(&part, bytes).unwrap();
    resume_recomputes(dir.path(), &m, &out, 2, "trials-00000002.parquet");
}

/// Row 8: an axis whose column name is a result column, or a name the
/// summary uses, is refused at plan time, before any session runs.
#[test]
fn row8_axis_names_that_collide_with_result_columns_are_refused_at_plan_time() {
    let dir = tempfile::tempdir().unwrap();
    for (i, (kind, name)) in [
        ("grid", "peak_force_final"),
        ("random", "rho_x"),
        ("grid", "session"),
        ("grid", "agent"),
        ("grid", "converged_mean"),
        ("grid", "km_median"),
    ]
    .into_iter()
    .enumerate()
    {
        let m = manifest(dir.path(), &format!("m{i}"), 2, |m| {
            if kind == "grid" {
                m["sweep"]["grid"][0]["name"] = json!(name);
            } else {
                m["sweep"]["random"] = json!([{
                    "parameter": "agents.P.start[1]", "name": name, "uniform": [20, 30]
                }]);
            }
        });
        let out = dir.path().join(format!("out{i}"));
        for args in [vec!["plan", s(&m)], vec!["run", s(&m), "--out", s(&out)]] {
            let output = run(&args);
            assert_eq!(output.status.code(), Some(2), "{name}: {}", stderr(&output));
            assert!(
                stderr(&output).contains(&format!("`{name}` is already a result column")),
                "{}",
                stderr(&output)
            );
            assert!(!out.exists(), "nothing written for {name}");
        }
    }
}

/// Row 9: planted links at the tool's temporary names and at a table's name
/// are never written through; files outside the folder stay as they were.
#[test]
fn row9_planted_links_are_never_written_through() {
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), "m", 4, |_| {});
    let outside: Vec<PathBuf> = (0..3)
        .map(|i| {
            let p = dir.path().join(format!("precious{i}.txt"));
            std::fs::write(&p, format!("precious {i}")).unwrap();
            p
        })
        .collect();
    let out = dir.path().join("x");
    std::fs::create_dir_all(out.join("parts")).unwrap();
    let links = [
        "parts/.tmp-trials-00000000.parquet",
        ".tmp-sessions.parquet",
        "sessions.parquet",
    ];
    for (link, target) in links.iter().zip(&outside) {
        std::os::unix::fs::symlink(target, out.join(link)).unwrap();
    }
    // Links are not the tool's: without --force the folder is refused.
    let refused = run(&["run", s(&m), "--out", s(&out)]);
    assert_eq!(refused.status.code(), Some(2), "{}", stderr(&refused));
    assert!(
        stderr(&refused).contains("did not write"),
        "{}",
        stderr(&refused)
    );
    let forced = run(&["run", s(&m), "--out", s(&out), "--force"]);
    assert!(forced.status.success(), "{}", stderr(&forced));
    for (i, p) in outside.iter().enumerate() {
        assert_eq!(std::fs::read_to_string(p).unwrap(), format!("precious {i}"));
    }
    for table in super::common::SWEEP_TABLES {
        assert!(
            std::fs::symlink_metadata(out.join(table))
                .unwrap()
                .is_file(),
            "{table}"
        );
    }
    // The two temporary-name links are foreign and left alone.
    assert!(
        std::fs::symlink_metadata(out.join(links[1]))
            .unwrap()
            .is_symlink()
    );
}

/// Row 10: a folder holding someone else's files is refused without
/// --force, and --force removes only the tool's own files.
#[test]
fn row10_foreign_files_are_refused_and_kept() {
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), "m", 4, |_| {});
    let u = dir.path().join("u");
    std::fs::create_dir_all(u.join("parts/important")).unwrap();
    std::fs::write(u.join("parts/important/ch1.tex"), "x").unwrap();
    std::fs::write(u.join("notes.txt"), "mine").unwrap();
    std::fs::write(u.join(".tmp-mydata.csv"), "mine too").unwrap();
    let refused = run(&["run", s(&m), "--out", s(&u)]);
    assert_eq!(refused.status.code(), Some(2), "{}", stderr(&refused));
    let message = stderr(&refused);
    assert!(
        message.contains("parts/important") && message.contains("notes.txt"),
        "{message}"
    );
    assert_eq!(
        std::fs::read_to_string(u.join("parts/important/ch1.tex")).unwrap(),
        "x"
    );
    let forced = run(&["run", s(&m), "--out", s(&u), "--force"]);
    assert!(forced.status.success(), "{}", stderr(&forced));
    assert_eq!(
        std::fs::read_to_string(u.join("parts/important/ch1.tex")).unwrap(),
        "x"
    );
    assert_eq!(
        std::fs::read_to_string(u.join("notes.txt")).unwrap(),
        "mine"
    );
    // Forced again: the previous run's own files go, the foreign ones stay.
    let again = run(&["run", s(&m), "--out", s(&u), "--force"]);
    assert!(again.status.success(), "{}", stderr(&again));
    assert_eq!(
        std::fs::read_to_string(u.join("notes.txt")).unwrap(),
        "mine"
    );
    assert_eq!(
        std::fs::read_to_string(u.join(".tmp-mydata.csv")).unwrap(),
        "mine too"
    );
    idmp::run_folder::verify_outputs(&u).unwrap();
}

/// Row 11: sessions of a random axis, each with its own forcing table, run
/// in batches within the memory budget: a run whose chunk of tables alone
/// would take about 1 GiB finishes under a 1.2 GiB address-space limit.
#[test]
fn row11_random_axis_sessions_run_within_the_memory_budget() {
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), "m", 1024, |m| {
        m["sweep"]["grid"][0]["values"] = json!([0.2]);
        m["parameters"] = json!({ "trial_samples": 20000 });
        m["max_learning_trials"] = json!(1);
        m["convergence_window"] = json!(1);
        m["sweep"]["random"] = json!([{
            "parameter": "agents.P.start[1]", "name": "p_start_y", "uniform": [24, 26]
        }]);
    });
    let out = dir.path().join("x");
    let limit = 1200 * 1024; // KiB of address space
    let output = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -v {limit} && exec \"$0\" run \"$1\" --out \"$2\" --threads 2",
        ))
        .arg(binary())
        .arg(&m)
        .arg(&out)
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", stderr(&output));
    assert_eq!(
        read_parquet(&out.join("sessions.parquet"))
            .unwrap()
            .height(),
        2048
    );
}

/// Row 12 and the weak case of a huge session shift: shift half widths
/// beyond the limit are refused with the field, not a panic or a silent 0.
#[test]
fn row12_huge_jitter_and_session_shift_are_refused_with_the_field() {
    let dir = tempfile::tempdir().unwrap();
    type Edit = Box<dyn Fn(&mut Value)>;
    let cases: [(&str, Edit); 3] = [
        (
            "jitter.start",
            Box::new(|m: &mut Value| m["jitter"]["start"] = json!(1e308)),
        ),
        (
            "jitter.goal",
            Box::new(|m: &mut Value| m["jitter"]["goal"] = json!(1e300)),
        ),
        (
            "sweep.session_shift.start",
            Box::new(|m: &mut Value| {
                m["sweep"]["session_shift"] = json!({ "start": 1e308, "goal": 0 })
            }),
        ),
    ];
    for (i, (field, edit)) in cases.iter().enumerate() {
        let m = manifest(dir.path(), &format!("m{i}"), 2, edit);
        let out = dir.path().join(format!("out{i}"));
        for args in [vec!["plan", s(&m)], vec!["run", s(&m), "--out", s(&out)]] {
            let output = run(&args);
            assert_eq!(
                output.status.code(),
                Some(2),
                "{field}: {}",
                stderr(&output)
            );
            assert!(stderr(&output).contains(field), "{}", stderr(&output));
        }
    }
}

/// Row 13: `compare` says "identical" only of two complete, verified run
/// folders; a missing folder or a shard is exit 2 with the reason.
#[test]
fn row13_compare_needs_two_complete_folders() {
    let dir = tempfile::tempdir().unwrap();
    let missing = run(&["compare", "/nonexistent1", "/nonexistent2"]);
    assert_eq!(missing.status.code(), Some(2), "{}", stderr(&missing));
    assert!(stderr(&missing).contains("/nonexistent1"));
    let m = manifest(dir.path(), "m", 4, |_| {});
    let shards = two_shards(dir.path(), &m);
    let shard_vs_shard = run(&["compare", s(&shards[0]), s(&shards[1])]);
    assert_eq!(
        shard_vs_shard.status.code(),
        Some(2),
        "{}",
        stderr(&shard_vs_shard)
    );
    assert!(stderr(&shard_vs_shard).contains("shard 0/2"));
    let whole = clean_run(dir.path(), &m, "4");
    let shard_vs_whole = run(&["compare", s(&shards[1]), s(&whole)]);
    assert_eq!(shard_vs_whole.status.code(), Some(2));
    let merged = dir.path().join("merged");
    let merge = run(&["merge", "--out", s(&merged), s(&shards[0]), s(&shards[1])]);
    assert!(merge.status.success(), "{}", stderr(&merge));
    let same = run(&["compare", s(&merged), s(&whole)]);
    assert!(same.status.success(), "{}", stderr(&same));
    // A complete folder whose table was damaged afterwards is not "identical".
    let mut bytes = std::fs::read(whole.join("trials.parquet")).unwrap();
    let middle = bytes.len() / 2;
    bytes[middle] ^= 1;
    std::fs::write(whole.join("trials.parquet"), bytes).unwrap();
    let damaged = run(&["compare", s(&merged), s(&whole)]);
    assert_eq!(damaged.status.code(), Some(2), "{}", stderr(&damaged));
    assert!(stderr(&damaged).contains("trials.parquet"));
}

/// Weak case: a kill during the assembly or the plots, at each file of
/// that phase, before or after its rename; `--resume` then finishes the
/// folder with every table and plot, no parts/, each chunk listed once.
#[test]
fn kill_at_every_step_of_assembly_and_plots_then_resume_finishes() {
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), "m", 20, |_| {});
    let clean = clean_run(dir.path(), &m, "16");
    let mut kills = 0;
    for file in [
        "sessions.parquet",
        "trials.parquet",
        "summary.parquet",
        "summary.png",
        "ledger.jsonl",
        "run.json",
    ] {
        for when in ["kill-before", "kill-after"] {
            let out = dir.path().join(format!("{when}-{file}"));
            let args = ["run", s(&m), "--out", s(&out), "--chunk-size", "16"];
            let killed = run_with_fault(&args, &format!("{when}:{file}"));
            assert_eq!(
                killed.status.signal(),
                Some(9),
                "{when}:{file}: {}",
                stderr(&killed)
            );
            kills += 1;
            assert!(
                idmp::run_folder::verify_outputs(&out).is_err(),
                "{when}:{file} is not complete"
            );
            let resumed = run(&[&args[..], &["--resume"]].concat());
            assert!(
                resumed.status.success(),
                "{when}:{file}: {}",
                stderr(&resumed)
            );
            assert_finished(&out, 100u64.div_ceil(16));
            assert_same_tables(&out, &clean);
            // And once more: complete, verified, nothing to do.
            let again = run(&[&args[..], &["--resume"]].concat());
            assert!(again.status.success());
            assert!(String::from_utf8_lossy(&again.stdout).contains("nothing to do"));
        }
    }
    assert_eq!(kills, 12);
}

/// Weak case: a kill just after the summary was complete used to leave a
/// folder that `--resume` called finished without plots; now it finishes.
#[test]
fn weak_resume_after_the_summary_draws_the_plots_and_cleans_parts() {
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), "m", 20, |_| {});
    let out = dir.path().join("x");
    let args = ["run", s(&m), "--out", s(&out), "--chunk-size", "16"];
    let killed = run_with_fault(&args, "kill-after:summary.parquet");
    assert_eq!(killed.status.signal(), Some(9));
    let resumed = run(&[&args[..], &["--resume"]].concat());
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    assert!(out.join("summary.png").exists());
    assert_finished(&out, 100u64.div_ceil(16));
}

/// Weak case: a deleted or garbled ledger is not ignored: chunks it does
/// not vouch for are recomputed, and the final ledger lists each once.
#[test]
fn weak_a_deleted_or_garbled_ledger_recomputes_and_lists_each_chunk_once() {
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), "m", 20, |_| {});
    let clean = clean_run(dir.path(), &m, "16");
    let deleted = unassembled(dir.path(), &m, "deleted", "16");
    std::fs::remove_file(deleted.join("parts/ledger.jsonl")).unwrap();
    let garbled = unassembled(dir.path(), &m, "garbled", "16");
    let ledger = garbled.join("parts/ledger.jsonl");
    let text = std::fs::read_to_string(&ledger).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    // Line 0 twice, line 1 cut in half, a line of noise, and line 3 made to
    // claim chunk 4 (so chunks 1 and 3 are recomputed; chunk 4 keeps its
    // own good line).
    let renumbered = lines[3].replacen("\"chunk\":3,", "\"chunk\":4,", 1);
    assert_ne!(renumbered, lines[3]);
    let garbage = format!(
        "{}\n{}\n{}\n{{not json\n{}\n{}\n",
        lines[0],
        lines[0],
        &lines[1][..lines[1].len() / 2],
        lines[2],
        [&[renumbered.as_str()][..], &lines[4..]]
            .concat()
            .join("\n")
    );
    std::fs::write(&ledger, garbage).unwrap();
    for (out, recomputed) in [(&deleted, 7), (&garbled, 2)] {
        let resumed = resume(&m, out);
        assert!(resumed.status.success(), "{}", stderr(&resumed));
        let message = stderr(&resumed);
        assert_eq!(
            message.matches("is recomputed").count(),
            recomputed,
            "{message}"
        );
        assert_finished(out, 100u64.div_ceil(16));
        assert_same_tables(out, &clean);
    }
}

/// Weak case: every error says what to do next: a read-only file system,
/// `--out` an existing file, a truncated part, a full disk at a chunk.
#[test]
fn weak_storage_errors_say_what_to_do_next() {
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), "m", 20, |_| {});
    let single = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("experiments/fig1.json");
    let out = dir.path().join("ro");
    let ro = run_with_fault(&["run", s(&m), "--out", s(&out)], "erofs:plan.json");
    assert_eq!(ro.status.code(), Some(3));
    assert!(
        stderr(&ro).contains("read-only") && stderr(&ro).contains("writable"),
        "{}",
        stderr(&ro)
    );
    let ro_single = run_with_fault(
        &["run", s(&single), "--out", s(&out), "--force"],
        "erofs:sessions.parquet",
    );
    assert!(
        stderr(&ro_single).contains("writable"),
        "{}",
        stderr(&ro_single)
    );
    let file = dir.path().join("a-file");
    std::fs::write(&file, "x").unwrap();
    for manifest in [&m, &single] {
        let not_a_folder = run(&["run", s(manifest), "--out", s(&file)]);
        assert_ne!(not_a_folder.status.code(), Some(0));
        assert!(
            stderr(&not_a_folder).contains("not a folder"),
            "{}",
            stderr(&not_a_folder)
        );
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "x");
    }
    let full = dir.path().join("full");
    let args = ["run", s(&m), "--out", s(&full), "--chunk-size", "16"];
    let failed = run_with_fault(&args, "enospc:trials-00000003.parquet");
    assert_eq!(failed.status.code(), Some(3));
    let message = stderr(&failed);
    assert!(
        message.contains("free space")
            && message.contains("3 of 7 chunks are committed")
            && message.contains("--resume"),
        "{message}"
    );
    let part = full.join("parts/sessions-00000001.parquet");
    let bytes = std::fs::read(&part).unwrap();
    std::fs::write(&part, &bytes[..bytes.len() / 2]).unwrap();
    let resumed = run(&[&args[..], &["--resume"]].concat());
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    assert!(
        stderr(&resumed).contains("truncated"),
        "{}",
        stderr(&resumed)
    );
    assert_finished(&full, 7);
}

/// Weak case: planning many random-axis sessions stops at SIGTERM.
#[test]
fn weak_planning_stops_at_sigterm() {
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), "m", 200_000, |m| {
        m["sweep"]["random"] = json!([{
            "parameter": "agents.P.start[1]", "name": "p_start_y", "uniform": [24, 26]
        }]);
    });
    let child = idmp()
        .args(["plan", s(&m)])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(400));
    let sent = Instant::now();
    Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    let output = child.wait_with_output().unwrap();
    assert_eq!(output.status.code(), Some(4), "{}", stderr(&output));
    assert!(sent.elapsed() < Duration::from_secs(10));
}

/// Weak case: a 0-byte table in a folder recorded complete (as a kill in
/// an older version left it) is recognised and rebuilt by `--resume`.
#[test]
fn weak_an_emptied_table_in_a_complete_folder_is_rebuilt_by_resume() {
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), "m", 20, |_| {});
    let clean = clean_run(dir.path(), &m, "16");
    let out = clean_run(dir.path(), &manifest(dir.path(), "copy", 20, |_| {}), "16");
    std::fs::write(out.join("summary.parquet"), b"").unwrap();
    assert!(idmp::run_folder::verify_outputs(&out).is_err());
    let resumed = run(&["run", s(&m), "--out", s(&out), "--resume"]);
    // The copy's manifest has another file name but the same content.
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    assert!(
        stderr(&resumed).contains("summary.parquet"),
        "{}",
        stderr(&resumed)
    );
    assert_finished(&out, 100u64.div_ceil(16));
    assert_same_tables(&out, &clean);
}

/// `idmp plot` redraws into a complete folder and keeps it complete.
#[test]
fn plot_keeps_a_complete_folder_verified() {
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), "m", 4, |_| {});
    let out = clean_run(dir.path(), &m, "16");
    std::fs::write(out.join("summary.png"), b"not a png").unwrap();
    assert!(idmp::run_folder::verify_outputs(&out).is_err());
    let plotted = run(&["plot", s(&out)]);
    assert!(plotted.status.success(), "{}", stderr(&plotted));
    idmp::run_folder::verify_outputs(&out).expect("verified after plot");
    let missing = run(&["plot", s(&dir.path().join("nonexistent"))]);
    assert_eq!(missing.status.code(), Some(2));
    assert!(!dir.path().join("nonexistent").exists());
}

/// Weak case: the sessions of random axes are validated once per folder,
/// before it is started, not again on every `--resume`.
#[test]
fn weak_resume_does_not_validate_random_sessions_again() {
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), "m", 20, |m| {
        m["sweep"]["random"] = json!([{
            "parameter": "agents.P.start[1]", "name": "p_start_y", "uniform": [24, 26]
        }]);
    });
    let out = dir.path().join("x");
    let args = ["run", s(&m), "--out", s(&out), "--chunk-size", "16"];
    let killed = run_with_fault(&args, "kill-before:sessions.parquet");
    assert_eq!(killed.status.signal(), Some(9));
    assert!(
        stderr(&killed).contains("validating the 100 sessions"),
        "{}",
        stderr(&killed)
    );
    let resumed = run(&[&args[..], &["--resume"]].concat());
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    assert!(
        !stderr(&resumed).contains("validating"),
        "{}",
        stderr(&resumed)
    );
    assert_finished(&out, 100u64.div_ceil(16));
}

/// Review finding: `parts/` swapped for a link to another folder while a
/// run goes on; nothing is written, appended or removed there.
#[test]
fn parts_swapped_for_a_link_mid_run_is_never_written_through() {
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), "m", 2000, |_| {});
    let victim = dir.path().join("victim/parts");
    std::fs::create_dir_all(&victim).unwrap();
    std::fs::write(victim.join("ledger.jsonl"), "user data\n").unwrap();
    std::fs::write(victim.join("sessions-00000009.parquet"), "theirs").unwrap();
    let out = dir.path().join("w");
    let mut child = idmp()
        .args(["run", s(&m), "--out", s(&out), "--chunk-size", "128"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(60);
    while !out.join("parts/ledger.jsonl").exists() {
        assert!(Instant::now() < deadline);
        std::thread::sleep(Duration::from_millis(5));
    }
    std::fs::rename(out.join("parts"), out.join("parts.real")).unwrap();
    std::os::unix::fs::symlink(&victim, out.join("parts")).unwrap();
    let _ = child.wait().unwrap();
    let mut names: Vec<String> = std::fs::read_dir(&victim)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["ledger.jsonl", "sessions-00000009.parquet"]);
    assert_eq!(
        std::fs::read_to_string(victim.join("ledger.jsonl")).unwrap(),
        "user data\n"
    );
    assert_eq!(
        std::fs::read_to_string(victim.join("sessions-00000009.parquet")).unwrap(),
        "theirs"
    );
}

/// Review finding: an output dropped from run.json's record (with its file
/// damaged or removed) makes the folder incomplete, not complete.
#[test]
fn an_output_missing_from_the_record_is_incomplete_and_rebuilt() {
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), "m", 4, |_| {});
    let clean = clean_run(dir.path(), &m, "16");
    let out = clean_run(dir.path(), &manifest(dir.path(), "copy", 4, |_| {}), "16");
    let mut bytes = std::fs::read(out.join("sessions.parquet")).unwrap();
    let middle = bytes.len() / 2;
    bytes[middle] ^= 1;
    std::fs::write(out.join("sessions.parquet"), bytes).unwrap();
    std::fs::remove_file(out.join("trials.parquet")).unwrap();
    edit_json(&out.join("run.json"), |r| {
        let outputs = r["outputs"].as_object_mut().unwrap();
        outputs.remove("sessions.parquet");
        outputs.remove("trials.parquet");
    });
    let compared = run(&["compare", s(&out), s(&clean)]);
    assert_eq!(compared.status.code(), Some(2), "{}", stderr(&compared));
    let resumed = run(&["run", s(&m), "--out", s(&out), "--resume"]);
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    assert!(!String::from_utf8_lossy(&resumed.stdout).contains("nothing to do"));
    assert_finished(&out, 20u64.div_ceil(16));
    assert_same_tables(&out, &clean);
}

/// Review finding: a chunk whose parts match a forged ledger line but hold
/// another chunk's sessions is recomputed, not a dead end.
#[test]
fn a_chunk_holding_another_chunks_sessions_is_recomputed() {
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), "m", 20, |_| {});
    let out = unassembled(dir.path(), &m, "x", "16");
    for table in ["sessions", "trials"] {
        std::fs::copy(
            out.join(format!("parts/{table}-00000000.parquet")),
            out.join(format!("parts/{table}-00000002.parquet")),
        )
        .unwrap();
    }
    let ledger = out.join("parts/ledger.jsonl");
    let lines: Vec<Value> = std::fs::read_to_string(&ledger)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let zero = lines.iter().find(|l| l["chunk"] == 0).unwrap().clone();
    let forged: String = lines
        .iter()
        .map(|l| {
            let mut l = l.clone();
            if l["chunk"] == 2 {
                l["trials_part"] = zero["trials_part"].clone();
                l["sessions_part"] = zero["sessions_part"].clone();
            }
            l.to_string() + "\n"
        })
        .collect();
    std::fs::write(&ledger, forged).unwrap();
    resume_recomputes(dir.path(), &m, &out, 2, "");
}

/// Review finding: merge's errors name merge's own next step.
#[test]
fn merge_refuses_a_repeated_shard_and_its_own_output_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), "m", 4, |_| {});
    let shards = two_shards(dir.path(), &m);
    let twice = run(&[
        "merge",
        "--out",
        s(&dir.path().join("m1")),
        s(&shards[0]),
        s(&shards[0]),
    ]);
    assert_eq!(twice.status.code(), Some(2));
    assert!(
        stderr(&twice).contains("listed twice"),
        "{}",
        stderr(&twice)
    );
    let into_shard = run(&[
        "merge",
        "--out",
        s(&shards[1]),
        s(&shards[0]),
        s(&shards[1]),
    ]);
    assert_eq!(into_shard.status.code(), Some(2));
    assert!(
        stderr(&into_shard).contains("is one of the shard folders"),
        "{}",
        stderr(&into_shard)
    );
    let merged = dir.path().join("merged");
    let args = ["merge", "--out", s(&merged), s(&shards[0]), s(&shards[1])];
    assert!(run(&args).status.success());
    let again = run(&args);
    assert_eq!(again.status.code(), Some(2));
    assert!(
        stderr(&again).contains("--force") && !stderr(&again).contains("--resume"),
        "{}",
        stderr(&again)
    );
}

/// Second review: the run folder itself swapped for a link while a run
/// goes on; the link's target is not written, appended or emptied.
#[test]
fn the_run_folder_swapped_for_a_link_mid_run_is_never_written_through() {
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), "m", 2000, |_| {});
    // The victim looks like a run folder of ours: same names everywhere.
    let victim = unassembled(
        dir.path(),
        &manifest(dir.path(), "v", 20, |_| {}),
        "victim",
        "16",
    );
    let snapshot = |d: &Path| -> Vec<(String, Vec<u8>)> {
        let mut files = Vec::new();
        for sub in ["", "parts"] {
            for e in std::fs::read_dir(d.join(sub)).unwrap() {
                let e = e.unwrap();
                if e.file_type().unwrap().is_file() {
                    files.push((
                        format!("{sub}/{}", e.file_name().to_string_lossy()),
                        std::fs::read(e.path()).unwrap(),
                    ));
                }
            }
        }
        files.sort();
        files
    };
    let before = snapshot(&victim);
    let out = dir.path().join("w");
    let mut child = idmp()
        .args(["run", s(&m), "--out", s(&out), "--chunk-size", "128"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(60);
    while !out.join("parts/ledger.jsonl").exists() {
        assert!(Instant::now() < deadline);
        std::thread::sleep(Duration::from_millis(5));
    }
    std::fs::rename(&out, dir.path().join("w.real")).unwrap();
    std::os::unix::fs::symlink(&victim, &out).unwrap();
    let status = child.wait().unwrap();
    assert_eq!(snapshot(&victim), before, "the link's target changed");
    // The run went on in its own (moved) folder.
    assert!(status.success());
    idmp::run_folder::verify_outputs(&dir.path().join("w.real")).unwrap();
}

/// Second review: parts and their ledger line copied from a folder of
/// another manifest are recomputed, not assembled.
#[test]
fn parts_from_another_manifest_are_recomputed() {
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), "m", 20, |_| {});
    let other = manifest(dir.path(), "other", 20, |m| m["sweep"]["seed"] = json!(999));
    let y = unassembled(dir.path(), &m, "y", "16");
    let x = unassembled(dir.path(), &other, "x", "16");
    for table in ["sessions", "trials"] {
        let name = format!("parts/{table}-00000003.parquet");
        std::fs::copy(x.join(&name), y.join(&name)).unwrap();
    }
    let line = |d: &Path| -> String {
        std::fs::read_to_string(d.join("parts/ledger.jsonl"))
            .unwrap()
            .lines()
            .find(|l| l.contains("\"chunk\":3,"))
            .unwrap()
            .to_string()
    };
    let foreign = line(&x);
    let ledger = std::fs::read_to_string(y.join("parts/ledger.jsonl")).unwrap();
    std::fs::write(
        y.join("parts/ledger.jsonl"),
        ledger.replace(&line(&y), &foreign),
    )
    .unwrap();
    resume_recomputes(dir.path(), &m, &y, 3, "another manifest");
}

/// Second review: `plot` of an unfinished folder is refused (it used to
/// write learning.png into a sweep folder, which then never verified),
/// and such a stray file is removed by `--resume`.
#[test]
fn plot_refuses_an_unfinished_folder_and_resume_refuses_stray_plots() {
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), "m", 4, |_| {});
    let out = dir.path().join("p");
    let args = ["run", s(&m), "--out", s(&out), "--chunk-size", "16"];
    let killed = run_with_fault(&args, "kill-after:trials.parquet");
    assert_eq!(killed.status.signal(), Some(9));
    let plotted = run(&["plot", s(&out)]);
    assert_eq!(plotted.status.code(), Some(2), "{}", stderr(&plotted));
    assert!(
        stderr(&plotted).contains("--resume"),
        "{}",
        stderr(&plotted)
    );
    assert!(!out.join("learning.png").exists());
    // A file planted at a single run's name is not idmp's (the folder's
    // run.json does not record it, issue 24): --resume refuses it and
    // leaves it; once it is moved away the folder resumes.
    std::fs::write(out.join("learning.png"), "stray").unwrap();
    let resumed = run(&[&args[..], &["--resume"]].concat());
    assert_eq!(resumed.status.code(), Some(2), "{}", stderr(&resumed));
    assert!(
        stderr(&resumed).contains("learning.png"),
        "{}",
        stderr(&resumed)
    );
    assert_eq!(
        std::fs::read_to_string(out.join("learning.png")).unwrap(),
        "stray"
    );
    std::fs::remove_file(out.join("learning.png")).unwrap();
    let resumed = run(&[&args[..], &["--resume"]].concat());
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    assert_finished(&out, 20u64.div_ceil(16));
}

/// Second review: ledger numbers that overflow are bad lines (the chunk
/// is recomputed), not a panic.
#[test]
fn ledger_numbers_that_overflow_are_bad_lines_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), "m", 20, |_| {});
    let out = unassembled(dir.path(), &m, "x", "16");
    let ledger = out.join("parts/ledger.jsonl");
    let text = std::fs::read_to_string(&ledger).unwrap();
    let max = u64::MAX.to_string();
    let edited = text
        .replacen("\"chunk\":0,", &format!("\"chunk\":{max},"), 1)
        .replacen(
            "\"first_session\":16,",
            &format!("\"first_session\":{max},"),
            1,
        );
    assert_ne!(edited, text);
    std::fs::write(&ledger, edited).unwrap();
    let resumed = resume(&m, &out);
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    assert_finished(&out, 100u64.div_ceil(16));
    assert_same_tables(&out, &clean_run(dir.path(), &m, "16"));
}

/// Second review: `--resume --force` starts over; a failed merge leaves
/// no output folder behind.
#[test]
fn resume_with_force_starts_over_and_a_failed_merge_creates_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), "m", 4, |_| {});
    let out = unassembled(dir.path(), &m, "x", "16");
    let both = run(&["run", s(&m), "--out", s(&out), "--resume", "--force"]);
    assert!(both.status.success(), "{}", stderr(&both));
    idmp::run_folder::verify_outputs(&out).unwrap();
    let r2 = dir.path().join("r2");
    let merge = run(&["merge", "--out", s(&r2), s(&out)]);
    assert_eq!(merge.status.code(), Some(2), "{}", stderr(&merge));
    assert!(!r2.exists(), "a failed merge created its --out");
}

/// Third review: a lock file hard-linked to a file elsewhere is refused;
/// the other file keeps its content.
#[test]
fn a_hard_linked_lock_file_is_refused_and_its_twin_kept() {
    let dir = tempfile::tempdir().unwrap();
    let victim = dir.path().join("victim.txt");
    std::fs::write(&victim, "1\n2\n3\n").unwrap();
    let out = dir.path().join("h");
    std::fs::create_dir(&out).unwrap();
    std::fs::hard_link(&victim, out.join(".idmp.lock")).unwrap();
    let single = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("experiments/fig1.json");
    let m = manifest(dir.path(), "m", 4, |_| {});
    for args in [
        vec!["run", s(&single), "--out", s(&out)],
        vec!["run", s(&m), "--out", s(&out), "--force"],
        vec!["plot", s(&out)],
    ] {
        let output = run(&args);
        assert_eq!(
            output.status.code(),
            Some(2),
            "{args:?}: {}",
            stderr(&output)
        );
        // `plot` refuses a folder that is not a finished run before it
        // touches the lock file at all (issue 24).
        assert!(
            stderr(&output).contains("hard links")
                || args[0] == "plot" && stderr(&output).contains("not a complete run folder"),
            "{}",
            stderr(&output)
        );
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "1\n2\n3\n");
    }
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &to.join(e.file_name()));
        } else {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

/// Third review: a part damaged and re-hashed into its ledger line can
/// pass the open-time checks (checksum, metadata, session column) and
/// fail only at assembly; the chunk is then dropped from the ledger, so
/// the next `--resume` recomputes it instead of failing forever. The test
/// searches for such a damage (one that the first check already catches,
/// or that decodes silently, is not this case).
#[test]
fn a_rehashed_unreadable_part_is_recomputed_on_the_next_resume() {
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), "m", 20, |_| {});
    let pristine = unassembled(dir.path(), &m, "pristine", "16");
    let clean = clean_run(dir.path(), &m, "16");
    let name = "parts/trials-00000002.parquet";
    let length = std::fs::metadata(pristine.join(name)).unwrap().len() as usize;
    let mut found = false;
    for step in 1..40 {
        let out = dir.path().join(format!("try{step}"));
        copy_dir(&pristine, &out);
        let original = std::fs::read(out.join(name)).unwrap();
        let mut bytes = original.clone();
        bytes[length * step / 40] ^= 0xff;
        std::fs::write(out.join(name), &bytes).unwrap();
        let ledger = out.join("parts/ledger.jsonl");
        let text = std::fs::read_to_string(&ledger).unwrap().replace(
            &idmp::folder::Checksum::of(&original).blake3,
            &idmp::folder::Checksum::of(&bytes).blake3,
        );
        std::fs::write(&ledger, text).unwrap();
        let args = [
            "run",
            s(&m),
            "--out",
            s(&out),
            "--chunk-size",
            "16",
            "--resume",
        ];
        let first = run(&args);
        if !stderr(&first).contains("no longer listed as committed") {
            continue;
        }
        assert_eq!(first.status.code(), Some(2), "{}", stderr(&first));
        let second = run(&args);
        assert!(second.status.success(), "{}", stderr(&second));
        assert_finished(&out, 100u64.div_ceil(16));
        assert_same_tables(&out, &clean);
        found = true;
        break;
    }
    assert!(found, "no damage reached assembly");
}

/// Third review: merge refuses an `--out` inside one of the shards.
#[test]
fn merge_refuses_an_out_inside_a_shard() {
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), "m", 4, |_| {});
    let shards = two_shards(dir.path(), &m);
    let inside = shards[0].join("sub");
    let merge = run(&["merge", "--out", s(&inside), s(&shards[0]), s(&shards[1])]);
    assert_eq!(merge.status.code(), Some(2), "{}", stderr(&merge));
    assert!(!inside.exists());
}
