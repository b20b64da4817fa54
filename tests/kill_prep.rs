//! `met prep` killed with SIGKILL while it rewrites a data set with new settings, then run
//! again: the rerun trusts no bundle made with other settings, and a completed run leaves no
//! temporary files (issue 10, item 6).

use met::mesh::InputMesh;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

fn met() -> Command {
    Command::new(env!("CARGO_BIN_EXE_met"))
}

/// A wavy n x n grid (so that each mesh takes prep a moment), seed-shifted.
fn grid(n: u32, seed: u32) -> InputMesh {
    let mut m = InputMesh::default();
    for y in 0..=n {
        for x in 0..=n {
            let z = ((x + seed) as f64 * 0.7).sin() * ((y * 3 + seed) as f64 * 0.3).cos();
            m.vertices.push([x as f64, y as f64, z]);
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

fn prep(data: &Path, out: &Path, e: &str) -> Command {
    let mut c = met();
    c.args(["prep", data.to_str().unwrap(), "-o", out.to_str().unwrap()])
        .args(["--eigenvectors", e, "-j", "1"]);
    c
}

/// E of every bundle under `out`.
fn bundle_es(out: &Path) -> Vec<usize> {
    let mut es = Vec::new();
    for entry in std::fs::read_dir(out.join("train")).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "safetensors") {
            es.push(met::bundle::Bundle::load(&p).unwrap().meta.eigenvectors);
        }
    }
    es
}

fn temp_files(dir: &Path) -> Vec<String> {
    let mut found = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let p = entry.path();
        if entry.file_name().to_string_lossy().starts_with(".met-tmp-") {
            found.push(p.display().to_string());
        } else if p.is_dir() {
            found.extend(temp_files(&p));
        }
    }
    found
}

#[test]
fn killed_prep_with_new_settings_is_redone_on_rerun() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    std::fs::create_dir_all(data.join("train")).unwrap();
    let n = 24;
    for i in 0..n {
        let m = grid(30, i);
        let name = format!("m{i:02}");
        std::fs::write(
            data.join(format!("train/{name}.off")),
            met::mesh::off::to_string(&m),
        )
        .unwrap();
        let labels: Vec<String> = (0..m.faces.len()).map(|f| (f % 3).to_string()).collect();
        std::fs::write(data.join(format!("train/{name}.txt")), labels.join("\n")).unwrap();
    }
    let out = dir.path().join("out");
    assert!(prep(&data, &out, "8").status().unwrap().success());
    assert!(temp_files(&out).is_empty(), "{:?}", temp_files(&out));
    assert_eq!(bundle_es(&out), vec![8; n as usize]);

    // E = 16 over the E = 8 output, killed once a few bundles are rewritten.
    let mut child = prep(&data, &out, "16")
        .arg("--force")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t = Instant::now();
    loop {
        let rewritten = bundle_es(&out).iter().filter(|&&e| e == 16).count();
        if rewritten >= 3 || t.elapsed() > Duration::from_secs(120) {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let mixed = bundle_es(&out);
    assert!(
        mixed.contains(&16) && mixed.contains(&8),
        "the kill came too late or too early to test anything: {mixed:?}"
    );

    // Back to E = 8: every bundle must end up with E = 8, none trusted from the killed run.
    let o = prep(&data, &out, "8").output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(bundle_es(&out), vec![8; n as usize]);
    assert!(temp_files(&out).is_empty(), "{:?}", temp_files(&out));
    // And a rerun with the same settings trusts them all.
    let o = prep(&data, &out, "8").output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains(&format!("0 prepared, {n} up to date")),
        "{text}"
    );
}
