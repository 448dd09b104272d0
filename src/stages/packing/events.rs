//! Lubachevsky-Stillinger growth: event-driven hard-disk dynamics with radii growing in
//! proportion, in a rectangle [0, Lx] x [0, Ly] bounded by hard walls or periodic.
//!
//! One engine serves the packing of the DEM plate (polydisperse disks between walls, or
//! periodic) and the random fibre cells (equal disks, periodic, diameter grown from 0).
//!
//! Radii r_i(t) = a_i sigma(t), sigma(t) = sigma_0 + gamma t, masses m_i (a_i^2 or 1). A
//! disk-disk collision reverses the normal gap rate: with n the unit normal from i to j
//! (to the nearest periodic copy of j for a periodic box), u = (v_j - v_i).n and
//! g = (a_i + a_j) gamma the rate at which the contact distance grows, the gap rate u - g
//! becomes g - u (impulse J = 2 m_red (g - u) along n); a wall collision does the same
//! with the wall. Disks are advanced lazily (each keeps the time of its last update).
//!
//! Event queue: every disk holds exactly one predicted event (its earliest collision,
//! wall contact or cell crossing) in an indexed binary heap of N entries keyed by
//! (time, disk), updated in place when the disk is re-predicted. Per-disk counters, bumped
//! whenever a trajectory changes (or a periodic disk's stored position jumps by a period),
//! detect a prediction made against a partner that has moved on since: that event is not
//! a collision, and the disk is re-predicted at its time. A grid of cells at least as wide
//! as the largest contact distance of the run limits each prediction to the 3 x 3 cells
//! around the disk (with the periodic shift of each neighbouring cell; with fewer than 3
//! cells along an axis a cell appears more than once in the stencil, each time with
//! another shift, so every copy within reach is seen once). Each event costs O(log N).
//!
//! Growth pumps kinetic energy in; every [`WINDOW_COLLISIONS_PER_DISK`] N disk-disk
//! collisions all velocities are rescaled to the temperature T = 1 (kinetic energy per
//! disk, 2D) and every prediction is rebuilt. Over each such window the reduced pressure
//! Z = P A / (N T) = 1 + sum(J R) / (2 N T dt) is measured from the collision virial
//! (R = r_i + r_j at contact). The run stops when sigma reaches the requested scale
//! (`reached`), or fails to when Z exceeds `stop_pressure` (the pressure diverges at
//! jamming as Z ~ 2 / (1 - phi / phi_J)) or the event budget is spent.

use super::radii::Rng;

/// Disk-disk collisions per disk between two velocity rescalings (pressure windows).
pub const WINDOW_COLLISIONS_PER_DISK: usize = 10;

/// The boundary of the rectangle [0, Lx] x [0, Ly].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Boundary {
    /// Hard walls on the four sides: disks stay inside.
    Walls,
    /// Periodic along both axes: distances are taken to the nearest periodic copy and
    /// a disk leaving through a side re-enters through the opposite one.
    Periodic,
}

/// Masses of the disks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Masses {
    /// m_i = a_i^2 (uniform density, unit thickness).
    RadiusSquared,
    /// m_i = 1.
    Unit,
}

/// Controls of one growth run (lengths in box units, times in the units where T = 1).
#[derive(Debug, Clone, Copy)]
pub struct GrowthParams {
    /// Box sides [Lx, Ly].
    pub lengths: [f64; 2],
    pub boundary: Boundary,
    pub masses: Masses,
    /// Cells of the neighbour grid along x and y; each cell must be at least as wide as
    /// the largest contact distance (a_i + a_j) sigma the run can reach.
    pub cells: [usize; 2],
    /// Growth rate gamma of the radius scale sigma (box units per unit time).
    pub growth_rate: f64,
    /// Scale sigma at which the run stops as `reached`.
    pub stop_scale: f64,
    /// Reduced pressure Z above which the run stops as jammed.
    pub stop_pressure: f64,
    /// Event budget per disk (the run stops when it is spent).
    pub max_events_per_disk: u64,
}

/// What a growth run did, with the counters that locate its cost.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GrowthOutcome {
    /// True when sigma reached `stop_scale` (or no event was left); false when the run
    /// stopped on the pressure or the event budget.
    pub reached: bool,
    /// Radius scale sigma at the end.
    pub scale: f64,
    /// Events processed: disk and wall collisions, cell crossings and re-predictions of
    /// a disk whose predicted partner had moved on.
    pub events: u64,
    /// Disk-disk collisions.
    pub collisions: u64,
    /// Wall collisions.
    pub wall_collisions: u64,
    /// Cell crossings (including periodic wraps).
    pub cell_crossings: u64,
    /// Events dropped because the predicted partner had moved on (re-predicted).
    pub stale_events: u64,
    /// Predictions made (each scans the 3 x 3 cells around the disk).
    pub predictions: u64,
    /// Disk pairs tested by the predictions.
    pub pair_tests: u64,
    /// Velocity rescalings (each rebuilds all N predictions).
    pub rescales: u64,
    /// Largest number of disks seen in one cell.
    pub max_cell_occupancy: usize,
    /// Last measured reduced pressure Z (1 before the first window closes).
    pub pressure: f64,
}

