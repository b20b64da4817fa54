//! `--cut W`: each face's label read off as the minimum of a Potts energy over the dual graph
//! instead of face by face, so that part boundaries are short and lie where cutting is cheap
//! (along creases, with `--smooth-crease`):
//!
//!   E(l) = sum_i a_i (-ln p_i(l_i)) + W sum_{i~j, l_i != l_j} e_ij c_ij
//!
//! a_i: face area over the mesh's mean face area; e_ij: the length of the edge faces i and j
//! share over the mesh's mean shared-edge length; c_ij: the crease factor of [`crate::smooth`]
//! (1 without `--smooth-crease`; with `--cut-convex F` a convex fold's angle counts F times, so
//! cutting along a convex fold costs more than along a concave one, [`Fold`]). Minimised by
//! alpha-expansion (Boykov, Veksler and Zabih 2001), each move an s-t minimum cut
//! ([`MaxFlow`]); the result is within a factor 2 of the optimum for a Potts term and never
//! worse than the face-by-face labels it starts from.

use crate::bundle::Bundle;

/// The most expansion sweeps over the classes (each sweep that lowers the energy is followed by
/// another; in practice 2-4 reach a sweep that changes nothing).
const MAX_SWEEPS: usize = 8;

/// How a fold between two faces lowers the cost of a boundary there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fold {
    /// The crease scale S of `--smooth-crease` (`None`: folds cost as flat edges).
    pub crease: Option<f64>,
    /// What a convex fold's 1 - cos(angle) is multiplied by (1: as a concave one's).
    pub convex: f64,
}

impl Fold {
    /// c_ij of faces i and j: exp(-eta (1 - n_i . n_j) / S), eta `convex` where the fold is
    /// convex ((c_i - c_j) . (n_i - n_j) > 0: the normals part as the faces do), else 1.
    fn factor(&self, bundle: &Bundle, i: usize, j: usize) -> f64 {
        let Some(s) = self.crease else {
            return 1.0;
        };
        let cos = bundle.normal_cos(i, j);
        let eta = if self.convex != 1.0 && is_convex(bundle, i, j) {
            self.convex
        } else {
            1.0
        };
        (-eta * (1.0 - cos as f64) / s).exp()
    }
}

/// Whether the fold between faces i and j bulges out: their centroids part along the
/// difference of their normals (outward normals, as prep computes them from the winding).
fn is_convex(bundle: &Bundle, i: usize, j: usize) -> bool {
    let (ci, cj) = (bundle.centroid(i), bundle.centroid(j));
    let (ni, nj) = (bundle.normal(i), bundle.normal(j));
    (0..3)
        .map(|a| (ci[a] - cj[a]) * (ni[a] - nj[a]) as f64)
        .sum::<f64>()
        > 0.0
}

/// Labels of the real faces of `bundle` minimising the energy above; probs: [rows >= faces][C].
pub fn cut_labels(probs: &[Vec<f32>], bundle: &Bundle, weight: f64, fold: Fold) -> Vec<u32> {
    let f = bundle.num_faces().min(probs.len());
    let classes = probs.first().map_or(0, Vec::len);
    let mut labels: Vec<u32> = probs[..f].iter().map(|p| crate::data::argmax(p)).collect();
    if f == 0 || classes < 2 {
        return labels;
    }
    let unary = unary_costs(&probs[..f], &bundle.area[..f]);
    let pairs = pair_weights(bundle, f, weight, fold);
    let mut energy = total_energy(&unary, &pairs, &labels, classes);
    for _ in 0..MAX_SWEEPS {
        let mut improved = false;
        for alpha in 0..classes as u32 {
            let moved = expand(&unary, &pairs, &labels, alpha, classes);
            let e = total_energy(&unary, &pairs, &moved, classes);
            // A relative margin: f64 flow sums may round a tie either way.
            if e < energy - 1e-9 * energy.abs().max(1.0) {
                (labels, energy, improved) = (moved, e, true);
            }
        }
        if !improved {
            break;
        }
    }
    labels
}

/// unary: [faces * C] a_i (-ln p_i(c)), a_i the face's area over the mean area.
fn unary_costs(probs: &[Vec<f32>], area: &[f32]) -> Vec<f64> {
    let mean = area.iter().map(|&a| a as f64).sum::<f64>() / area.len() as f64;
    let scale = |a: f32| if mean > 0.0 { a as f64 / mean } else { 1.0 };
    probs
        .iter()
        .zip(area)
        .flat_map(|(p, &a)| {
            let s = scale(a);
            p.iter().map(move |&q| -s * (q as f64).max(1e-12).ln())
        })
        .collect()
}

