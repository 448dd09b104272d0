//! Code fingerprints: which code computed a stored record.
//!
//! The build script (`build.rs`) hashes, for every source file of the library, the
//! sources of its component (a stage's folder, or one file elsewhere) and of every
//! component it reaches through its imports, with the locked dependency versions; whole-
//! line comments and test modules are left out. A method's records carry the fingerprint
//! of the file that implements it ([`crate::core::method::Method::source_file`]), a
//! study's the fingerprint of its file, so a record is reused only by the code that
//! computed it: a change to a stage recomputes the records of the methods and studies
//! that reach it and no others, and a change to the report or the command line (which no
//! method or study reaches) recomputes nothing.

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
    let component = if source_file.starts_with("src/stages/") {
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
}
