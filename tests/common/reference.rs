//! The model tests' inputs: real bundles built straight from the reference files (so the model
//! tests do not depend on the prep pipeline), seeded models, a loss and comparisons.

use super::data::reference_dir;
use candle_core::{DType, Device, Result, Tensor};
use candle_nn::{VarBuilder, VarMap};
use met::bundle::{Bundle, BundleMeta};
use met::model::{seeded_init, Attention, Batch, Config, MeT};
use safetensors::SafeTensors;

/// One reference mesh per MeshCNN set, and the others.
pub const CHAIRS: &str = "coseg_chairs__0001";
pub const VASES: &str = "coseg_vases__0001";
pub const ALIENS: &str = "coseg_aliens__1";
pub const HUMAN: &str = "human_seg__faust__tr_reg_000";
pub const EVERY_SET: [&str; 4] = [CHAIRS, VASES, ALIENS, HUMAN];

fn f64s(st: &SafeTensors, name: &str) -> Vec<f64> {
    let t = st
        .tensor(name)
        .unwrap_or_else(|e| panic!("tensor {name}: {e}"));
    t.data()
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

fn i64s(st: &SafeTensors, name: &str) -> Vec<i64> {
    let t = st
        .tensor(name)
        .unwrap_or_else(|e| panic!("tensor {name}: {e}"));
    t.data()
        .chunks_exact(8)
        .map(|c| i64::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

/// A bundle of reference mesh `name` (`<set>__<stem>`) padded to N = F + `pad` rows. Ward
/// labels are renumbered by each cluster's smallest face, as prep does.
pub fn reference_bundle(name: &str, pad: usize) -> Bundle {
    let path = reference_dir().join(format!("{name}.safetensors"));
    let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let st = SafeTensors::deserialize(&bytes).unwrap();
    let features = f64s(&st, "features");
    let neighbors = i64s(&st, "neighbors");
    let ward = i64s(&st, "ward");
    let area = f64s(&st, "area");
    let labels = i64s(&st, "face_labels");
    let f = ward.len();
    let d = features.len() / f;
    let k = neighbors.len() / f;
    let n = f + pad;
    let mut renumber = std::collections::HashMap::new();
    let cluster: Vec<i64> = ward
        .iter()
        .map(|c| {
            let next = renumber.len() as i64;
            *renumber.entry(*c).or_insert(next)
        })
        .chain(std::iter::repeat_n(-1, pad))
        .collect();
    let mut feats: Vec<f32> = features.iter().map(|&x| x as f32).collect();
    feats.resize(n * d, 0.0);
    let mut nb = neighbors.clone();
    nb.resize(n * k, -1);
    let mut ar: Vec<f32> = area.iter().map(|&x| x as f32).collect();
    ar.resize(n, 0.0);
    let mut lb = labels.clone();
    lb.resize(n, -1);
    Bundle {
        meta: BundleMeta {
            version: met::bundle::VERSION,
            source: format!("reference/{name}"),
            split: "train".into(),
            num_faces: f,
            num_vertices: 0,
            num_clusters: renumber.len(),
            eigenvectors: d - 12,
            lambda: 8.0,
            hks: 0,
            sdf: 0,
            standardise: Default::default(),
        },
        n,
        k,
        features: feats,
        neighbors: nb,
        cluster,
        valid: (0..n).map(|i| (i < f) as u8).collect(),
        area: ar,
        labels: lb,
        vertices: vec![],
        faces: vec![],
    }
}

/// Classes of a bundle (largest label + 1).
pub fn num_classes(bundles: &[&Bundle]) -> usize {
    bundles
        .iter()
        .flat_map(|b| b.labels.iter())
        .copied()
        .max()
        .unwrap_or(0) as usize
        + 1
}

/// A model whose variables are drawn from `seed`.
pub fn seeded_model(cfg: &Config, seed: u64) -> (VarMap, MeT) {
    let varmap = VarMap::new();
    let vb = VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu);
    let model = MeT::new(cfg, vb).unwrap();
    seeded_init(&varmap, seed).unwrap();
    (varmap, model)
}

pub fn batch(bundles: &[&Bundle]) -> Batch {
    Batch::from_bundles(bundles, &Device::Cpu).unwrap()
}

/// Mean cross-entropy over the labelled real faces of a batch.
pub fn loss(logits: &Tensor, bundles: &[&Bundle]) -> Result<Tensor> {
    let (b, n, c) = logits.dims3()?;
    let mut rows = Vec::new();
    let mut targets = Vec::new();
    for (m, x) in bundles.iter().enumerate() {
        for i in 0..n {
            if x.valid[i] == 1 && x.labels[i] >= 0 {
                rows.push((m * n + i) as u32);
                targets.push(x.labels[i] as u32);
            }
        }
    }
    let rows = Tensor::new(rows, logits.device())?;
    let targets = Tensor::new(targets, logits.device())?;
    let picked = logits.reshape((b * n, c))?.index_select(&rows, 0)?;
    candle_nn::loss::cross_entropy(&picked, &targets)
}

/// Face accuracy over labelled real faces.
pub fn accuracy(logits: &Tensor, bundles: &[&Bundle]) -> f64 {
    let pred: Vec<Vec<u32>> = logits.argmax(2).unwrap().to_vec2().unwrap();
    let (mut ok, mut all) = (0usize, 0usize);
    for (m, x) in bundles.iter().enumerate() {
        for (i, &p) in pred[m].iter().enumerate().take(x.n) {
            if x.valid[i] == 1 && x.labels[i] >= 0 {
                all += 1;
                ok += (p as i64 == x.labels[i]) as usize;
            }
        }
    }
    ok as f64 / all as f64
}

/// Values of the real-face rows of logits [B, N, C], flattened.
pub fn real_rows(logits: &Tensor, bundles: &[&Bundle]) -> Vec<f32> {
    let v: Vec<Vec<Vec<f32>>> = logits.to_vec3().unwrap();
    assert_eq!(v.len(), bundles.len());
    let mut out = Vec::new();
    for (rows, x) in v.iter().zip(bundles) {
        for row in &rows[..x.meta.num_faces] {
            out.extend_from_slice(row);
        }
    }
    out
}

/// max |a - b| / max |a|: difference relative to the scale of `a`.
pub fn rel_diff(a: &[f32], b: &[f32]) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = a.iter().fold(0f32, |s, x| s.max(x.abs())) as f64;
    let diff = a.iter().zip(b).fold(0f32, |s, (x, y)| s.max((x - y).abs())) as f64;
    diff / scale.max(1e-30)
}

pub fn all_finite(t: &Tensor) -> bool {
    t.flatten_all()
        .unwrap()
        .to_vec1::<f32>()
        .unwrap()
        .iter()
        .all(|x| x.is_finite())
}

/// `steps` AdamW steps on `bundles` (compact path, dropout as configured).
pub fn train_steps(varmap: &VarMap, model: &MeT, bundles: &[&Bundle], steps: usize, lr: f64) {
    use candle_nn::Optimizer;
    let params = candle_nn::ParamsAdamW {
        lr,
        weight_decay: 0.01,
        ..Default::default()
    };
    let mut opt = candle_nn::AdamW::new(varmap.all_vars(), params).unwrap();
    let b = batch(bundles);
    for _ in 0..steps {
        let logits = model.forward(&b, Attention::Compact, true).unwrap();
        opt.backward_step(&loss(&logits, bundles).unwrap()).unwrap();
    }
}

/// A config of `preset` ("small" | "paper") with `layers` layers for these bundles.
pub fn config(preset: &str, bundles: &[&Bundle], layers: usize) -> Config {
    let in_dim = bundles[0].feature_dim();
    let classes = num_classes(bundles);
    let mut cfg = match preset {
        "small" => Config::small(in_dim, classes),
        "paper" => Config::paper(in_dim, classes),
        _ => panic!("preset {preset}"),
    };
    cfg.layers = layers;
    cfg
}
