//! Lubachevsky-Stillinger growth: event-driven hard-disk dynamics with radii growing in
//! proportion, in the square box [0, B]^2 with hard walls.
//!
//! Radii r_i(t) = a_i sigma(t), sigma(t) = sigma_0 + gamma t; masses m_i = a_i^2. A
//! disk-disk collision reverses the normal gap rate: with n the unit normal from i to j,
//! u = (v_j - v_i).n and g = (a_i + a_j) gamma the rate at which the contact distance
//! grows, the gap rate u - g becomes g - u (impulse J = 2 m_red (g - u) along n); a wall
//! collision does the same with the wall. Disks are advanced lazily (each keeps the time
//! of its last update), events are kept in a binary heap with per-disk collision counters
//! that invalidate stale predictions, and a cell grid (cells wider than the largest
//! contact distance the run can reach) limits each prediction to the 3 x 3 neighbouring
//! cells: each event costs O(log N), so the run costs about N log N per unit of time.
//!
//! Growth pumps kinetic energy in; every 4 N collisions all velocities are rescaled to the
//! temperature T = 1 (kinetic energy per disk, 2D) and every prediction is rebuilt. Over
//! each such window the reduced pressure Z = P A / (N T) = 1 + sum(J R) / (2 N T dt) is
//! measured from the collision virial (R = r_i + r_j at contact). Stop rule: Z above
//! `stop_pressure` (the pressure diverges at jamming as Z ~ 2 / (1 - phi / phi_J)), or the
//! event budget spent.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use super::radii::Rng;

/// Disk-disk collisions per disk between two velocity rescalings (pressure windows).
pub const WINDOW_COLLISIONS_PER_DISK: usize = 10;

/// Controls of the event-driven stage.
#[derive(Debug, Clone, Copy)]
pub struct LsaParams {
    /// Growth rate gamma of the radius scale, in units of the thermal speed (T = 1).
    pub growth_rate: f64,
    /// Reduced pressure Z at which the stage stops.
    pub stop_pressure: f64,
    /// Event budget per disk (the stage stops when it is spent).
    pub max_events_per_particle: u64,
}

/// What the stage did.
#[derive(Debug, Clone, Copy)]
pub struct LsaOutcome {
    /// Events processed (collisions, wall collisions, cell crossings).
    pub events: u64,
    /// Disk-disk collisions.
    pub collisions: u64,
    /// Last measured reduced pressure Z.
    pub pressure: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    /// Collision with disk `j` whose counter was `count`.
    Disk { j: usize, count: u64 },
    /// Wall collision: axis 0 (x) or 1 (y), `high` for the wall at B.
    Wall { axis: usize, high: bool },
    /// Entering the neighbouring cell along `axis` in direction `step` (+1 / -1).
    Cell { axis: usize, step: isize },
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
    /// Reversed so that the max-heap pops the earliest event (ties: lowest disk index).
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
    /// Position at time `t`.
    p: [f64; 2],
    /// Velocity.
    v: [f64; 2],
    /// Time of the last update.
    t: f64,
    /// Relative radius a_i.
    a: f64,
}

struct State<'a> {
    box_side: f64,
    a: &'a [f64],
    mass: Vec<f64>,
    sigma0: f64,
    gamma: f64,
    /// Per-disk state kept together (one cache line per neighbour in predictions).
    disk: Vec<Disk>,
    count: Vec<u64>,
    cell_xy: Vec<[usize; 2]>,
    cells: Vec<Vec<usize>>,
    n_cells: usize,
    width: f64,
    heap: BinaryHeap<Event>,
}

