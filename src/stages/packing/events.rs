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
//! Event queue: every disk holds exactly one predicted event (its earliest collision, wall
//! contact or cell crossing) in an indexed 4-ary heap of N entries keyed by (time, disk
//! index), updated in place when the disk is re-predicted. Internally the disks are
//! numbered by cell (memory locality); the cell lists start in the caller's index order and
//! ties go to the lower caller's index, so the run does not depend on it. Per-disk
//! counters, bumped whenever a trajectory changes (or a periodic disk's stored position
//! jumps by a period), detect a prediction made against a partner that has moved on since:
//! that event is not a collision, and the disk is re-predicted at its time. A grid of cells
//! at least as wide as the largest contact distance of the run limits each prediction to
//! the 3 x 3 cells around the disk (with the periodic shift of each neighbouring cell; with
//! fewer than 3 cells along an axis a cell appears more than once in the stencil, each time
//! with another shift, so every copy within reach is seen once); a prediction first tries
//! the disk's neighbour list ([`PairSearch::Listed`]), which times only the disks near it
//! and is used only when a displacement bound proves that the full scan would find the same
//! event (the lists outlive the velocity rescalings: the bound integrates each window's
//! largest speed). Each event costs O(log N).
//!
//! Memory: events come in time order, at random places, so with many disks an event's
//! cost is its cache misses. What one event reads of a disk sits together: its trajectory,
//! radius, mass and counter in one 64-byte line ([`Disk`]), its predicted event, cell and
//! neighbour-list header in another ([`Book`]); the heap's families of four children fill
//! one line each; the next event's disk is prefetched while the current event runs; the
//! large per-disk arrays are asked for huge pages (fewer address-translation misses).
//!
//! Growth pumps kinetic energy in; every [`WINDOW_COLLISIONS_PER_DISK`] N disk-disk
//! collisions all velocities are rescaled to the temperature T = 1 (kinetic energy per
//! disk, 2D) and every prediction is rebuilt. Over each such window the reduced pressure
//! Z = P A / (N T) = 1 + sum(J R) / (2 N T dt) is measured from the collision virial
//! (R = r_i + r_j at contact). The run stops when sigma reaches the requested scale
//! (`reached`), or fails to when Z exceeds `stop_pressure` (the pressure diverges at
//! jamming as Z ~ 2 / (1 - phi / phi_J)) or the event budget is spent.

use super::radii::Rng;

/// From this many disks on, each event first prefetches the records of its disks' listed
/// neighbours: with fewer, the per-disk state mostly fits the cache and the prefetches
/// only cost instructions.
const LISTED_PREFETCH_MIN_DISKS: usize = 30_000;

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
    /// Predictions answered from the neighbour lists ([`PairSearch::Listed`]; the others
    /// scanned the 3 x 3 cells).
    #[serde(default)]
    pub list_predictions: u64,
    /// Builds of the neighbour lists.
    #[serde(default)]
    pub list_builds: u64,
}

impl GrowthOutcome {
    /// The outcome without the counters of the pair search's own cost (pair tests, list
    /// use), which depend on the search: equal for two runs of the same dynamics.
    pub fn dynamics(&self) -> GrowthOutcome {
        GrowthOutcome {
            pair_tests: 0,
            list_predictions: 0,
            list_builds: 0,
            ..*self
        }
    }
}

/// A predicted event of one disk.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    /// Collision with the copy of disk `j` shifted by `shift` periods; `count` is the
    /// counter of j when predicted.
    Disk { j: u32, count: u32, shift: [i8; 2] },
    /// Wall collision: axis 0 (x) or 1 (y), `high` for the wall at L.
    Wall { axis: u8, high: bool },
    /// Entering the neighbouring cell along `axis` in direction `step` (+1 / -1).
    Cell { axis: u8, step: i8 },
}

/// Indexed 4-ary min-heap of one event time per disk, ordered by (time, key): the
/// earliest event first, ties to the lowest key (the disk's index in the caller's order,
/// whatever the engine's internal numbering), so runs are deterministic.
///
/// Each entry is one `u128`: the bits of the time (a non-negative f64, whose bits sort as
/// its value, +infinity last), then the key, then the disk, so that comparing two entries
/// as integers orders them by (time, key), and a sift picks the earliest of four children
/// without a branch. The heap is padded with `u128::MAX` entries to a whole last family of
/// four, so that every entry with children has four.
struct EventQueue {
    /// The heap, from `heap[base]`: the children of entry k are 4 k + 1 ..= 4 k + 4.
    heap: Vec<u128>,
    /// Offset of the root in `heap`, chosen so that every family of four children fills
    /// one 64-byte cache line.
    base: usize,
    /// Disks (the first entries of the padded heap are theirs).
    len: usize,
    /// Position of each disk in the heap.
    slot: Vec<u32>,
}

/// Children per entry of the [`EventQueue`].
const HEAP_ARITY: usize = 4;

/// The [`EventQueue`] entry of disk `disk` with tie-break key `key` at time `time`.
#[inline(always)]
fn heap_entry(time: f64, key: u32, disk: u32) -> u128 {
    debug_assert!(time >= 0.0, "event times are not negative: {time}");
    // `+ 0.0` turns a -0.0 into +0.0, whose bits sort first.
    let bits = (time + 0.0).to_bits() as u128;
    (bits << 64) | ((key as u128) << 32) | disk as u128
}

/// The disk of an [`EventQueue`] entry.
#[inline(always)]
fn entry_disk(e: u128) -> usize {
    (e as u32) as usize
}

/// The earlier of two [`EventQueue`] entries with its position (no branch).
#[inline(always)]
fn earlier(a: (u128, usize), b: (u128, usize)) -> (u128, usize) {
    if b.0 < a.0 {
        b
    } else {
        a
    }
}

impl EventQueue {
    /// The queue of disks 0 .. keys.len() with no event, disk i breaking ties by keys[i].
    fn new(keys: &[u32]) -> Self {
        let len = keys.len();
        // Pad to 4 m + 1 entries (every parent then has four children), with room for
        // the offset that aligns the families.
        let entries = len + (HEAP_ARITY + 1 - len % HEAP_ARITY) % HEAP_ARITY;
        let mut heap = huge_vec(std::iter::repeat_n(u128::MAX, entries + HEAP_ARITY - 1));
        let line = 64;
        let size = std::mem::size_of::<u128>();
        let address = heap.as_ptr() as usize;
        let base = (0..HEAP_ARITY)
            .find(|b| (address + (b + 1) * size) % line == 0)
            .unwrap_or(0);
        for (i, &key) in keys.iter().enumerate() {
            heap[base + i] = heap_entry(f64::INFINITY, key, i as u32);
        }
        heap.truncate(base + entries);
        EventQueue {
            heap,
            base,
            len,
            slot: (0..len as u32).collect(),
        }
    }

