//! Shared by the `append_*` examples: copy a prepared data set with columns appended to every
//! bundle's feature rows, without preparing the meshes again.

// Each example counts its columns one way, so the other variant is unused there.
#![allow(dead_code)]

use clap::Parser;
use met::bundle::Bundle;
use met::prep::manifest::{Manifest, MANIFEST_FILE};
use met::prep::PrepSettings;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// The flags of every `append_*` example.
#[derive(Parser)]
pub struct Args {
    /// Prepared data set (`met prep` output).
    #[arg(long)]
    pub data: PathBuf,
    /// Folder of the new data set (created; must not hold a manifest).
    #[arg(long)]
    pub out: PathBuf,
}

/// Refuses data with a shape diameter: the signature's columns come before the diameter's, so
/// signature columns appended after it would misname them.
pub fn refuse_diameter(s: &PrepSettings) -> Option<&'static str> {
    (s.sdf > 0).then_some("has a shape diameter column")
}

/// Where the appended columns are counted in the bundle metadata and the manifest's settings.
#[derive(Clone, Copy)]
pub enum CountedAs {
    /// As more signature columns (`hks`).
    Signature,
    /// As shape-diameter columns (`sdf`).
    Diameter,
}

impl CountedAs {
    fn field<'a>(self, hks: &'a mut usize, sdf: &'a mut usize) -> &'a mut usize {
        match self {
            CountedAs::Signature => hks,
            CountedAs::Diameter => sdf,
        }
    }
}

/// Write the data set `data` (a `met prep` output, whose settings `refuse` may reject) to `out`
/// with `width` columns appended to every bundle's rows: `columns` gives a bundle's values
/// ([N, width], row-major), counted in the metadata as `counted`.
pub fn append_columns(
    data: &Path,
    out: &Path,
    refuse: impl FnOnce(&PrepSettings) -> Option<&'static str>,
    (width, counted): (usize, CountedAs),
    columns: impl Fn(&Bundle) -> Vec<f32> + Sync,
) -> anyhow::Result<()> {
    let mut manifest = Manifest::load(&data.join(MANIFEST_FILE))?;
    anyhow::ensure!(
        !out.join(MANIFEST_FILE).exists(),
        "{}: holds a manifest already",
        out.display()
    );
    if let Some(why) = refuse(&manifest.settings) {
        anyhow::bail!("{}: {why}", data.display());
    }
    let start = std::time::Instant::now();
    let add = |rel: &String| {
        let mut b = load_relative(data, rel)?;
        let extra = columns(&b);
        append(&mut b, &extra, width, rel)?;
        let m = &mut b.meta;
        *counted.field(&mut m.hks, &mut m.sdf) += width;
        let path = out.join(rel);
        std::fs::create_dir_all(path.parent().unwrap_or(out))?;
        b.save(&path)?;
        anyhow::Ok(rel.clone())
    };
    for list in manifest.splits.values_mut() {
        *list = list.par_iter().map(add).collect::<anyhow::Result<_>>()?;
    }
    let s = &mut manifest.settings;
    *counted.field(&mut s.hks, &mut s.sdf) += width;
    let text = serde_json::to_string_pretty(&manifest)?;
    std::fs::write(out.join(MANIFEST_FILE), text)?;
    eprintln!(
        "wrote {} in {:.1} s",
        out.join(MANIFEST_FILE).display(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Bundle `rel` of `data`, which must be a relative path: an absolute one (a split_family
/// manifest) would be written over its input.
fn load_relative(data: &Path, rel: &str) -> anyhow::Result<Bundle> {
    anyhow::ensure!(
        Path::new(rel).is_relative(),
        "{rel}: an absolute bundle path; append to the data set met prep wrote"
    );
    Ok(Bundle::load(&data.join(rel))?)
}

/// Append `extra` ([N, width]) to the rows of `b`'s features.
fn append(b: &mut Bundle, extra: &[f32], width: usize, rel: &str) -> anyhow::Result<()> {
    anyhow::ensure!(
        extra.len() == b.n * width,
        "{rel}: {} new values for {} rows",
        extra.len(),
        b.n
    );
    let d = b.feature_dim();
    b.features = b
        .features
        .chunks_exact(d)
        .zip(extra.chunks_exact(width))
        .flat_map(|(row, more)| row.iter().chain(more).copied())
        .collect();
    Ok(())
}
