//! The DEM across thin matrix ligaments: stiff or conducting fibres close to each other
//! (square and hexagonal arrays, periodic DEM) or close to a wall (the centred fibre
//! between walls, DEM-style conditions). At each fraction, particle count N and packing
//! seed: lambda, E, nu and G at c = 0.01 and 100 against the reference of the same
//! question (the exact Rayleigh conductivity of the arrays; the converged conforming P2
//! FE, periodic or with the DEM-style conditions, for everything else), beside what the
//! network puts in the narrowest ligament: its width w in mean particle diameters d, the
//! matrix particles on its axis and the bonds across its mid-line (matrix, cut by a
//! fibre, or bridging: both ends in fibres, or a fibre cell on a wall). From the
//! measurements: the particle count each fraction needs for a given accuracy, and the
//! ligament width in diameters that the needed counts hold.

/// This file, whose code fingerprint keys the study's stored record.
pub const SOURCE: &str = file!();

use std::fmt::Write as _;

use rayon::prelude::*;

use super::{Setup, StudyInput, StudyOutput};
use crate::core::case::{Cell, Problem, Property, TopEdge};
use crate::core::error::{Error, Result};
use crate::core::figure::{series_colour, Axis, Corner, Figure, Layer, Marker, Panel};
use crate::core::method::Method;
use crate::core::microstructure::Microstructure;
use crate::core::statistics::Ensemble;
use crate::core::table::{Entry as TableEntry, Format, Table};
use crate::stages::analytic::rayleigh::{rayleigh_conductivity, Lattice};
use crate::stages::fem::FemMethod;
use crate::stages::microstructure::CellSpec;
use crate::stages::packing::PackingBoundary;
use crate::stages::tessellation::{packed_network, periodic_network, Network};

/// The contrasts of the study (fibre over matrix property).
const CONTRASTS: [f64; 2] = [0.01, 100.0];

/// Target relative error of the conductivity (mean over the seeds).
pub const CONDUCTIVITY_TARGET: f64 = 5e-3;

/// Target relative error of the moduli E and G (mean over the seeds).
pub const MODULI_TARGET: f64 = 5e-2;

/// The three geometries: the periodic square and hexagonal arrays (periodic DEM) and the
/// centred fibre between walls (the paper's cell, DEM-style conditions).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Geometry {
    Square,
    Hexagonal,
    Walls,
}

impl Geometry {
    fn name(self) -> &'static str {
        match self {
            Geometry::Square => "square",
            Geometry::Hexagonal => "hexagonal",
            Geometry::Walls => "walls",
        }
    }

    fn boundary(self) -> PackingBoundary {
        match self {
            Geometry::Walls => PackingBoundary::Walls,
            _ => PackingBoundary::Periodic,
        }
    }
}

/// One cell of the study: its geometry, fibre fraction and particle counts.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Entry {
    pub geometry: Geometry,
    pub fraction: f64,
    pub particles: Vec<usize>,
}

/// The cells and particle counts. Full profile: 1000, 2000, 5000 and 20000 particles
/// everywhere (a packing serves every fraction of its geometry); quick: the square array
/// at f = 0.6 with 300 particles.
pub fn entries(quick: bool) -> Vec<Entry> {
    if quick {
        return vec![Entry {
            geometry: Geometry::Square,
            fraction: 0.6,
            particles: vec![300],
        }];
    }
    let mut out = Vec::new();
    for (geometry, fractions) in [
        (Geometry::Square, &[0.5, 0.6, 0.7, 0.75][..]),
        (Geometry::Hexagonal, &[0.6, 0.7, 0.8, 0.85][..]),
        (Geometry::Walls, &[0.5, 0.6, 0.7][..]),
    ] {
        for &fraction in fractions {
            out.push(Entry {
                geometry,
                fraction,
                particles: vec![1000, 2000, 5000, 20000],
            });
        }
    }
    out
}

fn seeds(quick: bool) -> Vec<u64> {
    if quick {
        vec![1]
    } else {
        vec![1, 2]
    }
}

use super::reference::reference_fem;

/// What the output depends on (the cells are the study's own, of the paper's size with
/// the run's thickness).
pub fn settings(setup: &Setup, quick: bool) -> serde_json::Value {
    let mut packing = setup.packing.clone();
    packing.particles = 0;
    packing.seed = 0;
    packing.boundary = PackingBoundary::Walls;
    serde_json::json!({
        "matrix": setup.matrix,
        "inclusion_poisson": setup.inclusion_poisson,
        "thickness": setup.cell.thickness,
        "packing": packing,
        "dem_thermal": setup.dem_thermal,
        "dem_elastic": setup.dem_elastic,
        "temperatures": [
            setup.homogeneous_test.t_bottom,
            setup.homogeneous_test.t_top,
            setup.homogeneous_test.t_initial
        ],
        "entries": entries(quick),
        "seeds": seeds(quick),
        "fem": reference_fem(quick),
        "targets": [CONDUCTIVITY_TARGET, MODULI_TARGET],
    })
}

