//! Lubachevsky-Stillinger growth of equal hard disks in a periodic square box.
//!
//! Internal units: the box is [0, B)^2 with periodic boundaries, the disks have unit
//! mass, and the velocities are rescaled to the temperature T = 1 (kinetic energy per
//! disk). The common hard-core diameter grows linearly from 0, D(t) = gamma t, while the
//! disks move freely between elastic collisions. Two disks touch when the distance
//! between one disk and a periodic copy of the other is D(t). At a collision, with n the
//! unit normal from i to the copy of j and u = (v_j - v_i).n, the impulse J = gamma - u
//! along n turns the gap rate u - gamma into gamma - u, so the disks separate at least
//! as fast as the contact distance grows.
//!
//! Events are kept in a binary heap. Each disk holds a counter incremented whenever its
//! trajectory changes or its stored position jumps by a period; a prediction stores the
//! counters of its disks and is dropped (and its disk re-predicted) when one has moved
//! on. A grid of m x m cells of side B / m >= D_final limits the partners of a disk to
//! the 3 x 3 cells around its own, taken with the periodic shift of each neighbouring
//! cell (for m < 3 a cell appears more than once in the stencil, each time with another
//! shift, so every periodic copy within reach is still seen exactly once). A disk leaving
//! the box through a side re-enters through the opposite side (its position wraps).
//!
//! Growth pumps kinetic energy in; every [`WINDOW_COLLISIONS_PER_DISK`] N collisions the
//! velocities are rescaled to T = 1 and all predictions rebuilt, and the reduced pressure
//! Z = 1 + sum(J D) / (2 N T dt) of the window (collision virial) is measured. The run
//! stops when D reaches the requested diameter, or fails to when Z exceeds
//! `stop_pressure` (the disks are jamming) or the event budget is spent.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::stages::packing::radii::Rng;

/// Disk-disk collisions per disk between two velocity rescalings (pressure windows).
pub const WINDOW_COLLISIONS_PER_DISK: usize = 10;

/// Controls of the growth.
#[derive(Debug, Clone, Copy)]
pub struct GrowthParams {
    /// Growth rate gamma of the hard-core diameter, in box units per unit time, the
    /// thermal speed being of order 1 (T = 1).
    pub growth_rate: f64,
    /// Reduced pressure Z above which the disks count as jammed and the run stops.
    pub stop_pressure: f64,
    /// Event budget per disk (the run stops when it is spent).
    pub max_events_per_disk: u64,
}

/// What the growth did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GrowthOutcome {
    /// True when the diameter reached the target; false when the run stopped on the
    /// pressure or the event budget.
    pub reached: bool,
    /// The hard-core diameter at the end (box units).
    pub diameter: f64,
    /// Events processed (collisions, cell and box crossings, re-predictions).
    pub events: u64,
    /// Disk-disk collisions.
    pub collisions: u64,
    /// Last measured reduced pressure Z (1 before the first window closes).
    pub pressure: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    /// Collision with the copy of disk `j` shifted by `shift` periods; `count` is the
    /// counter of j when predicted.
    Disk {
        j: usize,
        count: u64,
        shift: [i8; 2],
    },
    /// Leaving the current cell along `axis` in direction `step` (+1 / -1).
    Cell { axis: usize, step: i8 },
}

#[derive(Debug, Clone, Copy)]
struct Event {
    time: f64,
    i: usize,
    count: u64,
    kind: Kind,
}

impl PartialEq for Event {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl Eq for Event {}
impl PartialOrd for Event {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Event {
    /// Reversed so that the max-heap pops the earliest event (ties: lowest disk index,
    /// then lowest counter), which makes the run deterministic.
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .time
            .total_cmp(&self.time)
            .then(other.i.cmp(&self.i))
            .then(other.count.cmp(&self.count))
    }
}

#[derive(Debug, Clone, Copy)]
struct Disk {
    /// Position at time `t` (box units, in [0, B) up to rounding).
    p: [f64; 2],
    /// Velocity.
    v: [f64; 2],
    /// Time of the last update.
    t: f64,
}

struct Growth {
    box_side: f64,
    gamma: f64,
    disk: Vec<Disk>,
    count: Vec<u64>,
    cell_xy: Vec<[usize; 2]>,
    cells: Vec<Vec<usize>>,
    n_cells: usize,
    width: f64,
    heap: BinaryHeap<Event>,
}

impl Growth {
    fn diameter(&self, t: f64) -> f64 {
        self.gamma * t
    }

