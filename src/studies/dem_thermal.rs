//! Figures, CSV, VTK and the report section of the DEM thermal stage: the homogeneous
//! plate of case A (paper eq. 11) in transient and steady state, both boundary rules, the
//! paper's Fig. 4a (transient profiles against the analytic series at the profile times)
//! and Fig. 4b (heat-flux density over the Voronoi cells), and one inclusion field.

/// This file, whose code fingerprint keys the study's stored record.
pub const SOURCE: &str = file!();

use crate::core::table::{Entry, Format, Table};
use std::fmt::Write as _;
use std::path::Path;

use super::{Setup, StudyInput, StudyOutput};
use crate::core::case::{Case, Problem};
use crate::core::choice::Choice;
use crate::core::error::Result;
use crate::core::figure::{
    series_colour, Axis, ColourBar, ColourScale, Corner, Figure, Layer, Marker, Panel, BLACK,
};
use crate::core::io::{cell_type, Field, UnstructuredGrid};
use crate::stages::analytic::perrins_conductivity;
use crate::stages::analytic::transient::SlabProblem;
use crate::stages::dem::thermal::{
    bond_phases, flux_summary, solve_steady, solve_transient, transient_settings, BoundaryRule,
    FluxSummary, InterfaceRule, ThermalNetwork, TransientRun,
};
use crate::stages::tessellation::{packed_network, Network};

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
        &bond_phases(net, case.plane()?),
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

/// Fig. 4b as `file`: |phi_i| over the Voronoi cells (coordinates in cm), with a colour
/// bar.
pub fn flux_figure(file: &str, net: &Network, flux: &FluxSummary, title: &str) -> Figure {
    let mags: Vec<f64> = flux
        .particle_flux
        .iter()
        .map(|f| f[0].hypot(f[1]))
        .collect();
    let lo = mags.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = mags.iter().cloned().fold(0.0, f64::max);
    let span = if hi > lo { hi - lo } else { 1.0 };
    let scale = ColourScale::BlueWhiteRed;
    let l = net.side * 100.0;
    let cells = Layer::Polygons {
        rings: net
            .cells
            .iter()
            .map(|c| {
                c.polygon
                    .iter()
                    .map(|p| [p[0] * 100.0, p[1] * 100.0])
                    .collect()
            })
            .collect(),
        fills: mags.iter().map(|m| scale.colour((m - lo) / span)).collect(),
        outline: None,
    };
    let panel = Panel {
        colour_bar: Some(ColourBar {
            label: "|phi| (W/m^2)".into(),
            lo,
            hi: lo + span,
            scale,
        }),
        legend: None,
        ..Panel::chart(
            title,
            Axis::linear("x (cm)", 0.0, l),
            Axis::linear("y (cm)", 0.0, l),
            vec![cells],
            Corner::UpperLeft,
        )
    };
    Figure::new(file, 940, 780, vec![panel])
}

/// Fig. 4a as `file`: particle temperatures against height (cm) at each profile time,
/// with the analytic series as lines.
pub fn profiles_figure(
    file: &str,
    net: &ThermalNetwork,
    run: &TransientRun,
    slab: &SlabProblem,
) -> Figure {
    let l = net.side;
    let (tmin, tmax) = (
        slab.t_bottom.min(slab.t_top).min(slab.t_initial),
        slab.t_bottom.max(slab.t_top).max(slab.t_initial),
    );
    let pad = 0.05 * (tmax - tmin);
    let mut layers = Vec::new();
    for (k, (time, field)) in run.profiles.iter().enumerate() {
        layers.push(Layer::Markers {
            label: Some(format!("DEM t = {time} s")),
            points: net
                .centres
                .iter()
                .zip(field)
                .map(|(c, t)| [c[1] * 100.0, *t])
                .collect(),
            colour: series_colour(k),
            size: 1,
            shape: Marker::Dot,
        });
        let line: Vec<[f64; 2]> = (0..=400)
            .map(|s| {
                let y = l * s as f64 / 400.0;
                [y * 100.0, slab.temperature(y, *time)]
            })
            .collect();
        let label = (k + 1 == run.profiles.len()).then(|| "analytic series".to_string());
        layers.push(Layer::Line {
            label,
            points: line,
            colour: BLACK,
            width: 1,
        });
    }
    Figure::new(
        file,
        900,
        650,
        vec![Panel::chart(
            "DEM transient profiles vs analytic series (paper Fig. 4a)",
            Axis::linear("y (cm)", 0.0, l * 100.0),
            Axis::linear("temperature (C)", tmin - pad, tmax + pad),
            layers,
            Corner::UpperLeft,
        )],
    )
}

