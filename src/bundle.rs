//! The prepared-mesh bundle: one `.safetensors` file per mesh (DESIGN.md section 4).
//!
//! Tensors are stored padded to `N` rows (default 2412) so that a batch is a plain stack;
//! `vertices`/`faces` hold the simplified, standardised mesh itself. The dense N x N masks are
//! never stored: they are rebuilt from `neighbors`, `cluster` and `valid` when a batch is built.

use crate::error::{Error, Result};
use crate::features::standardise::Standardise;
use crate::limits::{MAX_BUNDLE_BYTES, MAX_CLASSES, MAX_EIGENVECTORS, MAX_FACES, MAX_HKS, MAX_SDF};
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use std::collections::HashMap;
use std::path::Path;

/// Value of the `format` metadata key.
pub const FORMAT: &str = "met-bundle";
/// Bundle schema version written by this build.
pub const VERSION: u32 = 1;

/// Safetensors metadata of a bundle.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BundleMeta {
    pub version: u32,
    /// Mesh path relative to the data set root.
    pub source: String,
    /// `train`, `test`, ... (the folder of the bundle).
    pub split: String,
    pub num_faces: usize,
    pub num_vertices: usize,
    pub num_clusters: usize,
    pub eigenvectors: usize,
    pub lambda: f64,
    /// H heat-kernel-signature columns after the eigenvectors (metadata `hks`, written only
    /// when H > 0, so default bundles are as DESIGN.md lists them).
    #[serde(default)]
    pub hks: usize,
    /// S shape-diameter columns after the signature's (metadata `sdf`, written only when
    /// S > 0).
    #[serde(default)]
    pub sdf: usize,
    /// How the coordinates were standardised (metadata `standardise`, written only when not
    /// the bounding box's).
    #[serde(default)]
    pub standardise: Standardise,
}

/// One prepared mesh. Row-major flat buffers; shapes in the field docs.
#[derive(Debug, Clone, PartialEq)]
pub struct Bundle {
    pub meta: BundleMeta,
    /// Padded size N (rows of every per-face tensor).
    pub n: usize,
    /// Neighbour table width K (max dual-graph degree, at least 3).
    pub k: usize,
    /// features: [N, 12 + E + H + S]  (v1 v2 v3 normal eigvecs hks sdf; zero rows for padding)
    pub features: Vec<f32>,
    /// neighbors: [N, K]  dual-graph neighbours, -1 padded
    pub neighbors: Vec<i64>,
    /// cluster: [N]  cluster id in 0..M, -1 for padding
    pub cluster: Vec<i64>,
    /// valid: [N]  1 for real faces
    pub valid: Vec<u8>,
    /// area: [N]  face area in standardised coordinates, 0 for padding
    pub area: Vec<f32>,
    /// labels: [N]  0-based class, -1 for padding or unlabelled
    pub labels: Vec<i64>,
    /// vertices: [V, 3]  simplified, standardised mesh
    pub vertices: Vec<f32>,
    /// faces: [F, 3]
    pub faces: Vec<i64>,
}

impl Bundle {
    /// Width of a feature row, 12 + E + H + S.
    pub fn feature_dim(&self) -> usize {
        crate::features::feature_width(self.meta.eigenvectors, self.meta.hks, self.meta.sdf)
    }

    pub fn num_faces(&self) -> usize {
        self.meta.num_faces
    }

    /// The unit normal of face `i`: columns 9..12 of its feature row.
    pub fn normal(&self, i: usize) -> &[f32] {
        let d = self.feature_dim();
        &self.features[i * d + 9..i * d + 12]
    }

    /// n_i . n_j of faces `i` and `j` (in f32, the precision the built-in models' smoothing
    /// and cut defaults were chosen in).
    pub fn normal_cos(&self, i: usize, j: usize) -> f32 {
        self.normal(i)
            .iter()
            .zip(self.normal(j))
            .map(|(a, b)| a * b)
            .sum()
    }

    /// The centroid of face `i` in the standardised frame: the mean of its three corners,
    /// columns 0..9 of its feature row.
    pub fn centroid(&self, i: usize) -> [f64; 3] {
        let d = self.feature_dim();
        let row = &self.features[i * d..i * d + 9];
        std::array::from_fn(|a| (row[a] as f64 + row[3 + a] as f64 + row[6 + a] as f64) / 3.0)
    }

