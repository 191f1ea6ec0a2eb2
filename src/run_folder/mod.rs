//! The run-folder layer: what a run folder holds and promises
//! (docs/storage.md), above the file-system primitives of
//! [`crate::folder`] and below everything that writes a run.
//!
//! - [`files`]: the one table of the files a run folder may hold
//!   ([`FILES`]), which kind of run writes each, chunk part names;
//! - `record`: `run.json` typed ([`RunJson`]), which files it makes idmp's
//!   own ([`Record`]), the folder's [`Inventory`];
//! - `prepare`: `--out` resolved, foreign files refused, the folder locked
//!   ([`prepare_out_dir`]);
//! - `verify`: complete means verified ([`verify_outputs`]);
//! - `finish`: the record written first and last ([`write_intent`],
//!   [`finish_folder`]);
//! - `provenance`: where a run came from ([`Provenance`]);
//! - `error`: [`FolderError`], each saying what to do next.

mod error;
pub mod files;
mod finish;
mod prepare;
mod provenance;
mod record;
mod verify;

pub use error::FolderError;
pub use files::{
    FILES, FolderFile, INPUTS_DIR, LEDGER, PARTS_DIR, Role, RunKind, is_own_temporary,
    is_part_name, part_chunk, part_name,
};
pub use finish::{finish_folder, refresh_outputs, write_intent, write_run_files};
pub use prepare::{check_foreign, check_own_names_free, prepare_out_dir, resolve_out};
pub use provenance::{Provenance, manifest_hash};
pub use record::{InputRecord, Inventory, Record, RunJson, remove_empty_parts, remove_own_files};
pub use verify::{Incomplete, verify_outputs, verify_outputs_but};
