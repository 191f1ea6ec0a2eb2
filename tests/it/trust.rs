//! Trust, round three (issue 24): the files a manifest refers to are part
//! of a run's identity, every destination follows the folder rules, every
//! read is bounded and typed, work is bounded, JSON is strict. One test per
//! row of the issue's table (`row_NN_…`) and per listed message
//! (`message_…`), and a property test over file types × every command that
//! reads a path. Each runs the binary (`IDMP_BIN` runs them against
//! another build, such as 0.2.0, to see them fail there); every child runs
//! under a time limit and a 4 GiB address-space limit, so a build that
//! blocks or allocates without bound fails the test instead of hanging it.
use super::common::{binary, repo, s};
use serde_json::{Value, json};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// A finished child: its output, how long it took, and whether it had to
/// be killed at the time limit.
struct Ran {
    output: Output,
    seconds: f64,
    timed_out: bool,
}

impl Ran {
    fn code(&self) -> Option<i32> {
        self.output.status.code()
    }
    fn stderr(&self) -> String {
        String::from_utf8_lossy(&self.output.stderr).into_owned()
    }
    fn stdout(&self) -> String {
        String::from_utf8_lossy(&self.output.stdout).into_owned()
    }
    /// Exit 2 (bad input), in time, with `words` (each) in the message.
    fn refused(&self, words: &[&str]) {
        let message = self.stderr();
        assert!(!self.timed_out, "blocked until killed: {message}");
        assert_eq!(self.code(), Some(2), "{message}");
        for word in words {
            assert!(message.contains(word), "wanted {word:?} in: {message}");
        }
        // Shown with `cargo test --test trust -- --nocapture`.
        eprintln!("[exit 2 in {:.2} s] {}", self.seconds, message.trim());
    }
    fn ok(&self) {
        assert!(!self.timed_out, "blocked until killed: {}", self.stderr());
        assert_eq!(self.code(), Some(0), "{}", self.stderr());
    }
}