    /// Whether any real face carries a label (a mesh without any adds nothing to a loss).
    pub fn has_labels(&self) -> bool {
        let f = self.num_faces().min(self.labels.len());
        self.labels[..f].iter().any(|&l| l >= 0)
    }

    /// Check that every tensor has the shape the schema and the metadata say, and holds values
    /// the model and the metrics can use: labels -1 or a class id below [`MAX_CLASSES`], finite
    /// non-negative areas, finite coordinates and features, in-range indices. `path` names the
    /// bundle in the error.
    pub fn validate(&self, path: &Path) -> Result<()> {
        self.check()
            .map_err(|m| Error::input(path, format!("not a valid met bundle: {m}")))
    }

    fn check(&self) -> std::result::Result<(), String> {
        let (n, k, f) = (self.n, self.k, self.meta.num_faces);
        let (e, nv) = (self.meta.eigenvectors, self.meta.num_vertices);
        // Sizes first, so that no product below can overflow.
        let (h, s) = (self.meta.hks, self.meta.sdf);
        if n > MAX_FACES
            || e > MAX_EIGENVECTORS
            || h > MAX_HKS
            || s > MAX_SDF
            || nv > 3 * MAX_FACES + 3
            || k > MAX_FACES
        {
            return Err(format!(
                "N = {n}, K = {k}, E = {e}, H = {h}, S = {s} or {nv} vertices beyond the limits \
                 (N, K <= {MAX_FACES}, E <= {MAX_EIGENVECTORS}, H <= {MAX_HKS}, S <= {MAX_SDF})"
            ));
        }
        if f == 0 || f > n {
            return Err(format!(
                "num_faces {f} must lie in 1..={n} (the padded size)"
            ));
        }
        if self.meta.num_clusters == 0 || self.meta.num_clusters > f {
            return Err(format!(
                "num_clusters {} must lie in 1..={f} (the face count)",
                self.meta.num_clusters
            ));
        }
        let checks = [
            ("features", self.features.len(), n * self.feature_dim()),
            ("neighbors", self.neighbors.len(), n * k),
            ("cluster", self.cluster.len(), n),
            ("valid", self.valid.len(), n),
            ("area", self.area.len(), n),
            ("labels", self.labels.len(), n),
            ("vertices", self.vertices.len(), nv * 3),
            ("faces", self.faces.len(), f * 3),
        ];
        for (name, got, want) in checks {
            if got != want {
                return Err(format!("tensor `{name}` has {got} values, expected {want}"));
            }
        }
        let m = self.meta.num_clusters as i64;
        for i in 0..n {
            let real = i < f;
            if (self.valid[i] == 1) != real || self.valid[i] > 1 {
                return Err(format!(
                    "`valid` must be 1 on exactly the first {f} rows, else 0"
                ));
            }
            let c = self.cluster[i];
            if real && !(0..m).contains(&c) || !real && c != -1 {
                return Err(format!("cluster id {c} of row {i} out of range 0..{m}"));
            }
            let l = self.labels[i];
            if real && !(-1..MAX_CLASSES as i64).contains(&l) || !real && l != -1 {
                return Err(format!(
                    "label {l} of row {i}: labels are -1 (none) or 0..{MAX_CLASSES}"
                ));
            }
            let a = self.area[i];
            if !(a.is_finite() && a >= 0.0) {
                return Err(format!(
                    "area {a} of row {i} is not a finite non-negative number"
                ));
            }
            for &j in &self.neighbors[i * k..(i + 1) * k] {
                if j < -1 || j >= f as i64 {
                    return Err(format!("neighbour {j} of row {i} out of range"));
                }
            }
        }
        if let Some(&v) = self.faces.iter().find(|&&v| !(0..nv as i64).contains(&v)) {
            return Err(format!("face index {v} out of range 0..{nv}"));
        }
        if self.features.iter().any(|x| !x.is_finite()) {
            return Err("features hold NaN or infinite values".into());
        }
        if self.vertices.iter().any(|x| !x.is_finite()) {
            return Err("vertices hold NaN or infinite values".into());
        }
        Ok(())
    }

