//! Where the test data lives. Every test reads `fixtures/` (small copies of real data, listed in
//! fixtures/README.md), so `cargo test` passes on a fresh clone. Tests that need the full data
//! sets are `#[ignore]`d and read the folder `MET_DATA` names:
//! `MET_DATA=../shared/data cargo test -- --ignored` (what .ci/run does).

use std::path::{Path, PathBuf};

/// The repository root.
pub fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// `fixtures/<rel>`, which must exist.
pub fn fixture(rel: &str) -> PathBuf {
    let p = repo().join("fixtures").join(rel);
    assert!(
        p.exists(),
        "fixture missing: {} (fixtures/README.md lists them)",
        p.display()
    );
    p
}

/// The reference values (numpy/scipy/scikit-learn), one safetensors file per mesh.
pub fn reference_dir() -> PathBuf {
    fixture("reference")
}

/// The data root of the reference meshes: a file's `mesh` metadata is a path under it.
pub fn reference_data() -> PathBuf {
    fixture("reference/data")
}

/// The reference files, sorted by name (12 of them).
pub fn reference_files() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(reference_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "safetensors"))
        .collect();
    files.sort();
    assert_eq!(files.len(), 12, "expected the 12 reference files");
    files
}

/// `$MET_DATA/<rel>` for the full-data tests. Those are `#[ignore]`d, so this runs only when
/// asked for; without `MET_DATA` it fails with a line saying how to run them.
pub fn full_data(rel: &str) -> PathBuf {
    let root = std::env::var_os("MET_DATA").unwrap_or_else(|| {
        panic!(
            "this test reads the full data sets: MET_DATA=../shared/data cargo test -- --ignored"
        )
    });
    let p = Path::new(&root).join(rel);
    assert!(p.exists(), "MET_DATA: {} not found", p.display());
    p
}
