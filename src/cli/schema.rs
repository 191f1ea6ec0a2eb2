//! `idmp schema`: the JSON Schema of manifests, for an editor (a manifest
//! points to it with `"$schema"`).

use std::path::Path;

use anyhow::Result;

/// Prints the schema, or writes it to `out` (atomically).
pub fn run(out: Option<&Path>) -> Result<()> {
    let text = serde_json::to_string_pretty(&idmp::manifest::schema())? + "\n";
    match out {
        None => print!("{text}"),
        Some(out) => {
            idmp::folder::write_bytes_atomic(out, text.as_bytes()).map_err(|e| {
                super::BadFlag(format!(
                    "--out {}: cannot write the schema: {e}",
                    out.display()
                ))
            })?;
            say!("wrote {}", out.display());
        }
    }
    Ok(())
}