    /// Entries in the heap (the padding included).
    #[inline]
    fn entries(&self) -> usize {
        self.heap.len() - self.base
    }

    #[inline(always)]
    fn at(&self, k: usize) -> u128 {
        self.heap[self.base + k]
    }

    /// Puts entry `e` at position k and records the position of its disk.
    #[inline(always)]
    fn place(&mut self, k: usize, e: u128) {
        self.heap[self.base + k] = e;
        self.slot[entry_disk(e)] = k as u32;
    }

    /// The disk of the earliest event and its time.
    #[inline]
    fn first(&self) -> (usize, f64) {
        let e = self.at(0);
        (entry_disk(e), f64::from_bits((e >> 64) as u64))
    }

    /// The disk of the earliest event after the first (the earliest child of the root;
    /// the first disk when it is alone).
    #[inline]
    fn second(&self) -> usize {
        if self.entries() < 1 + HEAP_ARITY {
            return entry_disk(self.at(0));
        }
        let c = &self.heap[self.base + 1..self.base + 1 + HEAP_ARITY];
        let e = c[0].min(c[1]).min(c[2].min(c[3]));
        if e == u128::MAX {
            entry_disk(self.at(0))
        } else {
            entry_disk(e)
        }
    }

    /// The entry at position k retimed to `t` (its key and disk kept).
    #[inline]
    fn retimed(&self, k: usize, t: f64) -> u128 {
        let e = self.at(k);
        heap_entry(t, (e >> 32) as u32, e as u32)
    }

    /// Sets the event time of disk `i` (infinite: no event) and restores the heap.
    fn set(&mut self, i: usize, t: f64) {
        let k = self.slot[i] as usize;
        let old = self.at(k);
        let new = self.retimed(k, t);
        self.heap[self.base + k] = new;
        if new < old {
            self.sift_up(k);
        } else {
            self.sift_down(k);
        }
    }

    /// Sets the event time of disk `i` without restoring the heap (then [`Self::rebuild`]).
    #[inline]
    fn set_unordered(&mut self, i: usize, t: f64) {
        let k = self.slot[i] as usize;
        self.heap[self.base + k] = self.retimed(k, t);
    }

    /// Restores the heap after [`Self::set_unordered`] (a linear-time heap build).
    fn rebuild(&mut self) {
        if self.len < 2 {
            return;
        }
        for k in (0..=(self.len - 2) / HEAP_ARITY).rev() {
            self.sift_down(k);
        }
    }

    fn sift_up(&mut self, mut k: usize) {
        let item = self.at(k);
        while k > 0 {
            let parent = (k - 1) / HEAP_ARITY;
            let p = self.at(parent);
            if item >= p {
                break;
            }
            self.place(k, p);
            k = parent;
        }
        self.place(k, item);
    }

    fn sift_down(&mut self, mut k: usize) {
        let n = self.entries();
        let item = self.at(k);
        loop {
            let first = HEAP_ARITY * k + 1;
            if first >= n {
                break;
            }
            let at = self.base + first;
            let c: &[u128; HEAP_ARITY] = self.heap[at..at + HEAP_ARITY]
                .try_into()
                .expect("the padded heap gives every parent four children");
            let (best, child) = earlier(
                earlier((c[0], first), (c[1], first + 1)),
                earlier((c[2], first + 2), (c[3], first + 3)),
            );
            if best >= item {
                break;
            }
            self.place(k, best);
            k = child;
        }
        self.place(k, item);
    }
}

/// How a prediction searches the disks of the 3 x 3 cells for the earliest collision.
/// All give the same events, the same times and so the same packing, bit for bit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PairSearch {
    /// Neighbour lists ([`Neighbours`]) when they prove the event, else [`Self::Batched`].
    #[default]
    Listed,
    /// The disks of the 3 x 3 cells timed in place in the cell store, a vector at a time.
    Batched,
    /// One disk at a time, straight from the cell lists (the reference).
    Reference,
}

/// Neighbour lists that let most predictions time only the disks near the mover and
/// still find the event of the full 3 x 3 scan, bit for bit.
///
/// Disk i's list is made at time b_i by a full scan (its prediction then scans the
/// stencil anyway): every disk j of the stencil whose gap d_ij - (a_i + a_j) sigma(b_i)
/// is below G_i = min(S, w - (a_i + a_max) sigma(b_i)), with w the narrower cell side and
/// S = [`LIST_SKIN`] sigma(b_i). An unlisted copy of j, inside the stencil or outside it
/// (then at least w away), thus had a gap of at least G_i at b_i. Since then every disk
/// has moved at most M(b_i, now + T) = the integral over [b_i, now + T] of v_max, the
/// largest speed any disk has had in the velocity-rescaling window of each instant (the
/// current window's so far, which bounds every present speed; see [`Travel`]), disk i has
/// moved D_i (its exact displacement), and the contact distances grow at
/// (a_i + a_j) gamma. So over the next T the gap of every unlisted copy stays above
///   G_i - D_i - |v_i| T - M(b_i, now + T) - (a_i + a_max) gamma (now + T - b_i).
/// When that is positive (less a margin for the rounding of the positions) at T =
/// [`LIST_TIME_FACTOR`] times the earliest event found among the listed disks (those in
/// the stencil, with the stencil's shift) and the boundary, no unlisted disk comes
/// earlier: that event, unless two listed disks tie for it, is the event of the full
/// scan. Otherwise the prediction scans the full stencil and makes a new list.
struct Neighbours {
    /// Disks listed by disk i: `ids[i * LIST_ROOM ..][.. len]`, with the length, the time
    /// and place the list was made and its gap bound in the disk's [`Book`].
    ids: Vec<u32>,
    /// Square of the largest speed any disk has had since the last velocity rescaling.
    speed2: f64,
    /// The speed bounds of the closed windows.
    travel: Travel,
    /// Predictions answered from the lists.
    hits: u64,
    /// Lists made.
    builds: u64,
    /// Predictions that tried the lists and those answered, since the last rescaling.
    window_tries: u64,
    window_hits: u64,
    /// Lists left unused until the next rescaling: they answered too few predictions.
    idle: bool,
}

/// The largest speed of each closed velocity-rescaling window, for the displacement bound
/// M(b, t) of [`Neighbours`]: window w spans [start_w, start_{w+1}) and no disk was faster
/// than v_w in it, so no disk moved more than v_w (start_{w+1} - b) from b in it to its
/// end, nor more than `before[w]` = the sum over the windows m < w of
/// v_m (start_{m+1} - start_m) in the windows before it.
#[derive(Default)]
struct Travel {
    /// Start time of each window, the current one last.
    start: Vec<f64>,
    /// Largest speed of each closed window (one fewer than `start`).
    speed: Vec<f64>,
    /// Displacement bound of the windows before each window (as many as `start`).
    before: Vec<f64>,
}

