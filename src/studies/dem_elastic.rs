//! The DEM elastic study: VTK fields, the figures of the paper's Figs. 6-8, the
//! interface-rule sweeps, static against explicit, and the report section.

/// This file, whose code fingerprint keys the study's stored record.
pub const SOURCE: &str = file!();

use crate::core::table::{Entry, Format, Table};
use std::fmt::Write as _;

use rayon::prelude::*;

use super::{Setup, StudyInput, StudyOutput};
use crate::core::case::{Cell, Problem, Property, TopEdge};
use crate::core::choice::Choice;
use crate::core::error::Result;
use crate::core::figure::{series_colour, Axis, Corner, Figure, Layer, Marker, Panel, BLACK};
use crate::stages::dem::elastic::vtk::write_vtk_cells;
use crate::stages::dem::elastic::{
    cached_calibration, calibration_target, case_parameters, solve_network, Calibration,
    ElasticSolver, InterfaceRule, StaticSolver,
};
use crate::stages::tessellation::{packed_network, Network};

/// Contrast of the tension field written as VTK.
const FIELD_CONTRAST: f64 = 10.0;

/// Fig. 7 as `file`: the discrete single-inclusion model, particles coloured by phase,
/// the fibre boundary in black.
fn model_figure(network: &Network, cell: &Cell, file: &str) -> Figure {
    let fills = network
        .centres
        .iter()
        .map(|c| {
            if cell.inclusion_at(c[0], c[1]) {
                [200, 60, 40]
            } else {
                [70, 110, 190]
            }
        })
        .collect();
    let side = network.side;
    let mut layers = vec![Layer::Disks {
        centres: network.centres.clone(),
        radii: network.radii.clone(),
        fills,
        outline: None,
    }];
    layers.extend(crate::studies::microstructure::fibre_outlines(
        &cell.geometry,
        BLACK,
        2,
    ));
    Figure::new(
        file,
        800,
        840,
        vec![Panel::map(
            "Discrete single-inclusion model",
            [0.0, side],
            [0.0, side],
            layers,
        )],
    )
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

/// The rule sweeps as `file`: E*/E_m (or G*/G_m when `shear`) against the contrast for
/// each rule and Mori-Tanaka, c <= 1 (left) and c >= 1 (right).
fn sweep_figure(rows: &[Row], shear: bool, file: &str) -> Figure {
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
    let mut panels = Vec::new();
    for low in [true, false] {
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
        let names = [
            format!("DEM ({})", RULES[0].choice_name()),
            format!("DEM ({})", RULES[1].choice_name()),
            format!("DEM ({})", RULES[2].choice_name()),
            "Mori-Tanaka".to_string(),
        ];
        let mut layers = Vec::new();
        for (idx, name) in names.iter().enumerate() {
            let colour = series_colour(idx);
            let pts: Vec<[f64; 2]> = sel.iter().map(|r| [r.contrast, pick(r)[idx]]).collect();
            layers.push(Layer::labelled_line(name, pts.clone(), colour, 2));
            if idx < RULES.len() {
                layers.push(Layer::markers(pts, colour, 4, Marker::Dot));
            }
        }
        panels.push(Panel::chart(
            &format!("{what}, {}", if low { "c <= 1" } else { "c >= 1" }),
            Axis::log("contrast c = E_i / E_m", cmin, cmax),
            Axis::fit(what, sel.iter().flat_map(|r| pick(r)), 0.05),
            layers,
            if low {
                Corner::UpperLeft
            } else {
                Corner::LowerRight
            },
        ));
    }
    Figure::new(file, 1400, 600, panels)
}

/// What the study depends on: the cell, the phases, the sweep, the packing, the DEM
/// elastic settings and the profile.
pub fn settings(setup: &Setup, quick: bool) -> serde_json::Value {
    serde_json::json!({
        "cell": setup.cell,
        "matrix": setup.matrix,
        "inclusion_poisson": setup.inclusion_poisson,
        "contrasts": setup.contrasts,
        "packing": setup.packing,
        "dem_elastic": setup.dem_elastic,
        "quick": quick,
    })
}

/// `calibration.csv`, Figs. 6-7, the interface-rule sweeps of tension and shear (the
/// table's rule taken from the case records when they hold it) with
/// `dem_elastic_moduli.csv` and their figures, `dem_elastic_tension_c10.vtk`, static
/// against explicit, and the report section.
pub fn run(input: &StudyInput<'_>) -> Result<StudyOutput> {
    let setup = input.setup;
    let shared = packed_network(
        input.context,
        &setup.packing,
        setup.cell.square_side("dem")?,
    )?;
    let target = calibration_target(&setup.dem_elastic, setup.matrix.young, setup.matrix.poisson);
    let cal = cached_calibration(
        input.context,
        &crate::core::context::key_of(&setup.packing),
        &shared.1,
        &setup.cell,
        &target,
    )?;
    study_on(input, &shared.1, &cal)
}

/// [`run`] on a given network and its calibration `cal`.
pub fn study_on(
    input: &StudyInput<'_>,
    network: &Network,
    cal: &Calibration,
) -> Result<StudyOutput> {
    let config = input.setup;
    let cfg = &config.dem_elastic;
    let cell = config.cell();
    let matrix = config.matrix();
    let quick = input.quick;
    let mut output = StudyOutput::default();
    output.write(input, "calibration.csv", cal.csv().as_bytes())?;
    output
        .figures
        .push(calibration_figure(cal, "fig6_calibration.png"));
    let case10 = config.case(
        Problem::Tension {
            top: TopEdge::Plane,
        },
        10.0,
    )?;
    output.figures.push(model_figure(
        network,
        case10.plane()?,
        "fig7_single_inclusion.png",
    ));

    // Sweeps: tension (plane) and shear, every interface rule, static solver.
    let problems = [Problem::Tension { top: cfg.top }, Problem::Shear];
    let mut values = vec![[[0.0f64; 3]; 2]; config.contrasts.len()];
    let mut poisson = vec![0.0; config.contrasts.len()];
    for (pi, &problem) in problems.iter().enumerate() {
        let base = config.case(problem, 1.0)?;
        let params = case_parameters(&base, cal, InterfaceRule::Series)?;
        let first = solve_network(network, &base, &params, cfg, ElasticSolver::Static, None)?;
        let prep = (
            first.constraints.clone(),
            StaticSolver::new(&first.lattice, &first.constraints)?,
        );
        for (ri, rule) in RULES.into_iter().enumerate() {
            for (k, &c) in config.contrasts.iter().enumerate() {
                let configured = rule == cfg.interface;
                // The table's own sweep, from the case records.
                // (Not a mean over several packings: the study solves one packing.)
                let stored = crate::core::results::find(input.results, "dem", problem, c)
                    .filter(|r| r.is_single_packing(config.packing.seed))
                    .filter(|_| configured && cfg.solver == ElasticSolver::Static)
                    .and_then(|r| Some((r.value(problem.properties()[0])?, r)));
                if let Some((value, record)) = stored {
                    values[k][pi][ri] = value;
                    if pi == 0 {
                        poisson[k] = record.value(Property::Poisson).unwrap_or(f64::NAN);
                    }
                    if !(pi == 0 && c == FIELD_CONTRAST) {
                        continue;
                    }
                }
                let case = config.case(problem, c)?;
                let params = case_parameters(&case, cal, rule)?;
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
                if pi == 0 && configured {
                    poisson[k] = sol.measured.poisson;
                }
                if pi == 0 && configured && c == FIELD_CONTRAST {
                    let vtk = input.out.join("dem_elastic_tension_c10.vtk");
                    write_vtk_cells(&sol, Some(network), &vtk)?;
                    output.add_paths([vtk]);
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
    output.write(input, "dem_elastic_moduli.csv", table.as_bytes())?;
    output
        .figures
        .push(sweep_figure(&rows, false, "dem_elastic_rules_young.png"));
    output
        .figures
        .push(sweep_figure(&rows, true, "dem_elastic_rules_shear.png"));

    // Static against explicit on the homogeneous tests (both tests at once).
    let lines: Vec<Vec<Entry>> = [Problem::Tension { top: cfg.top }, Problem::Shear]
        .par_iter()
        .map(|&problem| -> Result<Vec<Entry>> {
            let case = config.case(problem, if quick { 1.0 } else { 10.0 })?;
            let params = case_parameters(&case, cal, cfg.interface)?;
            let s = solve_network(network, &case, &params, cfg, ElasticSolver::Static, None)?;
            let x = solve_network(network, &case, &params, cfg, ElasticSolver::Explicit, None)?;
            let (steps, seconds) = x
                .explicit
                .as_ref()
                .map(|r| (r.steps, r.seconds))
                .unwrap_or_default();
            Ok(vec![
                Entry::text(problem.name()),
                Entry::number(case.contrast, Format::Plain),
                Entry::number(s.measured.modulus * 1e-9, Format::Fixed(6)),
                Entry::number(x.measured.modulus * 1e-9, Format::Fixed(6)),
                Entry::number(
                    ((x.measured.modulus - s.measured.modulus) / s.measured.modulus).abs(),
                    Format::Scientific(2),
                ),
                Entry::number(steps as f64, Format::Plain),
                Entry::number(seconds, Format::Fixed(2)),
            ])
        })
        .collect::<Result<_>>()?;
    let mut agreement = Table::new(
        "dem_elastic_static_explicit",
        [
            "test",
            "c",
            "static (GPa)",
            "explicit (GPa)",
            "rel. diff.",
            "steps",
            "seconds",
        ],
    );
    for line in lines {
        agreement.push(line);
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
    let mut headers = vec!["c".to_string()];
    for what in ["E*/E_m", "G*/G_m"] {
        for rule in RULES {
            headers.push(format!("{what} {}", rule.choice_name()));
        }
        headers.push(format!("{what} MT"));
    }
    headers.push(format!("nu* ({})", cfg.interface.choice_name()));
    let mut moduli = Table::new("dem_elastic_moduli", headers);
    for r in &rows {
        let mut row = vec![Entry::number(r.contrast, Format::Plain)];
        for (dem, mt) in [(r.young, r.young_mt), (r.shear, r.shear_mt)] {
            for v in dem.iter().chain([&mt]) {
                row.push(Entry::number(*v, Format::Fixed(4)));
            }
        }
        row.push(Entry::number(r.poisson, Format::Fixed(4)));
        moduli.push(row);
    }
    md.push_str(&output.table(moduli));
    let _ = writeln!(
        md,
        "\n![Young](dem_elastic_rules_young.png)\n\n![shear](dem_elastic_rules_shear.png)\n"
    );
    let _ = writeln!(md, "### Static against explicit solver\n");
    md.push_str(&output.table(agreement));
    let _ = writeln!(
        md,
        "\nExplicit: damping ratio {}, ramp {} periods, tolerance {:.0e} on residual / reaction.",
        cfg.damping_ratio, cfg.ramp_periods, cfg.explicit_tolerance
    );
    output.report = md;
    Ok(output)
}

/// The two panels of the paper's Fig. 6 as `file`: (a) E_M versus E_mu for each r_mu
/// (log-log, GPa), (b) nu_M versus r_mu, with the calibrated point marked.
pub fn calibration_figure(cal: &Calibration, file: &str) -> Figure {
    let mut rs: Vec<f64> = cal.grid.iter().map(|p| p.r_mu).collect();
    rs.sort_by(f64::total_cmp);
    rs.dedup();
    let e0 = cal.grid.first().map(|p| p.e_mu).unwrap_or(1.0);
    let fold = |f: fn(&crate::stages::dem::elastic::calibration::CalibrationPoint) -> f64| {
        cal.grid
            .iter()
            .map(f)
            .fold((f64::INFINITY, 0.0_f64), |(a, b), v| (a.min(v), b.max(v)))
    };
    let (emin, emax) = fold(|p| p.e_mu * 1e-9);
    let (ymin, ymax) = fold(|p| p.young * 1e-9);
    let mut moduli = Vec::new();
    for (k, &r) in rs.iter().enumerate() {
        let mut pts: Vec<[f64; 2]> = cal
            .grid
            .iter()
            .filter(|p| p.r_mu == r)
            .map(|p| [p.e_mu * 1e-9, p.young * 1e-9])
            .collect();
        pts.sort_by(|a, b| a[0].total_cmp(&b[0]));
        let colour = series_colour(k);
        moduli.push(Layer::labelled_line(
            &format!("r_mu = {r}"),
            pts.clone(),
            colour,
            2,
        ));
        moduli.push(Layer::markers(pts, colour, 3, Marker::Dot));
    }
    moduli.push(Layer::markers(
        vec![[cal.e_mu * 1e-9, cal.young * 1e-9]],
        BLACK,
        8,
        Marker::Cross,
    ));
    let mut nus: Vec<[f64; 2]> = cal
        .grid
        .iter()
        .filter(|p| p.e_mu == e0)
        .map(|p| [p.r_mu, p.poisson])
        .collect();
    nus.sort_by(|a, b| a[0].total_cmp(&b[0]));
    let blue = series_colour(0);
    let ratio = vec![
        Layer::line(nus.clone(), blue, 2),
        Layer::markers(nus.clone(), blue, 4, Marker::Dot),
        Layer::markers(
            vec![[cal.r_mu, cal.poisson]],
            series_colour(1),
            8,
            Marker::Cross,
        ),
    ];
    Figure::new(
        file,
        1400,
        600,
        vec![
            Panel::chart(
                "(a) E_M versus E_mu",
                Axis::log("E_mu (GPa)", emin * 0.8, emax * 1.25),
                Axis::log("E_M (GPa)", ymin * 0.8, ymax * 1.25),
                moduli,
                Corner::UpperLeft,
            ),
            Panel::chart(
                "(b) nu_M versus r_mu",
                Axis::linear("r_mu", 0.0, 1.0),
                Axis::fit("nu_M", nus.iter().map(|p| p[1]), 0.05),
                ratio,
                Corner::UpperLeft,
            ),
        ],
    )
}