/// What the study depends on: the cell, the phases, the sweep, the packing, the DEM
/// thermal settings and the imposed temperatures.
pub fn settings(setup: &Setup, _quick: bool) -> serde_json::Value {
    serde_json::json!({
        "cell": setup.cell,
        "matrix": setup.matrix,
        "contrasts": setup.contrasts,
        "homogeneous_test": setup.homogeneous_test,
        "packing": setup.packing,
        "dem_thermal": setup.dem_thermal,
    })
}

/// The homogeneous plate in transient and steady state with both boundary rules, Figs.
/// 4a and 4b, one inclusion field, the interface rules across the sweep (the table's
/// rule taken from the case records when they hold it), CSV, VTK and the report section.
pub fn run(input: &StudyInput<'_>) -> Result<StudyOutput> {
    let side = input.setup.cell.square_side("dem")?;
    let shared = packed_network(input.context, &input.setup.packing, side)?;
    study_on(input, &shared.1)
}

/// [`run`] on a given network.
pub fn study_on(input: &StudyInput<'_>, network: &Network) -> Result<StudyOutput> {
    let started = std::time::Instant::now();
    let config = input.setup;
    let quick = input.quick;
    let mut output = StudyOutput::default();
    let h = &config.homogeneous_test;
    let case = config.homogeneous_case(Problem::Thermal)?;

    // Transient, wall faces, to the stationary state.
    let net = network_of(network, &case, config, BoundaryRule::WallFaces)?;
    let run = solve_transient(
        &net,
        &transient_settings(&config.dem_thermal, h.t_initial, h.profile_times.clone()),
    )?;
    let slab = SlabProblem {
        length: case.plane()?.square_side("dem")?,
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
    output.write(input, "transient_profiles.csv", csv.as_bytes())?;
    output.figures.push(profiles_figure(
        "dem_transient_profiles.png",
        &net,
        &run,
        &slab,
    ));
    output.figures.push(flux_figure(
        "dem_heat_flux.png",
        network,
        &flux_walls,
        "DEM heat-flux density, homogeneous plate (paper Fig. 4b)",
    ));
    let p = input.out.join("dem_thermal_homogeneous.vtk");
    write_vtk(
        &p,
        network,
        &steady.temperatures,
        &flux_walls,
        "demhom DEM thermal, homogeneous plate",
    )?;
    output.add_paths([p]);

    // One inclusion field.
    let inclusion = config.case(Problem::Thermal, FIELD_CONTRAST)?;
    let net_c = network_of(network, &inclusion, config, config.dem_thermal.boundary)?;
    let steady_c = solve_steady(&net_c)?;
    let flux_c = flux_summary(&net_c, &steady_c.temperatures);
    output.figures.push(flux_figure(
        "dem_heat_flux_inclusion.png",
        network,
        &flux_c,
        &format!("DEM heat-flux density, inclusion c = {FIELD_CONTRAST}"),
    ));
    let p = input.out.join("dem_thermal_inclusion.vtk");
    write_vtk(
        &p,
        network,
        &steady_c.temperatures,
        &flux_c,
        "demhom DEM thermal, single inclusion",
    )?;
    output.add_paths([p]);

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
    let mut plate = Table::new(
        "dem_thermal_plate",
        [
            "boundary rule",
            "ETC from boundary flow",
            "ETC from eq. 12",
            "relative difference",
            "flow top (W/m)",
            "flow bottom (W/m)",
        ],
    );
    for (name, f) in [
        ("wall faces", &flux_walls),
        ("held boundary particles (paper-style)", &flux_held),
    ] {
        plate.push(vec![
            Entry::text(name),
            Entry::number(f.etc_boundary, Format::Fixed(6)),
            Entry::number(f.etc_eq12, Format::Fixed(6)),
            Entry::number(f.relative_difference(), Format::Scientific(3)),
            Entry::number(f.flow_top, Format::Fixed(4)),
            Entry::number(f.flow_bottom, Format::Fixed(4)),
        ]);
    }
    md.push_str(&output.table(plate));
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
    let mut headers = vec!["rule".to_string()];
    headers.extend(contrasts.iter().map(|c| c.to_string()));
    headers.push("worst".into());
    let mut rules = Table::new("dem_thermal_rules", headers);
    for rule in [
        InterfaceRule::MatrixBound,
        InterfaceRule::Series,
        InterfaceRule::Harmonic,
        InterfaceRule::Centre,
    ] {
        let mut row = vec![Entry::text(rule.choice_name())];
        let mut worst: f64 = 0.0;
        for &c in contrasts {
            let inc = config.case(Problem::Thermal, c)?;
            let stored = (rule == config.dem_thermal.interface
                && config.dem_thermal.boundary == BoundaryRule::WallFaces)
                .then(|| crate::core::results::find(input.results, "dem", Problem::Thermal, c))
                .flatten()
                .filter(|r| r.is_single_packing(config.packing.seed))
                .and_then(|r| r.value(crate::core::case::Property::Conductivity));
            let v = match stored {
                Some(v) => v,
                None => rule_value(network, &inc, rule, h)?,
            };
            let d = v / perrins_conductivity(c, inc.domain.fraction()) - 1.0;
            worst = worst.max(d.abs());
            row.push(Entry::number(100.0 * d, Format::SignedFixed(3)));
        }
        row.push(Entry::number(100.0 * worst, Format::Fixed(3)));
        rules.push(row);
    }
    md.push_str(&output.table(rules));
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
    let mut transient = Table::new(
        "dem_thermal_transient",
        ["t (s)", "max error (C)", "RMS error (C)"],
    );
    for e in &errors {
        transient.push(vec![
            Entry::number(e.time, Format::Plain),
            Entry::number(e.max, Format::Fixed(4)),
            Entry::number(e.rms, Format::Fixed(4)),
        ]);
    }
    md.push_str(&output.table(transient));
    let _ = writeln!(
        md,
        "\n![transient profiles](dem_transient_profiles.png)\n\n![heat flux](dem_heat_flux.png)\n\n![heat flux, inclusion](dem_heat_flux_inclusion.png)\n\nFields for ParaView: `dem_thermal_homogeneous.vtk`, `dem_thermal_inclusion.vtk` (c = {FIELD_CONTRAST}); profiles: `transient_profiles.csv`. Written in {:.1} s.\n",
        started.elapsed().as_secs_f64()
    );
    output.report = md;
    Ok(output)
}

/// The normalized conductivity of `case` on `network` with the interface `rule` and the
/// wall-face boundary rule (steady solve).
fn rule_value(
    network: &Network,
    case: &Case,
    rule: InterfaceRule,
    h: &crate::core::case::HomogeneousTestConfig,
) -> Result<f64> {
    let tn = ThermalNetwork::build(
        network,
        &bond_phases(network, case.plane()?),
        case,
        rule,
        BoundaryRule::WallFaces,
        h.t_bottom,
        h.t_top,
    )?;
    let sol = solve_steady(&tn)?;
    Ok(case.normalize(
        crate::core::case::Property::Conductivity,
        flux_summary(&tn, &sol.temperatures).etc_eq12,
    ))
}
