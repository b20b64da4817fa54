//! The largest inputs `met` accepts. Each is far above what the MeT paper's data needs, and
//! each keeps what one input can make `met` allocate within a machine's memory: anything
//! beyond is refused with a one-line error naming the file or flag and the limit, before any
//! memory is set aside for it.

/// Largest mesh file read (OBJ, PLY, OFF): 2 GiB.
pub const MAX_MESH_FILE_BYTES: u64 = 2 << 30;
/// Most vertices and most faces a mesh file may declare or hold.
pub const MAX_MESH_ELEMENTS: usize = 20_000_000;
/// Most corners of one polygon.
pub const MAX_POLYGON_CORNERS: usize = 1 << 20;

/// Largest `--max-faces` / padded size N of a bundle.
pub const MAX_FACES: usize = 1 << 18;
/// Largest `--max-vertices`.
pub const MAX_VERTICES: usize = 1 << 18;
/// Largest `--eigenvectors` (E).
pub const MAX_EIGENVECTORS: usize = 256;
/// Largest `--hks` (H).
pub const MAX_HKS: usize = 64;
/// Most shape-diameter columns (S; `--sdf` gives one).
pub const MAX_SDF: usize = 1;
/// Most `--jobs` worker threads.
pub const MAX_JOBS: usize = 1024;

/// Most classes of a data set or model; label ids are 0..MAX_CLASSES.
pub const MAX_CLASSES: usize = 4096;

/// Largest bundle file: 1 GiB (a bundle at N = [`MAX_FACES`], E = [`MAX_EIGENVECTORS`] is
/// about 300 MiB).
pub const MAX_BUNDLE_BYTES: u64 = 1 << 30;
/// Largest safetensors header (JSON) of a bundle or model file.
pub const MAX_HEADER_BYTES: u64 = 16 << 20;

/// Widest model stream (d_t, d_p; the paper's d_p is 1024).
pub const MAX_WIDTH: usize = 8192;
/// Most transformer layers.
pub const MAX_LAYERS: usize = 64;
/// Most attention heads.
pub const MAX_HEADS: usize = 256;
/// Most rows of the cluster embedding.
pub const MAX_CLUSTERS: usize = 1 << 16;
/// Most model parameters (4 GiB of f32 weights; the paper preset has about 30 million).
pub const MAX_PARAMETERS: u64 = 1 << 30;
/// Largest model weights file: 8 GiB (weights plus their header).
pub const MAX_WEIGHTS_BYTES: u64 = 8 << 30;