/// (i, j, w) for every dual-graph edge once (i < j), w = weight * e_ij * c_ij.
fn pair_weights(bundle: &Bundle, f: usize, weight: f64, fold: Fold) -> Vec<(usize, usize, f64)> {
    let mut pairs: Vec<(usize, usize, f64)> = Vec::new();
    for i in 0..f {
        for &j in &bundle.neighbors[i * bundle.k..(i + 1) * bundle.k] {
            let Some(j) = usize::try_from(j).ok().filter(|&j| j > i && j < f) else {
                continue;
            };
            let c = fold.factor(bundle, i, j);
            pairs.push((i, j, shared_edge_length(bundle, i, j) * c));
        }
    }
    let lengths: Vec<f64> = pairs.iter().map(|p| p.2).filter(|&w| w > 0.0).collect();
    let mean = lengths.iter().sum::<f64>() / lengths.len().max(1) as f64;
    for p in &mut pairs {
        p.2 = if mean > 0.0 && p.2.is_finite() {
            weight * p.2 / mean
        } else {
            0.0
        };
    }
    pairs
}

/// The length of the edge faces i and j share (0 if the face table gives them none).
fn shared_edge_length(bundle: &Bundle, i: usize, j: usize) -> f64 {
    let corners = |t: usize| &bundle.faces[3 * t..3 * t + 3];
    let shared: Vec<i64> = corners(i)
        .iter()
        .copied()
        .filter(|v| corners(j).contains(v))
        .collect();
    let point = |v: i64| -> Option<[f64; 3]> {
        let v = usize::try_from(v).ok()?;
        let p = bundle.vertices.get(3 * v..3 * v + 3)?;
        Some([p[0] as f64, p[1] as f64, p[2] as f64])
    };
    match shared[..] {
        [a, b] => match (point(a), point(b)) {
            (Some(p), Some(q)) => p
                .iter()
                .zip(&q)
                .map(|(x, y)| (x - y) * (x - y))
                .sum::<f64>()
                .sqrt(),
            _ => 0.0,
        },
        _ => 0.0,
    }
}

fn total_energy(
    unary: &[f64],
    pairs: &[(usize, usize, f64)],
    labels: &[u32],
    classes: usize,
) -> f64 {
    let data: f64 = labels
        .iter()
        .enumerate()
        .map(|(i, &l)| unary[i * classes + l as usize])
        .sum();
    let smooth: f64 = pairs
        .iter()
        .filter(|p| labels[p.0] != labels[p.1])
        .map(|p| p.2)
        .sum();
    data + smooth
}

/// One alpha-expansion move: every face keeps its label or takes `alpha`, whichever the
/// minimum s-t cut says (source side: keep, sink side: alpha). Graph of Kolmogorov and Zabih
/// (2004) for V(0,0) = A, V(0,1) = B, V(1,0) = C, V(1,1) = D (0: keep, 1: alpha).
fn expand(
    unary: &[f64],
    pairs: &[(usize, usize, f64)],
    labels: &[u32],
    alpha: u32,
    classes: usize,
) -> Vec<u32> {
    let f = labels.len();
    let (source, sink) = (f, f + 1);
    // Cost of x_i = 1 less cost of x_i = 0, gathered before the terminal edges are set.
    let mut lean: Vec<f64> = (0..f)
        .map(|i| unary[i * classes + alpha as usize] - unary[i * classes + labels[i] as usize])
        .collect();
    let mut flow = MaxFlow::new(f + 2);
    for &(i, j, w) in pairs {
        let potts = |a: u32, b: u32| if a == b { 0.0 } else { w };
        let (li, lj) = (labels[i], labels[j]);
        let (a, b, c, d) = (potts(li, lj), potts(li, alpha), potts(alpha, lj), 0.0);
        // A + (C - A) x_i + (D - C) x_j + (B + C - A - D) (1 - x_i) x_j
        lean[i] += c - a;
        lean[j] += d - c;
        flow.add_edge(i, j, b + c - a - d);
    }
    for (i, &k) in lean.iter().enumerate() {
        if k > 0.0 {
            flow.add_edge(source, i, k); // cut (paid) when i takes alpha
        } else if k < 0.0 {
            flow.add_edge(i, sink, -k); // paid when i keeps its label
        }
    }
    let keep = flow.source_side(source, sink);
    (0..f)
        .map(|i| if keep[i] { labels[i] } else { alpha })
        .collect()
}

