//! Connectivity-constrained Ward agglomerative clustering, written to reproduce
//! scikit-learn's `AgglomerativeClustering(linkage="ward", connectivity=A)` merge for merge
//! (`sklearn.cluster._agglomerative.ward_tree`). No Rust crate offers the connectivity
//! constraint, hence hand-written.
//!
//! What sklearn does, and what we copy exactly:
//! * a min-heap of (d, i, j) for every connected pair (initially i > j are leaves, a merged node
//!   gets the next id n + k and enters as i), compared as tuples: ties in d break on i, then j;
//! * d = n_i n_j / (n_i + n_j) * sum_f (m_i[f] - m_j[f])^2, with m the cluster means (sum of
//!   the rows over the count; `_hierarchical_fast.compute_ward_dist`), summed over the features
//!   in order, in f64, so ties and near-ties fall exactly as there;
//! * stale heap entries (a node already merged) are skipped when popped;
//! * merging stops when n_clusters clusters remain (sklearn, building the full tree and cutting
//!   it, gets the same partition: the cut undoes the last merges).
//!
//! Difference: for a graph with several components sklearn first adds edges between the
//! components (`_fix_connected_components`), so clusters may span components; we do not add
//! edges, so every cluster stays inside one component, and a mesh with more components than
//! n_clusters keeps one cluster per component (`n_clusters` is raised to the component count).

use std::cmp::{Ordering, Reverse};
use std::collections::BinaryHeap;

/// One candidate merge: the Ward cost of merging nodes `i` and `j`.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    cost: f64,
    i: u32,
    j: u32,
}

