//! `reproduce --verify`: a stored run recomputed by today's code and compared with what
//! it holds, value by value.
//!
//! Case records are compared on their values and tensors, study records on the data
//! files they list (CSV cell by cell, JSON value by value, any other file byte for byte).
//! Wall-clock times are not results: a CSV column or a JSON key named `seconds` or ending
//! in `_seconds` is left out. Two numbers agree when |a - b| <= tolerance * max(|a|, |b|) (exactly equal for
//! tolerance 0, and NaN never agrees).

use std::path::Path;

use crate::core::error::{Error, Result};
use crate::core::results::CaseRecord;

/// One value of a stored record that today's code computes differently.
#[derive(Debug, Clone, PartialEq)]
pub struct Difference {
    /// The record: a case file name or `study <name>`.
    pub record: String,
    /// Where in the record: a property, a tensor entry, a file and cell.
    pub what: String,
    pub stored: String,
    pub computed: String,
}

impl std::fmt::Display for Difference {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: {}: stored {}, computed {}",
            self.record, self.what, self.stored, self.computed
        )
    }
}

/// True when `a` and `b` agree to the relative `tolerance`.
pub fn agree(a: f64, b: f64, tolerance: f64) -> bool {
    a == b || (a - b).abs() <= tolerance * a.abs().max(b.abs())
}

/// The differences between the `stored` case record and the `computed` one (values,
/// then the tensor), named by `name`.
pub fn compare_cases(
    name: &str,
    stored: &CaseRecord,
    computed: &CaseRecord,
    tolerance: f64,
) -> Vec<Difference> {
    let mut out = Vec::new();
    let mut differ = |what: String, stored: String, computed: String| {
        out.push(Difference {
            record: name.to_string(),
            what,
            stored,
            computed,
        })
    };
    for (property, value) in &stored.values {
        match computed.value(*property) {
            Some(v) if agree(*value, v, tolerance) => {}
            Some(v) => differ(property.name().to_string(), fmt(*value), fmt(v)),
            None => differ(property.name().to_string(), fmt(*value), "none".into()),
        }
    }
    for (property, value) in &computed.values {
        if stored.value(*property).is_none() {
            differ(property.name().to_string(), "none".into(), fmt(*value));
        }
    }
    match (&stored.tensor, &computed.tensor) {
        (Some(a), Some(b)) if a.len() == b.len() => {
            for (r, (row_a, row_b)) in a.iter().zip(b).enumerate() {
                for (c, (x, y)) in row_a.iter().zip(row_b).enumerate() {
                    if !agree(*x, *y, tolerance) || row_a.len() != row_b.len() {
                        differ(format!("tensor[{r}][{c}]"), fmt(*x), fmt(*y));
                    }
                }
            }
        }
        (None, None) => {}
        (a, b) => differ("tensor".into(), shape(a.as_deref()), shape(b.as_deref())),
    }
    out
}

fn fmt(x: f64) -> String {
    format!("{x:e}")
}

fn shape(t: Option<&[Vec<f64>]>) -> String {
    match t {
        None => "none".into(),
        Some(t) => format!("{} rows", t.len()),
    }
}

/// The differences between the stored data file `stored` and the recomputed `computed`
/// (same name), for the record `record`.
pub fn compare_files(
    record: &str,
    name: &str,
    stored: &Path,
    computed: &Path,
    tolerance: f64,
) -> Result<Vec<Difference>> {
    let read = |p: &Path| std::fs::read(p).map_err(|e| Error::io(p, e));
    let (a, b) = (read(stored)?, read(computed)?);
    let mut out = Vec::new();
    let mut differ = |what: String, s: String, c: String| {
        out.push(Difference {
            record: record.to_string(),
            what: format!("{name}: {what}"),
            stored: s,
            computed: c,
        })
    };
    let text = |bytes: &[u8]| String::from_utf8_lossy(bytes).into_owned();
    if name.ends_with(".csv") {
        let (a, b) = (text(&a), text(&b));
        let (rows_a, rows_b): (Vec<&str>, Vec<&str>) = (a.lines().collect(), b.lines().collect());
        if rows_a.len() != rows_b.len() {
            differ(
                "rows".into(),
                rows_a.len().to_string(),
                rows_b.len().to_string(),
            );
            return Ok(out);
        }
        let header: Vec<&str> = rows_a
            .first()
            .map_or(Vec::new(), |h| h.split(',').collect());
        for (k, (ra, rb)) in rows_a.iter().zip(&rows_b).enumerate() {
            let (ca, cb): (Vec<&str>, Vec<&str>) =
                (ra.split(',').collect(), rb.split(',').collect());
            if ca.len() != cb.len() {
                differ(format!("row {k}"), ra.to_string(), rb.to_string());
                continue;
            }
            for (col, (x, y)) in ca.iter().zip(&cb).enumerate() {
                let column = header.get(col).copied().unwrap_or("");
                if is_timing(column) || cells_agree(x, y, tolerance) {
                    continue;
                }
                differ(format!("row {k}, {column}"), x.to_string(), y.to_string());
            }
        }
    } else if name.ends_with(".json") {
        let parse = |bytes: &[u8], p: &Path| {
            serde_json::from_slice::<serde_json::Value>(bytes)
                .map_err(|e| Error::invalid(format!("{}: {e}", p.display())))
        };
        let (va, vb) = (parse(&a, stored)?, parse(&b, computed)?);
        json_differences(&va, &vb, "", tolerance, &mut |w, s, c| differ(w, s, c));
    } else if a != b {
        differ(
            "bytes".into(),
            format!("{} bytes", a.len()),
            format!("{} bytes", b.len()),
        );
    }
    Ok(out)
}

