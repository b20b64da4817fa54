//! Batches of bundles and the attention structure built from them: the padded N x N masks of
//! the dense path and the gather indices of the compact path (DESIGN.md section 5). Masks are
//! built per batch, never stored (5.8 M entries per mesh per mask).

use super::fused::Gather;
use super::layers::NEG_INF;
use crate::bundle::Bundle;
use candle_core::{Device, Error, Result, Tensor};
use std::sync::Arc;

/// A batch of B bundles, all padded to the same N: the features on the device, the graph on
/// the host (checked once here; the attention structure of either path is built from it).
#[derive(Clone)]
pub struct Batch {
    /// features: [B, N, 12 + E + H]
    pub features: Tensor,
    /// valid: [B, N] f32, 1 for real faces
    pub valid: Tensor,
    pub num_faces: Vec<usize>,
    pub num_clusters: Vec<usize>,
    pub(crate) structure: Structure,
}

fn msg<T>(m: String) -> Result<T> {
    Err(Error::Msg(m))
}

impl Batch {
    /// The same batch with only its first `width` feature columns: the input of an ensemble
    /// member prepared without the heat-kernel-signature columns (the last ones) that another
    /// member reads.
    pub fn with_feature_width(&self, width: usize) -> Result<Self> {
        let d = self.features.dim(2)?;
        if width == d {
            return Ok(self.clone());
        }
        if width > d {
            return msg(format!(
                "a model reads {width} feature columns, the batch has {d}"
            ));
        }
        Ok(Self {
            features: self.features.narrow(2, 0, width)?.contiguous()?,
            ..self.clone()
        })
    }

    /// Stack bundles (same N and feature width; K may differ, narrower tables are -1 padded).
    /// Refuses, naming the bundle's source, tables whose sizes or indices do not fit.
    pub fn from_bundles(bundles: &[&Bundle], device: &Device) -> Result<Self> {
        let Some(first) = bundles.first() else {
            return msg("cannot build a batch from zero bundles".into());
        };
        let (b, n, d) = (bundles.len(), first.n, first.feature_dim());
        let k = bundles.iter().map(|x| x.k).max().unwrap_or(3).max(1);
        let mut feats = Vec::with_capacity(b * n * d);
        let mut nb = Vec::with_capacity(b * n * k);
        let (mut cl, mut va) = (Vec::with_capacity(b * n), Vec::with_capacity(b * n));
        for x in bundles {
            let src = &x.meta.source;
            if x.n != n || x.feature_dim() != d {
                return msg(format!(
                    "{src}: bundle has N = {} and {} feature columns, the batch {n} and {d}",
                    x.n,
                    x.feature_dim()
                ));
            }
            let sizes = [
                (x.features.len(), n * d, "features"),
                (x.neighbors.len(), n * x.k, "neighbors"),
                (x.cluster.len(), n, "cluster"),
                (x.valid.len(), n, "valid"),
            ];
            if let Some((got, want, name)) = sizes.iter().find(|(g, w, _)| g != w) {
                return msg(format!("{src}: `{name}` has {got} values, expected {want}"));
            }
            feats.extend_from_slice(&x.features);
            for i in 0..n {
                nb.extend_from_slice(&x.neighbors[i * x.k..(i + 1) * x.k]);
                nb.extend(std::iter::repeat_n(-1i64, k - x.k));
            }
            cl.extend_from_slice(&x.cluster);
            va.extend(x.valid.iter().map(|&v| (v != 0) as u8 as f32));
        }
        // Check the structure now, so that a bad bundle is refused here with its name.
        let structure = Structure::new(b, n, k, &va, nb, cl).map_err(|e| {
            let names: Vec<&str> = bundles.iter().map(|x| x.meta.source.as_str()).collect();
            Error::Msg(format!("{}: {e}", names.join(", ")))
        })?;
        Ok(Self {
            features: Tensor::from_vec(feats, (b, n, d), device)?,
            valid: Tensor::from_vec(va, (b, n), device)?,
            num_faces: bundles.iter().map(|x| x.meta.num_faces).collect(),
            num_clusters: bundles.iter().map(|x| x.meta.num_clusters).collect(),
            structure,
        })
    }

