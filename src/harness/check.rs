//! `demhom check`: every computed value against its tolerance band.
//!
//! Inputs: the references folder (`paper_table2.csv`, `bands/*.csv`, format in
//! `references/bands/README.md`) and a results folder (`results.csv`, `run.json`).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::core::case::Property;
use crate::core::error::{Error, Result};

/// Reads a CSV file whose lines starting with `#` are comments.
fn read_commented_csv(path: &Path) -> Result<Vec<csv::StringRecord>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let body: String = text
        .lines()
        .filter(|l| !l.trim_start().starts_with('#') && !l.trim().is_empty())
        .map(|l| format!("{l}\n"))
        .collect();
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(body.as_bytes());
    reader
        .records()
        .map(|r| r.map_err(|e| Error::invalid(format!("{}: {e}", path.display()))))
        .collect()
}

fn parse_f64(path: &Path, field: &str, text: &str) -> Result<f64> {
    text.trim().parse::<f64>().map_err(|_| {
        Error::invalid(format!(
            "{}: {field} '{text}' is not a number",
            path.display()
        ))
    })
}

/// The paper's Table 2 as (row label, contrast, value).
#[derive(Debug, Clone, Default)]
pub struct PaperTable {
    pub entries: Vec<(String, f64, f64)>,
}

impl PaperTable {
    /// Reads `<references>/paper_table2.csv`.
    pub fn load(references: &Path) -> Result<PaperTable> {
        let path = references.join("paper_table2.csv");
        let mut entries = Vec::new();
        for r in read_commented_csv(&path)? {
            if r.len() < 3 {
                return Err(Error::invalid(format!("{}: short line", path.display())));
            }
            entries.push((
                r[0].to_string(),
                parse_f64(&path, "contrast", &r[1])?,
                parse_f64(&path, "value", &r[2])?,
            ));
        }
        Ok(PaperTable { entries })
    }

    /// The paper's value of row `label` at `contrast`.
    pub fn value(&self, label: &str, contrast: f64) -> Option<f64> {
        self.entries
            .iter()
            .find(|(r, c, _)| r == label && *c == contrast)
            .map(|e| e.2)
    }
}

/// The centre of a band.
#[derive(Debug, Clone, PartialEq)]
pub enum Center {
    Value(f64),
    /// Perrins-McKenzie-McPhedran square-array conductivity.
    Perrins,
    /// Rayleigh multipole solution of the square array (converged to 1e-12).
    Rayleigh,
    /// Hashin conductivity.
    Hashin,
    /// The paper's Table 2 value of the method's row.
    Paper,
    /// Another method's value in the same run.
    Row(String),
}

/// One tolerance band.
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    pub profile: String,
    pub method: String,
    pub property: Property,
    /// `None` for every contrast.
    pub contrast: Option<f64>,
    pub center: Center,
    pub abs_tol: f64,
    pub rel_tol: f64,
    pub source: String,
    /// File the band comes from.
    pub file: PathBuf,
}

/// Reads every `<references>/bands/*.csv`.
pub fn load_bands(references: &Path) -> Result<Vec<Band>> {
    let dir = references.join("bands");
    let entries = std::fs::read_dir(&dir).map_err(|e| Error::io(&dir, e))?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "csv"))
        .collect();
    files.sort();
    let mut bands = Vec::new();
    for file in files {
        for r in read_commented_csv(&file)? {
            if r.len() < 8 {
                return Err(Error::invalid(format!(
                    "{}: a band line needs 8 fields, got {}",
                    file.display(),
                    r.len()
                )));
            }
            let center = match r[4].trim() {
                "perrins" => Center::Perrins,
                "rayleigh" => Center::Rayleigh,
                "hashin" => Center::Hashin,
                "paper" => Center::Paper,
                s if s.starts_with("row:") => Center::Row(s[4..].to_string()),
                s => Center::Value(parse_f64(&file, "center", s)?),
            };
            let profile = r[0].trim().to_string();
            if profile != "full" && profile != "quick" {
                return Err(Error::invalid(format!(
                    "{}: profile must be full or quick, got '{profile}'",
                    file.display()
                )));
            }
            bands.push(Band {
                profile,
                method: r[1].trim().to_string(),
                property: Property::from_name(r[2].trim())?,
                contrast: match r[3].trim() {
                    "*" => None,
                    s => Some(parse_f64(&file, "contrast", s)?),
                },
                center,
                abs_tol: parse_f64(&file, "abs_tol", &r[5])?,
                rel_tol: parse_f64(&file, "rel_tol", &r[6])?,
                source: r[7].to_string(),
                file: file.clone(),
            });
        }
    }
    Ok(bands)
}

/// One line of `results.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct ResultLine {
    pub method: String,
    pub row: String,
    pub problem: String,
    pub property: Property,
    pub contrast: f64,
    pub value: f64,
}

