//! idmp: batch experiments with interactive dynamic movement primitives
//! (Kulvicius et al., 2013, "Interaction learning for dynamic movement
//! primitives used in cooperative robotic tasks").
//!
//! - [`sim`]: the pure simulation core (Eqs. 1–18, SPEC.md §§1–4), with a
//!   scalar reference path and a SIMD-lane fast path;
//! - [`bench`]: the measurements behind `idmp bench`;
//! - [`stability`]: Appendix A closed forms and their numerical check;
//! - [`manifest`]: JSON manifests validated into experiments;
//! - [`jitter`]: seeded per-trial start and goal shifts (outside the core);
//! - [`run`]: runs an experiment into tables;
//! - [`sweep`]: sweep manifests, plans and the parallel executor;
//! - [`stats`]: sample statistics and confidence intervals;
//! - [`tables`]: the tidy parquet tables;
//! - [`plots`]: PNG plots drawn from those tables.

pub mod bench;
pub mod jitter;
pub mod manifest;
pub mod plots;
pub mod run;
pub mod sim;
pub mod stability;
pub mod stats;
pub mod sweep;
pub mod tables;