    pub fn size(&self) -> usize {
        self.num_faces.len()
    }
}

/// The graph of a batch on the host, checked: real faces are a prefix of each mesh, neighbours
/// are -1 or real faces, cluster ids of real faces are >= 0.
#[derive(Clone)]
pub(crate) struct Structure {
    pub b: usize,
    pub n: usize,
    pub k: usize,
    /// Real faces per mesh.
    pub faces: Vec<usize>,
    /// Clusters per mesh (largest id + 1).
    pub clusters: Vec<usize>,
    /// [B * N * K]
    pub neighbors: Vec<i64>,
    /// [B * N]
    pub cluster: Vec<i64>,
}

impl Structure {
    /// valid: [B * N] (> 0.5 for real faces), neighbors: [B * N * K], cluster: [B * N]
    fn new(
        b: usize,
        n: usize,
        k: usize,
        valid: &[f32],
        neighbors: Vec<i64>,
        cluster: Vec<i64>,
    ) -> Result<Self> {
        if valid.len() != b * n || cluster.len() != b * n || neighbors.len() != b * n * k {
            return msg(format!(
                "valid/cluster/neighbor tables are not [{b}, {n}(, {k})]"
            ));
        }
        let mut faces = Vec::with_capacity(b);
        let mut clusters = Vec::with_capacity(b);
        for m in 0..b {
            let va = &valid[m * n..(m + 1) * n];
            let f = va.iter().take_while(|&&v| v > 0.5).count();
            if va[f..].iter().any(|&v| v > 0.5) {
                return msg(format!("mesh {m}: `valid` must mark a prefix of the rows"));
            }
            if f == 0 {
                return msg(format!("mesh {m} has no real faces"));
            }
            let mut mc = 0usize;
            for i in 0..f {
                let c = cluster[m * n + i];
                if c < 0 {
                    return msg(format!("mesh {m}: face {i} has cluster id {c}"));
                }
                mc = mc.max(c as usize + 1);
                for &j in &neighbors[(m * n + i) * k..(m * n + i + 1) * k] {
                    if j < -1 || j >= f as i64 {
                        return msg(format!("mesh {m}: neighbour {j} of face {i} out of range"));
                    }
                }
            }
            faces.push(f);
            clusters.push(mc);
        }
        Ok(Self {
            b,
            n,
            k,
            faces,
            clusters,
            neighbors,
            cluster,
        })
    }

    /// Distinct real neighbours of face i of mesh m, self excluded.
    fn neighbours_of(&self, m: usize, i: usize) -> Vec<usize> {
        let row = &self.neighbors[(m * self.n + i) * self.k..(m * self.n + i + 1) * self.k];
        let mut out: Vec<usize> = Vec::with_capacity(self.k);
        for &j in row {
            if j >= 0 && j as usize != i && !out.contains(&(j as usize)) {
                out.push(j as usize);
            }
        }
        out
    }

    fn cluster_of(&self, m: usize, i: usize) -> usize {
        self.cluster[m * self.n + i] as usize
    }

    /// Faces of every cluster of mesh m, ascending.
    fn members(&self, m: usize) -> Vec<Vec<usize>> {
        let mut out = vec![Vec::new(); self.clusters[m]];
        for i in 0..self.faces[m] {
            out[self.cluster_of(m, i)].push(i);
        }
        out
    }
}