/// The cell of `geometry` at `fraction`: the paper's side L, the run's thickness.
pub fn cell_of(geometry: Geometry, fraction: f64, thickness: f64) -> Result<Cell> {
    let microstructure = match geometry {
        Geometry::Square => Microstructure::SquareArray,
        Geometry::Hexagonal => Microstructure::Hexagonal,
        Geometry::Walls => Microstructure::Single,
    };
    CellSpec {
        microstructure: microstructure.into(),
        fraction: Some(fraction),
        thickness,
        ..CellSpec::default()
    }
    .build()
}

/// The narrowest matrix ligament (m): between two fibres of the periodic arrays, between
/// the fibre and a wall of the walled cell.
pub fn ligament_width(geometry: Geometry, cell: &Cell) -> Result<f64> {
    let gap = cell
        .geometry
        .smallest_gap()
        .ok_or_else(|| Error::invalid("the ligament study needs a cell of circles"))?;
    Ok(match geometry {
        Geometry::Walls => 0.5 * gap,
        _ => gap,
    })
}

/// The quantities: (problem, property, contrast).
fn quantities() -> Vec<(Problem, Property, f64)> {
    let tension = Problem::Tension {
        top: TopEdge::Plane,
    };
    let mut q = Vec::new();
    for (problem, property) in [
        (Problem::Thermal, Property::Conductivity),
        (tension, Property::Young),
        (tension, Property::Poisson),
        (Problem::Shear, Property::Shear),
    ] {
        for c in CONTRASTS {
            q.push((problem, property, c));
        }
    }
    q
}

fn label(property: Property, c: f64) -> String {
    let name = match property {
        Property::Conductivity => "lambda",
        Property::Young => "E",
        Property::Poisson => "nu",
        Property::Shear => "G",
    };
    format!("{name} (c = {c})")
}

/// What the network puts in the narrowest ligaments, averaged over them.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Neck {
    /// Ligament width over the mean particle diameter, w / d.
    pub width_in_diameters: f64,
    /// Matrix particle centres within d / 2 of the ligament's axis (the line of the two
    /// centres, or the fibre centre's perpendicular to the wall), between the surfaces.
    pub matrix_particles: f64,
    /// Bonds crossing the ligament's mid-line within d of the axis.
    pub bonds: f64,
    /// Of these, the bonds whose segment meets a fibre (cut by its boundary).
    pub cut: f64,
    /// Of these, the bridging ones: both ends in fibres (the segment crossing the matrix
    /// of the ligament), or, at a wall, fibre cells with a face on the wall.
    pub bridging: f64,
}

/// Where segments p-q and a-b cross (proper crossing; touching counts).
fn segments_cross(p: [f64; 2], q: [f64; 2], a: [f64; 2], b: [f64; 2]) -> bool {
    let orient = |o: [f64; 2], s: [f64; 2], t: [f64; 2]| {
        (s[0] - o[0]) * (t[1] - o[1]) - (s[1] - o[1]) * (t[0] - o[0])
    };
    let (d1, d2) = (orient(a, b, p), orient(a, b, q));
    let (d3, d4) = (orient(p, q, a), orient(p, q, b));
    d1 * d2 <= 0.0 && d3 * d4 <= 0.0
}

/// One ligament in the plane: its axis from surface point `from` to surface point `to`
/// (the narrowest matrix chord).
struct Ligament {
    from: [f64; 2],
    to: [f64; 2],
}

/// The narrowest ligaments of `cell`: every pair of circle copies at the smallest gap
/// (each pair once), or the four fibre-wall gaps of the walled cell.
fn ligaments(geometry: Geometry, cell: &Cell) -> Result<Vec<Ligament>> {
    let g = &cell.geometry;
    let circles = g
        .circles()
        .ok_or_else(|| Error::invalid("the ligament study needs a cell of circles"))?;
    let (lx, ly) = (g.lx, g.ly);
    let mut out = Vec::new();
    if geometry == Geometry::Walls {
        let c = circles[0].centre;
        let r = circles[0].radius;
        for (dir, wall) in [
            ([0.0, -1.0], [c[0], 0.0]),
            ([0.0, 1.0], [c[0], ly]),
            ([-1.0, 0.0], [0.0, c[1]]),
            ([1.0, 0.0], [lx, c[1]]),
        ] {
            out.push(Ligament {
                from: [c[0] + r * dir[0], c[1] + r * dir[1]],
                to: wall,
            });
        }
        return Ok(out);
    }
    let gap = ligament_width(geometry, cell)?;
    for (i, a) in circles.iter().enumerate() {
        for (j, b) in circles.iter().enumerate() {
            for sx in -1i32..=1 {
                for sy in -1i32..=1 {
                    // Each pair once: i < j, or i = j with a positive shift.
                    if j < i || (i == j && (sx, sy) <= (0, 0)) {
                        continue;
                    }
                    let bc = [
                        b.centre[0] + f64::from(sx) * lx,
                        b.centre[1] + f64::from(sy) * ly,
                    ];
                    let (dx, dy) = (bc[0] - a.centre[0], bc[1] - a.centre[1]);
                    let dist = (dx * dx + dy * dy).sqrt();
                    if dist - a.radius - b.radius > gap * (1.0 + 1e-9) + 1e-15 {
                        continue;
                    }
                    let u = [dx / dist, dy / dist];
                    out.push(Ligament {
                        from: [a.centre[0] + a.radius * u[0], a.centre[1] + a.radius * u[1]],
                        to: [bc[0] - b.radius * u[0], bc[1] - b.radius * u[1]],
                    });
                }
            }
        }
    }
    Ok(out)
}