/// A predicted event of one disk.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    /// Collision with the copy of disk `j` shifted by `shift` periods; `count` is the
    /// counter of j when predicted.
    Disk { j: u32, count: u64, shift: [i8; 2] },
    /// Wall collision: axis 0 (x) or 1 (y), `high` for the wall at L.
    Wall { axis: usize, high: bool },
    /// Entering the neighbouring cell along `axis` in direction `step` (+1 / -1).
    Cell { axis: usize, step: i8 },
}

/// Indexed binary min-heap of one event time per disk, ordered by (time, disk index):
/// the earliest event first, ties to the lowest index, so runs are deterministic. Each
/// heap entry holds its time and its disk, so that a sift compares entries in place.
struct EventQueue {
    /// Heap of (event time, disk index).
    heap: Vec<(f64, u32)>,
    /// Position of each disk in `heap`.
    slot: Vec<u32>,
}

impl EventQueue {
    fn new(n: usize) -> Self {
        EventQueue {
            heap: (0..n as u32).map(|i| (f64::INFINITY, i)).collect(),
            slot: (0..n as u32).collect(),
        }
    }

    #[inline]
    fn before(a: (f64, u32), b: (f64, u32)) -> bool {
        a.0 < b.0 || (a.0 == b.0 && a.1 < b.1)
    }

    /// The disk of the earliest event and its time.
    #[inline]
    fn first(&self) -> (usize, f64) {
        let (t, i) = self.heap[0];
        (i as usize, t)
    }

    /// Sets the event time of disk `i` (infinite: no event) and restores the heap.
    fn set(&mut self, i: usize, t: f64) {
        let k = self.slot[i] as usize;
        let old = self.heap[k].0;
        self.heap[k].0 = t;
        if t < old {
            self.sift_up(k);
        } else {
            self.sift_down(k);
        }
    }

    /// Sets the event time of disk `i` without restoring the heap (then [`Self::rebuild`]).
    #[inline]
    fn set_unordered(&mut self, i: usize, t: f64) {
        self.heap[self.slot[i] as usize].0 = t;
    }

    /// Restores the heap after [`Self::set_unordered`] (a linear-time heap build).
    fn rebuild(&mut self) {
        let n = self.heap.len();
        for k in (0..n / 2).rev() {
            self.sift_down(k);
        }
    }

    fn sift_up(&mut self, mut k: usize) {
        let item = self.heap[k];
        while k > 0 {
            let parent = (k - 1) / 2;
            let p = self.heap[parent];
            if !Self::before(item, p) {
                break;
            }
            self.heap[k] = p;
            self.slot[p.1 as usize] = k as u32;
            k = parent;
        }
        self.heap[k] = item;
        self.slot[item.1 as usize] = k as u32;
    }

    fn sift_down(&mut self, mut k: usize) {
        let n = self.heap.len();
        let item = self.heap[k];
        loop {
            let left = 2 * k + 1;
            if left >= n {
                break;
            }
            let right = left + 1;
            let child = if right < n && Self::before(self.heap[right], self.heap[left]) {
                right
            } else {
                left
            };
            let c = self.heap[child];
            if !Self::before(c, item) {
                break;
            }
            self.heap[k] = c;
            self.slot[c.1 as usize] = k as u32;
            k = child;
        }
        self.heap[k] = item;
        self.slot[item.1 as usize] = k as u32;
    }
}

/// How a prediction searches the disks of the 3 x 3 cells for the earliest collision.
/// Both give the same events, the same times and so the same packing, bit for bit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PairSearch {
    /// Candidates copied into contiguous arrays and timed in one vectorized loop.
    #[default]
    Batched,
    /// One disk at a time, straight from the cell lists (the reference).
    Reference,
}

/// The disk whose next event is predicted, at the prediction time `now`.
struct Mover {
    p: [f64; 2],
    v: [f64; 2],
    a: f64,
    now: f64,
    /// Radius scale sigma(now).
    sigma: f64,
    gamma: f64,
}

/// The candidate partners of one prediction, structure of arrays: state of disk j at its
/// last update, the periodic offset (shift times the sides) of its copy, and the
/// computed time from `now` to contact. The first `n` entries are the candidates; the
/// arrays are longer (a whole number of 256-bit vectors, whatever is left there from
/// earlier predictions is timed too and ignored).
#[derive(Default)]
struct Candidates {
    n: usize,
    j: Vec<u32>,
    shift: Vec<[i8; 2]>,
    px: Vec<f64>,
    py: Vec<f64>,
    vx: Vec<f64>,
    vy: Vec<f64>,
    t: Vec<f64>,
    a: Vec<f64>,
    off_x: Vec<f64>,
    off_y: Vec<f64>,
    time: Vec<f64>,
}

/// Lanes of the batched timing loop (a 256-bit vector of f64).
const LANES: usize = 4;

impl Candidates {
    /// Empties the batch.
    #[inline]
    fn clear(&mut self) {
        self.n = 0;
    }

    /// Room for `capacity` candidates (a whole number of vectors).
    #[cold]
    fn reserve(&mut self, capacity: usize) {
        let room = capacity.next_multiple_of(LANES);
        if self.j.len() < room {
            self.j.resize(room, 0);
            self.shift.resize(room, [0, 0]);
            for x in [
                &mut self.px,
                &mut self.py,
                &mut self.vx,
                &mut self.vy,
                &mut self.t,
                &mut self.a,
                &mut self.off_x,
                &mut self.off_y,
                &mut self.time,
            ] {
                x.resize(room, 0.0);
            }
        }
    }

