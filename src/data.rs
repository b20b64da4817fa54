//! Prepared data sets (the output of `met prep`): the manifest, its splits, the validation
//! hold-out, and the label/weight tensors of a batch.

use crate::bundle::Bundle;
use crate::error::{Error, Result};
use crate::prep::{Manifest, MANIFEST_FILE};
use candle_core::{Device, Tensor};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use std::path::{Path, PathBuf};

/// A prepared folder and its manifest.
#[derive(Debug, Clone)]
pub struct PreparedData {
    pub dir: PathBuf,
    pub manifest: Manifest,
}

/// One loaded bundle and the file it came from.
#[derive(Debug, Clone)]
pub struct Sample {
    pub path: PathBuf,
    pub bundle: Bundle,
}

impl Sample {
    /// The mesh's stem (`0001` for `train/0001.obj`), used to find its `.seseg` file.
    pub fn stem(&self) -> String {
        Path::new(&self.bundle.meta.source)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    }
}

impl PreparedData {
    /// Read `<dir>/manifest.json`.
    pub fn open(dir: &Path) -> Result<Self> {
        if !dir.is_dir() {
            return Err(Error::input(
                dir,
                "prepared data folder not found (make it with `met prep`)",
            ));
        }
        let path = dir.join(MANIFEST_FILE);
        let manifest = Manifest::load(&path)?;
        if manifest.classes.is_empty() {
            return Err(Error::input(&path, "the manifest lists no classes"));
        }
        Ok(Self {
            dir: dir.to_path_buf(),
            manifest,
        })
    }

    pub fn manifest_path(&self) -> PathBuf {
        self.dir.join(MANIFEST_FILE)
    }

    /// Bundle paths of `split`; an absent or empty split is an error naming the manifest.
    pub fn split_paths(&self, split: &str) -> Result<Vec<PathBuf>> {
        let list = self.manifest.splits.get(split).ok_or_else(|| {
            let have: Vec<&str> = self.manifest.splits.keys().map(|s| s.as_str()).collect();
            Error::input(
                self.manifest_path(),
                format!("no split `{split}` (splits: {})", have.join(", ")),
            )
        })?;
        if list.is_empty() {
            return Err(Error::input(
                self.manifest_path(),
                format!("split `{split}` holds no meshes"),
            ));
        }
        Ok(list.iter().map(|p| self.dir.join(p)).collect())
    }

