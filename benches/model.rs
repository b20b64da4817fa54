//! MeT speed and memory: both attention paths at both presets, forward and train step
//! (forward + backward + AdamW), on real meshes of fixtures/reference/data prepared by
//! `met::prep` (padded to N = 2412, the prep default), plus one dense masked attention at d = 512 (issue 3's yardstick).
//!
//! `cargo bench --bench model` (release). Every case runs in a child process of this binary so
//! that its peak memory (VmHWM of /proc/self/status) is its own. Environment:
//! `MET_BENCH_CASES=paper-dense-train,...` to run a subset; `MET_BENCH_REPS` (default 3) timed
//! repetitions after one warm-up (dense paper cases run once, no warm-up: they take minutes);
//! `MET_BENCH_JOBS` worker threads of the forward and train cases (default: every core; the
//! meshes run in parallel, each with single-threaded ops, as in `met train` and `met eval`).
//! FLOP figures are matrix-product FLOPs per mesh counted from the shapes (elementwise work
//! such as masking and softmax is not counted); a train step is counted as 3x forward.

use candle_core::{DType, Device, Tensor};
use candle_nn::{VarBuilder, VarMap};
use met::bundle::Bundle;
use met::model::Preset;
use met::model::{Attention, Config, MeT, MultiHeadAttention};
use met::parallel::Workers;
use met::prep::PrepSettings;
use met::train::optim::{AdamW, AdamWParams};
use met::train::step::Step;
use std::process::Command;
use std::time::Instant;

const N: usize = 2412;
const CHAIRS: (&str, &str) = ("coseg_chairs", "0001");
const HUMAN: (&str, &str) = ("human_seg", "faust__tr_reg_000");

/// A mesh of fixtures/reference/data (set, stem) as `met prep` prepares it (N = 2412).
fn prepared((set, stem): (&str, &str)) -> Bundle {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/reference/data");
    let ds = met::dataset::Dataset::open(&root.join(set)).expect("fixture set");
    let item = ds
        .items
        .iter()
        .find(|i| i.stem == stem)
        .expect("fixture mesh");
    let settings = PrepSettings::default();
    assert_eq!(settings.pad_to, N);
    met::prep::prepare_item(&ds, item, &settings)
        .expect("prep")
        .bundle
}

/// A `preset` model with `layers` layers for these bundles, its variables drawn from `seed`.
fn seeded_model(
    preset: Preset,
    bundles: &[&Bundle],
    layers: usize,
    seed: u64,
) -> (Config, VarMap, MeT) {
    let classes = bundles
        .iter()
        .flat_map(|b| &b.labels)
        .max()
        .map_or(1, |&l| l as usize + 1);
    let mut cfg = preset.config(bundles[0].feature_dim(), classes);
    cfg.layers = layers;
    let varmap = VarMap::new();
    let model = MeT::new(
        &cfg,
        VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu),
    )
    .expect("model");
    met::model::seeded_init(&varmap, seed).expect("init");
    (cfg, varmap, model)
}

fn peak_rss_mib() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|kb| kb.parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

/// The benchmark batch: a chair (1000 faces, 62 clusters) and a human (1500 faces, 94
/// clusters); only the human for `one` (dense at the paper preset: two meshes do not fit 24 GiB).
fn meshes(one: bool) -> Vec<Bundle> {
    if one {
        return vec![prepared(HUMAN)];
    }
    vec![prepared(CHAIRS), prepared(HUMAN)]
}

