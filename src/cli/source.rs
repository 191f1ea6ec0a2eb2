//! Where a manifest comes from: a file or standard input (`-`, relative
//! paths against `--base-dir`), with `--set` overrides applied; read once
//! and validated as a single experiment or a sweep.

use std::path::{Path, PathBuf};

use anyhow::Result;

use idmp::manifest::{ManifestError, experiment_from_text, parse_json, read_text};
use idmp::sweep::plan_unvalidated;

use idmp::manifest::Experiment;
use idmp::sweep::Plan;

use super::BadFlag;

/// A manifest file as read, once.
pub struct ManifestFile {
    /// Its path as given.
    pub path: PathBuf,
    /// Its text.
    pub text: String,
    /// True when the text is not the file's as it is on disk (read from
    /// standard input, or `--set` applied): the run folder's own
    /// `manifest.json` is then the one to resume from.
    pub edited: bool,
}

/// What a manifest holds.
pub enum Manifest {
    /// A single experiment (boxed: it is larger than a plan).
    Experiment(Box<Experiment>),
    /// A sweep (a `sweep` section), boxed likewise.
    Sweep(Box<Plan>),
}

/// Where a manifest comes from: a file or standard input, and the fields
/// overridden on the command line.
#[derive(clap::Args, Debug, Clone)]
pub struct ManifestArgs {
    /// The JSON manifest, or `-` to read it from standard input.
    pub manifest: PathBuf,
    /// Override a field: PATH=VALUE, PATH as the manifest's errors name
    /// fields (`agents.Q.learning_rate`, `obstacles[0].position[1]`,
    /// `agents.*.mass`), VALUE as JSON (text that is not JSON is a
    /// string). Repeatable, applied in order; `idmp run` records the
    /// effective manifest in the run folder's manifest.json.
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub set: Vec<String>,
    /// With `-`: the folder the manifest's relative paths (recordings,
    /// replays) resolve against (default: the current folder).
    #[arg(long, value_name = "DIR")]
    pub base_dir: Option<PathBuf>,
}

/// The name a manifest read from standard input goes by, in its base
/// folder: errors and run.json name it `<base>/(stdin)`.
pub const STDIN_NAME: &str = "(stdin)";

impl ManifestArgs {
    /// The manifest's path (the base of its relative paths, and its name in
    /// errors) and its effective text: read once, `--set` applied.
    pub fn read(&self) -> Result<(PathBuf, String)> {
        let stdin = self.manifest.as_os_str() == "-";
        let (path, text) = if stdin {
            let base = self.base_dir.clone().unwrap_or_else(|| PathBuf::from("."));
            if !base.is_dir() {
                return Err(BadFlag(format!(
                    "--base-dir {}: not a folder; give the folder the manifest's relative paths resolve against",
                    base.display()
                ))
                .into());
            }
            let path = base.join(STDIN_NAME);
            (path.clone(), read_stdin(&path)?)
        } else {
            if let Some(base) = &self.base_dir {
                return Err(BadFlag(format!(
                    "--base-dir {}: applies to a manifest read from standard input (`-`); the relative paths of {} resolve against its own folder",
                    base.display(),
                    self.manifest.display()
                ))
                .into());
            }
            (self.manifest.clone(), read_text(&self.manifest)?)
        };
        let text = idmp::manifest::field_path::apply_sets(&path, &text, &self.set)?;
        Ok((path, text))
    }
}

/// Standard input as a manifest's text (at most the size of a manifest).
fn read_stdin(path: &Path) -> Result<String> {
    use std::io::Read;
    let most = idmp::folder::MAX_MANIFEST_BYTES;
    let mut bytes = Vec::new();
    std::io::stdin()
        .lock()
        .take(most + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| BadFlag(format!("-: cannot read standard input: {e}")))?;
    if bytes.len() as u64 > most {
        return Err(BadFlag(format!(
            "-: standard input is longer than a manifest may be ({most} bytes)"
        ))
        .into());
    }
    String::from_utf8(bytes).map_err(|e| {
        idmp::manifest::ManifestError {
            file: path.to_path_buf(),
            field: "(file)".into(),
            reason: format!(
                "is not UTF-8 text (byte {}); a manifest is a JSON file",
                e.utf8_error().valid_up_to()
            ),
        }
        .into()
    })
}

/// Reads a manifest once (`--set` applied) and validates it as a single
/// experiment or a sweep.
pub fn read_manifest(source: &ManifestArgs) -> Result<(ManifestFile, Manifest)> {
    let (path, text) = source.read()?;
    let edited = source.manifest.as_os_str() == "-" || !source.set.is_empty();
    validated(&path, text)
        .map(|(file, manifest)| (ManifestFile { edited, ..file }, manifest))
        .map_err(|error| match error.downcast::<ManifestError>() {
            Ok(error) => source.attributed(error).into(),
            Err(other) => other,
        })
}

impl ManifestArgs {
    /// `error` with the `--set` that gave its field, if one did.
    pub fn attributed(&self, mut error: ManifestError) -> ManifestError {
        if let Some(set) = self.set.iter().find(|set| {
            set.split_once('=').is_some_and(|(path, _)| {
                let path = path.trim();
                error.field == path
                    || error.field.starts_with(&format!("{path}."))
                    || error.field.starts_with(&format!("{path}["))
            })
        }) {
            error.reason = format!(
                "{} (the value of --set {})",
                error.reason,
                idmp::manifest::field_path::shown(set)
            );
        }
        error
    }
}

/// The effective manifest `text` of `path` validated as a single
/// experiment or a sweep.
fn validated(path: &Path, text: String) -> Result<(ManifestFile, Manifest)> {
    let value: serde_json::Value = parse_json(path, &text)?;
    let manifest = if value.get("sweep").is_some() {
        Manifest::Sweep(Box::new(plan_unvalidated(path, &text)?))
    } else {
        Manifest::Experiment(Box::new(experiment_from_text(path, &text)?))
    };
    let file = ManifestFile {
        path: path.to_path_buf(),
        text,
        edited: false,
    };
    Ok((file, manifest))
}