/// Runs idmp with `args` in `cwd` (with `env`), killed after `limit`.
fn run_in(cwd: Option<&Path>, env: &[(&str, &str)], args: &[&str], limit: Duration) -> Ran {
    let mut command = Command::new(binary());
    command
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    for var in [
        "SLURM_ARRAY_TASK_ID",
        "SLURM_ARRAY_TASK_COUNT",
        "SLURM_ARRAY_TASK_MIN",
    ] {
        command.env_remove(var);
    }
    command.envs(env.iter().copied());
    if let Some(cwd) = cwd {
        command.current_dir(cwd);
    }
    // SAFETY: only async-signal-safe setrlimit between fork and exec.
    unsafe {
        command.pre_exec(|| {
            let limit = libc::rlimit {
                rlim_cur: 4 << 30,
                rlim_max: 4 << 30,
            };
            libc::setrlimit(libc::RLIMIT_AS, &limit);
            Ok(())
        });
    }
    let started = Instant::now();
    let mut child = command.spawn().expect("start idmp");
    let mut timed_out = false;
    loop {
        if child.try_wait().expect("wait").is_some() {
            break;
        }
        if started.elapsed() > limit {
            timed_out = true;
            let _ = child.kill();
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let output = child.wait_with_output().expect("output");
    Ran {
        output,
        seconds: started.elapsed().as_secs_f64(),
        timed_out,
    }
}

fn idmp(args: &[&str]) -> Ran {
    run_in(None, &[], args, Duration::from_secs(120))
}

fn quick(args: &[&str]) -> Ran {
    run_in(None, &[], args, Duration::from_secs(20))
}

fn blake3_hex(bytes: &[u8]) -> String {
    blake3::hash(bytes).to_hex().to_string()
}

/// 900 rows of a reach along x with a bump in y (cm, one per 5 ms).
fn reach_csv(bump: f64) -> String {
    let mut text = String::from("x,y,z\n");
    for n in 0..900 {
        let t = n as f64 / 899.0;
        let y = bump * (-(t - 0.5) * (t - 0.5) / 0.02).exp();
        text.push_str(&format!("{:.6},{y:.6},0\n", 200.0 * t));
    }
    text
}

/// A sweep in `dir` whose P fits `demos/reach.csv` (relative, the shipped
/// style): 2 cells x `replicates`.
fn demo_sweep(dir: &Path, replicates: usize) -> PathBuf {
    std::fs::create_dir_all(dir.join("demos")).unwrap();
    std::fs::write(dir.join("demos/reach.csv"), reach_csv(10.0)).unwrap();
    let manifest = json!({
        "name": "demo_sweep",
        "kernels": { "count": 10 },
        "agents": {
            "P": { "demonstration": { "file": "demos/reach.csv" } },
            "Q": { "start": [0, -25, 0], "goal": [200, -25, 0], "learning_rate": 0.2, "learns": ["y"] }
        },
        "obstacles": [{ "at": [100, -20, 0] }],
        "max_learning_trials": 20,
        "jitter": { "start": 1, "goal": 1 },
        "sweep": {
            "grid": [{ "parameter": "agents.Q.learning_rate", "values": [0.1, 0.4] }],
            "replicates": replicates,
            "seed": 7
        }
    });
    let path = dir.join("sweep.json");
    std::fs::write(&path, manifest.to_string()).unwrap();
    path
}

/// fig3d with `replicates` per μ, edited by `edit`.
fn fig3d(dir: &Path, name: &str, replicates: usize, edit: impl FnOnce(&mut Value)) -> PathBuf {
    let text = std::fs::read_to_string(repo("experiments/fig3d.json")).unwrap();
    let mut m: Value = serde_json::from_str(&text).unwrap();
    m["sweep"]["replicates"] = json!(replicates);
    edit(&mut m);
    let path = dir.join(format!("{name}.json"));
    std::fs::write(&path, m.to_string()).unwrap();
    path
}

/// fig3d over a 50 x 50 grid (μ, k) with six uniform random axes (64
/// combinations of extremes per cell), 2 replicates.
fn wide(dir: &Path) -> PathBuf {
    fig3d(dir, "wide", 2, |m| {
        let values = |from: f64, step: f64| -> Vec<f64> {
            (0..50).map(|i| from + step * i as f64).collect()
        };
        m["sweep"]["grid"] = json!([
            { "parameter": "agents.*.learning_rate", "values": values(0.01, 0.01) },
            { "parameter": "parameters.spring_constant", "values": values(0.5, 0.01) }
        ]);
        let mut random: Vec<Value> = ["agents.P.mass", "agents.Q.mass"]
            .iter()
            .map(|p| json!({ "parameter": p, "uniform": [0.9, 1.1] }))
            .collect();
        for (agent, i) in [("P", 0), ("P", 2), ("Q", 0), ("Q", 2)] {
            random.push(json!({
                "parameter": format!("agents.{agent}.start[{i}]"),
                "name": format!("{agent}_start_{i}"),
                "uniform": [-1, 1]
            }));
        }
        m["sweep"]["random"] = json!(random);
    })
}

/// A single-experiment manifest (fig2) edited by `edit`.
fn single(dir: &Path, name: &str, edit: impl FnOnce(&mut Value)) -> PathBuf {
    let text = std::fs::read_to_string(repo("experiments/fig2.json")).unwrap();
    let mut m: Value = serde_json::from_str(&text).unwrap();
    m["name"] = json!(name);
    edit(&mut m);
    let path = dir.join(format!("{name}.json"));
    std::fs::write(&path, m.to_string()).unwrap();
    path
}

fn same_tables(a: &Path, b: &Path) {
    let compared = quick(&["compare", s(a), s(b)]);
    compared.ok();
}

fn mkfifo(path: &Path) {
    let c = std::ffi::CString::new(path.to_str().unwrap()).unwrap();
    // SAFETY: a valid NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0, "mkfifo");
}

/// A character device like /dev/zero at `path` (needs root; false if the
/// node cannot be made here).
fn mkdev_zero(path: &Path) -> bool {
    let c = std::ffi::CString::new(path.to_str().unwrap()).unwrap();
    // SAFETY: a valid NUL-terminated path; makedev(1, 5) is /dev/zero.
    unsafe { libc::mknod(c.as_ptr(), libc::S_IFCHR | 0o644, libc::makedev(1, 5)) == 0 }
}

/// A finished single run of fig2 in `dir/name`.
fn finished_single(dir: &Path, name: &str) -> PathBuf {
    let m = single(dir, name, |_| {});
    let out = dir.join(name);
    idmp(&["run", s(&m), "--out", s(&out)]).ok();
    out
}

/// Records `file` (in a finished folder) anew in run.json's outputs, as
/// someone re-hashing an edited table would.
fn rehash(dir: &Path, file: &str) {
    let path = dir.join("run.json");
    let mut info: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let bytes = std::fs::read(dir.join(file)).unwrap();
    info["outputs"][file] = json!({ "bytes": bytes.len(), "blake3": blake3_hex(&bytes) });
    std::fs::write(&path, serde_json::to_string_pretty(&info).unwrap()).unwrap();
}

/// The files directly in `dir`, sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn row_01_edited_recording_between_kill_and_resume_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let m = demo_sweep(dir.path(), 6);
    let original = std::fs::read(dir.path().join("demos/reach.csv")).unwrap();
    let out = dir.path().join("x");
    let args = ["run", s(&m), "--out", s(&out), "--chunk-size", "4"];
    let killed = run_in(
        None,
        &[("IDMP_FAULT", "kill-before:sessions.parquet")],
        &args,
        Duration::from_secs(120),
    );
    assert_eq!(
        std::os::unix::process::ExitStatusExt::signal(&killed.output.status),
        Some(9),
        "{}",
        killed.stderr()
    );
    // The recording is edited between the kill and the resume.
    let edited = reach_csv(12.0);
    std::fs::write(dir.path().join("demos/reach.csv"), &edited).unwrap();
    let ledger = std::fs::read(out.join("parts/ledger.jsonl")).unwrap();
    let parts = listing(&out.join("parts"));
    let resumed = idmp(&[&args[..], &["--resume"]].concat());
    resumed.refused(&[
        "demos/reach.csv",
        &blake3_hex(&original),
        &blake3_hex(edited.as_bytes()),
        "--resume",
    ]);
    assert!(!out.join("sessions.parquet").exists());
    // Nothing committed is lost by the refusal.
    assert_eq!(
        std::fs::read(out.join("parts/ledger.jsonl")).unwrap(),
        ledger
    );
    assert_eq!(listing(&out.join("parts")), parts);
    // The folder resumes from its own copy, and equals a clean run of the
    // original recording.
    let from_copy = out.join("manifest.json");
    idmp(&[
        "run",
        s(&from_copy),
        "--out",
        s(&out),
        "--chunk-size",
        "4",
        "--resume",
    ])
    .ok();
    std::fs::write(dir.path().join("demos/reach.csv"), &original).unwrap();
    let clean = dir.path().join("clean");
    idmp(&["run", s(&m), "--out", s(&clean), "--chunk-size", "4"]).ok();
    same_tables(&out, &clean);
}

#[test]
fn row_01_shards_run_with_different_recordings_are_not_merged() {
    let dir = tempfile::tempdir().unwrap();
    let m = demo_sweep(dir.path(), 6);
    let original = std::fs::read(dir.path().join("demos/reach.csv")).unwrap();
    let shard = |i: usize| {
        let out = dir.path().join(format!("s{i}"));
        let index = format!("{i}/2");
        idmp(&[
            "run",
            s(&m),
            "--out",
            s(&out),
            "--chunk-size",
            "4",
            "--shard",
            &index,
        ])
        .ok();
        out
    };
    let s0 = shard(0);
    let edited = reach_csv(12.0);
    std::fs::write(dir.path().join("demos/reach.csv"), &edited).unwrap();
    let s1 = shard(1);
    let merged = dir.path().join("merged");
    let refused = idmp(&["merge", "--out", s(&merged), s(&s0), s(&s1)]);
    refused.refused(&[
        "demos/reach.csv",
        &blake3_hex(&original),
        &blake3_hex(edited.as_bytes()),
    ]);
    assert!(!merged.exists(), "a refused merge created its --out");
}

#[test]
fn row_02_merge_and_shard_resume_of_a_relative_recording_use_the_copies() {
    let dir = tempfile::tempdir().unwrap();
    let m = demo_sweep(dir.path(), 6);
    let shards: Vec<PathBuf> = (0..2)
        .map(|i| {
            let out = dir.path().join(format!("s{i}"));
            let index = format!("{i}/2");
            let args = [
                "run",
                s(&m),
                "--out",
                s(&out),
                "--chunk-size",
                "4",
                "--shard",
                &index,
            ];
            idmp(&args).ok();
            out
        })
        .collect();
    let clean = dir.path().join("clean");
    idmp(&["run", s(&m), "--out", s(&clean), "--chunk-size", "4"]).ok();
    // The original is moved away: the folders carry their copies.
    std::fs::rename(dir.path().join("demos"), dir.path().join("moved")).unwrap();
    // The documented shard-resume command.
    let own = shards[0].join("manifest.json");
    idmp(&[
        "run",
        s(&own),
        "--out",
        s(&shards[0]),
        "--shard",
        "0/2",
        "--chunk-size",
        "4",
        "--resume",
    ])
    .ok();
    // A different file planted where the relative path of a shard's
    // manifest.json points is never read.
    std::fs::create_dir_all(shards[0].join("demos")).unwrap();
    std::fs::write(shards[0].join("demos/reach.csv"), reach_csv(30.0)).unwrap();
    let merged = dir.path().join("merged");
    idmp(&["merge", "--out", s(&merged), s(&shards[0]), s(&shards[1])]).ok();
    same_tables(&merged, &clean);
    // And the merged folder re-runs a session from its own copy.
    let session = dir.path().join("session");
    idmp(&[
        "run",
        s(&merged.join("manifest.json")),
        "--session",
        "3",
        "--out",
        s(&session),
    ])
    .ok();
}

#[test]
fn row_03_fit_into_a_users_folder_or_a_run_folder_follows_the_folder_rules() {
    let dir = tempfile::tempdir().unwrap();
    let recording = repo("experiments/demos/reach.csv");
    // A user's folder with their own weights.parquet.
    let user = dir.path().join("user");
    std::fs::create_dir_all(&user).unwrap();
    std::fs::write(user.join("weights.parquet"), "the user's weights").unwrap();
    quick(&["fit", s(&recording), "--out", s(&user)]).refused(&["weights.parquet", "--force"]);
    quick(&["fit", s(&recording), "--out", s(&user), "--force"])
        .refused(&["weights.parquet", "did not write"]);
    assert_eq!(
        std::fs::read_to_string(user.join("weights.parquet")).unwrap(),
        "the user's weights"
    );
    assert!(
        !user.join(".idmp.lock").exists(),
        "a refused fit left a lock file"
    );
    // A finished run folder is not replaced without --force.
    let finished = finished_single(dir.path(), "done");
    let before = listing(&finished);
    quick(&["fit", s(&recording), "--out", s(&finished)]).refused(&["already holds a run"]);
    assert_eq!(listing(&finished), before);
    // A fresh folder: fitted, recorded.
    let fresh = dir.path().join("fit");
    let fitted = quick(&["fit", s(&recording), "--out", s(&fresh)]);
    fitted.ok();
    // It records what it wrote, with checksums, and a copy of the recording.
    let info: Value =
        serde_json::from_str(&std::fs::read_to_string(fresh.join("run.json")).unwrap()).unwrap();
    for file in ["weights.parquet", "fits.parquet", "fit.png"] {
        let bytes = std::fs::read(fresh.join(file)).unwrap();
        assert_eq!(
            info["outputs"][file]["blake3"].as_str(),
            Some(blake3_hex(&bytes).as_str()),
            "{file}"
        );
    }
    let copy = info["inputs"][0]["copy"].as_str().unwrap();
    assert_eq!(
        std::fs::read(fresh.join(copy)).unwrap(),
        std::fs::read(&recording).unwrap()
    );
    // A second fit into it needs --force, and then replaces its own files.
    quick(&["fit", s(&recording), "--out", s(&fresh)]).refused(&["--force"]);
    quick(&["fit", s(&recording), "--out", s(&fresh), "--force"]).ok();
    // While another process holds the folder's lock, fit waits for nothing.
    let held = idmp::folder::FolderLock::acquire(&fresh).unwrap();
    quick(&["fit", s(&recording), "--out", s(&fresh), "--force"]).refused(&["in use"]);
    drop(held);
}

#[test]
fn row_04_force_never_replaces_a_users_manifest_run_json_or_summary_png() {
    let dir = tempfile::tempdir().unwrap();
    let m = fig3d(dir.path(), "m", 4, |_| {});
    let project = dir.path().join("project");
    std::fs::create_dir_all(&project).unwrap();
    let mine = [
        ("manifest.json", "{\"my\": \"manifest\"}"),
        ("run.json", "{\"my\": \"run record\"}"),
        ("summary.png", "my figure"),
    ];
    for (name, text) in mine {
        std::fs::write(project.join(name), text).unwrap();
    }
    let forced = idmp(&["run", s(&m), "--out", s(&project), "--force"]);
    forced.refused(&["did not write"]);
    for (name, text) in mine {
        assert_eq!(
            std::fs::read_to_string(project.join(name)).unwrap(),
            text,
            "{name}"
        );
    }
    // The same for a single run.
    let one = single(dir.path(), "one", |_| {});
    idmp(&["run", s(&one), "--out", s(&project), "--force"]).refused(&["did not write"]);
    for (name, text) in mine {
        assert_eq!(std::fs::read_to_string(project.join(name)).unwrap(), text);
    }
}

#[test]
fn row_05_a_refused_run_leaves_no_lock_file() {
    let dir = tempfile::tempdir().unwrap();
    let m = fig3d(dir.path(), "m", 4, |_| {});
    let user = dir.path().join("user");
    std::fs::create_dir_all(&user).unwrap();
    std::fs::write(user.join("notes.txt"), "mine").unwrap();
    idmp(&["run", s(&m), "--out", s(&user)]).refused(&["notes.txt"]);
    assert_eq!(listing(&user), ["notes.txt"]);
    // --out pointed at a sweep's parts/: refused, nothing created there,
    // and the sweep's own --resume still works.
    let out = dir.path().join("x");
    let args = ["run", s(&m), "--out", s(&out), "--chunk-size", "4"];
    let killed = run_in(
        None,
        &[("IDMP_FAULT", "kill-before:sessions.parquet")],
        &args,
        Duration::from_secs(120),
    );
    assert!(killed.code().is_none(), "{}", killed.stderr());
    let parts = out.join("parts");
    let before = listing(&parts);
    idmp(&["run", s(&m), "--out", s(&parts)]).refused(&["did not write"]);
    assert_eq!(listing(&parts), before);
    idmp(&[&args[..], &["--resume"]].concat()).ok();
    assert!(out.join("sessions.parquet").is_file());
}

#[test]
fn row_06_a_link_at_the_default_results_folder_is_not_followed() {
    let dir = tempfile::tempdir().unwrap();
    let m = single(dir.path(), "linked", |_| {});
    let elsewhere = dir.path().join("elsewhere");
    std::fs::create_dir_all(&elsewhere).unwrap();
    std::fs::write(elsewhere.join("sessions.parquet"), "the user's table").unwrap();
    let cwd = dir.path().join("clone");
    std::fs::create_dir_all(cwd.join("results")).unwrap();
    std::os::unix::fs::symlink(&elsewhere, cwd.join("results/linked")).unwrap();
    let ran = run_in(
        Some(&cwd),
        &[],
        &["run", s(&m), "--force"],
        Duration::from_secs(60),
    );
    ran.refused(&["results/linked", "symbolic link", "--out"]);
    assert_eq!(listing(&elsewhere), ["sessions.parquet"]);
    assert_eq!(
        std::fs::read_to_string(elsewhere.join("sessions.parquet")).unwrap(),
        "the user's table"
    );
    // `results` itself a link: refused the same way.
    std::fs::remove_dir_all(cwd.join("results")).unwrap();
    std::os::unix::fs::symlink(&elsewhere, cwd.join("results")).unwrap();
    let ran = run_in(Some(&cwd), &[], &["run", s(&m)], Duration::from_secs(60));
    ran.refused(&["symbolic link"]);
    assert_eq!(listing(&elsewhere), ["sessions.parquet"]);
    // Named on purpose, the link is the user's choice.
    let named = cwd.join("results");
    let ran = run_in(
        Some(&cwd),
        &[],
        &["run", s(&m), "--out", s(&named.join("linked"))],
        Duration::from_secs(60),
    );
    ran.ok();
    assert!(elsewhere.join("linked/sessions.parquet").is_file());
}

#[test]
fn row_07_time_in_microseconds_and_absurd_rows_are_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let mut micro = String::from("x,y,z,time_s\n");
    for n in 0..900 {
        micro.push_str(&format!("{n},0,0,{}\n", n * 5000));
    }
    let micro_path = dir.path().join("micro.csv");
    std::fs::write(&micro_path, micro).unwrap();
    let far_path = dir.path().join("far.csv");
    std::fs::write(&far_path, "x,y,z,time_s\n0,0,0,0\n1,0,0,1e300\n").unwrap();
    for path in [&micro_path, &far_path] {
        let fitted = quick(&["fit", s(path), "--out", s(&dir.path().join("never"))]);
        fitted.refused(&[s(path), "time_s", "seconds", "line "]);
        assert!(fitted.seconds < 10.0, "took {} s", fitted.seconds);
        // Through a manifest: plan and run refuse it the same way.
        let m = single(dir.path(), "m", |m| {
            m["agents"]["P"] = json!({ "demonstration": { "file": s(path) } });
        });
        quick(&["plan", s(&m)]).refused(&["agents.P.demonstration.file", "time_s"]);
        quick(&["run", s(&m), "--out", s(&dir.path().join("never"))]).refused(&["time_s"]);
    }
    assert!(!dir.path().join("never").exists());
}

