//! Command-line interface: argument parsing and printing only; the physics is in the
//! library. `demhom --help` lists the subcommands.

use std::path::PathBuf;
use std::time::Instant;

use clap::{Args, Parser, Subcommand, ValueEnum};

use crate::app::args::choice;

use crate::app::config::Config;
use crate::core::case::{Problem, TopEdge};
use crate::core::error::{Error, Result};
use crate::harness;

/// Homogenization benchmark harness: DEM against FFT, FE and analytical models.
#[derive(Debug, Parser)]
#[command(name = "demhom", version, about, long_about = None)]
pub struct Cli {
    /// TOML configuration (see `demhom config --print-default`); missing keys take the
    /// paper's values.
    #[arg(long, global = true, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Report long FFT and voxel-element solves on stderr: every 5 s of a load's solve,
    /// its iteration, residual and the time left at its rate so far.
    #[arg(long, global = true)]
    pub progress: bool,
    #[command(subcommand)]
    pub command: Command,
}

/// Output format of result lines.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// A human-readable table.
    Table,
    /// One JSON object per result line.
    Json,
}

/// The elastic test.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TestKind {
    /// Tensile test along x (paper Fig. 5a): Young modulus and Poisson ratio.
    Tension,
    /// Anti-symmetric shear test (paper Fig. 5b): shear modulus.
    Shear,
}

