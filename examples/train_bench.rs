//! Benchmark of the commands around the model, on real data (run with `--release`):
//!
//! ```sh
//! cargo run --release --example train_bench -- [DATA_SET] [EPOCHS] [ATTENTION]
//! ```
//!
//! Prepares DATA_SET (default ../shared/data/coseg_vases), trains the `small` preset for EPOCHS
//! (default 2) with batch 12 / micro-batch 2, evaluates on the test split, and labels one test
//! mesh subdivided 1-to-4 three times (64x its faces). Prints wall times and meshes/s.

use clap::Parser;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Parser)]
struct Prep {
    #[command(flatten)]
    a: met::prep::PrepArgs,
}
#[derive(Parser)]
struct Train {
    #[command(flatten)]
    a: met::train::TrainArgs,
}
#[derive(Parser)]
struct Eval {
    #[command(flatten)]
    a: met::eval::EvalArgs,
}
#[derive(Parser)]
struct Predict {
    #[command(flatten)]
    a: met::predict::PredictArgs,
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let data = args
        .first()
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("../shared/data/coseg_vases"));
    let epochs = args.get(1).cloned().unwrap_or_else(|| "2".into());
    let attention = args.get(2).cloned().unwrap_or_else(|| "dense".into());
    anyhow::ensure!(data.is_dir(), "{}: data set not found", data.display());
    let tmp = tempfile::tempdir()?;
    let prepared = tmp.path().join("prepared");
    let run = tmp.path().join("run");
    let s = |p: &Path| p.display().to_string();

    let t = Instant::now();
    met::prep::run(&Prep::parse_from(["prep", &s(&data), "-o", &s(&prepared)]).a)?;
    println!("prep: {:.1} s", t.elapsed().as_secs_f64());

    let t = Instant::now();
    let train = Train::parse_from([
        "train",
        "--data",
        &s(&prepared),
        "--out",
        &s(&run),
        "--preset",
        "small",
        "--epochs",
        &epochs,
        "--batch-size",
        "12",
        "--micro-batch",
        "2",
        "--attention",
        &attention,
    ]);
    met::train::run(&train.a)?;
    println!("train: {:.1} s in all", t.elapsed().as_secs_f64());
    for line in std::fs::read_to_string(run.join("metrics.jsonl"))?.lines() {
        let m: met::train::EpochMetrics = serde_json::from_str(line)?;
        println!(
            "  epoch {}: {:.1} s, {:.3} train meshes/s, train acc {:.2}%, val acc {}",
            m.epoch,
            m.seconds,
            m.meshes_per_second,
            100.0 * m.train_accuracy,
            m.val_accuracy
                .map_or("-".into(), |v| format!("{:.2}%", 100.0 * v))
        );
    }

    for att in ["dense", "compact"] {
        let eval = Eval::parse_from([
            "eval",
            "--data",
            &s(&prepared),
            "--model",
            &s(&run),
            "--attention",
            att,
        ]);
        let t = Instant::now();
        let r = met::eval::evaluate(&eval.a)?;
        println!(
            "eval ({att}): {} meshes in {:.1} s, {:.2} meshes/s, area acc {:.2}%, soft-edge {}",
            r.summary.meshes,
            t.elapsed().as_secs_f64(),
            r.meshes_per_second,
            100.0 * r.summary.area_accuracy,
            r.summary
                .soft_edge_accuracy
                .map_or("-".into(), |v| format!("{:.2}%", 100.0 * v))
        );
    }

    // A test mesh subdivided three times.
    let manifest = met::prep::Manifest::load(&prepared.join(met::prep::MANIFEST_FILE))?;
    let first = manifest.splits["test"][0].clone();
    let source = met::bundle::Bundle::load(&prepared.join(first))?
        .meta
        .source;
    let mut mesh = met::mesh::load(&data.join(source))?;
    for _ in 0..3 {
        mesh = subdivide(&mesh);
    }
    let big = tmp.path().join("big.obj");
    write_obj(&big, &mesh)?;
    let labels = tmp.path().join("labels.json");
    let ply = tmp.path().join("labels.ply");
    for att in ["dense", "compact"] {
        let predict = Predict::parse_from([
            "predict",
            &s(&big),
            "--model",
            &s(&run),
            "-o",
            &s(&labels),
            "--ply",
            &s(&ply),
            "--attention",
            att,
        ]);
        let t = Instant::now();
        met::predict::run(&predict.a)?;
        println!(
            "predict ({att}): {} faces in {:.2} s (prep, model, labels.json and PLY)",
            mesh.faces.len(),
            t.elapsed().as_secs_f64()
        );
    }
    Ok(())
}

/// 1-to-4 midpoint subdivision of a triangle mesh.
fn subdivide(m: &met::mesh::InputMesh) -> met::mesh::InputMesh {
    let mut v = m.vertices.clone();
    let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
    let mut faces = Vec::with_capacity(4 * m.faces.len());
    for f in &m.faces {
        let t = [f[0], f[1], f[2]];
        let mut c = [0u32; 3];
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            c[k] = *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                let (p, q) = (v[a as usize], v[b as usize]);
                v.push([0, 1, 2].map(|i| 0.5 * (p[i] + q[i])));
                (v.len() - 1) as u32
            });
        }
        faces.push(vec![t[0], c[0], c[2]]);
        faces.push(vec![c[0], t[1], c[1]]);
        faces.push(vec![c[2], c[1], t[2]]);
        faces.push(vec![c[0], c[1], c[2]]);
    }
    met::mesh::InputMesh { vertices: v, faces }
}

fn write_obj(p: &Path, m: &met::mesh::InputMesh) -> std::io::Result<()> {
    use std::io::Write;
    let mut w = std::io::BufWriter::new(std::fs::File::create(p)?);
    for x in &m.vertices {
        writeln!(w, "v {} {} {}", x[0], x[1], x[2])?;
    }
    for f in &m.faces {
        writeln!(w, "f {} {} {}", f[0] + 1, f[1] + 1, f[2] + 1)?;
    }
    w.flush()
}
