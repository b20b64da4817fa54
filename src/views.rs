//! Test-time views of a mesh: the copies whose class probabilities `met eval` and `met predict`
//! average (`--headings`, `--sign-flips`, `--mirror`). A model trained with random headings and
//! random eigenvector signs should not depend on either; averaging over several of each takes
//! out what it still does. A mirror image of a chair, a vase or a body is one too, of the same
//! parts (no data set here tells left from right).

use crate::bundle::Bundle;
use crate::model::{Attention, Batch, MeT};
use crate::{Error, Result};
use candle_core::Device;
use rand::{Rng, SeedableRng};

/// The most `--headings` or `--sign-flips` accepted: each is a forward pass of every mesh.
pub const MAX_VIEWS: usize = 64;

/// The most `--stretches`: 9 reach 0.6 and 1.4 times the height ([`up_stretch`]).
pub const MAX_STRETCHES: usize = 9;

/// Step between `--stretches` views: each pair is 10% taller and shorter than the one before.
const STRETCH_STEP: f32 = 0.1;

/// Which copies of each mesh are labelled: every heading with every sign pattern, each also
/// mirrored with `mirror`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Views {
    /// Headings about the up axis: 0, 360/K, 2 x 360/K, ... degrees (1: as given).
    pub headings: usize,
    /// Sign patterns of the Laplacian eigenvector columns ([`sign_pattern`]; 1: as given).
    pub sign_flips: usize,
    /// Heights along the up axis ([`up_stretch`]; 1: as given).
    pub stretches: usize,
    /// Each of those views also mirrored ([`crate::augment::mirror`]): twice the passes.
    pub mirror: bool,
}

/// The view flags of `met eval` and `met predict`; each left out takes the model's default.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ViewArgs {
    /// Label each mesh with the mean of the model's class probabilities over this many
    /// headings about the up axis (0, 360/K, 2 x 360/K, ... degrees; K forward passes): labels
    /// that do not depend on which way the mesh faces. [default: the built-in model's (4 for
    /// human), else 1]
    #[arg(long, value_name = "K")]
    pub headings: Option<usize>,
    /// Label each mesh with the mean of the class probabilities over K sign patterns of its
    /// Laplacian eigenvectors, whose signs are arbitrary (as given, all negated, then random
    /// patterns and their negations; K forward passes per heading). [default: the built-in
    /// model's (see `met models`), else 1]
    #[arg(long, value_name = "K")]
    pub sign_flips: Option<usize>,
    /// Label each mesh with the mean of the class probabilities over K heights: as given, then
    /// stretched along the up axis by 1.1, 0.9, 1.2, 0.8, ... (K forward passes per heading):
    /// labels that depend less on a body's or an object's proportions. [default: the built-in
    /// model's, else 1; at most 9]
    #[arg(long, value_name = "K")]
    pub stretches: Option<usize>,
    /// Also label each view mirrored (x -> -x; a mirror image holds the same parts) and
    /// average over both: twice the forward passes. [default: the built-in model's, else
    /// false; `--mirror=false` turns a default off]
    #[arg(
        long,
        num_args = 0..=1,
        require_equals = true,
        default_missing_value = "true",
        value_name = "BOOL"
    )]
    pub mirror: Option<bool>,
}

