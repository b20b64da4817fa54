#![no_main]
//! `met::mesh::read` on arbitrary OBJ data, then triangulation, cleaning, simplification.

#[path = "mesh_common.rs"]
mod mesh_common;

libfuzzer_sys::fuzz_target!(|data: &[u8]| mesh_common::read_and_clean(data, "obj"));
