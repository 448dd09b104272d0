//! External methods: a solver outside demhom, run as a command once per case. The
//! harness writes the case as one JSON object on the command's stdin and reads the answer
//! as one JSON object from its stdout; the answer is then stored, checked and reported
//! like a built-in method's.
//!
//! Protocol (version 1). The request:
//!
//! ```json
//! {"protocol": 1, "method": "mine", "problem": "thermal", "contrast": 10.0,
//!  "properties": ["conductivity"],
//!  "cell": {"microstructure": "single", "thickness": 1.0,
//!           "geometry": {"lx": 0.035, "ly": 0.035,
//!                        "circles": [{"centre": [0.0175, 0.0175], "radius": 0.00875}]}},
//!  "matrix": {"conductivity": 30.0, "density": 2600.0, "specific_heat": 900.0,
//!             "young": 65e9, "poisson": 0.3},
//!  "inclusion": {...}, "settings": {...}}
//! ```
//!
//! `problem` is `thermal`, `tension-plane`, `tension-free` or `shear`; `contrast` is a
//! number or the string `"inf"`; a cell may hold `"image": {"nx", "ny", "labels"}` instead
//! of circles (labels row-major from the bottom row, 0 matrix, 1 inclusion); lengths in m,
//! SI units. `settings` is the method's table from the suite, as given.
//!
//! The answer: `{"value": v}` with v the property normalized by the matrix
//! (lambda*/lambda_m, E*/E_m or G*/G_m; the tension test also needs `"poisson": nu`),
//! optionally `"tensor"` (the normalized 2x2 conductivity or 3x3 plane-stress Voigt
//! stiffness divided by E_m) and `"diagnostics"` (an object of named numbers).
//!
//! A method that estimates its own discretization error states it in the diagnostics as
//! `"error_estimate_<property>"` (`error_estimate_conductivity`, `error_estimate_young`,
//! `error_estimate_poisson`, `error_estimate_shear`): an absolute error >= 0 in the units
//! of the answer (normalized like `value`; the Poisson ratio as is). Suites report it
//! beside the value (`crate::harness::suite::ERROR_ESTIMATE_PREFIX`), and beside the
//! reference wherever the method is one; built-in methods use the same key.
//!
//! A non-zero exit, a timeout, output that is not one JSON object, a missing field, or a
//! value that is not a finite number >= 0 fails that case with a message naming the
//! method; the rest of the run goes on.

use std::io::{Read, Write};
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::core::case::{Case, Effective, Problem, Property};
use crate::core::error::{Error, Result};
use crate::core::method::Method;

/// Version of the stdin/stdout protocol written into every request.
pub const PROTOCOL_VERSION: u32 = 1;

/// Default time limit of one case (s).
pub const DEFAULT_TIMEOUT: f64 = 60.0;

fn default_timeout() -> f64 {
    DEFAULT_TIMEOUT
}

/// An external method as a suite declares it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExternalSpec {
    /// Method id in the tables and the case files (letters, digits, `-`, `_`).
    pub id: String,
    /// Row label in the tables (default: the id).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub row: Option<String>,
    /// One line describing the method (default: the command).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// The program and its arguments.
    pub command: Vec<String>,
    /// The problems it answers: `thermal`, `tension` (= `tension-plane`), `tension-free`,
    /// `shear`.
    pub problems: Vec<String>,
    /// Time limit of one case (s), > 0.
    #[serde(default = "default_timeout")]
    pub timeout: f64,
    /// Settings passed to the command in every request (and hashed into the case keys).
    #[serde(default, skip_serializing_if = "serde_json::Value::is_null")]
    pub settings: serde_json::Value,
    /// Working directory of the command (the suite file's folder); the current one when
    /// unset.
    #[serde(skip)]
    pub working_dir: Option<PathBuf>,
}

/// A method answered by an external command (see the module documentation).
#[derive(Debug)]
pub struct ExternalMethod {
    spec: ExternalSpec,
    id: &'static str,
    row: &'static str,
    description: &'static str,
    problems: Vec<Problem>,
    /// SHA-256 of every command argument that names a readable file: editing the script
    /// changes the case keys, so a rerun recomputes.
    file_digests: Vec<(String, String)>,
}

/// A string that lives for the rest of the process: method ids and labels are
/// `&'static str` in [`Method`], and an external method is declared once per run.
fn leak(s: String) -> &'static str {
    Box::leak(s.into_boxed_str())
}

