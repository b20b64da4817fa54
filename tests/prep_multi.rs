//! `met prep DIR` on a folder of several data sets: each set into `<out>/<set>/` with its own
//! manifest, `sets.json` naming each set's layout, and `met eval --data <out>/<set>` on one.

mod common;
use common::meshes::*;
use common::{met, s, stderr};
use met::prep::Manifest;
use std::path::Path;

fn link_or_copy(from: &Path, to: &Path) {
    #[cfg(unix)]
    std::os::unix::fs::symlink(from, to).unwrap();
    #[cfg(not(unix))]
    panic!("needs symlinks: {} -> {}", from.display(), to.display());
}

fn sets_json(out: &Path) -> Vec<serde_json::Value> {
    let text = std::fs::read(out.join("sets.json")).unwrap();
    serde_json::from_slice::<Vec<serde_json::Value>>(&text).unwrap()
}

#[test]
fn three_meshcnn_sets_side_by_side_and_eval_on_one() {
    let dir = tempfile::tempdir().unwrap();
    let sets = dir.path().join("coseg");
    std::fs::create_dir_all(&sets).unwrap();
    let names = ["coseg_aliens", "coseg_chairs", "coseg_vases"];
    for n in names {
        link_or_copy(&repo().join("fixtures/meshcnn").join(n), &sets.join(n));
    }
    let out = dir.path().join("prepared");
    let o = met(&["prep", s(&sets), "-o", s(&out)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("3 data sets"), "{stdout}");
    for n in names {
        let m = Manifest::load(&out.join(n).join("manifest.json")).unwrap();
        assert_eq!(m.layout, "meshcnn", "{n}");
        assert_eq!(m.splits["train"].len(), 2, "{n}");
        assert_eq!(m.splits["test"].len(), 3, "{n}");
        assert!(m.failed.is_empty(), "{n}: {:?}", m.failed);
        assert!(m.root.ends_with(n), "{n}: {}", m.root);
    }
    let listed = sets_json(&out);
    let got: Vec<(&str, &str)> = listed
        .iter()
        .map(|r| (r["name"].as_str().unwrap(), r["layout"].as_str().unwrap()))
        .collect();
    assert_eq!(got, names.map(|n| (n, "meshcnn")));

    // The prepared set is a normal `--data` folder; the confusion matrix comes as a picture.
    let png = dir.path().join("confusion.png");
    let o = met(&[
        "eval",
        "--data",
        s(&out.join("coseg_chairs")),
        "--model",
        "chairs",
        "--confusion-png",
        s(&png),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (w, h, px) = read_png(&png);
    assert!(w >= 560 && h >= 400, "{w}x{h}");
    assert!(px.chunks_exact(3).any(|p| p != [255, 255, 255]));
    keep(&png);

    // Again: every bundle is up to date.
    let o = met(&["prep", s(&sets), "-o", s(&out)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let listed = sets_json(&out);
    assert!(
        listed
            .iter()
            .all(|r| r["up_to_date"] == 5 && r["prepared"] == 0),
        "{listed:?}"
    );
}

#[test]
fn mixed_layouts_say_which_is_which_and_a_broken_set_fails_alone() {
    let dir = tempfile::tempdir().unwrap();
    let sets = dir.path().join("mixed");
    std::fs::create_dir_all(&sets).unwrap();
    link_or_copy(
        &repo().join("fixtures/meshcnn/coseg_vases"),
        &sets.join("vases_meshcnn"),
    );
    // An original-release COSEG set (shapes/*.off + gt/*.seg), made from a fixture chair.
    let (chair, _) = chair();
    let labels = bands(&chair);
    write(&sets.join("chairs/shapes/1.off"), off(&chair));
    let seg: String = labels.iter().map(|l| format!("{}\n", l + 1)).collect();
    write(&sets.join("chairs/gt/1.seg"), &seg);
    let out = dir.path().join("out");
    let o = met(&["prep", s(&sets), "-o", s(&out)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let got: Vec<(String, String)> = sets_json(&out)
        .iter()
        .map(|r| {
            (
                r["name"].as_str().unwrap().into(),
                r["layout"].as_str().unwrap().into(),
            )
        })
        .collect();
    assert_eq!(
        got,
        [
            ("chairs".into(), "coseg".into()),
            ("vases_meshcnn".into(), "meshcnn".into())
        ]
    );
    let m = Manifest::load(&out.join("chairs/manifest.json")).unwrap();
    assert_eq!(m.splits["train"].len(), 1);
    assert_eq!(m.classes.len(), 3);

    // A set whose label file is broken fails; the other set is still prepared.
    write(&sets.join("chairs/gt/1.seg"), "1\nx\n");
    std::fs::remove_dir_all(&out).unwrap();
    let o = met(&["prep", s(&sets), "-o", s(&out)]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(err.contains("1.seg: line 2"), "{err}");
    assert!(
        err.trim_end().lines().last().unwrap().contains("sets.json"),
        "{err}"
    );
    assert!(out.join("vases_meshcnn/manifest.json").is_file());
}
