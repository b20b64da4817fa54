//! `met prep`: labelled meshes in, bundles and a manifest out.
//!
//! * [`settings`]: [`PrepSettings`], the knobs shared by prep, training and predict.
//! * [`pipeline`]: one mesh through load -> clean -> simplify -> features -> padded bundle
//!   (also what `met predict` runs on a new mesh).
//! * [`command`]: the `met prep` command, a whole data set in parallel.
//! * [`manifest`]: `manifest.json`, written by the command, read by [`crate::data`].

pub mod command;
pub mod manifest;
pub mod pipeline;
pub mod settings;

pub use command::{run, PrepArgs};
pub use manifest::{Failure, Manifest, MANIFEST_FILE, MANIFEST_FORMAT, MANIFEST_VERSION};
pub use pipeline::{prepare_file, prepare_item, prepare_mesh, PreparedMesh};
pub use settings::PrepSettings;
