//! Study records: one JSON file per study (`<out>/studies/<name>.json`, written
//! atomically) holding its output and a hash of the settings it depends on. A study whose
//! record has the same key and whose files are all present is reused, not run again.

use std::path::{Path, PathBuf};
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::core::error::{Error, Result};
use crate::studies::{Study, StudyInput, StudyOutput};

/// A finished study as stored on disk.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyRecord {
    pub name: String,
    /// Hash of (name, settings).
    pub key: String,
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
    let digest = Sha256::digest(text.as_bytes());
    Ok(digest.iter().take(12).map(|b| format!("{b:02x}")).collect())
}

/// The stored record of the study `name` if it parses, has `key` and its files exist.
fn load_matching(out: &Path, name: &str, key: &str) -> Option<StudyRecord> {
    let text = std::fs::read_to_string(studies_dir(out).join(format!("{name}.json"))).ok()?;
    let record: StudyRecord = serde_json::from_str(&text).ok()?;
    let complete = record.output.files.iter().all(|f| out.join(f).is_file());
    (record.key == key && complete).then_some(record)
}

fn save(out: &Path, record: &StudyRecord) -> Result<()> {
    let text = serde_json::to_string(record)
        .map_err(|e| Error::numerical(format!("serializing a study: {e}")))?;
    crate::core::io::write_atomic(
        &studies_dir(out).join(format!("{}.json", record.name)),
        text.as_bytes(),
    )
}

/// Runs `studies` (in parallel) on `input`, reusing every record whose key matches unless
/// `force`, and stores each new record. Results are in the order of `studies`.
pub fn run_studies(studies: &[Study], input: &StudyInput<'_>, force: bool) -> Vec<StudyRun> {
    if let Err(e) = std::fs::create_dir_all(studies_dir(input.out)) {
        let message = Error::io(studies_dir(input.out), e).to_string();
        return studies
            .iter()
            .map(|s| StudyRun {
                name: s.name.to_string(),
                outcome: Err(message.clone()),
                computed: false,
            })
            .collect();
    }
    studies
        .par_iter()
        .map(|study| {
            let name = study.name.to_string();
            let key = match study_key(study, input) {
                Ok(key) => key,
                Err(e) => {
                    return StudyRun {
                        name,
                        outcome: Err(e.to_string()),
                        computed: false,
                    }
                }
            };
            if !force {
                if let Some(record) = load_matching(input.out, study.name, &key) {
                    return StudyRun {
                        name,
                        outcome: Ok(record),
                        computed: false,
                    };
                }
            }
            let started = Instant::now();
            let outcome = (study.run)(input).and_then(|output| {
                let record = StudyRecord {
                    name: name.clone(),
                    key,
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
            }
        })
        .collect()
}
