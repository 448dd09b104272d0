//! Benchmark suites: a TOML file that lists microstructures, methods (built-in, with
//! settings overrides and resolution ladders, or external commands), contrasts,
//! references and bands; `demhom reproduce --suite` runs every instance (microstructure
//! x geometry seed x packing seed x ladder rung) into its own run folder and writes the
//! suite's tables, figures, report and check. The format is documented in README.md.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::Deserialize;

use crate::app::config::Config;
use crate::core::case::{Case, Cell, Effective, Problem};
use crate::core::context::RunContext;
use crate::core::error::{Error, Result};
use crate::core::io::write_atomic;
use crate::core::method::Method;
use crate::harness::external::{ExternalMethod, ExternalSpec, DEFAULT_TIMEOUT};
use crate::harness::store::{self, CaseSpec};
use crate::harness::suite::{self as aggregate, Sample, SuiteBand, SuiteCheck};
use crate::harness::{run_cases, write_run_info, Shard, PROBLEMS};
use crate::report::suite::Declined;
use crate::stages::microstructure::CellSpec;

/// The suites shipped with demhom: (name, TOML text).
pub const BUNDLED: [(&str, &str); 3] = [
    ("paper", include_str!("../../suites/paper.toml")),
    ("arrays", include_str!("../../suites/arrays.toml")),
    ("random", include_str!("../../suites/random.toml")),
];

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
    fn is_external(&self) -> bool {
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

/// A suite and the folder its external commands run in.
#[derive(Debug, Clone)]
pub struct Suite {
    pub file: SuiteFile,
    /// The suite file's folder (the current folder for a bundled suite).
    pub dir: PathBuf,
}

impl Suite {
    /// The bundled suite `name`, or the suite file at path `arg`.
    pub fn load(arg: &str) -> Result<Suite> {
        if let Some((_, text)) = BUNDLED.iter().find(|(n, _)| *n == arg) {
            return Ok(Suite {
                file: parse(text, &format!("bundled suite `{arg}`"))?,
                dir: PathBuf::from("."),
            });
        }
        let path = Path::new(arg);
        if !path.is_file() {
            let names: Vec<&str> = BUNDLED.iter().map(|b| b.0).collect();
            return Err(Error::invalid(format!(
                "suite `{arg}`: neither a bundled suite ({}) nor a file",
                names.join(", ")
            )));
        }
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        Ok(Suite {
            file: parse(&text, &path.display().to_string())?,
            dir,
        })
    }

    /// True for the paper's reproduction (`reproduce` without a suite).
    pub fn is_paper(&self) -> bool {
        self.file.reproduction.as_deref() == Some("paper")
    }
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

fn problems_of(what: &str, names: &[String]) -> Result<Vec<Problem>> {
    if names.is_empty() {
        return Ok(PROBLEMS.to_vec());
    }
    names
        .iter()
        .map(|n| Problem::from_name(n).map_err(|e| Error::invalid(format!("{what}: {e}"))))
        .collect()
}

/// The suite with the `[quick]` overrides applied when `quick`.
fn effective(file: &SuiteFile, quick: bool) -> SuiteFile {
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

/// Merges `over` into `base`, table by table (a value of `over` replaces the one of
/// `base`; tables merge recursively).
fn merge(base: &mut toml::Value, over: &toml::Table) {
    let toml::Value::Table(table) = base else {
        *base = toml::Value::Table(over.clone());
        return;
    };
    for (key, value) in over {
        match (table.get_mut(key), value) {
            (Some(existing @ toml::Value::Table(_)), toml::Value::Table(sub)) => {
                merge(existing, sub)
            }
            _ => {
                table.insert(key.clone(), value.clone());
            }
        }
    }
}

/// The configuration sections a built-in method's settings may set.
const METHOD_SECTIONS: [&str; 6] = [
    "packing",
    "dem_thermal",
    "dem_elastic",
    "fft",
    "fem",
    "homogeneous_test",
];

/// `base` with the tables `layers` merged in, in order, checked section by section.
fn merged_config(base: &Config, layers: &[&toml::Table], what: &str) -> Result<Config> {
    let mut value = toml::Value::try_from(base).map_err(|e| {
        Error::invalid(format!("{what}: the configuration does not serialize: {e}"))
    })?;
    for layer in layers {
        for key in layer.keys() {
            if !METHOD_SECTIONS.contains(&key.as_str()) {
                return Err(Error::invalid(format!(
                    "{what}: settings key `{key}` is not a method's configuration section (one of {})",
                    METHOD_SECTIONS.join(", ")
                )));
            }
        }
        merge(&mut value, layer);
    }
    let config: Config = value.try_into().map_err(|e: toml::de::Error| {
        Error::invalid(format!("{what}: {}", e.message().replace('\n', " ")))
    })?;
    config.packing.validate()?;
    config.dem_thermal.validate()?;
    config.dem_elastic.validate()?;
    config.fft.validate()?;
    config.fem.validate()?;
    Ok(config)
}

/// A method under a suite's id and row, answering only the suite's problems.
struct SuiteMethod {
    inner: Box<dyn Method>,
    id: &'static str,
    row: &'static str,
    problems: Option<Vec<Problem>>,
}

fn leak(s: String) -> &'static str {
    Box::leak(s.into_boxed_str())
}

impl Method for SuiteMethod {
    fn id(&self) -> &'static str {
        self.id
    }
    fn row(&self) -> &'static str {
        self.row
    }
    fn description(&self) -> &'static str {
        self.inner.description()
    }
    fn is_bound(&self) -> bool {
        self.inner.is_bound()
    }
    fn is_exact(&self) -> bool {
        self.inner.is_exact()
    }
    fn supports(&self, problem: &Problem) -> bool {
        self.inner.supports(problem) && self.problems.as_ref().is_none_or(|p| p.contains(problem))
    }
    fn takes_contrast(&self, problem: &Problem, contrast: f64) -> bool {
        self.inner.takes_contrast(problem, contrast)
    }
    fn declined(&self, problem: &Problem, contrast: f64) -> String {
        self.inner.declined(problem, contrast)
    }
    fn settings(&self) -> serde_json::Value {
        self.inner.settings()
    }
    fn code(&self) -> Result<String> {
        self.inner.code()
    }
    fn solve(&self, case: &Case) -> Result<Effective> {
        self.inner.solve(case)
    }
    fn solve_sweep(&self, cases: &[Case], done: &(dyn Fn(usize, Result<Effective>) + Sync)) {
        self.inner.solve_sweep(cases, done)
    }
}

