//! The DEM elastic study: VTK fields, the figures of the paper's Figs. 6-8, the
//! interface-rule sweeps, static against explicit, and the report section.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::Setup;
use crate::core::case::{Case, Problem, TopEdge};
use crate::core::choice::Choice;
use crate::core::error::Result;
use crate::core::method::Artifacts;
use crate::stages::dem::elastic::vtk::write_vtk_cells;
use crate::stages::dem::elastic::{
    cached_network, calibrate, calibration_target, case_parameters, solve_network, Calibration,
    ElasticSolver, InterfaceRule, StaticSolver,
};
use crate::stages::tessellation::Network;

/// Fig. 7: the discrete single-inclusion model, particles coloured by phase.
fn plot_model(network: &Network, case: &Case, path: &Path) -> Result<()> {
    let err = crate::core::plot::plot_err("single-inclusion model");
    let px = 800u32;
    crate::core::plot::save_png(path, px, px + 40, |root| {
        let root = root
            .titled("Discrete single-inclusion model", ("sans-serif", 22))
            .map_err(&err)?;
        let scale = px as f64 / network.side;
        for (k, c) in network.centres.iter().enumerate() {
            let color = if case.cell.in_fibre(c[0], c[1]) {
                RGBColor(200, 60, 40)
            } else {
                RGBColor(70, 110, 190)
            };
            let centre = (
                (c[0] * scale) as i32,
                ((network.side - c[1]) * scale) as i32,
            );
            let r = (network.radii[k] * scale).max(1.0) as i32;
            root.draw(&Circle::new(centre, r, color.filled()))
                .map_err(&err)?;
        }
        let [cx, cy] = case.cell.centre();
        root.draw(&Circle::new(
            ((cx * scale) as i32, ((network.side - cy) * scale) as i32),
            (case.cell.fibre_radius * scale) as i32,
            BLACK.stroke_width(2),
        ))
        .map_err(&err)?;
        Ok(())
    })
}

/// The interface rules compared in the sweep, in column order.
const RULES: [InterfaceRule; 3] = [
    InterfaceRule::Series,
    InterfaceRule::Harmonic,
    InterfaceRule::MatrixBound,
];

/// One sweep row: contrast, normalized E and G for each rule of [`RULES`], Mori-Tanaka,
/// and nu* with the configured rule.
struct Row {
    contrast: f64,
    young: [f64; 3],
    shear: [f64; 3],
    poisson: f64,
    young_mt: f64,
    shear_mt: f64,
}

fn plot_sweep(rows: &[Row], shear: bool, path: &Path) -> Result<()> {
    let err = crate::core::plot::plot_err("modulus versus contrast");
    // The three rules, then Mori-Tanaka.
    let pick = |r: &Row| {
        let (dem, mt) = if shear {
            (r.shear, r.shear_mt)
        } else {
            (r.young, r.young_mt)
        };
        [dem[0], dem[1], dem[2], mt]
    };
    let what = if shear { "G*/G_m" } else { "E*/E_m" };
    crate::core::plot::save_png(path, 1400, 600, |root| {
        let panels = root.split_horizontally(700);
        for (panel, low) in [(&panels.0, true), (&panels.1, false)] {
            let sel: Vec<&Row> = rows
                .iter()
                .filter(|r| {
                    if low {
                        r.contrast <= 1.0
                    } else {
                        r.contrast >= 1.0
                    }
                })
                .collect();
            if sel.len() < 2 {
                continue;
            }
            let cmin = sel.iter().map(|r| r.contrast).fold(f64::INFINITY, f64::min);
            let cmax = sel.iter().map(|r| r.contrast).fold(0.0, f64::max);
            let vals: Vec<f64> = sel.iter().flat_map(|r| pick(r)).collect();
            let vmin = vals.iter().cloned().fold(f64::INFINITY, f64::min);
            let vmax = vals.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let pad = 0.05 * (vmax - vmin).max(1e-3);
            let mut chart = ChartBuilder::on(panel)
                .caption(
                    format!("{what}, {}", if low { "c <= 1" } else { "c >= 1" }),
                    ("sans-serif", 24),
                )
                .margin(15)
                .x_label_area_size(45)
                .y_label_area_size(60)
                .build_cartesian_2d((cmin..cmax).log_scale(), (vmin - pad)..(vmax + pad))
                .map_err(&err)?;
            chart
                .configure_mesh()
                .x_desc("contrast c = E_i / E_m")
                .y_desc(what)
                .draw()
                .map_err(&err)?;
            let lines: [(String, RGBColor); 4] = [
                (format!("DEM ({})", RULES[0].choice_name()), RED),
                (format!("DEM ({})", RULES[1].choice_name()), GREEN),
                (format!("DEM ({})", RULES[2].choice_name()), MAGENTA),
                ("Mori-Tanaka".to_string(), BLUE),
            ];
            for (idx, (name, color)) in lines.into_iter().enumerate() {
                let pts: Vec<(f64, f64)> = sel.iter().map(|r| (r.contrast, pick(r)[idx])).collect();
                chart
                    .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
                    .map_err(&err)?
                    .label(name)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                    });
                if idx < RULES.len() {
                    chart
                        .draw_series(pts.iter().map(|&p| Circle::new(p, 4, color.filled())))
                        .map_err(&err)?;
                }
            }
            chart
                .configure_series_labels()
                .position(if low {
                    SeriesLabelPosition::UpperLeft
                } else {
                    SeriesLabelPosition::LowerRight
                })
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()
                .map_err(&err)?;
        }
        Ok(())
    })
}

