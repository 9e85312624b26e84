//! Config files as the commands read them: the file, then `--set key=value`
//! overrides (values as JSON, dotted keys reach into sections), then
//! validation; and a sweep (`key=v1,v2,...`) expanded into the grid of
//! scenarios over every config file.

use crate::error::CliError;
use crate::replicate::Scenario;
use kernel::Config;
use std::path::{Path, PathBuf};

/// Reads a config file, applies `key=value` overrides (dotted keys reach
/// into sections, values are JSON), then validates.
pub fn load_config_with(path: &Path, sets: &[String]) -> Result<Config, CliError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::Input(format!("--config {}: {e}", path.display())))?;
    let text = if sets.is_empty() {
        text
    } else {
        let mut doc: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| CliError::Input(format!("{}: config $: {e}", path.display())))?;
        for kv in sets {
            let (key, value) = kv
                .split_once('=')
                .ok_or_else(|| CliError::Input(format!("--set {kv}: expected key=value")))?;
            let value: serde_json::Value = serde_json::from_str(value)
                .map_err(|e| CliError::Input(format!("--set {kv}: value is not JSON: {e}")))?;
            let mut slot = &mut doc;
            for part in key.split('.') {
                slot = slot
                    .as_object_mut()
                    .ok_or_else(|| CliError::Input(format!("--set {kv}: {key} is not a field")))?
                    .entry(part.to_string())
                    .or_insert(serde_json::Value::Null);
            }
            *slot = value;
        }
        doc.to_string()
    };
    Config::from_json(&text).map_err(|e| CliError::Input(format!("{}: {e}", path.display())))
}

/// Reads a config file with the `--set` overrides of a command that makes
/// or reads one run (`run`, `trace`, `view`, `check`, `meanfield`): each
/// key takes one value; a sweep `key=a,b` is an input error.
pub fn load_config_single(path: &Path, sets: &[String]) -> Result<Config, CliError> {
    let mut overrides = Vec::new();
    for (key, values) in parse_sets(sets)? {
        if values.len() > 1 {
            return Err(CliError::Input(format!(
                "--set {key}={}: one value per key here (a sweep needs replicate or plot)",
                values.join(",")
            )));
        }
        overrides.push(format!("{key}={}", values[0]));
    }
    load_config_with(path, &overrides)
}

/// Splits each `--set key=v1,v2,...` into its key and values.
fn parse_sets(sets: &[String]) -> Result<Vec<(String, Vec<String>)>, CliError> {
    sets.iter()
        .map(|kv| {
            let (key, values) = kv
                .split_once('=')
                .ok_or_else(|| CliError::Input(format!("--set {kv}: expected key=value")))?;
            Ok((key.to_string(), split_values(values)))
        })
        .collect()
}

/// Splits a sweep's values at its top-level commas: a JSON array, object
/// or string value keeps its own commas (`ground_sensors=[[0,0]]`).
fn split_values(values: &str) -> Vec<String> {
    let (mut out, mut cur) = (Vec::new(), String::new());
    let (mut depth, mut in_string, mut escaped) = (0i32, false, false);
    for ch in values.chars() {
        if in_string {
            in_string = ch != '"' || escaped;
            escaped = ch == '\\' && !escaped;
        } else {
            match ch {
                '"' => in_string = true,
                '[' | '{' => depth += 1,
                ']' | '}' => depth -= 1,
                ',' if depth == 0 => {
                    out.push(std::mem::take(&mut cur));
                    continue;
                }
                _ => {}
            }
        }
        cur.push(ch);
    }
    out.push(cur);
    out
}

/// Expands `--set` overrides (each `key=v1,v2,...`) into the grid of
/// scenarios over every config file.
pub fn scenarios_from_files(paths: &[PathBuf], sets: &[String]) -> Result<Vec<Scenario>, CliError> {
    let axes = parse_sets(sets)?;
    let mut grid: Vec<Vec<(String, String)>> = vec![Vec::new()];
    for (key, values) in &axes {
        grid = grid
            .into_iter()
            .flat_map(|point| {
                values.iter().map(move |v| {
                    let mut p = point.clone();
                    p.push((key.clone(), v.clone()));
                    p
                })
            })
            .collect();
    }
    let sweep = axes.iter().any(|(_, v)| v.len() > 1);
    let mut out = Vec::new();
    for path in paths {
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| path.display().to_string());
        for point in &grid {
            let overrides: Vec<String> = point.iter().map(|(k, v)| format!("{k}={v}")).collect();
            let label = if sweep {
                format!("{stem}[{}]", overrides.join(","))
            } else {
                stem.clone()
            };
            let cfg = load_config_with(path, &overrides)?;
            out.push(Scenario::new(label, cfg, overrides));
        }
    }
    let mut labels: Vec<&str> = out.iter().map(|s| s.label.as_str()).collect();
    labels.sort_unstable();
    if labels.windows(2).any(|w| w[0] == w[1]) {
        return Err(CliError::Input(
            "--config: two scenarios share a label (same file stem twice?)".into(),
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::split_values;

    #[test]
    fn sweep_values_split_at_top_level_commas_only() {
        assert_eq!(split_values("0.1,0.2"), ["0.1", "0.2"]);
        assert_eq!(split_values("[[0.0,0.0]]"), ["[[0.0,0.0]]"]);
        assert_eq!(split_values("[1,2],[3]"), ["[1,2]", "[3]"]);
        assert_eq!(split_values("\"a,b\",\"c\""), ["\"a,b\"", "\"c\""]);
        assert_eq!(
            split_values("{\"theta\":1,\"x\":2}"),
            ["{\"theta\":1,\"x\":2}"]
        );
    }
}
