//! Code fingerprints of the library's components, compiled into the binary.
//!
//! A stored case or study record is valid only for the code that computed it, so its key
//! holds the fingerprint of that code. This script hashes, for every source file, the
//! sources of its component and of every component it reaches through its imports, plus
//! the locked versions of the dependencies. The table it writes
//! (`$OUT_DIR/code_fingerprints.rs`) is read by `core::code`.
//!
//! - A component is a folder of files under `src/stages/` (a stage's files call each
//!   other and extend each other's types, so they are hashed together), and a single file
//!   everywhere else (`core`, `studies`, `harness`, `report`, `app`). A stage's settings
//!   (`config.rs`: the configuration section, its choices and checks, importing only the
//!   core) are a component of their own, so that code holding a stage's settings without
//!   calling the stage (the studies' shared setup) does not reach the stage's code.
//! - A file reaches the components of the modules its code names: paths from `crate::`,
//!   `super::` and `self::`, the names a `use` brings in, and the modules it declares,
//!   by the longest prefix of the path that is a source file. Whole-line comments and the
//!   test modules (`#[cfg(test)] mod tests`, inline or a `tests.rs` file) are left out of
//!   both the scan and the hash, so that comments and tests recompute nothing.
//! - Since layers depend only downward, the fingerprint of a stage never holds the
//!   report's or the command line's code.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

fn main() {
    println!("cargo:rerun-if-changed=src");
    println!("cargo:rerun-if-changed=Cargo.lock");
    println!("cargo:rerun-if-changed=build.rs");
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets it"));
    let mut files = Vec::new();
    collect_sources(&root.join("src"), &root, &mut files);
    files.sort();

    let mut sources: BTreeMap<String, Source> = BTreeMap::new();
    for rel in &files {
        let text = fs::read_to_string(root.join(rel)).expect("a readable source file");
        sources.insert(rel.clone(), Source::parse(rel, &text));
    }
    let test_files: BTreeSet<String> = sources
        .values()
        .flat_map(|s| s.test_children.iter().cloned())
        .collect();

    let component_of = |file: &str| -> String {
        let path = Path::new(file);
        if file.starts_with("src/stages/") && !file.ends_with("/config.rs") {
            path.parent()
                .expect("a folder")
                .to_string_lossy()
                .into_owned()
        } else {
            file.to_string()
        }
    };
    let mut members: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for file in sources.keys().filter(|f| !test_files.contains(*f)) {
        members
            .entry(component_of(file))
            .or_default()
            .push(file.clone());
    }
    let mut edges: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (file, source) in sources.iter().filter(|(f, _)| !test_files.contains(*f)) {
        let from = component_of(file);
        for module in &source.references {
            if let Some(target) = resolve(module, &sources) {
                if !test_files.contains(&target) {
                    edges
                        .entry(from.clone())
                        .or_default()
                        .insert(component_of(&target));
                }
            }
        }
    }

    let dependencies = locked_dependencies(&root.join("Cargo.lock"));
    let mut table = String::from(
        "/// (source file, fingerprint of the code it reaches), sorted by file.\n\
         pub static FINGERPRINTS: &[(&str, &str)] = &[\n",
    );
    let mut fingerprints: BTreeMap<String, String> = BTreeMap::new();
    let mut reach_table = String::from(
        "/// (component, the components its fingerprint holds), sorted by component.\n\
         pub static REACHES: &[(&str, &[&str])] = &[\n",
    );
    for component in members.keys() {
        let mut reached = BTreeSet::new();
        let mut stack = vec![component.clone()];
        while let Some(c) = stack.pop() {
            if reached.insert(c.clone()) {
                stack.extend(edges.get(&c).into_iter().flatten().cloned());
            }
        }
        let mut hasher = Sha256::new();
        hasher.update(dependencies.as_bytes());
        for c in &reached {
            for file in members.get(c).into_iter().flatten() {
                hasher.update(file.as_bytes());
                hasher.update([0]);
                hasher.update(sources[file].normalized.as_bytes());
                hasher.update([0]);
            }
        }
        let digest = hasher.finalize();
        let hex: String = digest.iter().take(8).map(|b| format!("{b:02x}")).collect();
        fingerprints.insert(component.clone(), hex);
        let reached_list: Vec<&String> = reached.iter().collect();
        reach_table.push_str(&format!("    ({component:?}, &{reached_list:?}),\n"));
    }
    reach_table.push_str("];\n");
    let fingerprints = &fingerprints;
    let by_file: BTreeMap<&String, &String> = members
        .iter()
        .flat_map(|(component, files)| files.iter().map(move |f| (f, &fingerprints[component])))
        .collect();
    for (file, fingerprint) in by_file {
        table.push_str(&format!("    ({file:?}, {fingerprint:?}),\n"));
    }
    table.push_str("];\n");
    table.push_str(&reach_table);
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets it"));
    fs::write(out.join("code_fingerprints.rs"), table).expect("a writable OUT_DIR");
}

