//! `met`: semantic segmentation of triangle meshes with MeT (Vecchio et al., "MeT: A Graph
//! Transformer for Semantic Segmentation of 3D Meshes"), on candle.
//!
//! The library is split by job: [`mesh`] reads, cleans and simplifies meshes; [`dataset`] finds
//! labelled meshes in the supported layouts; [`features`] computes the per-face inputs of the
//! model; [`bundle`] stores them; [`prep`] runs one mesh through them (its `pipeline`) or a whole
//! data set (`met prep`, writing the manifest that [`data`] reads); [`model`] is MeT itself;
//! [`train`], [`eval`] and [`predict`] are the other subcommands; [`output`] writes what a person
//! opens (GLB, OBJ, PLY, PNG renders) and [`plot`] draws training curves. See `DESIGN.md` of the project
//! for the contracts between them.

pub mod atomic;
pub mod augment;
pub mod average;
pub mod builtin;
pub mod bundle;
pub mod checkpoint;
pub mod data;
pub mod dataset;
pub mod device;
pub mod ensemble;
pub mod error;
pub mod eval;
pub mod features;
pub mod graphcut;
pub mod inspect;
pub mod limits;
pub mod mesh;
pub mod metrics;
pub mod model;
pub mod orient;
pub mod output;
pub mod parallel;
pub mod plot;
pub mod predict;
pub mod prep;
pub mod quant;
pub mod smooth;
pub mod train;
pub mod views;

pub use error::{Error, Result};