    /// Serialise to safetensors bytes.
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        let (n, k, d) = (self.n, self.k, self.feature_dim());
        let f = self.meta.num_faces;
        let v = self.meta.num_vertices;
        let bufs: Vec<(&str, Dtype, Vec<usize>, Vec<u8>)> = vec![
            (
                "features",
                Dtype::F32,
                vec![n, d],
                le_bytes(&self.features, |x| x.to_le_bytes()),
            ),
            (
                "neighbors",
                Dtype::I64,
                vec![n, k],
                le_bytes(&self.neighbors, |x| x.to_le_bytes()),
            ),
            (
                "cluster",
                Dtype::I64,
                vec![n],
                le_bytes(&self.cluster, |x| x.to_le_bytes()),
            ),
            ("valid", Dtype::U8, vec![n], self.valid.clone()),
            (
                "area",
                Dtype::F32,
                vec![n],
                le_bytes(&self.area, |x| x.to_le_bytes()),
            ),
            (
                "labels",
                Dtype::I64,
                vec![n],
                le_bytes(&self.labels, |x| x.to_le_bytes()),
            ),
            (
                "vertices",
                Dtype::F32,
                vec![v, 3],
                le_bytes(&self.vertices, |x| x.to_le_bytes()),
            ),
            (
                "faces",
                Dtype::I64,
                vec![f, 3],
                le_bytes(&self.faces, |x| x.to_le_bytes()),
            ),
        ];
        let views = bufs
            .iter()
            .map(|(name, dt, shape, data)| {
                TensorView::new(*dt, shape.clone(), data).map(|t| (name.to_string(), t))
            })
            .collect::<std::result::Result<Vec<_>, _>>()
            .map_err(|e| Error::invalid(format!("bundle serialisation: {e}")))?;
        let m = &self.meta;
        let hks = (m.hks > 0).then(|| ("hks", m.hks.to_string()));
        let sdf = (m.sdf > 0).then(|| ("sdf", m.sdf.to_string()));
        let standardise =
            (!m.standardise.is_bbox()).then(|| ("standardise", m.standardise.name().to_string()));
        let meta: HashMap<String, String> = [
            ("format", FORMAT.to_string()),
            ("version", m.version.to_string()),
            ("source", m.source.clone()),
            ("split", m.split.clone()),
            ("num_faces", m.num_faces.to_string()),
            ("num_vertices", m.num_vertices.to_string()),
            ("num_clusters", m.num_clusters.to_string()),
            ("eigenvectors", m.eigenvectors.to_string()),
            ("lambda", m.lambda.to_string()),
        ]
        .into_iter()
        .chain(hks)
        .chain(sdf)
        .chain(standardise)
        .map(|(a, b)| (a.to_string(), b))
        .collect();
        safetensors::serialize(views, Some(meta))
            .map_err(|e| Error::invalid(format!("bundle serialisation: {e}")))
    }

    /// Write the bundle atomically (temp file + rename).
    pub fn save(&self, path: &Path) -> Result<()> {
        self.validate(path)?;
        crate::atomic::write_bytes(path, &self.to_bytes()?)
    }

    /// Parse and validate bundle bytes; `path` only names the file in errors.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Self> {
        let bad = |msg: String| Error::input(path, format!("not a valid met bundle: {msg}"));
        let (_, header) = SafeTensors::read_metadata(bytes).map_err(|e| bad(format!("{e}")))?;
        let st = SafeTensors::deserialize(bytes).map_err(|e| bad(format!("{e}")))?;
        let md = header.metadata().clone().unwrap_or_default();
        let get = |key: &str| {
            md.get(key)
                .ok_or_else(|| bad(format!("metadata `{key}` missing")))
        };
        if get("format")? != FORMAT {
            return Err(bad(format!("metadata format is not `{FORMAT}`")));
        }
        let num = |key: &str| -> Result<usize> {
            get(key)?
                .parse()
                .map_err(|_| bad(format!("metadata `{key}` is not a number")))
        };
        let meta = BundleMeta {
            version: num("version")? as u32,
            source: get("source")?.clone(),
            split: get("split")?.clone(),
            num_faces: num("num_faces")?,
            num_vertices: num("num_vertices")?,
            num_clusters: num("num_clusters")?,
            eigenvectors: num("eigenvectors")?,
            lambda: get("lambda")?
                .parse()
                .map_err(|_| bad("metadata `lambda`".into()))?,
            hks: if md.contains_key("hks") {
                num("hks")?
            } else {
                0
            },
            sdf: if md.contains_key("sdf") {
                num("sdf")?
            } else {
                0
            },
            standardise: match md.get("standardise") {
                None => Standardise::Bbox,
                Some(name) => Standardise::from_name(name).ok_or_else(|| {
                    bad(format!(
                        "metadata `standardise` is `{name}`, not bbox or area"
                    ))
                })?,
            },
        };
        if meta.version > VERSION {
            return Err(bad(format!(
                "bundle version {} is newer than this met ({VERSION})",
                meta.version
            )));
        }
        let tensor = |name: &str, dt: Dtype, rank: usize| -> Result<(Vec<usize>, &[u8])> {
            let t = st
                .tensor(name)
                .map_err(|_| bad(format!("tensor `{name}` missing")))?;
            if t.dtype() != dt || t.shape().len() != rank {
                return Err(bad(format!(
                    "tensor `{name}` must be {dt:?} of rank {rank}"
                )));
            }
            Ok((t.shape().to_vec(), t.data()))
        };
        let (fs, fd) = tensor("features", Dtype::F32, 2)?;
        let (ns, nd) = tensor("neighbors", Dtype::I64, 2)?;
        let b = Bundle {
            n: fs[0],
            k: ns[1],
            features: from_le(fd, f32::from_le_bytes),
            neighbors: from_le(nd, i64::from_le_bytes),
            cluster: from_le(tensor("cluster", Dtype::I64, 1)?.1, i64::from_le_bytes),
            valid: tensor("valid", Dtype::U8, 1)?.1.to_vec(),
            area: from_le(tensor("area", Dtype::F32, 1)?.1, f32::from_le_bytes),
            labels: from_le(tensor("labels", Dtype::I64, 1)?.1, i64::from_le_bytes),
            vertices: from_le(tensor("vertices", Dtype::F32, 2)?.1, f32::from_le_bytes),
            faces: from_le(tensor("faces", Dtype::I64, 2)?.1, i64::from_le_bytes),
            meta,
        };
        if b.meta.eigenvectors > MAX_EIGENVECTORS
            || b.meta.hks > MAX_HKS
            || b.meta.sdf > MAX_SDF
            || fs[1] != b.feature_dim()
        {
            return Err(bad(format!(
                "features have {} columns, metadata says 12 + {} + {} + {}",
                fs[1], b.meta.eigenvectors, b.meta.hks, b.meta.sdf
            )));
        }
        b.validate(path)?;
        Ok(b)
    }

    /// Read and validate a bundle file (header first: a file that is no bundle, or larger than
    /// [`MAX_BUNDLE_BYTES`], is refused before its data is read). The file is an input of the
    /// run from then on ([`crate::atomic::note_input`]).
    pub fn load(path: &Path) -> Result<Self> {
        let bytes = crate::atomic::read_safetensors(path, MAX_BUNDLE_BYTES, "met bundle")?;
        crate::atomic::note_input(path);
        Self::from_bytes(&bytes, path)
    }
}

