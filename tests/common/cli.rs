//! Running the `met` binary and checking its error lines.

use std::path::Path;
use std::process::Output;

/// Run the `met` binary.
pub fn met(args: &[&str]) -> Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_met"))
        .args(args)
        .output()
        .expect("cannot run the met binary")
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// stdout then stderr.
pub fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Assert a run failed with one line on stderr that contains every one of `needles`.
pub fn assert_fails_with(o: &Output, needles: &[&str]) {
    let err = stderr(o);
    assert!(
        !o.status.success(),
        "expected failure, got success; stderr: {err}"
    );
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "stderr is not one line: {err}"
    );
    assert!(err.starts_with("met: "), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "stderr lacks `{n}`: {err}");
    }
}

/// Assert a run failed part-way: its last stderr line is the error, with every one of `needles`.
pub fn assert_stopped_with(o: &Output, needles: &[&str]) {
    let err = stderr(o);
    assert!(
        !o.status.success(),
        "expected failure, got success; stderr: {err}"
    );
    let last = err.trim_end().lines().last().unwrap_or("");
    assert!(
        last.starts_with("met: ") && !err.contains("panicked"),
        "{err}"
    );
    for n in needles {
        assert!(last.contains(n), "last stderr line lacks `{n}`: {err}");
    }
}