/// One run folder of a suite.
pub struct Instance {
    /// Folder name under the output folder.
    pub id: String,
    pub microstructure: String,
    pub geometry_seed: Option<u64>,
    pub packing_seed: Option<u64>,
    /// (method id, rung index) of a ladder instance.
    pub rung: Option<(String, usize)>,
    pub cell: Cell,
    pub methods: Vec<Box<dyn Method>>,
    /// Every planned case.
    pub specs: Vec<CaseSpec>,
    /// The suite's contrasts a method of this instance does not take, with its reason:
    /// never planned, they reach the report as a note instead of `missing`.
    pub declined: Vec<Declined>,
}

/// The methods of `entry` for the cell `cell_spec`, packing seed `packing_seed` and
/// ladder rung `rung` (`None`: the base settings).
fn build_methods(
    entry: &MethodEntry,
    base: &Config,
    suite: &Suite,
    packing_seed: Option<u64>,
    rung: Option<usize>,
    context: &Arc<RunContext>,
) -> Result<Vec<Box<dyn Method>>> {
    let what = format!("suite `{}`, method `{}`", suite.file.name, entry.id);
    let empty = toml::Table::new();
    let settings = entry.settings.as_ref().unwrap_or(&empty);
    let rung_table = rung.map(|k| &entry.ladder[k]);
    if entry.is_external() {
        if entry.method.is_some() {
            return Err(Error::invalid(format!(
                "{what}: an external method (with a `command`) takes no `method`"
            )));
        }
        let mut value = toml::Value::Table(settings.clone());
        if let Some(r) = rung_table {
            merge(&mut value, r);
        }
        let json = serde_json::to_value(&value)
            .map_err(|e| Error::invalid(format!("{what}: settings: {e}")))?;
        let spec = ExternalSpec {
            id: entry.id.clone(),
            row: entry.row.clone(),
            description: entry.description.clone(),
            command: entry.command.clone(),
            problems: entry.problems.clone(),
            timeout: entry.timeout.unwrap_or(DEFAULT_TIMEOUT),
            settings: json,
            working_dir: Some(suite.dir.clone()),
        };
        return Ok(vec![Box::new(ExternalMethod::new(spec)?)]);
    }
    let builtin = entry.method.as_deref().unwrap_or(&entry.id);
    let mut layers = vec![settings];
    if let Some(r) = rung_table {
        layers.push(r);
    }
    let mut config = merged_config(base, &layers, &what)?;
    if let Some(seed) = packing_seed {
        config.packing.seed = seed;
    }
    let problems = if entry.problems.is_empty() {
        None
    } else {
        Some(problems_of(&what, &entry.problems)?)
    };
    let all = crate::app::registry::registry(&config, context);
    let known: Vec<&str> = all.iter().map(|m| m.id()).collect();
    let known = known.join(", ");
    let found: Vec<Box<dyn Method>> = all.into_iter().filter(|m| m.id() == builtin).collect();
    if found.is_empty() {
        return Err(Error::invalid(format!(
            "{what}: unknown method id `{builtin}` (built-in: {known}; an external method needs a `command`)"
        )));
    }
    let id = leak(entry.id.clone());
    Ok(found
        .into_iter()
        .map(|inner| {
            let row = match (&entry.row, builtin == entry.id) {
                (Some(r), _) => leak(r.clone()),
                (None, true) => inner.row(),
                (None, false) => id,
            };
            Box::new(SuiteMethod {
                inner,
                id,
                row,
                problems: problems.clone(),
            }) as Box<dyn Method>
        })
        .collect())
}