/// What `network` puts in the narrowest ligaments of `cell`.
pub fn neck(geometry: Geometry, cell: &Cell, network: &Network) -> Result<Neck> {
    let n = network.centres.len();
    if n == 0 {
        return Err(Error::invalid("the ligament study got an empty network"));
    }
    let d = 2.0 * network.radii.iter().sum::<f64>() / n as f64;
    let w = ligament_width(geometry, cell)?;
    let ligs = ligaments(geometry, cell)?;
    let (lx, ly) = (cell.geometry.lx, cell.geometry.ly);
    let shifts: Vec<[f64; 2]> = match network.period {
        Some(_) => (-1..=1)
            .flat_map(|sx| (-1..=1).map(move |sy| [f64::from(sx) * lx, f64::from(sy) * ly]))
            .collect(),
        None => vec![[0.0, 0.0]],
    };
    let in_fibre: Vec<bool> = network
        .centres
        .iter()
        .map(|c| cell.inclusion_at(c[0], c[1]))
        .collect();
    let mut total = Neck::default();
    for lig in &ligs {
        let axis = [lig.to[0] - lig.from[0], lig.to[1] - lig.from[1]];
        let len = (axis[0] * axis[0] + axis[1] * axis[1]).sqrt();
        let u = [axis[0] / len, axis[1] / len];
        let normal = [-u[1], u[0]];
        let mid = [
            0.5 * (lig.from[0] + lig.to[0]),
            0.5 * (lig.from[1] + lig.to[1]),
        ];
        // Matrix particles on the axis.
        for (k, c) in network.centres.iter().enumerate() {
            if in_fibre[k] {
                continue;
            }
            for s in &shifts {
                let p = [c[0] + s[0] - lig.from[0], c[1] + s[1] - lig.from[1]];
                let along = p[0] * u[0] + p[1] * u[1];
                let across = p[0] * normal[0] + p[1] * normal[1];
                if (0.0..=len).contains(&along) && across.abs() < 0.5 * d {
                    total.matrix_particles += 1.0;
                }
            }
        }
        // Bonds across the mid-line within d of the axis.
        let (ma, mb) = (
            [mid[0] - d * normal[0], mid[1] - d * normal[1]],
            [mid[0] + d * normal[0], mid[1] + d * normal[1]],
        );
        for b in &network.bonds {
            let a = network.centres[b.i];
            let c = network.image_of_j(b);
            for s in &shifts {
                let (p, q) = ([a[0] + s[0], a[1] + s[1]], [c[0] + s[0], c[1] + s[1]]);
                if !segments_cross(p, q, ma, mb) {
                    continue;
                }
                total.bonds += 1.0;
                let f = cell.geometry.segment_inclusion_fraction(p, q);
                if f > 0.0 {
                    total.cut += 1.0;
                }
                if in_fibre[b.i] && in_fibre[b.j] && f < 1.0 - 1e-12 {
                    total.bridging += 1.0;
                }
            }
        }
    }
    if geometry == Geometry::Walls {
        // The ligaments to the walls have no bond across them: a fibre cell with a face
        // on a wall bridges the gap (its wall link, or the wall's displacement, acts
        // with the fibre's property across the matrix).
        total.bridging = network
            .cells
            .iter()
            .zip(&in_fibre)
            .filter(|(cell, fibre)| **fibre && !cell.walls.is_empty())
            .map(|(cell, _)| cell.walls.len() as f64)
            .sum();
    }
    let m = ligs.len().max(1) as f64;
    Ok(Neck {
        width_in_diameters: w / d,
        matrix_particles: total.matrix_particles / m,
        bonds: total.bonds / m,
        cut: total.cut / m,
        bridging: total.bridging / m,
    })
}

/// One DEM packing of the study: geometry, particle count, seed.
#[derive(Debug, Clone, Copy)]
struct Job {
    geometry: Geometry,
    particles: usize,
    seed: u64,
}

/// The outcome of one packing at one fraction.
#[derive(Debug, Clone)]
struct Point {
    neck: Neck,
    /// The mean particle diameter (m).
    diameter: f64,
    values: Vec<f64>,
}

