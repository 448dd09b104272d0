//! The compiled part of the Python package `demhom`: the module `demhom._demhom`.
//!
//! It is a thin layer over the library: the settings go through the command line's own
//! parser and the configuration's own deserializer (so their names, checks and error
//! messages are the CLI's), the result lines are the CLI's JSON objects
//! (`demhom::app::solve`), and fields come back as numpy arrays that own the library's
//! buffers (no copy). The pure-Python package (`python/demhom/__init__.py`) is the
//! documented interface; this module is not meant to be called directly.
//!
//! Errors: invalid input raises `ValueError`, a solver that does not converge
//! `NotConvergedError` and a numerical failure `NumericalError` (both `RuntimeError`
//! subclasses), a file error `OSError`. A panic is caught and raised as `RuntimeError`.
//! Solves run with the GIL released; an interrupt (Ctrl-C) is seen between cases.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use clap::Parser;
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3,
};
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use demhom::app::cli::{case_command, Cli};
use demhom::app::config::Config;
use demhom::app::solve::{Answers, Request};
use demhom::core::case::{Case, Cell, Domain};
use demhom::core::context::RunContext;
use demhom::core::method::Method;
use demhom::core::microstructure::{Circle, Microstructure as Kind, PeriodicCell, PhaseImage};
use demhom::Error;

pyo3::create_exception!(
    _demhom,
    NotConvergedError,
    PyRuntimeError,
    "An iterative solver reached its iteration limit before its tolerance."
);
pyo3::create_exception!(
    _demhom,
    NumericalError,
    PyRuntimeError,
    "A numerical failure: a singular system, a non-finite value, an internal error."
);

/// The library's error as the Python exception of its kind, with the CLI's message.
fn to_py(e: Error) -> PyErr {
    let message = e.to_string();
    match e {
        Error::InvalidInput(_) => PyValueError::new_err(message),
        Error::NotConverged { .. } => NotConvergedError::new_err(message),
        Error::Numerical(_) => NumericalError::new_err(message),
        Error::Io { .. } => PyOSError::new_err(message),
    }
}

/// The text of a caught panic.
fn panic_text(panic: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = panic.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = panic.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".to_string()
    }
}

/// Runs `f`; a panic becomes [`Error::Numerical`] (never unwinds into Python).
fn guarded<T>(f: impl FnOnce() -> demhom::Result<T>) -> demhom::Result<T> {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or_else(|p| {
        Err(Error::numerical(format!(
            "internal error (a bug in demhom): {}",
            panic_text(&*p)
        )))
    })
}

/// The packings, calibrations and solves shared by the calls of this process (the same
/// packing is made once); `clear_cache` empties it.
static CONTEXT: Mutex<Option<Arc<RunContext>>> = Mutex::new(None);

fn context() -> Arc<RunContext> {
    let mut slot = CONTEXT.lock().unwrap_or_else(|p| p.into_inner());
    slot.get_or_insert_with(RunContext::shared).clone()
}

/// Forgets every packing, calibration and solve kept between calls.
#[pyfunction]
fn clear_cache() {
    *CONTEXT.lock().unwrap_or_else(|p| p.into_inner()) = None;
}

/// Centres (n, 2) and radii (n,) of circles, in m.
type CircleArrays<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>);

/// A cell: a plane cell (its periods, thickness and inclusions: circles or a phase
/// image) or a 3D box (spheres, an extruded plane cell or a voxel image).
#[pyclass(frozen, module = "demhom._demhom")]
struct Microstructure {
    domain: Domain,
}

impl Microstructure {
    /// The plane cell, or None for a box.
    fn plane(&self) -> Option<&Cell> {
        self.domain.plane().ok()
    }

    /// The box's periods, or the plane cell's (Lx, Ly).
    fn periods(&self) -> Vec<f64> {
        match &self.domain {
            Domain::Plane(c) => vec![c.lx(), c.ly()],
            Domain::Solid(c) => c.geometry.periods().to_vec(),
        }
    }
}