#[test]
fn row_08_decimal_float16_and_map_columns_are_exit_2_naming_the_column() {
    let dir = tempfile::tempdir().unwrap();
    for kind in ["decimal", "float16", "map"] {
        let recording = repo(&format!("tests/data/hostile/x_{kind}.parquet"));
        quick(&["fit", s(&recording), "--out", s(&dir.path().join("never"))]).refused(&[
            "column `x`",
            &format!("has the type {kind}"),
            "Float64",
        ]);
        let m = single(dir.path(), kind, |m| {
            m["agents"]["P"] = json!({ "demonstration": { "file": s(&recording) } });
        });
        quick(&["plan", s(&m)]).refused(&["column `x`", kind]);
        quick(&["run", s(&m), "--out", s(&dir.path().join("never"))]).refused(&[kind]);
    }
    // The same types planted in a finished folder's table and re-hashed:
    // plot and compare refuse the table by name, no panic.
    let a = finished_single(dir.path(), "a");
    let b = finished_single(dir.path(), "b");
    for kind in ["decimal", "float16", "map"] {
        std::fs::copy(
            repo(&format!("tests/data/hostile/x_{kind}.parquet")),
            b.join("obstacles.parquet"),
        )
        .unwrap();
        rehash(&b, "obstacles.parquet");
        quick(&["plot", s(&b)]).refused(&["obstacles.parquet", "column `x`", kind]);
        quick(&["compare", s(&a), s(&b)]).refused(&["obstacles.parquet", kind]);
    }
}

