//! `met inspect`: what a bundle holds.

use crate::bundle::Bundle;
use crate::error::Result;
use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::PathBuf;

/// Arguments of `met inspect`.
#[derive(Debug, Clone, clap::Args)]
pub struct InspectArgs {
    /// A bundle written by `met prep` (<OUT>/<split>/<stem>.safetensors).
    pub file: PathBuf,
}

/// Run `met inspect`.
pub fn run(args: &InspectArgs) -> Result<()> {
    let b = Bundle::load(&args.file)?;
    crate::error::print(&describe(&b))
}

/// The report `met inspect` prints.
pub fn describe(b: &Bundle) -> String {
    let m = &b.meta;
    let (n, k, f) = (b.n, b.k, m.num_faces);
    let mut s = String::new();
    let _ = writeln!(s, "source      {} (split {})", m.source, m.split);
    let _ = writeln!(s, "format      met-bundle version {}", m.version);
    let _ = writeln!(
        s,
        "mesh        {} faces, {} vertices (padded to N = {n})",
        f, m.num_vertices
    );
    let _ = writeln!(
        s,
        "settings    E = {}, H = {} (heat kernel signature), lambda = {}, standardise {}",
        m.eigenvectors,
        m.hks,
        m.lambda,
        m.standardise.name()
    );
    let _ = writeln!(s, "tensors");
    let rows = [
        ("features", "F32", format!("[{n}, {}]", b.feature_dim())),
        ("neighbors", "I64", format!("[{n}, {k}]")),
        ("cluster", "I64", format!("[{n}]")),
        ("valid", "U8", format!("[{n}]")),
        ("area", "F32", format!("[{n}]")),
        ("labels", "I64", format!("[{n}]")),
        ("vertices", "F32", format!("[{}, 3]", m.num_vertices)),
        ("faces", "I64", format!("[{f}, 3]")),
    ];
    for (name, dt, shape) in rows {
        let _ = writeln!(s, "  {name:<10} {dt:<4} {shape}");
    }
    // Degree = non-padding entries of a row of `neighbors`.
    let degrees: Vec<usize> = (0..f)
        .map(|i| {
            b.neighbors[i * k..(i + 1) * k]
                .iter()
                .filter(|&&j| j >= 0)
                .count()
        })
        .collect();
    let mut deg_hist: BTreeMap<usize, usize> = BTreeMap::new();
    for d in &degrees {
        *deg_hist.entry(*d).or_default() += 1;
    }
    let _ = writeln!(
        s,
        "dual graph  K = {k}; degree histogram {}",
        fmt_hist(&deg_hist)
    );
    let mut sizes = vec![0usize; m.num_clusters];
    for &c in &b.cluster[..f] {
        if let Some(x) = usize::try_from(c).ok().and_then(|c| sizes.get_mut(c)) {
            *x += 1;
        }
    }
    if sizes.is_empty() {
        let _ = writeln!(s, "clusters    0");
    } else {
        let (lo, hi) = (
            sizes.iter().min().unwrap_or(&0),
            sizes.iter().max().unwrap_or(&0),
        );
        let _ = writeln!(
            s,
            "clusters    {} (faces per cluster: min {lo}, mean {:.1}, max {hi})",
            sizes.len(),
            f as f64 / sizes.len() as f64
        );
    }
    let total_area: f64 = b.area[..f].iter().map(|&a| a as f64).sum();
    let _ = writeln!(s, "area        {total_area:.4} (standardised coordinates)");
    let mut labels: BTreeMap<i64, (usize, f64)> = BTreeMap::new();
    for i in 0..f {
        let e = labels.entry(b.labels[i]).or_default();
        e.0 += 1;
        e.1 += b.area[i] as f64;
    }
    let _ = writeln!(
        s,
        "labels      (label: faces, share of area; -1 = unlabelled)"
    );
    for (l, (c, a)) in &labels {
        let _ = writeln!(
            s,
            "  {l:>3}: {c:>5} faces  {:5.1}%",
            100.0 * a / total_area.max(f64::MIN_POSITIVE)
        );
    }
    s
}

fn fmt_hist(h: &BTreeMap<usize, usize>) -> String {
    h.iter()
        .map(|(d, c)| format!("{d}:{c}"))
        .collect::<Vec<_>>()
        .join(" ")
}

#[cfg(test)]
mod tests {
    #[test]
    fn describes_the_strip_bundle() {
        let s = super::describe(&crate::bundle::tests::strip_bundle());
        for want in [
            "2 faces, 4 vertices (padded to N = 4)",
            "features   F32  [4, 14]",
            "neighbors  I64  [4, 3]",
            "K = 3; degree histogram 1:2",
            "clusters    2 (faces per cluster: min 1, mean 1.0, max 1)",
            "    0:     1 faces   50.0%",
            "    1:     1 faces   50.0%",
        ] {
            assert!(s.contains(want), "missing `{want}` in\n{s}");
        }
    }
}