#[pymethods]
impl Microstructure {
    /// 2 for a plane cell, 3 for a box.
    #[getter]
    fn dim(&self) -> usize {
        self.domain.dim()
    }
    /// Period along x (m).
    #[getter]
    fn lx(&self) -> f64 {
        self.periods()[0]
    }
    /// Period along y (m).
    #[getter]
    fn ly(&self) -> f64 {
        self.periods()[1]
    }
    /// Period along z (m) of a box; None for a plane cell.
    #[getter]
    fn lz(&self) -> Option<f64> {
        self.periods().get(2).copied()
    }
    /// Out-of-plane thickness (m) of a plane cell; None for a box.
    #[getter]
    fn thickness(&self) -> Option<f64> {
        self.plane().map(|c| c.thickness)
    }
    /// Inclusion area (plane) or volume (box) fraction.
    #[getter]
    fn fraction(&self) -> f64 {
        self.domain.fraction()
    }
    /// `single`, `square-array`, `hexagonal`, `random` or `file` (circles or an image
    /// given as arrays); for a box `sc`, `bcc`, `fcc`, `spheres`, `short-fibres`, `extruded` or
    /// `voxels`.
    #[getter]
    fn kind(&self) -> &'static str {
        self.domain.kind_name()
    }
    /// The circles as (centres (n, 2) m, radii (n,) m), or None for an image or a box.
    fn circles<'py>(&self, py: Python<'py>) -> Option<CircleArrays<'py>> {
        let circles = self.plane()?.geometry.circles()?;
        let centres: Vec<[f64; 2]> = circles.iter().map(|c| c.centre).collect();
        let radii: Vec<f64> = circles.iter().map(|c| c.radius).collect();
        let centres =
            numpy::ndarray::Array2::from_shape_fn((centres.len(), 2), |(i, k)| centres[i][k]);
        Some((centres.into_pyarray(py), radii.into_pyarray(py)))
    }
    /// The phase image (ny, nx) of 0 (matrix) and 1 (inclusion), top row first (as an
    /// image is displayed), or None for circles.
    fn image<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<u8>>> {
        let image = self.plane()?.geometry.image()?;
        let (nx, ny) = (image.nx, image.ny);
        let top_down = numpy::ndarray::Array2::from_shape_fn((ny, nx), |(row, i)| {
            image.label(i, ny - 1 - row)
        });
        Some(top_down.into_pyarray(py))
    }
    /// The phase image of `nx` x `ny` pixels sampled at the pixel centres, (ny, nx) of 0
    /// and 1, top row first; `ny` defaults to the FFT's grid for resolution `nx` (the
    /// 7-smooth integer nearest to nx ly / lx), so that an FFT at resolution `nx` sees
    /// the same pixels.
    #[pyo3(signature = (nx, ny=None))]
    fn pixelate<'py>(
        &self,
        py: Python<'py>,
        nx: usize,
        ny: Option<usize>,
    ) -> PyResult<Bound<'py, PyArray2<u8>>> {
        let image = guarded(|| {
            let cell = self.domain.plane()?;
            let ny = match ny {
                Some(ny) => ny,
                None => demhom::stages::fft::pixels::grid_shape(cell, nx)?.1,
            };
            cell.geometry.pixelate(nx, ny)
        })
        .map_err(to_py)?;
        let ny = image.ny;
        let top_down = numpy::ndarray::Array2::from_shape_fn((ny, nx), |(row, i)| {
            image.label(i, ny - 1 - row)
        });
        Ok(top_down.into_pyarray(py))
    }
    /// The geometry as the JSON of `demhom microstructure --out FILE.json`.
    fn to_json(&self) -> PyResult<String> {
        match &self.domain {
            Domain::Plane(c) => serde_json::to_string(&*c.geometry),
            Domain::Solid(c) => serde_json::to_string(c),
        }
        .map_err(|e| PyValueError::new_err(e.to_string()))
    }
    fn __repr__(&self) -> String {
        let lz = self.lz().map(|z| format!(", lz={z}")).unwrap_or_default();
        format!(
            "Microstructure(kind='{}', lx={}, ly={}{lz}, fraction={:.6})",
            self.kind(),
            self.lx(),
            self.ly(),
            self.fraction()
        )
    }
}

