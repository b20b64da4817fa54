//! Test-time views of a mesh: the copies whose class probabilities `met eval` and `met predict`
//! average (`--headings`, `--sign-flips`). A model trained with random headings and random
//! eigenvector signs should not depend on either; averaging over several of each takes out
//! what it still does.

use crate::bundle::Bundle;
use crate::model::{Attention, Batch, MeT};
use crate::{Error, Result};
use candle_core::Device;
use rand::{Rng, SeedableRng};

/// The most `--headings` or `--sign-flips` accepted: each is a forward pass of every mesh.
pub const MAX_VIEWS: usize = 64;

/// Which copies of each mesh are labelled: every heading with every sign pattern.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Views {
    /// Headings about the up axis: 0, 360/K, 2 x 360/K, ... degrees (1: as given).
    pub headings: usize,
    /// Sign patterns of the Laplacian eigenvector columns ([`sign_pattern`]; 1: as given).
    pub sign_flips: usize,
}

impl Default for Views {
    /// The mesh as given: one forward pass.
    fn default() -> Self {
        Self {
            headings: 1,
            sign_flips: 1,
        }
    }
}

impl Views {
    /// Refuse a count of 0 or over [`MAX_VIEWS`] for either flag.
    pub fn check(&self) -> Result<()> {
        for (flag, k) in [
            ("--headings", self.headings),
            ("--sign-flips", self.sign_flips),
        ] {
            if k == 0 || k > MAX_VIEWS {
                return Err(Error::invalid(format!("{flag} {k}: give 1 to {MAX_VIEWS}")));
            }
        }
        Ok(())
    }

    /// These views with the flags given (`--headings`, `--sign-flips`) in place of their own,
    /// checked.
    pub fn with_flags(self, headings: Option<usize>, sign_flips: Option<usize>) -> Result<Self> {
        let views = Self {
            headings: headings.unwrap_or(self.headings),
            sign_flips: sign_flips.unwrap_or(self.sign_flips),
        };
        views.check()?;
        Ok(views)
    }

    /// Forward passes per mesh and model.
    pub fn count(&self) -> usize {
        self.headings.max(1) * self.sign_flips.max(1)
    }

    /// Whether the mesh as given is the only view.
    pub fn is_single(&self) -> bool {
        self.count() == 1
    }

    /// View `k` (0 .. [`Views::count`]) of `bundle`: heading `k / sign_flips`, sign pattern
    /// `k % sign_flips`.
    pub fn view(&self, bundle: &Bundle, k: usize) -> Bundle {
        let flips = self.sign_flips.max(1);
        let (heading, pattern) = (k / flips, k % flips);
        let mut b = bundle.clone();
        if heading > 0 {
            let angle = std::f64::consts::TAU * heading as f64 / self.headings as f64;
            crate::augment::turn_about_up(&mut b, angle);
        }
        if pattern > 0 {
            let signs = sign_pattern(pattern, b.meta.eigenvectors);
            crate::augment::flip_eigenvectors(&mut b, &signs);
        }
        b
    }
}

/// logits: [B, N, C] of `chunk` under one model or an ensemble's `members` (at least one);
/// with several members or views, the log of the class probabilities averaged over every
/// member and view (a logit whose softmax is that mean).
pub fn mean_logits(
    members: &[MeT],
    chunk: &[&Bundle],
    attention: Attention,
    views: Views,
    device: &Device,
) -> Result<candle_core::Tensor> {
    if let ([model], true) = (members, views.is_single()) {
        let input = Batch::from_bundles(chunk, device)?;
        return Ok(member_forward(model, &input, attention)?.detach());
    }
    let mut sum: Option<candle_core::Tensor> = None;
    for k in 0..views.count() {
        // One view (an ensemble as given): no copies of the meshes.
        let input = if views.is_single() {
            Batch::from_bundles(chunk, device)?
        } else {
            let copies: Vec<Bundle> = chunk.iter().map(|b| views.view(b, k)).collect();
            let refs: Vec<&Bundle> = copies.iter().collect();
            Batch::from_bundles(&refs, device)?
        };
        for model in members {
            let logits = member_forward(model, &input, attention)?;
            let p = candle_nn::ops::softmax_last_dim(&logits.detach())?;
            sum = Some(match sum {
                None => p,
                Some(s) => (s + p)?,
            });
        }
    }
    let passes = views.count() * members.len();
    let mean = sum
        .ok_or_else(|| Error::invalid("an ensemble without members"))?
        .affine(1.0 / passes as f64, 0.0)?;
    // A probability that underflowed to 0 would give an infinite loss.
    Ok(mean.maximum(1e-30f64)?.log()?)
}

