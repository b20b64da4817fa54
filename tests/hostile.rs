//! Hostile and careless input (issue 10): each case gives a one-line error or the right
//! result, never an abort, a panic or unbounded memory. Inputs are generated here.

use candle_core::{DType, Device};
use candle_nn::{VarBuilder, VarMap};
use met::checkpoint::{self, ModelInfo};
use met::mesh::InputMesh;
use met::model::{Attention, Config, MeT};
use met::prep::PrepSettings;
use std::path::{Path, PathBuf};
use std::process::Output;

fn met(args: &[&str]) -> Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_met"))
        .args(args)
        .output()
        .expect("run met")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The command failed by itself (exit 1, not a signal) with one stderr line holding `want`.
#[track_caller]
fn fails_with(o: &Output, want: &[&str]) -> String {
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(
        o.status.code(),
        Some(1),
        "status {:?}, stderr:\n{err}",
        o.status
    );
    let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("met: ")).collect();
    assert!(!lines.is_empty(), "no `met:` line in\n{err}");
    let last = lines[lines.len() - 1];
    for w in want {
        assert!(last.contains(w), "`{w}` missing in `{last}`");
    }
    assert!(!err.contains("panicked"), "{err}");
    last.to_string()
}

#[track_caller]
fn succeeds(o: &Output) {
    assert!(
        o.status.success(),
        "status {:?}, stderr:\n{}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
}

/// A flat n x n grid of unit squares, two triangles each: (n+1)^2 vertices, 2 n^2 faces.
fn grid(n: u32) -> InputMesh {
    let mut m = InputMesh::default();
    for y in 0..=n {
        for x in 0..=n {
            m.vertices.push([x as f64, y as f64, 0.0]);
        }
    }
    let id = |x: u32, y: u32| y * (n + 1) + x;
    for y in 0..n {
        for x in 0..n {
            m.faces.push(vec![id(x, y), id(x + 1, y), id(x + 1, y + 1)]);
            m.faces.push(vec![id(x, y), id(x + 1, y + 1), id(x, y + 1)]);
        }
    }
    m
}

fn write_off(path: &Path, m: &InputMesh) {
    std::fs::write(path, met::mesh::off::to_string(m)).unwrap();
}

/// A generic data set: `train/<name>.off` with label 0 on every face.
fn dataset(dir: &Path, meshes: &[(&str, &InputMesh)]) -> PathBuf {
    let root = dir.join("data");
    std::fs::create_dir_all(root.join("train")).unwrap();
    for (name, m) in meshes {
        write_off(&root.join(format!("train/{name}.off")), m);
        let labels: Vec<String> = (0..m.faces.len()).map(|i| (i % 2).to_string()).collect();
        std::fs::write(root.join(format!("train/{name}.txt")), labels.join("\n")).unwrap();
    }
    root
}

/// A tiny model directory (E = 2, 2 classes, widths 8) with prep settings `prep`.
fn tiny_model(dir: &Path, prep: PrepSettings) -> (PathBuf, ModelInfo, VarMap) {
    let cfg = Config {
        in_dim: met::features::feature_width(prep.eigenvectors, prep.hks, prep.sdf),
        num_classes: 2,
        d_t: 8,
        d_p: 8,
        layers: 2,
        heads: 2,
        dropout: 0.0,
        max_clusters: 256,
        skip_columns: 0,
    };
    let info = ModelInfo::new(cfg, prep, vec!["a".into(), "b".into()], Attention::Compact);
    let varmap = VarMap::new();
    MeT::new(
        &info.model,
        VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu),
    )
    .unwrap();
    met::model::seeded_init(&varmap, 1).unwrap();
    let m = dir.join("model");
    checkpoint::write_dir(&m, |d| checkpoint::write_model_files(d, &info, &varmap)).unwrap();
    (m, info, varmap)
}

fn small_prep() -> PrepSettings {
    PrepSettings {
        eigenvectors: 2,
        ..PrepSettings::default()
    }
}