/// The masks of the dense path; every row allows at least itself.
pub(crate) struct DenseMasks {
    /// A + I (neighbours and self): [B, 1, N, N]
    pub sa_t: Tensor,
    /// C (same cluster): [B, 1, N, N]
    pub ct: Tensor,
    /// valid keys: [B, 1, N, N]
    pub sa_p: Tensor,
    /// Cbar, same-cluster matrix with rows normalised (identity rows for padding): [B, N, N]
    pub cluster_mean: Tensor,
    /// Embedding rows, padding clamped to 0: [B, N] u32
    pub cluster_ids: Tensor,
}

impl DenseMasks {
    pub fn new(s: &Structure, device: &Device) -> Result<Self> {
        let (b, n) = (s.b, s.n);
        let mut sa_t = vec![NEG_INF; b * n * n];
        let mut ct = vec![NEG_INF; b * n * n];
        let mut sa_p = vec![NEG_INF; b * n * n];
        let mut mean = vec![0f32; b * n * n];
        let mut ids = vec![0u32; b * n];
        for m in 0..b {
            let f = s.faces[m];
            let members = s.members(m);
            let base = m * n * n;
            for i in 0..n {
                let row = base + i * n;
                if i >= f {
                    // Padding query: attends to itself only.
                    sa_t[row + i] = 0.0;
                    ct[row + i] = 0.0;
                    sa_p[row + i] = 0.0;
                    mean[row + i] = 1.0;
                    continue;
                }
                sa_t[row + i] = 0.0;
                for j in s.neighbours_of(m, i) {
                    sa_t[row + j] = 0.0;
                }
                let c = s.cluster_of(m, i);
                ids[m * n + i] = c as u32;
                let same = &members[c];
                for &j in same {
                    ct[row + j] = 0.0;
                    mean[row + j] = 1.0 / same.len() as f32;
                }
                sa_p[row..row + f].fill(0.0);
            }
        }
        let t = |v: Vec<f32>| Tensor::from_vec(v, (b, 1, n, n), device);
        Ok(Self {
            sa_t: t(sa_t)?,
            ct: t(ct)?,
            sa_p: t(sa_p)?,
            cluster_mean: Tensor::from_vec(mean, (b, n, n), device)?,
            cluster_ids: Tensor::from_vec(ids, (b, n), device)?,
        })
    }
}

/// Gather indices of the compact path. Faces are laid out [B, F] with F the most real faces of
/// the batch, cluster tokens [B, M] with M the most clusters; the flat indices below point into
/// those layouts flattened to [B * F] and [B * M].
pub(crate) struct CompactIndex {
    /// F
    pub faces: usize,
    /// 1 for real faces: [B, F, 1]
    pub face_valid: Tensor,
    /// SA_t keys of each face, one tensor per key slot (slot 0 = self, then the neighbours):
    /// K + 1 times [B * F] u32 into [B * F]
    pub sa_t_index: Vec<Tensor>,
    /// 0 or NEG_INF per key slot: [B * F, 1, K + 1]
    pub sa_t_bias: Tensor,
    /// The same keys and biases on the host, row by row (the fused kernel's form).
    pub sa_t_gather: Gather,
    /// CT keys of each cluster token (its faces; S = the batch's largest cluster):
    /// [B * M * S] u32 into [B * F]
    pub ct_index: Tensor,
    /// 0 or NEG_INF per slot: [B * M, 1, S]
    pub ct_bias: Tensor,
    /// The same on the host (the fused kernel's form).
    pub ct_gather: Gather,
    /// Cluster token of each face: [B * F] u32 into [B * M]
    pub face_cluster: Tensor,
    /// Embedding row of each cluster token: [B, M] u32
    pub cluster_ids: Tensor,
    /// SA_p key bias: log(cluster size), NEG_INF for empty or padding clusters: [B, 1, 1, M]
    pub sa_p_bias: Tensor,
}