/// The methods of one instance and, for a ladder instance, (method entry, rung).
type Variant = (Option<(usize, usize)>, Vec<Box<dyn Method>>);

/// The folder name of an instance.
fn instance_id(micro: &str, g: Option<u64>, p: Option<u64>, rung: Option<(&str, usize)>) -> String {
    let mut id = micro.to_string();
    if let Some(g) = g {
        id.push_str(&format!("-g{g}"));
    }
    if let Some(p) = p {
        id.push_str(&format!("-p{p}"));
    }
    if let Some((m, k)) = rung {
        id.push_str(&format!("--{m}-r{}", k + 1));
    }
    id
}

/// Every instance of the suite `file` (quick overrides already applied) with its
/// methods and planned cases; errors on unknown methods, bad settings, a microstructure
/// without a reference for a planned problem or a reference that cannot answer it.
fn instances(
    base: &Config,
    suite: &Suite,
    file: &SuiteFile,
    context: &Arc<RunContext>,
) -> Result<Vec<Instance>> {
    let what = format!("suite `{}`", file.name);
    let problems = problems_of(&what, &file.problems)?;
    let packing: Vec<Option<u64>> = if file.packing_seeds.is_empty() {
        vec![None]
    } else {
        file.packing_seeds.iter().map(|&s| Some(s)).collect()
    };
    let mut out = Vec::new();
    for micro in &file.microstructures {
        let entries: Vec<&MethodEntry> = file
            .methods
            .iter()
            .filter(|m| micro.methods.is_empty() || micro.methods.contains(&m.id))
            .filter(|m| !micro.exclude.contains(&m.id))
            .collect();
        let reference = micro
            .reference
            .as_ref()
            .or(file.reference.as_ref())
            .ok_or_else(|| {
                Error::invalid(format!(
                    "{what}: microstructure `{}` has no reference",
                    micro.id
                ))
            })?;
        let seeds: Vec<Option<u64>> = if micro.geometry_seeds.is_empty() {
            vec![None]
        } else {
            micro.geometry_seeds.iter().map(|&s| Some(s)).collect()
        };
        for &g in &seeds {
            let mut spec = micro.cell.clone();
            if let Some(g) = g {
                spec.geometry_seed = g;
            }
            let cell = spec.build().map_err(|e| {
                Error::invalid(format!("{what}, microstructure `{}`: {e}", micro.id))
            })?;
            // The methods at the first packing seed; the other seeds add only the methods
            // whose settings depend on the packing.
            let first: Vec<Vec<Box<dyn Method>>> = entries
                .iter()
                .map(|e| build_methods(e, base, suite, packing[0], None, context))
                .collect::<Result<_>>()?;
            if g == seeds[0] {
                check_references(&what, micro, reference, &entries, &first, &problems)?;
            }
            let settings_of = |ms: &[Box<dyn Method>]| -> Vec<serde_json::Value> {
                ms.iter().map(|m| m.settings()).collect()
            };
            let first_settings: Vec<_> = first.iter().map(|ms| settings_of(ms)).collect();
            let mut first = Some(first);
            for (pi, &p) in packing.iter().enumerate() {
                let per_entry: Vec<Vec<Box<dyn Method>>> = match first.take() {
                    Some(f) => f,
                    None => entries
                        .iter()
                        .map(|e| build_methods(e, base, suite, p, None, context))
                        .collect::<Result<_>>()?,
                };
                let mut variants: Vec<Variant> = Vec::new();
                let mut base_list = Vec::new();
                for (ei, methods) in per_entry.into_iter().enumerate() {
                    if pi > 0 && settings_of(&methods) == first_settings[ei] {
                        continue;
                    }
                    base_list.extend(methods);
                    let entry = entries[ei];
                    if entry.ladder_on.is_empty() || entry.ladder_on.contains(&micro.id) {
                        for k in 0..entry.ladder.len() {
                            variants.push((
                                Some((ei, k)),
                                build_methods(entry, base, suite, p, Some(k), context)?,
                            ));
                        }
                    }
                }
                variants.insert(0, (None, base_list));
                for (rung, methods) in variants {
                    if methods.is_empty() {
                        continue;
                    }
                    let rung = rung.map(|(ei, k)| (entries[ei].id.clone(), k));
                    let id = instance_id(
                        &micro.id,
                        g,
                        p,
                        rung.as_ref().map(|(m, k)| (m.as_str(), *k)),
                    );
                    let mut specs = Vec::new();
                    let mut declined = Vec::new();
                    for (index, method) in methods.iter().enumerate() {
                        for problem in &problems {
                            if !method.supports(problem) {
                                continue;
                            }
                            for &c in &file.contrasts {
                                if !method.takes_contrast(problem, c) {
                                    declined.push(Declined {
                                        microstructure: micro.id.clone(),
                                        method: method.id().to_string(),
                                        problem: problem.name().to_string(),
                                        contrast: c,
                                        note: method.declined(problem, c),
                                    });
                                    continue;
                                }
                                let case = base.case_on(&cell, *problem, c)?;
                                specs.push(CaseSpec::new(index, method.as_ref(), case)?);
                            }
                        }
                    }
                    out.push(Instance {
                        id,
                        microstructure: micro.id.clone(),
                        geometry_seed: g,
                        packing_seed: p,
                        rung,
                        cell: cell.clone(),
                        methods,
                        specs,
                        declined,
                    });
                }
            }
        }
    }
    Ok(out)
}