    /// Load every bundle of `split` (in parallel); all must share N and E.
    pub fn load_split(&self, split: &str) -> Result<Vec<Sample>> {
        use rayon::prelude::*;
        let paths = self.split_paths(split)?;
        let samples = paths
            .par_iter()
            .map(|p| {
                Bundle::load(p).map(|bundle| Sample {
                    path: p.clone(),
                    bundle,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let first = &samples[0].bundle;
        for s in &samples {
            if s.bundle.n != first.n || s.bundle.feature_dim() != first.feature_dim() {
                return Err(Error::input(
                    &s.path,
                    format!(
                        "bundle is padded to {} rows with {} features, {} has {} and {}",
                        s.bundle.n,
                        s.bundle.feature_dim(),
                        samples[0].path.display(),
                        first.n,
                        first.feature_dim()
                    ),
                ));
            }
        }
        Ok(samples)
    }

    /// Where a mesh's MeshCNN soft labels would be.
    pub fn seseg_path(&self, stem: &str) -> PathBuf {
        Path::new(&self.manifest.root)
            .join("sseg")
            .join(format!("{stem}.seseg"))
    }
}

/// Indices (into a list of `n` training meshes) held out for validation: 6%, rounded, at least
/// one when there are two or more meshes; chosen by `seed`. Sorted.
pub fn validation_indices(n: usize, seed: u64) -> Vec<usize> {
    if n < 2 {
        return Vec::new();
    }
    let k = ((n as f64 * 0.06).round() as usize).clamp(1, n - 1);
    let mut idx: Vec<usize> = (0..n).collect();
    idx.shuffle(&mut rand_chacha::ChaCha8Rng::seed_from_u64(
        seed ^ 0x05ee_d0f7_a11d,
    ));
    let mut val = idx[..k].to_vec();
    val.sort_unstable();
    val
}

/// Loss targets of a batch.
pub struct Targets {
    /// labels: [B, N] i64, 0 where excluded (the weight is then 0)
    pub labels: Tensor,
    /// weights: [B, N] f32, area / labelled mesh area on labelled real faces, else 0
    pub weights: Tensor,
    /// Meshes with at least one labelled face of positive area.
    pub meshes: usize,
}

/// Build the label and weight tensors of `bundles` (same order as the batch).
pub fn targets(bundles: &[&Bundle], device: &Device) -> candle_core::Result<Targets> {
    let n = bundles.first().map_or(0, |b| b.n);
    let mut labels = Vec::with_capacity(bundles.len() * n);
    let mut weights = Vec::with_capacity(bundles.len() * n);
    let mut meshes = 0;
    for b in bundles {
        let f = b.meta.num_faces.min(n);
        let labelled = |i: usize| i < f && b.labels[i] >= 0;
        let total: f64 = (0..n)
            .filter(|&i| labelled(i))
            .map(|i| b.area[i] as f64)
            .sum();
        if total > 0.0 {
            meshes += 1;
        }
        for i in 0..n {
            if labelled(i) && total > 0.0 {
                labels.push(b.labels[i]);
                weights.push((b.area[i] as f64 / total) as f32);
            } else {
                labels.push(0);
                weights.push(0.0);
            }
        }
    }
    Ok(Targets {
        labels: Tensor::from_vec(labels, (bundles.len(), n), device)?,
        weights: Tensor::from_vec(weights, (bundles.len(), n), device)?,
        meshes,
    })
}

/// Area-weighted cross-entropy of each mesh: the sum over its labelled faces of
/// -log p(label) * area / labelled mesh area (0 for a mesh without labels).
/// logits: [B, N, C], labels/weights: [B, N]  ->  [B]
pub fn weighted_cross_entropy(logits: &Tensor, t: &Targets) -> candle_core::Result<Tensor> {
    // log_softmax is built from max/sub/exp/sum/log, all of which have a backward pass.
    let logp = candle_nn::ops::log_softmax(logits, candle_core::D::Minus1)?;
    let picked = logp.gather(&t.labels.unsqueeze(2)?, 2)?.squeeze(2)?;
    (picked * &t.weights)?.sum(1)?.neg()
}

/// [`weighted_cross_entropy`] against labels smoothed by `eps` (Szegedy et al., 2016): each
/// face's target puts 1 - eps on its label and eps spread evenly over the C classes, so the
/// per-face term is -(1 - eps) log p(label) - eps * mean_c log p(c). eps = 0 is
/// [`weighted_cross_entropy`] itself, to the bit (runs without smoothing replay unchanged).
/// logits: [B, N, C], labels/weights: [B, N]  ->  [B]
pub fn smoothed_cross_entropy(
    logits: &Tensor,
    t: &Targets,
    eps: f64,
) -> candle_core::Result<Tensor> {
    if eps == 0.0 {
        return weighted_cross_entropy(logits, t);
    }
    let logp = candle_nn::ops::log_softmax(logits, candle_core::D::Minus1)?;
    let picked = logp.gather(&t.labels.unsqueeze(2)?, 2)?.squeeze(2)?;
    let uniform = logp.mean(candle_core::D::Minus1)?;
    let per_face = ((picked * (1.0 - eps))? + (uniform * eps)?)?;
    (per_face * &t.weights)?.sum(1)?.neg()
}

/// Area-weighted cross-entropy of each mesh against soft targets at temperature T (Hinton et
/// al., 2015): the sum over faces of -T^2 * sum_c q_c log softmax(logits / T)_c times the
/// face's weight (padding and unlabelled faces weigh 0). T^2 keeps the size of the gradient
/// that of the plain loss as T grows. With one-hot `soft` at T = 1 it is
/// [`weighted_cross_entropy`].
/// logits, soft: [B, N, C], weights: [B, N]  ->  [B]
pub fn soft_cross_entropy(
    logits: &Tensor,
    soft: &Tensor,
    weights: &Tensor,
    temperature: f64,
) -> candle_core::Result<Tensor> {
    let logp = candle_nn::ops::log_softmax(&(logits / temperature)?, candle_core::D::Minus1)?;
    let per_face = (logp * soft)?.sum(2)?;
    (per_face * weights)?.sum(1)? * (-temperature * temperature)
}

/// The index of the largest of `p`, one face's class probabilities (the first on a tie).
pub fn argmax(p: &[f32]) -> u32 {
    p.iter()
        .enumerate()
        .fold(
            (0, f32::NEG_INFINITY),
            |acc, (i, &v)| if v > acc.1 { (i, v) } else { acc },
        )
        .0 as u32
}

/// Per-face argmax of `logits` ([B, N, C]) as rows of u32, one row per mesh.
pub fn argmax_rows(logits: &Tensor) -> candle_core::Result<Vec<Vec<u32>>> {
    logits
        .argmax(candle_core::D::Minus1)?
        .to_dtype(candle_core::DType::U32)?
        .to_vec2::<u32>()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation_share() {
        assert!(validation_indices(0, 1).is_empty());
        assert!(validation_indices(1, 1).is_empty());
        assert_eq!(validation_indices(2, 1).len(), 1);
        assert_eq!(validation_indices(4, 1).len(), 1);
        assert_eq!(validation_indices(252, 1).len(), 15);
        assert_eq!(validation_indices(252, 1), validation_indices(252, 1));
        assert_ne!(validation_indices(252, 1), validation_indices(252, 2));
    }

    #[test]
    fn cross_entropy_is_area_weighted_and_skips_padding() {
        let b = crate::bundle::tests::strip_bundle(); // areas 0.5, 0.5; labels 0, 1
        let dev = Device::Cpu;
        let t = targets(&[&b], &dev).unwrap();
        assert_eq!(t.meshes, 1);
        // Face 0: p(0) = 1/2 ; face 1: p(1) = e/(e+1); padding rows: huge wrong logits.
        let logits =
            Tensor::new(&[[[0f32, 0.], [0., 1.], [100., -100.], [0., 50.]]], &dev).unwrap();
        let loss = weighted_cross_entropy(&logits, &t)
            .unwrap()
            .to_vec1::<f32>()
            .unwrap()[0];
        let e = std::f32::consts::E;
        let want = 0.5 * 2f32.ln() + 0.5 * -(e / (e + 1.0)).ln();
        assert!((loss - want).abs() < 1e-5, "{loss} vs {want}");
    }

    #[test]
    fn smoothed_cross_entropy_spreads_eps_over_the_classes() {
        let b = crate::bundle::tests::strip_bundle(); // areas 0.5, 0.5; labels 0, 1
        let dev = Device::Cpu;
        let t = targets(&[&b], &dev).unwrap();
        let logits =
            Tensor::new(&[[[0f32, 0.], [0., 1.], [100., -100.], [0., 50.]]], &dev).unwrap();
        let loss = |eps: f64| {
            smoothed_cross_entropy(&logits, &t, eps)
                .unwrap()
                .to_vec1::<f32>()
                .unwrap()[0]
        };
        let plain = weighted_cross_entropy(&logits, &t)
            .unwrap()
            .to_vec1::<f32>()
            .unwrap()[0];
        assert_eq!(loss(0.0).to_bits(), plain.to_bits());
        // Face 0 is uniform: -ln 2 whatever eps. Face 1: log p = (-ln(1+e), 1 - ln(1+e)), and
        // 0.8 of the target on class 1, 0.2 spread: 0.1 each.
        let e = std::f32::consts::E;
        let (l0, l1) = (-(1.0 + e).ln(), 1.0 - (1.0 + e).ln());
        let want = 0.5 * 2f32.ln() + 0.5 * -(0.9 * l1 + 0.1 * l0);
        assert!((loss(0.2) - want).abs() < 1e-5, "{} vs {want}", loss(0.2));
        assert!(
            loss(0.2) > plain,
            "smoothing costs a confident right answer"
        );
    }

    #[test]
    fn soft_cross_entropy_weighs_faces_and_scales_with_the_temperature() {
        let b = crate::bundle::tests::strip_bundle(); // areas 0.5, 0.5; labels 0, 1
        let dev = Device::Cpu;
        let t = targets(&[&b], &dev).unwrap();
        let logits =
            Tensor::new(&[[[0f32, 0.], [0., 1.], [100., -100.], [0., 50.]]], &dev).unwrap();
        let loss = |soft: &Tensor, temp: f64| {
            soft_cross_entropy(&logits, soft, &t.weights, temp)
                .unwrap()
                .to_vec1::<f32>()
                .unwrap()[0]
        };
        // One-hot on the labels at T = 1: the plain loss (padding rows weigh 0).
        let one_hot = Tensor::new(&[[[1f32, 0.], [0., 1.], [1., 0.], [1., 0.]]], &dev).unwrap();
        let plain = weighted_cross_entropy(&logits, &t)
            .unwrap()
            .to_vec1::<f32>()
            .unwrap()[0];
        assert!((loss(&one_hot, 1.0) - plain).abs() < 1e-6);
        // Soft targets (0.3, 0.7) on face 1 at T = 2: log p = log softmax((0, 0.5)).
        let soft = Tensor::new(&[[[0.5f32, 0.5], [0.3, 0.7], [0., 0.], [0., 0.]]], &dev).unwrap();
        let z = (1.0 + 0.5f32.exp()).ln();
        let (l0, l1) = (-z, 0.5 - z);
        let want = 4.0 * (0.5 * 2f32.ln() + 0.5 * -(0.3 * l0 + 0.7 * l1));
        assert!(
            (loss(&soft, 2.0) - want).abs() < 1e-5,
            "{} vs {want}",
            loss(&soft, 2.0)
        );
    }
}
