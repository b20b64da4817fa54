//! `--smooth`: the model's class probabilities averaged over the mesh surface before the labels
//! are read off, so that a face agrees with its neighbours unless the model is sure of it.
//! Each step moves every face's probabilities half-way to the mean of its dual-graph
//! neighbours' (weighted by their area); with `--smooth-crease S` a neighbour across a fold
//! weighs less, exp(-(1 - n_i . n_j) / S), so labels spread along a part and stop at the creases
//! between parts. The step counts of the built-in models were chosen on validation (README).
//! With `--cut W` the labels are then read off a minimum cut ([`crate::graphcut`]), which
//! uses the same crease factor.
//!
//! Written by hand: a few lines of neighbour averaging that no mesh crate offers on this graph.

use crate::bundle::Bundle;
use crate::error::{Error, Result};

/// The most `--smooth` steps accepted (each one pass over the faces).
pub const MAX_STEPS: usize = 1024;

/// The largest `--cut` weight accepted (far past the point where every face takes one label).
pub const MAX_CUT: f64 = 1e6;

/// How the probabilities are smoothed; the default does nothing.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Smoothing {
    /// Steps (0: none).
    pub steps: usize,
    /// The crease scale S (`None`: neighbours weigh by area only).
    pub crease: Option<f64>,
    /// `--cut W`: labels from the Potts energy of [`crate::graphcut`] with boundary weight W,
    /// after the steps (`None`: each face's most probable class).
    pub cut: Option<f64>,
    /// `--cut-convex F`: in the cut's crease factor a convex fold counts F times its angle, so
    /// boundaries keep to concave folds, where parts meet (`None`: 1, every fold alike).
    pub cut_convex: Option<f64>,
}

/// The smoothing flags of `met eval` and `met predict`; each left out takes the model's default.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct SmoothArgs {
    /// Smooth the class probabilities over the mesh surface in K steps before reading off the
    /// labels (each step moves a face's probabilities half-way to its neighbours' mean; 0:
    /// none). [default: the built-in model's (see `met models`), else 0]
    #[arg(long, value_name = "K")]
    pub smooth: Option<usize>,
    /// With --smooth: a neighbour across a fold weighs exp(-(1 - cos angle) / S), so labels
    /// stop at creases; with --cut, a boundary along a fold costs that much less; 0: none.
    /// [default: the built-in model's, else none: weights by area only]
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub smooth_crease: Option<f64>,
    /// Read the labels off as the minimum of a Potts energy over the mesh (after --smooth):
    /// a face's cost of a class is -ln of its probability times its area, a boundary's W times
    /// its length (times the --smooth-crease factor), so parts end where the cut is short and
    /// folded; 0: none. [default: the built-in model's, else none: each face's most probable
    /// class]
    #[arg(long, value_name = "W", allow_negative_numbers = true)]
    pub cut: Option<f64>,
    /// With --cut and --smooth-crease: a convex fold counts F times its angle (0 to 1), so part
    /// boundaries keep to concave folds, where parts meet. [default: the built-in model's, else
    /// 1: convex and concave folds alike]
    #[arg(long, value_name = "F", allow_negative_numbers = true)]
    pub cut_convex: Option<f64>,
}

impl Smoothing {
    /// Refuse a step count over [`MAX_STEPS`], a crease scale that is not a positive number,
    /// a cut weight outside (0, [`MAX_CUT`]] and a convex factor outside [0, 1].
    pub fn check(&self) -> Result<()> {
        if self.steps > MAX_STEPS {
            return Err(Error::invalid(format!(
                "--smooth {} is over the most steps accepted, {MAX_STEPS}",
                self.steps
            )));
        }
        if let Some(s) = self.crease.filter(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(Error::invalid(format!(
                "--smooth-crease {s} must be a positive number (0: none)"
            )));
        }
        if let Some(w) = self.cut.filter(|w| !(*w > 0.0 && *w <= MAX_CUT)) {
            return Err(Error::invalid(format!(
                "--cut {w} must be a number in (0, {MAX_CUT}] (0: none)"
            )));
        }
        if let Some(f) = self.cut_convex.filter(|f| !(0.0..=1.0).contains(f)) {
            return Err(Error::invalid(format!(
                "--cut-convex {f} must be a number in [0, 1]"
            )));
        }
        Ok(())
    }

