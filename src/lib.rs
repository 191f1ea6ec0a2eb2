//! idmp: batch experiments with interactive dynamic movement primitives
//! (Kulvicius et al., 2013, "Interaction learning for dynamic movement
//! primitives used in cooperative robotic tasks").
//!
//! - [`sim`]: the pure simulation core (Eqs. 1–18, docs/model.md §§1–4),
//!   one kernel written over the lane count L;
//! - [`bench`]: the measurements behind `idmp bench`;
//! - [`stability`]: Appendix A closed forms and their numerical check;
//! - [`demonstration`]: recorded paths (CSV, parquet) read and resampled;
//! - [`folder`]: a run folder's lock, atomic writes, checksums, own files;
//! - [`manifest`]: JSON manifests validated into experiments;
//! - [`jitter`]: seeded per-trial start and goal shifts (outside the core);
//! - [`runner`]: the one entry point for running sessions (lanes, threads);
//! - [`run`]: runs an experiment into tables;
//! - [`sweep`]: sweep manifests, plans and the parallel executor;
//! - [`stats`]: sample statistics, confidence intervals, censored times;
//! - [`diagnostics`]: why an agent could not learn, or learned to no effect;
//! - [`tables`]: the tidy parquet tables;
//! - [`plots`]: PNG plots drawn from those tables.
//!
//! Appendix A in one line: with the goals as far apart as the spring's rest
//! length (a = d), FP1 puts each agent exactly on its goal.
//!
//! ```
//! use idmp::stability::{StabilityInput, StabilityReport};
//! let input = StabilityInput {
//!     alpha: 0.75,
//!     beta: 0.75 / 4.0,
//!     spring_constant: 0.95,
//!     rest_length: 50.0,
//!     goal_separation: 50.0,
//!     mass: 1.0,
//! };
//! let report = StabilityReport::new(input);
//! assert!((report.fp1 - 25.0).abs() < 1e-12);
//! assert!((report.beta_critical_xz - 0.75 / 4.0).abs() < 1e-12);
//! ```

pub mod bench;
pub mod demonstration;
pub mod diagnostics;
pub mod folder;
pub mod inputs;
pub mod jitter;
pub mod manifest;
pub mod plots;
pub mod run;
pub mod runner;
pub mod sim;
pub mod stability;
pub mod stats;
pub mod sweep;
pub mod tables;