/// Every planned problem of `micro` has a reference among its methods that answers it.
fn check_references(
    what: &str,
    micro: &MicrostructureEntry,
    reference: &ReferenceSpec,
    entries: &[&MethodEntry],
    built: &[Vec<Box<dyn Method>>],
    problems: &[Problem],
) -> Result<()> {
    for problem in problems {
        let planned = built.iter().flatten().any(|m| m.supports(problem));
        if !planned {
            continue;
        }
        let Some(id) = reference.of(*problem) else {
            return Err(Error::invalid(format!(
                "{what}: microstructure `{}` has no reference for the {} problem (e.g. reference = {{ thermal = \"rayleigh\", elastic = \"fem-periodic\" }})",
                micro.id,
                problem.name()
            )));
        };
        let Some(k) = entries.iter().position(|e| e.id == id) else {
            return Err(Error::invalid(format!(
                "{what}: the reference `{id}` of microstructure `{}` is not among its methods",
                micro.id
            )));
        };
        if !built[k].iter().any(|m| m.supports(problem)) {
            return Err(Error::invalid(format!(
                "{what}: the reference `{id}` of microstructure `{}` does not answer the {} problem",
                micro.id,
                problem.name()
            )));
        }
    }
    Ok(())
}

/// Options of `demhom reproduce --suite`.
#[derive(Debug, Clone)]
pub struct SuiteOptions {
    pub out: PathBuf,
    pub quick: bool,
    pub force: bool,
    pub shard: Option<Shard>,
    /// Set by another thread to stop the run before its next instance (the finished
    /// cases stay stored): the run then returns an `interrupted` error.
    pub stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

/// What a suite run did.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct SuiteLog {
    pub instances: usize,
    pub computed: usize,
    pub reused: usize,
    /// `instance/case file` and the error.
    pub failed: Vec<(String, String)>,
    pub seconds: f64,
    /// The band check (`None` for a shard).
    #[serde(skip)]
    pub check: Option<SuiteCheck>,
}