    /// The flags of the command line over the model's defaults, [`Smoothing::check`]ed;
    /// `--smooth-crease 0` and `--cut 0` turn a default crease and cut off.
    pub fn with_flags(self, flags: &SmoothArgs) -> Result<Self> {
        let how = Self {
            steps: flags.smooth.unwrap_or(self.steps),
            crease: zero_is_off(flags.smooth_crease, self.crease),
            cut: zero_is_off(flags.cut, self.cut),
            cut_convex: flags.cut_convex.or(self.cut_convex),
        };
        how.check()?;
        Ok(how)
    }
}

/// A flag over a model's default, where 0 turns the default off.
fn zero_is_off(flag: Option<f64>, default: Option<f64>) -> Option<f64> {
    match flag {
        Some(0.0) => None,
        Some(v) => Some(v),
        None => default,
    }
}

/// [`smooth`] each mesh of a batch: probs [B][rows][classes], one `bundles` entry per mesh.
pub fn smooth_each(probs: &mut [Vec<Vec<f32>>], bundles: &[&Bundle], how: &Smoothing) {
    diffuse_each(probs, bundles, how);
    cut_each(probs, bundles, how);
}

/// The averaging steps of [`smooth_each`] alone (no cut): the probabilities the cut reads.
pub fn diffuse_each(probs: &mut [Vec<Vec<f32>>], bundles: &[&Bundle], how: &Smoothing) {
    for (p, b) in probs.iter_mut().zip(bundles) {
        diffuse(p, b, how);
    }
}

/// The cut of [`smooth_each`] alone (nothing without `--cut`), after [`diffuse_each`].
pub fn cut_each(probs: &mut [Vec<Vec<f32>>], bundles: &[&Bundle], how: &Smoothing) {
    for (p, b) in probs.iter_mut().zip(bundles) {
        cut(p, b, how);
    }
}

/// Smooth `probs` ([rows >= faces][classes], the rows of `bundle`) in place; padding rows are
/// left as they are.
pub fn smooth(probs: &mut [Vec<f32>], bundle: &Bundle, how: &Smoothing) {
    diffuse(probs, bundle, how);
    cut(probs, bundle, how);
}

/// With `--cut`: the cut's labels imposed on `probs` ([`impose`]).
fn cut(probs: &mut [Vec<f32>], bundle: &Bundle, how: &Smoothing) {
    if let Some(weight) = how.cut {
        let fold = crate::graphcut::Fold {
            crease: how.crease,
            convex: how.cut_convex.unwrap_or(1.0),
        };
        let labels = crate::graphcut::cut_labels(probs, bundle, weight, fold);
        impose(probs, &labels);
    }
}

/// Whether [`smooth`] changes anything.
pub fn is_active(how: &Smoothing) -> bool {
    how.steps > 0 || how.cut.is_some()
}

/// Make `labels` each row's most probable class by swapping its probability with the
/// row's largest: the row keeps its values (and its sum), and every reader of the
/// probabilities (labels, confidence, the up choice) sees the cut's labels.
fn impose(probs: &mut [Vec<f32>], labels: &[u32]) {
    for (row, &l) in probs.iter_mut().zip(labels) {
        let l = l as usize;
        let top = crate::data::argmax(row) as usize;
        row.swap(top, l);
        // Readers take the first of equal largest values: a tie before `l` would win.
        if row[..l].iter().any(|&p| p >= row[l]) {
            row[l] = row[l].next_up();
        }
    }
}

