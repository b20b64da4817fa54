//! What `met predict` writes for a person: GLB that passes the Khronos validator, OBJ and PLY
//! that re-read to the same faces with one colour per class, PNG renders whose colours follow
//! the visible area, text labels, folder runs that finish past a broken mesh; and `met plot`.

mod common;
use common::meshes::*;
use common::{assert_fails_with, met, s, stderr};
use met::mesh::InputMesh;
use met::output::{self, class_color, ColorMode, Labelled};
use std::path::PathBuf;

fn classes3() -> Vec<String> {
    ["low part", "middle", "high"].map(String::from).to_vec()
}

/// Run the Khronos glTF validator (.ci/gltf, installed by .ci/run) over `files`; every file
/// must have zero errors. Without the validator installed the check is skipped outside CI.
fn khronos_validate(files: &[PathBuf]) {
    let script = repo().join(".ci/gltf/validate.mjs");
    if !repo().join(".ci/gltf/node_modules/gltf-validator").is_dir() {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must install the glTF validator (.ci/run: npm install in .ci/gltf)"
        );
        eprintln!("SKIPPED: glTF validator not installed (cd .ci/gltf && npm install)");
        return;
    }
    let o = std::process::Command::new("node")
        .arg(&script)
        .args(files)
        .output()
        .expect("node runs");
    let out = String::from_utf8_lossy(&o.stdout);
    eprintln!("{out}");
    assert!(o.status.success(), "validator: {out}\n{}", stderr(&o));
    for line in out.lines() {
        let r: serde_json::Value = serde_json::from_str(line).unwrap();
        assert_eq!(r["errors"], 0, "{line}");
        assert_eq!(r["warnings"], 0, "{line}");
    }
    assert_eq!(out.lines().count(), files.len());
}

#[test]
fn glb_passes_the_khronos_validator() {
    let dir = tempfile::tempdir().unwrap();
    let (chair, _) = chair();
    let labels = bands(&chair);
    let classes = classes3();
    let a = dir.path().join("chair.glb");
    output::glb::write(
        &a,
        &Labelled::new(&chair, &labels, &classes, &a).unwrap(),
        "chair",
    )
    .unwrap();
    // Polygons (fanned), and a class no face has (material only).
    let quads = InputMesh {
        vertices: vec![
            [0., 0., 0.],
            [1., 0., 0.],
            [1., 1., 0.],
            [0., 1., 0.],
            [2., 0., 0.],
            [2., 1., 0.],
        ],
        faces: vec![vec![0, 1, 2, 3], vec![1, 4, 5, 2]],
    };
    let b = dir.path().join("quads.glb");
    output::glb::write(
        &b,
        &Labelled::new(&quads, &[2, 0], &classes, &b).unwrap(),
        "quads",
    )
    .unwrap();
    khronos_validate(&[a, b]);
}

