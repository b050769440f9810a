//! Reverse Cuthill–McKee: the bandwidth-reducing ordering of the `band` solver.
//!
//! As the FhSim 3.1 manual describes it: per connected component of the symmetrized pattern,
//! 1. a pseudo-peripheral start node by repeated breadth-first search (George & Liu,
//!    "Computer Solution of Large Sparse Positive Definite Systems", 1981, SPARSPAK `FNROOT`),
//! 2. a breadth-first (Cuthill–McKee) traversal that appends each node's unnumbered
//!    neighbours in ascending-degree order (ties by index, for determinism),
//! 3. the component's order reversed (CM → RCM).
//!
//! The breadth-first order itself ([`cuthill_mckee_components`]) is also what the
//! `component` solver uses to lay out the SimObjects of one component.

use crate::linalg::CsrPattern;

/// An undirected graph in adjacency-list (CSR) form, without self-loops.
pub struct Graph {
    xadj: Vec<usize>,
    adj: Vec<usize>,
}

impl Graph {
    /// The graph of the symmetrized pattern `A + Aᵀ` (diagonal ignored), built by
    /// counting: O(nnz) plus sorting each adjacency list.
    pub fn from_pattern(pattern: &CsrPattern) -> Self {
        let n = pattern.nrows();
        let mut xadj = vec![0usize; n + 1];
        for (i, j) in pattern.entries() {
            if i != j {
                xadj[i + 1] += 1;
                xadj[j + 1] += 1;
            }
        }
        for i in 0..n {
            xadj[i + 1] += xadj[i];
        }
        let mut fill = xadj.clone();
        let mut adj = vec![0usize; xadj[n]];
        for (i, j) in pattern.entries() {
            if i != j {
                adj[fill[i]] = j;
                fill[i] += 1;
                adj[fill[j]] = i;
                fill[j] += 1;
            }
        }
        // Sort and drop the duplicates of entries present in both triangles, compacting.
        let mut out = 0;
        let mut start = 0;
        for i in 0..n {
            let end = xadj[i + 1];
            adj[start..end].sort_unstable();
            xadj[i] = out;
            let mut last = usize::MAX;
            for k in start..end {
                if adj[k] != last {
                    last = adj[k];
                    adj[out] = last;
                    out += 1;
                }
            }
            start = end;
        }
        xadj[n] = out;
        adj.truncate(out);
        Graph { xadj, adj }
    }

    /// Number of nodes.
    pub fn n(&self) -> usize {
        self.xadj.len() - 1
    }

    /// Node i's neighbours, sorted and without duplicates or i itself.
    pub fn neighbours(&self, i: usize) -> &[usize] {
        &self.adj[self.xadj[i]..self.xadj[i + 1]]
    }

    /// Number of neighbours of node i.
    pub fn degree(&self, i: usize) -> usize {
        self.xadj[i + 1] - self.xadj[i]
    }
}

/// Breadth-first level structure rooted at one node (SPARSPAK `ROOTLS`), with the marker
/// array reused between calls so repeated searches cost O(component size) each.
struct LevelSearch {
    stamp: Vec<usize>,
    current: usize,
    order: Vec<usize>,
}

impl LevelSearch {
    fn new(n: usize) -> Self {
        LevelSearch { stamp: vec![0; n], current: 0, order: Vec::with_capacity(n) }
    }

    /// Fills `self.order` with the component of `root` level by level and returns the
    /// start of the last level and the number of levels.
    fn search(&mut self, g: &Graph, root: usize) -> (usize, usize) {
        self.current += 1;
        let stamp = self.current;
        self.order.clear();
        self.order.push(root);
        self.stamp[root] = stamp;
        let (mut level_start, mut n_levels) = (0, 0);
        while level_start < self.order.len() {
            let level_end = self.order.len();
            n_levels += 1;
            for idx in level_start..level_end {
                let v = self.order[idx];
                for &w in g.neighbours(v) {
                    if self.stamp[w] != stamp {
                        self.stamp[w] = stamp;
                        self.order.push(w);
                    }
                }
            }
            if self.order.len() == level_end {
                return (level_start, n_levels);
            }
            level_start = level_end;
        }
        (level_start, n_levels)
    }
}

/// A pseudo-peripheral node of `start`'s component (George–Liu / SPARSPAK `FNROOT`):
/// move to a minimum-degree node of the last level while that lengthens the level
/// structure.
fn pseudo_peripheral(g: &Graph, start: usize, search: &mut LevelSearch) -> usize {
    let mut root = start;
    let (mut last, mut n_levels) = search.search(g, root);
    loop {
        let size = search.order.len();
        if n_levels == 1 || n_levels == size {
            return root;
        }
        let candidate = search.order[last..]
            .iter()
            .copied()
            .min_by_key(|&v| (g.degree(v), v))
            .expect("the last level is never empty");
        let (c_last, c_levels) = search.search(g, candidate);
        // FNROOT keeps the new node even when it does not lengthen the structure.
        root = candidate;
        if c_levels <= n_levels {
            return root;
        }
        last = c_last;
        n_levels = c_levels;
    }
}