    fn position_at(&self, i: usize, t: f64) -> [f64; 2] {
        let d = &self.disk[i];
        let dt = t - d.t;
        [d.p[0] + d.v[0] * dt, d.p[1] + d.v[1] * dt]
    }

    fn advance(&mut self, i: usize, t: f64) {
        self.disk[i].p = self.position_at(i, t);
        self.disk[i].t = t;
    }

    /// Vector from disk i to the copy of disk j shifted by `shift` periods, at time `t`.
    fn offset(&self, i: usize, j: usize, shift: [i8; 2], t: f64) -> [f64; 2] {
        let pi = self.position_at(i, t);
        let pj = self.position_at(j, t);
        [
            pj[0] + shift[0] as f64 * self.box_side - pi[0],
            pj[1] + shift[1] as f64 * self.box_side - pi[1],
        ]
    }

    /// Time from `now` until disk i touches the copy of j shifted by `shift`, if ever.
    fn pair_time(&self, i: usize, j: usize, shift: [i8; 2], now: f64) -> Option<f64> {
        let dx = self.offset(i, j, shift, now);
        let dv = [
            self.disk[j].v[0] - self.disk[i].v[0],
            self.disk[j].v[1] - self.disk[i].v[1],
        ];
        let reach = self.diameter(now);
        let g = self.gamma;
        // |dx + dv s|^2 = (reach + g s)^2: qa s^2 + 2 qb s + qc = 0.
        let qa = dv[0] * dv[0] + dv[1] * dv[1] - g * g;
        let qb = dx[0] * dv[0] + dx[1] * dv[1] - reach * g;
        let qc = dx[0] * dx[0] + dx[1] * dx[1] - reach * reach;
        if qc <= 0.0 {
            // In contact (to rounding): collide now when closing, else when the growth
            // catches up with the separation.
            if qb < 0.0 {
                return Some(0.0);
            }
            if qa < 0.0 {
                let disc = (qb * qb - qa * qc).max(0.0);
                return Some(((qb + disc.sqrt()) / -qa).max(0.0));
            }
            return None;
        }
        if qb >= 0.0 && qa >= 0.0 {
            return None;
        }
        let disc = qb * qb - qa * qc;
        if disc < 0.0 {
            return None;
        }
        // The smaller root, in the form that does not cancel.
        Some(qc / (disc.sqrt() - qb))
    }

    /// Predicts the next event of disk i from time `now` and pushes it.
    fn predict(&mut self, i: usize, now: f64) {
        let p = self.position_at(i, now);
        let v = self.disk[i].v;
        let mut best = f64::INFINITY;
        let mut kind = Kind::Cell { axis: 0, step: 1 };
        for axis in 0..2 {
            let c = self.cell_xy[i][axis];
            if v[axis] > 0.0 {
                let t = (((c + 1) as f64 * self.width - p[axis]) / v[axis]).max(0.0);
                if t < best {
                    best = t;
                    kind = Kind::Cell { axis, step: 1 };
                }
            } else if v[axis] < 0.0 {
                let t = ((c as f64 * self.width - p[axis]) / v[axis]).max(0.0);
                if t < best {
                    best = t;
                    kind = Kind::Cell { axis, step: -1 };
                }
            }
        }
        let m = self.n_cells as isize;
        let [cx, cy] = self.cell_xy[i];
        for oy in -1..=1isize {
            let uy = cy as isize + oy;
            let (wy, sy) = (uy.rem_euclid(m), uy.div_euclid(m) as i8);
            for ox in -1..=1isize {
                let ux = cx as isize + ox;
                let (wx, sx) = (ux.rem_euclid(m), ux.div_euclid(m) as i8);
                let shift = [sx, sy];
                for &j in &self.cells[(wy * m + wx) as usize] {
                    // A disk never meets its own copies: D < B.
                    if j == i {
                        continue;
                    }
                    if let Some(t) = self.pair_time(i, j, shift, now) {
                        if t < best {
                            best = t;
                            kind = Kind::Disk {
                                j,
                                count: self.count[j],
                                shift,
                            };
                        }
                    }
                }
            }
        }
        if best.is_finite() {
            self.heap.push(Event {
                time: now + best,
                i,
                count: self.count[i],
                kind,
            });
        }
    }