/// The DEM values and neck of every fraction of `job.geometry` that runs `job.particles`.
fn run_job(input: &StudyInput<'_>, job: Job, cells: &[(Entry, Cell)]) -> Result<Vec<Point>> {
    let setup = input.setup;
    let mut packing = setup.packing.clone();
    packing.particles = job.particles;
    packing.seed = job.seed;
    packing.boundary = job.geometry.boundary();
    let dem = super::dem_pair::dem_methods(
        setup,
        packing.clone(),
        setup.dem_elastic.clone(),
        input.context,
    );
    let mut points = Vec::new();
    let mine: Vec<&(Entry, Cell)> = cells
        .iter()
        .filter(|(e, _)| e.geometry == job.geometry && e.particles.contains(&job.particles))
        .collect();
    // The packing fills the cell's rectangle whatever its fibres: one per job.
    let Some((_, first)) = mine.first() else {
        return Ok(points);
    };
    let walled;
    let periodic;
    let network: &Network = match job.geometry {
        Geometry::Walls => {
            walled = packed_network(input.context, &packing, first.square_side("dem")?)?;
            &walled.1
        }
        _ => {
            periodic = periodic_network(input.context, &packing, [first.lx(), first.ly()])?;
            &periodic.1
        }
    };
    for (_, cell) in mine {
        let neck = neck(job.geometry, cell, network)?;
        let diameter = 2.0 * network.radii.iter().sum::<f64>() / network.radii.len() as f64;
        let mut values = Vec::new();
        for (problem, property, c) in quantities() {
            let case = crate::core::case::Case::single_inclusion(
                cell.clone(),
                setup.matrix,
                setup.inclusion_poisson,
                c,
                problem,
            )?;
            values.push(dem.value(&case, property)?);
        }
        points.push(Point {
            neck,
            diameter,
            values,
        });
    }
    Ok(points)
}

/// The reference values of `cell` (one per quantity): Rayleigh for the arrays'
/// conductivity, the FE (periodic for the arrays, DEM-style between walls) otherwise.
fn references(input: &StudyInput<'_>, geometry: Geometry, cell: &Cell) -> Result<Vec<f64>> {
    let setup = input.setup;
    let fem = FemMethod::new(
        reference_fem(input.quick),
        geometry != Geometry::Walls,
        &setup.homogeneous_test,
    )
    .in_context(input.context);
    quantities()
        .into_iter()
        .map(|(problem, property, c)| {
            if problem == Problem::Thermal && geometry != Geometry::Walls {
                let lattice = match geometry {
                    Geometry::Square => Lattice::Square,
                    _ => Lattice::Hexagonal,
                };
                return Ok(rayleigh_conductivity(lattice, cell.fraction(), c)?.tensor[1][1]);
            }
            let case = crate::core::case::Case::single_inclusion(
                cell.clone(),
                setup.matrix,
                setup.inclusion_poisson,
                c,
                problem,
            )?;
            fem.solve(&case)?.get(property).ok_or_else(|| {
                Error::numerical(format!("no {} in the FE reference", property.name()))
            })
        })
        .collect()
}

/// One row of the study: a cell at one particle count, over the seeds.
struct Row {
    entry: usize,
    particles: usize,
    /// Means over the seeds of the neck and of the mean diameter.
    neck: Neck,
    diameter: f64,
    /// Per quantity: the relative error of each seed's value.
    errors: Vec<Vec<f64>>,
}

impl Row {
    /// The error of the mean and its seed scatter (sample sd) of quantity `q`.
    fn error(&self, q: usize) -> Option<Ensemble> {
        Ensemble::of(&self.errors[q])
    }

    /// The largest |error of the mean| over the quantities `qs`.
    fn worst(&self, qs: &[usize]) -> f64 {
        qs.iter()
            .filter_map(|&q| self.error(q).map(|e| e.mean.abs()))
            .fold(0.0, f64::max)
    }
}

/// The conductivity and moduli (E, G) quantity indices.
fn groups() -> (Vec<usize>, Vec<usize>) {
    let q = quantities();
    let pick = |props: &[Property]| -> Vec<usize> {
        q.iter()
            .enumerate()
            .filter(|(_, (_, p, _))| props.contains(p))
            .map(|(k, _)| k)
            .collect()
    };
    (
        pick(&[Property::Conductivity]),
        pick(&[Property::Young, Property::Shear]),
    )
}

/// The smallest measured N from which on (every larger measured N too) the worst error
/// is within `target`; `None` when the largest N misses it.
pub fn needed_count(points: &[(usize, f64)], target: f64) -> Option<usize> {
    smallest_passing_from(points, target, |a, b| a.cmp(b))
}

/// The smallest ligament width k (in particle diameters) such that every measured point
/// with w / d >= k is within `target` (points as (w / d, worst error)); `None` when the
/// widest measured ligament misses it.
pub fn needed_width(points: &[(f64, f64)], target: f64) -> Option<f64> {
    smallest_passing_from(points, target, f64::total_cmp)
}

/// The smallest key (in the order `order`) from which every point (key, error) with a
/// key at least as large has an error within `target`; `None` when the largest misses.
fn smallest_passing_from<K: Copy>(
    points: &[(K, f64)],
    target: f64,
    order: impl Fn(&K, &K) -> std::cmp::Ordering,
) -> Option<K> {
    let mut sorted = points.to_vec();
    sorted.sort_by(|a, b| order(&a.0, &b.0));
    let mut needed = None;
    for &(key, e) in sorted.iter().rev() {
        if e <= target {
            needed = Some(key);
        } else {
            break;
        }
    }
    needed
}