/// Options shared by `thermal` and `elastic`.
#[derive(Debug, Clone, Args)]
pub struct CaseArgs {
    /// Method id (`demhom methods` lists them).
    #[arg(long)]
    pub method: String,
    /// Contrast(s) c = inclusion/matrix property; repeat or separate by commas.
    /// Default: the config's sweep (the paper's 13 contrasts).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub contrast: Vec<f64>,
    #[command(flatten)]
    pub cell: crate::app::args::CellArgs,
    /// Output format.
    #[arg(long, value_enum, default_value = "table")]
    pub format: Format,
    #[command(flatten)]
    pub packing: crate::app::args::PackingArgs,
    #[command(flatten)]
    pub fft: crate::app::args::FftArgs,
    #[command(flatten)]
    pub fem: crate::app::args::FemArgs,
    /// Also write the solution fields of each contrast into DIR (the FFT's pixel or voxel
    /// fields, the DEM's particle fields; one more solve at the method's resolution): a
    /// VTK file for ParaView, `<method>_<problem>_c<contrast>.vtk`, and a PNG map per
    /// field of its component along the load (the mid z section of a box).
    #[arg(long, value_name = "DIR")]
    pub fields: Option<PathBuf>,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Effective conductivity of the cell (`--microstructure`: the paper's single fibre by
    /// default, an array, a random cell or a file) by one method, over the contrasts.
    Thermal {
        #[command(flatten)]
        case: CaseArgs,
        #[command(flatten)]
        dem: crate::app::args::DemThermalArgs,
    },
    /// Effective Young modulus and Poisson ratio (tension) or shear modulus (shear) of the
    /// cell (`--microstructure`, as for `thermal`) by one method, over the contrasts.
    Elastic {
        #[command(flatten)]
        case: CaseArgs,
        /// Elastic test.
        #[arg(long, value_enum, default_value = "tension")]
        test: TestKind,
        /// Top edge of the tensile test.
        #[arg(long, value_parser = choice::<TopEdge>(), default_value = "plane")]
        top: TopEdge,
        #[command(flatten)]
        dem: crate::app::args::DemElasticArgs,
    },
    /// Packs disks in the square plate (Lubachevsky-Stillinger growth, then the soft-contact
    /// DEM compaction of `[packing]`), tessellates it, and prints the packing statistics.
    Pack {
        #[command(flatten)]
        packing: crate::app::args::PackingArgs,
        /// Write the packing to FILE (.json, .csv of x, y, r, or .vtk).
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
        /// Output format.
        #[arg(long, value_enum, default_value = "table")]
        format: Format,
    },
    /// Calibrates the beam lattice on the homogeneous packing (paper Fig. 6): sweeps
    /// E_mu and r_mu, inverts nu_M = nu_m and E_M = E_m, writes calibration.csv and the
    /// Fig. 6 PNG into --out.
    Calibrate {
        #[command(flatten)]
        packing: crate::app::args::PackingArgs,
        /// Output folder.
        #[arg(long, default_value = ".")]
        out: PathBuf,
        /// Output format.
        #[arg(long, value_enum, default_value = "table")]
        format: Format,
    },
    /// Generates or reads a periodic microstructure (circular fibres or a phase image),
    /// validates it and prints its size and fraction; writes it (.csv, .json) and its
    /// figure (.png) when asked.
    Microstructure {
        /// `single`, `square-array`, `hexagonal`, `random`, or a file: .csv or .json (the
        /// cell size and circles), or a segmented image (.png, .pgm and other grey-level
        /// formats); or a box, `sc`, `bcc` or `fcc` (written as .json, drawn by its
        /// mid-plane section).
        source: String,
        #[command(flatten)]
        cell: crate::app::args::CellArgs,
        /// Write the microstructure to FILE (.csv or .json); a box also as a voxel image
        /// (.npy, .tif or .vtk) of its centre voxels, `--voxels` along x.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Voxels along x of a box written as an image (default: a voxel image's own, else
        /// 64); the voxels are cubes, so every period must be a whole number of them.
        #[arg(long)]
        voxels: Option<usize>,
        /// Draw it into FILE (.png).
        #[arg(long)]
        figure: Option<PathBuf>,
        /// Output format.
        #[arg(long, value_enum, default_value = "table")]
        format: Format,
    },
    /// Lists the registered methods and the problems they answer.
    Methods,
    /// Prints the configuration: the default one (`--print-default`), or the one `--config`
    /// gives, after checking it (missing keys at the paper's values).
    Config {
        /// Print the default configuration (every parameter, the paper's values) as TOML.
        #[arg(long)]
        print_default: bool,
    },
    /// Lists the bundled benchmark suites (`reproduce --suite NAME`).
    Suites,
    /// Runs every case of the paper's cell with every method and every study, and writes
    /// tables, figures and REPORT.md; with `--suite`, every instance of a benchmark suite,
    /// the suite's report and its band check.
    Reproduce {
        /// A benchmark suite: a bundled name (`demhom suites` lists them) or a TOML file.
        /// `paper` (the default) is the paper's single-cell reproduction.
        #[arg(long, value_name = "FILE|NAME")]
        suite: Option<String>,
        /// List the bundled suites and exit.
        #[arg(long)]
        list_suites: bool,
        /// Output folder.
        #[arg(long, default_value = "reports")]
        out: PathBuf,
        /// CI profile: small discretizations (checked against the quick bands by `check`,
        /// or by the suite).
        #[arg(long)]
        quick: bool,
        /// The studies' largest particle counts too (the DEM convergence studies at
        /// N = 50000; much longer than the default run).
        #[arg(long, conflicts_with = "quick")]
        extended: bool,
        /// Recompute every case even when its result exists.
        #[arg(long)]
        force: bool,
        /// Run only part K of N of the case list (e.g. 2/8), for a job array.
        #[arg(long, value_name = "K/N")]
        shard: Option<harness::Shard>,
        /// Only these methods (comma-separated ids) of the paper's reproduction (a suite
        /// lists its own).
        #[arg(long, value_delimiter = ',')]
        methods: Vec<String>,
        /// References folder (tolerance bands, published values).
        #[arg(long, default_value = "references")]
        references: PathBuf,
        /// Recompute the stored records of `--out` with this build and list every value
        /// that differs from the stored one (exit 1 on any); the folder is left as it is.
        /// Every case and study, or the cases of `--methods` and the studies of
        /// `--studies`.
        #[arg(long, conflicts_with_all = ["force", "shard", "suite"])]
        verify: bool,
        /// With --verify: only these studies (comma-separated names).
        #[arg(long, value_delimiter = ',', requires = "verify")]
        studies: Vec<String>,
        /// With --verify: the relative difference below which two values agree (0:
        /// they must be equal).
        #[arg(long, default_value_t = 0.0, requires = "verify")]
        tolerance: f64,
    },
    /// Builds tables, figures and the report from the case results of shard folders.
    Merge {
        /// Output folder.
        #[arg(long, default_value = "reports")]
        out: PathBuf,
        /// References folder.
        #[arg(long, default_value = "references")]
        references: PathBuf,
        /// Build the outputs even when the shard folders miss planned cases (the report
        /// then says the run is partial).
        #[arg(long)]
        allow_partial: bool,
        /// Shard output folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
    },
    /// Compares the results of a run with the tolerance bands; non-zero exit if any
    /// planned value is missing, not finite, checked by no band or outside a band.
    Check {
        /// References folder.
        #[arg(long, default_value = "references")]
        against: PathBuf,
        /// Results folder (holds results.csv and run.json).
        dir: PathBuf,
    },
}

fn load_config(path: &Option<PathBuf>) -> Result<Config> {
    match path {
        Some(p) => Config::from_file(p),
        None => Ok(Config::default()),
    }
}

impl CaseArgs {
    /// Writes the given options into `config`.
    pub fn apply(&self, config: &mut Config) {
        self.cell.apply(config);
        self.packing.apply(config);
        self.fft.apply(config);
        self.fem.apply(config);
    }
}

/// Solves the cases of one subcommand and prints one line per property (with
/// `--seeds`, one line per property over the packing seeds: mean, standard deviation,
/// 95 % interval); the failed cases are printed on stderr and the first one returned.
fn run_cases(config: &Config, args: &CaseArgs, problem: Problem) -> Result<()> {
    if !args.packing.seeds.is_empty() && args.packing.seed.is_some() {
        return Err(Error::invalid("give --seed or --seeds, not both"));
    }
    config.validate()?;
    let domain = config.domain()?;
    let request = crate::app::solve::Request {
        config,
        domain: &domain,
        method: &args.method,
        problem,
        contrasts: &args.contrast,
        seeds: &args.packing.seeds,
        context: &crate::core::context::RunContext::shared(),
    };
    let outcome = crate::app::solve::solve(&request, &mut crate::app::solve::sweep_runner)?;
    print_lines(&outcome.lines, !request.seeds.is_empty(), args.format);
    for (at, e) in &outcome.errors {
        eprintln!("error: {at}: {e}");
    }
    outcome.into_result()?;
    match &args.fields {
        Some(dir) => write_fields(&request, config, dir),
        None => Ok(()),
    }
}

/// Writes the fields of every case of `request` into `dir` (see `--fields`).
fn write_fields(
    request: &crate::app::solve::Request<'_>,
    config: &Config,
    dir: &std::path::Path,
) -> Result<()> {
    use crate::core::fields::{slice_figure, vtk_bytes};
    if !request.seeds.is_empty() {
        return Err(Error::invalid(
            "--fields: fields belong to one packing: give --seed, not --seeds",
        ));
    }
    let (method, cases) = crate::app::solve::prepare(request, config)?;
    for case in &cases {
        let fields = method.fields(case)?;
        let stem = format!(
            "{}_{}_c{}",
            method.id(),
            case.problem.name(),
            if case.contrast.is_finite() {
                case.contrast.to_string()
            } else {
                "inf".to_string()
            }
        );
        let title = format!(
            "demhom {} {} c = {}",
            method.id(),
            case.problem.name(),
            case.contrast
        );
        let vtk = dir.join(format!("{stem}.vtk"));
        crate::core::io::write_atomic(&vtk, &vtk_bytes(&fields, &title)?)?;
        eprintln!("wrote {}", vtk.display());
        for field in &fields {
            // The component along the load (the unit macroscopic gradient or strain),
            // else the first.
            let component = if field.load.len() == field.width() {
                (0..field.width())
                    .max_by(|&a, &b| field.load[a].abs().total_cmp(&field.load[b].abs()))
                    .unwrap_or(0)
            } else {
                0
            };
            let file = format!("{stem}_{}.png", field.name);
            crate::report::render::render(&slice_figure(field, component, &file)?, dir)?;
            eprintln!("wrote {}", dir.join(&file).display());
        }
    }
    Ok(())
}

/// Prints result lines as JSON lines or as a table (with the seed columns `std` and
/// `ci95` when `over_seeds`).
fn print_lines(lines: &[serde_json::Value], over_seeds: bool, format: Format) {
    if format == Format::Json {
        for line in lines {
            println!("{line}");
        }
        return;
    }
    let text = |line: &serde_json::Value, key: &str| match &line[key] {
        serde_json::Value::String(s) => s.clone(),
        other => other.to_string(),
    };
    let number = |line: &serde_json::Value, key: &str| line[key].as_f64().unwrap_or(f64::NAN);
    if over_seeds {
        println!(
            "{:<14} {:<14} {:>10} {:>14} {:>12} {:>12}",
            "method", "property", "contrast", "mean", "std", "ci95"
        );
    } else {
        println!(
            "{:<14} {:<14} {:>10} {:>14} {:>10}",
            "method", "property", "contrast", "value", "seconds"
        );
    }
    for line in lines {
        let (method, property) = (text(line, "method"), text(line, "property"));
        // A number, or "inf".
        let contrast = line["contrast"].as_f64().unwrap_or(f64::INFINITY);
        if over_seeds {
            println!(
                "{method:<14} {property:<14} {contrast:>10} {:>14.6} {:>12.3e} {:>12.3e}",
                number(line, "value"),
                line["std"].as_f64().unwrap_or(0.0),
                line["ci95"].as_f64().unwrap_or(0.0)
            );
        } else {
            println!(
                "{method:<14} {property:<14} {contrast:>10} {:>14.6} {:>10.3}",
                number(line, "value"),
                number(line, "seconds")
            );
        }
    }
}

/// Prints one JSON object as a json line or as `key value` lines.
fn print_record(format: Format, line: &serde_json::Value) {
    match (format, line.as_object()) {
        (Format::Table, Some(map)) => {
            for (k, v) in map {
                println!("{k:<26} {v}");
            }
        }
        _ => println!("{line}"),
    }
}

/// Prints the bundled suites: name and description.
/// `reproduce --verify`: prints what the recomputation found; 1 when a value differs or
/// a recomputation failed.
fn verify_run(
    config: &Config,
    options: &crate::app::run::Options,
    studies: &[String],
    tolerance: f64,
) -> Result<i32> {
    let found = crate::app::verify::verify(config, options, studies, tolerance)?;
    for (name, reason) in &found.stale {
        println!("stale: {name} ({reason}; a run would recompute it)");
    }
    for name in &found.not_stored {
        println!("not stored: {name}");
    }
    for (name, error) in &found.failed {
        println!("failed: {name}: {error}");
    }
    for difference in &found.differences {
        println!("differs: {difference}");
    }
    println!(
        "verified {} cases and {} studies of {}: {} values differ, {} failed (tolerance {tolerance:e})",
        found.cases,
        found.studies,
        options.out.display(),
        found.differences.len(),
        found.failed.len()
    );
    Ok(i32::from(
        !found.differences.is_empty() || !found.failed.is_empty(),
    ))
}

fn list_suites() {
    for (name, text) in crate::app::suite::BUNDLED {
        let description = crate::app::suite::parse(text, name)
            .map(|f| f.description)
            .unwrap_or_else(|e| format!("(does not parse: {e})"));
        println!(
            "{name:<8} {}",
            description.split_whitespace().collect::<Vec<_>>().join(" ")
        );
    }
}

/// `reproduce --suite`: runs the suite, prints a summary, the failed cases and the
/// failing checks; exit code 1 when a case failed, a band failed or a value is missing.
fn run_suite(
    config: &Config,
    suite: &crate::app::suite::Suite,
    out: PathBuf,
    quick: bool,
    force: bool,
    shard: Option<harness::Shard>,
) -> Result<i32> {
    let options = crate::app::suite::SuiteOptions {
        out: out.clone(),
        quick,
        force,
        shard,
        stop: None,
    };
    let log = crate::app::suite::run_suite(config, suite, &options)?;
    println!(
        "suite {}: {} instances; {} cases computed, {} reused, {} failed in {:.1} s; results in {}",
        suite.file.name,
        log.instances,
        log.computed,
        log.reused,
        log.failed.len(),
        log.seconds,
        out.display()
    );
    for (f, e) in &log.failed {
        eprintln!("failed: {f}: {e}");
    }
    let mut code = i32::from(!log.failed.is_empty());
    if let Some(check) = &log.check {
        for v in &check.violations {
            println!("{v}");
        }
        println!(
            "{} values checked against the {} bands of the suite, {} failing",
            check.checked,
            check.profile,
            check.violations.len()
        );
        if !check.violations.is_empty() {
            code = 1;
        }
    }
    Ok(code)
}

/// For `thermal` and `elastic`: writes the command's options into `config` and returns
/// its case options and problem; `None` for the other commands.
pub fn case_command<'a>(
    command: &'a Command,
    config: &mut Config,
) -> Option<(&'a CaseArgs, Problem)> {
    let (case, problem) = match command {
        Command::Thermal { case, dem } => {
            case.apply(config);
            dem.apply(config);
            (case, Problem::Thermal)
        }
        Command::Elastic {
            case,
            test,
            top,
            dem,
        } => {
            case.apply(config);
            dem.apply(config);
            let problem = match test {
                TestKind::Tension => Problem::Tension { top: *top },
                TestKind::Shear => Problem::Shear,
            };
            (case, problem)
        }
        _ => return None,
    };
    Some((case, problem))
}

