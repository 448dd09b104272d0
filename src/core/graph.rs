//! Disjoint sets (union-find) over the integers 0..n: the connected pieces of a graph
//! given by its edges (particles joined by bonds, unknowns joined by elements).

/// Disjoint sets with path halving; a union makes the smaller of the two roots the
/// parent (deterministic for a given order of unions).
#[derive(Debug, Clone)]
pub struct DisjointSets {
    parent: Vec<usize>,
}

impl DisjointSets {
    /// n singletons 0..n.
    pub fn new(n: usize) -> DisjointSets {
        DisjointSets {
            parent: (0..n).collect(),
        }
    }

    /// The root of the set holding `k`.
    pub fn find(&mut self, mut k: usize) -> usize {
        while self.parent[k] != k {
            self.parent[k] = self.parent[self.parent[k]];
            k = self.parent[k];
        }
        k
    }

    /// Joins the sets of `a` and `b`; returns false if they were one set already.
    pub fn union(&mut self, a: usize, b: usize) -> bool {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra == rb {
            return false;
        }
        self.parent[ra.max(rb)] = ra.min(rb);
        true
    }

    /// The root of every member, in order.
    pub fn roots(&mut self) -> Vec<usize> {
        (0..self.parent.len()).map(|k| self.find(k)).collect()
    }

    /// Numbers the sets of the members for which `member` is true in order of their
    /// first member (0, 1, ...); `None` for the others.
    pub fn numbered(&mut self, member: impl Fn(usize) -> bool) -> Vec<Option<usize>> {
        let roots = self.roots();
        let mut number = std::collections::HashMap::new();
        (0..roots.len())
            .map(|k| {
                member(k).then(|| {
                    let next = number.len();
                    *number.entry(roots[k]).or_insert(next)
                })
            })
            .collect()
    }
}

/// The connected pieces of a periodic graph, unwrapped: `links` (a, b, s) join node a
/// to the image of node b shifted by s periods. Returns, for each node, its piece
/// (numbered in order of the first member, `None` for nodes on no link) and its offset:
/// the shift that places the node's image in the piece's unwrapped frame (the first
/// member at [0, 0]; across a link (a, b, s), offset(b) = offset(a) + s). A piece whose
/// links close a loop with a non-zero total shift wraps around the torus: it has no
/// unwrapped frame, and the error names one of its nodes.
#[allow(clippy::type_complexity)]
pub fn unwrapped_pieces(
    n: usize,
    links: &[(usize, usize, [i32; 2])],
) -> std::result::Result<(Vec<Option<usize>>, Vec<[i32; 2]>), usize> {
    let mut adjacent: Vec<Vec<(usize, [i32; 2])>> = vec![Vec::new(); n];
    for &(a, b, s) in links {
        adjacent[a].push((b, s));
        adjacent[b].push((a, [-s[0], -s[1]]));
    }
    let mut piece = vec![None; n];
    let mut offset = vec![[0, 0]; n];
    let mut count = 0;
    let mut stack = Vec::new();
    for start in 0..n {
        if piece[start].is_some() || adjacent[start].is_empty() {
            continue;
        }
        piece[start] = Some(count);
        stack.push(start);
        while let Some(a) = stack.pop() {
            for &(b, s) in &adjacent[a] {
                let o = [offset[a][0] + s[0], offset[a][1] + s[1]];
                match piece[b] {
                    None => {
                        piece[b] = Some(count);
                        offset[b] = o;
                        stack.push(b);
                    }
                    Some(_) if offset[b] != o => return Err(b),
                    Some(_) => {}
                }
            }
        }
        count += 1;
    }
    Ok((piece, offset))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unwrapped_pieces_follow_shifts_and_refuse_a_wrapping_loop() {
        // 0 -(+x)- 1 - 2 ; 3 alone ; 4 - 5.
        let links = [(0, 1, [1, 0]), (1, 2, [0, 0]), (4, 5, [0, -1])];
        let (piece, offset) = unwrapped_pieces(6, &links).unwrap();
        assert_eq!(piece, [Some(0), Some(0), Some(0), None, Some(1), Some(1)]);
        assert_eq!(offset[1], [1, 0]);
        assert_eq!(offset[2], [1, 0]);
        assert_eq!(offset[5], [0, -1]);
        // Closing 2 back to 0 without a shift: the loop's total shift is (1, 0).
        let wrapping = [(0, 1, [1, 0]), (1, 2, [0, 0]), (2, 0, [0, 0])];
        assert!(unwrapped_pieces(3, &wrapping).is_err());
        // A loop with a zero total shift is fine.
        let closed = [(0, 1, [1, 0]), (1, 2, [0, 0]), (2, 0, [-1, 0])];
        assert!(unwrapped_pieces(3, &closed).is_ok());
    }

    #[test]
    fn pieces_of_a_path_and_a_pair() {
        let mut s = DisjointSets::new(6);
        assert!(s.union(0, 1) && s.union(1, 2) && s.union(4, 5));
        assert!(!s.union(2, 0));
        let roots = s.roots();
        assert_eq!(roots[0], roots[2]);
        assert_ne!(roots[0], roots[3]);
        assert_eq!(
            s.numbered(|k| k != 3),
            [Some(0), Some(0), Some(0), None, Some(1), Some(1)]
        );
    }
}
