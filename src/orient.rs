//! Which way is up. A mesh file may use any signed coordinate axis as up (OBJ/glTF y, STL/CAD
//! z, some scanners x, or a model upside down); the built-in models were trained y-up.
//! [`Up`] names the six and turns each to +y; `--up axes` ([`most_confident`]) labels a mesh
//! in all six and keeps the orientation the model is most sure of ([`up_score`]), and `--up
//! auto` also tries the mesh's principal axes where they are not file axes ([`candidates`]),
//! for a mesh stood on no axis at all (a tilted scan, a body in a diagonal pose). An upright
//! model labels an upside-down or lying body with much flatter probabilities than the upright
//! one, or, where the model knows its classes' share of the training meshes' area, with parts
//! of the wrong sizes.

/// Rotations (row-major, det +1: no mirror) that turn each signed axis to +y, in the order
/// [`Up::ALL`] lists them. `--rotate axes` draws from this table by index, so its order is
/// part of every run's random stream: do not reorder.
pub const TO_Y_UP: [[[f32; 3]; 3]; 6] = [
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
    [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]],
    [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
    [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
    [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]],
    [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]],
];

/// A signed coordinate axis of a mesh file that points up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Up {
    PosY,
    NegY,
    NegX,
    PosX,
    NegZ,
    PosZ,
}

impl Up {
    /// Every candidate; +y first, so that a tie keeps the file's own frame.
    pub const ALL: [Up; 6] = [Up::PosY, Up::NegY, Up::NegX, Up::PosX, Up::NegZ, Up::PosZ];

    /// The rotation that turns this axis to +y: v -> R v.
    pub fn to_y_up(self) -> [[f32; 3]; 3] {
        TO_Y_UP[self as usize]
    }

    /// "+y", "-z", ...
    pub fn name(self) -> &'static str {
        ["+y", "-y", "-x", "+x", "-z", "+z"][self as usize]
    }

    /// The axis [`Up::name`] calls `name`.
    pub fn from_name(name: &str) -> Option<Up> {
        Up::ALL.into_iter().find(|u| u.name() == name)
    }
}

/// A way up that `--up auto` tries: a direction of the file's frame and the rotation that
/// turns it to +y. Either one of the six signed axes ([`Up`]) or a principal axis of the
/// surface ([`principal_axes`]), for a mesh that is not stood on any axis (a tilted scan, a
/// body in a diagonal pose).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    /// The file direction turned to +y (unit length).
    pub up: [f64; 3],
    /// v -> R v (row-major, det +1) turns `up` to +y.
    pub to_y_up: [[f32; 3]; 3],
    /// The signed axis `up` is, if it is one.
    pub axis: Option<Up>,
}

/// A principal axis within this angle of a signed file axis is no candidate of its own: the
/// axis is tried already, and a file's axes are the usual reason a mesh is upright.
pub const PRINCIPAL_AXIS_MIN_DEGREES: f64 = 15.0;

impl Candidate {
    pub fn axis(up: Up) -> Candidate {
        // R turns `up` to +y, so `up` = R^T y: the second row of R.
        let r = up.to_y_up();
        Candidate {
            up: r[1].map(f64::from),
            to_y_up: r,
            axis: Some(up),
        }
    }

    /// The candidate that turns the unit vector `up` to +y by the shortest rotation (by half a
    /// turn about x for -y).
    pub fn direction(up: [f64; 3]) -> Candidate {
        let [x, y, z] = up;
        // Rodrigues: axis k = up x y / |up x y| = (-z, 0, x) / s, angle with cos = y, sin = s.
        let s = (x * x + z * z).sqrt();
        let to_y_up = if s < 1e-9 {
            if y > 0.0 {
                Up::PosY.to_y_up()
            } else {
                Up::NegY.to_y_up()
            }
        } else {
            let (kx, kz, c) = (-z / s, x / s, y);
            let k = [[0.0, -kz, 0.0], [kz, 0.0, -kx], [0.0, kx, 0.0]];
            let kk = |i: usize, j: usize| (0..3).map(|m| k[i][m] * k[m][j]).sum::<f64>();
            let id = |i: usize, j: usize| if i == j { 1.0 } else { 0.0 };
            [0, 1, 2]
                .map(|i| [0, 1, 2].map(|j| (id(i, j) + s * k[i][j] + (1.0 - c) * kk(i, j)) as f32))
        };
        Candidate {
            up,
            to_y_up,
            axis: None,
        }
    }

