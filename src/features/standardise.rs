//! Coordinate standardisation (DESIGN.md section 3): centre = bounding-box midpoint, scale =
//! half the largest bounding-box extent, so every coordinate lies in [-1, 1].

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
}
