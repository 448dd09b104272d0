//! Figures, CSV, VTK and the report section of the DEM thermal stage: the homogeneous
//! plate of case A (paper eq. 11) in transient and steady state, both boundary rules, the
//! paper's Fig. 4a (transient profiles against the analytic series at the profile times)
//! and Fig. 4b (heat-flux density over the Voronoi cells), and one inclusion field.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::Setup;
use crate::core::case::{Case, Problem};
use crate::core::choice::Choice;
use crate::core::error::Result;
use crate::core::io::{cell_type, write_atomic, Field, UnstructuredGrid};
use crate::core::method::Artifacts;
use crate::core::plot::{plot_err, save_png};
use crate::stages::analytic::perrins_conductivity;
use crate::stages::analytic::transient::SlabProblem;
use crate::stages::dem::thermal::{
    bond_phases, build_network, flux_summary, solve_steady, solve_transient, transient_settings,
    BoundaryRule, FluxSummary, InterfaceRule, ThermalNetwork, TransientRun,
};
use crate::stages::tessellation::Network;

/// Contrast of the inclusion field written beside the homogeneous one.
pub const FIELD_CONTRAST: f64 = 10.0;

/// Error of a transient field against the analytic series at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProfileError {
    /// Time (s).
    pub time: f64,
    /// max_i |T_i - T(y_i, t)| (K).
    pub max: f64,
    /// Root mean square over the particles (K).
    pub rms: f64,
}

/// Errors of the recorded fields of `run` against `slab` at the particle heights.
pub fn profile_errors(
    net: &ThermalNetwork,
    run: &TransientRun,
    slab: &SlabProblem,
) -> Vec<ProfileError> {
    run.profiles
        .iter()
        .map(|(time, field)| {
            let (mut max, mut sq) = (0.0f64, 0.0);
            for (c, t) in net.centres.iter().zip(field) {
                let d = t - slab.temperature(c[1], *time);
                max = max.max(d.abs());
                sq += d * d;
            }
            ProfileError {
                time: *time,
                max,
                rms: (sq / field.len() as f64).sqrt(),
            }
        })
        .collect()
}

fn network_of(
    net: &Network,
    case: &Case,
    config: &Setup,
    boundary: BoundaryRule,
) -> Result<ThermalNetwork> {
    let h = &config.homogeneous_test;
    ThermalNetwork::build(
        net,
        &bond_phases(net, case),
        case,
        config.dem_thermal.interface,
        boundary,
        h.t_bottom,
        h.t_top,
    )
}

/// VTK of the Voronoi cells with temperature, flux density and |flux| as cell data.
pub fn write_vtk(
    path: &Path,
    net: &Network,
    temperatures: &[f64],
    flux: &FluxSummary,
    title: &str,
) -> Result<()> {
    let mut grid = UnstructuredGrid::default();
    for cell in &net.cells {
        let start = grid.points.len();
        grid.points
            .extend(cell.polygon.iter().map(|p| [p[0], p[1], 0.0]));
        grid.push_cell(cell_type::POLYGON, (start..grid.points.len()).collect());
    }
    grid.cell_data
        .push(("temperature".into(), Field::Scalar(temperatures.to_vec())));
    grid.cell_data.push((
        "heat_flux_density".into(),
        Field::Vector(
            flux.particle_flux
                .iter()
                .map(|f| [f[0], f[1], 0.0])
                .collect(),
        ),
    ));
    grid.cell_data.push((
        "heat_flux_magnitude".into(),
        Field::Scalar(
            flux.particle_flux
                .iter()
                .map(|f| f[0].hypot(f[1]))
                .collect(),
        ),
    ));
    grid.write(path, title)
}

/// A blue-white-red colour for s in [0, 1].
fn colour(s: f64) -> RGBColor {
    let s = s.clamp(0.0, 1.0);
    let lerp = |a: f64, b: f64, t: f64| (a + (b - a) * t).round() as u8;
    if s < 0.5 {
        let t = s / 0.5;
        RGBColor(
            lerp(40.0, 245.0, t),
            lerp(70.0, 245.0, t),
            lerp(190.0, 245.0, t),
        )
    } else {
        let t = (s - 0.5) / 0.5;
        RGBColor(
            lerp(245.0, 200.0, t),
            lerp(245.0, 40.0, t),
            lerp(245.0, 40.0, t),
        )
    }
}