/// Writes `dem_ligaments.csv`, the figure and the report section.
pub fn run(input: &StudyInput<'_>) -> Result<StudyOutput> {
    let setup = input.setup;
    let mut out = StudyOutput::default();
    let entries = entries(input.quick);
    let seeds = seeds(input.quick);
    let cells: Vec<(Entry, Cell)> = entries
        .iter()
        .map(|e| {
            Ok((
                e.clone(),
                cell_of(e.geometry, e.fraction, setup.cell.thickness)?,
            ))
        })
        .collect::<Result<_>>()?;
    // One packing per geometry (its cell's rectangle), particle count and seed, the
    // largest first so that the two cores stay busy to the end.
    let mut jobs: Vec<Job> = Vec::new();
    for e in &entries {
        for &particles in &e.particles {
            for &seed in &seeds {
                let job = Job {
                    geometry: e.geometry,
                    particles,
                    seed,
                };
                if !jobs.iter().any(|j| {
                    j.geometry == job.geometry && j.particles == particles && j.seed == seed
                }) {
                    jobs.push(job);
                }
            }
        }
    }
    jobs.sort_by_key(|j| std::cmp::Reverse(j.particles));
    let outcomes: Vec<Result<Vec<Point>>> = jobs
        .par_iter()
        .map(|&job| run_job(input, job, &cells))
        .collect();
    let refs: Vec<Vec<f64>> = cells
        .par_iter()
        .map(|(e, cell)| references(input, e.geometry, cell))
        .collect::<Result<_>>()
        .map_err(|e| Error::numerical(format!("ligament study, references: {e}")))?;
    let quantities = quantities();
    let mut csv = String::from(
        "geometry,fraction,particles,seed,ligament_over_diameter,axis_matrix_particles,\
         midline_bonds,midline_cut_bonds,bridging,quantity,contrast,value,reference,\
         relative_error\n",
    );
    let mut rows: Vec<Row> = Vec::new();
    for (k, (entry, _)) in cells.iter().enumerate() {
        for &particles in &entry.particles {
            let mut row = Row {
                entry: k,
                particles,
                neck: Neck::default(),
                diameter: 0.0,
                errors: vec![Vec::new(); quantities.len()],
            };
            let mut count = 0.0;
            for (job, outcome) in jobs.iter().zip(&outcomes) {
                if job.geometry != entry.geometry || job.particles != particles {
                    continue;
                }
                let points = outcome.as_ref().map_err(|e| {
                    Error::numerical(format!(
                        "ligament study, {} DEM, {particles} particles, seed {}: {e}",
                        entry.geometry.name(),
                        job.seed
                    ))
                })?;
                // The job's points are in the order of the cells that run its count.
                let index = cells
                    .iter()
                    .filter(|(e, _)| e.geometry == job.geometry && e.particles.contains(&particles))
                    .position(|(e, _)| e == entry)
                    .ok_or_else(|| Error::numerical("ligament study: a lost cell"))?;
                let p = &points[index];
                count += 1.0;
                row.neck.width_in_diameters += p.neck.width_in_diameters;
                row.neck.matrix_particles += p.neck.matrix_particles;
                row.neck.bonds += p.neck.bonds;
                row.neck.cut += p.neck.cut;
                row.neck.bridging += p.neck.bridging;
                row.diameter += p.diameter;
                for (q, (_, property, c)) in quantities.iter().enumerate() {
                    let r = refs[k][q];
                    let error = p.values[q] / r - 1.0;
                    row.errors[q].push(error);
                    let _ = writeln!(
                        csv,
                        "{},{},{particles},{},{:.4},{:.2},{:.2},{:.2},{:.2},{},{c},{:.8e},{:.8e},{:.4e}",
                        entry.geometry.name(),
                        entry.fraction,
                        job.seed,
                        p.neck.width_in_diameters,
                        p.neck.matrix_particles,
                        p.neck.bonds,
                        p.neck.cut,
                        p.neck.bridging,
                        label(*property, *c).split(' ').next().unwrap_or(""),
                        p.values[q],
                        r,
                        error
                    );
                }
            }
            if count > 0.0 {
                row.neck.width_in_diameters /= count;
                row.neck.matrix_particles /= count;
                row.neck.bonds /= count;
                row.neck.cut /= count;
                row.neck.bridging /= count;
                row.diameter /= count;
                rows.push(row);
            }
        }
    }
    out.write(input, "dem_ligaments.csv", csv.as_bytes())?;
    out.report = report(input, &cells, &refs, &rows, &mut out);
    Ok(out)
}

fn cell_name(e: &Entry) -> String {
    format!("{} f = {}", e.geometry.name(), e.fraction)
}