    fn kinetic_energy(&self) -> f64 {
        self.disk
            .iter()
            .map(|d| 0.5 * (d.v[0] * d.v[0] + d.v[1] * d.v[1]))
            .sum()
    }

    /// Advances every disk to `now`, rescales the velocities to T = 1 (when they are not
    /// all zero) and rebuilds every prediction.
    fn rescale(&mut self, now: f64) {
        let n = self.disk.len();
        let energy = self.kinetic_energy();
        let factor = if energy > 0.0 {
            (n as f64 / energy).sqrt()
        } else {
            1.0
        };
        for i in 0..n {
            self.advance(i, now);
            self.disk[i].v[0] *= factor;
            self.disk[i].v[1] *= factor;
            self.count[i] += 1;
        }
        self.heap.clear();
        for i in 0..n {
            self.predict(i, now);
        }
    }

    /// Disk i enters the neighbouring cell along `axis`; through the box side it wraps
    /// to the opposite side, which moves its stored position by a period and so
    /// invalidates the predictions made with its old position.
    fn cross(&mut self, i: usize, axis: usize, step: i8, now: f64) {
        self.advance(i, now);
        let old = self.cell_xy[i];
        let mut new = old;
        let m = self.n_cells;
        if step > 0 {
            if old[axis] + 1 == m {
                new[axis] = 0;
                self.disk[i].p[axis] -= self.box_side;
                self.count[i] += 1;
            } else {
                new[axis] = old[axis] + 1;
            }
        } else if old[axis] == 0 {
            new[axis] = m - 1;
            self.disk[i].p[axis] += self.box_side;
            self.count[i] += 1;
        } else {
            new[axis] = old[axis] - 1;
        }
        // With m = 1 a wrapping disk stays in the only cell.
        if new != old {
            let list = &mut self.cells[old[1] * m + old[0]];
            if let Some(k) = list.iter().position(|&x| x == i) {
                list.swap_remove(k);
            }
            self.cells[new[1] * m + new[0]].push(i);
            self.cell_xy[i] = new;
        }
        self.predict(i, now);
    }

