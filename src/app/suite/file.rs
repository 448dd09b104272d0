//! The suite file: its TOML format parsed and validated (microstructures, methods and
//! their ladders, references, bands), and the quick profile's overrides.

use std::collections::BTreeMap;

use serde::Deserialize;

use crate::core::case::Problem;
use crate::core::error::{Error, Result};
use crate::harness::suite::SuiteBand;
use crate::harness::PROBLEMS;
use crate::stages::microstructure::CellSpec;

use super::*;

/// Which problems a reference answers: one method for all, or one per problem kind
/// (`thermal`, `elastic`) or problem name (`tension-plane`, `tension-free`, `shear`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum ReferenceSpec {
    One(String),
    ByProblem(BTreeMap<String, String>),
}

impl ReferenceSpec {
    /// The reference method of `problem`.
    pub fn of(&self, problem: Problem) -> Option<&str> {
        match self {
            ReferenceSpec::One(id) => Some(id),
            ReferenceSpec::ByProblem(map) => map
                .get(problem.name())
                .or_else(|| {
                    let kind = if problem.is_elastic() {
                        "elastic"
                    } else {
                        "thermal"
                    };
                    map.get(kind)
                })
                .map(String::as_str),
        }
    }

    fn validate(&self, what: &str) -> Result<()> {
        if let ReferenceSpec::ByProblem(map) = self {
            for key in map.keys() {
                if ![
                    "thermal",
                    "elastic",
                    "tension-plane",
                    "tension-free",
                    "shear",
                ]
                .contains(&key.as_str())
                {
                    return Err(Error::invalid(format!(
                        "{what}: reference key `{key}` is not thermal, elastic, tension-plane, tension-free or shear"
                    )));
                }
            }
        }
        Ok(())
    }
}

/// One microstructure of a suite.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MicrostructureEntry {
    /// Id in the tables and folder names (letters, digits, `-`, `_`, `.`).
    pub id: String,
    /// The cell (the `[cell]` section of a configuration).
    pub cell: CellSpec,
    /// The reference method(s); the suite's `reference` when unset.
    #[serde(default)]
    pub reference: Option<ReferenceSpec>,
    /// One instance per seed, each overriding `cell.geometry_seed` (random cells).
    #[serde(default)]
    pub geometry_seeds: Vec<u64>,
    /// Only these method ids (all the suite's when empty).
    #[serde(default)]
    pub methods: Vec<String>,
    /// Not these method ids.
    #[serde(default)]
    pub exclude: Vec<String>,
}

/// One method of a suite: a built-in (by id, or `method` with a new `id`) with settings
/// merged into its configuration sections, or an external command.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MethodEntry {
    pub id: String,
    /// The built-in method this entry runs under the new `id` (e.g. a finer FFT as the
    /// reference); `id` itself when unset.
    #[serde(default)]
    pub method: Option<String>,
    /// Row label in the tables.
    #[serde(default)]
    pub row: Option<String>,
    #[serde(default)]
    pub description: Option<String>,
    /// Built-in: a table of configuration sections (`fft`, `fem`, `packing`,
    /// `dem_thermal`, `dem_elastic`, `homogeneous_test`) merged into the method's
    /// configuration. External: passed as given in every request.
    #[serde(default)]
    pub settings: Option<toml::Table>,
    /// Only these problems (all that the method supports when empty; required for an
    /// external method).
    #[serde(default)]
    pub problems: Vec<String>,
    /// Resolution ladder: one run per rung, each a table merged over `settings`.
    #[serde(default)]
    pub ladder: Vec<toml::Table>,
    /// The microstructures the ladder runs on (all when empty).
    #[serde(default)]
    pub ladder_on: Vec<String>,
    /// External method: the program and its arguments, run in the suite file's folder.
    #[serde(default)]
    pub command: Vec<String>,
    /// External method: time limit of one case (s).
    #[serde(default)]
    pub timeout: Option<f64>,
}

impl MethodEntry {
    pub(super) fn is_external(&self) -> bool {
        !self.command.is_empty()
    }
}

/// The `[quick]` table: what `--quick` replaces.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuickOverrides {
    pub contrasts: Option<Vec<f64>>,
    pub problems: Option<Vec<String>>,
    /// Only these microstructure ids.
    pub microstructures: Option<Vec<String>>,
    /// Replaces the geometry seeds of every microstructure that has some.
    pub geometry_seeds: Option<Vec<u64>>,
    pub packing_seeds: Option<Vec<u64>>,
    /// Per method id, settings merged over the method's own.
    #[serde(default)]
    pub settings: BTreeMap<String, toml::Table>,
    /// Per method id, the ladder that replaces the method's.
    #[serde(default)]
    pub ladders: BTreeMap<String, Vec<toml::Table>>,
    /// Per method id, the microstructures its ladder runs on.
    #[serde(default)]
    pub ladder_on: BTreeMap<String, Vec<String>>,
}