/// Matrix-product FLOPs of one forward pass of one mesh.
fn flops(cfg: &Config, attention: Attention, x: &Bundle) -> f64 {
    let (dt, dp, c, din) = (
        cfg.d_t as f64,
        cfg.d_p as f64,
        cfg.num_classes as f64,
        cfg.in_dim as f64,
    );
    let f = x.meta.num_faces as f64;
    let mut sizes = std::collections::HashMap::new();
    for &cl in &x.cluster[..x.meta.num_faces] {
        *sizes.entry(cl).or_insert(0usize) += 1;
    }
    let m = sizes.len() as f64;
    let s = *sizes.values().max().unwrap_or(&1) as f64;
    let k1 = x.k as f64 + 1.0;
    let (layers, cluster_layers) = (cfg.layers as f64, cfg.layers.saturating_sub(1) as f64);
    match attention {
        Attention::Dense => {
            let n = x.n as f64;
            let t_layer = 2.0 * n * n * dp + 2.0 * n * dp * dt   // TC: Cbar P, FF_tc
                + 8.0 * n * dt * dt + 4.0 * n * n * dt              // SA_t
                + 2.0 * n * dt * dt; // R_t
            let p_layer = 4.0 * n * dp * dp + 4.0 * n * dt * dp + 4.0 * n * n * dp // CT
                + 8.0 * n * dp * dp + 4.0 * n * n * dp               // SA_p
                + 2.0 * n * dp * dp; // R_p
            2.0 * n * din * dt
                + layers * t_layer
                + cluster_layers * p_layer
                + 2.0 * n * dt * dt
                + 2.0 * n * dt * c
        }
        Attention::Compact => {
            let h = cfg.heads as f64;
            let t_layer = 2.0 * m * dp * dt                       // TC on cluster tokens
                + 8.0 * f * dt * dt + 4.0 * f * k1 * dt             // SA_t over K + 1 keys
                + 2.0 * f * dt * dt; // R_t
                                     // CT: q and o on M tokens, W_k folded into q and W_v after the sum (d_t wide),
                                     // scores and sum over S slots per head.
            let p_layer = 4.0 * m * dp * dp + 4.0 * m * dp * dt + 4.0 * m * h * s * dt
                + 8.0 * m * dp * dp + 4.0 * m * m * dp               // SA_p on M tokens
                + 2.0 * m * dp * dp; // R_p
            2.0 * f * din * dt
                + layers * t_layer
                + cluster_layers * p_layer
                + 2.0 * f * dt * dt
                + 2.0 * f * dt * c
        }
    }
}

/// Worker threads of the mesh-parallel cases: `MET_BENCH_JOBS`, default every core.
fn workers() -> Workers {
    let jobs = std::env::var("MET_BENCH_JOBS")
        .ok()
        .and_then(|j| j.parse().ok());
    Workers::new(jobs, &Device::Cpu).expect("workers")
}

/// One case in this (child) process; prints one tab-separated result line.
///
/// forward: `met::eval::score` over the batch (one mesh per pass, the passes on the workers);
/// train: one optimiser step of `met train` (one mesh per micro-batch on the workers, dropout
/// 0.1, gradients summed in batch order, AdamW).
fn run_case(preset: &str, attention: Attention, train: bool, reps: usize, warmup: bool) {
    // As `met train` and `met eval` do at start-up (bin/met.rs).
    met::model::alloc::tune_malloc();
    let workers = workers();
    let meshes = meshes(preset == "paper" && attention == Attention::Dense);
    let bundles: Vec<&Bundle> = meshes.iter().collect();
    let which = if preset == "paper" {
        Preset::Paper
    } else {
        Preset::Small
    };
    let (cfg, varmap, model) = seeded_model(which, &bundles, 4, 1);
    let mut opt = AdamW::new(&varmap, AdamWParams::default()).expect("optimiser");
    let eval_vb = met::model::detached(&varmap, &Device::Cpu);
    let eval_model = met::model::MeT::new(&cfg, eval_vb).expect("model");
    let ids: Vec<usize> = (0..bundles.len()).collect();
    let step = |opt: &mut AdamW| {
        if train {
            let step = Step {
                model: &model,
                vars: opt.vars(),
                attention,
                device: &Device::Cpu,
                workers: &workers,
                micro: 1,
                augment: None,
                seed: 1,
                epoch: 1,
                label_smoothing: 0.0,
                teacher: None,
            };
            let out = step.gradients(&bundles, &ids, opt.step + 1).expect("step");
            assert!(out.bad_loss.is_none());
            opt.apply_on(&out.grads.grads, Some(&workers))
                .expect("update");
        } else {
            let scores =
                met::eval::score(&eval_model, &bundles, 1, attention, &Device::Cpu, &workers)
                    .expect("forward");
            assert!(scores.loss.is_some_and(f64::is_finite));
        }
    };
    if warmup {
        step(&mut opt);
    }
    let t = Instant::now();
    for _ in 0..reps {
        step(&mut opt);
    }
    let secs = t.elapsed().as_secs_f64() / reps as f64;
    let per_mesh: f64 = bundles
        .iter()
        .map(|x| flops(&cfg, attention, x))
        .sum::<f64>()
        / bundles.len() as f64
        * if train { 3.0 } else { 1.0 };
    println!(
        "RESULT\t{preset}\t{attention:?}\t{}\t{}\t{}\t{:.3}\t{:.3}\t{:.1}\t{:.1}\t{:.1}",
        if train { "train" } else { "forward" },
        bundles.len(),
        workers.jobs(),
        secs / bundles.len() as f64,
        bundles.len() as f64 / secs,
        peak_rss_mib(),
        per_mesh / 1e9,
        per_mesh * bundles.len() as f64 / secs / 1e9,
    );
}