    /// Elastic collision of disk i with the copy of j shifted by `shift`, at `now`;
    /// returns the virial term J D.
    fn collide(&mut self, i: usize, j: usize, shift: [i8; 2], now: f64) -> f64 {
        self.advance(i, now);
        self.advance(j, now);
        let dx = self.offset(i, j, shift, now);
        let d = (dx[0] * dx[0] + dx[1] * dx[1]).sqrt();
        let normal = [dx[0] / d, dx[1] / d];
        let u = (self.disk[j].v[0] - self.disk[i].v[0]) * normal[0]
            + (self.disk[j].v[1] - self.disk[i].v[1]) * normal[1];
        // Unit masses: reduced mass 1/2, impulse 2 (1/2) (gamma - u).
        let impulse = (self.gamma - u).max(0.0);
        for (k, nk) in normal.iter().enumerate() {
            self.disk[i].v[k] -= impulse * nk;
            self.disk[j].v[k] += impulse * nk;
        }
        self.count[i] += 1;
        self.count[j] += 1;
        self.predict(i, now);
        self.predict(j, now);
        impulse * d
    }
}

/// Grows the hard-core diameter of the disks at `positions` (box units, in [0, B)^2,
/// distinct) from 0 to `target_diameter` in the periodic box of side `box_side`,
/// updating the positions (wrapped into [0, B)^2). On success every pair of disks is at
/// least `target_diameter` apart under the periodic wrap, to rounding.
///
/// Requires `target_diameter < box_side` (no disk meets its own copies).
pub fn grow(
    box_side: f64,
    positions: &mut [[f64; 2]],
    target_diameter: f64,
    params: &GrowthParams,
    rng: &mut Rng,
) -> GrowthOutcome {
    let n = positions.len();
    debug_assert!(target_diameter < box_side);
    let n_cells = ((box_side / target_diameter).floor() as usize).clamp(1, 4096);
    let width = box_side / n_cells as f64;
    let mut velocity: Vec<[f64; 2]> = (0..n)
        .map(|_| {
            let (x, y) = rng.normal_pair();
            [x, y]
        })
        .collect();
    if n > 1 {
        // Zero total momentum (the box does not drift); not for a lone disk, which would
        // then stand still.
        for axis in 0..2 {
            let mean = velocity.iter().map(|v| v[axis]).sum::<f64>() / n as f64;
            for v in velocity.iter_mut() {
                v[axis] -= mean;
            }
        }
    }
    let coord = |x: f64| ((x / width).floor().max(0.0) as usize).min(n_cells - 1);
    let cell_xy: Vec<[usize; 2]> = positions
        .iter()
        .map(|p| [coord(p[0]), coord(p[1])])
        .collect();
    let mut cells = vec![Vec::new(); n_cells * n_cells];
    for (i, c) in cell_xy.iter().enumerate() {
        cells[c[1] * n_cells + c[0]].push(i);
    }
    let mut run = Growth {
        box_side,
        gamma: params.growth_rate,
        disk: (0..n)
            .map(|i| Disk {
                p: positions[i],
                v: velocity[i],
                t: 0.0,
            })
            .collect(),
        count: vec![0; n],
        cell_xy,
        cells,
        n_cells,
        width,
        heap: BinaryHeap::with_capacity(4 * n),
    };
    let t_stop = target_diameter / run.gamma;
    let budget = params.max_events_per_disk.saturating_mul(n as u64);
    let mut now = 0.0;
    run.rescale(now);
    let mut events = 0u64;
    let mut collisions = 0u64;
    let mut window_start = 0.0;
    let mut window_virial = 0.0;
    let mut window_collisions = 0usize;
    let mut pressure = 1.0;
    let mut reached = true;
    while let Some(event) = run.heap.pop() {
        if event.time >= t_stop {
            break;
        }
        if events >= budget {
            reached = false;
            break;
        }
        if event.count != run.count[event.i] {
            continue;
        }
        let i = event.i;
        now = event.time;
        events += 1;
        match event.kind {
            Kind::Disk { j, count, shift } => {
                if count != run.count[j] {
                    run.predict(i, now);
                    continue;
                }
                window_virial += run.collide(i, j, shift, now);
                window_collisions += 1;
                collisions += 1;
            }
            Kind::Cell { axis, step } => run.cross(i, axis, step, now),
        }
        if window_collisions >= WINDOW_COLLISIONS_PER_DISK * n {
            let temperature = run.kinetic_energy() / n as f64;
            let span = now - window_start;
            if span > 0.0 {
                pressure = 1.0 + window_virial / (2.0 * n as f64 * temperature * span);
            }
            window_start = now;
            window_virial = 0.0;
            window_collisions = 0;
            if pressure > params.stop_pressure {
                reached = false;
                break;
            }
            run.rescale(now);
        }
    }
    if reached {
        now = t_stop;
    }
    for i in 0..n {
        run.advance(i, now);
    }
    for (p, d) in positions.iter_mut().zip(&run.disk) {
        *p = [
            crate::core::microstructure::wrap_coordinate(d.p[0], box_side),
            crate::core::microstructure::wrap_coordinate(d.p[1], box_side),
        ];
    }
    GrowthOutcome {
        reached,
        diameter: run.diameter(now),
        events,
        collisions,
        pressure,
    }
}
