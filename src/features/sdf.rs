//! Shape diameter function (Shapira, Shamir and Cohen-Or 2008) of every face: how thick the
//! solid is under it, measured by rays cast inward from the face's centroid in a cone about
//! its inner normal; the median length to where each ray leaves the surface again.
//!
//! It tells a limb from a torso and a rim from a body by their thickness, which neither the
//! coordinates nor the spectrum say directly, and like the spectrum it barely changes when a
//! part bends at a joint. The rays are traced through a bounding volume hierarchy (the `bvh`
//! crate); the cone, the exit test and the robust mean are the paper's, written here.

use bvh::aabb::{Aabb, Bounded};
use bvh::bounding_hierarchy::BHShape;
use bvh::bvh::Bvh;
use bvh::ray::Ray;
use nalgebra::{Point3, Vector3};

/// Rays per face (the paper's 30).
pub const RAYS: usize = 30;
/// Half the cone's opening angle, degrees (the paper's 120-degree cone).
pub const CONE_HALF_ANGLE: f64 = 60.0;
/// A ray starts this far inside its face (standardised units, the mesh spans [-1, 1]) so that
/// it does not hit the face it leaves or a neighbour at distance zero.
const START_INSIDE: f64 = 1e-6;

/// One triangle of the mesh, wound so that a ray leaving the solid hits its front side.
struct Triangle {
    corners: [Point3<f64>; 3],
    face: usize,
    node: usize,
}

impl Bounded<f64, 3> for Triangle {
    fn aabb(&self) -> Aabb<f64, 3> {
        let [a, b, c] = self.corners;
        Aabb::empty().grow(&a).grow(&b).grow(&c)
    }
}

impl BHShape<f64, 3> for Triangle {
    fn set_bh_node_index(&mut self, index: usize) {
        self.node = index;
    }
    fn bh_node_index(&self) -> usize {
        self.node
    }
}

/// Unit directions of the cone about +z: `RAYS` points spread evenly over the spherical cap
/// (a Fibonacci spiral: equal-area bands in z, golden-angle turns), the same on every run.
fn cone() -> Vec<Vector3<f64>> {
    let lowest = CONE_HALF_ANGLE.to_radians().cos();
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..RAYS)
        .map(|k| {
            let z = 1.0 - (1.0 - lowest) * (k as f64 + 0.5) / RAYS as f64;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = golden * k as f64;
            Vector3::new(r * phi.cos(), r * phi.sin(), z)
        })
        .collect()
}

/// The cone's directions turned so that +z points along `axis` (a unit vector).
fn turned(cone: &[Vector3<f64>], axis: Vector3<f64>) -> impl Iterator<Item = Vector3<f64>> + '_ {
    // Any unit vector not parallel to the axis makes the frame.
    let helper = if axis.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let u = axis.cross(&helper).normalize();
    let v = axis.cross(&u);
    cone.iter().map(move |d| u * d.x + v * d.y + axis * d.z)
}

/// sdf: [F], each face's diameter divided by the area-weighted mean over the faces (so the
/// column does not depend on the mesh's size). `vertices` standardised, `faces` wound
/// outward, `normal` their unit normals, `area` their areas. A face none of whose rays leaves
/// the surface again (an open or one-sided mesh) takes the mean, 1; so does every face when no
/// ray of any face does.
pub fn shape_diameter(
    vertices: &[[f64; 3]],
    faces: &[[u32; 3]],
    normal: &[[f64; 3]],
    area: &[f64],
) -> Vec<f64> {
    normalised(&face_diameters(vertices, faces, normal), area)
}