/// A suite file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuiteFile {
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// `paper`: the paper's single-cell reproduction (`demhom reproduce` without a
    /// suite); nothing else may be set then.
    #[serde(default)]
    pub reproduction: Option<String>,
    #[serde(default)]
    pub contrasts: Vec<f64>,
    /// Problem names; all four when empty.
    #[serde(default)]
    pub problems: Vec<String>,
    /// Default reference of the microstructures.
    #[serde(default)]
    pub reference: Option<ReferenceSpec>,
    /// One DEM instance per seed (an ensemble); methods whose settings do not depend on
    /// the packing run once.
    #[serde(default)]
    pub packing_seeds: Vec<u64>,
    #[serde(default)]
    pub microstructures: Vec<MicrostructureEntry>,
    #[serde(default)]
    pub methods: Vec<MethodEntry>,
    #[serde(default)]
    pub bands: Vec<SuiteBand>,
    #[serde(default)]
    pub quick: QuickOverrides,
}

/// Parses a suite's TOML text (`what` names it in errors) and checks what needs no
/// method: ids, seeds, contrasts, problems, reference keys.
pub fn parse(text: &str, what: &str) -> Result<SuiteFile> {
    let file: SuiteFile = toml::from_str(text)
        .map_err(|e| Error::invalid(format!("{what}: {}", e.message().replace('\n', " "))))?;
    let what = format!("suite `{}` ({what})", file.name);
    match file.reproduction.as_deref() {
        Some("paper") => {
            if !(file.contrasts.is_empty()
                && file.microstructures.is_empty()
                && file.methods.is_empty()
                && file.bands.is_empty()
                && file.reference.is_none())
            {
                return Err(Error::invalid(format!(
                    "{what}: a `reproduction = \"paper\"` suite takes its cases from the configuration; it lists nothing but `packing_seeds`"
                )));
            }
            return Ok(file);
        }
        Some(other) => {
            return Err(Error::invalid(format!(
                "{what}: unknown reproduction `{other}` (known: paper)"
            )))
        }
        None => {}
    }
    let ident = |s: &str| {
        !s.is_empty()
            && s.chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.')
    };
    if !ident(&file.name) {
        return Err(Error::invalid(format!(
            "{what}: a suite name is letters, digits, '-', '_' and '.'"
        )));
    }
    if file.microstructures.is_empty() || file.methods.is_empty() {
        return Err(Error::invalid(format!(
            "{what}: a suite needs [[microstructures]] and [[methods]]"
        )));
    }
    check_contrasts(&what, &file.contrasts)?;
    if let Some(c) = &file.quick.contrasts {
        check_contrasts(&format!("{what} [quick]"), c)?;
    }
    problems_of(&what, &file.problems)?;
    if let Some(p) = &file.quick.problems {
        problems_of(&format!("{what} [quick]"), p)?;
    }
    if let Some(r) = &file.reference {
        r.validate(&what)?;
    }
    let mut ids: Vec<&str> = Vec::new();
    for m in &file.microstructures {
        if !ident(&m.id) || ids.contains(&m.id.as_str()) {
            return Err(Error::invalid(format!(
                "{what}: microstructure id `{}` is empty, repeated or not letters, digits, '-', '_', '.'",
                m.id
            )));
        }
        ids.push(&m.id);
        if let Some(r) = &m.reference {
            r.validate(&format!("{what}, microstructure `{}`", m.id))?;
        }
        if m.reference.is_none() && file.reference.is_none() {
            return Err(Error::invalid(format!(
                "{what}: microstructure `{}` has no reference (set `reference = \"<method id>\"` on it or on the suite)",
                m.id
            )));
        }
    }
    let method_ids: Vec<&str> = file.methods.iter().map(|m| m.id.as_str()).collect();
    for (k, m) in file.methods.iter().enumerate() {
        if method_ids[..k].contains(&m.id.as_str()) {
            return Err(Error::invalid(format!(
                "{what}: method id `{}` is listed twice",
                m.id
            )));
        }
        if !m.is_external() && m.timeout.is_some() {
            return Err(Error::invalid(format!(
                "{what}: method `{}`: `timeout` is for external methods (with a `command`)",
                m.id
            )));
        }
        for on in &m.ladder_on {
            if !ids.contains(&on.as_str()) {
                return Err(Error::invalid(format!(
                    "{what}: method `{}`: ladder_on names unknown microstructure `{on}`",
                    m.id
                )));
            }
        }
    }
    let known_method = |id: &str, context: &str| -> Result<()> {
        if method_ids.contains(&id) {
            Ok(())
        } else {
            Err(Error::invalid(format!(
                "{what}: {context} names method `{id}`, which the suite does not list (its methods: {})",
                method_ids.join(", ")
            )))
        }
    };
    for m in &file.microstructures {
        for id in m.methods.iter().chain(&m.exclude) {
            known_method(id, &format!("microstructure `{}`", m.id))?;
        }
    }
    for b in &file.bands {
        known_method(&b.method, "a band")?;
        if let Some(against) = &b.against {
            known_method(against, "a band's `against`")?;
        }
        problems_of(
            &what,
            &b.problems
                .iter()
                .filter(|p| *p != "elastic")
                .cloned()
                .collect::<Vec<_>>(),
        )?;
        if !(b.rel_tol >= 0.0 && b.abs_tol >= 0.0 && (b.rel_tol > 0.0 || b.abs_tol > 0.0)) {
            return Err(Error::invalid(format!(
                "{what}: the band of `{}` needs rel_tol or abs_tol > 0 (both >= 0)",
                b.method
            )));
        }
        if let Some(p) = &b.profile {
            if p != "full" && p != "quick" {
                return Err(Error::invalid(format!(
                    "{what}: band profile must be full or quick, got `{p}`"
                )));
            }
        }
        for p in &b.properties {
            crate::core::case::Property::from_name(p)?;
        }
    }
    for id in file
        .quick
        .settings
        .keys()
        .chain(file.quick.ladders.keys())
        .chain(file.quick.ladder_on.keys())
    {
        known_method(id, "[quick]")?;
    }
    if let Some(keep) = &file.quick.microstructures {
        for id in keep {
            if !ids.contains(&id.as_str()) {
                return Err(Error::invalid(format!(
                    "{what}: [quick] microstructures names unknown `{id}`"
                )));
            }
        }
    }
    Ok(file)
}