#[test]
fn obj_and_ply_reread_to_the_same_faces_with_one_colour_per_class() {
    let dir = tempfile::tempdir().unwrap();
    let (chair, _) = chair();
    let want = face_corners(&chair);
    let labels = bands(&chair);
    let classes = classes3();
    let obj = dir.path().join("chair.obj");
    let m = Labelled::new(&chair, &labels, &classes, &obj).unwrap();
    output::obj::write(&obj, &m).unwrap();
    assert!(same_faces(
        &face_corners(&met::mesh::load(&obj).unwrap()),
        &want,
        0.0
    ));
    // usemtl per face = the face's class; Kd per material = the class colour.
    let names = output::obj::material_names(&classes);
    assert_eq!(names[0], "low_part");
    let text = std::fs::read_to_string(&obj).unwrap();
    let mut current = "";
    let mut per_face = Vec::new();
    for line in text.lines() {
        if let Some(n) = line.strip_prefix("usemtl ") {
            current = n;
        } else if line.starts_with("f ") {
            per_face.push(current.to_string());
        }
    }
    let want_names: Vec<&String> = labels.iter().map(|&l| &names[l as usize]).collect();
    assert_eq!(per_face.iter().collect::<Vec<_>>(), want_names);
    let mtl = std::fs::read_to_string(obj.with_extension("mtl")).unwrap();
    for (c, n) in names.iter().enumerate() {
        let block = mtl
            .split("newmtl ")
            .find(|b| b.starts_with(&format!("{n}\n")))
            .unwrap();
        let kd = block.lines().find_map(|l| l.strip_prefix("Kd ")).unwrap();
        let rgb: Vec<u8> = kd
            .split(' ')
            .map(|x| (x.parse::<f64>().unwrap() * 255.0).round() as u8)
            .collect();
        assert_eq!(rgb, class_color(c as u32));
    }

    for mode in [ColorMode::Face, ColorMode::Vertex] {
        let ply = dir.path().join(format!("chair_{mode:?}.ply"));
        output::ply::write(&ply, &m, mode).unwrap();
        let back = met::mesh::load(&ply).unwrap();
        assert!(same_faces(&face_corners(&back), &want, 0.0), "{mode:?}");
        let parsed = ply_rs_bw::parser::Parser::<ply_rs_bw::ply::DefaultElement>::new()
            .read_ply(&mut std::fs::File::open(&ply).unwrap())
            .unwrap();
        let rgb = |e: &ply_rs_bw::ply::DefaultElement| {
            ["red", "green", "blue"].map(|k| match e[k] {
                ply_rs_bw::ply::Property::UChar(x) => x,
                _ => panic!("{k} is not uchar"),
            })
        };
        for (i, &l) in labels.iter().enumerate() {
            let got = match mode {
                ColorMode::Face => rgb(&parsed.payload["face"][i]),
                ColorMode::Vertex => {
                    // Every corner of the face carries its colour.
                    let corners: Vec<[u8; 3]> = back.faces[i]
                        .iter()
                        .map(|&v| rgb(&parsed.payload["vertex"][v as usize]))
                        .collect();
                    assert!(corners.iter().all(|c| *c == corners[0]));
                    corners[0]
                }
            };
            assert_eq!(got, class_color(l), "{mode:?} face {i}");
        }
    }
}

/// Pixels of the view tiles (legend excluded) per class, by matching each pixel's chroma to a
/// palette colour (shading scales the colour; anti-aliased edges match nothing).
fn class_pixels(px: &[u8], width: usize, n_classes: usize) -> Vec<usize> {
    let mut count = vec![0; n_classes];
    let views_w = width - output::png::LEGEND_W;
    for (i, p) in px.chunks_exact(3).enumerate() {
        if i % width >= views_w || p == output::png::BACKGROUND {
            continue;
        }
        let v = [p[0] as f64, p[1] as f64, p[2] as f64];
        let nv = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        for (c, n) in count.iter_mut().enumerate() {
            let w = class_color(c as u32).map(|x| x as f64);
            let nw = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
            let cos = (v[0] * w[0] + v[1] * w[1] + v[2] * w[2]) / (nv * nw).max(1e-9);
            if cos > 0.9995 && nv <= nw * 1.01 && nv >= nw * 0.25 {
                *n += 1;
            }
        }
    }
    count
}

fn cube() -> InputMesh {
    let v: Vec<[f64; 3]> = (0..8)
        .map(|i| {
            [
                (i & 1) as f64 - 0.5,
                ((i >> 1) & 1) as f64 - 0.5,
                ((i >> 2) & 1) as f64 - 0.5,
            ]
        })
        .collect();
    // Quads: -x, +x, -y, +y, -z, +z.
    let faces = [
        [0, 4, 6, 2],
        [1, 3, 7, 5],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 2, 3, 1],
        [4, 5, 7, 6],
    ];
    InputMesh {
        vertices: v,
        faces: faces.iter().map(|f| f.to_vec()).collect(),
    }
}