impl State<'_> {
    fn sigma(&self, t: f64) -> f64 {
        self.sigma0 + self.gamma * t
    }

    fn position_at(&self, i: usize, t: f64) -> [f64; 2] {
        let dt = t - self.disk[i].t;
        [
            self.disk[i].p[0] + self.disk[i].v[0] * dt,
            self.disk[i].p[1] + self.disk[i].v[1] * dt,
        ]
    }

    fn advance(&mut self, i: usize, t: f64) {
        self.disk[i].p = self.position_at(i, t);
        self.disk[i].t = t;
    }

    /// Time from `now` to the contact of i and j, if they meet.
    fn pair_time(&self, i: usize, j: usize, now: f64) -> Option<f64> {
        let pi = self.position_at(i, now);
        let pj = self.position_at(j, now);
        let dx = [pj[0] - pi[0], pj[1] - pi[1]];
        let dv = [
            self.disk[j].v[0] - self.disk[i].v[0],
            self.disk[j].v[1] - self.disk[i].v[1],
        ];
        let sum = self.disk[i].a + self.disk[j].a;
        let reach = sum * self.sigma(now);
        let g = sum * self.gamma;
        let qa = dv[0] * dv[0] + dv[1] * dv[1] - g * g;
        let qb = dx[0] * dv[0] + dx[1] * dv[1] - reach * g;
        let qc = dx[0] * dx[0] + dx[1] * dx[1] - reach * reach;
        if qc <= 0.0 {
            // Touching (to rounding): collide now if closing, else when growth catches up.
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
        Some(qc / (disc.sqrt() - qb))
    }

    /// Predicts the next event of disk i from time `now` and pushes it.
    fn predict(&mut self, i: usize, now: f64) {
        let p = self.position_at(i, now);
        let v = self.disk[i].v;
        let r = self.a[i] * self.sigma(now);
        let growth = self.a[i] * self.gamma;
        let mut best = f64::INFINITY;
        let mut kind = Kind::Cell { axis: 0, step: 1 };
        for axis in 0..2 {
            // Walls: gap p - r (low) or B - p - r (high), closing rate v - growth etc.
            let low_rate = v[axis] - growth;
            if low_rate < 0.0 {
                let t = ((p[axis] - r) / -low_rate).max(0.0);
                if t < best {
                    best = t;
                    kind = Kind::Wall { axis, high: false };
                }
            }
            let high_rate = -v[axis] - growth;
            if high_rate < 0.0 {
                let t = ((self.box_side - p[axis] - r) / -high_rate).max(0.0);
                if t < best {
                    best = t;
                    kind = Kind::Wall { axis, high: true };
                }
            }
            // Cell crossings.
            let c = self.cell_xy[i][axis];
            if v[axis] > 0.0 && c + 1 < self.n_cells {
                let t = (((c + 1) as f64 * self.width - p[axis]) / v[axis]).max(0.0);
                if t < best {
                    best = t;
                    kind = Kind::Cell { axis, step: 1 };
                }
            } else if v[axis] < 0.0 && c > 0 {
                let t = ((c as f64 * self.width - p[axis]) / v[axis]).max(0.0);
                if t < best {
                    best = t;
                    kind = Kind::Cell { axis, step: -1 };
                }
            }
        }
        let [cx, cy] = self.cell_xy[i];
        for ny in cy.saturating_sub(1)..=(cy + 1).min(self.n_cells - 1) {
            for nx in cx.saturating_sub(1)..=(cx + 1).min(self.n_cells - 1) {
                for &j in &self.cells[ny * self.n_cells + nx] {
                    if j == i {
                        continue;
                    }
                    if let Some(t) = self.pair_time(i, j, now) {
                        if t < best {
                            best = t;
                            kind = Kind::Disk {
                                j,
                                count: self.count[j],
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
        (0..self.a.len())
            .map(|i| 0.5 * self.mass[i] * (self.disk[i].v[0].powi(2) + self.disk[i].v[1].powi(2)))
            .sum()
    }

    /// Advances every disk to `now`, rescales velocities to T = 1, rebuilds predictions.
    fn rescale(&mut self, now: f64) {
        let n = self.a.len();
        let factor = (n as f64 / self.kinetic_energy()).sqrt();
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
}

/// Runs the growth from `positions` (non-overlapping at radius scale `scale`), updating
/// both: on return the disks touch at most (to rounding) at the final `scale`.
pub fn grow(
    box_side: f64,
    positions: &mut [[f64; 2]],
    relative_radii: &[f64],
    scale: &mut f64,
    params: &LsaParams,
    rng: &mut Rng,
) -> LsaOutcome {
    let n = positions.len();
    let a = relative_radii;
    let a_max = a.iter().cloned().fold(0.0, f64::max);
    let area_relative: f64 = a.iter().map(|&ai| std::f64::consts::PI * ai * ai).sum();
    let sigma_max = (0.9069 * box_side * box_side / area_relative).sqrt();
    let n_cells = ((box_side / (2.0 * a_max * sigma_max * 1.001)).floor() as usize).max(1);
    let width = box_side / n_cells as f64;
    let mass: Vec<f64> = a.iter().map(|&ai| ai * ai).collect();
    // Random velocities, zero mean momentum, then T = 1.
    let mut vel: Vec<[f64; 2]> = (0..n)
        .map(|_| {
            let (x, y) = rng.normal_pair();
            [x, y]
        })
        .collect();
    let total_mass: f64 = mass.iter().sum();
    for axis in 0..2 {
        let p: f64 = (0..n).map(|i| mass[i] * vel[i][axis]).sum::<f64>() / total_mass;
        for v in vel.iter_mut() {
            v[axis] -= p;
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
    let mut st = State {
        box_side,
        a,
        mass,
        sigma0: *scale,
        gamma: params.growth_rate,
        disk: (0..n)
            .map(|i| Disk {
                p: positions[i],
                v: vel[i],
                t: 0.0,
                a: a[i],
            })
            .collect(),
        count: vec![0; n],
        cell_xy,
        cells,
        n_cells,
        width,
        heap: BinaryHeap::with_capacity(4 * n),
    };
    // The growth may not pass the hexagonal compacity.
    let t_max = (sigma_max * 0.999 - st.sigma0) / st.gamma;
    let mut now = 0.0;
    st.rescale(now);
    let mut events = 0u64;
    let mut collisions = 0u64;
    let mut window_start = 0.0;
    let mut window_virial = 0.0;
    let mut window_collisions = 0usize;
    let mut pressure = 1.0;
    let budget = params.max_events_per_particle.saturating_mul(n as u64);
    while let Some(ev) = st.heap.pop() {
        if ev.time > t_max || events >= budget {
            break;
        }
        if ev.count != st.count[ev.i] {
            continue;
        }
        let i = ev.i;
        now = ev.time;
        events += 1;
        match ev.kind {
            Kind::Disk { j, count } => {
                if count != st.count[j] {
                    st.predict(i, now);
                    continue;
                }
                st.advance(i, now);
                st.advance(j, now);
                let dx = [
                    st.disk[j].p[0] - st.disk[i].p[0],
                    st.disk[j].p[1] - st.disk[i].p[1],
                ];
                let d = (dx[0] * dx[0] + dx[1] * dx[1]).sqrt();
                let nrm = [dx[0] / d, dx[1] / d];
                let u = (st.disk[j].v[0] - st.disk[i].v[0]) * nrm[0]
                    + (st.disk[j].v[1] - st.disk[i].v[1]) * nrm[1];
                let g = (a[i] + a[j]) * st.gamma;
                let m_red = st.mass[i] * st.mass[j] / (st.mass[i] + st.mass[j]);
                let impulse = 2.0 * m_red * (g - u).max(0.0);
                for (k, nk) in nrm.iter().enumerate() {
                    st.disk[i].v[k] -= impulse / st.mass[i] * nk;
                    st.disk[j].v[k] += impulse / st.mass[j] * nk;
                }
                st.count[i] += 1;
                st.count[j] += 1;
                window_virial += impulse * d;
                window_collisions += 1;
                collisions += 1;
                st.predict(i, now);
                st.predict(j, now);
            }
            Kind::Wall { axis, high } => {
                st.advance(i, now);
                let growth = a[i] * st.gamma;
                st.disk[i].v[axis] = if high {
                    -st.disk[i].v[axis] - 2.0 * growth
                } else {
                    2.0 * growth - st.disk[i].v[axis]
                };
                st.count[i] += 1;
                st.predict(i, now);
            }
            Kind::Cell { axis, step } => {
                let old = st.cell_xy[i];
                let mut new = old;
                new[axis] = (old[axis] as isize + step) as usize;
                let list = &mut st.cells[old[1] * n_cells + old[0]];
                if let Some(k) = list.iter().position(|&x| x == i) {
                    list.swap_remove(k);
                }
                st.cells[new[1] * n_cells + new[0]].push(i);
                st.cell_xy[i] = new;
                st.predict(i, now);
            }
        }
        if window_collisions >= WINDOW_COLLISIONS_PER_DISK * n {
            let temperature = st.kinetic_energy() / n as f64;
            let span = now - window_start;
            if span > 0.0 {
                pressure = 1.0 + window_virial / (2.0 * n as f64 * temperature * span);
            }
            window_start = now;
            window_virial = 0.0;
            window_collisions = 0;
            if pressure > params.stop_pressure {
                break;
            }
            st.rescale(now);
        }
    }
    for i in 0..n {
        st.advance(i, now);
    }
    for (p, d) in positions.iter_mut().zip(&st.disk) {
        *p = d.p;
    }
    *scale = st.sigma(now);
    LsaOutcome {
        events,
        collisions,
        pressure,
    }
}