#[test]
fn row_09_fifos_and_devices_at_idmps_file_names_never_block() {
    let dir = tempfile::tempdir().unwrap();
    let a = finished_single(dir.path(), "a");
    let b = finished_single(dir.path(), "b");
    // A FIFO at run.json: compare and plot say what it is.
    std::fs::remove_file(b.join("run.json")).unwrap();
    mkfifo(&b.join("run.json"));
    quick(&["compare", s(&a), s(&b)]).refused(&["run.json", "FIFO"]);
    quick(&["plot", s(&b)]).refused(&["run.json", "FIFO"]);
    // A FIFO at a table recorded complete.
    let c = finished_single(dir.path(), "c");
    std::fs::remove_file(c.join("sessions.parquet")).unwrap();
    mkfifo(&c.join("sessions.parquet"));
    quick(&["compare", s(&a), s(&c)]).refused(&["sessions.parquet", "FIFO"]);
    quick(&["plot", s(&c)]).refused(&["sessions.parquet"]);
    // A device node (like /dev/zero) at a table: never hashed forever.
    let d = finished_single(dir.path(), "d");
    std::fs::remove_file(d.join("trials.parquet")).unwrap();
    if mkdev_zero(&d.join("trials.parquet")) {
        quick(&["compare", s(&a), s(&d)]).refused(&["trials.parquet", "device"]);
    }
    // merge: a FIFO at a shard's plan.json and at the lock file.
    let m = fig3d(dir.path(), "m", 4, |_| {});
    let shard = dir.path().join("s0");
    idmp(&["run", s(&m), "--out", s(&shard), "--shard", "0/2"]).ok();
    std::fs::remove_file(shard.join("plan.json")).unwrap();
    mkfifo(&shard.join("plan.json"));
    quick(&["merge", "--out", s(&dir.path().join("merged")), s(&shard)])
        .refused(&["plan.json", "FIFO"]);
    std::fs::remove_file(a.join(".idmp.lock")).unwrap();
    mkfifo(&a.join(".idmp.lock"));
    quick(&["plot", s(&a)]).refused(&[".idmp.lock", "FIFO"]);
}