/// Fig. 4b: |phi_i| over the Voronoi cells, with a colour bar.
pub fn plot_flux_field(path: &Path, net: &Network, flux: &FluxSummary, title: &str) -> Result<()> {
    let mags: Vec<f64> = flux
        .particle_flux
        .iter()
        .map(|f| f[0].hypot(f[1]))
        .collect();
    let lo = mags.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = mags.iter().cloned().fold(0.0, f64::max);
    let span = if hi > lo { hi - lo } else { 1.0 };
    let l = net.side * 100.0;
    let name = path.display().to_string();
    // The bar panel holds the label area and a bar of at least 50 pixels.
    save_png(path, 940, 780, |root| {
        let (left, right) = root.split_horizontally(760);
        let mut chart = ChartBuilder::on(&left)
            .caption(title, ("sans-serif", 20))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(45)
            .build_cartesian_2d(0.0..l, 0.0..l)
            .map_err(plot_err(&name))?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x (cm)")
            .y_desc("y (cm)")
            .draw()
            .map_err(plot_err(&name))?;
        for (cell, m) in net.cells.iter().zip(&mags) {
            let pts: Vec<(f64, f64)> = cell
                .polygon
                .iter()
                .map(|p| (p[0] * 100.0, p[1] * 100.0))
                .collect();
            chart
                .draw_series(std::iter::once(Polygon::new(
                    pts,
                    colour((m - lo) / span).filled(),
                )))
                .map_err(plot_err(&name))?;
        }
        let mut bar = ChartBuilder::on(&right)
            .margin_top(40)
            .margin_bottom(45)
            .margin_right(20)
            .y_label_area_size(100)
            .build_cartesian_2d(0.0..1.0, lo..(lo + span))
            .map_err(plot_err(&name))?;
        bar.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc("|phi| (W/m^2)")
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 14))
            .y_label_formatter(&|v| format!("{v:.2e}"))
            .draw()
            .map_err(plot_err(&name))?;
        let steps = 100;
        bar.draw_series((0..steps).map(|k| {
            let a = lo + span * k as f64 / steps as f64;
            let b = lo + span * (k + 1) as f64 / steps as f64;
            Rectangle::new(
                [(0.0, a), (1.0, b)],
                colour((k as f64 + 0.5) / steps as f64).filled(),
            )
        }))
        .map_err(plot_err(&name))?;
        Ok(())
    })
}

/// Fig. 4a: particle temperatures against height at each profile time, with the analytic
/// series as lines.
pub fn plot_profiles(
    path: &Path,
    net: &ThermalNetwork,
    run: &TransientRun,
    slab: &SlabProblem,
) -> Result<()> {
    let name = path.display().to_string();
    let l = net.side;
    let (tmin, tmax) = (
        slab.t_bottom.min(slab.t_top).min(slab.t_initial),
        slab.t_bottom.max(slab.t_top).max(slab.t_initial),
    );
    let pad = 0.05 * (tmax - tmin);
    let palette = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
        RGBColor(255, 127, 14),
    ];
    save_png(path, 900, 650, |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(
                "DEM transient profiles vs analytic series (paper Fig. 4a)",
                ("sans-serif", 20),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(0.0..l * 100.0, (tmin - pad)..(tmax + pad))
            .map_err(plot_err(&name))?;
        chart
            .configure_mesh()
            .x_desc("y (cm)")
            .y_desc("temperature (C)")
            .draw()
            .map_err(plot_err(&name))?;
        for (k, (time, field)) in run.profiles.iter().enumerate() {
            let col = palette[k % palette.len()];
            chart
                .draw_series(
                    net.centres
                        .iter()
                        .zip(field)
                        .map(|(c, t)| Circle::new((c[1] * 100.0, *t), 1, col.mix(0.5).filled())),
                )
                .map_err(plot_err(&name))?
                .label(format!("DEM t = {time} s"))
                .legend(move |(x, y)| Circle::new((x + 10, y), 3, col.filled()));
            let line: Vec<(f64, f64)> = (0..=400)
                .map(|s| {
                    let y = l * s as f64 / 400.0;
                    (y * 100.0, slab.temperature(y, *time))
                })
                .collect();
            chart
                .draw_series(LineSeries::new(line, BLACK.stroke_width(1)))
                .map_err(plot_err(&name))?;
        }
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(0.0, tmin - 2.0 * pad)],
                BLACK,
            )))
            .map_err(plot_err(&name))?
            .label("analytic series")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 15))
            .draw()
            .map_err(plot_err(&name))?;
        Ok(())
    })
}