/// logits: [B, N, C] of one model in eval mode. An ensemble's member prepared without --hks
/// reads the columns before the signature's (the bundles carry the most any member reads).
fn member_forward(model: &MeT, input: &Batch, attention: Attention) -> Result<candle_core::Tensor> {
    let width = model.config().in_dim;
    if width == input.features.dim(2)? {
        return Ok(model.forward(input, attention, false)?);
    }
    Ok(model.forward(&input.with_feature_width(width)?, attention, false)?)
}

/// signs: [E], the `k`-th sign pattern of `e` eigenvector columns: pattern 0 keeps every sign,
/// an odd pattern is the negation of the even one before it (so an even count of patterns
/// gives each column each sign equally often), and an even pattern 2m > 0 is drawn at random
/// from a generator seeded with m (the same patterns on every run and machine).
pub fn sign_pattern(k: usize, e: usize) -> Vec<f32> {
    let base: Vec<f32> = if k / 2 == 0 {
        vec![1.0; e]
    } else {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64((k / 2) as u64);
        (0..e)
            .map(|_| if rng.random_bool(0.5) { -1.0 } else { 1.0 })
            .collect()
    };
    if k % 2 == 1 {
        base.into_iter().map(|s| -s).collect()
    } else {
        base
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patterns_start_as_given_and_come_in_opposite_pairs() {
        assert_eq!(sign_pattern(0, 3), vec![1.0; 3]);
        assert_eq!(sign_pattern(1, 3), vec![-1.0; 3]);
        for m in 1..5 {
            let even = sign_pattern(2 * m, 16);
            let odd = sign_pattern(2 * m + 1, 16);
            assert!(even.iter().zip(&odd).all(|(a, b)| *a == -*b));
            assert_eq!(even, sign_pattern(2 * m, 16), "not reproducible");
        }
        // Random patterns differ from each other and from all-plus.
        assert_ne!(sign_pattern(2, 16), sign_pattern(4, 16));
        assert_ne!(sign_pattern(2, 16), vec![1.0; 16]);
    }

    #[test]
    fn views_flip_only_the_eigenvector_columns_and_turn_only_with_headings() {
        let b = crate::bundle::tests::strip_bundle();
        let d = b.feature_dim();
        let e = b.meta.eigenvectors;
        assert!(e > 0, "the strip bundle needs eigenvector columns");
        let views = Views {
            headings: 2,
            sign_flips: 2,
        };
        assert_eq!(views.count(), 4);
        let same = views.view(&b, 0);
        assert_eq!(same.features, b.features);
        let flipped = views.view(&b, 1);
        let turned = views.view(&b, 2);
        let f = b.meta.num_faces.min(b.n);
        for i in 0..f {
            let (old, new) = (
                &b.features[i * d..(i + 1) * d],
                &flipped.features[i * d..(i + 1) * d],
            );
            assert_eq!(old[..12], new[..12]);
            for j in 0..e {
                assert_eq!(new[12 + j], -old[12 + j]);
            }
            assert_eq!(old[12 + e..], new[12 + e..]);
            let t = &turned.features[i * d..(i + 1) * d];
            // 180 degrees about y: x and z negate, y and the eigenvectors stay.
            assert!((t[0] + old[0]).abs() < 1e-5 && (t[1] - old[1]).abs() < 1e-5);
            assert_eq!(old[12..], t[12..]);
        }
    }

    #[test]
    fn counts_out_of_range_are_refused_naming_the_flag() {
        let bad = Views {
            headings: 1,
            sign_flips: 0,
        };
        assert!(bad
            .check()
            .unwrap_err()
            .to_string()
            .contains("--sign-flips 0"));
        let bad = Views {
            headings: MAX_VIEWS + 1,
            sign_flips: 1,
        };
        assert!(bad.check().unwrap_err().to_string().contains("--headings"));
        assert!(Views::default().check().is_ok());
    }
}
