//! A uniform cell grid over the square [0, B]^2 (cell lists) for neighbour search.

/// Square cells of side `width >= ` the largest interaction distance, `n` per side.
#[derive(Debug, Clone)]
pub struct Grid {
    /// Cells per side.
    pub n: usize,
    /// Cell side (internal length unit).
    pub width: f64,
    /// `start[c]..start[c + 1]` indexes `members` for cell `c` (row-major, c = iy n + ix).
    pub start: Vec<usize>,
    /// Particle indices sorted by cell (ascending index inside a cell).
    pub members: Vec<usize>,
}

impl Grid {
    /// A grid over a box of side `box_side` whose cells are at least `min_width` wide.
    pub fn new(box_side: f64, min_width: f64) -> Grid {
        let n = ((box_side / min_width).floor() as usize).clamp(1, 4096);
        Grid {
            n,
            width: box_side / n as f64,
            start: vec![0; n * n + 1],
            members: Vec::new(),
        }
    }

    /// Cell coordinate of a position (clamped into the grid).
    #[inline]
    pub fn coord(&self, x: f64) -> usize {
        let c = (x / self.width).floor();
        if c <= 0.0 {
            0
        } else {
            (c as usize).min(self.n - 1)
        }
    }

    /// Cell index of a point.
    #[inline]
    pub fn cell_of(&self, p: [f64; 2]) -> usize {
        self.coord(p[1]) * self.n + self.coord(p[0])
    }

    /// Sorts the particles into the cells (counting sort: O(N), deterministic).
    pub fn rebuild(&mut self, positions: &[[f64; 2]]) {
        let cells = self.n * self.n;
        self.start.clear();
        self.start.resize(cells + 1, 0);
        for p in positions {
            let c = self.cell_of(*p);
            self.start[c + 1] += 1;
        }
        for c in 0..cells {
            self.start[c + 1] += self.start[c];
        }
        let mut fill = self.start.clone();
        self.members.clear();
        self.members.resize(positions.len(), 0);
        for (i, p) in positions.iter().enumerate() {
            let c = self.cell_of(*p);
            self.members[fill[c]] = i;
            fill[c] += 1;
        }
    }

    /// Calls `f(i, j)` once for every unordered pair i != j in the same or adjacent
    /// cells, in a fixed order.
    pub fn for_each_pair(&self, mut f: impl FnMut(usize, usize)) {
        let n = self.n;
        for cy in 0..n {
            for cx in 0..n {
                let c = cy * n + cx;
                let own = &self.members[self.start[c]..self.start[c + 1]];
                for (k, &i) in own.iter().enumerate() {
                    for &j in &own[k + 1..] {
                        f(i, j);
                    }
                }
                // Half stencil: east, north-west, north, north-east.
                let neighbours = [(1isize, 0isize), (-1, 1), (0, 1), (1, 1)];
                for (dx, dy) in neighbours {
                    let nx = cx as isize + dx;
                    let ny = cy as isize + dy;
                    if nx < 0 || nx >= n as isize || ny >= n as isize {
                        continue;
                    }
                    let d = ny as usize * n + nx as usize;
                    let other = &self.members[self.start[d]..self.start[d + 1]];
                    for &i in own {
                        for &j in other {
                            f(i, j);
                        }
                    }
                }
            }
        }
    }
}
