//! Helpers shared by every integration test (each test file says `mod common;`): where the test
//! data is ([`data`]), running the `met` binary ([`cli`]), the reference-mesh bundles and seeded
//! models of the model tests ([`reference`]), hand-built meshes in every input format
//! ([`meshes`]), and the synthetic prepared set of the train and eval tests ([`synthetic`]). Everything is re-exported here, so `use common::*` reaches it all.
//! Benchmarks do not include this module; they use the library.
#![allow(dead_code, unused_imports)]

pub mod cli;
pub mod data;
pub mod meshes;
pub mod reference;
pub mod synthetic;

pub use cli::*;
pub use data::*;
pub use reference::*;
pub use synthetic::*;

/// [`met::mesh::subdivide::subdivide`], each child face taking its parent's label.
pub fn subdivide_labelled(m: &met::mesh::Mesh, labels: &[i64]) -> (met::mesh::Mesh, Vec<i64>) {
    assert_eq!(labels.len(), m.faces.len(), "one label per face");
    let children = labels.iter().flat_map(|&l| [l; 4]).collect();
    (met::mesh::subdivide::subdivide(m), children)
}
