//! Per-mesh feature time on one thread: eigen solve (dual graph + Laplacian + sparse
//! shift-invert eigenpairs), Ward clustering, the whole `features::compute`, and the shape
//! diameter of `met prep --sdf` (features::sdf, BVH build and 30 rays a face), on real meshes
//! of ~1000, 1500 and 2560 faces. Run: `cargo bench --bench features`.
//!
//! Python baseline for the same job (scipy `eigsh` shift-invert + scikit-learn Ward), measured
//! on this project's machine, one core: median 47 ms (1000 faces), 71 ms (1500 faces).
//! Measured here (release, 2 cores shared with other jobs, load ~7), median (min) over the
//! meshes of each group: total 6.8 (4.5) ms at 1000 faces, 9.9 (5.8) ms at 1500 faces,
//! 14.5 (10.0) ms at 2560 faces; of that, eigen 5.3 (3.6), 5.5 (4.4), 11.8 (7.5) ms and
//! Ward 0.75 (0.73), 1.31 (1.21), 2.38 (2.25) ms.

use met::features::{self, dual_graph::DualGraph, eigen, laplacian::Laplacian, FeatureSettings};
use met::mesh::Mesh;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// 'v'/'f' lines of an OBJ, or the vertex/face blocks of an OFF (triangles), so the benchmark
/// does not depend on the loader's cleaning (MeshCNN and COSEG files are already clean).
fn read_mesh(path: &Path) -> Mesh {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut mesh = Mesh::default();
    if path.extension().is_some_and(|e| e == "off") {
        let mut tokens = text.split_whitespace().skip(1);
        let mut next = || tokens.next().unwrap();
        let (nv, nf): (usize, usize) = (next().parse().unwrap(), next().parse().unwrap());
        next();
        for _ in 0..nv {
            mesh.vertices
                .push([0, 1, 2].map(|_| next().parse().unwrap()));
        }
        for _ in 0..nf {
            assert_eq!(next(), "3", "{}: non-triangle face", path.display());
            mesh.faces.push([0, 1, 2].map(|_| next().parse().unwrap()));
        }
    } else {
        for line in text.lines() {
            let mut it = line.split_whitespace();
            match it.next() {
                Some("v") => mesh
                    .vertices
                    .push([0, 1, 2].map(|_| it.next().unwrap().parse().unwrap())),
                Some("f") => mesh.faces.push([0, 1, 2].map(|_| {
                    let s = it.next().unwrap().split('/').next().unwrap();
                    s.parse::<u32>().unwrap() - 1
                })),
                _ => {}
            }
        }
    }
    mesh
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// (median, min) over `reps` runs of f, in milliseconds. The min is the figure least
/// disturbed by other processes on a shared machine.
fn time<T>(reps: usize, mut f: impl FnMut() -> T) -> (f64, f64) {
    let mut ms = Vec::with_capacity(reps);
    for _ in 0..reps {
        let t = Instant::now();
        std::hint::black_box(f());
        ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let min = ms.iter().copied().fold(f64::INFINITY, f64::min);
    (median(ms), min)
}

/// "median (min)" over meshes of the per-mesh figures.
fn summary(t: &[(f64, f64)]) -> String {
    let med = median(t.iter().map(|x| x.0).collect());
    let min = median(t.iter().map(|x| x.1).collect());
    format!("{med:>7.3} ({min:>6.3})")
}

fn main() {
    // The reference meshes and the full-resolution chairs, in fixtures/.
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures");
    let data = fixtures.join("reference/data");
    let groups: [(&str, Vec<PathBuf>); 3] = [
        (
            "1000 faces (coseg_chairs, coseg_vases)",
            [
                "coseg_chairs/train/0001.obj",
                "coseg_chairs/train/0002.obj",
                "coseg_chairs/train/0003.obj",
                "coseg_vases/train/0001.obj",
                "coseg_vases/train/0002.obj",
                "coseg_vases/train/0003.obj",
            ]
            .iter()
            .map(|p| data.join(p))
            .collect(),
        ),
        (
            "1500 faces (coseg_aliens, human_seg)",
            [
                "coseg_aliens/train/1.obj",
                "coseg_aliens/train/100.obj",
                "coseg_aliens/train/128.obj",
                "human_seg/train/faust__tr_reg_000.obj",
                "human_seg/train/scape__mesh000.obj",
            ]
            .iter()
            .map(|p| data.join(p))
            .collect(),
        ),
        (
            "2560 faces (coseg_original_sample chair 1, full resolution)",
            vec![fixtures.join("coseg_original_sample/chairs/shapes/1.off")],
        ),
    ];
    let settings = FeatureSettings::default();
    let reps = 50;
    println!(
        "features benchmark: one thread; per mesh the median (min) of {reps} runs, then the median over meshes"
    );
    println!(
        "{:<62} {:>6} {:>16} {:>16} {:>16} {:>16}",
        "meshes", "faces", "eigen ms", "ward ms", "total ms", "sdf ms"
    );
    for (label, files) in groups {
        let (mut eig, mut ward, mut total, mut sdf, mut faces) =
            (vec![], vec![], vec![], vec![], 0);
        for file in &files {
            let mesh = read_mesh(file);
            faces = mesh.faces.len();
            let feats = features::compute(&mesh, &settings).unwrap();
            let width = 12 + settings.eigenvectors;
            let rows: Vec<f64> = feats.features.iter().map(|&x| x as f64).collect();
            eig.push(time(reps, || {
                let graph = DualGraph::new(&mesh.faces, mesh.vertices.len()).unwrap();
                let lap = Laplacian::new(&graph);
                let s = eigen::smallest_nontrivial(&lap, settings.eigenvectors).unwrap();
                assert!(matches!(s.solver, eigen::Solver::Sparse { .. }));
                s
            }));
            ward.push(time(reps, || {
                features::ward::ward_labels(&rows, width, &feats.neighbors, feats.num_clusters)
            }));
            total.push(time(reps, || features::compute(&mesh, &settings).unwrap()));
            let (area, normal) = features::dual_graph::face_geometry(&feats.vertices, &mesh.faces);
            sdf.push(time(reps / 5, || {
                features::sdf::shape_diameter(&feats.vertices, &mesh.faces, &normal, &area)
            }));
        }
        println!(
            "{:<62} {:>6} {:>16} {:>16} {:>16} {:>16}",
            label,
            faces,
            summary(&eig),
            summary(&ward),
            summary(&total),
            summary(&sdf)
        );
    }
}