/// Writes the DEM thermal artifacts into `out` (see the module doc) on the packing of
/// `config.packing`.
pub fn artifacts(config: &Setup, out: &Path, quick: bool) -> Result<Artifacts> {
    let shared = build_network(&config.packing, config.cell.side)?;
    artifacts_on(config, &shared.1, out, quick)
}

/// [`artifacts`] on a given network.
pub fn artifacts_on(
    config: &Setup,
    network: &Network,
    out: &Path,
    quick: bool,
) -> Result<Artifacts> {
    let started = std::time::Instant::now();
    let h = &config.homogeneous_test;
    let case = config.homogeneous_case(Problem::Thermal)?;
    let mut files: Vec<PathBuf> = Vec::new();

    // Transient, wall faces, to the stationary state.
    let net = network_of(network, &case, config, BoundaryRule::WallFaces)?;
    let run = solve_transient(
        &net,
        &transient_settings(&config.dem_thermal, h.t_initial, h.profile_times.clone()),
    )?;
    let slab = SlabProblem {
        length: case.cell.side,
        diffusivity: case.matrix.diffusivity(),
        t_bottom: h.t_bottom,
        t_top: h.t_top,
        t_initial: h.t_initial,
    };
    slab.validate()?;
    let errors = profile_errors(&net, &run, &slab);
    let steady = solve_steady(&net)?;
    let end_vs_steady = run.end_state_difference(&steady.temperatures);
    let linear_error = net
        .centres
        .iter()
        .zip(&steady.temperatures)
        .map(|(c, t)| (t - slab.steady(c[1])).abs())
        .fold(0.0, f64::max);
    let energy_error = ((run.heat_content_end - run.heat_content_start) - run.boundary_heat).abs()
        / run.boundary_heat.abs().max(f64::MIN_POSITIVE);
    let flux_walls = flux_summary(&net, &steady.temperatures);
    let held = network_of(network, &case, config, BoundaryRule::Particles)?;
    let steady_held = solve_steady(&held)?;
    let flux_held = flux_summary(&held, &steady_held.temperatures);

    // CSV of the profiles.
    let mut csv = String::from("time_s,particle,x_m,y_m,t_dem_c,t_analytic_c\n");
    for (time, field) in &run.profiles {
        for (k, (c, t)) in net.centres.iter().zip(field).enumerate() {
            let _ = writeln!(
                csv,
                "{time},{k},{:.9e},{:.9e},{t:.9e},{:.9e}",
                c[0],
                c[1],
                slab.temperature(c[1], *time)
            );
        }
    }
    let p = out.join("transient_profiles.csv");
    write_atomic(&p, csv.as_bytes())?;
    files.push(p);
    let p = out.join("dem_transient_profiles.png");
    plot_profiles(&p, &net, &run, &slab)?;
    files.push(p);
    let p = out.join("dem_heat_flux.png");
    plot_flux_field(
        &p,
        network,
        &flux_walls,
        "DEM heat-flux density, homogeneous plate (paper Fig. 4b)",
    )?;
    files.push(p);
    let p = out.join("dem_thermal_homogeneous.vtk");
    write_vtk(
        &p,
        network,
        &steady.temperatures,
        &flux_walls,
        "demhom DEM thermal, homogeneous plate",
    )?;
    files.push(p);

    // One inclusion field.
    let inclusion = config.case(Problem::Thermal, FIELD_CONTRAST)?;
    let net_c = network_of(network, &inclusion, config, config.dem_thermal.boundary)?;
    let steady_c = solve_steady(&net_c)?;
    let flux_c = flux_summary(&net_c, &steady_c.temperatures);
    let p = out.join("dem_heat_flux_inclusion.png");
    plot_flux_field(
        &p,
        network,
        &flux_c,
        &format!("DEM heat-flux density, inclusion c = {FIELD_CONTRAST}"),
    )?;
    files.push(p);
    let p = out.join("dem_thermal_inclusion.vtk");
    write_vtk(
        &p,
        network,
        &steady_c.temperatures,
        &flux_c,
        "demhom DEM thermal, single inclusion",
    )?;
    files.push(p);

    // Report section.
    let lm = case.matrix.conductivity;
    let mut md = String::new();
    let _ = writeln!(md, "## DEM heat conduction (paper eqs. 1-5, 10-12)\n");
    let _ = writeln!(
        md,
        "Packing: {} particles, {} bonds (seed {}{}). Interface rule `{}`; the table rows use the `{}` boundary rule and the `{}` solver.\n",
        network.len(),
        network.bonds.len(),
        config.packing.seed,
        if quick { ", quick profile" } else { "" },
        config.dem_thermal.interface.choice_name(),
        config.dem_thermal.boundary.choice_name(),
        config.dem_thermal.solver.name()
    );
    let _ = writeln!(
        md,
        "### Homogeneous plate (lambda = {lm} W/(m K); paper: phi = 64303 W/m^2, ETC 30.008)\n"
    );
    let _ = writeln!(md, "| boundary rule | ETC from boundary flow | ETC from eq. 12 | relative difference | flow top (W/m) | flow bottom (W/m) |");
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    for (name, f) in [
        ("wall faces", &flux_walls),
        ("held boundary particles (paper-style)", &flux_held),
    ] {
        let _ = writeln!(
            md,
            "| {name} | {:.6} | {:.6} | {:.3e} | {:.4} | {:.4} |",
            f.etc_boundary,
            f.etc_eq12,
            f.relative_difference(),
            f.flow_top,
            f.flow_bottom
        );
    }
    let _ = writeln!(
        md,
        "\nWall faces: steady field linear in y to {linear_error:.2e} C; eq. 12 plate average phi_y = {:.2} W/m^2.\n",
        flux_walls.mean_flux[1]
    );
    // Interface rules across the sweep, against the exact square-array value.
    let _ = writeln!(
        md,
        "### Interface rules across the sweep (wall faces, relative difference to Perrins, %)\n"
    );
    let contrasts = &config.contrasts;
    let mut head = String::from("| rule |");
    let mut rule_line = String::from("|---|");
    for c in contrasts {
        let _ = write!(head, " {c} |");
        rule_line.push_str("---|");
    }
    let _ = writeln!(md, "{head} worst |\n{rule_line}---|");
    for rule in [
        InterfaceRule::MatrixBound,
        InterfaceRule::Series,
        InterfaceRule::Harmonic,
        InterfaceRule::Centre,
    ] {
        let mut row = format!("| {} |", rule.choice_name());
        let mut worst: f64 = 0.0;
        for &c in contrasts {
            let inc = config.case(Problem::Thermal, c)?;
            let tn = ThermalNetwork::build(
                network,
                &bond_phases(network, &inc),
                &inc,
                rule,
                BoundaryRule::WallFaces,
                h.t_bottom,
                h.t_top,
            )?;
            let sol = solve_steady(&tn)?;
            let v = inc.normalize(
                crate::core::case::Property::Conductivity,
                flux_summary(&tn, &sol.temperatures).etc_eq12,
            );
            let d = v / perrins_conductivity(c, inc.cell.fraction()) - 1.0;
            worst = worst.max(d.abs());
            let _ = write!(row, " {:+.3} |", 100.0 * d);
        }
        let _ = writeln!(md, "{row} {:.3} |", 100.0 * worst);
    }
    let _ = writeln!(md);
    let _ = writeln!(md, "### Transient (explicit eq. 5, wall faces)\n");
    let _ = writeln!(
        md,
        "Step {:.4e} s = {} x the {} limit {:.4e} s; {} steps to t = {:.1} s; stationary when max |dT/dt| L^2/(pi^2 alpha) <= {:.0e} |Delta T| ({}). Energy balance error {:.1e} (relative); end state vs steady solve: {:.1e} (max relative).\n",
        run.time_step,
        config.dem_thermal.safety_factor,
        config.dem_thermal.stability.choice_name(),
        run.stability_limit,
        run.steps,
        run.time,
        config.dem_thermal.stationary_tolerance,
        if run.stationary { "reached" } else { "not reached" },
        energy_error,
        end_vs_steady
    );
    let _ = writeln!(
        md,
        "| t (s) | max error (C) | RMS error (C) |\n|---|---|---|"
    );
    for e in &errors {
        let _ = writeln!(md, "| {} | {:.4} | {:.4} |", e.time, e.max, e.rms);
    }
    let _ = writeln!(
        md,
        "\n![transient profiles](dem_transient_profiles.png)\n\n![heat flux](dem_heat_flux.png)\n\n![heat flux, inclusion](dem_heat_flux_inclusion.png)\n\nFields for ParaView: `dem_thermal_homogeneous.vtk`, `dem_thermal_inclusion.vtk` (c = {FIELD_CONTRAST}); profiles: `transient_profiles.csv`. Written in {:.1} s.\n",
        started.elapsed().as_secs_f64()
    );
    Ok(Artifacts { files, report: md })
}