/// Cuthill–McKee orders, one per connected component of `g` (components in the order of
/// their lowest-numbered node), each starting at a pseudo-peripheral node.
pub fn cuthill_mckee_graph(g: &Graph) -> Vec<Vec<usize>> {
    let n = g.n();
    let mut numbered = vec![false; n];
    let mut search = LevelSearch::new(n);
    let mut components = Vec::new();
    let mut neighbours: Vec<usize> = Vec::new();
    for first in 0..n {
        if numbered[first] {
            continue;
        }
        // The minimum-degree node of the component is the customary first guess.
        search.search(g, first);
        let start =
            search.order.iter().copied().min_by_key(|&v| (g.degree(v), v)).expect("a component has at least one node");
        let root = pseudo_peripheral(g, start, &mut search);
        let mut order = Vec::with_capacity(search.order.len());
        order.push(root);
        numbered[root] = true;
        let mut head = 0;
        while head < order.len() {
            let v = order[head];
            head += 1;
            neighbours.clear();
            neighbours.extend(g.neighbours(v).iter().copied().filter(|&w| !numbered[w]));
            neighbours.sort_unstable_by_key(|&w| (g.degree(w), w));
            for &w in &neighbours {
                numbered[w] = true;
                order.push(w);
            }
        }
        components.push(order);
    }
    components
}

/// Cuthill–McKee orders per connected component of the symmetrized `pattern`.
pub fn cuthill_mckee_components(pattern: &CsrPattern) -> Vec<Vec<usize>> {
    cuthill_mckee_graph(&Graph::from_pattern(pattern))
}

/// Reverse Cuthill–McKee ordering of the symmetrized `pattern`: `perm[new] = old`.
pub fn rcm(pattern: &CsrPattern) -> Vec<usize> {
    let mut perm = Vec::with_capacity(pattern.nrows());
    for component in cuthill_mckee_components(pattern) {
        perm.extend(component.iter().rev());
    }
    perm
}

#[cfg(test)]
mod tests {
    use super::*;

    fn is_permutation(p: &[usize]) -> bool {
        let mut seen = vec![false; p.len()];
        p.iter().all(|&i| i < p.len() && !std::mem::replace(&mut seen[i], true))
    }

    fn max_half_bandwidth(p: &CsrPattern) -> usize {
        let (lo, up) = p.bandwidths();
        lo.max(up)
    }

    /// A path 0–1–…–(n−1) numbered by a scrambling permutation.
    fn scrambled_path(n: usize) -> CsrPattern {
        let label = |i: usize| (i * 7) % n; // 7 is coprime with the sizes used
        CsrPattern::from_entries(n, n, (0..n - 1).map(|i| (label(i), label(i + 1))))
    }

    #[test]
    fn path_is_restored_to_bandwidth_one() {
        for n in [2, 3, 10, 31] {
            let p = scrambled_path(n);
            let perm = rcm(&p);
            assert!(is_permutation(&perm));
            assert_eq!(max_half_bandwidth(&p.permuted(&perm).symmetrized()), 1, "n = {n}");
        }
    }

    #[test]
    fn grid_gets_bandwidth_of_its_short_side() {
        // 5 × 12 grid numbered column-major along the long side: bandwidth 12 before.
        let (rows, cols) = (5, 12);
        let id = |r: usize, c: usize| r * cols + c;
        let mut e = Vec::new();
        for r in 0..rows {
            for c in 0..cols {
                if c + 1 < cols {
                    e.push((id(r, c), id(r, c + 1)));
                }
                if r + 1 < rows {
                    e.push((id(r, c), id(r + 1, c)));
                }
            }
        }
        let p = CsrPattern::from_entries(rows * cols, rows * cols, e);
        assert_eq!(max_half_bandwidth(&p.symmetrized()), cols);
        let perm = rcm(&p);
        assert!(is_permutation(&perm));
        // Level sets of a grid from a corner are anti-diagonals of at most `rows` nodes.
        assert!(max_half_bandwidth(&p.permuted(&perm).symmetrized()) <= rows + 1);
    }

    #[test]
    fn components_are_numbered_separately() {
        // Two disjoint paths and an isolated node.
        let p = CsrPattern::from_entries(7, 7, [(0, 4), (4, 2), (1, 5), (5, 6), (3, 3)]);
        let comps = cuthill_mckee_components(&p);
        assert_eq!(comps.len(), 3);
        // Each path is walked from an end node.
        assert_eq!(comps[0].len(), 3);
        assert_ne!(comps[0][0], 4);
        assert_eq!(comps[2], vec![3]);
        let perm = rcm(&p);
        assert!(is_permutation(&perm));
        assert_eq!(max_half_bandwidth(&p.permuted(&perm).symmetrized()), 1);
    }

    #[test]
    fn start_node_is_pseudo_peripheral() {
        // A star with one long arm: the far end of the arm is peripheral.
        let mut e = vec![(0, 1), (0, 2), (0, 3), (0, 4)];
        e.extend([(4, 5), (5, 6), (6, 7)]);
        let p = CsrPattern::from_entries(8, 8, e);
        let comps = cuthill_mckee_components(&p);
        let root = comps[0][0];
        assert!([1, 2, 3, 7].contains(&root), "root {root} is not an end of a longest path");
    }
}