impl Default for Views {
    /// The mesh as given: one forward pass.
    fn default() -> Self {
        Self {
            headings: 1,
            sign_flips: 1,
            stretches: 1,
            mirror: false,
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
        let k = self.stretches;
        if k == 0 || k > MAX_STRETCHES {
            return Err(Error::invalid(format!(
                "--stretches {k}: give 1 to {MAX_STRETCHES}"
            )));
        }
        Ok(())
    }

    /// These views with the flags given (`--headings`, `--sign-flips`, `--mirror`) in place of
    /// their own, checked.
    pub fn with_flags(self, flags: &ViewArgs) -> Result<Self> {
        let views = Self {
            headings: flags.headings.unwrap_or(self.headings),
            sign_flips: flags.sign_flips.unwrap_or(self.sign_flips),
            stretches: flags.stretches.unwrap_or(self.stretches),
            mirror: flags.mirror.unwrap_or(self.mirror),
        };
        views.check()?;
        Ok(views)
    }

    /// Forward passes per mesh and model.
    pub fn count(&self) -> usize {
        self.unmirrored() * if self.mirror { 2 } else { 1 }
    }

    /// Views before mirroring: every heading with every height and sign pattern.
    fn unmirrored(&self) -> usize {
        self.headings.max(1) * self.stretches.max(1) * self.sign_flips.max(1)
    }

    /// Whether the mesh as given is the only view.
    pub fn is_single(&self) -> bool {
        self.count() == 1
    }

    /// View `k` (0 .. [`Views::count`]) of `bundle`: with j = k mod (headings x stretches x
    /// sign_flips), heading `j / (stretches x sign_flips)`, then height and sign pattern,
    /// mirrored for the second half.
    pub fn view(&self, bundle: &Bundle, k: usize) -> Bundle {
        let (mirrored, j) = (k >= self.unmirrored(), k % self.unmirrored());
        let flips = self.sign_flips.max(1);
        let per_heading = flips * self.stretches.max(1);
        let (heading, height, pattern) = (j / per_heading, j % per_heading / flips, j % flips);
        let mut b = bundle.clone();
        if mirrored {
            crate::augment::mirror(&mut b);
        }
        if height > 0 {
            crate::augment::stretch(&mut b, [1.0, up_stretch(height), 1.0]);
        }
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

/// logits: [B, N, C] of one model in eval mode. An ensemble's member prepared with fewer
/// eigenvectors or without --hks reads the first columns (the bundles carry the most any
/// member reads; ensemble.rs).
fn member_forward(model: &MeT, input: &Batch, attention: Attention) -> Result<candle_core::Tensor> {
    let width = model.config().in_dim;
    if width == input.features.dim(2)? {
        return Ok(model.forward(input, attention, false)?);
    }
    Ok(model.forward(&input.with_feature_width(width)?, attention, false)?)
}

/// The factor of height view `k` along the up axis: 1 for view 0, then 1.1, 0.9, 1.2, 0.8, ...
/// (pairs 10% apart, so an odd count is as often taller as shorter).
pub fn up_stretch(k: usize) -> f32 {
    let step = STRETCH_STEP * k.div_ceil(2) as f32;
    if k % 2 == 1 {
        1.0 + step
    } else {
        1.0 - step
    }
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
            stretches: 1,
            mirror: false,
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
            stretches: 1,
            mirror: true,
        };
        assert!(bad
            .check()
            .unwrap_err()
            .to_string()
            .contains("--sign-flips 0"));
        let bad = Views {
            headings: MAX_VIEWS + 1,
            sign_flips: 1,
            stretches: 1,
            mirror: false,
        };
        assert!(bad.check().unwrap_err().to_string().contains("--headings"));
        let bad = Views {
            stretches: MAX_STRETCHES + 1,
            ..Views::default()
        };
        assert!(bad
            .check()
            .unwrap_err()
            .to_string()
            .contains("--stretches 10"));
        assert!(Views::default().check().is_ok());
    }

    /// Height views: the up coordinate of every corner scaled by 1, 1.1, 0.9 in turn, the
    /// others as given (the normals follow, [`crate::augment::stretch`]), inside each heading.
    #[test]
    fn stretch_views_scale_only_the_height_and_come_between_headings() {
        assert_eq!([0, 1, 2, 3, 4].map(up_stretch), [1.0, 1.1, 0.9, 1.2, 0.8]);
        let b = crate::bundle::tests::strip_bundle();
        let views = Views {
            headings: 2,
            stretches: 3,
            ..Views::default()
        };
        assert_eq!(views.count(), 6);
        let d = b.feature_dim();
        for (k, factor) in [(0, 1.0), (1, 1.1), (2, 0.9)] {
            let v = views.view(&b, k);
            for i in 0..b.meta.num_faces {
                let (old, new) = (
                    &b.features[i * d..(i + 1) * d],
                    &v.features[i * d..(i + 1) * d],
                );
                for c in 0..3 {
                    assert!((new[3 * c + 1] - factor * old[3 * c + 1]).abs() < 1e-6);
                    assert_eq!((new[3 * c], new[3 * c + 2]), (old[3 * c], old[3 * c + 2]));
                }
                assert_eq!(old[12..], new[12..]);
            }
        }
        // View 3 is the second heading as given: turned, not stretched.
        let turned = views.view(&b, 3);
        assert_eq!(turned.features[1], b.features[1]);
        assert!((turned.features[0] + b.features[0]).abs() < 1e-5);
    }

    /// (v1 - v0) x (v2 - v0) . n of a feature row: its winding about its normal.
    fn winding(row: &[f32]) -> f32 {
        let v = |k: usize| [row[3 * k], row[3 * k + 1], row[3 * k + 2]];
        let (a, b, c) = (v(0), v(1), v(2));
        let (e1, e2) = (
            [0, 1, 2].map(|i| b[i] - a[i]),
            [0, 1, 2].map(|i| c[i] - a[i]),
        );
        let cross = [
            e1[1] * e2[2] - e1[2] * e2[1],
            e1[2] * e2[0] - e1[0] * e2[2],
            e1[0] * e2[1] - e1[1] * e2[0],
        ];
        (0..3).map(|i| cross[i] * row[9 + i]).sum()
    }

    #[test]
    fn mirrored_views_are_the_second_half_and_keep_the_winding() {
        let b = crate::bundle::tests::strip_bundle();
        let d = b.feature_dim();
        let views = Views {
            headings: 2,
            sign_flips: 1,
            stretches: 1,
            mirror: true,
        };
        assert_eq!(views.count(), 4);
        let (plain, turned) = (views.view(&b, 0), views.view(&b, 1));
        assert_eq!(plain.features, b.features);
        let (mirrored, mirrored_turned) = (views.view(&b, 2), views.view(&b, 3));
        let mut twice = mirrored.clone();
        crate::augment::mirror(&mut twice);
        assert_eq!(
            twice.features, b.features,
            "mirroring twice is the identity"
        );
        let f = b.meta.num_faces.min(b.n);
        for i in 0..f {
            let r = i * d..(i + 1) * d;
            let (old, m) = (&b.features[r.clone()], &mirrored.features[r.clone()]);
            // x negated, v1 and v2 swapped, y and z kept, the columns after the normal kept.
            assert_eq!(
                (m[0], m[3], m[6], m[9]),
                (-old[0], -old[6], -old[3], -old[9])
            );
            assert_eq!((m[1], m[4], m[7], m[10]), (old[1], old[7], old[4], old[10]));
            assert_eq!(m[12..], old[12..]);
            let w = winding(old);
            assert!(w != 0.0 && w.signum() == winding(m).signum(), "face {i}");
            // The turned copy mirrored: 180 degrees about y then x -> -x is z -> -z.
            let (t, mt) = (&turned.features[r.clone()], &mirrored_turned.features[r]);
            assert!((mt[0] + t[0]).abs() < 1e-6 && (mt[9] + t[9]).abs() < 1e-6);
        }
    }
}