    /// "+y", "-z", ... for a signed axis; "[x, y, z]" (3 decimals) for any other direction.
    pub fn name(&self) -> String {
        match self.axis {
            Some(u) => u.name().to_string(),
            None => {
                // Rounded first, so that a tiny negative component reads 0.000, not -0.000.
                let [x, y, z] = self.up.map(|c| (c * 1000.0).round() / 1000.0 + 0.0);
                format!("[{x:.3}, {y:.3}, {z:.3}]")
            }
        }
    }

    /// The candidate [`Candidate::name`] calls `name`.
    pub fn from_name(name: &str) -> Option<Candidate> {
        if let Some(u) = Up::from_name(name) {
            return Some(Candidate::axis(u));
        }
        let inner = name.strip_prefix('[')?.strip_suffix(']')?;
        let v: Vec<f64> = inner
            .split(',')
            .map(|t| t.trim().parse::<f64>())
            .collect::<std::result::Result<_, _>>()
            .ok()?;
        let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        (v.len() == 3 && norm.is_finite() && norm > 0.0)
            .then(|| Candidate::direction([v[0] / norm, v[1] / norm, v[2] / norm]))
    }

    /// `v` turned so that `up` points along +y.
    pub fn apply(&self, v: [f64; 3]) -> [f64; 3] {
        let r = self.to_y_up.map(|row| row.map(f64::from));
        [0, 1, 2].map(|i| r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2])
    }
}

/// What `--up auto` tries on a mesh with these faces: the six signed axes, then both signs of
/// each principal axis of the surface that lies at least [`PRINCIPAL_AXIS_MIN_DEGREES`] from
/// every signed axis (none for a mesh stood on its axes, up to six for a tilted one).
/// centroids: [faces][3]; area: [faces].
pub fn candidates(centroids: &[[f64; 3]], area: &[f32]) -> Vec<Candidate> {
    let mut out: Vec<Candidate> = Up::ALL.into_iter().map(Candidate::axis).collect();
    let min_cos = PRINCIPAL_AXIS_MIN_DEGREES.to_radians().cos();
    for a in principal_axes(centroids, area).into_iter().flatten() {
        let nearest = a.iter().map(|c| c.abs()).fold(0.0, f64::max);
        if nearest < min_cos {
            out.push(Candidate::direction(a));
            out.push(Candidate::direction(a.map(|c| -c)));
        }
    }
    out
}

/// The principal axes (unit, largest spread first) of points `centroids` ([faces][3]) weighted
/// by `area`: the eigenvectors of their weighted covariance; `None` without area. Each axis
/// points to the side holding more area beyond the weighted mean (a sign for stable output).
pub fn principal_axes(centroids: &[[f64; 3]], area: &[f32]) -> Option<[[f64; 3]; 3]> {
    let total: f64 = area.iter().map(|&a| a as f64).sum();
    if total.is_nan() || total <= 0.0 {
        return None;
    }
    let mut mean = [0.0; 3];
    for (c, &a) in centroids.iter().zip(area) {
        (0..3).for_each(|i| mean[i] += a as f64 * c[i] / total);
    }
    let mut cov = faer::Mat::<f64>::zeros(3, 3);
    for (c, &a) in centroids.iter().zip(area) {
        let d = [0, 1, 2].map(|i| c[i] - mean[i]);
        for i in 0..3 {
            for j in 0..3 {
                cov[(i, j)] += a as f64 * d[i] * d[j] / total;
            }
        }
    }
    let evd = cov.self_adjoint_eigen(faer::Side::Lower).ok()?;
    let u = evd.U();
    // faer sorts eigenvalues upwards: the largest spread is the last column.
    let axes = [2, 1, 0].map(|k| {
        let a = [u[(0, k)], u[(1, k)], u[(2, k)]];
        let beyond: f64 = centroids
            .iter()
            .zip(area)
            .map(|(c, &w)| {
                let t: f64 = (0..3).map(|i| (c[i] - mean[i]) * a[i]).sum();
                w as f64 * t.signum()
            })
            .sum();
        if beyond < 0.0 {
            a.map(|x| -x)
        } else {
            a
        }
    });
    axes.iter().flatten().all(|x| x.is_finite()).then_some(axes)
}