/// diameters: [F] in the vertices' units, None where no ray of the face leaves the solid.
fn face_diameters(
    vertices: &[[f64; 3]],
    faces: &[[u32; 3]],
    normal: &[[f64; 3]],
) -> Vec<Option<f64>> {
    let point = |v: u32| {
        let [x, y, z] = vertices[v as usize];
        Point3::new(x, y, z)
    };
    // Reversed winding: the crate's intersection test sees a triangle from its front only,
    // and a ray from inside meets the outward-wound surface from behind.
    let mut triangles: Vec<Triangle> = faces
        .iter()
        .enumerate()
        .map(|(face, &[a, b, c])| Triangle {
            corners: [point(a), point(c), point(b)],
            face,
            node: 0,
        })
        .collect();
    if triangles.is_empty() {
        return Vec::new();
    }
    let tree = Bvh::build(&mut triangles);
    let cone = cone();
    (0..faces.len())
        .map(|i| {
            let [a, b, c] = triangles[i].corners;
            let centroid = Point3::from((a.coords + b.coords + c.coords) / 3.0);
            let inward = -Vector3::from(normal[i]);
            // A face of no area has no normal (zero, or NaN): nothing to cast along.
            let length = inward.norm();
            if length.is_nan() || length < 0.5 {
                return None;
            }
            let origin = centroid + inward * START_INSIDE;
            let lengths: Vec<f64> = turned(&cone, inward)
                .filter_map(|d| exit_distance(&tree, &triangles, Ray::new(origin, d), i))
                .collect();
            robust_mean(lengths)
        })
        .collect()
}

/// How far `ray` travels to the nearest triangle it leaves the solid through, other than
/// face `from`; None if it leaves through none.
fn exit_distance(
    tree: &Bvh<f64, 3>,
    triangles: &[Triangle],
    ray: Ray<f64, 3>,
    from: usize,
) -> Option<f64> {
    let mut best = f64::INFINITY;
    for t in tree.nearest_traverse_iterator(&ray, triangles) {
        // The boxes come nearest first: none after one that starts beyond the best hit.
        match ray.intersection_slice_for_aabb(&t.aabb()) {
            Some((entry, _)) if entry > best => break,
            _ => {}
        }
        if t.face == from {
            continue;
        }
        let [a, b, c] = &t.corners;
        let hit = ray.intersects_triangle(a, b, c).distance;
        if hit > 0.0 && hit < best {
            best = hit;
        }
    }
    best.is_finite().then_some(best)
}