fn check_contrasts(what: &str, contrasts: &[f64]) -> Result<()> {
    if contrasts.is_empty() {
        return Err(Error::invalid(format!("{what}: `contrasts` is empty")));
    }
    for &c in contrasts {
        if c.is_nan() || c < 0.0 {
            return Err(Error::invalid(format!(
                "{what}: contrast {c} must be >= 0 (0 and inf for the limits)"
            )));
        }
    }
    Ok(())
}

pub(super) fn problems_of(what: &str, names: &[String]) -> Result<Vec<Problem>> {
    if names.is_empty() {
        return Ok(PROBLEMS.to_vec());
    }
    names
        .iter()
        .map(|n| Problem::from_name(n).map_err(|e| Error::invalid(format!("{what}: {e}"))))
        .collect()
}

/// The suite with the `[quick]` overrides applied when `quick`.
pub(super) fn effective(file: &SuiteFile, quick: bool) -> SuiteFile {
    let mut s = file.clone();
    if !quick {
        return s;
    }
    let q = &file.quick;
    if let Some(c) = &q.contrasts {
        s.contrasts = c.clone();
    }
    if let Some(p) = &q.problems {
        s.problems = p.clone();
    }
    if let Some(keep) = &q.microstructures {
        s.microstructures.retain(|m| keep.contains(&m.id));
    }
    if let Some(seeds) = &q.geometry_seeds {
        for m in &mut s.microstructures {
            if !m.geometry_seeds.is_empty() {
                m.geometry_seeds = seeds.clone();
            }
        }
    }
    if let Some(p) = &q.packing_seeds {
        s.packing_seeds = p.clone();
    }
    for m in &mut s.methods {
        if let Some(extra) = q.settings.get(&m.id) {
            let mut settings = toml::Value::Table(m.settings.clone().unwrap_or_default());
            merge(&mut settings, extra);
            m.settings = settings.as_table().cloned();
        }
        if let Some(ladder) = q.ladders.get(&m.id) {
            m.ladder = ladder.clone();
        }
        if let Some(on) = q.ladder_on.get(&m.id) {
            m.ladder_on = on.clone();
        }
    }
    s
}
