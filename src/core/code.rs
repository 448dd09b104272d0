//! Code fingerprints: which code computed a stored record.
//!
//! The build script (`build.rs`) hashes, for every source file of the library, the
//! sources of its component (a stage's folder, or one file elsewhere) and of every
//! component it reaches through its imports, with the locked versions of the
//! dependencies; whole-line comments and test modules are left out, so a comment or a
//! test changes no fingerprint. A case record carries the fingerprint of the file that
//! implements its method ([`crate::core::method::Method::code`]), a study record the
//! fingerprint of the study's file, and a record is reused only by the code that
//! computed it:
//!
//! - a change to a stage recomputes the cases of the methods that reach it, and only
//!   those (the FFT does not reach the packing, the thermal DEM not the beam lattice);
//! - a change to one study recomputes that study (a study reaches no other study: their
//!   list lives apart, in `studies::registry`);
//! - a study reaches the stages it calls and the settings of every stage (the run's
//!   `Setup` holds them all), so a change to a stage's code recomputes the studies that
//!   call it, and a change to a stage's settings (its `config.rs`, a component of its
//!   own that imports only the core) recomputes every study. A method called on a
//!   settings value runs no stage code unseen: the settings' inherent impls live in
//!   their file (a test checks it);
//! - a change to the harness, the report or the command line (which no method or study
//!   reaches) recomputes nothing.
//!
//! Why a build script rather than a version number per method: a hash cannot be forgotten,
//! and it changes exactly when the code a record depends on changes.

use crate::core::error::{Error, Result};

include!(concat!(env!("OUT_DIR"), "/code_fingerprints.rs"));

/// The fingerprint (16 hex digits) of the code that `source_file` reaches; `source_file`
/// as `file!()` gives it (`src/stages/fft/mod.rs`, or a path ending in it).
pub fn fingerprint(source_file: &str) -> Result<&'static str> {
    let normalized = source_file.replace('\\', "/");
    let relative = match normalized.rfind("src/") {
        Some(at) if normalized[..at].is_empty() || normalized[..at].ends_with('/') => {
            &normalized[at..]
        }
        _ => normalized.as_str(),
    };
    FINGERPRINTS
        .binary_search_by(|(file, _)| (*file).cmp(relative))
        .map(|k| FINGERPRINTS[k].1)
        .map_err(|_| {
            Error::numerical(format!(
                "no code fingerprint for `{source_file}`: not a source file of the library"
            ))
        })
}

/// The fingerprint of the code `source_file` reaches, owned (what `Method::code` returns).
pub fn of(source_file: &str) -> Result<String> {
    fingerprint(source_file).map(str::to_string)
}

