//! Every input the fuzz targets (fuzz/) ever crashed on, and their seeds, through the same
//! entry points: each gives a result or an error, never a panic. The files live in
//! fuzz/regressions/<target>/ and fuzz/seeds/<target>/.

use std::path::{Path, PathBuf};

fn inputs(target: &str) -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz");
    let mut files = Vec::new();
    for kind in ["regressions", "seeds"] {
        if let Ok(dir) = std::fs::read_dir(root.join(kind).join(target)) {
            files.extend(dir.flatten().map(|e| e.path()));
        }
    }
    files.sort();
    files
}

/// What the mesh targets do (fuzz/fuzz_targets/mesh_common.rs).
fn mesh(data: &[u8], ext: &str) -> bool {
    let Ok(m) = met::mesh::read(data, ext, Path::new("fuzz")) else {
        return false;
    };
    let t = met::mesh::clean::triangulate(&m);
    let c = met::mesh::clean::clean(&t.mesh).mesh;
    let (nv, nf) = (c.vertices.len(), c.faces.len());
    if nf > 0 && nf <= 4096 {
        let _ = met::mesh::simplify::simplify(&c, (nv / 2).max(3), nf);
        let _ = met::mesh::simplify::simplify(&c, nv, (nf / 2).max(1));
    }
    true
}

#[test]
fn mesh_inputs() {
    for ext in ["obj", "ply", "off"] {
        let files = inputs(ext);
        assert!(!files.is_empty(), "no seeds for {ext}");
        for f in files {
            let data = std::fs::read(&f).unwrap();
            let ok = mesh(&data, ext);
            // Seeds are valid meshes; regressions may be either.
            if f.to_string_lossy().contains("/seeds/") {
                assert!(ok, "seed {} does not read", f.display());
            }
        }
    }
}

#[test]
fn bundle_inputs() {
    for f in inputs("bundle") {
        let data = std::fs::read(&f).unwrap();
        if let Ok(b) = met::bundle::Bundle::from_bytes(&data, &f) {
            let _ = met::inspect::describe(&b);
        } else {
            assert!(!f.to_string_lossy().contains("/seeds/"), "{}", f.display());
        }
    }
}

#[test]
fn model_dir_inputs() {
    for f in inputs("model_dir") {
        let data = std::fs::read(&f).unwrap();
        let split = data.iter().position(|&b| b == 0).unwrap_or(data.len());
        let weights = data.get(split + 1..).unwrap_or(&[]);
        let r = met::checkpoint::from_bytes(
            &data[..split],
            weights,
            Path::new("fuzz-model"),
            &candle_core::Device::Cpu,
        );
        if f.to_string_lossy().contains("/seeds/") {
            assert!(r.is_ok(), "{}: {}", f.display(), r.err().unwrap());
        }
    }
}