/// `--up`: which axis of the file points up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum UpAxis {
    /// y up (OBJ/glTF convention, the MeshCNN data sets).
    #[default]
    Y,
    /// z up (most STL and CAD exports).
    Z,
    /// Unknown: try +y, -y, +x, -x, +z and -z, and the surface's principal axes where they
    /// are not along those, keep the most confident labelling.
    Auto,
    /// One of the six signed axes, which is unknown: try each, keep the most confident.
    Axes,
}

impl UpAxis {
    /// The axis this names; `None` for auto.
    pub fn fixed(self) -> Option<Up> {
        match self {
            UpAxis::Y => Some(Up::PosY),
            UpAxis::Z => Some(Up::PosZ),
            UpAxis::Auto | UpAxis::Axes => None,
        }
    }

    /// The ways up this tries on `bundle` (one of [`candidates`], or the six signed axes for
    /// `Axes`); empty for a fixed axis.
    pub fn candidates(self, bundle: &crate::bundle::Bundle) -> Vec<Candidate> {
        match self {
            UpAxis::Y | UpAxis::Z => Vec::new(),
            UpAxis::Axes => Up::ALL.into_iter().map(Candidate::axis).collect(),
            UpAxis::Auto => {
                let f = bundle.num_faces();
                candidates(&face_centroids(bundle), &bundle.area[..f])
            }
        }
    }
}

/// The centroid of each real face of `bundle` (from its vertex features): [faces][3].
pub fn face_centroids(bundle: &crate::bundle::Bundle) -> Vec<[f64; 3]> {
    let d = bundle.feature_dim();
    bundle
        .features
        .chunks_exact(d)
        .take(bundle.num_faces())
        .map(|row| [0, 1, 2].map(|i| (row[i] + row[3 + i] + row[6 + i]) as f64 / 3.0))
        .collect()
}

/// `--up-score`: how `--up auto` rates each orientation's labelling.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum UpScore {
    /// The area-weighted mean top-class probability ([`confidence`]).
    #[default]
    Confidence,
    /// The same, less half the L1 distance between the class shares of the mesh's area and
    /// the model's `class_area` (the training meshes'): [`up_score`].
    Shares,
}

/// How sure a model is of a mesh's labels: the area-weighted mean, over the real faces, of
/// each face's largest class probability (1: every face certain; 1/C: no idea).
/// probs: [faces][classes]; area: [faces].
pub fn confidence(probs: &[Vec<f32>], area: &[f32]) -> f64 {
    let best: Vec<f32> = probs
        .iter()
        .map(|p| p.iter().copied().fold(0.0f32, f32::max))
        .collect();
    area_mean(&best, area)
}

/// The `area`-weighted mean of `values`, one per face (0 without area).
pub fn area_mean(values: &[f32], area: &[f32]) -> f64 {
    let total: f64 = area.iter().map(|&a| a as f64).sum();
    let sum: f64 = values
        .iter()
        .zip(area)
        .map(|(&v, &a)| v as f64 * a as f64)
        .sum();
    if total > 0.0 {
        sum / total
    } else {
        0.0
    }
}

