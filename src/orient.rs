//! Which way is up. A mesh file may use any signed coordinate axis as up (OBJ/glTF y, STL/CAD
//! z, some scanners x, or a model upside down); the built-in models were trained y-up.
//! [`Up`] names the six and turns each to +y; `--up auto` ([`most_confident`]) labels a mesh
//! in all six and keeps the orientation the model is most sure of ([`up_score`]): an upright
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

    /// `v` turned so that this axis points along +y.
    pub fn apply(self, v: [f64; 3]) -> [f64; 3] {
        let r = self.to_y_up().map(|row| row.map(f64::from));
        [0, 1, 2].map(|i| r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2])
    }
}

/// `--up`: which axis of the file points up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum UpAxis {
    /// y up (OBJ/glTF convention, the MeshCNN data sets).
    #[default]
    Y,
    /// z up (most STL and CAD exports).
    Z,
    /// Unknown: try +y, -y, +x, -x, +z and -z, keep the most confident labelling.
    Auto,
}

impl UpAxis {
    /// The axis this names; `None` for auto.
    pub fn fixed(self) -> Option<Up> {
        match self {
            UpAxis::Y => Some(Up::PosY),
            UpAxis::Z => Some(Up::PosZ),
            UpAxis::Auto => None,
        }
    }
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
            assert_eq!(u.apply(axis(u)), [0.0, 1.0, 0.0], "{}", u.name());
            let r = u.to_y_up();
            let det = r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1])
                - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0])
                + r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]);
            assert_eq!(det, 1.0, "{}", u.name());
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
}
