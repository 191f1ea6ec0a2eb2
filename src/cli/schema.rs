//! `idmp schema`: the JSON Schema of manifests.

use anyhow::Result;

/// Prints the schema.
pub fn run() -> Result<()> {
    let schema = idmp::manifest::schema();
    println!("{}", serde_json::to_string_pretty(&schema)?);
    Ok(())
}
