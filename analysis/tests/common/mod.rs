//! Helpers shared by the command-line test suites.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

/// The `analysis` binary under test.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_analysis"))
}

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A shipped fixture config.
pub fn fixture(name: &str) -> PathBuf {
    root().join("fixtures").join(name)
}

/// A path in this test process's own scratch directory, `suite` keeping
/// suites apart.
pub fn scratch(suite: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("analysis-{suite}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Runs `analysis args`; asserts exit 2, one stderr line containing
/// `needle`, nothing on stdout, and (if given) no file at `out`.
pub fn rejects(args: &[&str], needle: &str, out: Option<&Path>) {
    let o = bin().args(args).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert!(err.contains(needle), "{args:?}: '{needle}' not in {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    assert!(o.stdout.is_empty(), "{args:?}: partial output");
    if let Some(p) = out {
        assert!(!p.exists(), "{args:?}: output written");
    }
}

/// Runs `analysis view args --out out` from the repository's root (so
/// `fixtures/...` paths read as in the README); asserts success and
/// returns the page.
pub fn view(args: &[&str], out: &Path) -> String {
    let o = bin()
        .current_dir(root())
        .arg("view")
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "view {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    std::fs::read_to_string(out).unwrap()
}