/// Runs the suite (this shard's part of its whole case list), each instance in
/// `out/<instance>/` as a normal run folder; then, when not sharded, writes the suite's
/// tables, figures and `REPORT.md` and checks its bands.
pub fn run_suite(base: &Config, suite: &Suite, options: &SuiteOptions) -> Result<SuiteLog> {
    let started = std::time::Instant::now();
    let file = effective(&suite.file, options.quick);
    let context = RunContext::shared();
    let mut all = instances(base, suite, &file, &context)?;
    let profile = if options.quick { "quick" } else { "full" };
    std::fs::create_dir_all(&options.out).map_err(|e| Error::io(&options.out, e))?;
    // The shard's part of the whole case list: (instance, case) in plan order.
    let mut flat: Vec<(usize, CaseSpec)> = Vec::new();
    for (k, inst) in all.iter().enumerate() {
        for spec in &inst.specs {
            flat.push((k, spec.clone()));
        }
    }
    if let Some(shard) = options.shard {
        flat = flat
            .into_iter()
            .enumerate()
            .filter(|(k, _)| k % shard.count == shard.index - 1)
            .map(|(_, s)| s)
            .collect();
    }
    let mut log = SuiteLog {
        instances: all.len(),
        ..SuiteLog::default()
    };
    for (k, inst) in all.iter_mut().enumerate() {
        let folder = options.out.join(&inst.id);
        std::fs::create_dir_all(&folder).map_err(|e| Error::io(&folder, e))?;
        let info = crate::harness::check::RunInfo {
            profile: profile.to_string(),
            fraction: inst.cell.fraction(),
            contrasts: file.contrasts.clone(),
            poisson: Some((base.matrix.poisson, base.inclusion.poisson)),
            plan: Some(crate::harness::planned_cases(&inst.specs)),
            partial: false,
        };
        write_run_info(&info, &folder)?;
        let stopped = options
            .stop
            .as_ref()
            .is_some_and(|s| s.load(std::sync::atomic::Ordering::SeqCst));
        if stopped {
            return Err(Error::invalid(format!(
                "suite {}: interrupted before instance {} (the finished cases are stored)",
                file.name, inst.id
            )));
        }
        let specs: Vec<CaseSpec> = flat
            .iter()
            .filter(|(i, _)| *i == k)
            .map(|(_, s)| s.clone())
            .collect();
        if specs.is_empty() {
            continue;
        }
        let run = run_cases(&inst.methods, specs, &folder, options.force)?;
        log.computed += run.computed.len();
        log.reused += run.reused.len();
        log.failed.extend(
            run.failed
                .into_iter()
                .map(|(f, e)| (format!("{}/{f}", inst.id), e)),
        );
    }
    log.seconds = started.elapsed().as_secs_f64();
    if options.shard.is_some() {
        return Ok(log);
    }
    write_suite_outputs(&file, &all, profile, options, &mut log)?;
    log.seconds = started.elapsed().as_secs_f64();
    Ok(log)
}