/// Dinic's maximum flow on f64 capacities. Written by hand: the flow crate in reach
/// (pathfinding's Edmonds-Karp) takes integer capacities only and searches one augmenting
/// path per breadth-first pass; this graph has a few thousand nodes, cut 10-40 times a mesh.
struct MaxFlow {
    /// Per node: indices into `edges` of its outgoing arcs (each edge's reverse follows it).
    out: Vec<Vec<usize>>,
    /// (head, residual capacity)
    edges: Vec<(usize, f64)>,
}

impl MaxFlow {
    fn new(nodes: usize) -> Self {
        Self {
            out: vec![Vec::new(); nodes],
            edges: Vec::new(),
        }
    }

    fn add_edge(&mut self, from: usize, to: usize, capacity: f64) {
        if capacity.is_nan() || capacity <= 0.0 {
            return;
        }
        self.out[from].push(self.edges.len());
        self.edges.push((to, capacity));
        self.out[to].push(self.edges.len());
        self.edges.push((from, 0.0));
    }

    /// Saturate the network, then: per node, whether it is on the source side of a minimum cut.
    fn source_side(&mut self, source: usize, sink: usize) -> Vec<bool> {
        let n = self.out.len();
        loop {
            let level = self.levels(source);
            if level[sink] == usize::MAX {
                return level.iter().map(|&l| l != usize::MAX).collect();
            }
            let mut next = vec![0usize; n];
            while self.push(source, sink, f64::INFINITY, &level, &mut next) > 0.0 {}
        }
    }

    /// Breadth-first distances from `source` over arcs with residual capacity (MAX: unreached).
    fn levels(&self, source: usize) -> Vec<usize> {
        let mut level = vec![usize::MAX; self.out.len()];
        let mut queue = std::collections::VecDeque::from([source]);
        level[source] = 0;
        while let Some(u) = queue.pop_front() {
            for &e in &self.out[u] {
                let (v, cap) = self.edges[e];
                if cap > 1e-12 && level[v] == usize::MAX {
                    level[v] = level[u] + 1;
                    queue.push_back(v);
                }
            }
        }
        level
    }