#[test]
fn outputs_never_replace_inputs_links_or_devices() {
    let dir = tempfile::tempdir().unwrap();
    let (model, ..) = tiny_model(dir.path(), small_prep());
    let mesh = dir.path().join("x.off");
    write_off(&mesh, &grid(4));
    let before = std::fs::read(&mesh).unwrap();
    let predict = |extra: &[&str]| {
        let mut a = vec!["predict", s(&mesh), "--model", s(&model)];
        a.extend_from_slice(extra);
        met(&a)
    };
    fails_with(&predict(&["-o", s(&mesh)]), &["x.off", "input"]);
    assert_eq!(
        std::fs::read(&mesh).unwrap(),
        before,
        "input mesh overwritten"
    );
    let same = dir.path().join("same");
    fails_with(
        &predict(&["-o", s(&same), "--ply", s(&same)]),
        &["same", "output"],
    );

    // A symlink stays a link; its target gets the labels.
    let target = dir.path().join("labels-target.json");
    let link = dir.path().join("labels.json");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    succeeds(&predict(&["-o", s(&link)]));
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    assert!(std::fs::read_to_string(&target)
        .unwrap()
        .contains("\"labels\""));
    // A device is written through, not replaced.
    succeeds(&predict(&["-o", "/dev/null"]));
    assert!(!std::fs::metadata("/dev/null").unwrap().is_file());

    // Outputs get the umask's mode, like any program's (not the temp file's 0600).
    use std::os::unix::fs::PermissionsExt;
    let plain = dir.path().join("plain");
    std::fs::File::create(&plain).unwrap();
    let want = std::fs::metadata(&plain).unwrap().permissions().mode() & 0o777;
    let got = std::fs::metadata(&target).unwrap().permissions().mode() & 0o777;
    assert_eq!(got, want, "{got:o} vs {want:o}");
}

#[test]
fn meshes_over_the_vertex_limit_only_are_simplified_not_aborted() {
    let dir = tempfile::tempdir().unwrap();
    // 1225 V / 2312 F: over 1200 vertices, under 2412 faces.
    let g = grid(34);
    // A triangle soup: 1000 separate triangles, 3000 vertices.
    let mut soup = InputMesh::default();
    for i in 0..1000u32 {
        let (x, y) = ((i % 40) as f64 * 2.0, (i / 40) as f64 * 2.0);
        soup.vertices
            .extend([[x, y, 0.0], [x + 1.0, y, 0.0], [x, y + 1.0, 0.3]]);
        soup.faces.push(vec![3 * i, 3 * i + 1, 3 * i + 2]);
    }
    let data = dataset(dir.path(), &[("grid", &g), ("soup", &soup)]);
    let out = dir.path().join("prep");
    let o = met(&["prep", s(&data), "-o", s(&out), "--eigenvectors", "4"]);
    succeeds(&o);
    let b = met::bundle::Bundle::load(&out.join("train/grid.safetensors")).unwrap();
    assert!(b.meta.num_vertices <= 1200 && b.num_faces() <= 2412);
    // The smallest vertex limit: one triangle is left of each, no abort.
    let o = met(&[
        "prep",
        s(&data),
        "-o",
        s(&out),
        "--max-vertices",
        "3",
        "--force",
    ]);
    succeeds(&o);
    for m in ["grid", "soup"] {
        let b = met::bundle::Bundle::load(&out.join(format!("train/{m}.safetensors"))).unwrap();
        assert_eq!((b.meta.num_vertices, b.num_faces()), (3, 1), "{m}");
    }
}