    #[inline]
    fn push(&mut self, j: u32, shift: [i8; 2], offset: [f64; 2], d: &Slot) {
        let k = self.n;
        if k == self.j.len() {
            self.reserve(2 * k + LANES);
        }
        self.j[k] = j;
        self.shift[k] = shift;
        self.px[k] = d.p[0];
        self.py[k] = d.p[1];
        self.vx[k] = d.v[0];
        self.vy[k] = d.v[1];
        self.t[k] = d.t;
        self.a[k] = d.a;
        self.off_x[k] = offset[0];
        self.off_y[k] = offset[1];
        self.n = k + 1;
    }

    /// The state of candidate k as [`contact_time`] reads it.
    #[inline]
    fn partner(&self, k: usize) -> Partner {
        Partner {
            p: [self.px[k], self.py[k]],
            v: [self.vx[k], self.vy[k]],
            t: self.t[k],
            a: self.a[k],
            off: [self.off_x[k], self.off_y[k]],
        }
    }

    /// Fills `time[..n]` with the time from `me.now` to contact of every candidate
    /// that does not touch the mover now ([`apart_time`]), NaN for one that does (to be
    /// timed by [`contact_time`]); `wide` selects the build for 256-bit vectors
    /// (detected at run time; the results are the same).
    fn time_all(&mut self, me: &Mover, periodic: bool, wide: bool) {
        #[cfg(target_arch = "x86_64")]
        if wide {
            // SAFETY: `wide` is set only when the processor reports AVX2 (see `grow_with`).
            unsafe {
                if periodic {
                    self.time_all_avx2::<true>(me);
                } else {
                    self.time_all_avx2::<false>(me);
                }
            }
            return;
        }
        let _ = wide;
        if periodic {
            self.time_all_generic::<true>(me);
        } else {
            self.time_all_generic::<false>(me);
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn time_all_avx2<const PERIODIC: bool>(&mut self, me: &Mover) {
        self.time_all_generic::<PERIODIC>(me);
    }

    #[inline(always)]
    fn time_all_generic<const PERIODIC: bool>(&mut self, me: &Mover) {
        let n = self.n.next_multiple_of(LANES);
        let (px, py) = (&self.px[..n], &self.py[..n]);
        let (vx, vy) = (&self.vx[..n], &self.vy[..n]);
        let (t, a) = (&self.t[..n], &self.a[..n]);
        let (off_x, off_y) = (&self.off_x[..n], &self.off_y[..n]);
        let time = &mut self.time[..n];
        for k in 0..n {
            let partner = Partner {
                p: [px[k], py[k]],
                v: [vx[k], vy[k]],
                t: t[k],
                a: a[k],
                off: [off_x[k], off_y[k]],
            };
            time[k] = apart_time::<PERIODIC>(me, &partner);
        }
    }
}

/// A candidate partner: position `p` at time `t`, velocity `v`, relative radius `a`,
/// periodic offset `off` of its copy (periodic boxes only).
struct Partner {
    p: [f64; 2],
    v: [f64; 2],
    t: f64,
    a: f64,
    off: [f64; 2],
}

/// The coefficients of the contact equation of [`State::pair_time`], with the same
/// operations in the same order: |dx + dv s|^2 = (reach + g s)^2 as
/// qa s^2 + 2 qb s + qc = 0, and the discriminant qb^2 - qa qc.
#[inline(always)]
fn contact_equation<const PERIODIC: bool>(me: &Mover, q: &Partner) -> [f64; 4] {
    let dt = me.now - q.t;
    let pj = [q.p[0] + q.v[0] * dt, q.p[1] + q.v[1] * dt];
    let dx = if PERIODIC {
        [pj[0] + q.off[0] - me.p[0], pj[1] + q.off[1] - me.p[1]]
    } else {
        [pj[0] - me.p[0], pj[1] - me.p[1]]
    };
    let dv = [q.v[0] - me.v[0], q.v[1] - me.v[1]];
    let sum = me.a + q.a;
    let reach = sum * me.sigma;
    let g = sum * me.gamma;
    let qa = dv[0] * dv[0] + dv[1] * dv[1] - g * g;
    let qb = dx[0] * dv[0] + dx[1] * dv[1] - reach * g;
    let qc = dx[0] * dx[0] + dx[1] * dx[1] - reach * reach;
    [qa, qb, qc, qb * qb - qa * qc]
}

/// [`State::pair_time`] for a partner that does not touch the mover (qc > 0), written
/// without branches so that a loop of it vectorizes; NaN when they touch (qc <= 0).
#[inline(always)]
fn apart_time<const PERIODIC: bool>(me: &Mover, q: &Partner) -> f64 {
    let [qa, qb, qc, disc] = contact_equation::<PERIODIC>(me, q);
    let t = qc / (disc.max(0.0).sqrt() - qb);
    let meets = (qb < 0.0) | (qa < 0.0);
    let apart = if meets & (disc >= 0.0) {
        t
    } else {
        f64::INFINITY
    };
    if qc <= 0.0 {
        f64::NAN
    } else {
        apart
    }
}

/// [`State::pair_time`] in full (touching or apart), for the candidates that touch.
#[inline]
fn contact_time<const PERIODIC: bool>(me: &Mover, q: &Partner) -> f64 {
    let [qa, qb, qc, disc] = contact_equation::<PERIODIC>(me, q);
    if qc <= 0.0 {
        if qb < 0.0 {
            return 0.0;
        }
        if qa < 0.0 {
            return ((qb + disc.max(0.0).sqrt()) / -qa).max(0.0);
        }
        return f64::INFINITY;
    }
    let t = qc / (disc.max(0.0).sqrt() - qb);
    if ((qb < 0.0) | (qa < 0.0)) & (disc >= 0.0) {
        t
    } else {
        f64::INFINITY
    }
}

/// A copy of the disk states stored cell by cell, each cell's disks in the order of its
/// list in `State::cells`, so that the batched pair search reads the 3 x 3 cells around
/// a disk from a few short runs of memory instead of one scattered record per
/// candidate. Cell c owns the slots `start[c] .. start[c] + room[c]`, of which the first
/// `len[c]` hold its disks; a disk leaving a cell is replaced by the cell's last disk, as
/// `Vec::swap_remove` does in the lists. The cells are laid out in row order with
/// [`CELL_SLACK`] spare slots each; a cell that fills up moves to the end of the store
/// with fresh room, and the store is laid out anew when the slots so abandoned exceed a
/// quarter of it (and at every velocity rescaling).
struct CellStore {
    start: Vec<u32>,
    room: Vec<u32>,
    len: Vec<u32>,
    slots: Vec<Slot>,
    /// Disk in each slot.
    ids: Vec<u32>,
    /// Slot of each disk.
    slot_of: Vec<u32>,
    /// Slots left behind by cells moved to the end.
    abandoned: usize,
}

/// Spare slots per cell when the [`CellStore`] is laid out.
const CELL_SLACK: usize = 2;

/// One disk in the [`CellStore`]: its state at its last update.
#[derive(Debug, Clone, Copy, Default)]
struct Slot {
    p: [f64; 2],
    v: [f64; 2],
    t: f64,
    a: f64,
}

impl CellStore {
    /// The store of `cells` (disk lists by cell) and the disk states.
    fn new(cells: &[Vec<u32>], disk: &[Disk]) -> CellStore {
        let mut store = CellStore {
            start: Vec::new(),
            room: Vec::new(),
            len: Vec::new(),
            slots: Vec::new(),
            ids: Vec::new(),
            slot_of: vec![0; disk.len()],
            abandoned: 0,
        };
        store.fill(cells, disk);
        store
    }

    /// Lays the store out anew from the lists and the disk states.
    fn fill(&mut self, cells: &[Vec<u32>], disk: &[Disk]) {
        self.start.clear();
        self.room.clear();
        self.len.clear();
        self.slots.clear();
        self.ids.clear();
        self.abandoned = 0;
        for list in cells {
            self.start.push(self.slots.len() as u32);
            self.room.push((list.len() + CELL_SLACK) as u32);
            self.len.push(list.len() as u32);
            for &j in list {
                self.slot_of[j as usize] = self.slots.len() as u32;
                self.slots.push(Slot::of(&disk[j as usize]));
                self.ids.push(j);
            }
            for _ in 0..CELL_SLACK {
                self.slots.push(Slot::default());
                self.ids.push(u32::MAX);
            }
        }
    }

    /// Copies the state of disk i.
    #[inline]
    fn update(&mut self, i: usize, d: &Disk) {
        self.slots[self.slot_of[i] as usize] = Slot::of(d);
    }

    /// The slots of the disks of cell c, in list order.
    #[inline]
    fn cell(&self, c: usize) -> std::ops::Range<usize> {
        let start = self.start[c] as usize;
        start..start + self.len[c] as usize
    }

    /// Moves disk i from cell `from` to the end of cell `to` (after `cells`, the lists,
    /// have been updated the same way; they are read if the store is laid out anew).
    fn relocate(&mut self, i: usize, from: usize, to: usize, cells: &[Vec<u32>], disk: &[Disk]) {
        let s = self.slot_of[i] as usize;
        let last = self.start[from] as usize + self.len[from] as usize - 1;
        if s != last {
            self.slots[s] = self.slots[last];
            self.ids[s] = self.ids[last];
            self.slot_of[self.ids[s] as usize] = s as u32;
        }
        self.len[from] -= 1;
        if self.len[to] == self.room[to] {
            if 4 * (self.abandoned + self.room[to] as usize) > self.slots.len() {
                // `cells` already holds the move.
                self.fill(cells, disk);
                return;
            }
            // Move cell `to` to the end with fresh room.
            let old = self.start[to] as usize;
            let n = self.len[to] as usize;
            let new = self.slots.len();
            self.abandoned += self.room[to] as usize;
            for k in 0..n {
                let slot = self.slots[old + k];
                let j = self.ids[old + k];
                self.slots.push(slot);
                self.ids.push(j);
                self.slot_of[j as usize] = (new + k) as u32;
            }
            for _ in 0..CELL_SLACK + 1 {
                self.slots.push(Slot::default());
                self.ids.push(u32::MAX);
            }
            self.start[to] = new as u32;
            self.room[to] = (n + CELL_SLACK + 1) as u32;
        }
        let s = self.start[to] as usize + self.len[to] as usize;
        self.len[to] += 1;
        self.slot_of[i] = s as u32;
        self.slots[s] = Slot::of(&disk[i]);
        self.ids[s] = i as u32;
    }
}

impl Slot {
    #[inline]
    fn of(d: &Disk) -> Slot {
        Slot {
            p: d.p,
            v: d.v,
            t: d.t,
            a: d.a,
        }
    }
}

/// Per-disk state kept together (one cache line per neighbour in predictions).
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

struct State {
    lengths: [f64; 2],
    periodic: bool,
    mass: Vec<f64>,
    sigma0: f64,
    gamma: f64,
    disk: Vec<Disk>,
    count: Vec<u64>,
    cell_xy: Vec<[usize; 2]>,
    cells: Vec<Vec<u32>>,
    n_cells: [usize; 2],
    width: [f64; 2],
    queue: EventQueue,
    kind: Vec<Kind>,
    predictions: u64,
    pair_tests: u64,
    search: PairSearch,
    batch: Candidates,
    /// The cell-ordered copy of the disk states read by the batched search (`None` for
    /// the reference search).
    store: Option<CellStore>,
    /// 256-bit vector build of the batched timing (AVX2 reported by the processor).
    wide: bool,
}

impl State {
    #[inline]
    fn sigma(&self, t: f64) -> f64 {
        self.sigma0 + self.gamma * t
    }

    #[inline]
    fn position_at(&self, i: usize, t: f64) -> [f64; 2] {
        let d = &self.disk[i];
        let dt = t - d.t;
        [d.p[0] + d.v[0] * dt, d.p[1] + d.v[1] * dt]
    }

    /// Copies the state of disk i into the cell store (batched search only).
    #[inline]
    fn sync(&mut self, i: usize) {
        if let Some(store) = self.store.as_mut() {
            store.update(i, &self.disk[i]);
        }
    }

    fn advance(&mut self, i: usize, t: f64) {
        self.disk[i].p = self.position_at(i, t);
        self.disk[i].t = t;
    }

    /// Vector from disk i to the copy of disk j shifted by `shift` periods, at time `t`.
    #[inline]
    fn offset(&self, i: usize, j: usize, shift: [i8; 2], t: f64) -> [f64; 2] {
        let pi = self.position_at(i, t);
        let pj = self.position_at(j, t);
        if self.periodic {
            [
                pj[0] + shift[0] as f64 * self.lengths[0] - pi[0],
                pj[1] + shift[1] as f64 * self.lengths[1] - pi[1],
            ]
        } else {
            [pj[0] - pi[0], pj[1] - pi[1]]
        }
    }

    /// Time from `now` until disk i, at `pi` with velocity `vi` and relative radius
    /// `ai` at `now`, touches the copy of j shifted by `shift` (infinite: never).
    #[inline(always)]
    fn pair_time(
        &self,
        (pi, vi, ai): ([f64; 2], [f64; 2], f64),
        j: usize,
        shift: [i8; 2],
        now: f64,
    ) -> f64 {
        let dj = &self.disk[j];
        let dt = now - dj.t;
        let pj = [dj.p[0] + dj.v[0] * dt, dj.p[1] + dj.v[1] * dt];
        let dx = if self.periodic {
            [
                pj[0] + shift[0] as f64 * self.lengths[0] - pi[0],
                pj[1] + shift[1] as f64 * self.lengths[1] - pi[1],
            ]
        } else {
            [pj[0] - pi[0], pj[1] - pi[1]]
        };
        let dv = [dj.v[0] - vi[0], dj.v[1] - vi[1]];
        let sum = ai + dj.a;
        let reach = sum * self.sigma(now);
        let g = sum * self.gamma;
        // |dx + dv s|^2 = (reach + g s)^2: qa s^2 + 2 qb s + qc = 0.
        let qa = dv[0] * dv[0] + dv[1] * dv[1] - g * g;
        let qb = dx[0] * dv[0] + dx[1] * dv[1] - reach * g;
        let qc = dx[0] * dx[0] + dx[1] * dx[1] - reach * reach;
        if qc <= 0.0 {
            // Touching (to rounding): collide now if closing, else when growth catches up.
            if qb < 0.0 {
                return 0.0;
            }
            if qa < 0.0 {
                let disc = (qb * qb - qa * qc).max(0.0);
                return ((qb + disc.sqrt()) / -qa).max(0.0);
            }
            return f64::INFINITY;
        }
        // Apart: they meet when approaching (qb < 0) or when the growth outruns the
        // relative motion (qa < 0), and the discriminant is not negative; the smaller
        // root, in the form that does not cancel. Computed for every pair and then
        // selected, without branches on the unpredictable signs.
        let disc = qb * qb - qa * qc;
        let t = qc / (disc.max(0.0).sqrt() - qb);
        let meets = (qb < 0.0) | (qa < 0.0);
        if meets & (disc >= 0.0) {
            t
        } else {
            f64::INFINITY
        }
    }

    /// The next event of disk i from time `now`: its time (infinite if none) and kind.
    fn next_event(&mut self, i: usize, now: f64) -> (f64, Kind) {
        self.predictions += 1;
        let p = self.position_at(i, now);
        let v = self.disk[i].v;
        let mut best = f64::INFINITY;
        let mut kind = Kind::Cell { axis: 0, step: 1 };
        for axis in 0..2 {
            let c = self.cell_xy[i][axis];
            let width = self.width[axis];
            if self.periodic {
                if v[axis] > 0.0 {
                    let t = (((c + 1) as f64 * width - p[axis]) / v[axis]).max(0.0);
                    if t < best {
                        best = t;
                        kind = Kind::Cell { axis, step: 1 };
                    }
                } else if v[axis] < 0.0 {
                    let t = ((c as f64 * width - p[axis]) / v[axis]).max(0.0);
                    if t < best {
                        best = t;
                        kind = Kind::Cell { axis, step: -1 };
                    }
                }
                continue;
            }
            // Walls: gap p - r (low) or L - p - r (high), closing rate v - growth etc.
            let r = self.disk[i].a * self.sigma(now);
            let growth = self.disk[i].a * self.gamma;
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
                let t = ((self.lengths[axis] - p[axis] - r) / -high_rate).max(0.0);
                if t < best {
                    best = t;
                    kind = Kind::Wall { axis, high: true };
                }
            }
            if v[axis] > 0.0 && c + 1 < self.n_cells[axis] {
                let t = (((c + 1) as f64 * width - p[axis]) / v[axis]).max(0.0);
                if t < best {
                    best = t;
                    kind = Kind::Cell { axis, step: 1 };
                }
            } else if v[axis] < 0.0 && c > 0 {
                let t = ((c as f64 * width - p[axis]) / v[axis]).max(0.0);
                if t < best {
                    best = t;
                    kind = Kind::Cell { axis, step: -1 };
                }
            }
        }
        match self.search {
            PairSearch::Reference => self.scan_pairs(i, now, p, v, &mut best, &mut kind),
            PairSearch::Batched => self.scan_pairs_batched(i, now, p, v, &mut best, &mut kind),
        }
        (now + best, kind)
    }

    /// The reference pair search: every disk of the 3 x 3 cells around disk i (at `p`
    /// with velocity `v` at `now`), in stencil order, each timed by [`State::pair_time`];
    /// lowers `best` (time from `now`) and sets `kind` to the first strictly earlier
    /// collision found.
    fn scan_pairs(
        &mut self,
        i: usize,
        now: f64,
        p: [f64; 2],
        v: [f64; 2],
        best: &mut f64,
        kind: &mut Kind,
    ) {
        let me = (p, v, self.disk[i].a);
        let [mx, my] = [self.n_cells[0] as isize, self.n_cells[1] as isize];
        let [cx, cy] = [self.cell_xy[i][0] as isize, self.cell_xy[i][1] as isize];
        for oy in -1..=1isize {
            let uy = cy + oy;
            if !self.periodic && (uy < 0 || uy >= my) {
                continue;
            }
            let (wy, sy) = (uy.rem_euclid(my), uy.div_euclid(my) as i8);
            for ox in -1..=1isize {
                let ux = cx + ox;
                if !self.periodic && (ux < 0 || ux >= mx) {
                    continue;
                }
                let (wx, sx) = (ux.rem_euclid(mx), ux.div_euclid(mx) as i8);
                let shift = [sx, sy];
                let cell = &self.cells[(wy * mx + wx) as usize];
                self.pair_tests += cell.len() as u64;
                for &j in cell {
                    // A disk never meets its own copies (contact distance below the sides).
                    if j as usize == i {
                        continue;
                    }
                    let t = self.pair_time(me, j as usize, shift, now);
                    if t < *best {
                        *best = t;
                        *kind = Kind::Disk {
                            j,
                            count: self.count[j as usize],
                            shift,
                        };
                    }
                }
            }
        }
    }

    /// The batched pair search, equal to [`State::scan_pairs`] bit for bit: the disks of
    /// the 3 x 3 cells are first copied, in the same stencil order, into contiguous
    /// arrays ([`Candidates`]), then timed in one branch-free loop the compiler
    /// vectorizes (the same floating-point operations in the same order as
    /// [`State::pair_time`], so the same times), and the first strictly earliest one
    /// is kept as in the reference scan.
    fn scan_pairs_batched(
        &mut self,
        i: usize,
        now: f64,
        p: [f64; 2],
        v: [f64; 2],
        best: &mut f64,
        kind: &mut Kind,
    ) {
        let me = Mover {
            p,
            v,
            a: self.disk[i].a,
            now,
            sigma: self.sigma(now),
            gamma: self.gamma,
        };
        let batch = &mut self.batch;
        let store = self
            .store
            .as_ref()
            .expect("the batched search keeps a cell store");
        batch.clear();
        let own = store.slot_of[i] as usize;
        let [mx, my] = [self.n_cells[0] as isize, self.n_cells[1] as isize];
        let [cx, cy] = [self.cell_xy[i][0] as isize, self.cell_xy[i][1] as isize];
        for oy in -1..=1isize {
            let uy = cy + oy;
            if !self.periodic && (uy < 0 || uy >= my) {
                continue;
            }
            let (wy, sy) = (uy.rem_euclid(my), uy.div_euclid(my) as i8);
            for ox in -1..=1isize {
                let ux = cx + ox;
                if !self.periodic && (ux < 0 || ux >= mx) {
                    continue;
                }
                let (wx, sx) = (ux.rem_euclid(mx), ux.div_euclid(mx) as i8);
                let shift = [sx, sy];
                let offset = [sx as f64 * self.lengths[0], sy as f64 * self.lengths[1]];
                let cell = store.cell((wy * mx + wx) as usize);
                self.pair_tests += cell.len() as u64;
                for s in cell {
                    if s != own {
                        batch.push(store.ids[s], shift, offset, &store.slots[s]);
                    }
                }
            }
        }
        batch.time_all(&me, self.periodic, self.wide);
        let mut found = None;
        for k in 0..batch.n {
            let mut t = batch.time[k];
            if t.is_nan() {
                let partner = batch.partner(k);
                t = if self.periodic {
                    contact_time::<true>(&me, &partner)
                } else {
                    contact_time::<false>(&me, &partner)
                };
            }
            if t < *best {
                *best = t;
                found = Some(k);
            }
        }
        if let Some(k) = found {
            let j = batch.j[k];
            *kind = Kind::Disk {
                j,
                count: self.count[j as usize],
                shift: batch.shift[k],
            };
        }
    }

    /// Predicts the next event of disk i from time `now` and queues it.
    fn predict(&mut self, i: usize, now: f64) {
        let (t, kind) = self.next_event(i, now);
        self.kind[i] = kind;
        self.queue.set(i, t);
    }

    fn kinetic_energy(&self) -> f64 {
        self.disk
            .iter()
            .zip(&self.mass)
            .map(|(d, &m)| 0.5 * m * (d.v[0] * d.v[0] + d.v[1] * d.v[1]))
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
        if let Some(store) = self.store.as_mut() {
            store.fill(&self.cells, &self.disk);
        }
        for i in 0..n {
            let (t, kind) = self.next_event(i, now);
            self.kind[i] = kind;
            self.queue.set_unordered(i, t);
        }
        self.queue.rebuild();
    }

    /// Disk i enters the neighbouring cell along `axis`; through a periodic side it wraps
    /// to the opposite side, which moves its stored position by a period and so
    /// invalidates the predictions made with its old position.
    fn cross(&mut self, i: usize, axis: usize, step: i8, now: f64) {
        let old = self.cell_xy[i];
        let mut new = old;
        let m = self.n_cells[axis];
        if self.periodic {
            self.advance(i, now);
            if step > 0 {
                if old[axis] + 1 == m {
                    new[axis] = 0;
                    self.disk[i].p[axis] -= self.lengths[axis];
                    self.count[i] += 1;
                } else {
                    new[axis] = old[axis] + 1;
                }
            } else if old[axis] == 0 {
                new[axis] = m - 1;
                self.disk[i].p[axis] += self.lengths[axis];
                self.count[i] += 1;
            } else {
                new[axis] = old[axis] - 1;
            }
        } else {
            new[axis] = (old[axis] as isize + step as isize) as usize;
        }
        // With one cell along the axis a wrapping disk stays in the only cell.
        self.sync(i);
        if new != old {
            let mx = self.n_cells[0];
            let (from, to) = (old[1] * mx + old[0], new[1] * mx + new[0]);
            let list = &mut self.cells[from];
            if let Some(k) = list.iter().position(|&x| x as usize == i) {
                list.swap_remove(k);
            }
            self.cells[to].push(i as u32);
            self.cell_xy[i] = new;
            if let Some(store) = self.store.as_mut() {
                store.relocate(i, from, to, &self.cells, &self.disk);
            }
        }
        self.predict(i, now);
    }

    /// Collision of disk i with the copy of j shifted by `shift`, at `now`; returns the
    /// virial term J R.
    fn collide(&mut self, i: usize, j: usize, shift: [i8; 2], now: f64) -> f64 {
        self.advance(i, now);
        self.advance(j, now);
        let dx = self.offset(i, j, shift, now);
        let d = (dx[0] * dx[0] + dx[1] * dx[1]).sqrt();
        let nrm = [dx[0] / d, dx[1] / d];
        let u = (self.disk[j].v[0] - self.disk[i].v[0]) * nrm[0]
            + (self.disk[j].v[1] - self.disk[i].v[1]) * nrm[1];
        let g = (self.disk[i].a + self.disk[j].a) * self.gamma;
        let (mi, mj) = (self.mass[i], self.mass[j]);
        let m_red = mi * mj / (mi + mj);
        let impulse = 2.0 * m_red * (g - u).max(0.0);
        for (k, nk) in nrm.iter().enumerate() {
            self.disk[i].v[k] -= impulse / mi * nk;
            self.disk[j].v[k] += impulse / mj * nk;
        }
        self.count[i] += 1;
        self.count[j] += 1;
        self.sync(i);
        self.sync(j);
        self.predict(i, now);
        self.predict(j, now);
        impulse * d
    }

    /// Wall collision of disk i at `now`.
    fn bounce(&mut self, i: usize, axis: usize, high: bool, now: f64) {
        self.advance(i, now);
        let growth = self.disk[i].a * self.gamma;
        self.disk[i].v[axis] = if high {
            -self.disk[i].v[axis] - 2.0 * growth
        } else {
            2.0 * growth - self.disk[i].v[axis]
        };
        self.count[i] += 1;
        self.sync(i);
        self.predict(i, now);
    }
}

/// Runs the growth from `positions` (non-overlapping at radius scale `scale`; inside the
/// box, or anywhere in [0, Lx) x [0, Ly) for a periodic box) with relative radii
/// `relative_radii`, updating both: on return no two disks overlap (to rounding) at the
/// final `scale`, and periodic positions are wrapped into [0, Lx) x [0, Ly). Initial
/// velocities are Gaussian from `rng`, with zero total momentum, at T = 1.
pub fn grow(
    positions: &mut [[f64; 2]],
    relative_radii: &[f64],
    scale: &mut f64,
    params: &GrowthParams,
    rng: &mut Rng,
) -> GrowthOutcome {
    grow_with(
        positions,
        relative_radii,
        scale,
        params,
        rng,
        PairSearch::default(),
    )
}

/// [`grow`] with the pair search of the predictions chosen (the result does not depend
/// on it, bit for bit; only the time does).
pub fn grow_with(
    positions: &mut [[f64; 2]],
    relative_radii: &[f64],
    scale: &mut f64,
    params: &GrowthParams,
    rng: &mut Rng,
    search: PairSearch,
) -> GrowthOutcome {
    let n = positions.len();
    let a = relative_radii;
    let mass: Vec<f64> = match params.masses {
        Masses::RadiusSquared => a.iter().map(|&ai| ai * ai).collect(),
        Masses::Unit => vec![1.0; n],
    };
    let mut vel: Vec<[f64; 2]> = (0..n)
        .map(|_| {
            let (x, y) = rng.normal_pair();
            [x, y]
        })
        .collect();
    if n > 1 {
        // Zero total momentum (the box does not drift); not for a lone disk, which would
        // then stand still.
        let total_mass: f64 = mass.iter().sum();
        for axis in 0..2 {
            let p: f64 = (0..n).map(|i| mass[i] * vel[i][axis]).sum::<f64>() / total_mass;
            for v in vel.iter_mut() {
                v[axis] -= p;
            }
        }
    }
    let n_cells = [params.cells[0].max(1), params.cells[1].max(1)];
    let width = [
        params.lengths[0] / n_cells[0] as f64,
        params.lengths[1] / n_cells[1] as f64,
    ];
    let coord =
        |x: f64, axis: usize| ((x / width[axis]).floor().max(0.0) as usize).min(n_cells[axis] - 1);
    let cell_xy: Vec<[usize; 2]> = positions
        .iter()
        .map(|p| [coord(p[0], 0), coord(p[1], 1)])
        .collect();
    let mut cells = vec![Vec::new(); n_cells[0] * n_cells[1]];
    for (i, c) in cell_xy.iter().enumerate() {
        cells[c[1] * n_cells[0] + c[0]].push(i as u32);
    }
    let mut st = State {
        lengths: params.lengths,
        periodic: params.boundary == Boundary::Periodic,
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
        queue: EventQueue::new(n),
        kind: vec![Kind::Cell { axis: 0, step: 1 }; n],
        predictions: 0,
        pair_tests: 0,
        search,
        batch: Candidates::default(),
        store: None,
        wide: avx2_available(),
    };
    if search == PairSearch::Batched {
        st.store = Some(CellStore::new(&st.cells, &st.disk));
    }
    let t_stop = (params.stop_scale - st.sigma0) / st.gamma;
    let budget = params.max_events_per_disk.saturating_mul(n as u64);
    let mut out = GrowthOutcome {
        pressure: 1.0,
        ..GrowthOutcome::default()
    };
    let mut now = 0.0;
    st.rescale(now);
    out.rescales += 1;
    let mut window_start = 0.0;
    let mut window_virial = 0.0;
    let mut window_collisions = 0usize;
    let mut reached = true;
    loop {
        let (i, time) = st.queue.first();
        if !time.is_finite() {
            break;
        }
        if time >= t_stop {
            break;
        }
        if out.events >= budget {
            reached = false;
            break;
        }
        now = time;
        out.events += 1;
        match st.kind[i] {
            Kind::Disk { j, count, shift } => {
                let j = j as usize;
                if count != st.count[j] {
                    out.stale_events += 1;
                    st.predict(i, now);
                    continue;
                }
                window_virial += st.collide(i, j, shift, now);
                window_collisions += 1;
                out.collisions += 1;
            }
            Kind::Wall { axis, high } => {
                out.wall_collisions += 1;
                st.bounce(i, axis, high, now);
            }
            Kind::Cell { axis, step } => {
                out.cell_crossings += 1;
                st.cross(i, axis, step, now);
            }
        }
        if window_collisions >= WINDOW_COLLISIONS_PER_DISK * n {
            let temperature = st.kinetic_energy() / n as f64;
            let span = now - window_start;
            if span > 0.0 {
                out.pressure = 1.0 + window_virial / (2.0 * n as f64 * temperature * span);
            }
            window_start = now;
            window_virial = 0.0;
            window_collisions = 0;
            if out.pressure > params.stop_pressure {
                reached = false;
                break;
            }
            st.rescale(now);
            out.rescales += 1;
            out.max_cell_occupancy = out
                .max_cell_occupancy
                .max(st.cells.iter().map(Vec::len).max().unwrap_or(0));
        }
    }
    if reached {
        now = t_stop;
    }
    for i in 0..n {
        st.advance(i, now);
    }
    for (p, d) in positions.iter_mut().zip(&st.disk) {
        *p = if st.periodic {
            [
                crate::core::microstructure::wrap_coordinate(d.p[0], params.lengths[0]),
                crate::core::microstructure::wrap_coordinate(d.p[1], params.lengths[1]),
            ]
        } else {
            d.p
        };
    }
    *scale = st.sigma(now);
    out.reached = reached;
    out.scale = *scale;
    out.predictions = st.predictions;
    out.pair_tests = st.pair_tests;
    out.max_cell_occupancy = out
        .max_cell_occupancy
        .max(st.cells.iter().map(Vec::len).max().unwrap_or(0));
    out
}

/// True when the processor runs AVX2 (x86-64 only).
fn avx2_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}