/// Draws the plane cell `cell` titled `title` into the `--figure` file `path` (in the
/// current folder when the path has none).
fn draw_microstructure(
    path: &std::path::Path,
    cell: &crate::core::microstructure::PeriodicCell,
    title: &str,
) -> Result<()> {
    draw_figure(path, |name| {
        crate::studies::microstructure::figure(cell, name, title)
    })
}

/// Renders the figure `make(file name)` into the `--figure` file `path` (in the current
/// folder when the path has none).
fn draw_figure(
    path: &std::path::Path,
    make: impl FnOnce(&str) -> crate::core::figure::Figure,
) -> Result<()> {
    let (Some(dir), Some(name)) = (path.parent(), path.file_name()) else {
        return Err(Error::invalid(format!(
            "--figure {}: not a file path",
            path.display()
        )));
    };
    let dir = if dir.as_os_str().is_empty() {
        std::path::Path::new(".")
    } else {
        dir
    };
    crate::report::render::render(&make(&name.to_string_lossy()), dir)?;
    Ok(())
}

/// The centre voxels of a box, `n` cubic voxels along x, and the voxel side (m).
fn box_voxel_image(
    geometry: &crate::core::box_cell::BoxGeometry,
    n: usize,
) -> Result<(crate::core::box_cell::VoxelImage, f64)> {
    let voxels = crate::stages::fft::VoxelGeometry::of_box(geometry, n)?;
    let sides: Vec<f64> = (0..3)
        .map(|a| voxels.periods[a] / voxels.shape[a] as f64)
        .collect();
    if sides.iter().any(|h| (h - sides[0]).abs() > 1e-9 * sides[0]) {
        return Err(Error::invalid(format!(
            "--voxels {n}: the box of periods {:?} is not a whole number of cubic voxels \
             ({:?} voxels of sides {sides:?}); write it as .json, or choose --voxels so that \
             every period is a multiple of the voxel side",
            voxels.periods, voxels.shape
        )));
    }
    let labels = voxels.centre_inside.iter().map(|&b| u8::from(b)).collect();
    Ok((
        crate::core::box_cell::VoxelImage {
            shape: voxels.shape,
            labels,
        },
        sides[0],
    ))
}