/// Every `.rs` file under `dir`, as a path relative to `root` with `/` separators.
fn collect_sources(dir: &Path, root: &Path, out: &mut Vec<String>) {
    let Ok(entries) = fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            collect_sources(&path, root, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            let rel = path.strip_prefix(root).expect("under the root");
            out.push(rel.to_string_lossy().replace('\\', "/"));
        }
    }
}

/// One source file: its code without whole-line comments and test modules, and the module
/// paths (from the crate root) its code names.
struct Source {
    normalized: String,
    references: BTreeSet<Vec<String>>,
    /// Files of the test modules it declares (`#[cfg(test)] mod name;`).
    test_children: Vec<String>,
}

impl Source {
    fn parse(rel: &str, text: &str) -> Source {
        let module = module_path(rel);
        let code = strip_tests(&strip_comment_lines(text));
        let (declared, test_declared) = declared_modules(text);
        let dir = child_dir(rel);
        let test_children = test_declared
            .iter()
            .flat_map(|m| [format!("{dir}/{m}.rs"), format!("{dir}/{m}/mod.rs")])
            .collect();
        let tokens = tokenize(&code);
        let mut aliases: BTreeMap<String, Vec<String>> = BTreeMap::new();
        let mut references = BTreeSet::new();
        // `use` trees first: each leaf is a reference and its last name an alias.
        let mut k = 0;
        while k < tokens.len() {
            if tokens[k] == "use" {
                let mut leaves = Vec::new();
                let end = use_tree(&tokens, k + 1, Vec::new(), &mut leaves);
                for (path, alias) in leaves {
                    if let Some(absolute) = absolute(&path, &module, &declared, &aliases) {
                        if let Some(alias) = alias {
                            aliases.insert(alias, absolute.clone());
                        }
                        references.insert(absolute);
                    }
                }
                k = end;
            } else {
                k += 1;
            }
        }
        // Every other path `a::b::c` whose head is known.
        let mut k = 0;
        while k < tokens.len() {
            if is_ident(&tokens[k]) && tokens.get(k + 1).is_some_and(|t| t == "::") {
                let mut path = vec![tokens[k].clone()];
                let mut j = k + 1;
                while tokens.get(j).is_some_and(|t| t == "::")
                    && tokens.get(j + 1).is_some_and(|t| is_ident(t))
                {
                    path.push(tokens[j + 1].clone());
                    j += 2;
                }
                if let Some(absolute) = absolute(&path, &module, &declared, &aliases) {
                    references.insert(absolute);
                }
                k = j;
            } else {
                k += 1;
            }
        }
        let normalized = code.split_whitespace().collect::<Vec<_>>().join(" ");
        Source {
            normalized,
            references,
            test_children,
        }
    }
}

/// The module path of a file: `src/stages/fft/mod.rs` -> `[stages, fft]`.
fn module_path(rel: &str) -> Vec<String> {
    let inner = rel.strip_prefix("src/").unwrap_or(rel);
    let inner = inner.strip_suffix(".rs").unwrap_or(inner);
    let mut parts: Vec<String> = inner.split('/').map(str::to_string).collect();
    if matches!(
        parts.last().map(String::as_str),
        Some("mod" | "lib" | "main")
    ) {
        parts.pop();
    }
    parts
}

/// The folder holding the files of the modules `rel` declares.
fn child_dir(rel: &str) -> String {
    let path = Path::new(rel);
    let name = path.file_stem().expect("a file name").to_string_lossy();
    let parent = path.parent().expect("a folder").to_string_lossy();
    if matches!(name.as_ref(), "mod" | "lib" | "main") {
        parent.into_owned()
    } else {
        format!("{parent}/{name}")
    }
}