impl CompactIndex {
    pub fn new(s: &Structure, device: &Device) -> Result<Self> {
        let b = s.b;
        let f = s.faces.iter().copied().max().unwrap_or(0);
        let mc = s.clusters.iter().copied().max().unwrap_or(0);
        let members: Vec<Vec<Vec<usize>>> = (0..b).map(|m| s.members(m)).collect();
        let sz = members
            .iter()
            .flat_map(|ms| ms.iter().map(Vec::len))
            .max()
            .unwrap_or(1)
            .max(1);
        let lt = s.k + 1;
        let mut face_valid = vec![0f32; b * f];
        let mut sa_t_index = vec![0u32; b * f * lt];
        let mut sa_t_bias = vec![NEG_INF; b * f * lt];
        let mut ct_index = vec![0u32; b * mc * sz];
        let mut ct_bias = vec![NEG_INF; b * mc * sz];
        let mut face_cluster = vec![0u32; b * f];
        let mut cluster_ids = vec![0u32; b * mc];
        let mut sa_p_bias = vec![NEG_INF; b * mc];
        // `m` indexes the flat per-batch arrays, not only `members`.
        #[allow(clippy::needless_range_loop)]
        for m in 0..b {
            for i in 0..f {
                let row = m * f + i;
                // Self first; padding faces attend to themselves only.
                for slot in 0..lt {
                    sa_t_index[slot * b * f + row] = row as u32;
                }
                sa_t_bias[row * lt] = 0.0;
                face_cluster[row] = (m * mc) as u32;
                if i >= s.faces[m] {
                    continue;
                }
                face_valid[row] = 1.0;
                for (slot, j) in s.neighbours_of(m, i).into_iter().enumerate() {
                    sa_t_index[(1 + slot) * b * f + row] = (m * f + j) as u32;
                    sa_t_bias[row * lt + 1 + slot] = 0.0;
                }
                face_cluster[row] = (m * mc + s.cluster_of(m, i)) as u32;
            }
            for c in 0..mc {
                let tok = m * mc + c;
                cluster_ids[tok] = c as u32;
                // Padding and empty clusters keep all slots masked on face 0 of their mesh:
                // a uniform softmax over masked slots, finite, and never read by a real face.
                ct_index[tok * sz..(tok + 1) * sz].fill((m * f) as u32);
                let Some(faces) = members[m].get(c).filter(|x| !x.is_empty()) else {
                    continue;
                };
                for (slot, &j) in faces.iter().enumerate() {
                    ct_index[tok * sz + slot] = (m * f + j) as u32;
                    ct_bias[tok * sz + slot] = 0.0;
                }
                sa_p_bias[tok] = (faces.len() as f32).ln();
            }
        }
        let u = |v: &[u32]| Tensor::new(v, device);
        let mut sa_t_rows = vec![0u32; b * f * lt];
        for (slot, keys) in sa_t_index.chunks(b * f).enumerate() {
            for (row, &j) in keys.iter().enumerate() {
                sa_t_rows[row * lt + slot] = j;
            }
        }
        Ok(Self {
            faces: f,
            face_valid: Tensor::from_vec(face_valid, (b, f, 1), device)?,
            sa_t_index: sa_t_index
                .chunks(b * f)
                .map(u)
                .collect::<Result<Vec<_>>>()?,
            sa_t_bias: Tensor::new(sa_t_bias.as_slice(), device)?.reshape((b * f, 1, lt))?,
            sa_t_gather: Gather {
                slots: lt,
                index: Arc::new(sa_t_rows),
                bias: Arc::new(sa_t_bias),
            },
            ct_index: u(&ct_index)?,
            ct_bias: Tensor::new(ct_bias.as_slice(), device)?.reshape((b * mc, 1, sz))?,
            ct_gather: Gather {
                slots: sz,
                index: Arc::new(ct_index),
                bias: Arc::new(ct_bias),
            },
            face_cluster: u(&face_cluster)?,
            cluster_ids: Tensor::from_vec(cluster_ids, (b, mc), device)?,
            sa_p_bias: Tensor::from_vec(sa_p_bias, (b, 1, 1, mc), device)?,
        })
    }
}
