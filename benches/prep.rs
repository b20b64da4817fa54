//! `cargo bench --bench prep`: wall time of `met prep` on each MeshCNN set (every core, or
//! `MET_JOBS` threads), the per-stage time of one mesh of each size, and the simplification
//! (+ label transfer) time of large meshes. Prints figures; no harness. The full sets are read
//! from `MET_DATA` (default ../shared/data), the large meshes from fixtures/.

use met::dataset::Dataset;
use met::mesh;
use met::mesh::clean::{clean, triangulate};
use met::mesh::simplify::simplify;
use met::mesh::subdivide::subdivide;
use met::mesh::transfer::{transfer_labels, FaceLocator};
use met::prep::{PrepArgs, PrepSettings};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// `$MET_DATA/<rel>` (default ../shared/data).
fn data(rel: &str) -> PathBuf {
    let root = std::env::var_os("MET_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data"));
    let p = root.join(rel);
    assert!(p.exists(), "data missing: {} (set MET_DATA)", p.display());
    p
}

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

fn main() {
    let jobs: Option<usize> = std::env::var("MET_JOBS").ok().and_then(|j| j.parse().ok());
    let threads = jobs.unwrap_or_else(rayon::current_num_threads);
    println!("== met prep wall time per MeshCNN set ({threads} threads, --force) ==");
    let tmp = tempfile::tempdir().unwrap();
    let mut total = 0.0;
    let mut meshes = 0;
    for set in ["coseg_vases", "coseg_chairs", "coseg_aliens", "human_seg"] {
        let args = PrepArgs {
            dir: data(set),
            out: tmp.path().join(set),
            max_vertices: 1200,
            max_faces: 2412,
            eigenvectors: 16,
            lambda: 8.0,
            hks: 0,
            hks_basis: 0,
            sdf: false,
            standardise: Default::default(),
            jobs,
            force: true,
        };
        let t = Instant::now();
        met::prep::run(&args).unwrap_or_else(|e| panic!("{set}: {e}"));
        let dt = t.elapsed().as_secs_f64();
        let n = Dataset::open(&data(set)).unwrap().items.len();
        println!(
            "{set:<14} {n:>4} meshes  {dt:6.2} s  ({:.1} ms/mesh wall)",
            1e3 * dt / n as f64
        );
        total += dt;
        meshes += n;
    }
    println!("all four sets  {meshes:>4} meshes  {total:6.2} s");

    println!("\n== one thread, per mesh: load+labels / clean / features / assemble+save (median of 5) ==");
    let settings = PrepSettings::default();
    for (set, stem) in [("coseg_vases", "0001"), ("human_seg", "faust__tr_reg_000")] {
        let ds = Dataset::open(&data(set)).unwrap();
        let item = ds.items.iter().find(|i| i.stem == stem).unwrap();
        let (mut tl, mut tc, mut tf, mut tt) = (vec![], vec![], vec![], vec![]);
        for _ in 0..5 {
            let t = Instant::now();
            let input = mesh::load(&item.mesh).unwrap();
            let _labels = ds.read_labels(item, &input).unwrap();
            tl.push(t.elapsed().as_secs_f64());
            let t = Instant::now();
            let c = clean(&triangulate(&input).mesh);
            tc.push(t.elapsed().as_secs_f64());
            let t = Instant::now();
            let _f = met::features::compute(&c.mesh, &settings.features()).unwrap();
            tf.push(t.elapsed().as_secs_f64());
            let t = Instant::now();
            let p = met::prep::prepare_item(&ds, item, &settings).unwrap();
            p.bundle.save(&tmp.path().join("one.safetensors")).unwrap();
            tt.push(t.elapsed().as_secs_f64());
        }
        println!(
            "{set}/{stem}: load+labels {:.2} ms, clean {:.2} ms, features {:.2} ms, whole mesh \
             (prepare_item + save) {:.2} ms",
            1e3 * median(tl),
            1e3 * median(tc),
            1e3 * median(tf),
            1e3 * median(tt)
        );
    }

    println!("\n== simplification to 1200 V / 2412 F, then label transfer (one mesh) ==");
    let chairs =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/coseg_original_sample/chairs");
    let ds = Dataset::open(&chairs).unwrap();
    let mut cases = Vec::new();
    for item in &ds.items {
        let input = mesh::load(&item.mesh).unwrap();
        let labels = ds.read_labels(item, &input).unwrap();
        let m = triangulate(&input).mesh;
        if item.stem == "1" {
            // Face f becomes faces 4f..4f + 4, twice over.
            let m4 = subdivide(&subdivide(&m));
            let l4 = labels.iter().flat_map(|&l| [l; 16]).collect();
            cases.push(("chairs/1 subdivided x2".to_string(), m4, l4));
        }
        cases.push((item.source.clone(), m, labels));
    }
    for (name, m, l) in &cases {
        let t = Instant::now();
        let s = simplify(m, 1200, 2412).unwrap();
        let ts = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let map = FaceLocator::new(&s).unwrap().nearest_to_faces(m);
        let _ = transfer_labels(m, l, &s, &map);
        let tt = t.elapsed().as_secs_f64();
        println!(
            "{name:<24} {:>6} F -> {:>5} F: simplify {:.1} ms, transfer {:.1} ms",
            m.faces.len(),
            s.faces.len(),
            1e3 * ts,
            1e3 * tt
        );
    }
}