/// A short description of a rung (`fft.resolution=64`), or `base`.
fn rung_label(file: &SuiteFile, method: &str, rung: Option<usize>) -> String {
    let Some(k) = rung else {
        return "base".to_string();
    };
    let Some(table) = file
        .methods
        .iter()
        .find(|m| m.id == method)
        .and_then(|m| m.ladder.get(k))
    else {
        return format!("rung {}", k + 1);
    };
    fn leaves(prefix: &str, table: &toml::Table, out: &mut Vec<String>) {
        for (key, value) in table {
            let name = if prefix.is_empty() {
                key.clone()
            } else {
                format!("{prefix}.{key}")
            };
            match value {
                toml::Value::Table(t) => leaves(&name, t, out),
                other => out.push(format!("{name}={other}")),
            }
        }
    }
    let mut parts = Vec::new();
    leaves("", table, &mut parts);
    parts.join(" ")
}

/// Reads the records of every instance (the planned ones with a matching key), writes
/// each instance's `results.csv`, then the suite's CSV tables, figures, `REPORT.md`
/// and `suite_check.txt`.
fn write_suite_outputs(
    file: &SuiteFile,
    instances: &[Instance],
    profile: &str,
    options: &SuiteOptions,
    log: &mut SuiteLog,
) -> Result<()> {
    let out = &options.out;
    let mut samples = Vec::new();
    let mut missing = Vec::new();
    for inst in instances {
        let folder = out.join(&inst.id);
        let mut records = Vec::new();
        for spec in &inst.specs {
            match store::load_matching(&folder, spec).ok() {
                Some(record) => records.push(record),
                None => {
                    for p in spec.case.problem.properties() {
                        missing.push(format!(
                            "{}/{} {} {} c={}",
                            inst.id,
                            spec.method,
                            spec.case.problem.name(),
                            p.name(),
                            spec.case.contrast
                        ));
                    }
                }
            }
        }
        write_atomic(
            &folder.join("results.csv"),
            crate::report::tables::results_csv(&records).as_bytes(),
        )?;
        let exact: Vec<&str> = inst
            .methods
            .iter()
            .filter(|m| m.is_exact())
            .map(|m| m.id())
            .collect();
        for r in &records {
            for (property, value) in &r.values {
                samples.push(Sample {
                    microstructure: inst.microstructure.clone(),
                    instance: inst.id.clone(),
                    method: r.method.clone(),
                    row: r.row.clone(),
                    rung: inst.rung.as_ref().map(|(_, k)| *k),
                    problem: r.problem.name().to_string(),
                    property: *property,
                    contrast: r.contrast,
                    geometry_seed: inst.geometry_seed,
                    packing_seed: inst.packing_seed,
                    value: *value,
                    error_estimate: aggregate::stated_error_estimate(&r.info, *property),
                    exact: exact.contains(&r.method.as_str()),
                    seconds: r.seconds,
                });
            }
        }
    }
    let reference = |micro: &str, problem: &str| -> Option<String> {
        let m = file.microstructures.iter().find(|m| m.id == micro)?;
        let spec = m.reference.as_ref().or(file.reference.as_ref())?;
        spec.of(Problem::from_name(problem).ok()?)
            .map(str::to_string)
    };
    let entries = aggregate::aggregate(&samples, reference);
    let cost = aggregate::cost_points(&entries, |m, r| rung_label(file, m, r));
    let check = aggregate::check(&entries, &file.bands, profile, &missing);

    // Figures: each microstructure (its first instance's cell), the accuracy-cost plot.
    let mut figures = Vec::new();
    let mut micros = Vec::new();
    for m in &file.microstructures {
        let Some(inst) = instances.iter().find(|i| i.microstructure == m.id) else {
            continue;
        };
        let figure_file = format!("microstructure_{}.png", m.id);
        let seeds = &m.geometry_seeds;
        let title = format!(
            "{}: {}, f = {:.4}{}",
            m.id,
            inst.cell.microstructure.name(),
            inst.cell.fraction(),
            match inst.geometry_seed {
                Some(g) => format!(", geometry seed {g}"),
                None => String::new(),
            }
        );
        figures.push(crate::studies::microstructure::figure(
            &inst.cell.geometry,
            &figure_file,
            &title,
        ));
        micros.push(crate::report::suite::MicrostructureInfo {
            id: m.id.clone(),
            kind: inst.cell.microstructure.name().to_string(),
            lx: inst.cell.lx(),
            ly: inst.cell.ly(),
            fraction: inst.cell.fraction(),
            fibres: inst.cell.geometry.circles().map(|c| c.len()),
            geometry_seeds: seeds.clone(),
            figure: figure_file,
        });
    }
    if let Some(fig) = crate::report::suite::cost_figure(&cost, "accuracy_cost.png") {
        figures.push(fig);
    }
    crate::report::render::render_all(&figures, out)?;
    let declined: Vec<Declined> = instances
        .iter()
        .flat_map(|i| i.declined.iter().cloned())
        .collect();
    let input = crate::report::suite::SuiteReportInput {
        name: &file.name,
        description: &file.description,
        profile,
        contrasts: &file.contrasts,
        packing_seeds: &file.packing_seeds,
        microstructures: &micros,
        entries: &entries,
        cost: &cost,
        check: &check,
        failed: &log.failed,
        instances: instances.len(),
        computed: log.computed,
        reused: log.reused,
        has_cost_figure: !cost.is_empty(),
        rung_label: &|m, r| rung_label(file, m, r),
        declined: &declined,
    };
    write_atomic(
        &out.join("suite_values.csv"),
        crate::report::suite::values_csv(&entries, &|m, r| rung_label(file, m, r)).as_bytes(),
    )?;
    for m in &micros {
        let rows: Vec<_> = entries
            .iter()
            .filter(|e| e.microstructure == m.id)
            .cloned()
            .collect();
        write_atomic(
            &out.join(format!("table_{}.csv", m.id)),
            crate::report::suite::values_csv(&rows, &|m, r| rung_label(file, m, r)).as_bytes(),
        )?;
    }
    write_atomic(
        &out.join("accuracy_cost.csv"),
        crate::report::suite::cost_csv(&cost).as_bytes(),
    )?;
    write_atomic(
        &out.join("REPORT.md"),
        crate::report::suite::render(&input).as_bytes(),
    )?;
    let mut text = String::new();
    for v in &check.violations {
        text.push_str(v);
        text.push('\n');
    }
    text.push_str(&format!(
        "{} values checked against the {} bands of suite {}, {} failing\n",
        check.checked,
        profile,
        file.name,
        check.violations.len()
    ));
    write_atomic(&out.join("suite_check.txt"), text.as_bytes())?;
    let summary =
        serde_json::to_string_pretty(&*log).map_err(|e| Error::numerical(e.to_string()))?;
    write_atomic(&out.join("suite_log.json"), summary.as_bytes())?;
    log.check = Some(check);
    Ok(())
}