impl ExternalMethod {
    /// Checks `spec` (a valid id, a command, known problems, a positive timeout) and
    /// builds the method.
    pub fn new(spec: ExternalSpec) -> Result<ExternalMethod> {
        let who = format!("external method `{}`", spec.id);
        if spec.id.is_empty()
            || !spec
                .id
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            return Err(Error::invalid(format!(
                "{who}: an id is letters, digits, '-' and '_'"
            )));
        }
        if spec.command.is_empty() || spec.command[0].is_empty() {
            return Err(Error::invalid(format!("{who}: the command is empty")));
        }
        if !(spec.timeout.is_finite() && spec.timeout > 0.0) {
            return Err(Error::invalid(format!(
                "{who}: timeout must be a finite number of seconds > 0, got {}",
                spec.timeout
            )));
        }
        if spec.problems.is_empty() {
            return Err(Error::invalid(format!("{who}: it answers no problem")));
        }
        let problems = spec
            .problems
            .iter()
            .map(|p| Problem::from_name(p).map_err(|e| Error::invalid(format!("{who}: {e}"))))
            .collect::<Result<Vec<_>>>()?;
        let dir = spec.working_dir.clone().unwrap_or_default();
        let file_digests = spec
            .command
            .iter()
            .filter_map(|arg| {
                let bytes = std::fs::read(dir.join(arg)).ok()?;
                let digest = Sha256::digest(&bytes);
                let hex: String = digest.iter().take(12).map(|b| format!("{b:02x}")).collect();
                Some((arg.clone(), hex))
            })
            .collect();
        Ok(ExternalMethod {
            id: leak(spec.id.clone()),
            row: leak(spec.row.clone().unwrap_or_else(|| spec.id.clone())),
            description: leak(
                spec.description
                    .clone()
                    .unwrap_or_else(|| format!("external: {}", spec.command.join(" "))),
            ),
            problems,
            file_digests,
            spec,
        })
    }

    /// The request for `case`: the JSON object written to the command's stdin.
    pub fn request(&self, case: &Case) -> serde_json::Value {
        let contrast = if case.contrast.is_finite() {
            serde_json::json!(case.contrast)
        } else {
            serde_json::json!("inf")
        };
        let properties: Vec<&str> = case.problem.properties().iter().map(|p| p.name()).collect();
        let mut request = serde_json::json!({
            "protocol": PROTOCOL_VERSION,
            "method": self.id,
            "problem": case.problem.name(),
            "contrast": contrast,
            "properties": properties,
            "dim": case.dim(),
            "matrix": case.matrix,
            "inclusion": case.inclusion,
            "settings": self.spec.settings,
        });
        // The geometry under its key: `cell` (2D) or `box` (3D).
        if let (Some(object), Ok(serde_json::Value::Object(domain))) =
            (request.as_object_mut(), serde_json::to_value(&case.domain))
        {
            object.extend(domain);
        }
        request
    }

    /// Runs the command on `request` and returns its stdout, or the failure.
    fn run(&self, request: &str, what: &str) -> Result<String> {
        let fail =
            |m: String| Error::numerical(format!("external method `{}` ({what}): {m}", self.id));
        let mut command = Command::new(&self.spec.command[0]);
        command
            .args(&self.spec.command[1..])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        if let Some(dir) = &self.spec.working_dir {
            command.current_dir(dir);
        }
        let mut child = command
            .spawn()
            .map_err(|e| fail(format!("cannot start `{}`: {e}", self.spec.command[0])))?;
        // Write, read stdout and read stderr on their own threads, so that neither pipe
        // can fill and block the other.
        let mut stdin = child.stdin.take();
        let input = request.as_bytes().to_vec();
        let writer = std::thread::spawn(move || {
            if let Some(pipe) = stdin.as_mut() {
                // A command that exits without reading closes the pipe: not an error here.
                let _ = pipe.write_all(&input);
            }
        });
        let reader = |pipe: Option<Box<dyn Read + Send>>| {
            std::thread::spawn(move || {
                let mut text = String::new();
                if let Some(mut p) = pipe {
                    let _ = p.read_to_string(&mut text);
                }
                text
            })
        };
        let stdout = reader(
            child
                .stdout
                .take()
                .map(|p| Box::new(p) as Box<dyn Read + Send>),
        );
        let stderr = reader(
            child
                .stderr
                .take()
                .map(|p| Box::new(p) as Box<dyn Read + Send>),
        );
        let deadline = Instant::now() + Duration::from_secs_f64(self.spec.timeout);
        let status = loop {
            match child.try_wait() {
                Ok(Some(status)) => break status,
                Ok(None) if Instant::now() >= deadline => {
                    let _ = child.kill();
                    let _ = child.wait();
                    return Err(fail(format!("timed out after {} s", self.spec.timeout)));
                }
                Ok(None) => std::thread::sleep(Duration::from_millis(5)),
                Err(e) => return Err(fail(format!("waiting for the command: {e}"))),
            }
        };
        let _ = writer.join();
        let out = stdout.join().unwrap_or_default();
        let err = stderr.join().unwrap_or_default();
        if !status.success() {
            let tail: String = err
                .trim()
                .lines()
                .rev()
                .take(3)
                .collect::<Vec<_>>()
                .join(" | ");
            return Err(fail(format!(
                "exited with {status}{}",
                if tail.is_empty() {
                    String::new()
                } else {
                    format!(": {tail}")
                }
            )));
        }
        Ok(out)
    }

    /// Reads the answer `stdout` to `case`.
    fn answer(&self, case: &Case, stdout: &str, what: &str) -> Result<Effective> {
        let fail =
            |m: String| Error::numerical(format!("external method `{}` ({what}): {m}", self.id));
        let json: serde_json::Value = serde_json::from_str(stdout.trim()).map_err(|e| {
            let shown: String = stdout.trim().chars().take(80).collect();
            fail(format!("stdout is not one JSON object ({e}): '{shown}'"))
        })?;
        let object = json
            .as_object()
            .ok_or_else(|| fail("stdout is not a JSON object".to_string()))?;
        let number = |key: &str| -> Result<f64> {
            object
                .get(key)
                .ok_or_else(|| fail(format!("the answer has no `{key}`")))?
                .as_f64()
                .ok_or_else(|| fail(format!("`{key}` is not a number")))
        };
        let value = number("value")?;
        if !(value.is_finite() && value >= 0.0) {
            return Err(fail(format!("value {value} is not a finite number >= 0")));
        }
        let mut values = vec![(case.problem.properties()[0], value)];
        if let Problem::Tension { .. } = case.problem {
            let nu = number("poisson")?;
            if !(nu.is_finite() && nu > -1.0 && nu < 1.0) {
                return Err(fail(format!("poisson {nu} is not in (-1, 1)")));
            }
            values.push((Property::Poisson, nu));
        }
        let mut effective = Effective::new(values)?;
        if let Some(tensor) = object.get("tensor") {
            let size = if case.problem.is_elastic() { 3 } else { 2 };
            let rows: Vec<Vec<f64>> = serde_json::from_value(tensor.clone())
                .map_err(|_| fail("`tensor` is not an array of number rows".to_string()))?;
            if rows.len() != size || rows.iter().any(|r| r.len() != size) {
                return Err(fail(format!("`tensor` must be {size} x {size}")));
            }
            if rows.iter().flatten().any(|v| !v.is_finite()) {
                return Err(fail("`tensor` has a non-finite entry".to_string()));
            }
            let scale = if case.problem.is_elastic() {
                case.matrix.young
            } else {
                case.matrix.conductivity
            };
            effective.tensor = Some(
                rows.iter()
                    .map(|r| r.iter().map(|v| v * scale).collect())
                    .collect(),
            );
        }
        if let Some(diagnostics) = object.get("diagnostics") {
            let map = diagnostics
                .as_object()
                .ok_or_else(|| fail("`diagnostics` is not an object".to_string()))?;
            for (name, v) in map {
                if let Some(x) = v.as_f64() {
                    effective.info.extra.insert(name.clone(), x);
                }
            }
        }
        effective.info.solver = Some(format!("external: {}", self.spec.command.join(" ")));
        Ok(effective)
    }
}