/// How `--up auto` rates one orientation's labelling: its [`confidence`], less half the L1
/// distance between the share of the mesh's area each class got (`predicted`: [faces], `area`:
/// [faces]) and `class_area`, the classes' mean shares in the training meshes, where the model
/// has them. A body stood on its head is labelled with feet that are as large as the torso,
/// or none at all, however sure the model is of it; the distance is 0 for a labelling of the
/// training set's proportions and at most 2 (no class in common).
pub fn up_score(
    confidence: f64,
    predicted: &[u32],
    area: &[f32],
    class_area: Option<&[f64]>,
) -> f64 {
    let Some(prior) = class_area else {
        return confidence;
    };
    let Some(shares) = area_shares(predicted, area, prior.len()) else {
        return confidence;
    };
    let distance: f64 = shares.iter().zip(prior).map(|(s, p)| (s - p).abs()).sum();
    confidence - 0.5 * distance
}

/// Each of `classes` classes' share of the area of the faces labelled with one (`labels`:
/// [faces], `area`: [faces]; a label that is no class index, such as -1, counts for none);
/// `None` without such area.
pub fn area_shares<L: Copy + TryInto<usize>>(
    labels: &[L],
    area: &[f32],
    classes: usize,
) -> Option<Vec<f64>> {
    let mut shares = vec![0.0f64; classes];
    for (&c, &a) in labels.iter().zip(area) {
        if let Some(s) = c.try_into().ok().and_then(|c| shares.get_mut(c)) {
            *s += a as f64;
        }
    }
    let total: f64 = shares.iter().sum();
    (total > 0.0).then(|| shares.iter().map(|s| s / total).collect())
}

