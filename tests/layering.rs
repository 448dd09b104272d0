//! The crate's layers depend only downward: core <- stages <- studies <- harness <-
//! report <- app. This test reads the sources and fails when a module imports a layer
//! above its own (which is also how an import circle between layers would start), when
//! a stage names the aggregate configuration, the command-line crate or the plotting crate,
//! or when any layer but the report names the plotting crate.

use std::path::{Path, PathBuf};

/// The layers, lowest first.
const LAYERS: [&str; 6] = ["core", "stages", "studies", "harness", "report", "app"];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The source text without comments (line comments and doc comments), so that prose may
/// name other layers.
fn code_of(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .map(|l| match l.find("//") {
            Some(k) => &l[..k],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn layer_files(layer: &str) -> Vec<PathBuf> {
    let mut files = Vec::new();
    rust_files(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("src")
            .join(layer),
        &mut files,
    );
    assert!(!files.is_empty(), "layer {layer} has no source");
    files
}

/// True when `code` contains `word` not preceded or followed by an identifier character.
fn names(code: &str, word: &str) -> bool {
    let ident = |c: char| c.is_alphanumeric() || c == '_';
    code.match_indices(word).any(|(k, _)| {
        let before = code[..k].chars().next_back();
        let after = code[k + word.len()..].chars().next();
        !before.is_some_and(ident) && !after.is_some_and(ident)
    })
}

#[test]
fn every_layer_imports_only_layers_below_it() {
    let mut wrong = Vec::new();
    for (level, layer) in LAYERS.iter().enumerate() {
        for file in layer_files(layer) {
            let code = code_of(&file);
            for above in &LAYERS[level + 1..] {
                if code.contains(&format!("crate::{above}::")) {
                    wrong.push(format!("{} imports crate::{above}", file.display()));
                }
            }
        }
    }
    assert!(wrong.is_empty(), "upward imports:\n{}", wrong.join("\n"));
}

#[test]
fn stages_name_no_aggregate_config_no_clap_no_plotters() {
    let mut wrong = Vec::new();
    for file in layer_files("stages") {
        let code = code_of(&file);
        for word in ["Config", "clap", "plotters"] {
            if names(&code, word) {
                wrong.push(format!("{} names {word}", file.display()));
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

/// The command-line crate belongs to the application: no layer below it names `clap`.
#[test]
fn only_the_application_parses_the_command_line() {
    let mut wrong = Vec::new();
    for layer in ["core", "stages", "studies", "harness", "report"] {
        for file in layer_files(layer) {
            if names(&code_of(&file), "clap") {
                wrong.push(format!("{} names clap", file.display()));
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

/// Only the report draws: no layer below it names the plotting crate, so a study or a
/// stage can compute a figure's data but never render it.
#[test]
fn only_the_report_draws() {
    let mut wrong = Vec::new();
    for layer in ["core", "stages", "studies", "harness", "app"] {
        for file in layer_files(layer) {
            if names(&code_of(&file), "plotters") {
                wrong.push(format!("{} names plotters", file.display()));
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn the_check_itself_can_fail() {
    // The word matcher finds a whole word and ignores longer identifiers.
    assert!(names("use crate::app::config::Config;", "Config"));
    assert!(!names("pub config: FftConfig,", "Config"));
    assert!(names("#[derive(clap::Args)]", "clap"));
    assert!(!names("let clapped = 1;", "clap"));
}