/// The `how.steps` averaging steps.
fn diffuse(probs: &mut [Vec<f32>], bundle: &Bundle, how: &Smoothing) {
    if how.steps == 0 {
        return;
    }
    let f = bundle.num_faces().min(probs.len());
    let weights = neighbour_weights(bundle, f, how.crease);
    let mut next = probs[..f].to_vec();
    for _ in 0..how.steps {
        for (i, out) in next.iter_mut().enumerate() {
            let row = &weights[i];
            if row.is_empty() {
                continue;
            }
            for (c, o) in out.iter_mut().enumerate() {
                let mean: f32 = row.iter().map(|&(j, w)| w * probs[j][c]).sum();
                *o = 0.5 * probs[i][c] + 0.5 * mean;
            }
        }
        for (p, n) in probs.iter_mut().zip(&next) {
            p.copy_from_slice(n);
        }
    }
}

/// Per real face: its real neighbours and their weights, summing to 1 (empty: no neighbour
/// of positive weight).
fn neighbour_weights(bundle: &Bundle, faces: usize, crease: Option<f64>) -> Vec<Vec<(usize, f32)>> {
    (0..faces)
        .map(|i| {
            let mut row: Vec<(usize, f32)> = bundle.neighbors[i * bundle.k..(i + 1) * bundle.k]
                .iter()
                .filter_map(|&j| usize::try_from(j).ok().filter(|&j| j < faces))
                .map(|j| {
                    // In f32: the precision the built-in models' defaults were chosen and scored in.
                    let fold =
                        crease.map_or(1.0, |s| (-(1.0 - bundle.normal_cos(i, j)) / s as f32).exp());
                    (j, bundle.area[j] * fold)
                })
                .filter(|&(_, w)| w > 0.0 && w.is_finite())
                .collect();
            let total: f32 = row.iter().map(|&(_, w)| w).sum();
            if total > 0.0 {
                row.iter_mut().for_each(|(_, w)| *w /= total);
            } else {
                row.clear();
            }
            row
        })
        .collect()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A strip of four faces in a row (0-1-2-3), equal areas; faces 0..2 flat, face 3 folded
    /// by 90 degrees; feature rows hold only the normals.
    pub(crate) fn strip() -> Bundle {
        let mut b = crate::bundle::tests::strip_bundle();
        let (n, k, d) = (4usize, 3usize, 12usize);
        b.n = n;
        b.k = k;
        b.meta.num_faces = n;
        b.meta.eigenvectors = 0;
        b.features = vec![0.0; n * d];
        for i in 0..n {
            let normal = if i == 3 {
                [1.0, 0.0, 0.0]
            } else {
                [0.0, 0.0, 1.0]
            };
            b.features[i * d + 9..i * d + 12].copy_from_slice(&normal);
        }
        b.neighbors = vec![-1; n * k];
        for i in 0..n {
            let mut s = 0;
            for j in [i.wrapping_sub(1), i + 1] {
                if j < n {
                    b.neighbors[i * k + s] = j as i64;
                    s += 1;
                }
            }
        }
        b.area = vec![1.0; n];
        b
    }

    /// Probabilities of the four faces of [`strip`], two classes.
    fn rows(r: [[f32; 2]; 4]) -> Vec<Vec<f32>> {
        r.iter().map(|row| row.to_vec()).collect()
    }

    fn steps(steps: usize, crease: Option<f64>) -> Smoothing {
        Smoothing {
            steps,
            crease,
            ..Smoothing::default()
        }
    }

    #[test]
    fn no_steps_change_nothing() {
        let b = strip();
        let mut p = rows([[1.0, 0.0], [0.0, 1.0], [1.0, 0.0], [1.0, 0.0]]);
        let before = p.clone();
        smooth(&mut p, &b, &Smoothing::default());
        assert_eq!(p, before);
    }

    #[test]
    fn one_step_moves_half_way_to_the_neighbours_mean() {
        let b = strip();
        let mut p = rows([[1.0, 0.0], [0.0, 1.0], [1.0, 0.0], [1.0, 0.0]]);
        let how = steps(1, None);
        smooth(&mut p, &b, &how);
        // face 1: half its own (0, 1), half the mean of faces 0 and 2, (1, 0)
        assert_eq!(p[1], vec![0.5, 0.5]);
        // face 0: half (1, 0), half face 1's (0, 1)
        assert_eq!(p[0], vec![0.5, 0.5]);
        // face 2: half (1, 0), half the mean of (0, 1) and (1, 0)
        assert_eq!(p[2], vec![0.75, 0.25]);
        for row in &p {
            assert!((row.iter().sum::<f32>() - 1.0).abs() < 1e-6);
        }
    }

    #[test]
    fn a_lone_wrong_face_takes_its_neighbours_label() {
        let b = strip();
        let mut p = rows([[0.9, 0.1], [0.4, 0.6], [0.9, 0.1], [0.9, 0.1]]);
        smooth(&mut p, &b, &steps(2, None));
        assert!(p[1][0] > p[1][1], "{:?}", p[1]);
    }

    #[test]
    fn a_crease_holds_labels_back() {
        let b = strip();
        let start = rows([[1.0, 0.0], [1.0, 0.0], [1.0, 0.0], [0.0, 1.0]]);
        let (mut flat, mut creased) = (start.clone(), start);
        smooth(&mut flat, &b, &steps(4, None));
        let how = steps(4, Some(0.1));
        smooth(&mut creased, &b, &how);
        // Face 2 hardly hears face 3 across the 90-degree fold (face 3, whose one neighbour
        // is face 2, is pulled either way: the weights of a face sum to 1).
        assert!(flat[2][1] > 0.1, "{:?}", flat[2]);
        assert!(creased[2][1] < 0.01, "{:?}", creased[2]);
    }

    #[test]
    fn imposed_labels_are_each_rows_largest_even_from_a_tie() {
        let mut p = vec![vec![0.5, 0.5], vec![0.2, 0.8], vec![0.7, 0.3]];
        impose(&mut p, &[1, 0, 0]);
        assert!(p[0][1] > p[0][0], "{:?}", p[0]);
        assert_eq!(p[1], vec![0.8, 0.2]);
        assert_eq!(p[2], vec![0.7, 0.3]);
    }

    fn cut(w: Option<f64>) -> SmoothArgs {
        SmoothArgs {
            cut: w,
            ..SmoothArgs::default()
        }
    }

    #[test]
    fn bad_settings_are_refused() {
        let too_many = steps(MAX_STEPS + 1, None);
        assert!(too_many.check().is_err());
        for s in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(steps(1, Some(s)).check().is_err(), "{s}");
        }
        assert!(steps(8, Some(0.1)).check().is_ok());
        for w in [-1.0, f64::NAN, f64::INFINITY, MAX_CUT * 2.0] {
            let how = Smoothing::default().with_flags(&cut(Some(w)));
            assert!(how.is_err(), "{w}");
        }
        let default_cut = Smoothing {
            cut: Some(4.0),
            ..Smoothing::default()
        };
        assert_eq!(default_cut.with_flags(&cut(Some(0.0))).unwrap().cut, None);
        assert_eq!(default_cut.with_flags(&cut(None)).unwrap().cut, Some(4.0));
        assert_eq!(
            default_cut.with_flags(&cut(Some(1.0))).unwrap().cut,
            Some(1.0)
        );
        for f in [-0.1, 1.5, f64::NAN] {
            let flags = SmoothArgs {
                cut_convex: Some(f),
                ..cut(Some(1.0))
            };
            assert!(Smoothing::default().with_flags(&flags).is_err(), "{f}");
        }
        let flags = SmoothArgs {
            cut_convex: Some(0.2),
            ..SmoothArgs::default()
        };
        let how = default_cut.with_flags(&flags).unwrap();
        assert_eq!((how.cut, how.cut_convex), (Some(4.0), Some(0.2)));
        let creased = Smoothing {
            crease: Some(0.3),
            ..default_cut
        };
        let flags = |s| SmoothArgs {
            smooth_crease: s,
            ..SmoothArgs::default()
        };
        assert_eq!(creased.with_flags(&flags(Some(0.0))).unwrap().crease, None);
        assert_eq!(creased.with_flags(&flags(None)).unwrap().crease, Some(0.3));
        assert!(creased.with_flags(&flags(Some(-0.3))).is_err());
    }
}
