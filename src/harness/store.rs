//! Case records: one JSON file per finished case, written atomically, keyed by a hash of
//! the case's full configuration and stamped with the fingerprint of the code that
//! computed it, so that a rerun skips exactly the cases whose settings and code are
//! unchanged.

use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use crate::core::case::{Case, Effective};
use crate::core::error::{Error, Result};
use crate::core::method::Method;

/// One planned case of a sweep.
#[derive(Debug, Clone)]
pub struct CaseSpec {
    /// Index of the method in the registry.
    pub method_index: usize,
    pub method: &'static str,
    pub row: &'static str,
    pub case: Case,
    /// Hash of (method id, method settings, case).
    pub key: String,
    /// Fingerprint of the method's code ([`Method::code`]).
    pub code: String,
}

impl CaseSpec {
    /// Plans `case` for `method`, hashing everything that determines the answer.
    pub fn new(method_index: usize, method: &dyn Method, case: Case) -> Result<CaseSpec> {
        let payload = serde_json::json!({
            "method": method.id(),
            "settings": method.settings(),
            "case": case,
        });
        let text = serde_json::to_string(&payload)
            .map_err(|e| Error::numerical(format!("hashing a case: {e}")))?;
        let digest = Sha256::digest(text.as_bytes());
        let key = digest.iter().take(12).map(|b| format!("{b:02x}")).collect();
        Ok(CaseSpec {
            method_index,
            method: method.id(),
            row: method.row(),
            case,
            key,
            code: method.code()?,
        })
    }

    /// File name of the record: `<method>__<problem>__c<contrast>.json`.
    pub fn file_name(&self) -> String {
        format!(
            "{}__{}__c{}.json",
            self.method,
            self.case.problem.name(),
            self.case.contrast
        )
    }
}

pub use crate::core::results::CaseRecord;

impl CaseRecord {
    /// The record of `spec` answered by `effective` in `seconds`.
    pub fn new(spec: &CaseSpec, effective: Effective, seconds: f64) -> CaseRecord {
        CaseRecord {
            method: spec.method.to_string(),
            row: spec.row.to_string(),
            problem: spec.case.problem,
            contrast: spec.case.contrast,
            key: spec.key.clone(),
            code: spec.code.clone(),
            values: effective.values,
            tensor: effective.tensor,
            info: effective.info,
            seconds,
        }
    }
}

/// The folder of case records under an output folder.
pub fn cases_dir(out: &Path) -> PathBuf {
    out.join("cases")
}

/// Writes `record` atomically as `<out>/cases/<file>`.
pub fn save(out: &Path, spec: &CaseSpec, record: &CaseRecord) -> Result<()> {
    let text = serde_json::to_string_pretty(record)
        .map_err(|e| Error::numerical(format!("serializing a case: {e}")))?;
    crate::core::io::write_atomic(&cases_dir(out).join(spec.file_name()), text.as_bytes())
}

/// Why a planned case is computed rather than taken from its stored record.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Recompute {
    /// No record (or one that does not parse).
    New,
    /// The record answers other settings or another case.
    SettingsChanged,
    /// The record was computed by other code.
    CodeChanged,
    /// The run was asked to recompute everything (`--force`).
    Forced,
}

impl Recompute {
    /// The reason in a few words, as the run log gives it.
    pub fn reason(self) -> &'static str {
        match self {
            Recompute::New => "new",
            Recompute::SettingsChanged => "settings changed",
            Recompute::CodeChanged => "code changed",
            Recompute::Forced => "forced",
        }
    }

    /// What a stored `key` and `code` (if any) say of the planned `key` and `code`:
    /// `None` when the record is valid.
    pub fn of(stored: Option<(&str, &str)>, key: &str, code: &str) -> Option<Recompute> {
        match stored {
            None => Some(Recompute::New),
            Some((k, _)) if k != key => Some(Recompute::SettingsChanged),
            Some((_, c)) if c != code => Some(Recompute::CodeChanged),
            Some(_) => None,
        }
    }
}

/// The stored record of `spec` (if it exists and parses), whatever its key.
pub fn load(out: &Path, spec: &CaseSpec) -> Option<CaseRecord> {
    let text = std::fs::read_to_string(cases_dir(out).join(spec.file_name())).ok()?;
    serde_json::from_str(&text).ok()
}

/// The stored record of `spec` if it was computed for the same settings by the same
/// code; otherwise why it must be computed.
pub fn load_matching(out: &Path, spec: &CaseSpec) -> std::result::Result<CaseRecord, Recompute> {
    let record = load(out, spec);
    let stored = record.as_ref().map(|r| (r.key.as_str(), r.code.as_str()));
    match Recompute::of(stored, &spec.key, &spec.code) {
        None => record.ok_or(Recompute::New),
        Some(reason) => Err(reason),
    }
}

/// Every record in `<dir>/cases` (files that do not parse are reported as errors).
pub fn load_all(dir: &Path) -> Result<Vec<CaseRecord>> {
    let folder = cases_dir(dir);
    let entries = std::fs::read_dir(&folder).map_err(|e| Error::io(&folder, e))?;
    let mut paths: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension().is_some_and(|x| x == "json")
                && !p
                    .file_name()
                    .is_some_and(|n| n.to_string_lossy().starts_with('.'))
        })
        .collect();
    paths.sort();
    paths
        .iter()
        .map(|p| {
            let text = std::fs::read_to_string(p).map_err(|e| Error::io(p, e))?;
            serde_json::from_str(&text)
                .map_err(|e| Error::invalid(format!("{}: corrupt case record: {e}", p.display())))
        })
        .collect()
}

/// Removes the temporary files a killed run may have left in `<out>/cases` (hidden
/// `.*.tmp` files: a record is only ever visible under its final name once complete).
pub fn remove_stale_temporaries(out: &Path) {
    let Ok(entries) = std::fs::read_dir(cases_dir(out)) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().to_string();
        if name.starts_with('.') && (name.ends_with(".tmp") || name.ends_with(".tmp.png")) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}
