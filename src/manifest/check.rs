//! Reading and checking a manifest: its text (bounded, UTF-8), strict JSON
//! (no duplicate keys, no trailing text), typed parsing naming the failing
//! field, and the [`Checker`] every validation reports through.

use std::path::Path;

use super::raw::RawExperiment;
use super::{MAX_SHIFT_CM, ManifestError, Recordings};
use crate::sim::Vector3;

/// Collects the file name for error messages, and reads the files the
/// manifest refers to.
pub(crate) struct Checker<'a> {
    pub file: &'a Path,
    pub recordings: &'a dyn Recordings,
}

impl Checker<'_> {
    pub(crate) fn error(
        &self,
        field: impl Into<String>,
        reason: impl Into<String>,
    ) -> ManifestError {
        ManifestError {
            file: self.file.to_path_buf(),
            field: field.into(),
            reason: reason.into(),
        }
    }

    pub(crate) fn finite(&self, field: &str, value: f64) -> Result<f64, ManifestError> {
        if value.is_finite() {
            Ok(value)
        } else {
            Err(self.error(field, format!("must be a finite number, got {value}")))
        }
    }

    pub(crate) fn positive(&self, field: &str, value: f64) -> Result<f64, ManifestError> {
        if value.is_finite() && value > 0.0 {
            Ok(value)
        } else {
            Err(self.error(field, format!("must be a finite number > 0, got {value}")))
        }
    }

    pub(crate) fn non_negative(&self, field: &str, value: f64) -> Result<f64, ManifestError> {
        if value.is_finite() && value >= 0.0 {
            Ok(value)
        } else {
            Err(self.error(field, format!("must be a finite number >= 0, got {value}")))
        }
    }

    /// A shift half width in cm: finite, >= 0 and at most [`MAX_SHIFT_CM`].
    pub(crate) fn shift(&self, field: &str, value: f64) -> Result<f64, ManifestError> {
        if value.is_finite() && (0.0..=MAX_SHIFT_CM).contains(&value) {
            Ok(value)
        } else {
            Err(self.error(
                field,
                format!("must be a number of cm between 0 and {MAX_SHIFT_CM:e}, got {value}"),
            ))
        }
    }

    pub(crate) fn vector(&self, field: &str, value: Vector3) -> Result<Vector3, ManifestError> {
        for (i, v) in value.iter().enumerate() {
            self.finite(&format!("{field}[{i}]"), *v)?;
        }
        Ok(value)
    }

    pub(crate) fn count(
        &self,
        field: &str,
        value: usize,
        low: usize,
        high: usize,
    ) -> Result<usize, ManifestError> {
        if (low..=high).contains(&value) {
            Ok(value)
        } else {
            Err(self.error(
                field,
                format!("must be between {low} and {high}, got {value}"),
            ))
        }
    }
}

/// Parses JSON text into `T`, naming the failing field (via
/// `serde_path_to_error`) or the line and column of broken JSON.
pub fn parse_json<T: serde::de::DeserializeOwned>(
    file: &Path,
    text: &str,
) -> Result<T, ManifestError> {
    check_strict_json(file, text)?;
    let deserializer = &mut serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(deserializer).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let field = if path == "." || path.is_empty() {
            "(root)".to_string()
        } else {
            path
        };
        ManifestError {
            file: file.to_path_buf(),
            field,
            reason: inner.to_string(),
        }
    })
}

/// A JSON walk that refuses a key repeated in one object (serde_json
/// would keep the last silently), naming its path.
struct NoDuplicates(String);

impl NoDuplicates {
    fn child(&self, key: &str) -> String {
        if self.0.is_empty() {
            key.to_string()
        } else {
            format!("{}.{key}", self.0)
        }
    }
}

impl<'de> serde::de::DeserializeSeed<'de> for NoDuplicates {
    type Value = ();
    fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> serde::de::Visitor<'de> for NoDuplicates {
    type Value = ();
    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("JSON")
    }
    fn visit_bool<E>(self, _: bool) -> Result<(), E> {
        Ok(())
    }
    fn visit_i64<E>(self, _: i64) -> Result<(), E> {
        Ok(())
    }
    fn visit_u64<E>(self, _: u64) -> Result<(), E> {
        Ok(())
    }
    fn visit_f64<E>(self, _: f64) -> Result<(), E> {
        Ok(())
    }
    fn visit_str<E>(self, _: &str) -> Result<(), E> {
        Ok(())
    }
    fn visit_unit<E>(self) -> Result<(), E> {
        Ok(())
    }
    fn visit_none<E>(self) -> Result<(), E> {
        Ok(())
    }
    fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
        let mut i = 0;
        while seq
            .next_element_seed(NoDuplicates(format!("{}[{i}]", self.0)))?
            .is_some()
        {
            i += 1;
        }
        Ok(())
    }
    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
        let mut seen = std::collections::HashSet::new();
        while let Some(key) = map.next_key::<String>()? {
            let path = self.child(&key);
            if !seen.insert(key) {
                return Err(serde::de::Error::custom(format!(
                    "duplicate key `{path}` (JSON would keep only the last); give each key once"
                )));
            }
            map.next_value_seed(NoDuplicates(path))?;
        }
        Ok(())
    }
}