/// The path `path` as named in the module `module` made absolute from the crate root, if
/// its head is `crate`, `super`, `self`, a declared module or a `use` alias.
fn absolute(
    path: &[String],
    module: &[String],
    declared: &[String],
    aliases: &BTreeMap<String, Vec<String>>,
) -> Option<Vec<String>> {
    let head = path.first()?;
    let mut base = match head.as_str() {
        "crate" => Vec::new(),
        "self" => module.to_vec(),
        "super" => {
            let mut base = module.to_vec();
            let mut rest = path;
            while rest.first().is_some_and(|s| s == "super") {
                base.pop();
                rest = &rest[1..];
            }
            base.extend(rest.iter().cloned());
            return Some(base);
        }
        name if declared.iter().any(|d| d == name) => {
            let mut base = module.to_vec();
            base.push(name.to_string());
            base
        }
        name => aliases.get(name)?.clone(),
    };
    base.extend(path[1..].iter().cloned());
    Some(base)
}

/// The source file of the longest prefix of `module` that is a module.
fn resolve(module: &[String], sources: &BTreeMap<String, Source>) -> Option<String> {
    for len in (1..=module.len()).rev() {
        let stem = format!("src/{}", module[..len].join("/"));
        for candidate in [format!("{stem}.rs"), format!("{stem}/mod.rs")] {
            if sources.contains_key(&candidate) {
                return Some(candidate);
            }
        }
    }
    None
}

/// Parses the `use` tree starting at `tokens[k]` under `prefix`; pushes each leaf path
/// with the name it binds (none for `*` and `_`). Returns the index after the tree.
fn use_tree(
    tokens: &[String],
    mut k: usize,
    mut prefix: Vec<String>,
    leaves: &mut Vec<(Vec<String>, Option<String>)>,
) -> usize {
    loop {
        match tokens.get(k).map(String::as_str) {
            Some("{") => {
                k += 1;
                loop {
                    match tokens.get(k).map(String::as_str) {
                        Some("}") => return k + 1,
                        Some(",") => k += 1,
                        None => return k,
                        _ => k = use_tree(tokens, k, prefix.clone(), leaves),
                    }
                }
            }
            Some("*") => {
                leaves.push((prefix, None));
                return k + 1;
            }
            Some(t) if is_ident(t) => {
                prefix.push(t.to_string());
                k += 1;
                if tokens.get(k).is_some_and(|t| t == "::") {
                    k += 1;
                    continue;
                }
                let mut alias = prefix.last().cloned();
                if alias.as_deref() == Some("self") {
                    prefix.pop();
                    alias = prefix.last().cloned();
                }
                if tokens.get(k).is_some_and(|t| t == "as") {
                    alias = tokens.get(k + 1).filter(|t| *t != "_").cloned();
                    k += 2;
                }
                leaves.push((prefix, alias));
                return k;
            }
            _ => return k + 1,
        }
    }
}

/// The modules a file declares with `mod name;`, split into real and test-only ones.
fn declared_modules(text: &str) -> (Vec<String>, Vec<String>) {
    let mut real = Vec::new();
    let mut test = Vec::new();
    let mut test_attribute = false;
    for line in text.lines().map(str::trim) {
        if line.starts_with("#[cfg(test)]") {
            test_attribute = true;
            continue;
        }
        let declaration = line
            .strip_prefix("pub mod ")
            .or_else(|| line.strip_prefix("pub(crate) mod "))
            .or_else(|| line.strip_prefix("mod "))
            .and_then(|rest| rest.strip_suffix(';'));
        if let Some(name) = declaration {
            if test_attribute {
                test.push(name.trim().to_string());
            } else {
                real.push(name.trim().to_string());
            }
        }
        if !line.starts_with("#[") && !line.is_empty() {
            test_attribute = false;
        }
    }
    (real, test)
}