/// One dense masked MHA over 2412 tokens at d = 512, 8 heads (mask: A + I of the human mesh).
fn run_attention_yardstick(reps: usize) {
    let human = prepared(HUMAN);
    let mut bias = vec![met::model::NEG_INF; N * N];
    for i in 0..N {
        bias[i * N + i] = 0.0;
        if i < 1500 {
            for &j in &human.neighbors[i * human.k..(i + 1) * human.k] {
                if j >= 0 {
                    bias[i * N + j as usize] = 0.0;
                }
            }
        }
    }
    let dev = Device::Cpu;
    let bias = Tensor::from_vec(bias, (1, 1, N, N), &dev).unwrap();
    let varmap = VarMap::new();
    let mha = MultiHeadAttention::new(
        512,
        512,
        512,
        8,
        VarBuilder::from_varmap(&varmap, DType::F32, &dev),
    )
    .unwrap();
    met::model::seeded_init(&varmap, 3).unwrap();
    let x = candle_core::Var::from_tensor(
        &Tensor::from_vec(
            (0..N * 512)
                .map(|i| ((i * 7919 % 1000) as f32 / 500.0) - 1.0)
                .collect(),
            (1, N, 512),
            &dev,
        )
        .unwrap(),
    )
    .unwrap();
    for bwd in [false, true] {
        let t = Instant::now();
        for _ in 0..reps {
            let y = mha.dense(x.as_tensor(), x.as_tensor(), &bias).unwrap();
            if bwd {
                y.sum_all().unwrap().backward().unwrap();
            } else {
                y.sum_all().unwrap().to_scalar::<f32>().unwrap();
            }
        }
        let secs = t.elapsed().as_secs_f64() / reps as f64;
        let flops = 2.0 * 4.0 * N as f64 * 512.0 * 512.0 + 4.0 * (N * N) as f64 * 512.0;
        println!(
            "ATTN\t{}\t{secs:.3}\t{:.1}\t{:.1}",
            if bwd { "fwd+bwd" } else { "forward" },
            peak_rss_mib(),
            flops * if bwd { 3.0 } else { 1.0 } / 1e9
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let reps: usize = std::env::var("MET_BENCH_REPS")
        .ok()
        .and_then(|r| r.parse().ok())
        .unwrap_or(3);
    if let Some(i) = args.iter().position(|a| a == "--case") {
        let name = &args[i + 1];
        if name == "attention" {
            return run_attention_yardstick(reps);
        }
        let parts: Vec<&str> = name.split('-').collect();
        let attention = if parts[1] == "dense" {
            Attention::Dense
        } else {
            Attention::Compact
        };
        let slow = parts[0] == "paper" && attention == Attention::Dense;
        let reps = if slow { 1 } else { reps };
        return run_case(parts[0], attention, parts[2] == "train", reps, !slow);
    }
    let all: Vec<String> = ["small", "paper"]
        .iter()
        .flat_map(|p| {
            ["compact", "dense"].iter().flat_map(move |a| {
                ["forward", "train"]
                    .iter()
                    .map(move |m| format!("{p}-{a}-{m}"))
            })
        })
        .chain(["attention".to_string()])
        .collect();
    let wanted: Vec<String> = match std::env::var("MET_BENCH_CASES") {
        Ok(list) => list.split(',').map(str::to_string).collect(),
        Err(_) => all,
    };
    let exe = std::env::current_exe().expect("bench executable");
    println!(
        "batch: {}/{} (1000 faces) + {}/{} (1500 faces), N = {N}; {} threads",
        CHAIRS.0,
        CHAIRS.1,
        HUMAN.0,
        HUMAN.1,
        std::thread::available_parallelism().map_or(0, |n| n.get())
    );
    println!("preset\tpath\tmode\tB\tjobs\ts/mesh\tmeshes/s\tpeak MiB\tGFLOP/mesh\tGFLOP/s");
    for case in wanted {
        let out = Command::new(&exe)
            .args(["--case", &case])
            .output()
            .expect("child");
        let text = String::from_utf8_lossy(&out.stdout);
        if !out.status.success() {
            println!("{case}: failed: {}", String::from_utf8_lossy(&out.stderr));
            continue;
        }
        for line in text.lines() {
            if let Some(rest) = line.strip_prefix("RESULT\t") {
                println!("{rest}");
            } else if let Some(rest) = line.strip_prefix("ATTN\t") {
                println!("dense MHA N={N} d=512 h=8\t{rest}  (s, peak MiB, GFLOP)");
            }
        }
    }
}
