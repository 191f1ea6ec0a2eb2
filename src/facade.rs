//! The curated entry points: a manifest loaded as a [`Study`], run into a
//! run folder or in memory ([`Tables`]), with one [`Error`] type.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use polars::prelude::DataFrame;

use crate::manifest::{Experiment, ManifestError};
use crate::run::RunError;
use crate::sweep::{Plan, SweepError, SweepOptions};
use crate::tables::{MemorySink, Table, TableError};

/// Any error of the facade, each keeping its layer's type (and its advice
/// on what to do next).
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The manifest is invalid, or could not be read.
    #[error(transparent)]
    Manifest(#[from] ManifestError),
    /// A single experiment's run failed.
    #[error(transparent)]
    Run(#[from] RunError),
    /// A sweep failed.
    #[error(transparent)]
    Sweep(#[from] SweepError),
    /// A table could not be built.
    #[error(transparent)]
    Table(#[from] TableError),
}

/// A manifest, read and validated: a single experiment, or a sweep's plan
/// (a manifest with a `sweep` section).
#[derive(Clone, Debug)]
pub enum Study {
    /// A single experiment.
    Experiment(Box<Experiment>),
    /// A sweep.
    Sweep(Box<Plan>),
}

/// A run's tables, as polars frames.
#[derive(Clone, Debug, Default)]
pub struct Tables {
    frames: BTreeMap<Table, DataFrame>,
}

impl Tables {
    /// The table `table`, if the run has it (a single run has no summary;
    /// traces only when the manifest asks for them).
    pub fn get(&self, table: Table) -> Option<&DataFrame> {
        self.frames.get(&table)
    }

    /// Every table the run has.
    pub fn iter(&self) -> impl Iterator<Item = (Table, &DataFrame)> {
        self.frames.iter().map(|(t, f)| (*t, f))
    }

    /// The frames, by table.
    pub fn into_frames(self) -> BTreeMap<Table, DataFrame> {
        self.frames
    }
}

impl From<MemorySink> for Tables {
    fn from(sink: MemorySink) -> Self {
        Self {
            frames: sink.into_tables(),
        }
    }
}

impl Study {
    /// Reads and validates the manifest at `path` (the files it refers to
    /// are read relative to its folder).
    pub fn load(path: impl AsRef<Path>) -> Result<Self, Error> {
        let path = path.as_ref();
        let text = crate::manifest::read_text(path)?;
        Self::from_text(path, &text)
    }

    /// Validates manifest `text`, named `path` in errors (the files it
    /// refers to are read relative to `path`'s folder).
    pub fn from_text(path: impl AsRef<Path>, text: &str) -> Result<Self, Error> {
        let path = path.as_ref();
        let value: serde_json::Value = crate::manifest::parse_json(path, text)?;
        Ok(if value.get("sweep").is_some() {
            Self::Sweep(Box::new(crate::sweep::plan_from_text(path, text)?))
        } else {
            Self::Experiment(Box::new(crate::manifest::experiment_from_text(path, text)?))
        })
    }

    /// The name of its run folder.
    pub fn name(&self) -> &str {
        match self {
            Self::Experiment(e) => &e.name,
            Self::Sweep(p) => &p.name,
        }
    }

    /// Runs it without a run folder and returns its tables: a single
    /// experiment's sessions, trials, obstacles (and traces, demonstrations
    /// and fits where it has them); a sweep's also summary and survival
    /// (`options` as for [`crate::sweep::run_sweep_to`]; a single
    /// experiment ignores them).
    pub fn run_in_memory(&self, options: &SweepOptions) -> Result<Tables, Error> {
        let mut sink = MemorySink::new();
        match self {
            Self::Experiment(experiment) => {
                crate::run::run_to(experiment, &mut sink)?;
            }
            Self::Sweep(plan) => {
                crate::sweep::run_sweep_to(plan, &mut sink, options)?;
            }
        }
        Ok(sink.into())
    }

    /// Runs it into the run folder `out_dir` (as `idmp run`: locked,
    /// checksummed, a sweep resumable) from the manifest `manifest_file`
    /// whose text is `manifest_text`; returns the files written.
    pub fn run(
        &self,
        manifest_file: &Path,
        manifest_text: &str,
        out_dir: &Path,
        options: &SweepOptions,
    ) -> Result<Vec<PathBuf>, Error> {
        Ok(match self {
            Self::Experiment(experiment) => {
                crate::run::run_experiment(
                    experiment,
                    manifest_file,
                    manifest_text,
                    out_dir,
                    options.force,
                )?
                .files
            }
            Self::Sweep(plan) => crate::sweep::run_sweep(plan, out_dir, options)?.files,
        })
    }
}
