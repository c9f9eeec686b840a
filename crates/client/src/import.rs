//! Reading demonstrations from files (`dmplab import`).
//!
//! JSON: one `Demonstration`, an array of them, or a `DemonstrationBatch`, in the proto3 JSON
//! mapping (docs/keyspace.md has an example).
//!
//! CSV: optional `# key = value` header lines, then a header row `t,<dof names...>`, then one row
//! per sample. Header keys: `query` (required; numbers separated by spaces or commas), `id`
//! (default: the file stem), `kind` (discrete | periodic), `frequency` (rad/s, periodic),
//! `phase_offset`, `extras`. Velocities and accelerations are derived by finite differences.
//!
//! Cartesian (pose) CSV: `# kind = cartesian` and exactly seven columns after the time, the
//! position (three columns, m; their names become the DOF names, usually `x,y,z`) followed by the
//! unit quaternion in the order **w, x, y, z** (scalar first), whose columns must be named
//! `qw,qx,qy,qz` so that a file in another order (x, y, z, w is common) is refused rather than
//! misread. Cartesian JSON: a `Demonstration` with `"kind": "MOVEMENT_KIND_CARTESIAN"` and
//! `orientations` (w, x, y, z per sample). The library validates the quaternions (unit norm
//! within 1e-6, no jumps) when the batch is stored, all or nothing.

use dmplab_proto::codec::{Format, decode};
use dmplab_proto::v1::{self, MovementKind};
use std::path::Path;

/// Parses one file into demonstrations (not yet validated against a task: the library does).
pub fn read_file(path: &Path) -> Result<Vec<v1::Demonstration>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read: {e}"))?;
    let stem = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("demo")
        .to_string();
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("json") => parse_json(&text),
        Some("csv") => parse_csv(&text, &stem).map(|d| vec![d]),
        _ => Err("unknown file type: use .csv or .json".into()),
    }
}

fn parse_json(text: &str) -> Result<Vec<v1::Demonstration>, String> {
    let value: serde_json::Value =
        serde_json::from_str(text).map_err(|e| format!("invalid JSON: {e}"))?;
    let one = |v: &serde_json::Value| -> Result<v1::Demonstration, String> {
        decode(Format::Json, v.to_string().as_bytes()).map_err(|e| e.reason)
    };
    match &value {
        serde_json::Value::Array(items) => items.iter().map(one).collect(),
        serde_json::Value::Object(map) if map.contains_key("demonstrations") => {
            let batch: v1::DemonstrationBatch =
                decode(Format::Json, text.as_bytes()).map_err(|e| e.reason)?;
            Ok(batch.demonstrations)
        }
        _ => Ok(vec![one(&value)?]),
    }
}

fn numbers(s: &str) -> Result<Vec<f64>, String> {
    s.split(|c: char| c == ',' || c.is_whitespace())
        .filter(|t| !t.is_empty())
        .map(|t| {
            t.parse::<f64>()
                .map_err(|_| format!("{t:?} is not a number"))
        })
        .collect()
}

fn parse_csv(text: &str, stem: &str) -> Result<v1::Demonstration, String> {
    let mut d = v1::Demonstration {
        id: stem.to_string(),
        kind: MovementKind::Discrete as i32,
        ..Default::default()
    };
    let mut header: Option<Vec<String>> = None;
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        let at = |e: String| format!("line {}: {e}", n + 1);
        if line.is_empty() {
            continue;
        }
        if let Some(meta) = line.strip_prefix('#') {
            let Some((key, value)) = meta.split_once('=') else {
                continue;
            };
            let value = value.trim();
            match key.trim() {
                "query" => d.query = numbers(value).map_err(at)?,
                "id" => d.id = value.to_string(),
                "extras" => d.extras = numbers(value).map_err(at)?,
                "frequency" => {
                    d.frequency = value
                        .parse()
                        .map_err(|_| at(format!("{value:?} is not a number")))?
                }
                "phase_offset" => {
                    d.phase_offset = value
                        .parse()
                        .map_err(|_| at(format!("{value:?} is not a number")))?
                }
                "kind" => {
                    d.kind = match value {
                        "discrete" => MovementKind::Discrete as i32,
                        "periodic" => MovementKind::Periodic as i32,
                        "cartesian" => MovementKind::Cartesian as i32,
                        other => {
                            return Err(at(format!(
                                "kind {other:?}: use discrete, periodic or cartesian"
                            )));
                        }
                    }
                }
                other => d
                    .metadata
                    .insert(other.to_string(), value.to_string())
                    .map_or((), |_| ()),
            }
            continue;
        }
        match &header {
            None => {
                let cols: Vec<String> = line.split(',').map(|c| c.trim().to_string()).collect();
                if cols.len() < 2 {
                    return Err(at(
                        "the header needs a time column and at least one DOF".into()
                    ));
                }
                d.dof_names = cols[1..].to_vec();
                header = Some(cols);
            }
            Some(cols) => {
                let row = numbers(line).map_err(at)?;
                if row.len() != cols.len() {
                    return Err(at(format!(
                        "{} values, the header has {} columns",
                        row.len(),
                        cols.len()
                    )));
                }
                d.times.push(row[0]);
                d.positions.extend_from_slice(&row[1..]);
            }
        }
    }
    if header.is_none() {
        return Err("no header row (t,<dof names>)".into());
    }
    if d.query.is_empty() {
        return Err("no '# query = ...' line".into());
    }
    if d.kind == MovementKind::Cartesian as i32 {
        split_pose_columns(&mut d)?;
    }
    Ok(d)
}