impl Travel {
    /// Closes the current window (largest speed `speed` in it) and opens one at `now`.
    fn open(&mut self, now: f64, speed: f64) {
        if let (Some(&last), Some(&sum)) = (self.start.last(), self.before.last()) {
            self.speed.push(speed);
            self.before.push(sum + speed * (now - last));
        } else {
            self.before.push(0.0);
        }
        self.start.push(now);
    }

    /// M(b, t): the displacement bound from time `b` in window `w` to time `t` in the
    /// current window, whose largest speed so far is `speed`.
    #[inline]
    fn bound(&self, w: usize, b: f64, t: f64, speed: f64) -> f64 {
        let current = self.start.len() - 1;
        if w == current {
            return speed * (t - b);
        }
        self.speed[w] * (self.start[w + 1] - b)
            + (self.before[current] - self.before[w + 1])
            + speed * (t - self.start[current])
    }
}

/// The neighbour lists are left unused for the rest of a velocity-rescaling window when,
/// after N tries, they answered less than this share of them (the full scans are then
/// cheaper without the tries and the lists they make).
const LIST_MIN_HIT_RATE: f64 = 0.4;

/// Room of a neighbour list (a list that would be longer is not kept).
const LIST_ROOM: usize = 16;

/// Length of a missing neighbour list.
const NO_LIST: u8 = u8::MAX;

/// Skin S of the neighbour lists, in units of the radius scale sigma.
const LIST_SKIN: f64 = 1.5;

/// The displacement bound of the neighbour lists is checked at this multiple of the
/// earliest listed event (room for the rounding of the timed roots).
const LIST_TIME_FACTOR: f64 = 1.01;

/// Gap margin of the neighbour-list bound, relative to the cell width (rounding of the
/// positions).
const LIST_GAP_MARGIN: f64 = 1e-7;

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

/// The listed partners of one prediction gathered from the [`CellStore`], structure of
/// arrays: state of disk j at its last update and the periodic offset (shift times the
/// sides) of its copy. Entries past the list are whatever earlier predictions left there
/// (timed in the last vector and ignored).
struct Gathered {
    j: [u32; LIST_ROOM],
    shift: [[i8; 2]; LIST_ROOM],
    px: [f64; LIST_ROOM],
    py: [f64; LIST_ROOM],
    vx: [f64; LIST_ROOM],
    vy: [f64; LIST_ROOM],
    t: [f64; LIST_ROOM],
    a: [f64; LIST_ROOM],
    off_x: [f64; LIST_ROOM],
    off_y: [f64; LIST_ROOM],
}

/// Lanes of the vectorized timing loops (a 256-bit vector of f64).
const LANES: usize = 4;

impl Default for Gathered {
    fn default() -> Self {
        Gathered {
            j: [0; LIST_ROOM],
            shift: [[0; 2]; LIST_ROOM],
            px: [0.0; LIST_ROOM],
            py: [0.0; LIST_ROOM],
            vx: [0.0; LIST_ROOM],
            vy: [0.0; LIST_ROOM],
            t: [0.0; LIST_ROOM],
            a: [0.0; LIST_ROOM],
            off_x: [0.0; LIST_ROOM],
            off_y: [0.0; LIST_ROOM],
        }
    }
}

impl Gathered {
    /// The state of entry k as [`contact_time`] reads it.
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

    /// [`apart_root`] of the [`LANES`] entries from c ([`apart_lanes`]).
    #[inline(always)]
    fn apart_lanes<const PERIODIC: bool>(&self, c: usize, me: &Mover) -> [f64; LANES] {
        let lane = |x: &[f64; LIST_ROOM]| -> [f64; LANES] {
            x[c..c + LANES].try_into().expect("a whole vector")
        };
        apart_lanes::<PERIODIC>(
            me,
            [lane(&self.px), lane(&self.py)],
            [lane(&self.vx), lane(&self.vy)],
            lane(&self.t),
            lane(&self.a),
            [lane(&self.off_x), lane(&self.off_y)],
            0.0,
        )
        .0
    }
}

