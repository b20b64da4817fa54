//! Coordinate standardisation. DESIGN.md section 3's (`bbox`, the default): centre = bounding-box
//! midpoint, scale = half the largest bounding-box extent, so every coordinate lies in [-1, 1].
//! `area` (`met prep --standardise area`): centre = the surface's area-weighted centroid, scale =
//! the radius of the sphere of the same surface area. A body that bends (sits, raises an arm)
//! keeps its area, while its bounding box shrinks or grows: with `bbox` a sitting person is
//! scaled up by a third against a standing one, with `area` not at all.

use std::f64::consts::PI;

/// How `met prep` centres and scales a mesh's coordinates (config.json `prep.standardise`).
#[derive(
    Debug,
    Clone,
    Copy,
    Default,
    PartialEq,
    Eq,
    serde::Serialize,
    serde::Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "lowercase")]
pub enum Standardise {
    /// Bounding-box midpoint, half the largest extent: coordinates in [-1, 1] (DESIGN.md).
    #[default]
    Bbox,
    /// Area-weighted centroid, the radius of the sphere of equal area: unchanged by bending.
    Area,
}

impl Standardise {
    /// True for the default (settings files leave it out, so default ones stay as they were).
    pub fn is_bbox(&self) -> bool {
        *self == Standardise::Bbox
    }

    /// The word `met prep --standardise` takes and bundle metadata holds.
    pub fn name(&self) -> &'static str {
        match self {
            Standardise::Bbox => "bbox",
            Standardise::Area => "area",
        }
    }

    /// The way [`Standardise::name`] calls `name`, if any.
    pub fn from_name(name: &str) -> Option<Self> {
        [Standardise::Bbox, Standardise::Area]
            .into_iter()
            .find(|s| s.name() == name)
    }
}

/// vertices: [V] -> [V], standardised the `how` way; `faces` are needed by `area` only.
/// Errors on an empty vertex list, a non-finite coordinate, or a mesh with no extent (all
/// vertices at one point) or, for `area`, no area.
pub fn standardise_with(
    how: Standardise,
    vertices: &[[f64; 3]],
    faces: &[[u32; 3]],
) -> crate::Result<Vec<[f64; 3]>> {
    let unit = standardise(vertices)?;
    match how {
        Standardise::Bbox => Ok(unit),
        // Computed on the bbox-standardised copy: the same map in the end (the area way is
        // invariant to a prior scale and shift), with sums of numbers near 1.
        Standardise::Area => by_area(&unit, faces),
    }
}

/// `vertices` (finite, any frame) centred on the area-weighted centroid of the faces, scaled
/// by sqrt(area / 4 pi).
fn by_area(vertices: &[[f64; 3]], faces: &[[u32; 3]]) -> crate::Result<Vec<[f64; 3]>> {
    use crate::mesh::{centroid, triangle_area};
    let mut total = 0.0;
    let mut moment = [0.0f64; 3];
    for (i, f) in faces.iter().enumerate() {
        let corner = |c: usize| {
            vertices.get(f[c] as usize).ok_or_else(|| {
                crate::Error::invalid(format!(
                    "face {i} names vertex {} of {}",
                    f[c],
                    vertices.len()
                ))
            })
        };
        let (a, b, c) = (corner(0)?, corner(1)?, corner(2)?);
        let area = triangle_area(a, b, c);
        let m = centroid(a, b, c);
        total += area;
        for k in 0..3 {
            moment[k] += area * m[k];
        }
    }
    if total <= 1e-12 {
        return Err(crate::Error::invalid(
            "mesh has no surface area; cannot standardise by area",
        ));
    }
    let centre = moment.map(|m| m / total);
    let scale = (total / (4.0 * PI)).sqrt();
    Ok(vertices
        .iter()
        .map(|v| [0, 1, 2].map(|a| (v[a] - centre[a]) / scale))
        .collect())
}