/// A wall-clock time, not a result: `seconds` or `<phase>_seconds`.
fn is_timing(name: &str) -> bool {
    name == "seconds" || name.ends_with("_seconds")
}

fn cells_agree(x: &str, y: &str, tolerance: f64) -> bool {
    if x == y {
        return true;
    }
    match (x.trim().parse::<f64>(), y.trim().parse::<f64>()) {
        (Ok(a), Ok(b)) => agree(a, b, tolerance),
        _ => false,
    }
}

fn json_differences(
    a: &serde_json::Value,
    b: &serde_json::Value,
    at: &str,
    tolerance: f64,
    differ: &mut dyn FnMut(String, String, String),
) {
    use serde_json::Value;
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            for (key, va) in x {
                if is_timing(key) {
                    continue;
                }
                let path = format!("{at}/{key}");
                match y.get(key) {
                    Some(vb) => json_differences(va, vb, &path, tolerance, differ),
                    None => differ(path, va.to_string(), "none".into()),
                }
            }
            for key in y.keys().filter(|k| !is_timing(k) && !x.contains_key(*k)) {
                differ(format!("{at}/{key}"), "none".into(), y[key].to_string());
            }
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => {
            for (k, (va, vb)) in x.iter().zip(y).enumerate() {
                json_differences(va, vb, &format!("{at}/{k}"), tolerance, differ);
            }
        }
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (
                x.as_f64().unwrap_or(f64::NAN),
                y.as_f64().unwrap_or(f64::NAN),
            );
            if !agree(x, y, tolerance) {
                differ(at.to_string(), fmt(x), fmt(y));
            }
        }
        (x, y) if x == y => {}
        (x, y) => differ(at.to_string(), x.to_string(), y.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn agreement_is_relative_and_exact_at_zero_tolerance() {
        assert!(agree(1.0, 1.0, 0.0));
        assert!(!agree(1.0, 1.0 + f64::EPSILON, 0.0));
        assert!(agree(1.0, 1.0 + 1e-13, 1e-12));
        assert!(!agree(1.0, 1.0 + 1e-11, 1e-12));
        assert!(!agree(f64::NAN, f64::NAN, 1.0));
        assert!(agree(0.0, 0.0, 0.0));
    }

    #[test]
    fn csv_and_json_comparisons_skip_wall_times_only() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.csv"), dir.path().join("b.csv"));
        std::fs::write(&a, "n,value,seconds\n1,0.5,3.2\n").unwrap();
        std::fs::write(&b, "n,value,seconds\n1,0.5,9.9\n").unwrap();
        assert!(compare_files("s", "x.csv", &a, &b, 0.0).unwrap().is_empty());
        std::fs::write(&b, "n,value,seconds\n1,0.50001,3.2\n").unwrap();
        let d = compare_files("s", "x.csv", &a, &b, 0.0).unwrap();
        assert_eq!(d.len(), 1);
        assert_eq!(d[0].what, "x.csv: row 1, value");
        let (a, b) = (dir.path().join("a.json"), dir.path().join("b.json"));
        std::fs::write(&a, r#"{"seconds": 1, "v": [1.0, 2.0]}"#).unwrap();
        std::fs::write(&b, r#"{"seconds": 2, "v": [1.0, 2.5]}"#).unwrap();
        let d = compare_files("s", "x.json", &a, &b, 0.0).unwrap();
        assert_eq!(d.len(), 1);
        assert_eq!(d[0].what, "x.json: /v/1");
    }
}
