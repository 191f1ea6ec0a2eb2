//! Field paths of a sweep: `agents.*.start[1]` parsed into segments, and
//! values set (or added) at every slot a path matches in a manifest's JSON.

use serde_json::Value;

use crate::manifest::{Checker, ManifestError};

/// One step of a field path.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Segment {
    Key(String),
    Index(usize),
    Every,
}

fn parse_path(text: &str) -> Result<Vec<Segment>, String> {
    let mut segments = Vec::new();
    for part in text.split('.') {
        let (key, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        match key {
            "" if rest.is_empty() => return Err(format!("empty step in path {text:?}")),
            "" => {}
            "*" => segments.push(Segment::Every),
            k => segments.push(Segment::Key(k.to_string())),
        }
        while !rest.is_empty() {
            let close = rest
                .find(']')
                .ok_or_else(|| format!("unclosed `[` in path {text:?}"))?;
            let inner = &rest[1..close];
            segments.push(if inner == "*" {
                Segment::Every
            } else {
                Segment::Index(
                    inner
                        .parse()
                        .map_err(|_| format!("bad index `{inner}` in path {text:?}"))?,
                )
            });
            rest = &rest[close + 1..];
            if !rest.is_empty() && !rest.starts_with('[') {
                return Err(format!("unexpected `{rest}` in path {text:?}"));
            }
        }
    }
    if segments.is_empty() {
        return Err("empty path".into());
    }
    Ok(segments)
}

/// Sets (or, with `add`, adds to) every slot `path` matches; returns how many.
fn set_path(target: &mut Value, path: &[Segment], new: &Value, add: bool) -> Result<usize, String> {
    let Some((first, rest)) = path.split_first() else {
        if add {
            let old = target.as_f64().ok_or_else(|| {
                format!("`add` needs a number in the base manifest, found {target}")
            })?;
            let by = new
                .as_f64()
                .ok_or_else(|| format!("`add` needs a numeric value, got {new}"))?;
            *target = Value::from(old + by);
        } else {
            *target = new.clone();
        }
        return Ok(1);
    };
    match first {
        Segment::Key(key) => {
            if target.is_null() && !add {
                *target = Value::Object(Default::default());
            }
            let object = target
                .as_object_mut()
                .ok_or_else(|| format!("`{key}`: the field above it is not an object"))?;
            if add && !object.contains_key(key) {
                return Err(format!("`add`: `{key}` is not in the base manifest"));
            }
            set_path(
                object.entry(key.clone()).or_insert(Value::Null),
                rest,
                new,
                add,
            )
        }
        Segment::Index(index) => {
            let array = target
                .as_array_mut()
                .ok_or_else(|| format!("[{index}]: the field is not a list"))?;
            let length = array.len();
            let item = array.get_mut(*index).ok_or_else(|| {
                format!("index {index} is out of range (the list has {length} items)")
            })?;
            set_path(item, rest, new, add)
        }
        Segment::Every => {
            let mut count = 0;
            match target {
                Value::Object(map) => {
                    for item in map.values_mut() {
                        count += set_path(item, rest, new, add)?;
                    }
                }
                Value::Array(items) => {
                    for item in items {
                        count += set_path(item, rest, new, add)?;
                    }
                }
                other => return Err(format!("`*` needs an object or a list, found {other}")),
            }
            if count == 0 {
                return Err("`*` matches nothing".into());
            }
            Ok(count)
        }
    }
}

fn default_column_name(parameter: &str) -> String {
    parameter
        .split(|c: char| !c.is_ascii_alphanumeric() && c != '_')
        .filter(|s| !s.is_empty())
        .collect::<Vec<_>>()
        .join("_")
}

/// A manifest field that a sweep sets.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// Column name in the tables.
    pub name: String,
    /// The field path as written.
    pub parameter: String,
    path: Vec<Segment>,
    add: bool,
    /// Where the axis is in the manifest (`sweep.grid[0]`), for errors.
    pub(super) field: String,
}

impl Axis {
    /// Parses and checks the axis at manifest field `field` (`sweep.grid[0]`).
    pub(super) fn new(
        check: &Checker<'_>,
        field: String,
        parameter: &str,
        name: &Option<String>,
        add: bool,
    ) -> Result<Axis, ManifestError> {
        let path = parse_path(parameter)
            .map_err(|reason| check.error(format!("{field}.parameter"), reason))?;
        if matches!(path.first(), Some(Segment::Key(k)) if k == "sweep" || k == "name") {
            return Err(check.error(
                format!("{field}.parameter"),
                "cannot sweep the sweep section or the name",
            ));
        }
        let name = name
            .clone()
            .unwrap_or_else(|| default_column_name(parameter));
        if name.is_empty() {
            return Err(check.error(format!("{field}.name"), "must not be empty"));
        }
        Ok(Axis {
            name,
            parameter: parameter.to_string(),
            path,
            add,
            field,
        })
    }

    /// Sets (or, for an `add` axis, adds) `value` at every slot of `target`
    /// the path matches; returns how many.
    pub(super) fn set(&self, target: &mut Value, value: &Value) -> Result<usize, String> {
        set_path(target, &self.path, value, self.add)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_parse_and_set() {
        assert_eq!(
            parse_path("agents.*.start[1]").unwrap(),
            vec![
                Segment::Key("agents".into()),
                Segment::Every,
                Segment::Key("start".into()),
                Segment::Index(1)
            ]
        );
        assert!(parse_path("a..b").is_err());
        assert!(parse_path("a[x]").is_err());
        let mut v = serde_json::json!({"agents": {"P": {"start": [0, 25, 0]}, "Q": {"start": [0, -25, 0]}}});
        let n = set_path(
            &mut v,
            &parse_path("agents.*.start[1]").unwrap(),
            &Value::from(2.0),
            true,
        )
        .unwrap();
        assert_eq!(n, 2);
        assert_eq!(v["agents"]["P"]["start"][1], 27.0);
        assert_eq!(v["agents"]["Q"]["start"][1], -23.0);
        assert!(
            set_path(
                &mut v,
                &parse_path("agents.P.start[3]").unwrap(),
                &Value::from(1),
                false
            )
            .is_err()
        );
        set_path(
            &mut v,
            &parse_path("parameters.spring_constant").unwrap(),
            &Value::from(0.5),
            false,
        )
        .unwrap();
        assert_eq!(v["parameters"]["spring_constant"], 0.5);
        assert_eq!(
            default_column_name("agents.*.learning_rate"),
            "agents_learning_rate"
        );
    }
}