/// Refuses JSON text with a key repeated in one object or anything after
/// its value, naming the key's path or the line and column.
pub fn check_strict_json(file: &Path, text: &str) -> Result<(), ManifestError> {
    use serde::de::DeserializeSeed;
    let mut deserializer = serde_json::Deserializer::from_str(text);
    let result = NoDuplicates(String::new())
        .deserialize(&mut deserializer)
        .and_then(|()| deserializer.end());
    result.map_err(|e| {
        let mut reason = e.to_string();
        // "… at line L column C" moved next to the key it locates.
        if let Some(at) = reason.rfind(" at line ")
            && let Some(rest) = reason.strip_prefix("duplicate key `")
            && let Some(end) = rest.find('`')
        {
            let position = reason[at..].to_string();
            let key_end = "duplicate key `".len() + end + 1;
            reason = format!(
                "{}{position}{}",
                &reason[..key_end],
                &reason[key_end..at]
            );
        }
        let field = reason
            .strip_prefix("duplicate key `")
            .and_then(|r| r.split('`').next())
            .map(str::to_string)
            .unwrap_or_else(|| "(root)".into());
        ManifestError {
            file: file.to_path_buf(),
            field,
            reason: if reason.starts_with("trailing characters") {
                format!(
                    "{reason}: there is text after the manifest's JSON object; remove it (one object per file)"
                )
            } else {
                reason
            },
        }
    })
}

/// Deserializes an already parsed JSON value into `T`, naming the failing field.
pub fn from_value<T: serde::de::DeserializeOwned>(
    file: &Path,
    value: serde_json::Value,
) -> Result<T, ManifestError> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let path = e.path().to_string();
        ManifestError {
            file: file.to_path_buf(),
            field: if path == "." || path.is_empty() {
                "(root)".to_string()
            } else {
                path
            },
            reason: e.into_inner().to_string(),
        }
    })
}

/// The JSON Schema (2020-12) of manifests, with every limit the validator
/// enforces on a single field (`idmp schema` prints it).
pub fn schema() -> serde_json::Value {
    let mut schema = serde_json::to_value(schemars::schema_for!(RawExperiment)).unwrap_or_default();
    // Names for users: "Agent", not the Rust type `RawAgent`.
    let text = schema.to_string().replace("#/$defs/Raw", "#/$defs/");
    schema = serde_json::from_str(&text).unwrap_or(schema);
    if let Some(object) = schema.as_object_mut() {
        object.insert("title".into(), "idmp manifest".into());
        object.insert(
            "description".into(),
            "A manifest of idmp: a single experiment of two agents with interactive DMPs (Kulvicius et al. 2013), or a sweep of them when `sweep` is present. Absent parameters take the paper's values; an agent's avoidance gain and learning rate default to 0. docs/guide.md describes every field.".into(),
        );
        if let Some(defs) = object.get_mut("$defs").and_then(|d| d.as_object_mut()) {
            let renamed: serde_json::Map<String, serde_json::Value> = std::mem::take(defs)
                .into_iter()
                .map(|(name, mut def)| {
                    let name = name.strip_prefix("Raw").unwrap_or(&name).to_string();
                    if let Some(d) = def.as_object_mut() {
                        d.insert("title".into(), name.clone().into());
                    }
                    (name, def)
                })
                .collect();
            *defs = renamed;
        }
    }
    schema
}

/// Reads a file's text, turning I/O errors into a [`ManifestError`].
pub fn read_text(file: &Path) -> Result<String, ManifestError> {
    let error = |reason: String| ManifestError {
        file: file.to_path_buf(),
        field: "(file)".into(),
        reason,
    };
    let bytes =
        crate::folder::read_user_file(file, crate::folder::MAX_MANIFEST_BYTES, "a manifest")
            .map_err(|e| {
                error(if crate::folder::is_bad_file(&e) {
                    format!("{e}; give the path of a JSON manifest")
                } else {
                    format!("cannot read the manifest: {e}; check the path")
                })
            })?;
    String::from_utf8(bytes).map_err(|e| {
        error(format!(
            "is not UTF-8 text (byte {}); a manifest is a JSON file",
            e.utf8_error().valid_up_to()
        ))
    })
}