fn report(
    input: &StudyInput<'_>,
    cells: &[(Entry, Cell)],
    refs: &[Vec<f64>],
    rows: &[Row],
    out: &mut StudyOutput,
) -> String {
    let quantities = quantities();
    let (conductivity, moduli) = groups();
    let seeds = seeds(input.quick);
    let mut r = String::from("## The DEM across thin matrix ligaments\n\n");
    let _ = writeln!(
        r,
        "Square and hexagonal arrays (periodic DEM, periodic packings of the period) and the \
         centred fibre between walls (the paper's cell, DEM-style conditions), {} packing \
         seed(s) per particle count N. The error is that of the mean over the seeds \
         against the reference of the same question: the exact Rayleigh conductivity of \
         the arrays, and the converged conforming-mesh P2 FE (h = {} of the cell width{}) \
         for the moduli of the arrays (periodic) and for every value between walls \
         (DEM-style conditions); ± is the sample deviation over the seeds. w is the \
         narrowest matrix ligament (between two fibres, or the fibre and a wall), d the \
         mean particle diameter of the packing. Data: `dem_ligaments.csv` (every seed, with \
         its ligament counts).\n",
        seeds.len(),
        reference_fem(input.quick).mesh_size.unwrap_or(0.0),
        if input.quick {
            ""
        } else {
            ", refinement check at h / 2"
        }
    );
    // The error table.
    let mut headers: Vec<String> = [
        "cell",
        "w / L",
        "reference lambda (c = 0.01, 100)",
        "N",
        "w / d",
        "matrix particles on the axis",
        "bonds across the mid-line (cut, bridging)",
    ]
    .map(String::from)
    .into();
    headers.extend(
        quantities
            .iter()
            .map(|(_, property, c)| label(*property, *c)),
    );
    let mut errors = Table::new("dem_ligaments_errors", headers);
    for row in rows {
        let (entry, cell) = &cells[row.entry];
        let w = ligament_width(entry.geometry, cell).unwrap_or(f64::NAN) / cell.lx();
        let mut line = vec![
            TableEntry::text(cell_name(entry)),
            TableEntry::number(w, Format::Fixed(4)),
            TableEntry::text(format!(
                "{:.4}, {:.4}",
                refs[row.entry][0], refs[row.entry][1]
            )),
            TableEntry::number(row.particles as f64, Format::Plain),
            TableEntry::number(row.neck.width_in_diameters, Format::Fixed(2)),
            TableEntry::number(row.neck.matrix_particles, Format::Fixed(2)),
            TableEntry::number(row.neck.bonds, Format::Fixed(1)).with_note(TableEntry::text(
                format!("{:.1}, {:.1}", row.neck.cut, row.neck.bridging),
            )),
        ];
        for q in 0..quantities.len() {
            line.push(match row.error(q) {
                Some(e) => match e.sd {
                    Some(sd) => {
                        TableEntry::text(format!("{:+.2} ± {:.2} %", 100.0 * e.mean, 100.0 * sd))
                    }
                    None => TableEntry::number(e.mean, Format::SignedPercent(2)),
                },
                None => TableEntry::text("-"),
            });
        }
        errors.push(line);
    }
    r.push_str(&out.table(errors));
    // Needed counts: the width k pooled over the cells of one family (the periodic
    // arrays, or the walled cell, whose walls add errors of their own).
    let family = |g: Geometry| g == Geometry::Walls;
    let pooled = |walls: bool, group: &[usize], target: f64| -> Option<f64> {
        let points: Vec<(f64, f64)> = rows
            .iter()
            .filter(|row| family(cells[row.entry].0.geometry) == walls)
            .map(|row| (row.neck.width_in_diameters, row.worst(group)))
            .collect();
        if points.is_empty() {
            return None;
        }
        needed_width(&points, target)
    };
    let k_of = |walls: bool| {
        (
            pooled(walls, &conductivity, CONDUCTIVITY_TARGET),
            pooled(walls, &moduli, MODULI_TARGET),
        )
    };
    let (k_periodic, k_walls) = (k_of(false), k_of(true));
    let fmt_k = |k: Option<f64>| {
        k.map_or("beyond the measured widths".to_string(), |k| {
            format!("{k:.2}")
        })
    };
    let _ = writeln!(
        r,
        "\n**Particle count each cell needs** for |error of the mean| <= {} % on lambda \
         (both contrasts) and <= {} % on E and G (both contrasts): the smallest measured N \
         from which on every measured N meets it, with w / d there; and the N at which the \
         ligament holds the width k that every measured point of the family with w / d >= \
         k meets, N = N_i (k / (w / d)_i)^2 from the largest measured N_i (d scales as \
         N^-1/2 at a fixed compacity). Periodic arrays: k = {} (lambda), {} (moduli); \
         between walls: k = {} (lambda), {} (moduli).\n",
        100.0 * CONDUCTIVITY_TARGET,
        100.0 * MODULI_TARGET,
        fmt_k(k_periodic.0),
        fmt_k(k_periodic.1),
        fmt_k(k_walls.0),
        fmt_k(k_walls.1)
    );
    let mut needed_table = Table::new(
        "dem_ligaments_needed",
        [
            "cell",
            "worst lambda error at the largest N",
            "needed N (lambda, measured)",
            "w / d there",
            "N for w / d = k (lambda)",
            "worst E, G error at the largest N",
            "needed N (moduli, measured)",
            "w / d there",
            "N for w / d = k (moduli)",
        ],
    );
    for (k, (entry, _)) in cells.iter().enumerate() {
        let mine: Vec<&Row> = rows.iter().filter(|row| row.entry == k).collect();
        let Some(last) = mine.iter().max_by_key(|row| row.particles) else {
            continue;
        };
        let mut line = vec![TableEntry::text(cell_name(entry))];
        let ks = if family(entry.geometry) {
            k_walls
        } else {
            k_periodic
        };
        for (group, target, k_needed) in [
            (&conductivity, CONDUCTIVITY_TARGET, ks.0),
            (&moduli, MODULI_TARGET, ks.1),
        ] {
            let points: Vec<(usize, f64)> = mine
                .iter()
                .map(|row| (row.particles, row.worst(group)))
                .collect();
            let needed = needed_count(&points, target);
            let at = needed.and_then(|n| mine.iter().find(|row| row.particles == n));
            let predicted = k_needed.map(|kk| {
                let ratio = kk / last.neck.width_in_diameters;
                (last.particles as f64 * ratio * ratio).ceil()
            });
            line.push(TableEntry::number(last.worst(group), Format::Percent(2)));
            line.push(match needed {
                Some(n) => TableEntry::number(n as f64, Format::Plain),
                None => TableEntry::text(format!("> {}", last.particles)),
            });
            line.push(at.map_or(TableEntry::text("-"), |row| {
                TableEntry::number(row.neck.width_in_diameters, Format::Fixed(2))
            }));
            line.push(predicted.map_or(TableEntry::text("-"), |n| {
                TableEntry::number(n, Format::Fixed(0))
            }));
        }
        needed_table.push(line);
    }
    r.push_str(&out.table(needed_table));
    r.push_str(&cause(cells, rows));
    // The figure: worst error against w / d, one line per cell.
    let mut panels = Vec::new();
    for (group, target, title) in [
        (
            &conductivity,
            CONDUCTIVITY_TARGET,
            "lambda, c = 0.01 and 100",
        ),
        (&moduli, MODULI_TARGET, "E and G, c = 0.01 and 100"),
    ] {
        let mut layers = Vec::new();
        let mut xs = Vec::new();
        let mut ys = vec![target];
        for (k, (entry, _)) in cells.iter().enumerate() {
            let mut line: Vec<[f64; 2]> = rows
                .iter()
                .filter(|row| row.entry == k)
                .map(|row| [row.neck.width_in_diameters, row.worst(group).max(1e-6)])
                .collect();
            line.sort_by(|a, b| a[0].total_cmp(&b[0]));
            xs.extend(line.iter().map(|p| p[0]));
            ys.extend(line.iter().map(|p| p[1]));
            let colour = series_colour(k);
            let marker = match entry.geometry {
                Geometry::Walls => Marker::Cross,
                _ => Marker::Dot,
            };
            layers.push(Layer::labelled_line(
                &cell_name(entry),
                line.clone(),
                colour,
                2,
            ));
            layers.push(Layer::markers(line, colour, 5, marker));
        }
        if xs.is_empty() {
            continue;
        }
        let lo = xs.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = xs.iter().cloned().fold(0.0, f64::max);
        let (x0, x1) = (0.8 * lo, 1.25 * hi.max(lo * 1.01));
        layers.push(Layer::line(vec![[x0, target], [x1, target]], [0, 0, 0], 1));
        let ylo = ys.iter().cloned().fold(f64::INFINITY, f64::min);
        let yhi = ys.iter().cloned().fold(0.0, f64::max);
        panels.push(Panel::chart(
            &format!("{title}: worst |error of the mean| (black: the target)"),
            Axis::log("ligament width w / d (particle diameters)", x0, x1),
            Axis::log("|relative error|", 0.5 * ylo, 2.0 * yhi),
            layers,
            Corner::UpperRight,
        ));
    }
    if !panels.is_empty() {
        out.figures
            .push(Figure::new("fig_dem_ligaments.png", 1500, 650, panels));
        r.push_str("\n![](fig_dem_ligaments.png)\n");
    }
    r
}