/// Runs the command line; returns the process exit code.
pub fn run(cli: Cli) -> Result<i32> {
    crate::stages::fft::progress::report_progress(cli.progress);
    let mut config = load_config(&cli.config)?;
    match cli.command {
        Command::Thermal { .. } | Command::Elastic { .. } => {
            if let Some((case, problem)) = case_command(&cli.command, &mut config) {
                run_cases(&config, case, problem)?;
            }
        }
        Command::Pack {
            packing,
            out,
            format,
        } => {
            packing.apply(&mut config);
            config.validate()?;
            let start = Instant::now();
            let cell = config.cell()?;
            let shared = crate::stages::tessellation::packed_network(
                &crate::core::context::RunContext::default(),
                &config.packing,
                cell.square_side("pack")?,
            )?;
            let (packed, network) = (&shared.0, &shared.1);
            if let Some(path) = &out {
                crate::stages::tessellation::output::write_packing_file(packed, path, Some(&cell))?;
            }
            let mut line = crate::stages::tessellation::output::pack_json_line(packed, network);
            if let Some(map) = line.as_object_mut() {
                map.insert("seconds".into(), start.elapsed().as_secs_f64().into());
            }
            print_record(format, &line);
        }
        Command::Calibrate {
            packing,
            out,
            format,
        } => {
            packing.apply(&mut config);
            config.validate()?;
            let start = Instant::now();
            let cell = config.cell()?;
            let network = crate::stages::tessellation::packed_network(
                &crate::core::context::RunContext::default(),
                &config.packing,
                cell.square_side("calibrate")?,
            )?;
            let target = crate::stages::dem::elastic::calibration_target(
                &config.dem_elastic,
                config.matrix.young,
                config.matrix.poisson,
            );
            let cal =
                crate::stages::dem::elastic::calibration::calibrate(&network.1, cell, &target)?;
            let csv = out.join("calibration.csv");
            crate::core::io::write_atomic(&csv, cal.csv().as_bytes())?;
            let png = crate::report::render::render(
                &crate::studies::dem_elastic::calibration_figure(&cal, "fig6_calibration.png"),
                &out,
            )?;
            let (slope_error, nu_spread) = cal.linearity();
            let line = serde_json::json!({
                "particles": network.0.centres.len(),
                "r_mu": cal.r_mu,
                "e_mu": cal.e_mu,
                "young": cal.young,
                "poisson": cal.poisson,
                "linearity_error": slope_error,
                "poisson_spread_over_e_mu": nu_spread,
                "grid_points": cal.grid.len(),
                "seconds": start.elapsed().as_secs_f64(),
            });
            print_record(format, &line);
            if format == Format::Table {
                println!("wrote {} and {}", csv.display(), png.display());
            }
        }
        Command::Microstructure {
            source,
            cell: cell_args,
            out,
            voxels,
            figure,
            format,
        } => {
            use crate::stages::microstructure as generate;
            let start = Instant::now();
            let mut cell_args = cell_args;
            cell_args.microstructure = Some(source.clone());
            cell_args.apply(&mut config);
            let spec = &config.cell;
            let mut line = serde_json::Map::new();
            if spec.is_solid() {
                let crate::core::case::Domain::Solid(solid) = spec.build_domain()? else {
                    return Err(Error::invalid("a box kind builds a box"));
                };
                let geometry = &solid.geometry;
                line.insert("source".into(), source.clone().into());
                line.insert("dim".into(), 3.into());
                line.insert("periods".into(), serde_json::json!(geometry.periods()));
                let what = match **geometry {
                    crate::core::box_cell::BoxGeometry::Spheres(_) => "spheres",
                    _ => "fibres",
                };
                if let Some(count) = geometry.inclusions() {
                    line.insert(what.into(), count.into());
                }
                line.insert("fraction".into(), solid.fraction().into());
                if let Some(path) = &out {
                    let extension = path
                        .extension()
                        .and_then(|e| e.to_str())
                        .map(str::to_ascii_lowercase)
                        .unwrap_or_default();
                    if !matches!(extension.as_str(), "json" | "npy" | "tif" | "tiff" | "vtk") {
                        return Err(Error::invalid(format!(
                            "--out {}: write a box as .json, or as a voxel image (.npy, .tif \
                             or .vtk)",
                            path.display()
                        )));
                    }
                    if extension == "json" {
                        let text = serde_json::to_string_pretty(&solid)
                            .map_err(|e| Error::invalid(format!("box JSON: {e}")))?;
                        crate::core::io::write_atomic(path, text.as_bytes())?;
                    } else {
                        let n = voxels.unwrap_or(match &**geometry {
                            crate::core::box_cell::BoxGeometry::Voxels(v) => v.image.shape[0],
                            _ => 64,
                        });
                        let (image, side) = box_voxel_image(geometry, n)?;
                        line.insert("voxels".into(), serde_json::json!(image.shape));
                        line.insert("voxel_fraction".into(), image.fraction().into());
                        generate::volumes::write_volume(path, &image, side)?;
                    }
                }
                if let Some(path) = &figure {
                    let title = format!(
                        "{source}: volume fraction {:.4}, the three mid-plane sections",
                        solid.fraction()
                    );
                    draw_figure(path, |name| {
                        crate::studies::microstructure::slices_figure(geometry, name, &title)
                    })?;
                }
                line.insert("seconds".into(), start.elapsed().as_secs_f64().into());
                print_record(format, &serde_json::Value::Object(line));
                return Ok(0);
            }
            let cell = match spec.microstructure {
                crate::stages::microstructure::CellKind::Plane(
                    crate::core::microstructure::Microstructure::Random,
                ) => {
                    let fraction = spec.fraction.ok_or_else(|| {
                        Error::invalid(format!("microstructure {source} needs --fraction"))
                    })?;
                    let fibres = generate::RandomFibres::new(
                        fraction,
                        spec.fibres,
                        spec.min_gap,
                        spec.geometry_seed,
                    );
                    let grown = generate::random(spec.side, &fibres)?;
                    line.insert("events".into(), grown.events.into());
                    line.insert("collisions".into(), grown.collisions.into());
                    line.insert("pressure".into(), grown.pressure.into());
                    grown.cell
                }
                _ => (*spec.build()?.geometry).clone(),
            };
            cell.validate()?;
            line.insert("source".into(), source.clone().into());
            line.insert("lx".into(), cell.lx.into());
            line.insert("ly".into(), cell.ly.into());
            if let Some(circles) = cell.circles() {
                line.insert("fibres".into(), circles.len().into());
            }
            if let Some(image) = cell.image() {
                line.insert("pixels".into(), serde_json::json!([image.nx, image.ny]));
            }
            line.insert("fraction".into(), cell.fraction().into());
            if let Some(path) = &out {
                match path.extension().and_then(|e| e.to_str()) {
                    Some("csv") => generate::files::write_csv(path, &cell)?,
                    Some("json") => generate::files::write_json(path, &cell)?,
                    _ => {
                        return Err(crate::core::error::Error::invalid(format!(
                            "--out {}: write a microstructure as .csv or .json",
                            path.display()
                        )))
                    }
                }
            }
            if let Some(path) = &figure {
                let title = format!("{source}: fraction {:.4}", cell.fraction());
                draw_microstructure(path, &cell, &title)?;
            }
            line.insert("seconds".into(), start.elapsed().as_secs_f64().into());
            print_record(format, &serde_json::Value::Object(line));
        }
        Command::Methods => {
            for m in
                crate::app::registry::registry(&config, &crate::core::context::RunContext::shared())
            {
                let problems: Vec<&str> = harness::PROBLEMS
                    .iter()
                    .filter(|p| m.supports(p))
                    .map(|p| p.name())
                    .collect();
                let dims: Vec<String> = [2, 3]
                    .into_iter()
                    .filter(|&d| m.takes_dim(d))
                    .map(|d| format!("{d}D"))
                    .collect();
                println!(
                    "{:<14} {:<6} {:<50} {:<8} {}",
                    m.id(),
                    m.row(),
                    m.description(),
                    dims.join("+"),
                    problems.join(", ")
                );
            }
        }
        Command::Config { print_default } => {
            if print_default {
                print!("{}", Config::default_toml());
            } else {
                config.validate()?;
                print!(
                    "{}",
                    toml::to_string_pretty(&config).map_err(|e| Error::invalid(e.to_string()))?
                );
            }
        }
        Command::Suites => list_suites(),
        Command::Reproduce {
            suite,
            list_suites: list,
            out,
            quick,
            extended,
            force,
            shard,
            methods,
            references,
            verify,
            studies,
            tolerance,
        } => {
            if list {
                list_suites();
                return Ok(0);
            }
            if verify {
                let options = crate::app::run::Options {
                    out: out.clone(),
                    quick,
                    extended,
                    force: false,
                    shard: None,
                    methods,
                    references,
                };
                return verify_run(&config, &options, &studies, tolerance);
            }
            let suite = match suite {
                Some(arg) => Some(crate::app::suite::Suite::load(&arg)?),
                None => None,
            };
            // A paper reproduction suite's packing seeds for the DEM rows (the
            // configuration's own `packing.seeds` first).
            if let Some(paper) = suite.as_ref().filter(|s| s.is_paper()) {
                if config.packing.seeds.is_empty() {
                    config.packing.seeds = paper.file.packing_seeds.clone();
                }
            }
            if let Some(suite) = suite.filter(|s| !s.is_paper()) {
                if !methods.is_empty() {
                    return Err(Error::invalid(
                        "--methods selects methods of the paper's reproduction; a suite lists its own methods",
                    ));
                }
                return run_suite(&config, &suite, out, quick, force, shard);
            }
            let options = crate::app::run::Options {
                out: out.clone(),
                quick,
                extended,
                force,
                shard,
                methods,
                references,
            };
            let log = crate::app::run::reproduce(&config, &options)?;
            let t = &log.phase_seconds;
            println!(
                "{} cases computed, {} reused, {} failed; {} studies computed, {} reused; cases {:.1} s, studies {:.1} s, figures {:.1} s; results in {}",
                log.computed.len(),
                log.reused.len(),
                log.failed.len(),
                log.studies_computed.len(),
                log.studies_reused.len(),
                t.cases,
                t.studies,
                t.figures,
                out.display()
            );
            if !log.failed.is_empty() {
                for (f, e) in &log.failed {
                    eprintln!("failed: {f}: {e}");
                }
                return Ok(1);
            }
        }
        Command::Merge {
            out,
            references,
            allow_partial,
            dirs,
        } => {
            crate::app::run::merge(&config, &out, &dirs, &references, allow_partial)?;
            println!("merged {} folders into {}", dirs.len(), out.display());
        }
        Command::Check { against, dir } => {
            let report = harness::check::check(&against, &dir)?;
            for v in &report.violations {
                println!("{v}");
            }
            println!(
                "{} values checked against the {} bands, {} failing (outside, missing, not finite or unreferenced)",
                report.checked,
                report.profile,
                report.violations.len()
            );
            if !report.violations.is_empty() {
                return Ok(1);
            }
        }
    }
    Ok(0)
}