#[test]
fn absurd_sizes_are_refused_before_allocating() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path(), &[("g", &grid(3))]);
    let out = dir.path().join("prep");
    let prep = |extra: &[&str]| {
        let mut a = vec!["prep", s(&data), "-o", s(&out)];
        a.extend_from_slice(extra);
        met(&a)
    };
    fails_with(
        &prep(&["--max-faces", "1000000000000"]),
        &["--max-faces", "262144"],
    );
    fails_with(
        &prep(&["--max-vertices", "1000000000000"]),
        &["--max-vertices"],
    );
    fails_with(
        &prep(&["--eigenvectors", "1000000"]),
        &["--eigenvectors", "256"],
    );
    fails_with(&prep(&["-j", "100000"]), &["--jobs", "1024"]);
    succeeds(&prep(&["--eigenvectors", "2"]));

    // Model widths through --config.
    for (field, value) in [
        ("d_t", "1000000000"),
        ("d_p", "1000000000"),
        ("max_clusters", "1000000000"),
        ("layers", "1000000"),
    ] {
        let cfg = dir.path().join("cfg.json");
        std::fs::write(&cfg, format!("{{\"{field}\": {value}}}")).unwrap();
        let run = dir.path().join(format!("run-{field}"));
        let o = met(&[
            "train",
            "--data",
            s(&out),
            "--out",
            s(&run),
            "--config",
            s(&cfg),
            "--epochs",
            "1",
        ]);
        fails_with(&o, &["cfg.json", field]);
    }

    // A model directory whose config.json is refused by `met predict`, naming that file.
    let (model, info, _) = tiny_model(dir.path(), small_prep());
    let mesh = dir.path().join("m.off");
    write_off(&mesh, &grid(3));
    let predict_refuses = |bad: &ModelInfo| {
        met::atomic::write_json(&model.join("config.json"), bad).unwrap();
        let o = met(&[
            "predict",
            s(&mesh),
            "--model",
            s(&model),
            "-o",
            s(&dir.path().join("l.json")),
        ]);
        fails_with(&o, &["config.json"]);
    };
    // Absurd prep sizes.
    for (e, pad) in [(1_000_000, 2412), (2, 1_000_000_000_000)] {
        let mut bad = info.clone();
        bad.prep.eigenvectors = e;
        bad.prep.pad_to = pad;
        predict_refuses(&bad);
    }
    // A class_area (for --up auto) of the wrong length, out of [0, 1], or not summing to 1.
    let classes = info.classes.len();
    for shares in [
        vec![1.0],
        vec![2.0; classes],
        vec![f64::NAN; classes],
        vec![0.0; classes],
    ] {
        let mut bad = info.clone();
        bad.class_area = Some(shares);
        predict_refuses(&bad);
    }

    // A generic label of a billion is that mesh's error, not a billion classes.
    std::fs::write(data.join("train/g.txt"), "1000000000\n".repeat(18)).unwrap();
    let o = prep(&["--eigenvectors", "2", "--force"]);
    let err = fails_with(&o, &["meshes failed"]);
    let all = String::from_utf8_lossy(&o.stderr);
    assert!(all.contains("label 1000000000 outside"), "{all}\n{err}");
}

/// Peak RSS in KiB of `met <args>` (by /usr/bin/time), and its output.
fn peak_rss(args: &[&str]) -> (u64, Output) {
    let o = std::process::Command::new("/usr/bin/time")
        .arg("-v")
        .arg(env!("CARGO_BIN_EXE_met"))
        .args(args)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    let kb = err
        .lines()
        .find_map(|l| {
            l.trim()
                .strip_prefix("Maximum resident set size (kbytes): ")
        })
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no RSS in {err}"));
    (kb, o)
}