#[test]
fn row_10_plan_of_many_obstacles_or_a_huge_random_sweep_is_quick() {
    let dir = tempfile::tempdir().unwrap();
    let obstacles: Vec<Value> = (0..100_000)
        .map(|i| json!({ "at": [i as f64 * 0.01, 25, 0] }))
        .collect();
    let m = fig3d(dir.path(), "many", 10, |m| {
        m["obstacles"] = json!(obstacles)
    });
    let planned = quick(&["plan", s(&m)]);
    planned.refused(&["obstacles", "100000", "1000"]);
    assert!(planned.seconds < 10.0, "took {} s", planned.seconds);
    // 10^7 sessions of a random axis: validated on a sample, and said so.
    let m = fig3d(dir.path(), "huge", 2_000_000, |m| {
        m["sweep"]["random"] = json!([{
            "parameter": "agents.P.start[1]", "name": "p_start_y", "uniform": [24, 26]
        }]);
    });
    let planned = run_in(None, &[], &["plan", s(&m)], Duration::from_secs(60));
    planned.ok();
    assert!(planned.seconds < 30.0, "took {} s", planned.seconds);
    let said = planned.stdout() + &planned.stderr();
    assert!(
        said.contains("validated") && said.contains("of the 10000000"),
        "{said}"
    );
    // 2,500 cells x 64 combinations of six random axes' extremes: the
    // stability pre-check makes at most 10,000 checks, spread over them.
    let m = wide(dir.path());
    let planned = run_in(None, &[], &["plan", s(&m)], Duration::from_secs(90));
    planned.ok();
    assert!(planned.seconds < 30.0, "took {} s", planned.seconds);
    assert!(
        planned.stdout().contains("10000 checked"),
        "{}",
        planned.stdout()
    );
}

#[test]
fn row_11_a_huge_description_is_refused_before_anything_is_drawn() {
    let dir = tempfile::tempdir().unwrap();
    let m = single(dir.path(), "long", |m| {
        m["description"] = json!("word ".repeat(20_000))
    });
    let out = dir.path().join("x");
    let ran = quick(&["run", s(&m), "--out", s(&out)]);
    ran.refused(&["description", "100000", "4096"]);
    assert!(!out.exists());
}

#[test]
fn row_12_threads_beyond_four_per_core_is_exit_2_naming_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let m = fig3d(dir.path(), "m", 4, |_| {});
    let out = dir.path().join("x");
    let ran = quick(&["run", s(&m), "--out", s(&out), "--threads", "100000"]);
    ran.refused(&["--threads 100000", "at most", "cores"]);
    assert!(ran.seconds < 5.0, "took {} s", ran.seconds);
    assert!(!out.exists());
    quick(&["plan", s(&m), "--threads", "100000"]).refused(&["--threads"]);
    // SIGTERM during `plan`'s stability pre-check of a large grid (0.2.0
    // went on for minutes).
    let wide = wide(dir.path());
    let child = Command::new(binary())
        .args(["plan", s(&wide)])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_secs(4));
    let sent = Instant::now();
    // SAFETY: signals the child this test started, by its pid.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let mut child = child;
    while child.try_wait().unwrap().is_none() && sent.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(20));
    }
    let stopped = child.try_wait().unwrap();
    if stopped.is_none() {
        let _ = child.kill();
    }
    let _ = child.wait();
    assert!(
        matches!(stopped.map(|s| s.code()), Some(Some(0 | 4))),
        "plan went on {:.1} s after SIGTERM",
        sent.elapsed().as_secs_f64()
    );
    // SIGTERM is honoured in every phase of a sweep within the limits:
    // validation, the chunks, the final tables and plots (exit 4, then
    // --resume finishes with the tables of an uninterrupted run).
    let big = fig3d(dir.path(), "big", 1200, |m| {
        m["sweep"]["random"] = json!([{
            "parameter": "agents.P.start[1]", "name": "p_start_y", "uniform": [24, 26]
        }]);
    });
    let clean = dir.path().join("clean");
    let uninterrupted = idmp(&["run", s(&big), "--out", s(&clean), "--chunk-size", "600"]);
    uninterrupted.ok();
    let whole = uninterrupted.seconds;
    let cores = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .to_string();
    for fraction in [0.05, 0.4, 0.9] {
        let out = dir.path().join(format!("term-{fraction}"));
        let child = Command::new(binary())
            .args(["run", s(&big), "--out", s(&out), "--chunk-size", "600"])
            .args(["--threads", &cores])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_secs_f64(whole * fraction));
        let sent = Instant::now();
        // SAFETY: signals the child this test started, by its pid.
        unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
        let output = child.wait_with_output().unwrap();
        let message = String::from_utf8_lossy(&output.stderr).into_owned();
        assert!(sent.elapsed() < Duration::from_secs(15), "{message}");
        // Exit 4 (stopped), or 0 when the run had already finished.
        assert!(matches!(output.status.code(), Some(0 | 4)), "{message}");
        idmp(&[
            "run",
            s(&big),
            "--out",
            s(&out),
            "--chunk-size",
            "600",
            "--resume",
        ])
        .ok();
        same_tables(&out, &clean);
    }
}