impl Method for ExternalMethod {
    fn code(&self) -> Result<String> {
        crate::core::code::of(file!())
    }
    fn id(&self) -> &'static str {
        self.id
    }
    fn row(&self) -> &'static str {
        self.row
    }
    fn description(&self) -> &'static str {
        self.description
    }
    fn supports(&self, problem: &Problem) -> bool {
        self.problems.contains(problem)
    }
    fn settings(&self) -> serde_json::Value {
        serde_json::json!({
            "command": self.spec.command,
            "settings": self.spec.settings,
            "files": self.file_digests,
        })
    }
    fn solve(&self, case: &Case) -> Result<Effective> {
        let what = format!("{} at contrast {}", case.problem.name(), case.contrast);
        if !self.supports(&case.problem) {
            return Err(Error::invalid(format!(
                "external method `{}` does not answer the {} problem",
                self.id,
                case.problem.name()
            )));
        }
        let request = self.request(case).to_string();
        let stdout = self.run(&request, &what)?;
        self.answer(case, &stdout, &what)
    }
    /// The cases run as separate processes, as many at a time as the thread pool has
    /// threads.
    fn solve_sweep(&self, cases: &[Case], done: &(dyn Fn(usize, Result<Effective>) + Sync)) {
        use rayon::prelude::*;
        cases
            .par_iter()
            .enumerate()
            .for_each(|(k, case)| done(k, self.solve(case)));
    }
}