#[test]
fn png_render_shows_the_classes_in_proportion() {
    let dir = tempfile::tempdir().unwrap();
    let classes: Vec<String> = ["-x", "+x", "-y", "+y", "-z", "+z"]
        .map(String::from)
        .to_vec();
    let cube = cube();
    let p = dir.path().join("cube.png");
    output::png::write(
        &p,
        &Labelled::new(&cube, &[0, 1, 2, 3, 4, 5], &classes, &p).unwrap(),
        "cube",
    )
    .unwrap();
    let (w, h, px) = read_png(&p);
    assert_eq!((w, h), (output::png::WIDTH, output::png::HEIGHT));
    keep(&p);
    let n = class_pixels(&px, w, 6);
    eprintln!("cube pixels per class: {n:?}");
    // Views: front (+z), right (+x), back (-z), three-quarter (+x, +y, +z).
    assert_eq!((n[0], n[2]), (0, 0), "-x and -y face away from every view");
    let near = |a: usize, b: usize, tol: f64| (a as f64 - b as f64).abs() <= tol * b as f64;
    assert!(near(n[5], n[1], 0.03), "+z and +x are seen alike");
    assert!(n[5] > n[4] && n[4] > n[3] && n[3] > 0, "+z > -z > +y > 0");

    // A real mesh: each class's share of the pixels follows its share of the area, roughly.
    let (chair, _) = chair();
    let labels = bands(&chair);
    let classes = classes3();
    let p = dir.path().join("chair_bands.png");
    let m = Labelled::new(&chair, &labels, &classes, &p).unwrap();
    output::png::write(&p, &m, "chair 0014, three height bands").unwrap();
    keep(&p);
    let (w, _, px) = read_png(&p);
    let n = class_pixels(&px, w, 3);
    let total: usize = n.iter().sum();
    let area = output::png::class_area_share(&m);
    eprintln!("chair pixels {n:?}, area shares {area:?}");
    for c in 0..3 {
        let share = n[c] as f64 / total as f64;
        assert!(
            share > 0.3 * area[c] && share < 3.0 * area[c],
            "class {c}: {share} vs {}",
            area[c]
        );
    }
    // The legend swatches are the exact class colours.
    for c in 0..3 {
        let exact = px.chunks_exact(3).filter(|p| *p == class_color(c)).count();
        assert!(
            exact >= 22 * 22,
            "legend swatch of class {c}: {exact} pixels"
        );
    }
}