#[test]
fn row_13_trailing_text_and_duplicate_keys_are_refused_naming_the_place() {
    let dir = tempfile::tempdir().unwrap();
    let base = std::fs::read_to_string(repo("experiments/fig2.json")).unwrap();
    let trailing = dir.path().join("trailing.json");
    std::fs::write(&trailing, format!("{base}\n{{\"name\": \"second\"}}\n")).unwrap();
    quick(&["plan", s(&trailing)]).refused(&["trailing", "line"]);
    let duplicate = dir.path().join("duplicate.json");
    std::fs::write(&duplicate, base.replacen('{', "{\"name\": \"first\",", 1)).unwrap();
    quick(&["plan", s(&duplicate)]).refused(&["duplicate key `name`", "line"]);
    let nested = dir.path().join("nested.json");
    let mut value: Value = serde_json::from_str(&base).unwrap();
    value["agents"]["P"]["mass"] = json!(1.0);
    let text = serde_json::to_string_pretty(&value).unwrap().replacen(
        "\"mass\": 1.0",
        "\"mass\": 1.0, \"mass\": 2.0",
        1,
    );
    std::fs::write(&nested, text).unwrap();
    quick(&["run", s(&nested), "--out", s(&dir.path().join("x"))])
        .refused(&["agents.P.mass", "duplicate"]);
}

#[test]
fn row_14_plan_of_dev_zero_is_refused_at_once() {
    for command in ["plan", "run"] {
        let ran = quick(&[command, "/dev/zero"]);
        ran.refused(&["/dev/zero", "character device"]);
        assert!(ran.seconds < 5.0, "took {} s", ran.seconds);
    }
}

#[test]
fn row_15_a_long_or_nul_name_is_exit_2_without_echoing_it() {
    let dir = tempfile::tempdir().unwrap();
    let long = single(dir.path(), "long", |m| m["name"] = json!("n".repeat(300)));
    let ran = quick(&["run", s(&long), "--out", s(&dir.path().join("x"))]);
    ran.refused(&["`name`", "300 bytes"]);
    let m = single(dir.path(), "huge", |m| {
        m["name"] = json!("n".repeat(10_000))
    });
    let ran = quick(&["run", s(&m)]);
    ran.refused(&["`name`"]);
    assert!(ran.stderr().len() < 1000, "{} bytes", ran.stderr().len());
    let m = single(dir.path(), "nul", |m| m["name"] = json!("a\u{0}b"));
    quick(&["run", s(&m)]).refused(&["`name`", "NUL"]);
}

#[test]
fn message_a_full_disk_during_final_tables_or_plots_says_free_space_then_resume() {
    let dir = tempfile::tempdir().unwrap();
    let m = fig3d(dir.path(), "m", 4, |_| {});
    let out = dir.path().join("x");
    let args = ["run", s(&m), "--out", s(&out), "--chunk-size", "8"];
    for file in ["sessions.parquet", "summary.png"] {
        let fault = format!("enospc:{file}");
        let full = run_in(
            None,
            &[("IDMP_FAULT", &fault)],
            &args,
            Duration::from_secs(60),
        );
        let message = full.stderr();
        assert_eq!(full.code(), Some(3), "{message}");
        assert!(
            message.contains(file) && message.contains("free space"),
            "{message}"
        );
        assert!(!message.contains("rerun the same command"), "{message}");
        let resume = format!("idmp run {} --out {} --resume", s(&m), s(&out));
        assert!(message.contains(&resume), "wanted {resume:?} in {message}");
        idmp(&[&args[..], &["--resume"]].concat()).ok();
        idmp(&[&args[..], &["--force"]].concat()).ok();
        std::fs::remove_dir_all(&out).unwrap();
    }
}

#[test]
fn message_a_fifo_or_urandom_recording_is_not_called_empty() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("p.csv");
    mkfifo(&fifo);
    let never = dir.path().join("never");
    let ran = quick(&["fit", s(&fifo), "--out", s(&never)]);
    ran.refused(&["FIFO"]);
    assert!(!ran.stderr().contains("empty"), "{}", ran.stderr());
    let ran = quick(&["fit", "/dev/urandom", "--out", s(&never)]);
    ran.refused(&["character device"]);
    assert!(!ran.stderr().contains("empty"), "{}", ran.stderr());
}

#[test]
fn message_a_bool_or_text_parquet_column_is_refused_not_fitted_as_numbers() {
    let dir = tempfile::tempdir().unwrap();
    for kind in ["bool", "text"] {
        let recording = repo(&format!("tests/data/hostile/x_{kind}.parquet"));
        quick(&["fit", s(&recording), "--out", s(&dir.path().join(kind))])
            .refused(&["column `x`", kind]);
        assert!(!dir.path().join(kind).exists());
    }
    // The float64 twin of the same file is fitted.
    let twin = repo("tests/data/hostile/x_float64.parquet");
    quick(&["fit", s(&twin), "--out", s(&dir.path().join("twin"))]).ok();
}

#[test]
fn message_a_1e300_row_is_refused_with_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let mut lines: Vec<String> = reach_csv(10.0).lines().map(str::to_string).collect();
    // The 1e300 row is the second data row: line 3 (the header is line 1).
    lines.insert(2, "1e300,0,0".into());
    let path = dir.path().join("far.csv");
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    let ran = quick(&["fit", s(&path), "--out", s(&dir.path().join("never"))]);
    ran.refused(&["line 3:", "column `x`", "1e300"]);
}