/// The quaternion columns of a Cartesian CSV, in this order (scalar first).
pub const QUATERNION_COLUMNS: [&str; 4] = ["qw", "qx", "qy", "qz"];

/// Moves the quaternion columns of a Cartesian CSV (read as seven DOFs) into `orientations`.
fn split_pose_columns(d: &mut v1::Demonstration) -> Result<(), String> {
    if d.dof_names.len() != 7 || d.dof_names[3..] != QUATERNION_COLUMNS {
        return Err(format!(
            "a Cartesian CSV has the columns t, three position columns (e.g. x,y,z), then the quaternion as {} (w, x, y, z order); this header has {:?}",
            QUATERNION_COLUMNS.join(","),
            d.dof_names
        ));
    }
    let rows = std::mem::take(&mut d.positions);
    for row in rows.chunks_exact(7) {
        d.positions.extend_from_slice(&row[..3]);
        d.orientations.extend_from_slice(&row[3..]);
    }
    d.dof_names.truncate(3);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_round() {
        let d = parse_csv(
            "# query = 0.3 -0.1\n# extras = 0.5\nt,shoulder,elbow\n0,0.1,0.2\n0.01,0.11,0.21\n",
            "x",
        )
        .unwrap();
        assert_eq!(d.id, "x");
        assert_eq!(d.query, vec![0.3, -0.1]);
        assert_eq!(d.dof_names, vec!["shoulder", "elbow"]);
        assert_eq!(d.positions, vec![0.1, 0.2, 0.11, 0.21]);
        assert_eq!(d.extras, vec![0.5]);
        assert!(parse_csv("t,a\n0,1\n", "x").unwrap_err().contains("query"));
        assert!(
            parse_csv("# query = 1\nt,a\n0,1,2\n", "x")
                .unwrap_err()
                .contains("line 3")
        );
        assert!(parse_csv("# query = 1\nt,a\n0,abc\n", "x").is_err());
    }

    #[test]
    fn json_forms() {
        let one = r#"{"id": "a", "query": [1.0], "times": [0, 1], "positions": [0, 1]}"#;
        assert_eq!(parse_json(one).unwrap().len(), 1);
        assert_eq!(parse_json(&format!("[{one}, {one}]")).unwrap().len(), 2);
        assert_eq!(
            parse_json(&format!(r#"{{"task": "t", "demonstrations": [{one}]}}"#))
                .unwrap()
                .len(),
            1
        );
        assert!(parse_json("{").is_err());
        let pose = r#"{"id": "p", "query": [1.0], "kind": "MOVEMENT_KIND_CARTESIAN",
            "times": [0, 1], "positions": [0, 0, 0, 1, 1, 1], "orientations": [1, 0, 0, 0, 0, 1, 0, 0]}"#;
        let d = &parse_json(pose).unwrap()[0];
        assert_eq!(d.kind, MovementKind::Cartesian as i32);
        assert_eq!(d.orientations.len(), 8);
    }

    /// A Cartesian CSV splits into positions and w, x, y, z quaternions; a header whose
    /// quaternion columns are in another order (or missing) is refused, naming the order.
    #[test]
    fn cartesian_csv_columns() {
        let text = "# kind = cartesian\n# query = 0.5 0.1\nt,x,y,z,qw,qx,qy,qz\n\
                    0,0.4,0.0,0.5,1,0,0,0\n0.01,0.41,0.0,0.5,0.99995,0.01,0,0\n";
        let d = parse_csv(text, "g").unwrap();
        assert_eq!(d.kind, MovementKind::Cartesian as i32);
        assert_eq!(d.dof_names, ["x", "y", "z"]);
        assert_eq!(d.positions, [0.4, 0.0, 0.5, 0.41, 0.0, 0.5]);
        assert_eq!(
            d.orientations,
            [1.0, 0.0, 0.0, 0.0, 0.99995, 0.01, 0.0, 0.0]
        );
        let xyzw = text.replace("qw,qx,qy,qz", "qx,qy,qz,qw");
        assert!(
            parse_csv(&xyzw, "g")
                .unwrap_err()
                .contains("w, x, y, z order")
        );
        let short = "# kind = cartesian\n# query = 1\nt,x,y,z\n0,1,2,3\n";
        assert!(parse_csv(short, "g").is_err());
    }
}