/// A cell from the configuration's `[cell]` section given as JSON (keys of
/// `demhom config --print-default`).
#[pyfunction]
fn microstructure_from_spec(spec_json: &str) -> PyResult<Microstructure> {
    let domain = guarded(|| {
        let spec: demhom::stages::microstructure::CellSpec =
            serde_json::from_str(spec_json).map_err(|e| Error::invalid(format!("cell: {e}")))?;
        spec.build_domain()
    })
    .map_err(to_py)?;
    Ok(Microstructure { domain })
}

/// A box from a voxel image `labels` (nz, ny, nx), 0 matrix and 1 inclusion, of cubic
/// voxels of side `voxel_size` (m).
#[pyfunction]
fn microstructure_from_volume(
    labels: PyReadonlyArray3<'_, u8>,
    voxel_size: f64,
) -> PyResult<Microstructure> {
    use demhom::core::box_cell::{BoxGeometry, BoxMicrostructure, Cell3d, VoxelBox, VoxelImage};
    let labels = labels.as_array();
    let (nz, ny, nx) = labels.dim();
    let domain = guarded(|| {
        demhom::core::error::require_positive("voxel size", voxel_size)?;
        // Standard (C) order of (nz, ny, nx) is x fastest, the box's order.
        let image = VoxelImage {
            shape: [nx, ny, nz],
            labels: labels.iter().copied().collect(),
        };
        let cell = Cell3d {
            microstructure: BoxMicrostructure::Voxels,
            geometry: Arc::new(BoxGeometry::Voxels(VoxelBox {
                periods: [nx, ny, nz].map(|m| m as f64 * voxel_size),
                image,
            })),
        };
        cell.validate()?;
        Ok(Domain::Solid(cell))
    })
    .map_err(to_py)?;
    Ok(Microstructure { domain })
}

/// A cell of circles: `centres` (n, 2) and `radii` (n,) in m, periods `lx`, `ly` (m).
#[pyfunction]
fn microstructure_from_circles(
    lx: f64,
    ly: f64,
    centres: PyReadonlyArray2<'_, f64>,
    radii: PyReadonlyArray1<'_, f64>,
    thickness: f64,
) -> PyResult<Microstructure> {
    let centres = centres.as_array();
    let radii = radii.as_array();
    if centres.ncols() != 2 || centres.nrows() != radii.len() {
        return Err(PyValueError::new_err(format!(
            "invalid input: centres must have shape (n, 2) and radii (n,), got {:?} and {:?}",
            centres.shape(),
            radii.shape()
        )));
    }
    let circles = (0..radii.len())
        .map(|i| Circle {
            centre: [centres[(i, 0)], centres[(i, 1)]],
            radius: radii[i],
        })
        .collect();
    cell_of(PeriodicCell::with_circles(lx, ly, circles), thickness)
}

/// A cell from a phase image `labels` (ny, nx), top row first, 0 matrix and 1 inclusion,
/// of periods `lx`, `ly` (m).
#[pyfunction]
fn microstructure_from_image(
    labels: PyReadonlyArray2<'_, u8>,
    lx: f64,
    ly: f64,
    thickness: f64,
) -> PyResult<Microstructure> {
    let labels = labels.as_array();
    let (ny, nx) = labels.dim();
    if labels.iter().any(|&l| l > 1) {
        return Err(PyValueError::new_err(
            "invalid input: a phase image holds 0 (matrix) and 1 (inclusion) only",
        ));
    }
    let mut bottom_up = vec![0u8; nx * ny];
    for ((row, i), &l) in labels.indexed_iter() {
        bottom_up[(ny - 1 - row) * nx + i] = l;
    }
    let image = PhaseImage {
        nx,
        ny,
        labels: bottom_up,
    };
    cell_of(PeriodicCell::with_image(lx, ly, image), thickness)
}