/// Reads `<dir>/results.csv`.
pub fn load_results(dir: &Path) -> Result<Vec<ResultLine>> {
    let path = dir.join("results.csv");
    read_commented_csv(&path)?
        .into_iter()
        .map(|r| {
            if r.len() < 6 {
                return Err(Error::invalid(format!("{}: short line", path.display())));
            }
            Ok(ResultLine {
                method: r[0].to_string(),
                row: r[1].to_string(),
                problem: r[2].to_string(),
                property: Property::from_name(&r[3])?,
                contrast: parse_f64(&path, "contrast", &r[4])?,
                value: parse_f64(&path, "value", &r[5])?,
            })
        })
        .collect()
}

/// What `run.json` records of a run.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct RunInfo {
    /// `full` or `quick`.
    pub profile: String,
    /// Fibre area fraction of the run's cell.
    pub fraction: f64,
    /// Contrasts of the sweep.
    pub contrasts: Vec<f64>,
}

/// One value outside its band (or missing).
#[derive(Debug, Clone, PartialEq)]
pub struct Violation {
    pub method: String,
    pub property: Property,
    pub contrast: Option<f64>,
    pub value: Option<f64>,
    pub band: Option<(f64, f64)>,
    pub source: String,
}

impl std::fmt::Display for Violation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let c = self.contrast.map_or("*".to_string(), |c| c.to_string());
        match (self.value, self.band) {
            (Some(v), Some((lo, hi))) => write!(
                f,
                "OUT  {} {} c={c}: {v:.6} not in [{lo:.6}, {hi:.6}] ({})",
                self.method,
                self.property.name(),
                self.source
            ),
            (None, _) => write!(
                f,
                "MISSING  {} {} c={c}: no computed value ({})",
                self.method,
                self.property.name(),
                self.source
            ),
            (Some(v), None) => write!(
                f,
                "NOREF  {} {} c={c}: {v:.6}, the band's centre is unavailable ({})",
                self.method,
                self.property.name(),
                self.source
            ),
        }
    }
}

/// Outcome of a check.
#[derive(Debug, Clone, Default)]
pub struct CheckReport {
    pub profile: String,
    pub checked: usize,
    pub violations: Vec<Violation>,
}

/// The problem a band on `property` refers to: the thermal test for the conductivity,
/// the tension test with a plane top for E and nu, the shear test for G.
fn table_problem(property: Property) -> &'static str {
    match property {
        Property::Conductivity => "thermal",
        Property::Young | Property::Poisson => "tension-plane",
        Property::Shear => "shear",
    }
}

/// Checks the results in `dir` against the bands in `references` for the run's profile.
pub fn check(references: &Path, dir: &Path) -> Result<CheckReport> {
    let paper = PaperTable::load(references)?;
    let bands = load_bands(references)?;
    let run_path = dir.join("run.json");
    let run_text = std::fs::read_to_string(&run_path).map_err(|e| Error::io(&run_path, e))?;
    let run: RunInfo = serde_json::from_str(&run_text)
        .map_err(|e| Error::invalid(format!("{}: {e}", run_path.display())))?;
    let results = load_results(dir)?;
    let mut report = CheckReport {
        profile: run.profile.clone(),
        ..Default::default()
    };
    for band in bands.iter().filter(|b| b.profile == run.profile) {
        let problem = table_problem(band.property);
        let lines: Vec<&ResultLine> = results
            .iter()
            .filter(|r| {
                r.method == band.method
                    && r.property == band.property
                    && r.problem == problem
                    && band.contrast.is_none_or(|c| c == r.contrast)
            })
            .collect();
        let violation = |value: Option<f64>, contrast: Option<f64>, range| Violation {
            method: band.method.clone(),
            property: band.property,
            contrast,
            value,
            band: range,
            source: format!("{}: {}", band.file.display(), band.source),
        };
        if lines.is_empty() {
            report.violations.push(violation(None, band.contrast, None));
            continue;
        }
        for line in lines {
            report.checked += 1;
            let center = match &band.center {
                Center::Value(v) => Some(*v),
                Center::Perrins => Some(crate::stages::analytic::perrins_conductivity(
                    line.contrast,
                    run.fraction,
                )),
                Center::Rayleigh => crate::stages::analytic::rayleigh::rayleigh_conductivity(
                    crate::stages::analytic::rayleigh::Lattice::Square,
                    run.fraction,
                    line.contrast,
                )
                .ok()
                .map(|s| s.conductivity()),
                Center::Hashin => Some(crate::stages::analytic::hashin_conductivity(
                    line.contrast,
                    run.fraction,
                )),
                Center::Paper => paper.value(&line.row, line.contrast),
                Center::Row(m) => results
                    .iter()
                    .find(|r| {
                        &r.method == m
                            && r.property == line.property
                            && r.problem == line.problem
                            && r.contrast == line.contrast
                    })
                    .map(|r| r.value),
            };
            match center {
                None => {
                    report
                        .violations
                        .push(violation(Some(line.value), Some(line.contrast), None))
                }
                Some(c) => {
                    let half = band.abs_tol.max(band.rel_tol * c.abs());
                    let (lo, hi) = (c - half, c + half);
                    if !(line.value >= lo && line.value <= hi) {
                        report.violations.push(violation(
                            Some(line.value),
                            Some(line.contrast),
                            Some((lo, hi)),
                        ));
                    }
                }
            }
        }
    }
    Ok(report)
}