#[test]
fn message_a_blank_line_inside_a_recording_is_refused_with_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let mut lines: Vec<String> = reach_csv(10.0).lines().map(str::to_string).collect();
    lines.insert(400, String::new());
    let path = dir.path().join("gap.csv");
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    let ran = quick(&["fit", s(&path), "--out", s(&dir.path().join("never"))]);
    ran.refused(&["line 401:", "blank"]);
    // A trailing blank line is no gap.
    let path = dir.path().join("trailing.csv");
    std::fs::write(&path, reach_csv(10.0) + "\n\n").unwrap();
    quick(&["fit", s(&path), "--out", s(&dir.path().join("ok"))]).ok();
}

#[test]
fn message_compare_follows_a_link_the_user_names() {
    let dir = tempfile::tempdir().unwrap();
    let a = finished_single(dir.path(), "a");
    let b = finished_single(dir.path(), "b");
    let link = dir.path().join("link");
    std::os::unix::fs::symlink(&b, &link).unwrap();
    quick(&["compare", s(&a), s(&link)]).ok();
    quick(&["compare", s(&link), s(&a)]).ok();
}

#[test]
fn message_out_a_file_or_a_dangling_link_is_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let m = single(dir.path(), "m", |_| {});
    let file = dir.path().join("file");
    std::fs::write(&file, "mine").unwrap();
    quick(&["run", s(&m), "--out", s(&file)]).refused(&["--out", "regular file", "folder"]);
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "mine");
    let dangling = dir.path().join("dangling");
    std::os::unix::fs::symlink(dir.path().join("nowhere"), &dangling).unwrap();
    quick(&["run", s(&m), "--out", s(&dangling)]).refused(&["--out", "does not exist"]);
    assert!(!dir.path().join("nowhere").exists());
    let sweep = fig3d(dir.path(), "sweep", 4, |_| {});
    quick(&["run", s(&sweep), "--out", s(&file)]).refused(&["--out"]);
}

#[test]
fn message_plot_trials_backwards_is_exit_2_naming_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let a = finished_single(dir.path(), "a");
    quick(&["plot", s(&a), "--trials", "5-2"]).refused(&["--trials 5-2", "2-5"]);
}

#[test]
fn message_compare_prints_differing_values_with_every_digit() {
    let dir = tempfile::tempdir().unwrap();
    let a = finished_single(dir.path(), "a");
    let b = finished_single(dir.path(), "b");
    // One peak force in b moved by one unit in the last place.
    let path = b.join("sessions.parquet");
    let mut frame = idmp::tables::read_parquet(&path).unwrap();
    let column = frame
        .column("peak_force_control")
        .unwrap()
        .f64()
        .unwrap()
        .clone();
    let moved: Vec<Option<f64>> = column
        .iter()
        .enumerate()
        .map(|(i, v)| {
            v.map(|v| {
                if i == 0 {
                    f64::from_bits(v.to_bits() + 1)
                } else {
                    v
                }
            })
        })
        .collect();
    frame
        .with_column(polars::prelude::Column::new(
            "peak_force_control".into(),
            moved,
        ))
        .unwrap();
    idmp::tables::write_parquet(&path, &mut frame, &[]).unwrap();
    rehash(&b, "sessions.parquet");
    let compared = quick(&["compare", s(&a), s(&b)]);
    assert_eq!(compared.code(), Some(1), "{}", compared.stderr());
    let message = compared.stderr();
    let shown = message
        .split("first differs at row 0: ")
        .nth(1)
        .unwrap_or_else(|| panic!("{message}"));
    let values: Vec<&str> = shown.split(';').next().unwrap().split(" vs ").collect();
    assert_eq!(values.len(), 2, "{message}");
    assert_ne!(values[0].trim(), values[1].trim(), "{message}");
    let first = column.get(0).unwrap();
    assert_eq!(values[0].trim().parse::<f64>().unwrap(), first, "{message}");
}

#[test]
fn message_a_slurm_array_starting_at_1_gets_a_hint() {
    let dir = tempfile::tempdir().unwrap();
    let m = fig3d(dir.path(), "m", 4, |_| {});
    let out = dir.path().join("x");
    for (id, min) in [("4", "1"), ("1", "1")] {
        let env = [
            ("SLURM_ARRAY_TASK_ID", id),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
            ("SLURM_ARRAY_TASK_MIN", min),
        ];
        let ran = run_in(
            None,
            &env,
            &["run", s(&m), "--out", s(&out), "--shard", "slurm"],
            Duration::from_secs(20),
        );
        ran.refused(&["--array=0-3"]);
    }
    assert!(!out.exists());
}

#[test]
fn message_slurm_task_id_without_a_count_is_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let m = fig3d(dir.path(), "m", 4, |_| {});
    let out = dir.path().join("x");
    let env = [("SLURM_ARRAY_TASK_ID", "1")];
    let ran = run_in(
        None,
        &env,
        &["run", s(&m), "--out", s(&out), "--shard", "slurm"],
        Duration::from_secs(20),
    );
    ran.refused(&["SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_COUNT"]);
    assert!(!out.exists());
}

/// The kinds of file system object a path may be.
#[derive(Clone, Copy, Debug)]
enum Kind {
    Regular,
    Fifo,
    Device,
    Directory,
    Link,
    Dangling,
}

const KINDS: [Kind; 6] = [
    Kind::Regular,
    Kind::Fifo,
    Kind::Device,
    Kind::Directory,
    Kind::Link,
    Kind::Dangling,
];