fn cell_of(geometry: PeriodicCell, thickness: f64) -> PyResult<Microstructure> {
    let domain = guarded(|| {
        demhom::core::error::require_positive("cell lx", geometry.lx)?;
        demhom::core::error::require_positive("cell ly", geometry.ly)?;
        demhom::core::error::require_positive("thickness", thickness)?;
        geometry.validate()?;
        Ok(Domain::Plane(Cell::new(Kind::File, geometry, thickness)))
    })
    .map_err(to_py)?;
    Ok(Microstructure { domain })
}

/// Merges `overrides` into `base` key by key (objects recursively, anything else
/// replaced).
fn merge(base: &mut serde_json::Value, overrides: serde_json::Value) {
    match (base, overrides) {
        (serde_json::Value::Object(b), serde_json::Value::Object(o)) => {
            for (k, v) in o {
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

/// The configuration: the TOML file `config_file` (or the defaults), then the sections
/// of `overrides` (JSON), checked as a configuration file is.
fn configuration(config_file: Option<PathBuf>, overrides: Option<&str>) -> demhom::Result<Config> {
    let base = match &config_file {
        Some(path) => Config::from_file(path)?,
        None => Config::default(),
    };
    let Some(overrides) = overrides else {
        return Ok(base);
    };
    let overrides: serde_json::Value = serde_json::from_str(overrides)
        .map_err(|e| Error::invalid(format!("configuration overrides: {e}")))?;
    let mut value = serde_json::to_value(&base).map_err(|e| Error::invalid(e.to_string()))?;
    merge(&mut value, overrides);
    let config: Config = serde_json::from_value(value)
        .map_err(|e| Error::invalid(format!("malformed config: {e}")))?;
    config.validate()?;
    Ok(config)
}

/// The command-line words of `problem`: `thermal`, or `elastic --test tension|shear`.
fn subcommand(problem: &str) -> demhom::Result<Vec<&'static str>> {
    Ok(match problem {
        "thermal" => vec!["thermal"],
        "tension" => vec!["elastic", "--test", "tension"],
        "shear" => vec!["elastic", "--test", "shear"],
        other => {
            return Err(Error::invalid(format!(
                "problem '{other}': give 'thermal', 'tension' or 'shear'"
            )))
        }
    })
}

/// Parses `options` (command-line words such as `--particles 2000`) as the options of
/// the subcommand of `problem` for `method`, and writes them into `config`. Returns the
/// problem and the packing seeds.
fn apply_options(
    problem: &str,
    method: &str,
    options: &[String],
    config: &mut Config,
) -> demhom::Result<(demhom::core::case::Problem, Vec<u64>)> {
    let mut argv: Vec<String> = vec!["demhom".into()];
    argv.extend(subcommand(problem)?.into_iter().map(String::from));
    argv.extend(["--method".to_string(), method.to_string()]);
    argv.extend(options.iter().cloned());
    let cli = Cli::try_parse_from(&argv).map_err(|e| {
        let text = e.render().to_string();
        let first = text.lines().next().unwrap_or("").trim();
        Error::invalid(first.strip_prefix("error: ").unwrap_or(first).to_string())
    })?;
    let (case, problem) = case_command(&cli.command, config)
        .ok_or_else(|| Error::invalid("not a thermal or elastic command"))?;
    if !case.contrast.is_empty() {
        return Err(Error::invalid(
            "give the contrasts as the `contrast` argument, not as a setting",
        ));
    }
    if !case.packing.seeds.is_empty() && case.packing.seed.is_some() {
        return Err(Error::invalid("give --seed or --seeds, not both"));
    }
    Ok((problem, case.packing.seeds.clone()))
}

/// The configuration (file, overrides, options), the problem, the packing seeds and the
/// cell (`microstructure`, or the configuration's) of a call; a cell given both as a
/// microstructure and by cell settings is refused.
fn setup(
    problem: &str,
    method: &str,
    microstructure: Option<&Microstructure>,
    config_file: Option<PathBuf>,
    overrides: Option<String>,
    options: &[String],
) -> demhom::Result<(Config, demhom::core::case::Problem, Vec<u64>, Domain)> {
    let mut config = configuration(config_file, overrides.as_deref())?;
    let file_cell = config.cell.clone();
    let (problem, seeds) = apply_options(problem, method, options, &mut config)?;
    let domain = match microstructure {
        Some(_) if config.cell != file_cell => {
            return Err(Error::invalid(
                "the cell is given twice: as a Microstructure and by cell settings",
            ))
        }
        Some(m) => m.domain.clone(),
        None => guarded(|| config.domain())?,
    };
    Ok((config, problem, seeds, domain))
}

/// Solves `problem` with `method` at `contrasts` (empty: the configuration's sweep) on
/// `microstructure` (None: the configuration's cell); returns the CLI's JSON lines.
// One argument per Python parameter.
#[allow(clippy::too_many_arguments)]
#[pyfunction]
#[pyo3(signature = (problem, method, contrasts, microstructure=None, config_file=None, overrides=None, options=Vec::new()))]
fn solve(
    py: Python<'_>,
    problem: &str,
    method: &str,
    contrasts: Vec<f64>,
    microstructure: Option<PyRef<'_, Microstructure>>,
    config_file: Option<PathBuf>,
    overrides: Option<String>,
    options: Vec<String>,
) -> PyResult<Vec<String>> {
    let (config, problem, seeds, domain) = setup(
        problem,
        method,
        microstructure.as_deref(),
        config_file,
        overrides,
        &options,
    )
    .map_err(to_py)?;
    let context = context();
    let request = Request {
        config: &config,
        domain: &domain,
        method,
        problem,
        contrasts: &contrasts,
        seeds: &seeds,
        context: &context,
    };
    let mut interrupt: Option<PyErr> = None;
    let mut one_at_a_time = |method: &dyn Method, cases: &[Case]| -> demhom::Result<Answers> {
        let mut answers = Vec::with_capacity(cases.len());
        for (k, case) in cases.iter().enumerate() {
            let started = Instant::now();
            let answer = py.detach(|| {
                guarded(|| {
                    // The method's sweep path, as the command line takes it, for one case.
                    let answer = Mutex::new(None);
                    method.solve_sweep(std::slice::from_ref(case), &|_, a| {
                        *answer.lock().unwrap_or_else(|p| p.into_inner()) = Some(a);
                    });
                    let answer = answer.into_inner().unwrap_or_else(|p| p.into_inner());
                    answer.unwrap_or_else(|| Err(Error::numerical("the method gave no answer")))
                })
            });
            answers.push((k, answer, started.elapsed().as_secs_f64()));
            if let Err(e) = py.check_signals() {
                interrupt = Some(e);
                return Err(Error::invalid("interrupted"));
            }
        }
        Ok(answers)
    };
    let outcome = guarded(|| demhom::app::solve::solve(&request, &mut one_at_a_time));
    if let Some(e) = interrupt {
        return Err(e);
    }
    let lines = outcome.and_then(|o| o.into_result()).map_err(to_py)?;
    Ok(lines.iter().map(|l| l.to_string()).collect())
}

/// The solution fields of `method` for `problem` at one `contrast` (same arguments as
/// [`solve`]): per field a dict with `name`, `components`, `units`, `data` (a numpy
/// array that owns the library's buffer: (ny, nx, components) on a pixel grid, y the
/// slow index and row 0 at y = 0; (particles, components) on particles), `load`,
/// `load_meaning`, and `lx`, `ly`, `nx`, `ny` (grid) or `centres`, `radii` (particles).
#[allow(clippy::too_many_arguments)]
#[pyfunction]
#[pyo3(signature = (problem, method, contrast, microstructure=None, config_file=None, overrides=None, options=Vec::new()))]
fn fields<'py>(
    py: Python<'py>,
    problem: &str,
    method: &str,
    contrast: f64,
    microstructure: Option<PyRef<'_, Microstructure>>,
    config_file: Option<PathBuf>,
    overrides: Option<String>,
    options: Vec<String>,
) -> PyResult<Vec<Bound<'py, pyo3::types::PyDict>>> {
    use demhom::core::fields::FieldKind;
    use pyo3::types::PyDict;
    let (config, problem, seeds, domain) = setup(
        problem,
        method,
        microstructure.as_deref(),
        config_file,
        overrides,
        &options,
    )
    .map_err(to_py)?;
    if !seeds.is_empty() {
        return Err(PyValueError::new_err(
            "invalid input: fields belong to one packing: give seed, not seeds",
        ));
    }
    let context = context();
    let contrasts = [contrast];
    let request = Request {
        config: &config,
        domain: &domain,
        method,
        problem,
        contrasts: &contrasts,
        seeds: &[],
        context: &context,
    };
    let all = py
        .detach(|| {
            guarded(|| {
                config.validate()?;
                let (method, cases) = demhom::app::solve::prepare(&request, &config)?;
                method.fields(&cases[0])
            })
        })
        .map_err(to_py)?;
    let mut out = Vec::with_capacity(all.len());
    for field in all {
        let dict = PyDict::new(py);
        let shape = field.shape();
        dict.set_item("name", &field.name)?;
        dict.set_item("components", &field.components)?;
        dict.set_item("units", &field.units)?;
        dict.set_item("load", &field.load)?;
        dict.set_item("load_meaning", &field.load_meaning)?;
        if let Some((cells, lengths)) = field.kind.grid_extent() {
            for ((axis, n), l) in ["x", "y", "z"].iter().zip(&cells).zip(&lengths) {
                dict.set_item(format!("n{axis}"), n)?;
                dict.set_item(format!("l{axis}"), l)?;
            }
        }
        match &field.kind {
            FieldKind::Particles { centres, radii } => {
                let flat: Vec<f64> = centres.iter().flatten().copied().collect();
                let centres = numpy::ndarray::Array2::from_shape_vec((centres.len(), 2), flat)
                    .map_err(|e| NumericalError::new_err(e.to_string()))?;
                dict.set_item("centres", centres.into_pyarray(py))?;
                dict.set_item("radii", radii.clone().into_pyarray(py))?;
            }
            FieldKind::Grid { .. } | FieldKind::Voxels { .. } => {}
        }
        // The Vec moves into the array: no copy.
        let data = numpy::ndarray::ArrayD::from_shape_vec(shape, field.data)
            .map_err(|e| NumericalError::new_err(e.to_string()))?;
        dict.set_item("data", data.into_pyarray(py))?;
        out.push(dict);
    }
    Ok(out)
}

/// The registered methods: (id, row, description, problems).
#[pyfunction]
fn methods() -> Vec<(String, String, String, Vec<String>)> {
    let config = Config::default();
    demhom::app::registry::registry(&config, &RunContext::shared())
        .iter()
        .map(|m| {
            let problems = demhom::harness::PROBLEMS
                .iter()
                .filter(|p| m.supports(p))
                .map(|p| p.name().to_string())
                .collect();
            (
                m.id().to_string(),
                m.row().to_string(),
                m.description().to_string(),
                problems,
            )
        })
        .collect()
}

/// The bundled suites: (name, description).
#[pyfunction]
fn suites() -> Vec<(String, String)> {
    demhom::app::suite::BUNDLED
        .iter()
        .map(|(name, text)| {
            let description = demhom::app::suite::parse(text, name)
                .map(|f| {
                    f.description
                        .split_whitespace()
                        .collect::<Vec<_>>()
                        .join(" ")
                })
                .unwrap_or_default();
            (name.to_string(), description)
        })
        .collect()
}

/// The suite run of [`run_suite`] (a panic caught), its summary as JSON.
fn run_suite_on(
    config: &Config,
    suite: &demhom::app::suite::Suite,
    out: &std::path::Path,
    quick: bool,
    force: bool,
    references: Option<PathBuf>,
    stop: &Arc<AtomicBool>,
) -> demhom::Result<serde_json::Value> {
    let out = out.to_path_buf();
    guarded(|| {
        if suite.is_paper() {
            let options = demhom::app::run::Options {
                out: out.clone(),
                quick,
                extended: false,
                force,
                shard: None,
                methods: Vec::new(),
                references: references.unwrap_or_else(|| PathBuf::from("references")),
            };
            let log = demhom::app::run::reproduce(config, &options)?;
            Ok(serde_json::json!({
                "suite": "paper",
                "computed": log.computed.len(),
                "reused": log.reused.len(),
                "failed": log.failed,
                "out": out,
            }))
        } else {
            let options = demhom::app::suite::SuiteOptions {
                out: out.clone(),
                quick,
                force,
                shard: None,
                stop: Some(stop.clone()),
            };
            let log = demhom::app::suite::run_suite(config, suite, &options)?;
            let (checked, violations) = log
                .check
                .as_ref()
                .map(|c| {
                    (
                        c.checked,
                        c.violations.iter().map(|v| v.to_string()).collect(),
                    )
                })
                .unwrap_or((0, Vec::<String>::new()));
            Ok(serde_json::json!({
                "suite": suite.file.name,
                "instances": log.instances,
                "computed": log.computed,
                "reused": log.reused,
                "failed": log.failed,
                "seconds": log.seconds,
                "checked": checked,
                "violations": violations,
                "out": out,
            }))
        }
    })
}

/// Runs a suite (a bundled name or a TOML file; `paper` is the paper's reproduction)
/// into `out`, with the GIL released; returns a JSON summary.
#[allow(clippy::too_many_arguments)]
#[pyfunction]
#[pyo3(signature = (suite, out, quick=false, force=false, references=None, config_file=None, overrides=None))]
fn run_suite(
    py: Python<'_>,
    suite: &str,
    out: PathBuf,
    quick: bool,
    force: bool,
    references: Option<PathBuf>,
    config_file: Option<PathBuf>,
    overrides: Option<String>,
) -> PyResult<String> {
    let config = configuration(config_file, overrides.as_deref()).map_err(to_py)?;
    let suite = demhom::app::suite::Suite::load(suite).map_err(to_py)?;
    // The suite runs on a worker thread; this thread waits with the GIL released and
    // checks for a signal every 50 ms. Ctrl-C asks the run to stop before its next
    // instance (the finished cases stay stored) and raises KeyboardInterrupt then.
    let stop = Arc::new(AtomicBool::new(false));
    let finished = AtomicBool::new(false);
    let mut interrupt: Option<PyErr> = None;
    let summary = std::thread::scope(|scope| {
        let worker = scope.spawn(|| {
            let summary = run_suite_on(&config, &suite, &out, quick, force, references, &stop);
            finished.store(true, Ordering::SeqCst);
            summary
        });
        while !py.detach(|| {
            std::thread::sleep(std::time::Duration::from_millis(50));
            finished.load(Ordering::SeqCst)
        }) {
            if interrupt.is_none() {
                if let Err(e) = py.check_signals() {
                    interrupt = Some(e);
                    stop.store(true, Ordering::SeqCst);
                }
            }
        }
        worker.join().unwrap_or_else(|p| {
            Err(Error::numerical(format!(
                "internal error (a bug in demhom): {}",
                panic_text(&*p)
            )))
        })
    });
    if let Some(e) = interrupt {
        return Err(e);
    }
    let summary = summary.map_err(to_py)?;
    Ok(summary.to_string())
}

#[pymodule]
fn _demhom(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("NotConvergedError", m.py().get_type::<NotConvergedError>())?;
    m.add("NumericalError", m.py().get_type::<NumericalError>())?;
    m.add_class::<Microstructure>()?;
    m.add_function(wrap_pyfunction!(microstructure_from_spec, m)?)?;
    m.add_function(wrap_pyfunction!(microstructure_from_circles, m)?)?;
    m.add_function(wrap_pyfunction!(microstructure_from_image, m)?)?;
    m.add_function(wrap_pyfunction!(microstructure_from_volume, m)?)?;
    m.add_function(wrap_pyfunction!(solve, m)?)?;
    m.add_function(wrap_pyfunction!(fields, m)?)?;
    m.add_function(wrap_pyfunction!(methods, m)?)?;
    m.add_function(wrap_pyfunction!(suites, m)?)?;
    m.add_function(wrap_pyfunction!(run_suite, m)?)?;
    m.add_function(wrap_pyfunction!(clear_cache, m)?)?;
    Ok(())
}