fn le_bytes<T: Copy, const W: usize>(xs: &[T], f: impl Fn(T) -> [u8; W]) -> Vec<u8> {
    xs.iter().flat_map(|&x| f(x)).collect()
}

fn from_le<T, const W: usize>(bytes: &[u8], f: impl Fn([u8; W]) -> T) -> Vec<T> {
    bytes
        .chunks_exact(W)
        .map(|c| f(c.try_into().unwrap()))
        .collect()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A two-triangle strip padded to N = 4, two clusters.
    pub fn strip_bundle() -> Bundle {
        let e = 2;
        let (n, k, d) = (4, 3, crate::features::feature_width(e, 0, 0));
        let mut features = vec![0f32; n * d];
        for (i, x) in features.iter_mut().take(2 * d).enumerate() {
            *x = (i as f32 * 0.37).sin();
        }
        Bundle {
            meta: BundleMeta {
                version: VERSION,
                source: "train/strip.obj".into(),
                split: "train".into(),
                num_faces: 2,
                num_vertices: 4,
                num_clusters: 2,
                eigenvectors: e,
                lambda: 8.0,
                hks: 0,
                sdf: 0,
                standardise: Standardise::Bbox,
            },
            n,
            k,
            features,
            neighbors: vec![1, -1, -1, 0, -1, -1, -1, -1, -1, -1, -1, -1],
            cluster: vec![0, 1, -1, -1],
            valid: vec![1, 1, 0, 0],
            area: vec![0.5, 0.5, 0.0, 0.0],
            labels: vec![0, 1, -1, -1],
            vertices: vec![0., 0., 0., 1., 0., 0., 0., 1., 0., 1., 1., 0.],
            faces: vec![0, 1, 2, 2, 1, 3],
        }
    }

    #[test]
    fn round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("strip.safetensors");
        let b = strip_bundle();
        b.save(&p).unwrap();
        assert_eq!(Bundle::load(&p).unwrap(), b);
        let bytes = std::fs::read(&p).unwrap();
        let (_, header) = SafeTensors::read_metadata(&bytes).unwrap();
        assert!(!header.metadata().as_ref().unwrap().contains_key("hks"));
        // The two real rows filled with `x` at the bundle's width, saved and read back.
        let refill_and_reload = |b: &mut Bundle, x: f32| {
            let d = b.feature_dim();
            b.features = (0..b.n * d)
                .map(|i| if i < 2 * d { x } else { 0.0 })
                .collect();
            b.save(&p).unwrap();
            Bundle::load(&p).unwrap()
        };
        // With heat kernel signature columns: metadata `hks`, three columns more.
        let mut h = strip_bundle();
        h.meta.hks = 3;
        let back = refill_and_reload(&mut h, 0.5);
        assert_eq!((back.meta.hks, back.feature_dim()), (3, 17));
        assert_eq!(back, h);
        // And a shape-diameter column: metadata `sdf`, one more; a count beyond the limit is
        // refused before the columns are read.
        h.meta.sdf = 1;
        let back = refill_and_reload(&mut h, 0.25);
        assert_eq!((back.meta.sdf, back.feature_dim()), (1, 18));
        assert_eq!(back, h);
        let mut bytes = h.to_bytes().unwrap();
        let at = bytes.windows(8).position(|w| w == b"\"sdf\":\"1").unwrap();
        bytes[at + 7] = b'2';
        let e = Bundle::from_bytes(&bytes, &p).unwrap_err().to_string();
        assert!(e.contains("12 + 2 + 3 + 2"), "{e}");
    }

    #[test]
    fn standardisation_is_kept_and_an_unknown_one_refused() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("strip.safetensors");
        let mut b = strip_bundle();
        b.meta.standardise = Standardise::Area;
        b.save(&p).unwrap();
        assert_eq!(Bundle::load(&p).unwrap(), b);
        let mut bytes = b.to_bytes().unwrap();
        let at = bytes
            .windows(20)
            .position(|w| w == b"\"standardise\":\"area\"")
            .unwrap();
        bytes[at + 15..at + 19].copy_from_slice(b"blob");
        let e = Bundle::from_bytes(&bytes, &p).unwrap_err().to_string();
        assert!(
            e.contains("strip.safetensors") && e.contains("`blob`"),
            "{e}"
        );
    }

    #[test]
    fn corrupt_bundle_is_a_clear_error() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("bad.safetensors");
        std::fs::write(&p, b"not a safetensors file at all").unwrap();
        let msg = Bundle::load(&p).unwrap_err().to_string();
        assert!(
            msg.contains("bad.safetensors") && msg.contains("not a valid met bundle"),
            "{msg}"
        );
        let bytes = strip_bundle().to_bytes().unwrap();
        std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
        assert!(Bundle::load(&p).is_err());
    }
}