impl PartialEq for Candidate {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl Eq for Candidate {}
impl PartialOrd for Candidate {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Candidate {
    /// Python's tuple order on (cost, i, j). Costs are sums of squares (never NaN or -0.0
    /// for finite rows), so total_cmp agrees with Python's float comparison.
    fn cmp(&self, other: &Self) -> Ordering {
        self.cost
            .total_cmp(&other.cost)
            .then(self.i.cmp(&other.i))
            .then(self.j.cmp(&other.j))
    }
}

/// Cluster labels of the n rows of `rows` ([n, dim] row-major, finite), merging only clusters
/// adjacent in `neighbors` ([n][deg], symmetric), down to `n_clusters` clusters (or the number
/// of components, if larger). Labels are 0..M-1, numbered by each cluster's smallest row.
pub fn ward_labels(
    rows: &[f64],
    dim: usize,
    neighbors: &[Vec<u32>],
    n_clusters: usize,
) -> Vec<u32> {
    let n = neighbors.len();
    assert_eq!(rows.len(), n * dim, "ward_labels: rows must be [n, dim]");
    if n == 0 {
        return Vec::new();
    }
    let nodes = 2 * n;
    // means: [nodes, dim]; count: [nodes]. The mean of a merged node is computed once,
    // (sum_i + sum_j) / (n_i + n_j) as sklearn's moments_2 / moments_1 gives, bit for bit.
    let mut sums = vec![0.0f64; nodes * dim];
    let mut means = vec![0.0f64; nodes * dim];
    let mut count = vec![0.0f64; nodes];
    sums[..n * dim].copy_from_slice(rows);
    means[..n * dim].copy_from_slice(rows);
    count[..n].fill(1.0);

    let cost = |means: &[f64], count: &[f64], a: usize, b: usize| -> f64 {
        let scale = (count[a] * count[b]) / (count[a] + count[b]);
        let (ma, mb) = (
            &means[a * dim..(a + 1) * dim],
            &means[b * dim..(b + 1) * dim],
        );
        let mut pa = 0.0;
        for f in 0..dim {
            let d = ma[f] - mb[f];
            pa += d * d;
        }
        pa * scale
    };

    // adjacency among the live nodes
    let mut adj: Vec<Vec<u32>> = Vec::with_capacity(nodes);
    adj.extend(neighbors.iter().map(|l| {
        let mut l: Vec<u32> = l.clone();
        l.sort_unstable();
        l.dedup();
        l
    }));
    adj.resize(nodes, Vec::new());

    let mut heap = BinaryHeap::with_capacity(n * 4);
    for (i, list) in neighbors.iter().enumerate() {
        for &j in list {
            if (j as usize) < i {
                heap.push(Reverse(Candidate {
                    cost: cost(&means, &count, i, j as usize),
                    i: i as u32,
                    j,
                }));
            }
        }
    }

    let mut parent: Vec<u32> = (0..nodes as u32).collect();
    let mut live = vec![true; nodes];
    live[n..].fill(false);
    let mut stamp = vec![u32::MAX; nodes];
    let mut clusters = n;
    let mut next = n;
    while clusters > n_clusters {
        let Some(Reverse(c)) = heap.pop() else {
            break; // every component is down to one cluster
        };
        let (i, j) = (c.i as usize, c.j as usize);
        if !(live[i] && live[j]) {
            continue;
        }
        let k = next;
        next += 1;
        clusters -= 1;
        live[i] = false;
        live[j] = false;
        live[k] = true;
        parent[i] = k as u32;
        parent[j] = k as u32;
        count[k] = count[i] + count[j];
        for f in 0..dim {
            let s = sums[i * dim + f] + sums[j * dim + f];
            sums[k * dim + f] = s;
            means[k * dim + f] = s / count[k];
        }
        // neighbours of k = live neighbours of i or j; each of them now sees k instead
        stamp[i] = k as u32;
        stamp[j] = k as u32;
        let mut merged = Vec::with_capacity(adj[i].len() + adj[j].len());
        for src in [i, j] {
            for &x in &adj[src] {
                if stamp[x as usize] != k as u32 {
                    stamp[x as usize] = k as u32;
                    merged.push(x);
                }
            }
        }
        adj[i] = Vec::new();
        adj[j] = Vec::new();
        for &x in &merged {
            let list = &mut adj[x as usize];
            list.retain(|&y| y as usize != i && y as usize != j);
            list.push(k as u32);
            heap.push(Reverse(Candidate {
                cost: cost(&means, &count, k, x as usize),
                i: k as u32,
                j: x,
            }));
        }
        adj[k] = merged;
    }

    // root of every leaf, then ids by smallest leaf (leaves are visited in ascending order)
    let mut label_of_root = vec![u32::MAX; nodes];
    let mut labels = Vec::with_capacity(n);
    let mut next_label = 0u32;
    for leaf in 0..n {
        let mut r = leaf;
        while parent[r] as usize != r {
            r = parent[r] as usize;
        }
        if label_of_root[r] == u32::MAX {
            label_of_root[r] = next_label;
            next_label += 1;
        }
        labels.push(label_of_root[r]);
    }
    labels
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chain_merges_closest_adjacent_pairs() {
        // 0 - 1 - 2 - 3 on a line; rows 0, 1, 10, 11: two clusters {0,1}, {2,3}
        let rows = [0.0, 1.0, 10.0, 11.0];
        let nb = vec![vec![1], vec![0, 2], vec![1, 3], vec![2]];
        assert_eq!(ward_labels(&rows, 1, &nb, 2), vec![0, 0, 1, 1]);
        // connectivity forbids merging 0 with 2 even though their rows are equal
        let rows = [0.0, 5.0, 0.0];
        let nb = vec![vec![1], vec![0, 2], vec![1]];
        let l = ward_labels(&rows, 1, &nb, 2);
        assert_eq!(l.iter().filter(|&&x| x == l[1]).count(), 2);
    }

    #[test]
    fn components_are_never_merged() {
        let rows = [0.0, 0.0, 0.0, 0.0];
        let nb = vec![vec![1], vec![0], vec![3], vec![2]];
        assert_eq!(ward_labels(&rows, 1, &nb, 1), vec![0, 0, 1, 1]);
    }
}
