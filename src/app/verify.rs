//! `demhom reproduce --verify`: recomputes the stored records of a run folder (all of
//! them, or the cases of some methods and some studies) with today's code, in a scratch
//! folder that is removed afterwards, and lists every value that differs from the stored
//! one. The run folder is left as it is.

use crate::app::config::Config;
use crate::app::run::{Options, Prepared};
use crate::core::error::{Error, Result};
use crate::harness::run_cases;
use crate::harness::store::{self, Recompute};
use crate::harness::studies::{run_studies, studies_dir, StudyRecord};
use crate::harness::verify::{compare_cases, compare_files, Difference};
use crate::studies::registry::STUDIES;
use crate::studies::{Study, StudyInput};

/// What a verification found.
#[derive(Debug, Default)]
pub struct Verification {
    /// Case records recomputed and compared.
    pub cases: usize,
    /// Study records recomputed and compared.
    pub studies: usize,
    /// Planned cases with no stored record (nothing to verify).
    pub not_stored: Vec<String>,
    /// Stored records that a normal run would not reuse, with the reason (they are
    /// verified all the same).
    pub stale: Vec<(String, &'static str)>,
    /// Cases or studies whose recomputation failed, with the error.
    pub failed: Vec<(String, String)>,
    pub differences: Vec<Difference>,
}

/// Recomputes the stored records of `options.out` and compares them. With neither
/// `options.methods` nor `studies`, every planned case and every stored study; otherwise
/// the cases of those methods and those studies. Values agree to the relative
/// `tolerance` (0: exactly).
pub fn verify(
    config: &Config,
    options: &Options,
    studies: &[String],
    tolerance: f64,
) -> Result<Verification> {
    if !(tolerance >= 0.0 && tolerance.is_finite()) {
        return Err(Error::invalid(format!(
            "--tolerance must be finite and >= 0, got {tolerance}"
        )));
    }
    for name in studies {
        if !STUDIES.iter().any(|s| s.name == name) {
            let known: Vec<&str> = STUDIES.iter().map(|s| s.name).collect();
            return Err(Error::invalid(format!(
                "unknown study '{name}' (known: {})",
                known.join(", ")
            )));
        }
    }
    let everything = options.methods.is_empty() && studies.is_empty();
    let prepared = Prepared::new(config, options.quick, options.extended)?;
    let mut found = Verification::default();
    let specs = if everything || !options.methods.is_empty() {
        prepared.plan(&options.methods)?
    } else {
        Vec::new()
    };
    let Prepared {
        context,
        methods,
        setup,
        ..
    } = prepared;
    let mut stored = Vec::new();
    let mut to_compute = Vec::new();
    for spec in specs {
        match store::load(&options.out, &spec) {
            None => found.not_stored.push(spec.file_name()),
            Some(record) => {
                let stamp = Some((record.key.as_str(), record.code.as_str()));
                if let Some(reason) = Recompute::of(stamp, &spec.key, &spec.code) {
                    found.stale.push((spec.file_name(), reason.reason()));
                }
                stored.push(record);
                to_compute.push(spec);
            }
        }
    }
    let chosen: Vec<Study> = STUDIES
        .iter()
        .filter(|s| everything || studies.iter().any(|n| n == s.name))
        .filter(|s| {
            studies_dir(&options.out)
                .join(format!("{}.json", s.name))
                .is_file()
        })
        .copied()
        .collect();
    for name in studies {
        if !chosen.iter().any(|s| s.name == name) {
            found.not_stored.push(format!("study {name}"));
        }
    }
    if to_compute.is_empty() && chosen.is_empty() {
        return Err(Error::invalid(format!(
            "{}: no stored case or study record to verify",
            options.out.display()
        )));
    }

    let scratch = options.out.join(format!(".verify-{}", std::process::id()));
    let outcome = (|| -> Result<()> {
        let names: Vec<String> = to_compute.iter().map(|s| s.file_name()).collect();
        let log = run_cases(&methods, to_compute, &scratch, true)?;
        found.failed.extend(log.failed);
        for (name, old) in names.iter().zip(&stored) {
            let path = store::cases_dir(&scratch).join(name);
            let Ok(text) = std::fs::read_to_string(&path) else {
                continue;
            };
            let new: store::CaseRecord = serde_json::from_str(&text)
                .map_err(|e| Error::invalid(format!("{}: {e}", path.display())))?;
            found.cases += 1;
            found
                .differences
                .extend(compare_cases(name, old, &new, tolerance));
        }
        if chosen.is_empty() {
            return Ok(());
        }
        // The studies read the stored case records of the run folder, as they did.
        let records = store::load_all(&options.out)?;
        let runs = run_studies(
            &chosen,
            &StudyInput {
                setup: &setup,
                context: &context,
                results: &records,
                quick: options.quick,
                out: &scratch,
            },
            true,
        );
        for run in runs {
            let label = format!("study {}", run.name);
            let path = studies_dir(&options.out).join(format!("{}.json", run.name));
            let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
            let old: StudyRecord = serde_json::from_str(&text)
                .map_err(|e| Error::invalid(format!("{}: {e}", path.display())))?;
            let new = match run.outcome {
                Ok(record) => record,
                Err(e) => {
                    found.failed.push((label, e));
                    continue;
                }
            };
            found.studies += 1;
            for file in &old.output.files {
                if !new.output.files.contains(file) {
                    found.differences.push(Difference {
                        record: label.clone(),
                        what: file.clone(),
                        stored: "written".into(),
                        computed: "not written".into(),
                    });
                    continue;
                }
                found.differences.extend(compare_files(
                    &label,
                    file,
                    &options.out.join(file),
                    &scratch.join(file),
                    tolerance,
                )?);
            }
        }
        Ok(())
    })();
    let _ = std::fs::remove_dir_all(&scratch);
    outcome?;
    Ok(found)
}