#[test]
fn predict_writes_every_output_and_a_folder_run_survives_a_broken_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let (chair, chair_path) = chair();
    // One mesh: every output beside labels.json.
    let labels = dir.path().join("one/labels.json");
    let o = met(&[
        "predict",
        s(&chair_path),
        "--model",
        "chairs",
        "-o",
        s(&labels),
        "--glb",
        "--obj",
        "--ply",
        "--colors",
        "vertex",
        "--png",
        "--format",
        "seg",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let one = dir.path().join("one");
    let got: serde_json::Value = serde_json::from_slice(&std::fs::read(&labels).unwrap()).unwrap();
    let lab: Vec<u64> = got["labels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert_eq!(lab.len(), chair.faces.len());
    let legend = got["legend"].as_array().unwrap();
    assert_eq!(legend.len(), got["classes"].as_array().unwrap().len());
    assert_eq!(
        legend[1]["color"],
        format!("#{:02x}{:02x}{:02x}", 255, 127, 14)
    );
    let seg = std::fs::read_to_string(one.join("0014.seg")).unwrap();
    let seg: Vec<u64> = seg.lines().map(|l| l.parse().unwrap()).collect();
    assert_eq!(seg, lab.iter().map(|l| l + 1).collect::<Vec<_>>());
    for f in ["0014.glb", "0014.obj", "0014.mtl", "0014.ply", "0014.png"] {
        assert!(one.join(f).is_file(), "{f}");
    }
    keep(&one.join("0014.png"));
    khronos_validate(&[one.join("0014.glb")]);

    // A folder with a broken mesh: exit 1, the others all written, the summary says which.
    let input = dir.path().join("in");
    std::fs::create_dir_all(&input).unwrap();
    std::fs::copy(&chair_path, input.join("a.obj")).unwrap();
    write(&input.join("b.stl"), binary_stl(&chair, "b"));
    write(&input.join("c.obj"), "v 0 0 0\nf 1 2 3\n");
    write(&input.join("notes.txt"), "not a mesh");
    let out = dir.path().join("out");
    let o = met(&[
        "predict",
        s(&input),
        "--model",
        "chairs",
        "-o",
        s(&out),
        "--glb",
        "--png",
    ]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(err.contains("c.obj"), "{err}");
    let last = err.trim_end().lines().last().unwrap_or("");
    assert!(
        last.contains("1 of 3 meshes failed") && last.contains("summary.json"),
        "{err}"
    );
    for f in [
        "a.labels.json",
        "a.glb",
        "a.png",
        "b.labels.json",
        "b.glb",
        "b.png",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    assert!(!out.join("c.labels.json").exists());
    let sum: met::predict::Summary =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!((sum.meshes, sum.failed), (3, 1));
    let by_name = |n: &str| sum.per_mesh.iter().find(|m| m.mesh.ends_with(n)).unwrap();
    assert!(by_name("c.obj").error.as_deref().unwrap().contains("c.obj"));
    for n in ["a.obj", "b.stl"] {
        let m = by_name(n);
        assert_eq!(m.faces, Some(1000));
        assert_eq!(m.histogram.iter().sum::<usize>(), 1000);
        assert!(m.error.is_none());
    }
    // The STL is the same chair: the same labels.
    let la: met::predict::Labels =
        serde_json::from_slice(&std::fs::read(out.join("a.labels.json")).unwrap()).unwrap();
    let lb: met::predict::Labels =
        serde_json::from_slice(&std::fs::read(out.join("b.labels.json")).unwrap()).unwrap();
    let agree = la
        .labels
        .iter()
        .zip(&lb.labels)
        .filter(|(a, b)| a == b)
        .count();
    assert!(
        agree >= 990,
        "{agree} of 1000 labels agree between OBJ and STL"
    );
    assert_eq!(la.labels, lab.iter().map(|&l| l as u32).collect::<Vec<_>>());

    // A file name for an output makes no sense with several meshes.
    let o = met(&[
        "predict",
        s(&input),
        "--model",
        "chairs",
        "-o",
        s(&out),
        "--glb",
        "x.glb",
    ]);
    assert_fails_with(&o, &["--glb", "without a file name"]);
}

fn epoch_line(e: usize) -> String {
    let m = met::train::EpochMetrics {
        epoch: e,
        step: 10 * e as u64,
        train_loss: 1.0 / e as f64,
        train_accuracy: 1.0 - 0.5 / e as f64,
        val_loss: e.is_multiple_of(2).then(|| 1.2 / e as f64),
        val_accuracy: Some(1.0 - 0.6 / e as f64),
        seconds: 1.0,
        meshes_per_second: 2.0,
    };
    serde_json::to_string(&m).unwrap()
}

#[test]
fn plot_writes_png_and_svg_curves() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let lines: Vec<String> = (1..=6).map(epoch_line).collect();
    write(&run.join("metrics.jsonl"), lines.join("\n") + "\n");
    let png = dir.path().join("curves.png");
    let o = met(&["plot", s(&run), "-o", s(&png)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (w, h, px) = read_png(&png);
    assert_eq!((w, h), (1200, 500));
    keep(&png);
    let blue = px.chunks_exact(3).filter(|p| *p == [31, 119, 180]).count();
    let orange = px.chunks_exact(3).filter(|p| *p == [255, 127, 14]).count();
    assert!(
        blue > 200 && orange > 200,
        "train {blue} and validation {orange} pixels"
    );
    let svg = dir.path().join("curves.svg");
    let o = met(&["plot", s(&run.join("metrics.jsonl")), "-o", s(&svg)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg") && text.contains("epoch") && text.contains("<polyline"));

    // A real run: the training of the built-in chairs model, kept in results/.
    let real = repo().join("results/coseg_chairs");
    let chairs = dir.path().join("chairs_curves.png");
    let o = met(&["plot", s(&real), "-o", s(&chairs)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(read_png(&chairs).0, 1200);
    keep(&chairs);

    write(&run.join("metrics.jsonl"), lines[0].clone() + "\n{oops\n");
    let o = met(&["plot", s(&run), "-o", s(&png)]);
    assert_fails_with(&o, &["metrics.jsonl", "line 2"]);
    let o = met(&["plot", s(&run), "-o", s(&dir.path().join("c.gif"))]);
    assert_fails_with(&o, &["c.gif", ".png or .svg"]);
}
