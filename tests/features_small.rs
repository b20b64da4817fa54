//! met::features::compute on hand-built meshes: the edge cases of the dual graph, the
//! Laplacian (components, isolated faces, tiny graphs) and the cluster count.

use met::features::{self, FeatureSettings};
use met::mesh::Mesh;

fn mesh(vertices: &[[f64; 3]], faces: &[[u32; 3]]) -> Mesh {
    Mesh {
        vertices: vertices.to_vec(),
        faces: faces.to_vec(),
    }
}

/// Cube: 8 vertices, 12 triangles, closed and manifold.
fn cube() -> Mesh {
    let v: Vec<[f64; 3]> = (0..8)
        .map(|i| [(i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64])
        .collect();
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let faces: Vec<[u32; 3]> = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    mesh(&v, &faces)
}

/// Checks shared by every case: shapes, finiteness, canonical cluster numbering.
fn check(m: &Mesh, s: &FeatureSettings) -> features::Features {
    let f = features::compute(m, s).unwrap();
    let n = m.faces.len();
    let width = 12 + s.eigenvectors;
    assert_eq!(f.features.len(), n * width);
    assert!(
        f.features.iter().all(|x| x.is_finite()),
        "NaN/inf in features"
    );
    assert!(f.area.iter().all(|x| x.is_finite()));
    assert!(f.eigenvalues.iter().all(|x| x.is_finite() && *x > 1e-12));
    assert!(f
        .vertices
        .iter()
        .flatten()
        .all(|x| (-1.0..=1.0).contains(x)));
    assert_eq!(f.cluster.len(), n);
    // ids 0..M-1, first seen in face order
    let mut next = 0;
    for &c in &f.cluster {
        assert!(
            c <= next,
            "cluster ids not numbered by smallest face: {:?}",
            f.cluster
        );
        if c == next {
            next += 1;
        }
    }
    assert_eq!(next as usize, f.num_clusters);
    // each eigenvector column is unit (or zero padding) and its largest entry is positive
    for j in 0..s.eigenvectors {
        let col: Vec<f64> = (0..n)
            .map(|i| f.features[i * width + 12 + j] as f64)
            .collect();
        let norm = col.iter().map(|x| x * x).sum::<f64>().sqrt();
        if j < f.eigenvalues.len() {
            assert!((norm - 1.0).abs() < 1e-5, "column {j} norm {norm}");
            // largest-magnitude entry positive; on a symmetric graph the extreme entries tie
            // up to rounding, so a positive entry within 1e-6 of the largest magnitude counts
            let max_abs = col.iter().fold(0.0f64, |a, b| a.max(b.abs()));
            let max_pos = col.iter().copied().fold(f64::MIN, f64::max);
            assert!(max_pos >= max_abs - 1e-6, "column {j} not sign-canonical");
        } else {
            assert_eq!(norm, 0.0, "padding column {j} not zero");
        }
    }
    f
}

#[test]
fn single_triangle() {
    let m = mesh(
        &[[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        &[[0, 1, 2]],
    );
    let f = check(&m, &FeatureSettings::default());
    assert_eq!(f.neighbors, vec![Vec::<u32>::new()]);
    assert!(
        f.eigenvalues.is_empty(),
        "a single face has only the trivial eigenvalue"
    );
    assert_eq!(f.num_clusters, 1);
    assert_eq!(&f.features[9..12], &[0.0, 0.0, 1.0]);
    // standardised: x in [-1, 1], scale 1 -> area 1/2 * 2 * 1 = 1 in original units / 1^2
    assert!((f.area[0] - 1.0).abs() < 1e-12, "{}", f.area[0]);
}

#[test]
fn strip_has_path_spectrum() {
    // 6 faces in a strip: the dual graph is a path of 6 nodes
    let v: Vec<[f64; 3]> = (0..8)
        .map(|i| [(i / 2) as f64, (i % 2) as f64, 0.0])
        .collect();
    let faces: Vec<[u32; 3]> = (0..6u32)
        .map(|i| {
            if i % 2 == 0 {
                [i, i + 1, i + 2]
            } else {
                [i + 1, i, i + 2]
            }
        })
        .collect();
    let m = mesh(&v, &faces);
    let f = check(
        &m,
        &FeatureSettings {
            eigenvectors: 16,
            lambda: 8.0,
            hks: 0,
            hks_basis: 0,
            sdf: 0,
            standardise: Default::default(),
        },
    );
    let want: Vec<Vec<u32>> = vec![
        vec![1],
        vec![0, 2],
        vec![1, 3],
        vec![2, 4],
        vec![3, 5],
        vec![4],
    ];
    assert_eq!(f.neighbors, want);
    // 5 non-trivial eigenvalues; the rest of the 16 columns are zero padding.
    // Normalised Laplacian of a path P_n: 1 - cos(pi k / (n - 1)), k = 0..n-1.
    assert_eq!(f.eigenvalues.len(), 5);
    for (k, &l) in f.eigenvalues.iter().enumerate() {
        let want = 1.0 - (std::f64::consts::PI * (k + 1) as f64 / 5.0).cos();
        assert!((l - want).abs() < 1e-10, "eigenvalue {k}: {l} vs {want}");
    }
    // V = 8, lambda = 8 -> M = 1
    assert_eq!(f.num_clusters, 1);
    let f = check(
        &m,
        &FeatureSettings {
            eigenvectors: 2,
            lambda: 2.0,
            hks: 0,
            hks_basis: 0,
            sdf: 0,
            standardise: Default::default(),
        },
    );
    assert_eq!(f.num_clusters, 4);
    // connectivity: every cluster is a contiguous run of the path
    for w in f.cluster.windows(2) {
        assert!(w[1] == w[0] || w[1] == w[0] + 1, "{:?}", f.cluster);
    }
}

#[test]
fn cube_is_one_component_of_degree_three() {
    let m = cube();
    let f = check(
        &m,
        &FeatureSettings {
            eigenvectors: 4,
            lambda: 2.0,
            hks: 0,
            hks_basis: 0,
            sdf: 0,
            standardise: Default::default(),
        },
    );
    assert_eq!(f.num_components, 1);
    assert!(f.neighbors.iter().all(|n| n.len() == 3));
    // symmetric adjacency
    for (i, n) in f.neighbors.iter().enumerate() {
        for &j in n {
            assert!(f.neighbors[j as usize].contains(&(i as u32)));
        }
    }
    assert_eq!(f.eigenvalues.len(), 4);
    assert_eq!(f.num_clusters, 4);
    // outward normals of the first quad (z = 0 plane, wound 0,2,3): (0, 0, -1)
    assert_eq!(&f.features[9..12], &[0.0, 0.0, -1.0]);
}

#[test]
fn two_disjoint_triangles_skip_two_zero_eigenvalues() {
    let m = mesh(
        &[
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [5.0, 0.0, 0.0],
            [6.0, 0.0, 0.0],
            [5.0, 1.0, 0.0],
        ],
        &[[0, 1, 2], [3, 4, 5]],
    );
    let f = check(&m, &FeatureSettings::default());
    assert_eq!(f.num_components, 2);
    assert!(f.eigenvalues.is_empty());
    // M = round(6 / 8) = 1 < 2 components: one cluster per component
    assert_eq!(f.num_clusters, 2);
    assert_eq!(f.cluster, vec![0, 1]);
}

#[test]
fn non_manifold_fan_is_a_triangle_of_faces() {
    // three faces on edge (0, 1)
    let m = mesh(
        &[
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.5, 1.0, 0.0],
            [0.5, -1.0, 0.0],
            [0.5, 0.0, 1.0],
        ],
        &[[0, 1, 2], [1, 0, 3], [0, 1, 4]],
    );
    let f = check(&m, &FeatureSettings::default());
    assert_eq!(f.neighbors, vec![vec![1, 2], vec![0, 2], vec![0, 1]]);
    // normalised Laplacian of K3: eigenvalues 0, 3/2, 3/2
    assert_eq!(f.eigenvalues.len(), 2);
    assert!(
        f.eigenvalues.iter().all(|l| (l - 1.5).abs() < 1e-12),
        "{:?}",
        f.eigenvalues
    );
}

#[test]
fn isolated_face_beside_a_large_grid_uses_the_sparse_path() {
    // 20 x 20 grid of quads (800 faces) plus one isolated face: above the dense threshold,
    // two components, one of them a single face of degree 0.
    let n = 20u32;
    let mut v = Vec::new();
    for y in 0..=n {
        for x in 0..=n {
            v.push([x as f64, y as f64, ((x * y) % 3) as f64 * 0.1]);
        }
    }
    let id = |x: u32, y: u32| y * (n + 1) + x;
    let mut faces = Vec::new();
    for y in 0..n {
        for x in 0..n {
            faces.push([id(x, y), id(x + 1, y), id(x + 1, y + 1)]);
            faces.push([id(x, y), id(x + 1, y + 1), id(x, y + 1)]);
        }
    }
    let base = v.len() as u32;
    v.extend([[30.0, 0.0, 0.0], [31.0, 0.0, 0.0], [30.0, 1.0, 0.0]]);
    faces.push([base, base + 1, base + 2]);
    let m = mesh(&v, &faces);
    let f = check(&m, &FeatureSettings::default());
    assert_eq!(f.num_components, 2);
    assert!(f.neighbors.last().unwrap().is_empty());
    assert_eq!(f.eigenvalues.len(), 16);
    // the isolated face takes no eigenvector: its entries are all zero
    let width = 28;
    let last = &f.features[(faces.len() - 1) * width + 12..];
    assert!(last.iter().all(|&x| x.abs() < 1e-6), "{last:?}");
    // its own cluster
    let c = *f.cluster.last().unwrap();
    assert_eq!(f.cluster.iter().filter(|&&x| x == c).count(), 1);

    // and the sparse solver agrees with the dense one on this graph
    let graph = features::dual_graph::DualGraph::new(&m.faces, m.vertices.len()).unwrap();
    let lap = features::laplacian::Laplacian::new(&graph);
    let s = features::eigen::smallest_nontrivial(&lap, 16).unwrap();
    assert_eq!(s.solver, features::eigen::Solver::Sparse { block: 1 });
    assert_eq!(s.values, f.eigenvalues);
    let dense = features::eigen::dense_smallest_nontrivial(&lap, 16).unwrap();
    assert_eq!(s.values.len(), dense.values.len());
    for (a, b) in s.values.iter().zip(&dense.values) {
        assert!((a - b).abs() < 1e-9, "sparse {a} vs dense {b}");
    }
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let s = FeatureSettings::default();
    let tri = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    assert!(features::compute(&mesh(&tri, &[]), &s).is_err());
    assert!(features::compute(&mesh(&tri, &[[0, 1, 3]]), &s).is_err());
    assert!(features::compute(&mesh(&[[1.0; 3]; 3], &[[0, 1, 2]]), &s).is_err());
    let nan = [[0.0, 0.0, 0.0], [f64::NAN, 0.0, 0.0], [0.0, 1.0, 0.0]];
    assert!(features::compute(&mesh(&nan, &[[0, 1, 2]]), &s).is_err());
    let bad_lambda = FeatureSettings {
        eigenvectors: 16,
        lambda: 0.0,
        hks: 0,
        hks_basis: 0,
        sdf: 0,
        standardise: Default::default(),
    };
    assert!(features::compute(&mesh(&tri, &[[0, 1, 2]]), &bad_lambda).is_err());
    // a degenerate (zero-area) face is not an error, and gives no NaN
    let line = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [2.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
    ];
    let f = check(&mesh(&line, &[[0, 1, 2], [0, 1, 3]]), &s);
    assert_eq!(&f.features[9..12], &[0.0, 0.0, 0.0]);
}

#[test]
fn cluster_count_rounds_half_to_even_and_clamps() {
    assert_eq!(features::cluster_count(494, 1000, 1, 8.0), 62);
    assert_eq!(features::cluster_count(502, 1000, 1, 8.0), 63);
    assert_eq!(features::cluster_count(100, 1000, 1, 8.0), 12); // 12.5 -> 12 (Python round)
    assert_eq!(features::cluster_count(108, 1000, 1, 8.0), 14); // 13.5 -> 14
    assert_eq!(features::cluster_count(3, 1, 1, 8.0), 1);
    assert_eq!(features::cluster_count(6, 2, 2, 8.0), 2);
    assert_eq!(features::cluster_count(800, 10, 1, 8.0), 10);
}

/// A torus grid: every face looks alike, so the Laplacian has many exactly repeated
/// eigenvalues (multiplicity 2 and 4). Single-vector Lanczos cannot see the second copy of an
/// eigenvalue; the inertia count must catch that and the block solver must agree with dense.
#[test]
fn repeated_eigenvalues_of_a_torus_match_the_dense_solver() {
    let (nu, nv) = (24u32, 14u32);
    let mut v = Vec::new();
    for j in 0..nv {
        for i in 0..nu {
            let (a, b) = (
                i as f64 / nu as f64 * std::f64::consts::TAU,
                j as f64 / nv as f64 * std::f64::consts::TAU,
            );
            v.push([
                (2.0 + b.cos()) * a.cos(),
                (2.0 + b.cos()) * a.sin(),
                b.sin(),
            ]);
        }
    }
    let id = |i: u32, j: u32| (j % nv) * nu + (i % nu);
    let mut faces = Vec::new();
    for j in 0..nv {
        for i in 0..nu {
            faces.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            faces.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    let m = mesh(&v, &faces);
    let graph = features::dual_graph::DualGraph::new(&m.faces, m.vertices.len()).unwrap();
    let lap = features::laplacian::Laplacian::new(&graph);
    let dense = features::eigen::dense_smallest_nontrivial(&lap, 16).unwrap();
    // the premise: repeated eigenvalues among the 16
    let repeated = dense
        .values
        .windows(2)
        .filter(|w| (w[1] - w[0]).abs() < 1e-9)
        .count();
    assert!(
        repeated >= 4,
        "torus spectrum not degenerate: {:?}",
        dense.values
    );
    let sparse = features::eigen::smallest_nontrivial(&lap, 16).unwrap();
    assert!(
        matches!(sparse.solver, features::eigen::Solver::Sparse { .. }),
        "{:?}",
        sparse.solver
    );
    assert_eq!(sparse.values.len(), 16);
    assert_eq!(sparse.values.len(), dense.values.len());
    for (a, b) in sparse.values.iter().zip(&dense.values) {
        assert!((a - b).abs() < 1e-9, "sparse {a} vs dense {b}");
    }
    // the inertia count the solver relies on agrees with the dense spectrum
    let all = features::eigen::dense_smallest_nontrivial(&lap, faces.len()).unwrap();
    let op = features::lanczos::ShiftInvert::new(&lap, -1e-3).unwrap();
    for tau in [0.01, 0.05, 0.2, 0.9, 1.3] {
        let want = 1 + all.values.iter().filter(|&&l| l < tau).count();
        assert_eq!(op.count_below(tau), Some(want), "eigenvalues below {tau}");
    }
    // and the block-4 path (taken when blocks of 1 miss a copy) finds the same values
    let mut op = op;
    let mut seed = 1u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    };
    let vecs = features::lanczos::largest(&mut op, 16, 4, &mut rnd).unwrap();
    let mut lx = vec![0.0; faces.len()];
    let mut got: Vec<f64> = vecs
        .iter()
        .map(|x| {
            lap.apply(x, &mut lx);
            x.iter().zip(&lx).map(|(a, b)| a * b).sum()
        })
        .collect();
    got.sort_by(f64::total_cmp);
    assert_eq!(got.len(), dense.values.len());
    for (a, b) in got.iter().zip(&dense.values) {
        assert!((a - b).abs() < 1e-9, "block 4: {a} vs dense {b}");
    }
    let f = check(&m, &FeatureSettings::default());
    assert_eq!(f.num_clusters, 42);
    eprintln!("torus solver: {:?}", sparse.solver);
}

/// A grid of `w` x `h` unit squares (two triangles each), flat in z = 0 or, with `bend`,
/// rolled up about the y axis into a half cylinder (the same faces and neighbours).
fn grid(w: u32, h: u32, bend: bool) -> Mesh {
    let mut v = Vec::new();
    for j in 0..=h {
        for i in 0..=w {
            let x = i as f64;
            v.push(if bend {
                let a = std::f64::consts::PI * x / w as f64;
                let r = w as f64 / std::f64::consts::PI;
                [r * a.cos(), j as f64, r * a.sin()]
            } else {
                [x, j as f64, 0.0]
            });
        }
    }
    let at = |i: u32, j: u32| j * (w + 1) + i;
    let mut faces = Vec::new();
    for j in 0..h {
        for i in 0..w {
            faces.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
            faces.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
        }
    }
    mesh(&v, &faces)
}

/// --hks H appends H columns after the eigenvectors and changes nothing before them (nor the
/// Ward clusters); they are positive with mean 1, and a bent copy of the mesh has the same.
#[test]
fn heat_kernel_signature_columns_follow_the_rows_and_ignore_bending() {
    let (e, h) = (6, 4);
    let plain = FeatureSettings {
        eigenvectors: e,
        lambda: 4.0,
        hks: 0,
        hks_basis: 0,
        sdf: 0,
        standardise: Default::default(),
    };
    let with = FeatureSettings { hks: h, ..plain };
    let flat = grid(8, 3, false);
    let a = features::compute(&flat, &plain).unwrap();
    let b = features::compute(&flat, &with).unwrap();
    let (wa, wb) = (12 + e, 12 + e + h);
    assert_eq!(features::feature_width(e, h, 0), wb);
    let f = flat.faces.len();
    assert_eq!(b.features.len(), f * wb);
    assert_eq!(a.cluster, b.cluster);
    for i in 0..f {
        assert_eq!(
            a.features[i * wa..(i + 1) * wa],
            b.features[i * wb..i * wb + wa]
        );
    }
    for j in 0..h {
        let col: Vec<f32> = (0..f).map(|i| b.features[i * wb + wa + j]).collect();
        assert!(col.iter().all(|&x| x > 0.0 && x.is_finite()), "{col:?}");
        let mean = col.iter().sum::<f32>() / f as f32;
        assert!((mean - 1.0).abs() < 1e-4, "column {j} mean {mean}");
        // Faces on the border of the grid (corners) differ from those inside.
        let (lo, hi) = col
            .iter()
            .fold((f32::MAX, 0f32), |(l, u), &x| (l.min(x), u.max(x)));
        assert!(hi - lo > 1e-3, "column {j} is constant");
    }
    // --hks-basis: a larger basis changes the signature only; the E-pair basis is the default.
    let same = FeatureSettings {
        hks_basis: e,
        ..with
    };
    assert_eq!(features::compute(&flat, &same).unwrap(), b);
    let finer = features::compute(
        &flat,
        &FeatureSettings {
            hks_basis: 20,
            ..with
        },
    )
    .unwrap();
    assert_eq!((finer.features.len(), &finer.cluster), (f * wb, &b.cluster));
    assert_eq!(finer.eigenvalues, b.eigenvalues);
    let sig = |x: &features::Features, i: usize| x.features[i * wb + wa..(i + 1) * wb].to_vec();
    for i in 0..f {
        assert_eq!(
            finer.features[i * wb..i * wb + wa],
            b.features[i * wb..i * wb + wa]
        );
    }
    assert!(
        (0..f).any(|i| sig(&finer, i) != sig(&b, i)),
        "20 pairs gave the 6-pair signature"
    );
    let bent = features::compute(&grid(8, 3, true), &with).unwrap();
    assert_ne!(
        bent.features[..9],
        b.features[..9],
        "the bend moved no vertex"
    );
    for i in 0..f {
        assert_eq!(
            bent.features[i * wb + wa..(i + 1) * wb],
            b.features[i * wb + wa..(i + 1) * wb]
        );
    }
}

/// A closed box of `size` about the origin: the cube, centred and scaled.
fn closed_box(size: [f64; 3]) -> Mesh {
    let mut m = cube();
    for p in &mut m.vertices {
        *p = std::array::from_fn(|a| size[a] * (p[a] - 0.5));
    }
    m
}

/// --sdf appends one column after the signature's and changes nothing before it (nor the
/// clusters): each face's shape diameter over the standardised mesh, area-weighted mean 1.
#[test]
fn shape_diameter_column_follows_the_signature() {
    let with_hks = FeatureSettings {
        eigenvectors: 4,
        lambda: 4.0,
        hks: 2,
        hks_basis: 0,
        sdf: 0,
        standardise: Default::default(),
    };
    let with_sdf = FeatureSettings { sdf: 1, ..with_hks };
    let slab = closed_box([2.0, 0.4, 1.0]);
    let a = features::compute(&slab, &with_hks).unwrap();
    let b = features::compute(&slab, &with_sdf).unwrap();
    let (wa, wb) = (12 + 4 + 2, features::feature_width(4, 2, 1));
    assert_eq!(wb, wa + 1);
    let f = slab.faces.len();
    assert_eq!((b.features.len(), &b.cluster), (f * wb, &a.cluster));
    let (area, normal) = features::dual_graph::face_geometry(&b.vertices, &slab.faces);
    let want = features::sdf::shape_diameter(&b.vertices, &slab.faces, &normal, &area);
    for (i, &s) in want.iter().enumerate() {
        assert_eq!(
            a.features[i * wa..(i + 1) * wa],
            b.features[i * wb..i * wb + wa]
        );
        assert_eq!(b.features[i * wb + wa], s as f32);
    }
    let mean = (0..f).map(|i| area[i] * want[i]).sum::<f64>() / area.iter().sum::<f64>();
    assert!(
        (mean - 1.0).abs() < 1e-9 && want.iter().all(|&s| s > 0.0),
        "{want:?}"
    );
}

/// --standardise area: the same rows but for the coordinates, which are the bbox frame's moved
/// and scaled; rolling the grid up into a half cylinder keeps its scale (to 0.3%: its chords are
/// 0.6% short of the arcs), where the bounding box's largest extent shrinks from 8 to 16 / pi.
#[test]
fn area_standardisation_moves_only_the_coordinates_and_ignores_bending() {
    use met::features::standardise::Standardise;
    let bbox = FeatureSettings {
        eigenvectors: 6,
        lambda: 4.0,
        hks: 4,
        ..FeatureSettings::default()
    };
    let area = FeatureSettings {
        standardise: Standardise::Area,
        ..bbox
    };
    let flat = grid(8, 3, false);
    let (a, b) = (
        features::compute(&flat, &bbox).unwrap(),
        features::compute(&flat, &area).unwrap(),
    );
    let w = 12 + 6 + 4;
    assert_eq!(a.cluster.len(), b.cluster.len());
    // The flat grid: area 24, so scale sqrt(6 / pi); the bbox frame divides by 4.
    let ratio = 4.0 / (6.0 / std::f64::consts::PI).sqrt();
    for i in 0..flat.faces.len() {
        let (ra, rb) = (
            &a.features[i * w..(i + 1) * w],
            &b.features[i * w..(i + 1) * w],
        );
        assert_eq!(
            ra[9..],
            rb[9..],
            "face {i}: more than the coordinates moved"
        );
        for c in 0..3 {
            // x and y: the centre is the grid's middle either way; z = 0.
            let want = ra[c * 3..c * 3 + 2].iter().map(|&x| x as f64 * ratio);
            for (got, want) in rb[c * 3..c * 3 + 2].iter().zip(want) {
                assert!(
                    (*got as f64 - want).abs() < 1e-5,
                    "face {i}: {got} against {want}"
                );
            }
        }
    }
    let edge = |f: &features::Features| {
        let (p, q) = (f.vertices[0], f.vertices[1]);
        (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f64>().sqrt()
    };
    let bent = |s| features::compute(&grid(8, 3, true), s).unwrap();
    assert!((edge(&bent(&area)) / edge(&b) - 1.0).abs() < 0.005);
    let r = edge(&bent(&bbox)) / edge(&a);
    assert!((r - std::f64::consts::PI / 2.0).abs() < 0.02, "{r}");
}
