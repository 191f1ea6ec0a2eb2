//! Records the git commit the binary is built from (IDMP_GIT_COMMIT), if
//! any, and this crate's opt-level (IDMP_OPT_LEVEL).
use std::process::Command;

fn main() {
    println!("cargo:rerun-if-changed=.git/HEAD");
    println!("cargo:rerun-if-changed=.git/refs/heads");
    let commit = Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    println!("cargo:rustc-env=IDMP_GIT_COMMIT={commit}");
    // The optimisation of this crate (not of its dependencies), for
    // `idmp plan` and `idmp bench` to say what build they time.
    let opt_level = std::env::var("OPT_LEVEL").unwrap_or_default();
    println!("cargo:rustc-env=IDMP_OPT_LEVEL={opt_level}");
}