/// The largest |error of the mean| of quantity `q` over the rows that pass `keep`, with
/// the row's w / d (`None` when no row passes).
fn largest(rows: &[Row], q: usize, keep: &dyn Fn(&Row) -> bool) -> Option<(f64, f64)> {
    rows.iter()
        .filter(|row| keep(row))
        .filter_map(|row| {
            row.error(q)
                .map(|e| (e.mean.abs(), row.neck.width_in_diameters))
        })
        .max_by(|a, b| a.0.total_cmp(&b.0))
}

/// The cause paragraph: what the bonds do in a thin ligament, with the measured errors
/// that show it.
fn cause(cells: &[(Entry, Cell)], rows: &[Row]) -> String {
    let q_of = |property: Property, c: f64| {
        quantities()
            .iter()
            .position(|&(_, p, cc)| p == property && cc == c)
            .unwrap_or(0)
    };
    let walls = |row: &Row| cells[row.entry].0.geometry == Geometry::Walls;
    let pct = |v: Option<(f64, f64)>| {
        v.map_or("-".to_string(), |(e, k)| {
            format!("{:.1} % (w / d = {k:.2})", 100.0 * e)
        })
    };
    let bridged = |row: &Row| !walls(row) && row.neck.bridging > 0.0;
    let unbridged_thin =
        |row: &Row| !walls(row) && row.neck.bridging == 0.0 && row.neck.width_in_diameters < 4.0;
    let wide = |row: &Row| row.neck.width_in_diameters >= 4.0;
    let e100 = q_of(Property::Young, 100.0);
    let g100 = q_of(Property::Shear, 100.0);
    let l001 = q_of(Property::Conductivity, 0.01);
    let l100 = q_of(Property::Conductivity, 100.0);
    let scatter = |keep: &dyn Fn(&Row) -> bool| {
        rows.iter()
            .filter(|row| keep(row))
            .filter_map(|row| row.error(l001).and_then(|e| e.sd))
            .fold(None, |m: Option<f64>, s| Some(m.map_or(s, |m| m.max(s))))
            .map_or("-".to_string(), |s| format!("{:.2} %", 100.0 * s))
    };
    let mut r = String::from("\n**Where the error comes from.** ");
    let _ = writeln!(
        r,
        "A particle takes the phase at its centre, and the bonds are those of the Voronoi \
         tessellation. (1) A ligament narrower than about one particle diameter holds no \
         matrix particle on its axis: particles of the two fibres become neighbours across \
         it. The thermal network still gives such a bond the matrix part of its segment (in \
         series with the fibre part), but the beam lattice applies its interface rule only to \
         beams whose end particles differ in phase, so a beam from fibre to fibre across \
         the ligament is a whole fibre beam: it bridges the soft matrix. Largest |error| of \
         E and G at c = 100 in the periodic rows with bridging bonds: {} and {}; in the \
         other periodic rows with w / d < 4: {} and {}. (2) Above that, the ligament is \
         resolved by a few particles whose centres decide where each fibre's staircase \
         surface lies, to within half a diameter on each side: the ligament's width, which \
         sets its conductance and stiffness, is wrong by a fraction of order d / w, and so \
         is the value, with a seed scatter of the same order where the ligament carries the \
         whole flux (insulating fibres, c = 0.01: largest seed deviation of lambda {} at w \
         / d < 4, {} at w / d >= 4). (3) Between walls the thermal test links each boundary \
         cell to the wall over its centre-to-wall distance, with the cell's own \
         conductivity: while the cells on the wall are matrix cells the layer between the \
         fibre and the wall conducts as matrix (largest lambda error at c = 100 without a \
         fibre cell on the wall: {}), a fibre cell on the wall conducts as fibre across the \
         gap (with one: {}). The lattice imposes the wall displacement on the \
         centres of the edge particles (cells with a face on the wall): the half-diameter \
         layer between those centres and the wall is rigid, the ligament to the wall is \
         thinner by about d / 2, and E and G at c = 100 come out too high by an error that \
         decays like d / w (largest: {} and {}; at w / d >= 4: {} and {}).",
        pct(largest(rows, e100, &bridged)),
        pct(largest(rows, g100, &bridged)),
        pct(largest(rows, e100, &unbridged_thin)),
        pct(largest(rows, g100, &unbridged_thin)),
        scatter(&|row| !wide(row)),
        scatter(&wide),
        pct(largest(rows, l100, &|row| walls(row) && row.neck.bridging == 0.0)),
        pct(largest(rows, l100, &|row| walls(row) && row.neck.bridging > 0.0)),
        pct(largest(rows, e100, &walls)),
        pct(largest(rows, g100, &walls)),
        pct(largest(rows, e100, &|row| walls(row) && wide(row))),
        pct(largest(rows, g100, &|row| walls(row) && wide(row))),
    );
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn needed_count_is_where_the_error_stays_within_the_target() {
        let points = [(2000, 0.02), (5000, 0.004), (20000, 0.006), (50000, 0.003)];
        assert_eq!(needed_count(&points, 5e-3), Some(50000));
        assert_eq!(needed_count(&points, 1e-2), Some(5000));
        assert_eq!(needed_count(&points, 1e-3), None);
        assert_eq!(
            needed_width(&[(0.5, 0.1), (1.0, 0.01), (2.0, 0.001)], 0.02),
            Some(1.0)
        );
    }

    #[test]
    fn ligaments_of_the_three_cells() {
        let square = cell_of(Geometry::Square, 0.7, 1.0).unwrap();
        let hex = cell_of(Geometry::Hexagonal, 0.8, 1.0).unwrap();
        let walls = cell_of(Geometry::Walls, 0.6, 1.0).unwrap();
        // Square: each fibre has four neighbours, two ligaments per period; hexagonal:
        // six neighbours per fibre, two fibres, six per period; walls: four.
        for (g, cell, count) in [
            (Geometry::Square, &square, 2),
            (Geometry::Hexagonal, &hex, 6),
            (Geometry::Walls, &walls, 4),
        ] {
            let ligs = ligaments(g, cell).unwrap();
            assert_eq!(ligs.len(), count, "{g:?}");
            let w = ligament_width(g, cell).unwrap();
            for l in &ligs {
                let len = ((l.to[0] - l.from[0]).powi(2) + (l.to[1] - l.from[1]).powi(2)).sqrt();
                assert!(
                    (len - w).abs() < 1e-12 * cell.lx(),
                    "{g:?}: {len} against {w}"
                );
            }
        }
        let l = square.lx();
        let r = l * (0.7 / std::f64::consts::PI).sqrt();
        assert!((ligament_width(Geometry::Square, &square).unwrap() - (l - 2.0 * r)).abs() < 1e-15);
        let r = l * (0.6 / std::f64::consts::PI).sqrt();
        assert!((ligament_width(Geometry::Walls, &walls).unwrap() - (0.5 * l - r)).abs() < 1e-15);
    }
}