/// `text` without its whole-line comments (`//`, `///`, `//!`).
fn strip_comment_lines(text: &str) -> String {
    text.lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// `code` without its inline test modules: from a `#[cfg(test)]` line followed by
/// `mod name {` to the brace that closes it (braces inside string and character literals
/// skipped).
fn strip_tests(code: &str) -> String {
    let mut out = String::new();
    let mut rest = code;
    while let Some(at) = rest.find("#[cfg(test)]") {
        let after = &rest[at + "#[cfg(test)]".len()..];
        let trimmed = after.trim_start();
        let is_module = (trimmed.starts_with("mod ") || trimmed.starts_with("pub mod "))
            && trimmed
                .find(['{', ';'])
                .is_some_and(|i| trimmed.as_bytes()[i] == b'{');
        if !is_module {
            out.push_str(&rest[..at + "#[cfg(test)]".len()]);
            rest = after;
            continue;
        }
        out.push_str(&rest[..at]);
        let open = after.find('{').expect("checked above");
        let body = &after[open..];
        let close = matching_brace(body);
        rest = &body[close.min(body.len())..];
    }
    out.push_str(rest);
    out
}

/// The index just past the brace closing the `{` at the start of `s`.
fn matching_brace(s: &str) -> usize {
    let bytes = s.as_bytes();
    let mut depth = 0usize;
    let mut k = 0;
    while k < bytes.len() {
        match bytes[k] {
            b'"' => {
                k += 1;
                while k < bytes.len() && bytes[k] != b'"' {
                    if bytes[k] == b'\\' {
                        k += 1;
                    }
                    k += 1;
                }
            }
            b'\'' if k + 2 < bytes.len() && (bytes[k + 2] == b'\'' || bytes[k + 1] == b'\\') => {
                k += if bytes[k + 1] == b'\\' { 3 } else { 2 };
                while k < bytes.len() && bytes[k] != b'\'' {
                    k += 1;
                }
            }
            b'{' => depth += 1,
            b'}' => {
                depth -= 1;
                if depth == 0 {
                    return k + 1;
                }
            }
            _ => {}
        }
        k += 1;
    }
    bytes.len()
}

/// Identifiers, `::` and single punctuation characters of `code` (string literals skipped).
fn tokenize(code: &str) -> Vec<String> {
    let chars: Vec<char> = code.chars().collect();
    let mut tokens = Vec::new();
    let mut k = 0;
    while k < chars.len() {
        let c = chars[k];
        if c.is_alphanumeric() || c == '_' {
            let start = k;
            while k < chars.len() && (chars[k].is_alphanumeric() || chars[k] == '_') {
                k += 1;
            }
            tokens.push(chars[start..k].iter().collect());
        } else if c == ':' && chars.get(k + 1) == Some(&':') {
            tokens.push("::".to_string());
            k += 2;
        } else if c == '\'' && (chars.get(k + 2) == Some(&'\'') || chars.get(k + 1) == Some(&'\\'))
        {
            // A character literal ('x', '\n', '\''): skipped.
            k += if chars.get(k + 1) == Some(&'\\') {
                3
            } else {
                2
            };
            while k < chars.len() && chars[k] != '\'' {
                k += 1;
            }
            k += 1;
        } else if c == '"' {
            k += 1;
            while k < chars.len() && chars[k] != '"' {
                if chars[k] == '\\' {
                    k += 1;
                }
                k += 1;
            }
            k += 1;
        } else if c.is_whitespace() {
            k += 1;
        } else {
            tokens.push(c.to_string());
            k += 1;
        }
    }
    tokens
}

fn is_ident(token: &str) -> bool {
    token
        .chars()
        .next()
        .is_some_and(|c| c.is_alphabetic() || c == '_')
}

/// The locked `name version` of every package the `demhom` package reaches in
/// `Cargo.lock` (its dependencies' exact versions are part of the code).
fn locked_dependencies(lock: &Path) -> String {
    let Ok(text) = fs::read_to_string(lock) else {
        return String::new();
    };
    // (name, version) -> dependencies as written ("name" or "name version").
    let mut packages: BTreeMap<(String, String), Vec<String>> = BTreeMap::new();
    for block in text.split("[[package]]").skip(1) {
        let mut name = String::new();
        let mut version = String::new();
        let mut deps = Vec::new();
        let mut in_deps = false;
        for line in block.lines().map(str::trim) {
            if let Some(v) = line.strip_prefix("name = ") {
                name = v.trim_matches('"').to_string();
            } else if let Some(v) = line.strip_prefix("version = ") {
                version = v.trim_matches('"').to_string();
            } else if line.starts_with("dependencies = [") {
                in_deps = true;
            } else if in_deps && line.starts_with(']') {
                in_deps = false;
            } else if in_deps {
                deps.push(line.trim_matches(|c| c == '"' || c == ',').to_string());
            }
        }
        packages.insert((name, version), deps);
    }
    let mut reached = BTreeSet::new();
    let mut stack: Vec<String> = vec!["demhom".to_string()];
    while let Some(dep) = stack.pop() {
        let mut words = dep.split(' ');
        let name = words.next().unwrap_or_default();
        let version = words.next();
        for ((n, v), deps) in &packages {
            if n == name && version.is_none_or(|w| w == v) && reached.insert((n.clone(), v.clone()))
            {
                stack.extend(deps.iter().cloned());
            }
        }
    }
    reached
        .iter()
        .filter(|(n, _)| n != "demhom")
        .map(|(n, v)| format!("{n} {v}\n"))
        .collect()
}