/// The stage's files for the report: `calibration.csv`, `fig6_calibration.png`,
/// `fig7_single_inclusion.png`, `dem_elastic_rules_young.png`, `dem_elastic_rules_shear.png`,
/// `dem_elastic_moduli.csv`, `dem_elastic_tension_c10.vtk` and a Markdown section.
pub fn artifacts(config: &Setup, out: &Path, quick: bool) -> Result<Artifacts> {
    let network = cached_network(&config.packing, config.cell.side)?;
    artifacts_for_network(config, &network.1, out, quick)
}

/// [`artifacts`] on a given network (the packing stage skipped).
pub fn artifacts_for_network(
    config: &Setup,
    network: &Network,
    out: &Path,
    quick: bool,
) -> Result<Artifacts> {
    let cfg = &config.dem_elastic;
    let cell = config.cell();
    let matrix = config.matrix();
    std::fs::create_dir_all(out).map_err(|e| crate::core::error::Error::io(out, e))?;
    let target = calibration_target(cfg, matrix.young, matrix.poisson);
    let cal: Calibration = calibrate(network, cell, &target)?;
    let mut files: Vec<PathBuf> = Vec::new();
    let csv_path = out.join("calibration.csv");
    crate::core::io::write_atomic(&csv_path, cal.csv().as_bytes())?;
    files.push(csv_path);
    let fig6 = out.join("fig6_calibration.png");
    plot_calibration(&cal, &fig6)?;
    files.push(fig6);
    let case10 = config.case(
        Problem::Tension {
            top: TopEdge::Plane,
        },
        10.0,
    )?;
    let fig7 = out.join("fig7_single_inclusion.png");
    plot_model(network, &case10, &fig7)?;
    files.push(fig7);

    // Sweeps: tension (plane) and shear, every interface rule, static solver.
    let problems = [Problem::Tension { top: cfg.top }, Problem::Shear];
    let mut values = vec![[[0.0f64; 3]; 2]; config.contrasts.len()];
    let mut poisson = vec![0.0; config.contrasts.len()];
    for (pi, &problem) in problems.iter().enumerate() {
        let base = config.case(problem, 1.0)?;
        let params = case_parameters(&base, &cal, InterfaceRule::Series)?;
        let first = solve_network(network, &base, &params, cfg, ElasticSolver::Static, None)?;
        let prep = (
            first.constraints.clone(),
            StaticSolver::new(&first.lattice, &first.constraints)?,
        );
        for (ri, rule) in RULES.into_iter().enumerate() {
            for (k, &c) in config.contrasts.iter().enumerate() {
                let case = config.case(problem, c)?;
                let params = case_parameters(&case, &cal, rule)?;
                let sol = solve_network(
                    network,
                    &case,
                    &params,
                    cfg,
                    ElasticSolver::Static,
                    Some(&prep),
                )?;
                let eff = sol.effective(&case)?;
                values[k][pi][ri] = eff.values[0].1;
                let configured = rule == cfg.interface;
                if pi == 0 && configured {
                    poisson[k] = sol.measured.poisson;
                }
                if pi == 0 && configured && c == 10.0 {
                    let vtk = out.join("dem_elastic_tension_c10.vtk");
                    write_vtk_cells(&sol, Some(network), &vtk)?;
                    files.push(vtk);
                }
            }
        }
    }
    let f = cell.fraction();
    let rows: Vec<Row> = config
        .contrasts
        .iter()
        .enumerate()
        .map(|(k, &c)| {
            let case = config.case(Problem::Shear, c).expect("validated contrast");
            let mt = crate::stages::analytic::mori_tanaka(&case.matrix, &case.inclusion, f);
            Row {
                contrast: c,
                young: values[k][0],
                shear: values[k][1],
                poisson: poisson[k],
                young_mt: mt.young() / matrix.young,
                shear_mt: mt.shear / matrix.shear(),
            }
        })
        .collect();
    let names = RULES.map(|r| r.choice_name().replace('-', "_"));
    let mut table = String::from("contrast");
    for what in ["young", "shear"] {
        for n in &names {
            let _ = write!(table, ",{what}_{n}");
        }
        let _ = write!(table, ",{what}_mori_tanaka");
    }
    let _ = writeln!(
        table,
        ",poisson_{}",
        cfg.interface.choice_name().replace('-', "_")
    );
    for r in &rows {
        let _ = write!(table, "{}", r.contrast);
        for (dem, mt) in [(r.young, r.young_mt), (r.shear, r.shear_mt)] {
            for v in dem.iter().chain([&mt]) {
                let _ = write!(table, ",{v:.6}");
            }
        }
        let _ = writeln!(table, ",{:.6}", r.poisson);
    }
    let tpath = out.join("dem_elastic_moduli.csv");
    crate::core::io::write_atomic(&tpath, table.as_bytes())?;
    files.push(tpath);
    let fig8 = out.join("dem_elastic_rules_young.png");
    plot_sweep(&rows, false, &fig8)?;
    files.push(fig8);
    let fig8s = out.join("dem_elastic_rules_shear.png");
    plot_sweep(&rows, true, &fig8s)?;
    files.push(fig8s);

    // Static against explicit on the homogeneous tests.
    let mut agreement = String::new();
    for problem in [Problem::Tension { top: cfg.top }, Problem::Shear] {
        let case = config.case(problem, if quick { 1.0 } else { 10.0 })?;
        let params = case_parameters(&case, &cal, cfg.interface)?;
        let s = solve_network(network, &case, &params, cfg, ElasticSolver::Static, None)?;
        let x = solve_network(network, &case, &params, cfg, ElasticSolver::Explicit, None)?;
        let xr = x
            .explicit
            .as_ref()
            .map(|r| (r.steps, r.seconds))
            .unwrap_or_default();
        let _ = writeln!(
            agreement,
            "| {} | {} | {:.6} | {:.6} | {:.2e} | {} | {:.2} |",
            problem.name(),
            case.contrast,
            s.measured.modulus * 1e-9,
            x.measured.modulus * 1e-9,
            ((x.measured.modulus - s.measured.modulus) / s.measured.modulus).abs(),
            xr.0,
            xr.1
        );
    }

    let (ratio_spread, nu_spread) = cal.linearity();
    let fit = cal.poisson_fit();
    let mut md = String::new();
    let _ = writeln!(
        md,
        "## DEM elasticity: beam lattice (paper eqs. 6-9, Figs. 6-8)\n"
    );
    let _ = writeln!(
        md,
        "Packing: {} particles, {} bonds. Interface rule of the tables: `{}`; edges are the particles whose Voronoi cell has a face on the wall; gauge lengths between the edges' mean centre lines.\n",
        network.centres.len(),
        network.bonds.len(),
        cfg.interface.choice_name()
    );
    let _ = writeln!(md, "### Calibration (Fig. 6)\n");
    let _ = writeln!(
        md,
        "Calibrated r_mu = {:.6}, E_mu = {:.4} GPa, giving E_M = {:.4} GPa and nu_M = {:.5} (targets {:.1} GPa, {}), {} inversion solves.\n",
        cal.r_mu,
        cal.e_mu * 1e-9,
        cal.young * 1e-9,
        cal.poisson,
        matrix.young * 1e-9,
        matrix.poisson,
        cal.evaluations
    );
    let _ = writeln!(
        md,
        "Relations measured: E_M / E_mu is constant over E_mu at fixed r_mu (largest relative spread {ratio_spread:.1e}): E_M is exactly proportional to E_mu, as a linear lattice must be (the paper's 'quadratic in E_mu' is not what we find); nu_M does not depend on E_mu (spread {nu_spread:.1e}) and decreases with r_mu, least-squares nu_M ~ {:.4} {:+.4} r_mu {:+.4} r_mu^2.\n",
        fit[0], fit[1], fit[2]
    );
    let _ = writeln!(
        md,
        "![calibration](fig6_calibration.png)\n\n![model](fig7_single_inclusion.png)\n"
    );
    let _ = writeln!(md, "### Moduli versus contrast (Fig. 8)\n");
    let _ = write!(md, "| c |");
    for what in ["E*/E_m", "G*/G_m"] {
        for rule in RULES {
            let _ = write!(md, " {what} {} |", rule.choice_name());
        }
        let _ = write!(md, " {what} MT |");
    }
    let _ = writeln!(md, " nu* ({}) |", cfg.interface.choice_name());
    let _ = writeln!(md, "|---{}|", "|---".repeat(2 * (RULES.len() + 1) + 1));
    for r in &rows {
        let _ = write!(md, "| {} |", r.contrast);
        for (dem, mt) in [(r.young, r.young_mt), (r.shear, r.shear_mt)] {
            for v in dem.iter().chain([&mt]) {
                let _ = write!(md, " {v:.4} |");
            }
        }
        let _ = writeln!(md, " {:.4} |", r.poisson);
    }
    let _ = writeln!(
        md,
        "\n![Young](dem_elastic_rules_young.png)\n\n![shear](dem_elastic_rules_shear.png)\n"
    );
    let _ = writeln!(md, "### Static against explicit solver\n");
    let _ = writeln!(
        md,
        "| test | c | static (GPa) | explicit (GPa) | rel. diff. | steps | seconds |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    md.push_str(&agreement);
    let _ = writeln!(
        md,
        "\nExplicit: damping ratio {}, ramp {} periods, tolerance {:.0e} on residual / reaction.",
        cfg.damping_ratio, cfg.ramp_periods, cfg.explicit_tolerance
    );
    Ok(Artifacts { files, report: md })
}

/// The two panels of the paper's Fig. 6: (a) E_M versus E_mu for each r_mu (log-log),
/// (b) nu_M versus r_mu, with the calibrated point marked.
pub fn plot_calibration(cal: &Calibration, path: &Path) -> Result<()> {
    let err = crate::core::plot::plot_err("calibration figure");
    let mut rs: Vec<f64> = cal.grid.iter().map(|p| p.r_mu).collect();
    rs.sort_by(f64::total_cmp);
    rs.dedup();
    let e0 = cal.grid.first().map(|p| p.e_mu).unwrap_or(1.0);
    crate::core::plot::save_png(path, 1400, 600, |root| {
        let (left, right) = root.split_horizontally(700);
        let emin = cal
            .grid
            .iter()
            .map(|p| p.e_mu)
            .fold(f64::INFINITY, f64::min)
            * 1e-9;
        let emax = cal.grid.iter().map(|p| p.e_mu).fold(0.0, f64::max) * 1e-9;
        let ymin = cal
            .grid
            .iter()
            .map(|p| p.young)
            .fold(f64::INFINITY, f64::min)
            * 1e-9;
        let ymax = cal.grid.iter().map(|p| p.young).fold(0.0, f64::max) * 1e-9;
        let mut chart = ChartBuilder::on(&left)
            .caption("(a) E_M versus E_mu", ("sans-serif", 24))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(65)
            .build_cartesian_2d(
                (emin * 0.8..emax * 1.25).log_scale(),
                (ymin * 0.8..ymax * 1.25).log_scale(),
            )
            .map_err(&err)?;
        chart
            .configure_mesh()
            .x_desc("E_mu (GPa)")
            .y_desc("E_M (GPa)")
            .draw()
            .map_err(&err)?;
        for (k, &r) in rs.iter().enumerate() {
            let color = Palette99::pick(k).to_rgba();
            let mut pts: Vec<(f64, f64)> = cal
                .grid
                .iter()
                .filter(|p| p.r_mu == r)
                .map(|p| (p.e_mu * 1e-9, p.young * 1e-9))
                .collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            chart
                .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
                .map_err(&err)?
                .label(format!("r_mu = {r}"))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))
                .map_err(&err)?;
        }
        chart
            .draw_series(std::iter::once(Cross::new(
                (cal.e_mu * 1e-9, cal.young * 1e-9),
                8,
                BLACK.stroke_width(2),
            )))
            .map_err(&err)?;
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(&err)?;
        let mut nus: Vec<(f64, f64)> = cal
            .grid
            .iter()
            .filter(|p| p.e_mu == e0)
            .map(|p| (p.r_mu, p.poisson))
            .collect();
        nus.sort_by(|a, b| a.0.total_cmp(&b.0));
        let nmin = nus.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
        let nmax = nus.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
        let pad = 0.05 * (nmax - nmin).max(1e-3);
        let mut chart = ChartBuilder::on(&right)
            .caption("(b) nu_M versus r_mu", ("sans-serif", 24))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(65)
            .build_cartesian_2d(0.0..1.0, (nmin - pad)..(nmax + pad))
            .map_err(&err)?;
        chart
            .configure_mesh()
            .x_desc("r_mu")
            .y_desc("nu_M")
            .draw()
            .map_err(&err)?;
        chart
            .draw_series(LineSeries::new(nus.clone(), BLUE.stroke_width(2)))
            .map_err(&err)?;
        chart
            .draw_series(nus.iter().map(|&p| Circle::new(p, 4, BLUE.filled())))
            .map_err(&err)?;
        chart
            .draw_series(std::iter::once(Cross::new(
                (cal.r_mu, cal.poisson),
                8,
                RED.stroke_width(2),
            )))
            .map_err(&err)?;
        Ok(())
    })
}