/// Makes a `kind` at `path` (a regular file of garbage; a link to one).
fn plant(kind: Kind, path: &Path) {
    let _ = std::fs::remove_file(path);
    let _ = std::fs::remove_dir_all(path);
    match kind {
        Kind::Regular => std::fs::write(path, "not what idmp expects\n").unwrap(),
        Kind::Fifo => mkfifo(path),
        Kind::Device => {
            if !mkdev_zero(path) {
                std::os::unix::fs::symlink("/dev/zero", path).unwrap();
            }
        }
        Kind::Directory => std::fs::create_dir_all(path).unwrap(),
        Kind::Link => {
            let target = path.with_extension("target");
            std::fs::write(&target, "not what idmp expects\n").unwrap();
            std::os::unix::fs::symlink(&target, path).unwrap();
        }
        Kind::Dangling => std::os::unix::fs::symlink(path.with_extension("nowhere"), path).unwrap(),
    }
}

/// Property: for every kind of file system object at a path, and every
/// command that reads a path (or writes to one), idmp ends within the time
/// limit, without a panic or a signal, with exit 0, 1 or 2.
#[test]
fn property_every_command_ends_on_every_file_type_without_blocking_or_panicking() {
    let dir = tempfile::tempdir().unwrap();
    let finished = finished_single(dir.path(), "finished");
    let good = single(dir.path(), "good", |_| {});
    let mut tried = 0;
    for kind in KINDS {
        let case = dir.path().join(format!("{kind:?}"));
        std::fs::create_dir_all(&case).unwrap();
        let path = case.join("target.json");
        plant(kind, &path);
        let p = s(&path);
        // The manifest naming it as a recording.
        let refers = single(&case, "refers", |m| {
            m["agents"]["P"] = json!({ "demonstration": { "file": p } })
        });
        // A finished folder whose run.json and a table are that kind.
        let folder = case.join("folder");
        let status = Command::new("cp")
            .args(["-a", s(&finished), s(&folder)])
            .status()
            .unwrap();
        assert!(status.success());
        plant(kind, &folder.join("run.json"));
        let tables = case.join("tables");
        Command::new("cp")
            .args(["-a", s(&finished), s(&tables)])
            .status()
            .unwrap();
        plant(kind, &tables.join("sessions.parquet"));
        let out = case.join("out");
        let commands: Vec<Vec<&str>> = vec![
            vec!["run", p],
            vec!["plan", p],
            vec!["fit", p, "--out", s(&out)],
            vec!["bench", "--experiment", p, "--repeats", "1"],
            vec!["bench", "--sweep", p, "--repeats", "1"],
            vec!["plot", p],
            vec!["compare", p, s(&finished)],
            vec!["compare", s(&finished), p],
            vec!["merge", "--out", s(&out), p],
            vec!["run", s(&good), "--out", p],
            vec!["run", s(&good), "--out", p, "--force"],
            vec!["plan", s(&refers)],
            vec!["run", s(&refers), "--out", s(&out)],
            vec!["compare", s(&finished), s(&folder)],
            vec!["plot", s(&folder)],
            vec!["compare", s(&finished), s(&tables)],
            vec!["plot", s(&tables)],
        ];
        for args in commands {
            let ran = quick(&args);
            tried += 1;
            let message = ran.stderr();
            assert!(!ran.timed_out, "{kind:?}: {args:?} blocked: {message}");
            assert!(
                matches!(ran.code(), Some(0..=2)),
                "{kind:?}: {args:?} ended with {:?}: {message}",
                ran.output.status
            );
            assert!(
                !message.contains("panicked"),
                "{kind:?}: {args:?}: {message}"
            );
            let _ = std::fs::remove_dir_all(&out);
        }
    }
    assert_eq!(tried, KINDS.len() * 17);
}

#[test]
fn regression_a_damaged_input_copy_is_restored_when_a_finished_sweep_is_resumed() {
    // --resume rebuilt the tables but left the damaged copy, so compare and
    // plot kept advising --resume.
    let dir = tempfile::tempdir().unwrap();
    let m = demo_sweep(dir.path(), 2);
    let out = dir.path().join("r");
    idmp(&["run", s(&m), "--out", s(&out)]).ok();
    let copy = out.join("inputs/reach.csv");
    let original = std::fs::read(&copy).unwrap();
    let mut damaged = original.clone();
    damaged.extend_from_slice(b"1,2,3\n");
    std::fs::write(&copy, &damaged).unwrap();
    idmp(&["run", s(&m), "--out", s(&out), "--resume"]).ok();
    assert_eq!(
        std::fs::read(&copy).unwrap(),
        original,
        "the copy is restored"
    );
    idmp(&["plot", s(&out)]).ok();
    idmp(&["run", s(&m), "--out", s(&out), "--resume"]).ok();
}

#[test]
fn regression_export_follows_a_link_the_user_names() {
    // It was exit 2 "LINK/run.json: Not a directory" (compare, plot and
    // merge follow a link the user names).
    let dir = tempfile::tempdir().unwrap();
    let a = finished_single(dir.path(), "a");
    let link = dir.path().join("link");
    std::os::unix::fs::symlink(&a, &link).unwrap();
    quick(&["export", s(&link), "--format", "csv"]).ok();
    assert!(dir.path().join("link-csv/sessions.csv").is_file());
    assert!(
        !a.join("sessions.csv").exists(),
        "nothing written in the run folder"
    );
}

#[test]
fn regression_a_long_recording_name_fits_into_its_default_folder() {
    // A 250-character file name: exit 3 "File name too long" (its copy's
    // temporary under inputs/ passed 255 bytes), an unfinished
    // results/fit-… left behind, and the run recorded as "fit-fit-…".
    let dir = tempfile::tempdir().unwrap();
    let stem = "r".repeat(246);
    std::fs::write(dir.path().join(format!("{stem}.csv")), reach_csv(10.0)).unwrap();
    run_in(
        Some(dir.path()),
        &[],
        &["fit", &format!("{stem}.csv")],
        Duration::from_secs(60),
    )
    .ok();
    let out = dir
        .path()
        .join("results")
        .join(format!("fit-{}", "r".repeat(100)));
    assert!(out.join("weights.parquet").is_file(), "{}", out.display());
    let info: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert!(!info.to_string().contains("fit-fit-"), "{info}");
    let copies: Vec<_> = std::fs::read_dir(out.join("inputs")).unwrap().collect();
    assert_eq!(copies.len(), 1);
}