/// The index of the most confident of `scores` (the first on a tie).
pub fn most_confident(scores: &[f64]) -> usize {
    let mut best = 0;
    for (i, &s) in scores.iter().enumerate() {
        if s > scores[best] {
            best = i;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_axis_turns_to_plus_y_without_a_mirror() {
        let axis = |u: Up| match u {
            Up::PosY => [0.0, 1.0, 0.0],
            Up::NegY => [0.0, -1.0, 0.0],
            Up::PosX => [1.0, 0.0, 0.0],
            Up::NegX => [-1.0, 0.0, 0.0],
            Up::PosZ => [0.0, 0.0, 1.0],
            Up::NegZ => [0.0, 0.0, -1.0],
        };
        for u in Up::ALL {
            let c = Candidate::axis(u);
            assert_eq!(c.apply(axis(u)), [0.0, 1.0, 0.0], "{}", u.name());
            assert_eq!(det(&u.to_y_up()), 1.0, "{}", u.name());
        }
    }

    #[test]
    fn confidence_weights_faces_by_area() {
        let probs = vec![vec![1.0, 0.0], vec![0.5, 0.5]];
        assert!((confidence(&probs, &[1.0, 1.0]) - 0.75).abs() < 1e-12);
        assert!((confidence(&probs, &[3.0, 1.0]) - 0.875).abs() < 1e-12);
        assert_eq!(confidence(&probs, &[0.0, 0.0]), 0.0);
        assert_eq!(most_confident(&[0.5, 0.9, 0.9, 0.1]), 1);
    }

    #[test]
    fn up_score_takes_off_half_the_distance_to_the_class_shares() {
        // Faces of area 1, 1, 2: classes 0, 0, 1 hold half the area each.
        let (predicted, area) = ([0, 0, 1], [1.0, 1.0, 2.0]);
        assert_eq!(up_score(0.9, &predicted, &area, None), 0.9);
        let same = up_score(0.9, &predicted, &area, Some(&[0.5, 0.5]));
        assert!((same - 0.9).abs() < 1e-12);
        // Shares (0.5, 0.5) against (0.9, 0.1): L1 distance 0.8.
        let off = up_score(0.9, &predicted, &area, Some(&[0.9, 0.1]));
        assert!((off - 0.5).abs() < 1e-12, "{off}");
    }

    fn det(r: &[[f32; 3]; 3]) -> f32 {
        r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1])
            - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0])
            + r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0])
    }

    #[test]
    fn a_direction_turns_to_plus_y_without_a_mirror_and_keeps_its_name() {
        let s = 0.5f64.sqrt();
        for up in [
            [s, s, 0.0],
            [0.0, -s, s],
            [0.6, 0.0, -0.8],
            [0.0, -1.0, 0.0],
        ] {
            let c = Candidate::direction(up);
            let y = c.apply(up);
            assert!(
                (y[0].abs() + (y[1] - 1.0).abs() + y[2].abs()) < 1e-6,
                "{up:?} -> {y:?}"
            );
            assert!((det(&c.to_y_up) - 1.0).abs() < 1e-6, "{up:?}");
            let back = Candidate::from_name(&c.name()).unwrap();
            assert!(back.up.iter().zip(&up).all(|(a, b)| (a - b).abs() < 1e-3));
        }
        for u in Up::ALL {
            let c = Candidate::axis(u);
            assert_eq!(c.apply(c.up), [0.0, 1.0, 0.0], "{}", u.name());
            assert_eq!(Candidate::from_name(u.name()), Some(c));
        }
        assert_eq!(
            Candidate::direction([-1e-9, s, -s]).name(),
            "[0.000, 0.707, -0.707]"
        );
        for bad in ["", "up", "[1, 2]", "[0, 0, 0]", "[1, x, 0]", "[nan, 1, 0]"] {
            assert_eq!(Candidate::from_name(bad), None, "{bad}");
        }
    }

    /// Points along a stick in the x-y plane through the origin, `dir` * [-2, 2], 0.2 thick
    /// along z and 0.1 across in the plane.
    fn stick(dir: [f64; 3]) -> (Vec<[f64; 3]>, Vec<f32>) {
        let across = [-dir[1], dir[0], 0.0];
        let mut points = Vec::new();
        for i in -10..=10 {
            let t = i as f64 / 5.0;
            for (w, v) in [(-0.1, -0.05), (-0.1, 0.05), (0.1, -0.05), (0.1, 0.05)] {
                points.push([0, 1, 2].map(|k| t * dir[k] + v * across[k]));
                points.last_mut().unwrap()[2] += w;
            }
        }
        let area = vec![1.0; points.len()];
        (points, area)
    }

    #[test]
    fn principal_axes_find_the_long_direction_first() {
        let s = 0.5f64.sqrt();
        let (points, area) = stick([s, s, 0.0]);
        let axes = principal_axes(&points, &area).unwrap();
        let along = (axes[0][0] * s + axes[0][1] * s).abs();
        assert!(along > 0.999, "{axes:?}");
        assert_eq!(principal_axes(&points, &vec![0.0; points.len()]), None);
    }

    #[test]
    fn candidates_add_principal_axes_only_off_the_file_axes() {
        // Stood on y: its principal axes are the file's axes, so only the six are tried.
        let (upright, area) = stick([0.0, 1.0, 0.0]);
        let six = candidates(&upright, &area);
        assert_eq!(six.len(), 6);
        assert!(six.iter().all(|c| c.axis.is_some()));
        // Tilted 45 degrees in the x-y plane: both ends of the long axis and of the x-y width
        // are tried too (the third axis is z, a file axis).
        let s = 0.5f64.sqrt();
        let (tilted, area) = stick([s, s, 0.0]);
        let all = candidates(&tilted, &area);
        assert_eq!(all.len(), 10, "{all:?}");
        let long = &all[6];
        assert!(long.axis.is_none() && (long.up[0] * s + long.up[1] * s).abs() > 0.999);
        assert!((all[7].up[0] + long.up[0]).abs() < 1e-12, "both ends");
    }
}