/// The components (stage folders, other files) whose sources make the fingerprint of
/// `source_file`'s component.
pub fn reaches(source_file: &str) -> Vec<&'static str> {
    let component =
        if source_file.starts_with("src/stages/") && !source_file.ends_with("/config.rs") {
            source_file
                .rsplit_once('/')
                .map_or(source_file, |(dir, _)| dir)
        } else {
            source_file
        };
    REACHES
        .iter()
        .find(|(c, _)| *c == component)
        .map(|(_, r)| r.to_vec())
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_source_file_has_one_fingerprint_and_the_table_is_sorted() {
        assert!(FINGERPRINTS.windows(2).all(|w| w[0].0 < w[1].0));
        assert!(FINGERPRINTS.iter().all(|(_, f)| f.len() == 16));
        assert!(fingerprint(file!()).is_ok());
        assert!(fingerprint("src/no/such/file.rs").is_err());
    }

    #[test]
    fn the_files_of_a_stage_share_a_fingerprint_and_stages_differ() {
        let fft = fingerprint("src/stages/fft/mod.rs").unwrap();
        assert_eq!(fingerprint("src/stages/fft/solver.rs").unwrap(), fft);
        assert_ne!(fingerprint("src/stages/fem/mod.rs").unwrap(), fft);
    }

    #[test]
    fn a_stage_reaches_no_later_layer_and_the_thermal_dem_not_the_lattice() {
        for stage in [
            "src/stages/fft/mod.rs",
            "src/stages/dem/thermal/mod.rs",
            "src/stages/fem/mod.rs",
        ] {
            let reached = reaches(stage);
            assert!(
                reached.iter().any(|c| c.starts_with("src/core/")),
                "{stage}: {reached:?}"
            );
            for later in ["src/studies", "src/harness", "src/report", "src/app"] {
                assert!(
                    !reached.iter().any(|c| c.starts_with(later)),
                    "{stage} reaches {later}: {reached:?}"
                );
            }
        }
        let thermal = reaches("src/stages/dem/thermal/mod.rs");
        assert!(
            thermal.contains(&"src/stages/packing") && thermal.contains(&"src/stages/tessellation")
        );
        assert!(!thermal.contains(&"src/stages/dem/elastic"), "{thermal:?}");
        assert!(!reaches("src/stages/fft/mod.rs").contains(&"src/stages/packing"));
    }

    #[test]
    fn a_study_reaches_no_other_study_and_nothing_above_the_studies() {
        let studies = [
            "packing",
            "tessellation",
            "fem",
            "fft",
            "dem_thermal",
            "dem_elastic",
            "dem_periodic",
            "dem_seeds",
            "dem_ligaments",
        ];
        for study in studies {
            let file = format!("src/studies/{study}.rs");
            let reached = reaches(&file);
            assert!(reached.contains(&file.as_str()), "{file}: {reached:?}");
            // Another study only through an import of the study's own file (the DEM
            // seed study uses the periodic study's packings), never through the list.
            let source =
                std::fs::read_to_string(format!("{}/{file}", env!("CARGO_MANIFEST_DIR"))).unwrap();
            for other in studies.iter().filter(|s| **s != study) {
                let other_file = format!("src/studies/{other}.rs");
                if reached.contains(&other_file.as_str()) {
                    assert!(
                        source.contains(&format!("super::{other}")),
                        "{file} reaches {other_file} without importing it"
                    );
                }
            }
            assert!(!reached.contains(&"src/studies/registry.rs"), "{file}");
            for later in ["src/harness", "src/report", "src/app"] {
                assert!(
                    !reached.iter().any(|c| c.starts_with(later)),
                    "{file} reaches {later}: {reached:?}"
                );
            }
        }
        // So the studies' fingerprints differ from one another.
        let fft = fingerprint("src/studies/fft.rs").unwrap();
        assert_ne!(fingerprint("src/studies/fem.rs").unwrap(), fft);
    }

    /// The settings files of the stages (`config.rs`, their own components).
    const SETTINGS: [&str; 6] = [
        "src/stages/packing/config.rs",
        "src/stages/fft/config.rs",
        "src/stages/fem/config.rs",
        "src/stages/dem/config.rs",
        "src/stages/dem/thermal/config.rs",
        "src/stages/dem/elastic/config.rs",
    ];

    #[test]
    fn a_stages_settings_reach_only_the_core_and_other_settings() {
        for file in SETTINGS {
            let reached = reaches(file);
            assert!(reached.contains(&file), "{file}: {reached:?}");
            for c in &reached {
                assert!(
                    c.starts_with("src/core/") || c.ends_with("/config.rs"),
                    "{file} reaches {c}"
                );
            }
            // The stage reaches its settings, so a change to them recomputes the stage.
            let stage = format!("{}/mod.rs", file.trim_end_matches("/config.rs"));
            assert!(reaches(&stage).contains(&file), "{stage}");
        }
    }

    /// A method called on a settings value must not run a stage's code unseen: every
    /// inherent `impl` of a type the settings files declare lives in that file.
    #[test]
    fn the_settings_types_have_their_inherent_impls_in_their_own_file() {
        let root = env!("CARGO_MANIFEST_DIR");
        let mut files = Vec::new();
        let mut stack = vec![std::path::PathBuf::from(root).join("src")];
        while let Some(dir) = stack.pop() {
            for entry in std::fs::read_dir(dir).unwrap().flatten() {
                let path = entry.path();
                if path.is_dir() {
                    stack.push(path);
                } else if path.extension().is_some_and(|e| e == "rs") {
                    files.push(path);
                }
            }
        }
        let mut checked = 0;
        for settings in SETTINGS {
            let text = std::fs::read_to_string(format!("{root}/{settings}")).unwrap();
            let names: Vec<&str> = text
                .lines()
                .filter_map(|l| {
                    l.strip_prefix("pub struct ")
                        .or_else(|| l.strip_prefix("pub enum "))
                })
                .map(|rest| rest.split([' ', '{', '<', '(']).next().unwrap())
                .collect();
            for file in &files {
                if file.ends_with(settings) {
                    continue;
                }
                let other = std::fs::read_to_string(file).unwrap();
                for name in &names {
                    assert!(
                        !other.contains(&format!("impl {name} {{")),
                        "{} has an inherent impl of {name}, declared in {settings}",
                        file.display()
                    );
                    checked += 1;
                }
            }
        }
        assert!(checked > 100, "{checked}");
    }

    #[test]
    fn a_study_reaches_only_the_stages_it_calls() {
        let stages = |file: &str| -> Vec<&'static str> {
            reaches(file)
                .into_iter()
                .filter(|c| c.starts_with("src/stages/") && !c.ends_with("/config.rs"))
                .collect()
        };
        assert_eq!(
            stages("src/studies/packing.rs"),
            ["src/stages/packing", "src/stages/tessellation"]
        );
        assert_eq!(
            stages("src/studies/fft.rs"),
            ["src/stages/analytic", "src/stages/fft"]
        );
        let fem = stages("src/studies/fem.rs");
        assert!(
            fem.contains(&"src/stages/fem") && !fem.contains(&"src/stages/fft"),
            "{fem:?}"
        );
        assert!(
            !fem.iter().any(|c| c.starts_with("src/stages/dem")),
            "{fem:?}"
        );
        let thermal = stages("src/studies/dem_thermal.rs");
        assert!(thermal.contains(&"src/stages/dem/thermal"), "{thermal:?}");
        assert!(
            !thermal.contains(&"src/stages/fft") && !thermal.contains(&"src/stages/dem/elastic"),
            "{thermal:?}"
        );
        // The studies that judge the DEM against the FE reach both.
        let seeds = stages("src/studies/dem_seeds.rs");
        assert!(seeds.contains(&"src/stages/fem") && seeds.contains(&"src/stages/dem/elastic"));
        assert!(!seeds.contains(&"src/stages/fft"), "{seeds:?}");
    }
}
