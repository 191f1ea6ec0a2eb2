//! How much the command line says: `-q` errors only, the default its
//! results and notices, `-v` also a line per committed chunk. Set once by
//! `main` from the flags, before any command runs; the library never
//! prints (it tells a [`idmp::sweep::SweepEvents`] observer).

use std::sync::OnceLock;

/// How much the command line says.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Verbosity {
    /// `-q`: errors only.
    Quiet,
    /// Results, progress, notices and warnings.
    Normal,
    /// `-v`: also a line per committed chunk.
    Verbose,
}

static VERBOSITY: OnceLock<Verbosity> = OnceLock::new();

/// Sets the verbosity of this process (once; later calls are ignored).
pub fn set(verbosity: Verbosity) {
    let _ = VERBOSITY.set(verbosity);
}

/// The verbosity of this process (normal until set).
pub fn verbosity() -> Verbosity {
    VERBOSITY.get().copied().unwrap_or(Verbosity::Normal)
}
