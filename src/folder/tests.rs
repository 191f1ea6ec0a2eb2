//! The primitives against links, swaps and a second writer.
use super::*;

#[test]
fn a_folder_swapped_for_a_link_is_not_written_through() {
    let dir = tempfile::tempdir().unwrap();
    let elsewhere = dir.path().join("elsewhere");
    std::fs::create_dir(&elsewhere).unwrap();
    let run = dir.path().join("run");
    std::fs::create_dir(&run).unwrap();
    std::os::unix::fs::symlink(&elsewhere, run.join("parts")).unwrap();
    let part = run.join("parts/sessions-00000000.parquet");
    assert!(write_bytes_atomic(&part, b"x").is_err());
    // The run folder itself swapped for a link after it was locked.
    let lock = FolderLock::acquire(&run).unwrap();
    std::fs::rename(&run, dir.path().join("run.real")).unwrap();
    std::os::unix::fs::symlink(&elsewhere, &run).unwrap();
    assert!(write_bytes_atomic(&run.join("sessions.parquet"), b"x").is_ok());
    assert!(!elsewhere.join("sessions.parquet").exists());
    assert!(dir.path().join("run.real/sessions.parquet").exists());
    drop(lock);
    std::fs::remove_file(&run).unwrap();
    std::fs::rename(dir.path().join("run.real"), &run).unwrap();
    assert!(open_append(&run.join("parts/ledger.jsonl")).is_err());
    std::fs::write(elsewhere.join("sessions-00000000.parquet"), "theirs").unwrap();
    assert!(remove_file(&part).is_err());
    assert_eq!(std::fs::read_dir(&elsewhere).unwrap().count(), 1);
}

#[test]
fn an_atomic_write_replaces_a_planted_link_and_not_its_target() {
    let dir = tempfile::tempdir().unwrap();
    let outside = dir.path().join("outside.txt");
    std::fs::write(&outside, "keep").unwrap();
    let inside = dir.path().join("run");
    std::fs::create_dir(&inside).unwrap();
    std::os::unix::fs::symlink(&outside, inside.join("sessions.parquet")).unwrap();
    let checksum = write_bytes_atomic(&inside.join("sessions.parquet"), b"new").unwrap();
    assert_eq!(std::fs::read_to_string(&outside).unwrap(), "keep");
    let meta = std::fs::symlink_metadata(inside.join("sessions.parquet")).unwrap();
    assert!(meta.is_file());
    assert_eq!(checksum, Checksum::of(b"new"));
    assert_eq!(
        Checksum::of_file(&inside.join("sessions.parquet")).unwrap(),
        checksum
    );
}

#[test]
fn a_second_lock_on_one_folder_is_refused_and_names_the_holder() {
    let dir = tempfile::tempdir().unwrap();
    let first = FolderLock::acquire(dir.path()).unwrap();
    match FolderLock::acquire(dir.path()) {
        Err(LockError::Busy { holder, .. }) => {
            assert!(
                holder.contains(&format!("PID {}", std::process::id())),
                "{holder}"
            )
        }
        other => panic!("expected Busy, got {other:?}"),
    }
    first.check().unwrap();
    drop(first);
    FolderLock::acquire(dir.path()).unwrap();
}