/// vertices: [V] -> [V] in [-1, 1]. Errors on an empty vertex list, a non-finite coordinate,
/// or a mesh whose bounding box is a single point (there is no scale to divide by).
pub fn standardise(vertices: &[[f64; 3]]) -> crate::Result<Vec<[f64; 3]>> {
    if vertices.is_empty() {
        return Err(crate::Error::invalid("mesh has no vertices"));
    }
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for (i, v) in vertices.iter().enumerate() {
        for a in 0..3 {
            if !v[a].is_finite() {
                return Err(crate::Error::invalid(format!(
                    "vertex {i} has a non-finite coordinate ({}, {}, {})",
                    v[0], v[1], v[2]
                )));
            }
            lo[a] = lo[a].min(v[a]);
            hi[a] = hi[a].max(v[a]);
        }
    }
    let centre = [0, 1, 2].map(|a| (lo[a] + hi[a]) / 2.0);
    let scale = (0..3).map(|a| hi[a] - lo[a]).fold(0.0f64, f64::max) / 2.0;
    // A zero (or subnormal) extent would turn every coordinate into inf/NaN.
    if scale.is_nan() || scale <= f64::MIN_POSITIVE {
        return Err(crate::Error::invalid(
            "mesh bounding box has zero extent (all vertices coincide); cannot standardise",
        ));
    }
    Ok(vertices
        .iter()
        .map(|v| [0, 1, 2].map(|a| (v[a] - centre[a]) / scale))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maps_largest_extent_to_unit_interval() {
        let v = [[0.0, 0.0, 0.0], [4.0, 1.0, 0.0], [2.0, 2.0, 1.0]];
        let s = standardise(&v).unwrap();
        assert_eq!(s[0], [-1.0, -0.5, -0.25]);
        assert_eq!(s[1], [1.0, 0.0, -0.25]);
        assert_eq!(s[2], [0.0, 0.5, 0.25]);
    }

    #[test]
    fn rejects_degenerate_and_non_finite() {
        assert!(standardise(&[[1.0, 1.0, 1.0], [1.0, 1.0, 1.0]]).is_err());
        assert!(standardise(&[[0.0, f64::NAN, 0.0], [1.0, 1.0, 1.0]]).is_err());
        assert!(standardise(&[]).is_err());
    }

    /// The unit cube's six faces (twelve triangles, outward winding not needed).
    fn cube(side: f64, shift: [f64; 3]) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
        let v = (0..8)
            .map(|i| [0, 1, 2].map(|a| side * ((i >> a) & 1) as f64 + shift[a]))
            .collect();
        let quads = [
            [0, 1, 3, 2],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 3, 7, 6],
            [0, 2, 6, 4],
            [1, 3, 7, 5],
        ];
        let f = quads
            .iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect();
        (v, f)
    }

    #[test]
    fn area_way_centres_on_the_surface_and_scales_to_the_sphere_of_equal_area() {
        // A cube of side 2 has area 24: the sphere of that area has radius sqrt(6 / pi).
        let (v, f) = cube(2.0, [5.0, -1.0, 3.0]);
        let s = standardise_with(Standardise::Area, &v, &f).unwrap();
        let r = (6.0 / PI).sqrt();
        for (a, b) in v.iter().zip(&s) {
            for k in 0..3 {
                let want = (a[k] - [6.0, 0.0, 4.0][k]) / r;
                assert!((b[k] - want).abs() < 1e-12, "{b:?}");
            }
        }
        // Any scale and shift of the input gives the same coordinates.
        let (v2, _) = cube(7.0, [-3.0, 2.0, 0.5]);
        let s2 = standardise_with(Standardise::Area, &v2, &f).unwrap();
        for (a, b) in s.iter().zip(&s2) {
            assert!((0..3).all(|k| (a[k] - b[k]).abs() < 1e-12));
        }
        assert_eq!(
            standardise_with(Standardise::Bbox, &v, &f).unwrap(),
            standardise(&v).unwrap()
        );
    }

    #[test]
    fn area_way_is_unchanged_where_a_limb_bends_and_the_bbox_way_is_not() {
        // Two unit squares joined at an edge: flat, then folded to a right angle. The area
        // stays 2, so the scale stays; the bounding box's largest extent halves.
        let flat = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [2.0, 0.0, 0.0],
            [2.0, 1.0, 0.0],
        ];
        let mut folded = flat;
        folded[4] = [1.0, 0.0, 1.0];
        folded[5] = [1.0, 1.0, 1.0];
        let f = [[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]];
        let edge = |s: &[[f64; 3]]| {
            let d = crate::mesh::sub(&s[1], &s[2]);
            (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
        };
        let (a, b) = (Standardise::Area, Standardise::Bbox);
        let len = |how, v: &[[f64; 3]]| edge(&standardise_with(how, v, &f).unwrap());
        assert!((len(a, &flat) - len(a, &folded)).abs() < 1e-12);
        assert!((len(b, &folded) / len(b, &flat) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn area_way_rejects_a_mesh_without_area() {
        let v = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]];
        let err = standardise_with(Standardise::Area, &v, &[[0, 1, 2]]).unwrap_err();
        assert!(err.to_string().contains("no surface area"), "{err}");
    }
}