/// [`apart_root`] of one vector of partners (positions, velocities, update times,
/// relative radii and periodic offsets by lane), in a loop the compiler vectorizes, and
/// the mask (bit l for lane l) of the partners nearer than their contact distance plus
/// `skin` (box units).
#[inline(always)]
fn apart_lanes<const PERIODIC: bool>(
    me: &Mover,
    p: [[f64; LANES]; 2],
    v: [[f64; LANES]; 2],
    t: [f64; LANES],
    a: [f64; LANES],
    off: [[f64; LANES]; 2],
    skin: f64,
) -> ([f64; LANES], u32) {
    let mut out = [0.0; LANES];
    let mut near = [false; LANES];
    for l in 0..LANES {
        let partner = Partner {
            p: [p[0][l], p[1][l]],
            v: [v[0][l], v[1][l]],
            t: t[l],
            a: a[l],
            off: [off[0][l], off[1][l]],
        };
        let [qa, qb, qc, disc, d2, reach] = contact_equation::<PERIODIC>(me, &partner);
        out[l] = apart_root(qa, qb, qc, disc);
        let r = reach + skin;
        near[l] = d2 < r * r;
    }
    let mut mask = 0;
    for (l, &x) in near.iter().enumerate() {
        mask |= (x as u32) << l;
    }
    (out, mask)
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
/// qa s^2 + 2 qb s + qc = 0, the discriminant qb^2 - qa qc, then |dx|^2 and reach.
#[inline(always)]
fn contact_equation<const PERIODIC: bool>(me: &Mover, q: &Partner) -> [f64; 6] {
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
    let d2 = dx[0] * dx[0] + dx[1] * dx[1];
    let qc = d2 - reach * reach;
    [qa, qb, qc, qb * qb - qa * qc, d2, reach]
}

/// [`State::pair_time`] for a partner that does not touch the mover (qc > 0), from the
/// coefficients of [`contact_equation`], written without branches so that a loop of it
/// vectorizes; NaN when they touch (qc <= 0).
#[inline(always)]
fn apart_root(qa: f64, qb: f64, qc: f64, disc: f64) -> f64 {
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
    let [qa, qb, qc, disc, ..] = contact_equation::<PERIODIC>(me, q);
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

/// A copy of the disk states stored cell by cell, structure of arrays, each cell's disks
/// in the order of its list in `State::cells`, so that the batched pair search times the
/// disks of each of the 3 x 3 cells around a disk in place, from short contiguous runs,
/// a vector at a time. Cell c owns the slots `start[c] .. start[c] + room[c]`, of which
/// the first `len[c]` hold its disks; a disk leaving a cell is replaced by the cell's
/// last disk, as `Vec::swap_remove` does in the lists. The cells are laid out in row
/// order with [`CELL_SLACK`] spare slots each; a cell that fills up moves to the end of
/// the store with fresh room, and the store is laid out anew when the slots so abandoned
/// exceed a quarter of it (and at every velocity rescaling). [`LANES`] empty slots
/// (NaN positions) follow the last one, so that a vector read from any cell stays
/// inside the arrays.
struct CellStore {
    start: Vec<u32>,
    room: Vec<u32>,
    len: Vec<u32>,
    /// State of the disk in each slot at its last update: position, velocity, time,
    /// relative radius.
    px: Vec<f64>,
    py: Vec<f64>,
    vx: Vec<f64>,
    vy: Vec<f64>,
    t: Vec<f64>,
    a: Vec<f64>,
    /// Disk in each slot (`u32::MAX`: empty).
    ids: Vec<u32>,
    /// Slot of each disk.
    slot_of: Vec<u32>,
    /// Slots laid out (the arrays hold [`LANES`] more, empty).
    used: usize,
    /// Slots left behind by cells moved to the end.
    abandoned: usize,
}

/// Spare slots per cell when the [`CellStore`] is laid out.
const CELL_SLACK: usize = 2;

impl CellStore {
    /// The store of `cells` (disk lists by cell) and the disk states.
    fn new(cells: &[Vec<u32>], disk: &[Disk]) -> CellStore {
        // Room for the layout and the cells moved to the end before it is laid out anew
        // (a quarter more), in huge pages.
        let laid_out = LANES + disk.len() + CELL_SLACK * cells.len();
        let slots = laid_out + laid_out / 4 + (CELL_SLACK + 1) * cells.len().min(64);
        let mut store = CellStore {
            start: Vec::new(),
            room: Vec::new(),
            len: Vec::new(),
            px: huge_capacity(slots),
            py: huge_capacity(slots),
            vx: huge_capacity(slots),
            vy: huge_capacity(slots),
            t: huge_capacity(slots),
            a: huge_capacity(slots),
            ids: huge_capacity(slots),
            slot_of: vec![0; disk.len()],
            used: 0,
            abandoned: 0,
        };
        store.fill(cells, disk);
        store
    }

    /// Appends an empty slot at the end of the arrays.
    fn push_empty(&mut self) {
        self.px.push(f64::NAN);
        self.py.push(f64::NAN);
        self.vx.push(0.0);
        self.vy.push(0.0);
        self.t.push(0.0);
        self.a.push(0.0);
        self.ids.push(u32::MAX);
    }

    /// Takes the next slot at the end of the layout (keeping the empty ones after it).
    fn take_slot(&mut self) -> usize {
        let s = self.used;
        self.used += 1;
        self.push_empty();
        s
    }

    /// Writes the state `d` of disk `j` into slot s.
    #[inline]
    fn write(&mut self, s: usize, j: u32, d: &Disk) {
        self.px[s] = d.p[0];
        self.py[s] = d.p[1];
        self.vx[s] = d.v[0];
        self.vy[s] = d.v[1];
        self.t[s] = d.t;
        self.a[s] = d.a;
        self.ids[s] = j;
    }

    /// Copies slot `from` into slot `to`.
    #[inline]
    fn copy(&mut self, from: usize, to: usize) {
        self.px[to] = self.px[from];
        self.py[to] = self.py[from];
        self.vx[to] = self.vx[from];
        self.vy[to] = self.vy[from];
        self.t[to] = self.t[from];
        self.a[to] = self.a[from];
        self.ids[to] = self.ids[from];
    }

    /// Lays the store out anew from the lists and the disk states.
    fn fill(&mut self, cells: &[Vec<u32>], disk: &[Disk]) {
        self.start.clear();
        self.room.clear();
        self.len.clear();
        for x in [
            &mut self.px,
            &mut self.py,
            &mut self.vx,
            &mut self.vy,
            &mut self.t,
            &mut self.a,
        ] {
            x.clear();
        }
        self.ids.clear();
        self.used = 0;
        self.abandoned = 0;
        for _ in 0..LANES {
            self.push_empty();
        }
        for list in cells {
            self.start.push(self.used as u32);
            self.room.push((list.len() + CELL_SLACK) as u32);
            self.len.push(list.len() as u32);
            for &j in list {
                let s = self.take_slot();
                self.slot_of[j as usize] = s as u32;
                self.write(s, j, &disk[j as usize]);
            }
            for _ in 0..CELL_SLACK {
                self.take_slot();
            }
        }
    }

    /// Copies the state of disk i.
    #[inline]
    fn update(&mut self, i: usize, d: &Disk) {
        let s = self.slot_of[i] as usize;
        self.write(s, i as u32, d);
    }

    /// The state of slot s, with the periodic offset `off` of its copy, as
    /// [`contact_time`] reads it.
    #[inline]
    fn partner(&self, s: usize, off: [f64; 2]) -> Partner {
        Partner {
            p: [self.px[s], self.py[s]],
            v: [self.vx[s], self.vy[s]],
            t: self.t[s],
            a: self.a[s],
            off,
        }
    }

    /// [`apart_lanes`] of the [`LANES`] slots from s, all with the offset `off`.
    #[inline(always)]
    fn apart_lanes<const PERIODIC: bool>(
        &self,
        s: usize,
        me: &Mover,
        off: [f64; 2],
        skin: f64,
    ) -> ([f64; LANES], u32) {
        let lane =
            |x: &Vec<f64>| -> [f64; LANES] { x[s..s + LANES].try_into().expect("a whole vector") };
        apart_lanes::<PERIODIC>(
            me,
            [lane(&self.px), lane(&self.py)],
            [lane(&self.vx), lane(&self.vy)],
            lane(&self.t),
            lane(&self.a),
            [[off[0]; LANES], [off[1]; LANES]],
            skin,
        )
    }

    /// Moves disk i from cell `from` to the end of cell `to` (after `cells`, the lists,
    /// have been updated the same way; they are read if the store is laid out anew).
    fn relocate(&mut self, i: usize, from: usize, to: usize, cells: &[Vec<u32>], disk: &[Disk]) {
        let s = self.slot_of[i] as usize;
        let last = self.start[from] as usize + self.len[from] as usize - 1;
        if s != last {
            self.copy(last, s);
            self.slot_of[self.ids[s] as usize] = s as u32;
        }
        self.len[from] -= 1;
        if self.len[to] == self.room[to] {
            if 4 * (self.abandoned + self.room[to] as usize) > self.used {
                // `cells` already holds the move.
                self.fill(cells, disk);
                return;
            }
            // Move cell `to` to the end with fresh room.
            let old = self.start[to] as usize;
            let n = self.len[to] as usize;
            self.abandoned += self.room[to] as usize;
            let new = self.used;
            for k in 0..n {
                let s = self.take_slot();
                self.copy(old + k, s);
                self.slot_of[self.ids[s] as usize] = s as u32;
            }
            for _ in 0..CELL_SLACK + 1 {
                self.take_slot();
            }
            self.start[to] = new as u32;
            self.room[to] = (n + CELL_SLACK + 1) as u32;
        }
        let s = self.start[to] as usize + self.len[to] as usize;
        self.len[to] += 1;
        self.slot_of[i] = s as u32;
        self.write(s, i as u32, &disk[i]);
    }
}

/// Per-disk state kept together, one cache line per disk: the trajectory, the radius,
/// the mass and the counter that dates the predictions made against the trajectory.
#[derive(Debug, Clone, Copy)]
#[repr(align(64))]
struct Disk {
    /// Position at time `t`.
    p: [f64; 2],
    /// Velocity.
    v: [f64; 2],
    /// Time of the last update.
    t: f64,
    /// Relative radius a_i.
    a: f64,
    /// Mass m_i.
    mass: f64,
    /// Trajectory counter: bumped whenever the trajectory changes (or a periodic disk's
    /// stored position jumps by a period), wrapping (a prediction outlives far fewer than
    /// 2^32 changes of its partner).
    count: u32,
}

/// Per-disk bookkeeping of the engine kept together, one cache line per disk: the
/// predicted event, the cell, and the header of the neighbour list (unused without lists).
#[derive(Debug, Clone, Copy)]
#[repr(align(64))]
struct Book {
    /// Position when the list was made (moved with the disk by a period when it wraps).
    list_at: [f64; 2],
    /// Time b_i the list was made.
    list_built: f64,
    /// Gap bound G_i of the disks the list leaves out (box units).
    list_gap: f64,
    /// The predicted event.
    kind: Kind,
    /// Cell of the grid (column, row).
    cell: [u32; 2],
    /// Velocity-rescaling window in which the list was made.
    list_window: u32,
    /// Length of the list ([`NO_LIST`]: none, or it overflowed).
    list_len: u8,
}

struct State {
    lengths: [f64; 2],
    periodic: bool,
    sigma0: f64,
    gamma: f64,
    disk: Vec<Disk>,
    /// Bookkeeping of each disk.
    book: Vec<Book>,
    /// Internal index of each disk of the caller (the per-disk arrays here are in the
    /// internal order: by cell at the start).
    internal: Vec<u32>,
    cells: Vec<Vec<u32>>,
    n_cells: [usize; 2],
    width: [f64; 2],
    queue: EventQueue,
    predictions: u64,
    pair_tests: u64,
    search: PairSearch,
    /// The listed partners of the prediction being made.
    gather: Box<Gathered>,
    /// The cell-ordered copy of the disk states read by the batched search (`None` for
    /// the reference search).
    store: Option<CellStore>,
    /// Neighbour lists ([`PairSearch::Listed`] with at least 3 cells along each periodic
    /// axis; `None` otherwise).
    neighbours: Option<Neighbours>,
    /// Largest relative radius a_max.
    a_max: f64,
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

    /// Asks the processor to bring the state of disk i that its next event reads into the
    /// cache (no effect on the result): with many disks the event's loads miss the cache,
    /// and so they overlap the work of the event before it.
    #[inline(always)]
    fn prefetch(&self, i: usize) {
        prefetch_line(&self.disk[i]);
        prefetch_line(&self.book[i]);
        if let Some(lists) = &self.neighbours {
            prefetch_line(&lists.ids[i * LIST_ROOM]);
        }
    }

    /// Asks the processor for the disk records of disk i's listed neighbours, which its
    /// prediction is about to read (no effect on the result): the misses then overlap.
    #[inline(always)]
    fn prefetch_listed(&self, i: usize) {
        let n = self.book[i].list_len;
        if let (Some(lists), true) = (&self.neighbours, n != NO_LIST) {
            for &j in &lists.ids[i * LIST_ROOM..i * LIST_ROOM + n as usize] {
                prefetch_line(&self.disk[j as usize]);
            }
        }
    }

    /// Copies the state of disk i into the cell store (batched search only).
    #[inline]
    fn sync(&mut self, i: usize) {
        if let Some(store) = self.store.as_mut() {
            store.update(i, &self.disk[i]);
        }
        if let Some(lists) = self.neighbours.as_mut() {
            let v = self.disk[i].v;
            lists.speed2 = lists.speed2.max(v[0] * v[0] + v[1] * v[1]);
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
            let c = self.book[i].cell[axis] as usize;
            let width = self.width[axis];
            if self.periodic {
                if v[axis] > 0.0 {
                    let t = (((c + 1) as f64 * width - p[axis]) / v[axis]).max(0.0);
                    if t < best {
                        best = t;
                        kind = Kind::Cell {
                            axis: axis as u8,
                            step: 1,
                        };
                    }
                } else if v[axis] < 0.0 {
                    let t = ((c as f64 * width - p[axis]) / v[axis]).max(0.0);
                    if t < best {
                        best = t;
                        kind = Kind::Cell {
                            axis: axis as u8,
                            step: -1,
                        };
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
                    kind = Kind::Wall {
                        axis: axis as u8,
                        high: false,
                    };
                }
            }
            let high_rate = -v[axis] - growth;
            if high_rate < 0.0 {
                let t = ((self.lengths[axis] - p[axis] - r) / -high_rate).max(0.0);
                if t < best {
                    best = t;
                    kind = Kind::Wall {
                        axis: axis as u8,
                        high: true,
                    };
                }
            }
            if v[axis] > 0.0 && c + 1 < self.n_cells[axis] {
                let t = (((c + 1) as f64 * width - p[axis]) / v[axis]).max(0.0);
                if t < best {
                    best = t;
                    kind = Kind::Cell {
                        axis: axis as u8,
                        step: 1,
                    };
                }
            } else if v[axis] < 0.0 && c > 0 {
                let t = ((c as f64 * width - p[axis]) / v[axis]).max(0.0);
                if t < best {
                    best = t;
                    kind = Kind::Cell {
                        axis: axis as u8,
                        step: -1,
                    };
                }
            }
        }
        match self.search {
            PairSearch::Reference => self.scan_pairs(i, now, p, v, &mut best, &mut kind),
            PairSearch::Batched => {
                self.scan_pairs_batched(i, now, p, v, &mut best, &mut kind, false)
            }
            PairSearch::Listed => {
                if !self.listed_pairs(i, now, p, v, &mut best, &mut kind) {
                    self.scan_pairs_batched(i, now, p, v, &mut best, &mut kind, true);
                }
            }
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
        let [cx, cy] = [self.book[i].cell[0] as isize, self.book[i].cell[1] as isize];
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
                            count: self.disk[j as usize].count,
                            shift,
                        };
                    }
                }
            }
        }
    }

    /// The batched pair search, equal to [`State::scan_pairs`] bit for bit: the disks of
    /// the 3 x 3 cells are timed in place in the [`CellStore`], a vector of slots at a
    /// time, by the branch-free [`apart_root`] (the same floating-point operations in
    /// the same order as [`State::pair_time`], so the same times), and the first strictly
    /// earliest one in stencil order is kept as in the reference scan. With `list`, and
    /// neighbour lists in use, the scan also makes disk i's list (see [`Neighbours`]).
    #[allow(clippy::too_many_arguments)]
    fn scan_pairs_batched(
        &mut self,
        i: usize,
        now: f64,
        p: [f64; 2],
        v: [f64; 2],
        best: &mut f64,
        kind: &mut Kind,
        list: bool,
    ) {
        #[cfg(target_arch = "x86_64")]
        if self.wide {
            // SAFETY: `wide` is set only when the processor reports AVX2 (see `grow_with`).
            unsafe {
                if self.periodic {
                    self.scan_store_avx2::<true>(i, now, p, v, best, kind, list);
                } else {
                    self.scan_store_avx2::<false>(i, now, p, v, best, kind, list);
                }
            }
            return;
        }
        if self.periodic {
            self.scan_store::<true>(i, now, p, v, best, kind, list);
        } else {
            self.scan_store::<false>(i, now, p, v, best, kind, list);
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[allow(clippy::too_many_arguments)]
    unsafe fn scan_store_avx2<const PERIODIC: bool>(
        &mut self,
        i: usize,
        now: f64,
        p: [f64; 2],
        v: [f64; 2],
        best: &mut f64,
        kind: &mut Kind,
        list: bool,
    ) {
        self.scan_store::<PERIODIC>(i, now, p, v, best, kind, list);
    }

    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn scan_store<const PERIODIC: bool>(
        &mut self,
        i: usize,
        now: f64,
        p: [f64; 2],
        v: [f64; 2],
        best: &mut f64,
        kind: &mut Kind,
        list: bool,
    ) {
        let ai = self.disk[i].a;
        let sigma = self.sigma(now);
        let me = Mover {
            p,
            v,
            a: ai,
            now,
            sigma,
            gamma: self.gamma,
        };
        // The list's gap bound G_i (see `Neighbours`), when a list is to be made.
        let width = self.width[0].min(self.width[1]);
        let list_gap = match &self.neighbours {
            Some(lists) if list && !lists.idle => {
                Some((LIST_SKIN * sigma).min(width - (ai + self.a_max) * sigma))
            }
            _ => None,
        };
        let skin = list_gap.unwrap_or(0.0);
        let store = self
            .store
            .as_ref()
            .expect("the batched search keeps a cell store");
        let own = store.slot_of[i] as usize;
        let mut room = [0u32; LIST_ROOM];
        let mut listed = 0usize;
        let mut found = None;
        let mut tests = 0u64;
        let [mx, my] = [self.n_cells[0] as isize, self.n_cells[1] as isize];
        let [cx, cy] = [self.book[i].cell[0] as isize, self.book[i].cell[1] as isize];
        for oy in -1..=1isize {
            let uy = cy + oy;
            if !PERIODIC && (uy < 0 || uy >= my) {
                continue;
            }
            let (wy, sy) = (uy.rem_euclid(my), uy.div_euclid(my) as i8);
            for ox in -1..=1isize {
                let ux = cx + ox;
                if !PERIODIC && (ux < 0 || ux >= mx) {
                    continue;
                }
                let (wx, sx) = (ux.rem_euclid(mx), ux.div_euclid(mx) as i8);
                let shift = [sx, sy];
                let offset = [sx as f64 * self.lengths[0], sy as f64 * self.lengths[1]];
                let c = (wy * mx + wx) as usize;
                let (first, len) = (store.start[c] as usize, store.len[c] as usize);
                tests += len as u64;
                let mut k = 0;
                while k < len {
                    let (times, near) = store.apart_lanes::<PERIODIC>(first + k, &me, offset, skin);
                    // Lanes of the cell's disks, less disk i itself.
                    let mut valid = (1u32 << (len - k).min(LANES)) - 1;
                    if own.wrapping_sub(first + k) < LANES {
                        valid &= !(1 << (own - first - k));
                    }
                    // Only a lane earlier than `best` (or touching: NaN) may lower it.
                    let mut early = 0u32;
                    for (l, &t) in times.iter().enumerate() {
                        early |= (((t < *best) | t.is_nan()) as u32) << l;
                    }
                    early &= valid;
                    while early != 0 {
                        let l = early.trailing_zeros() as usize;
                        early &= early - 1;
                        let s = first + k + l;
                        let t = if times[l].is_nan() {
                            contact_time::<PERIODIC>(&me, &store.partner(s, offset))
                        } else {
                            times[l]
                        };
                        if t < *best {
                            *best = t;
                            found = Some((s, shift));
                        }
                    }
                    if list_gap.is_some() {
                        let mut near = near & valid;
                        while near != 0 {
                            let l = near.trailing_zeros() as usize;
                            near &= near - 1;
                            room[listed.min(LIST_ROOM - 1)] = store.ids[first + k + l];
                            listed += 1;
                        }
                    }
                    k += LANES;
                }
            }
        }
        self.pair_tests += tests;
        if let Some((s, shift)) = found {
            let j = store.ids[s];
            *kind = Kind::Disk {
                j,
                count: self.disk[j as usize].count,
                shift,
            };
        }
        if let (Some(g), Some(lists)) = (list_gap, self.neighbours.as_mut()) {
            if listed <= LIST_ROOM {
                lists.ids[i * LIST_ROOM..i * LIST_ROOM + listed].copy_from_slice(&room[..listed]);
                self.book[i].list_len = listed as u8;
            } else {
                self.book[i].list_len = NO_LIST;
            }
            let book = &mut self.book[i];
            book.list_at = p;
            book.list_built = now;
            book.list_window = (lists.travel.start.len() - 1) as u32;
            book.list_gap = g;
            lists.builds += 1;
        }
    }

    /// The pair search from the neighbour lists (see [`Neighbours`]): true when it found
    /// the event of the full scan (`best` and `kind` then set as the full scan sets
    /// them), false when the full stencil must be scanned (nothing changed).
    fn listed_pairs(
        &mut self,
        i: usize,
        now: f64,
        p: [f64; 2],
        v: [f64; 2],
        best: &mut f64,
        kind: &mut Kind,
    ) -> bool {
        #[cfg(target_arch = "x86_64")]
        if self.wide {
            // SAFETY: `wide` is set only when the processor reports AVX2 (see `grow_with`).
            unsafe {
                return if self.periodic {
                    self.listed_pairs_avx2::<true>(i, now, p, v, best, kind)
                } else {
                    self.listed_pairs_avx2::<false>(i, now, p, v, best, kind)
                };
            }
        }
        if self.periodic {
            self.listed_pairs_generic::<true>(i, now, p, v, best, kind)
        } else {
            self.listed_pairs_generic::<false>(i, now, p, v, best, kind)
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn listed_pairs_avx2<const PERIODIC: bool>(
        &mut self,
        i: usize,
        now: f64,
        p: [f64; 2],
        v: [f64; 2],
        best: &mut f64,
        kind: &mut Kind,
    ) -> bool {
        self.listed_pairs_generic::<PERIODIC>(i, now, p, v, best, kind)
    }

    #[inline(always)]
    fn listed_pairs_generic<const PERIODIC: bool>(
        &mut self,
        i: usize,
        now: f64,
        p: [f64; 2],
        v: [f64; 2],
        best: &mut f64,
        kind: &mut Kind,
    ) -> bool {
        let Some(lists) = self.neighbours.as_ref() else {
            return false;
        };
        let book = &self.book[i];
        if lists.idle || book.list_len == NO_LIST {
            return false;
        }
        let ai = self.disk[i].a;
        // The bound of the unlisted gaps (see `Neighbours`): `free` now, less `rate` T.
        let v_max = lists.speed2.sqrt() * (1.0 + 1e-12);
        let d_i = {
            let d = [p[0] - book.list_at[0], p[1] - book.list_at[1]];
            (d[0] * d[0] + d[1] * d[1]).sqrt()
        };
        let speed_i = (v[0] * v[0] + v[1] * v[1]).sqrt();
        let growth = (ai + self.a_max) * self.gamma;
        let margin = LIST_GAP_MARGIN * self.width[0].min(self.width[1]);
        let built = book.list_built;
        let moved = lists
            .travel
            .bound(book.list_window as usize, built, now, v_max);
        let free = book.list_gap - d_i - moved - growth * (now - built) - margin;
        let rate = speed_i + v_max + growth;
        if free <= 0.0 {
            self.list_tried(false);
            return false;
        }
        let me = Mover {
            p,
            v,
            a: ai,
            now,
            sigma: self.sigma(now),
            gamma: self.gamma,
        };
        let gather = &mut self.gather;
        let from = i * LIST_ROOM;
        let n = book.list_len as usize;
        // The states from the disk records (equal to the cell store's; one cache line
        // per disk, neighbours near in the internal order).
        for (k, &j) in lists.ids[from..from + n].iter().enumerate() {
            let d = &self.disk[j as usize];
            let q = d.p;
            // The nearest copy (the one in the stencil when it is near; a far one cannot
            // come first, see `Neighbours`).
            let shift = if PERIODIC {
                [
                    ((p[0] - q[0]) / self.lengths[0]).round() as i8,
                    ((p[1] - q[1]) / self.lengths[1]).round() as i8,
                ]
            } else {
                [0, 0]
            };
            gather.j[k] = j;
            gather.shift[k] = shift;
            gather.px[k] = q[0];
            gather.py[k] = q[1];
            gather.vx[k] = d.v[0];
            gather.vy[k] = d.v[1];
            gather.t[k] = d.t;
            gather.a[k] = d.a;
            gather.off_x[k] = shift[0] as f64 * self.lengths[0];
            gather.off_y[k] = shift[1] as f64 * self.lengths[1];
        }
        let mut t_best = *best;
        let mut found = None;
        let mut tied = false;
        for c in (0..n).step_by(LANES) {
            let times = gather.apart_lanes::<PERIODIC>(c, &me);
            // Only a lane not later than `t_best` (or touching: NaN) may lower or tie it.
            let mut early = 0u32;
            for (l, &t) in times.iter().enumerate() {
                early |= (((t <= t_best) | t.is_nan()) as u32) << l;
            }
            early &= (1u32 << (n - c).min(LANES)) - 1;
            while early != 0 {
                let l = early.trailing_zeros() as usize;
                early &= early - 1;
                let k = c + l;
                let mut t = times[l];
                if t.is_nan() {
                    t = contact_time::<PERIODIC>(&me, &gather.partner(k));
                }
                if t < t_best {
                    t_best = t;
                    found = Some(k);
                    tied = false;
                } else if t == t_best && found.is_some() {
                    tied = true;
                }
            }
        }
        let found = found.map(|k| (gather.j[k], gather.shift[k]));
        let decided = !tied && rate * LIST_TIME_FACTOR * t_best < free;
        self.pair_tests += n as u64;
        if decided {
            *best = t_best;
            if let Some((j, shift)) = found {
                *kind = Kind::Disk {
                    j,
                    count: self.disk[j as usize].count,
                    shift,
                };
            }
        }
        self.list_tried(decided);
        decided
    }

    /// Counts a try of the neighbour lists (`hit`: it answered the prediction) and idles
    /// the lists for the rest of the window when N tries answered too few.
    fn list_tried(&mut self, hit: bool) {
        let n = self.disk.len() as u64;
        if let Some(lists) = self.neighbours.as_mut() {
            lists.hits += hit as u64;
            lists.window_hits += hit as u64;
            lists.window_tries += 1;
            if lists.window_tries == n
                && (lists.window_hits as f64) < LIST_MIN_HIT_RATE * lists.window_tries as f64
            {
                lists.idle = true;
            }
        }
    }

    /// Predicts the next event of disk i from time `now` and queues it.
    fn predict(&mut self, i: usize, now: f64) {
        let (t, kind) = self.next_event(i, now);
        self.book[i].kind = kind;
        self.queue.set(i, t);
    }

    /// Total kinetic energy, summed in the caller's disk order.
    fn kinetic_energy(&self) -> f64 {
        self.internal
            .iter()
            .map(|&k| {
                let d = &self.disk[k as usize];
                let m = d.mass;
                0.5 * m * (d.v[0] * d.v[0] + d.v[1] * d.v[1])
            })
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
            self.disk[i].count = self.disk[i].count.wrapping_add(1);
        }
        if let Some(store) = self.store.as_mut() {
            store.fill(&self.cells, &self.disk);
        }
        if let Some(lists) = self.neighbours.as_mut() {
            // The lists stay: the bound of their disks' displacements spans the windows.
            lists.travel.open(now, lists.speed2.sqrt() * (1.0 + 1e-12));
            lists.idle = false;
            lists.speed2 = self
                .disk
                .iter()
                .map(|d| d.v[0] * d.v[0] + d.v[1] * d.v[1])
                .fold(0.0, f64::max);
        }
        for i in 0..n {
            let (t, kind) = self.next_event(i, now);
            self.book[i].kind = kind;
            self.queue.set_unordered(i, t);
        }
        self.queue.rebuild();
        if let Some(lists) = self.neighbours.as_mut() {
            // The lists the rebuild found too old are new now: the window's hit rate
            // counts from here.
            lists.window_tries = 0;
            lists.window_hits = 0;
        }
    }

    /// Disk i enters the neighbouring cell along `axis`; through a periodic side it wraps
    /// to the opposite side, which moves its stored position by a period and so
    /// invalidates the predictions made with its old position.
    fn cross(&mut self, i: usize, axis: usize, step: i8, now: f64) {
        let old = self.book[i].cell.map(|c| c as usize);
        let mut new = old;
        let m = self.n_cells[axis];
        if self.periodic {
            self.advance(i, now);
            if step > 0 {
                if old[axis] + 1 == m {
                    new[axis] = 0;
                    self.disk[i].p[axis] -= self.lengths[axis];
                    self.disk[i].count = self.disk[i].count.wrapping_add(1);
                    self.book[i].list_at[axis] -= self.lengths[axis];
                } else {
                    new[axis] = old[axis] + 1;
                }
            } else if old[axis] == 0 {
                new[axis] = m - 1;
                self.disk[i].p[axis] += self.lengths[axis];
                self.disk[i].count = self.disk[i].count.wrapping_add(1);
                self.book[i].list_at[axis] += self.lengths[axis];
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
            self.book[i].cell = new.map(|c| c as u32);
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
        let (mi, mj) = (self.disk[i].mass, self.disk[j].mass);
        let m_red = mi * mj / (mi + mj);
        let impulse = 2.0 * m_red * (g - u).max(0.0);
        for (k, nk) in nrm.iter().enumerate() {
            self.disk[i].v[k] -= impulse / mi * nk;
            self.disk[j].v[k] += impulse / mj * nk;
        }
        self.disk[i].count = self.disk[i].count.wrapping_add(1);
        self.disk[j].count = self.disk[j].count.wrapping_add(1);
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
        self.disk[i].count = self.disk[i].count.wrapping_add(1);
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
    let cell_index = |c: [usize; 2]| c[1] * n_cells[0] + c[0];
    // Internal numbering: the disks by cell in row order (by index within a cell), so
    // that neighbours' states lie near in memory. The cell lists keep the disks in index
    // order and the queue breaks ties by index, so the run does not depend on it.
    let mut order: Vec<u32> = (0..n as u32).collect();
    order.sort_unstable_by_key(|&i| (cell_index(cell_xy[i as usize]), i));
    let mut internal = vec![0u32; n];
    for (k, &i) in order.iter().enumerate() {
        internal[i as usize] = k as u32;
    }
    let mut cells = vec![Vec::new(); n_cells[0] * n_cells[1]];
    for (i, &c) in cell_xy.iter().enumerate() {
        cells[cell_index(c)].push(internal[i]);
    }
    let mut st = State {
        lengths: params.lengths,
        periodic: params.boundary == Boundary::Periodic,
        sigma0: *scale,
        gamma: params.growth_rate,
        disk: huge_vec(order.iter().map(|&i| Disk {
            p: positions[i as usize],
            v: vel[i as usize],
            t: 0.0,
            a: a[i as usize],
            mass: mass[i as usize],
            count: 0,
        })),
        book: huge_vec(order.iter().map(|&i| Book {
            list_at: [0.0; 2],
            list_built: 0.0,
            list_gap: 0.0,
            kind: Kind::Cell { axis: 0, step: 1 },
            cell: cell_xy[i as usize].map(|c| c as u32),
            list_window: 0,
            list_len: NO_LIST,
        })),
        internal,
        cells,
        n_cells,
        width,
        queue: EventQueue::new(&order),
        predictions: 0,
        pair_tests: 0,
        search,
        gather: Box::default(),
        store: None,
        neighbours: None,
        a_max: a.iter().cloned().fold(0.0, f64::max),
        wide: avx2_available(),
    };
    if search != PairSearch::Reference {
        st.store = Some(CellStore::new(&st.cells, &st.disk));
    }
    if search == PairSearch::Listed && (!st.periodic || n_cells.iter().all(|&m| m >= 3)) {
        st.neighbours = Some(Neighbours {
            ids: huge_vec(std::iter::repeat_n(0, n * LIST_ROOM)),
            speed2: 0.0,
            travel: Travel::default(),
            hits: 0,
            builds: 0,
            window_tries: 0,
            window_hits: 0,
            idle: false,
        });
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
        st.prefetch(st.queue.second());
        if n >= LISTED_PREFETCH_MIN_DISKS {
            st.prefetch_listed(i);
            if let Kind::Disk { j, .. } = st.book[i].kind {
                st.prefetch_listed(j as usize);
            }
        }
        match st.book[i].kind {
            Kind::Disk { j, count, shift } => {
                let j = j as usize;
                if count != st.disk[j].count {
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
                st.bounce(i, axis as usize, high, now);
            }
            Kind::Cell { axis, step } => {
                out.cell_crossings += 1;
                st.cross(i, axis as usize, step, now);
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
    for (p, &k) in positions.iter_mut().zip(&st.internal) {
        let d = &st.disk[k as usize];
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
    if let Some(lists) = &st.neighbours {
        out.list_predictions = lists.hits;
        out.list_builds = lists.builds;
    }
    out.max_cell_occupancy = out
        .max_cell_occupancy
        .max(st.cells.iter().map(Vec::len).max().unwrap_or(0));
    out
}

/// An empty vector with room for `capacity` items, whose memory the kernel is asked to
/// back with huge pages before it is first written (see [`advise_huge_pages`]).
fn huge_capacity<T>(capacity: usize) -> Vec<T> {
    let v = Vec::with_capacity(capacity);
    advise_huge_pages(v.as_ptr() as usize, capacity * std::mem::size_of::<T>());
    v
}

/// The vector of `items` in memory backed by huge pages ([`huge_capacity`]).
fn huge_vec<T>(items: impl ExactSizeIterator<Item = T>) -> Vec<T> {
    let mut v = huge_capacity(items.len());
    v.extend(items);
    v
}

/// Asks the kernel to back the whole 2 MiB pages within `bytes` bytes from address
/// `start` (memory of this process, not yet written) with huge pages (Linux transparent
/// huge pages, honoured in the `always` and `madvise` modes). The engine reads its
/// per-disk arrays at random places, and with many disks most reads would otherwise also
/// miss the address-translation cache. Only a hint: no effect on any value.
fn advise_huge_pages(start: usize, bytes: usize) {
    #[cfg(target_os = "linux")]
    {
        const HUGE_PAGE: usize = 2 << 20;
        let begin = start.div_ceil(HUGE_PAGE) * HUGE_PAGE;
        let end = (start + bytes) / HUGE_PAGE * HUGE_PAGE;
        if end > begin {
            // SAFETY: the range lies within an allocation of this process; the advice
            // changes how its pages are backed, never their contents, and a refusal (an
            // error return, ignored) leaves the ordinary pages.
            unsafe {
                libc::madvise(begin as *mut libc::c_void, end - begin, libc::MADV_HUGEPAGE);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = (start, bytes);
}

/// Asks the processor to bring the cache line of `item` into the cache (x86-64 only; a
/// hint, no effect on any value).
#[inline(always)]
fn prefetch_line<T>(item: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch is only a hint: it reads nothing and cannot fault.
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
            item as *const T as *const i8,
        )
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = item;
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