#[test]
fn ply_and_bundle_readers_keep_memory_bounded() {
    if !Path::new("/usr/bin/time").exists() {
        eprintln!("skipped: no /usr/bin/time");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // 10 MB of empty binary faces (each 1 byte: a list length of 0).
    let n = 10_000_000;
    let mut ply = format!(
        "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n\
         property float y\nproperty float z\nelement face {n}\n\
         property list uchar int vertex_indices\nend_header\n"
    )
    .into_bytes();
    ply.extend(std::iter::repeat_n(0u8, 36));
    ply.extend(std::iter::repeat_n(0u8, n));
    let data = dir.path().join("data");
    std::fs::create_dir_all(data.join("train")).unwrap();
    std::fs::write(data.join("train/empty.ply"), &ply).unwrap();
    std::fs::write(data.join("train/empty.txt"), "0\n").unwrap();
    let out = dir.path().join("out");
    let (kb, o) = peak_rss(&["prep", s(&data), "-o", s(&out)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("a face has no vertex ids"), "{err}");
    assert!(kb < 200_000, "prep of a 10 MB PLY peaked at {kb} KiB");

    // `met inspect` reads the header first: a 3 GB sparse file and /dev/zero cost nothing.
    let big = dir.path().join("big.safetensors");
    let f = std::fs::File::create(&big).unwrap();
    f.set_len(3 << 30).unwrap();
    for target in [s(&big), "/dev/zero"] {
        let (kb, o) = peak_rss(&["inspect", target]);
        assert_eq!(o.status.code(), Some(1));
        assert!(String::from_utf8_lossy(&o.stderr).contains("not a valid met bundle"));
        assert!(kb < 100_000, "inspect {target} peaked at {kb} KiB");
    }
}

#[test]
fn high_valence_meshes_take_linear_time() {
    let dir = tempfile::tempdir().unwrap();
    let n = 300_000u32;
    // One 300k-gon (a circle), and a 300k-triangle fan around a raised centre.
    let ring: Vec<[f64; 3]> = (0..n)
        .map(|i| {
            let a = i as f64 / n as f64 * std::f64::consts::TAU;
            [a.cos(), a.sin(), 0.0]
        })
        .collect();
    let gon = InputMesh {
        vertices: ring.clone(),
        faces: vec![(0..n).collect()],
    };
    let mut fan = InputMesh {
        vertices: ring,
        faces: Vec::new(),
    };
    fan.vertices.push([0.0, 0.0, 0.5]);
    fan.faces = (0..n).map(|i| vec![n, i, (i + 1) % n]).collect();
    let data = dataset(dir.path(), &[("gon", &gon), ("fan", &fan)]);
    let out = dir.path().join("out");
    let t = std::time::Instant::now();
    succeeds(&met(&[
        "prep",
        s(&data),
        "-o",
        s(&out),
        "--eigenvectors",
        "4",
        // A flat open disc and an open cone: the shape diameter's rays escape, or meet the
        // surface at grazing angles, and must still give finite columns.
        "--sdf",
    ]));
    // Before the fix: ~30 s each in a release build; now well under a second each there.
    let secs = t.elapsed().as_secs_f64();
    assert!(
        secs < 30.0,
        "prep of two 300k-valence meshes took {secs:.1} s"
    );
}

#[test]
fn inconsistent_model_directories_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (model, info, varmap) = tiny_model(dir.path(), small_prep());
    let mesh = dir.path().join("m.off");
    write_off(&mesh, &grid(3));
    let out = dir.path().join("l.json");
    let predict = || met(&["predict", s(&mesh), "--model", s(&model), "-o", s(&out)]);
    succeeds(&predict());
    let weights = model.join("model.safetensors");
    let good = std::fs::read(&weights).unwrap();
    let tensors = checkpoint::varmap_tensors(&varmap);

    // All-NaN weights.
    let nan: Vec<(String, candle_core::Tensor)> = tensors
        .iter()
        .map(|(k, t)| (k.clone(), (t.zeros_like().unwrap() / 0.0).unwrap()))
        .collect();
    std::fs::write(&weights, checkpoint::tensors_to_bytes(&nan).unwrap()).unwrap();
    fails_with(&predict(), &["model.safetensors", "NaN"]);
    // A tensor relabelled I32.
    let mut int = tensors.clone();
    int[0].1 = int[0].1.to_dtype(DType::I64).unwrap();
    std::fs::write(&weights, checkpoint::tensors_to_bytes(&int).unwrap()).unwrap();
    fails_with(&predict(), &["model.safetensors", "not a float tensor"]);
    std::fs::write(&weights, &good).unwrap();

    // config.json with fewer layers, or other heads, than the weights were made with.
    let cfg_path = model.join("config.json");
    type Edit = (&'static str, fn(&mut ModelInfo));
    let edits: [Edit; 2] = [
        ("layers", |i| i.model.layers = 1),
        ("heads", |i| i.model.heads = 4),
    ];
    for (field, edit) in edits {
        let mut changed = info.clone();
        edit(&mut changed);
        met::atomic::write_json(&cfg_path, &changed).unwrap();
        fails_with(
            &predict(),
            &["model.safetensors", field, "do not belong together"],
        );
    }
    // Weights without the saved config (older files): extra tensors still give it away.
    let mut fewer = info.clone();
    fewer.model.layers = 1;
    met::atomic::write_json(&cfg_path, &fewer).unwrap();
    std::fs::write(&weights, checkpoint::tensors_to_bytes(&tensors).unwrap()).unwrap();
    fails_with(
        &predict(),
        &["model.safetensors", "is not part of the model"],
    );
    std::fs::write(&weights, &good).unwrap();
    // layers: 0 is no model at all.
    let mut zero = info.clone();
    zero.model.layers = 0;
    met::atomic::write_json(&cfg_path, &zero).unwrap();
    fails_with(&predict(), &["config.json", "layers is 0"]);
    met::atomic::write_json(&cfg_path, &info).unwrap();
    succeeds(&predict());
    // Weights saved before `skip_columns` existed (the built-ins among them) lack it in their
    // saved config: it reads as its default, 0, as in config.json.
    let mut old = serde_json::to_value(&info.model).unwrap();
    old.as_object_mut().unwrap().remove("skip_columns");
    let saved =
        std::collections::HashMap::from([(checkpoint::CONFIG_KEY.to_string(), old.to_string())]);
    let bytes = checkpoint::tensors_to_bytes_with(&tensors, Some(saved)).unwrap();
    std::fs::write(&weights, bytes).unwrap();
    succeeds(&predict());
    std::fs::write(&weights, &good).unwrap();
}

#[test]
fn bundles_with_impossible_values_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path(), &[("g", &grid(3))]);
    let out = dir.path().join("prep");
    succeeds(&met(&[
        "prep",
        s(&data),
        "-o",
        s(&out),
        "--eigenvectors",
        "2",
    ]));
    let path = out.join("train/g.safetensors");
    let good = met::bundle::Bundle::load(&path).unwrap();
    type Edit = (&'static str, fn(&mut met::bundle::Bundle));
    let edits: [Edit; 3] = [
        ("label -7", |b| b.labels[0] = -7),
        ("area inf", |b| b.area[1] = f32::INFINITY),
        ("face index 99999", |b| b.faces[2] = 99_999),
    ];
    for (want, edit) in edits {
        let mut b = good.clone();
        edit(&mut b);
        // Written raw: `save` itself refuses such a bundle.
        std::fs::write(&path, b.to_bytes().unwrap()).unwrap();
        let o = met(&["inspect", s(&path)]);
        let w: Vec<&str> = want.split(' ').collect();
        fails_with(&o, &["g.safetensors", w[0], w[1]]);
    }
}

#[test]
fn messages_say_what_is_wrong() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let check = |name: &str, text: &[u8], want: &str| {
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        let o = met(&[
            "predict",
            s(&p),
            "--model",
            s(&d.join("model")),
            "-o",
            s(&d.join("o.json")),
        ]);
        let line = fails_with(&o, &[name, want]);
        assert!(
            !line.contains('{') && !line.contains("ParseError"),
            "{line}"
        );
    };
    tiny_model(d, small_prep());
    check("verts.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\n", "has no faces");
    check(
        "big.obj",
        b"v 0 0 1e39\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
        "beyond",
    );
    let mut digits = b"v 0 0 ".to_vec();
    digits.extend(std::iter::repeat_n(b'9', 3_000_000));
    digits.extend(b".5.5\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    check("digits.obj", &digits, "`v` line");
    check(
        "extra.off",
        b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 2 1\n",
        "more data after the 1 faces",
    );
    check(
        "four.off",
        b"4OFF\n3 1 0\n0 0 0 0\n1 0 0 0\n0 1 0 0\n3 0 1 2\n",
        "4-dimensional",
    );
    check(
        "bad.ply",
        b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n0\n",
        "no `y` property",
    );
    check("bad2.ply", b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 x\n", "malformed or truncated `face` entry");

    // d_t 0 names the field; lr nan says there is no checkpoint yet.
    let data = dataset(d, &[("g", &grid(3))]);
    let out = d.join("prep");
    succeeds(&met(&[
        "prep",
        s(&data),
        "-o",
        s(&out),
        "--eigenvectors",
        "2",
    ]));
    let cfg = d.join("zero.json");
    std::fs::write(&cfg, "{\"d_t\": 0}").unwrap();
    let run = d.join("run");
    let train = |extra: &[&str]| {
        let mut a = vec![
            "train",
            "--data",
            s(&out),
            "--out",
            s(&run),
            "--epochs",
            "1",
        ];
        a.extend_from_slice(extra);
        met(&a)
    };
    fails_with(&train(&["--config", s(&cfg)]), &["zero.json", "d_t is 0"]);
    // Inline JSON is read as such, and its errors name the flag.
    fails_with(
        &train(&["--config", r#"{"layers": 0}"#]),
        &["--config", "layers"],
    );
    fails_with(
        &train(&["--config", r#"{"dropout": "#]),
        &["--config", "not valid JSON"],
    );
    fails_with(
        &train(&["--lr", "nan"]),
        &["--lr must be a positive number"],
    );
    fails_with(&train(&["--lr", "inf"]), &["--lr"]);
    assert!(!run.join("last").exists());
}

#[test]
fn closed_stdout_is_success() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path(), &[("g", &grid(3))]);
    let out = dir.path().join("prep");
    succeeds(&met(&[
        "prep",
        s(&data),
        "-o",
        s(&out),
        "--eigenvectors",
        "2",
    ]));
    // `met inspect ... | true`: the reader is gone before met writes.
    let o = std::process::Command::new("bash")
        .arg("-c")
        .arg(format!(
            "'{}' inspect '{}' | true; echo \"${{PIPESTATUS[0]}}\"",
            env!("CARGO_BIN_EXE_met"),
            out.join("train/g.safetensors").display()
        ))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(text.trim(), "0", "exit status of met; stderr: {err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// An ensemble directory (met::ensemble) whose ensemble.json is not valid, names a member
/// outside it or one that is not there, or is of a newer version, is refused in one line
/// naming the file or member; the same directory intact labels the mesh.
#[test]
fn predict_refuses_a_broken_ensemble() {
    let dir = tempfile::tempdir().unwrap();
    let (model, _, _) = tiny_model(dir.path(), small_prep());
    let mesh = dir.path().join("m.off");
    write_off(&mesh, &grid(3));
    let ens = dir.path().join("ens");
    met::ensemble::write(&[model.clone(), model], &ens).unwrap();
    let out = dir.path().join("l.json");
    let predict = || met(&["predict", s(&mesh), "--model", s(&ens), "-o", s(&out)]);
    let o = predict();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let json = ens.join("ensemble.json");
    let with = |members: &str, version: u32| {
        format!(r#"{{"format": "met-ensemble", "version": {version}, "members": {members}}}"#)
    };
    for (text, says) in [
        (
            "{".to_string(),
            vec!["ensemble.json", "not a valid met ensemble"],
        ),
        (
            with(r#"["../model"]"#, 1),
            vec!["ensemble.json", "not a directory name inside"],
        ),
        (with(r#"["0", "7"]"#, 1), vec!["ens/7", "not found"]),
        (
            with(r#"["0"]"#, 9),
            vec!["ensemble.json", "newer than this met"],
        ),
    ] {
        std::fs::write(&json, text).unwrap();
        fails_with(&predict(), &says);
    }
}
