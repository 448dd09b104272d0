//! Study records: one JSON file per study (`<out>/studies/<name>.json`, written
//! atomically) holding its output, a hash of the settings it depends on, the fingerprint
//! of its code and a hash of the case records it may read. A study whose record matches
//! on all three and whose files are all present is reused, not run again.

use std::path::{Path, PathBuf};
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::core::error::{Error, Result};
use crate::core::results::CaseRecord;
use crate::harness::store::Recompute;
use crate::studies::{Study, StudyInput, StudyOutput};

/// A finished study as stored on disk.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyRecord {
    pub name: String,
    /// Hash of (name, settings).
    pub key: String,
    /// Fingerprint of the study's code (`core::code`).
    #[serde(default)]
    pub code: String,
    /// Hash of the identities (key and code) of the case records the study may read.
    #[serde(default)]
    pub inputs: String,
    /// Wall-clock time of the study's computation (s).
    pub seconds: f64,
    pub output: StudyOutput,
}

/// What became of one study in a run.
#[derive(Debug, Clone)]
pub struct StudyRun {
    pub name: String,
    /// The record (computed now or reused), or the error of the computation.
    pub outcome: std::result::Result<StudyRecord, String>,
    /// True when computed by this run, false when its record was reused.
    pub computed: bool,
    /// Why it was computed (`new`, `settings changed`, `code changed`, `inputs changed`,
    /// `forced`); `None` when reused.
    pub reason: Option<&'static str>,
}

/// What identifies the record a study would write: the hash of its settings, the
/// fingerprint of its code and the hash of the case records it may read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StudyStamp {
    pub key: String,
    pub code: String,
    pub inputs: String,
}

fn short_hash(text: &str) -> String {
    let digest = Sha256::digest(text.as_bytes());
    digest.iter().take(12).map(|b| format!("{b:02x}")).collect()
}

/// The folder of study records under an output folder.
pub fn studies_dir(out: &Path) -> PathBuf {
    out.join("studies")
}

/// The key of `study` for `setup` in the profile `quick`.
pub fn study_key(study: &Study, input: &StudyInput<'_>) -> Result<String> {
    let payload = serde_json::json!({
        "study": study.name,
        "settings": (study.settings)(input.setup, input.quick),
    });
    let text = serde_json::to_string(&payload)
        .map_err(|e| Error::numerical(format!("hashing a study: {e}")))?;
    Ok(short_hash(&text))
}

/// The case records of `records` that `study` may read (those of its `reads` methods).
pub fn readable(study: &Study, records: &[CaseRecord]) -> Vec<CaseRecord> {
    records
        .iter()
        .filter(|r| study.reads.contains(&r.method.as_str()))
        .cloned()
        .collect()
}

/// The stamp of `study` on `input`, whose records are already those it may read.
pub fn study_stamp(study: &Study, input: &StudyInput<'_>) -> Result<StudyStamp> {
    let mut identities: Vec<String> = input
        .results
        .iter()
        .map(|r| {
            format!(
                "{} {} {} {} {}",
                r.method,
                r.problem.name(),
                r.contrast,
                r.key,
                r.code
            )
        })
        .collect();
    identities.sort();
    Ok(StudyStamp {
        key: study_key(study, input)?,
        code: crate::core::code::of(study.source)?,
        inputs: short_hash(&identities.join("\n")),
    })
}

/// The stored record of the study `name` if it parses and its files exist.
fn load(out: &Path, name: &str) -> Option<StudyRecord> {
    let text = std::fs::read_to_string(studies_dir(out).join(format!("{name}.json"))).ok()?;
    let record: StudyRecord = serde_json::from_str(&text).ok()?;
    let complete = record.output.files.iter().all(|f| out.join(f).is_file());
    complete.then_some(record)
}

/// Why the stored `record` (if any) cannot stand for a study with `stamp`; `None` when
/// it can.
fn recompute_reason(record: Option<&StudyRecord>, stamp: &StudyStamp) -> Option<&'static str> {
    let stored = record.map(|r| (r.key.as_str(), r.code.as_str()));
    if let Some(reason) = Recompute::of(stored, &stamp.key, &stamp.code) {
        return Some(reason.reason());
    }
    match record {
        Some(r) if r.inputs != stamp.inputs => Some("inputs changed"),
        _ => None,
    }
}

fn save(out: &Path, record: &StudyRecord) -> Result<()> {
    let text = serde_json::to_string(record)
        .map_err(|e| Error::numerical(format!("serializing a study: {e}")))?;
    crate::core::io::write_atomic(
        &studies_dir(out).join(format!("{}.json", record.name)),
        text.as_bytes(),
    )
}

/// Runs `studies` (in parallel) on `input`, reusing every record whose stamp matches
/// unless `force`, and stores each new record. Each study sees only the case records of
/// the methods it reads. Results are in the order of `studies`.
pub fn run_studies(studies: &[Study], input: &StudyInput<'_>, force: bool) -> Vec<StudyRun> {
    if let Err(e) = std::fs::create_dir_all(studies_dir(input.out)) {
        let message = Error::io(studies_dir(input.out), e).to_string();
        return studies
            .iter()
            .map(|s| StudyRun {
                name: s.name.to_string(),
                outcome: Err(message.clone()),
                computed: false,
                reason: None,
            })
            .collect();
    }
    studies
        .par_iter()
        .map(|study| {
            let name = study.name.to_string();
            let records = readable(study, input.results);
            let input = StudyInput {
                results: &records,
                ..*input
            };
            let stamp = match study_stamp(study, &input) {
                Ok(stamp) => stamp,
                Err(e) => {
                    return StudyRun {
                        name,
                        outcome: Err(e.to_string()),
                        computed: false,
                        reason: None,
                    }
                }
            };
            let reason = match force {
                true => Some(Recompute::Forced.reason()),
                false => {
                    let record = load(input.out, study.name);
                    match recompute_reason(record.as_ref(), &stamp) {
                        None => {
                            return StudyRun {
                                name,
                                outcome: record.ok_or_else(|| "no record".to_string()),
                                computed: false,
                                reason: None,
                            }
                        }
                        reason => reason,
                    }
                }
            };
            if reason != Some(Recompute::New.reason()) && reason != Some(Recompute::Forced.reason())
            {
                eprintln!("recomputing study {name}: {}", reason.unwrap_or_default());
            }
            let started = Instant::now();
            let outcome = (study.run)(&input).and_then(|output| {
                let record = StudyRecord {
                    name: name.clone(),
                    key: stamp.key,
                    code: stamp.code,
                    inputs: stamp.inputs,
                    seconds: started.elapsed().as_secs_f64(),
                    output,
                };
                save(input.out, &record)?;
                Ok(record)
            });
            StudyRun {
                name,
                outcome: outcome.map_err(|e| e.to_string()),
                computed: true,
                reason,
            }
        })
        .collect()
}