    /// One augmenting path along the level graph (iterative, so a long path cannot overflow
    /// the stack); returns the flow it carried (0: none left in this phase).
    fn push(
        &mut self,
        source: usize,
        sink: usize,
        limit: f64,
        level: &[usize],
        next: &mut [usize],
    ) -> f64 {
        let mut path: Vec<usize> = Vec::new(); // edge indices from source
        let mut u = source;
        loop {
            if u == sink {
                let carried = path.iter().fold(limit, |m, &e| m.min(self.edges[e].1));
                for &e in &path {
                    self.edges[e].1 -= carried;
                    self.edges[e ^ 1].1 += carried;
                }
                return carried;
            }
            let mut advanced = false;
            while next[u] < self.out[u].len() {
                let e = self.out[u][next[u]];
                let (v, cap) = self.edges[e];
                if cap > 1e-12 && level[v] == level[u] + 1 {
                    path.push(e);
                    u = v;
                    advanced = true;
                    break;
                }
                next[u] += 1;
            }
            if !advanced {
                // A dead end: retreat one arc and skip it from now on.
                let Some(e) = path.pop() else { return 0.0 };
                u = self.edges[e ^ 1].0;
                next[u] += 1;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every cut of a small graph by brute force: the minimum cut value.
    fn brute_min_cut(n: usize, edges: &[(usize, usize, f64)], s: usize, t: usize) -> f64 {
        let mut best = f64::INFINITY;
        for mask in 0u32..(1 << n) {
            let side = |v: usize| mask >> v & 1 == 1; // true: source side
            if !side(s) || side(t) {
                continue;
            }
            let cut: f64 = edges
                .iter()
                .filter(|e| side(e.0) && !side(e.1))
                .map(|e| e.2)
                .sum();
            best = best.min(cut);
        }
        best
    }

    #[test]
    fn max_flow_finds_the_minimum_cut_of_random_graphs() {
        let mut state = 12345u64;
        let mut rand = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 33) as f64 / (1u64 << 31) as f64
        };
        for _ in 0..50 {
            let n = 7;
            let mut edges = Vec::new();
            for u in 0..n {
                for v in 0..n {
                    if u != v && rand() < 0.4 {
                        edges.push((u, v, (rand() * 10.0).floor() + 1.0));
                    }
                }
            }
            let mut flow = MaxFlow::new(n);
            for &(u, v, c) in &edges {
                flow.add_edge(u, v, c);
            }
            let side = flow.source_side(0, n - 1);
            assert!(side[0] && !side[n - 1]);
            let cut: f64 = edges
                .iter()
                .filter(|e| side[e.0] && !side[e.1])
                .map(|e| e.2)
                .sum();
            let best = brute_min_cut(n, &edges, 0, n - 1);
            assert!(
                (cut - best).abs() < 1e-9,
                "cut {cut}, minimum {best}, edges {edges:?}"
            );
        }
    }

    /// The strip of [`crate::smooth`]'s tests (faces 0-1-2-3 in a row, unit areas) with a face
    /// table: a triangle strip over vertices 0..4 (y = 0) and 5..9 (y = 1), so faces 0 and 1
    /// share the edge 1-5, 1 and 2 the edge 1-6, 2 and 3 the edge 2-6.
    fn strip() -> Bundle {
        let mut b = crate::smooth::tests::strip();
        b.vertices = (0..10)
            .flat_map(|v| [(v % 5) as f32, (v / 5) as f32, 0.0])
            .collect();
        b.faces = vec![0, 1, 5, 1, 6, 5, 1, 2, 6, 2, 7, 6];
        b
    }

    fn rows(r: [[f32; 2]; 4]) -> Vec<Vec<f32>> {
        r.iter().map(|row| row.to_vec()).collect()
    }

    /// No crease factor: every boundary costs its length.
    const FLAT: Fold = Fold {
        crease: None,
        convex: 1.0,
    };

    /// Two faces meeting at the edge x = 0, y in [0, 1]: face 0 flat at z = 0 (x <= 0), face 1
    /// rising to z = `rise` at x = 1 (a valley for rise > 0, a ridge for rise < 0).
    fn hinge(rise: f32) -> Bundle {
        let mut b = crate::bundle::tests::strip_bundle();
        let d = 12;
        b.n = 2;
        b.k = 3;
        b.meta.num_faces = 2;
        b.meta.eigenvectors = 0;
        b.features = vec![0.0; 2 * d];
        let corners = [
            [[-1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            [[0.0, 0.0, 0.0], [1.0, 0.0, rise], [0.0, 1.0, 0.0]],
        ];
        let len = (1.0 + rise * rise).sqrt();
        let normals = [[0.0, 0.0, 1.0], [-rise / len, 0.0, 1.0 / len]];
        for i in 0..2 {
            let row = &mut b.features[i * d..(i + 1) * d];
            row[..9].copy_from_slice(corners[i].as_flattened());
            row[9..12].copy_from_slice(&normals[i]);
        }
        b.neighbors = vec![1, -1, -1, 0, -1, -1];
        b.area = vec![1.0; 2];
        b
    }

    #[test]
    fn a_ridge_is_convex_and_a_valley_is_not() {
        assert!(is_convex(&hinge(-1.0), 0, 1) && is_convex(&hinge(-1.0), 1, 0));
        assert!(!is_convex(&hinge(1.0), 0, 1) && !is_convex(&hinge(1.0), 1, 0));
        let fold = |convex| Fold {
            crease: Some(0.3),
            convex,
        };
        // 90 degrees: 1 - cos = 1 - 1/sqrt(2).
        let folded = (-(1.0 - 0.5f64.sqrt()) / 0.3).exp();
        for (rise, convex, want) in [
            (1.0, 1.0, folded),
            (-1.0, 1.0, folded),
            (1.0, 0.0, folded),
            (-1.0, 0.0, 1.0),
            (-1.0, 0.5, folded.sqrt()),
        ] {
            let got = fold(convex).factor(&hinge(rise), 0, 1);
            assert!(
                (got - want).abs() < 1e-6,
                "rise {rise} convex {convex}: {got}"
            );
        }
        assert_eq!(FLAT.factor(&hinge(1.0), 0, 1), 1.0);
    }

    /// Prep's normals point out of a cube wound counter-clockwise seen from outside, so every
    /// fold across its edges reads as convex (and as concave with the winding reversed).
    #[test]
    fn every_fold_of_a_prepared_cube_is_convex() {
        let corner = |i: u32| [0, 1, 2].map(|b| ((i >> b) & 1) as f64 - 0.5);
        let quads = [
            [0, 4, 6, 2],
            [1, 3, 7, 5],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 2, 3, 1],
            [4, 5, 7, 6],
        ];
        for outward in [true, false] {
            let faces = quads
                .iter()
                .map(|q| {
                    if outward {
                        q.to_vec()
                    } else {
                        q.iter().rev().copied().collect()
                    }
                })
                .collect();
            let cube = crate::mesh::InputMesh {
                vertices: (0..8).map(corner).collect(),
                faces,
            };
            let path = std::path::Path::new("cube.obj");
            let settings = crate::prep::PrepSettings::default();
            let prepared =
                crate::prep::prepare_mesh(cube, None, &settings, path, "cube.obj", "test").unwrap();
            let b = &prepared.bundle;
            let mut folds = 0;
            for i in 0..b.num_faces() {
                for &j in &b.neighbors[i * b.k..(i + 1) * b.k] {
                    let Ok(j) = usize::try_from(j) else { continue };
                    if b.normal_cos(i, j) < 0.5 {
                        assert_eq!(is_convex(b, i, j), outward, "faces {i}, {j}");
                        folds += 1;
                    }
                }
            }
            assert_eq!(folds, 24, "12 faces, 2 folded neighbours each");
        }
    }

    #[test]
    fn a_weak_lone_face_joins_its_neighbours_and_a_sure_one_stays() {
        let b = strip();
        let weak = rows([[0.9, 0.1], [0.45, 0.55], [0.9, 0.1], [0.9, 0.1]]);
        assert_eq!(cut_labels(&weak, &b, 0.0, FLAT), vec![0, 1, 0, 0]);
        assert_eq!(cut_labels(&weak, &b, 1.0, FLAT), vec![0, 0, 0, 0]);
        let sure = rows([[0.9, 0.1], [0.001, 0.999], [0.9, 0.1], [0.9, 0.1]]);
        assert_eq!(cut_labels(&sure, &b, 1.0, FLAT), vec![0, 1, 0, 0]);
    }

    /// On a prepared mesh every dual-graph pair shares an edge of the bundle's face table (so
    /// the boundary term measures real lengths), and the cut labels every real face.
    #[test]
    fn every_neighbour_pair_of_a_prepared_mesh_shares_an_edge() {
        let file = "coseg_vases/test/0022.obj";
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("fixtures/meshcnn")
            .join(file);
        let input = crate::mesh::load(&path).unwrap();
        let settings = crate::prep::PrepSettings::default();
        let prepared =
            crate::prep::prepare_mesh(input, None, &settings, &path, file, "test").unwrap();
        let b = &prepared.bundle;
        let pairs = pair_weights(b, b.num_faces(), 1.0, FLAT);
        assert!(pairs.len() >= b.num_faces(), "{} pairs", pairs.len());
        assert!(
            pairs.iter().all(|p| p.2 > 0.0),
            "a pair without a shared edge"
        );
        let probs: Vec<Vec<f32>> = (0..b.n)
            .map(|i| vec![0.3 + 0.4 * (i % 2) as f32, 0.7 - 0.4 * (i % 2) as f32])
            .collect();
        assert_eq!(cut_labels(&probs, b, 1.0, FLAT).len(), b.num_faces());
    }

    #[test]
    fn the_result_minimises_the_energy_over_every_labelling() {
        let b = strip();
        let p = rows([[0.6, 0.4], [0.3, 0.7], [0.55, 0.45], [0.2, 0.8]]);
        let classes = 2;
        let unary = unary_costs(&p, &b.area[..4]);
        for w in [0.1, 0.3, 0.5, 1.0, 3.0] {
            let pairs = pair_weights(&b, 4, w, FLAT);
            assert_eq!(pairs.len(), 3, "{pairs:?}");
            let got = total_energy(&unary, &pairs, &cut_labels(&p, &b, w, FLAT), classes);
            let best = (0u32..16)
                .map(|m| (0..4).map(|i| m >> i & 1).collect::<Vec<u32>>())
                .map(|l| total_energy(&unary, &pairs, &l, classes))
                .fold(f64::INFINITY, f64::min);
            // Two classes: an expansion move is an exact binary minimisation.
            assert!((got - best).abs() < 1e-9, "w {w}: {got} against {best}");
        }
    }
}