/// The paper's outlier rejection: the mean of the lengths within one standard deviation of
/// their median (the median itself when that leaves none). None for no lengths.
fn robust_mean(mut lengths: Vec<f64>) -> Option<f64> {
    if lengths.is_empty() {
        return None;
    }
    lengths.sort_by(f64::total_cmp);
    let n = lengths.len();
    let median = match n % 2 {
        1 => lengths[n / 2],
        _ => (lengths[n / 2 - 1] + lengths[n / 2]) / 2.0,
    };
    let mean = lengths.iter().sum::<f64>() / n as f64;
    let sd = (lengths.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
    let kept: Vec<f64> = lengths
        .into_iter()
        .filter(|x| (x - median).abs() <= sd)
        .collect();
    match kept.len() {
        0 => Some(median),
        k => Some(kept.iter().sum::<f64>() / k as f64),
    }
}

/// Each diameter over the area-weighted mean of those measured; 1 for a face without one.
fn normalised(diameters: &[Option<f64>], area: &[f64]) -> Vec<f64> {
    let (sum, weight) = diameters
        .iter()
        .zip(area)
        .filter_map(|(d, &a)| d.map(|d| (d * a, a)))
        .fold((0.0, 0.0), |(s, w), (x, a)| (s + x, w + a));
    let mean = sum / weight;
    if !(mean > 0.0 && mean.is_finite()) {
        return vec![1.0; diameters.len()];
    }
    diameters
        .iter()
        .map(|d| d.map_or(1.0, |d| d / mean))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A closed box of `size` centred at `centre`, two outward triangles a side; its vertex
    /// indices start at `first`.
    fn closed_box(size: [f64; 3], centre: [f64; 3], first: u32) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
        let vertices = (0..8)
            .map(|i| std::array::from_fn(|a| centre[a] + size[a] * ((i >> a & 1) as f64 - 0.5)))
            .collect();
        // Each side's four corners, counter-clockwise seen from outside.
        let sides = [
            [0, 2, 3, 1], // z-
            [4, 5, 7, 6], // z+
            [0, 1, 5, 4], // y-
            [2, 6, 7, 3], // y+
            [0, 4, 6, 2], // x-
            [1, 3, 7, 5], // x+
        ];
        let faces = sides
            .iter()
            .flat_map(|&[a, b, c, d]| [[a, b, c], [a, c, d]])
            .map(|f: [u32; 3]| f.map(|v| v + first))
            .collect();
        (vertices, faces)
    }

    fn diameters(v: &[[f64; 3]], f: &[[u32; 3]]) -> (Vec<Option<f64>>, Vec<f64>) {
        let (area, normal) = crate::features::dual_graph::face_geometry(v, f);
        (
            face_diameters(v, f, &normal),
            shape_diameter(v, f, &normal, &area),
        )
    }

    #[test]
    fn the_cone_is_unit_and_within_its_angle() {
        let lowest = CONE_HALF_ANGLE.to_radians().cos();
        let c = cone();
        assert_eq!(c.len(), RAYS);
        for d in &c {
            assert!(
                (d.norm() - 1.0).abs() < 1e-12 && d.z >= lowest - 1e-12,
                "{d:?}"
            );
        }
        let axis = Vector3::new(0.0, -1.0, 0.0);
        for d in turned(&c, axis) {
            assert!((d.norm() - 1.0).abs() < 1e-12 && d.dot(&axis) >= lowest - 1e-12);
        }
    }

    /// Rays from a face of a unit cube cross it in 1 to 2 units (1 / cos of at most 60
    /// degrees), or less where a side wall comes first (a triangle's centroid lies 1/3 from two
    /// of them); from a big face of a 2 x 2 x 0.2 slab in 0.2 to 0.4.
    #[test]
    fn a_box_measures_its_thickness() {
        let (v, f) = closed_box([1.0; 3], [0.0; 3], 0);
        let (raw, _) = diameters(&v, &f);
        assert!(
            raw.iter()
                .all(|d| d.is_some_and(|d| (0.5..1.6).contains(&d))),
            "{raw:?}"
        );
        let (v, f) = closed_box([2.0, 2.0, 0.2], [0.0; 3], 0);
        let (raw, sdf) = diameters(&v, &f);
        assert!(
            raw[..4]
                .iter()
                .all(|d| d.is_some_and(|d| (0.2..0.4).contains(&d))),
            "{raw:?}"
        );
        let (area, _) = crate::features::dual_graph::face_geometry(&v, &f);
        let mean =
            area.iter().zip(&sdf).map(|(a, s)| a * s).sum::<f64>() / area.iter().sum::<f64>();
        assert!((mean - 1.0).abs() < 1e-9, "normalised to mean 1: {mean}");
    }

    /// A cube and one a quarter its size in one mesh: the big one's faces measure four times
    /// the small one's; the whole mesh moved and scaled gives the same column.
    #[test]
    fn thick_parts_measure_thicker_and_size_cancels() {
        let (mut v, mut f) = closed_box([1.0; 3], [-1.0, 0.0, 0.0], 0);
        let (v2, f2) = closed_box([0.25; 3], [1.0, 0.0, 0.0], 8);
        v.extend(v2);
        f.extend(f2);
        let (_, sdf) = diameters(&v, &f);
        for i in 0..12 {
            assert!((sdf[i] / sdf[12 + i] - 4.0).abs() < 1e-5, "{sdf:?}");
        }
        let moved: Vec<[f64; 3]> = v.iter().map(|p| p.map(|x| 0.5 * x + 0.1)).collect();
        let (_, again) = diameters(&moved, &f);
        for (x, y) in sdf.iter().zip(&again) {
            assert!((x - y).abs() < 1e-5, "{sdf:?} vs {again:?}");
        }
    }

    /// One triangle alone (no solid under it): every ray escapes, and the face takes 1.
    #[test]
    fn an_open_sheet_takes_the_mean() {
        let v = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let (raw, sdf) = diameters(&v, &[[0, 1, 2]]);
        assert_eq!((raw, sdf), (vec![None], vec![1.0]));
        assert_eq!(robust_mean(vec![]), None);
        // One outlier among equal lengths is left out.
        assert_eq!(robust_mean(vec![1.0, 1.0, 1.0, 1.0, 9.0]), Some(1.0));
    }
}
