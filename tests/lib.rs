//! Shared helpers of the amc integration test suite: where the workspace, missions and reference fixtures
//! live, and how to read fixture files.

use std::path::{Path, PathBuf};

/// The workspace root (the directory holding the top-level `Cargo.toml`).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."))
}

/// The reference-fixture directory: `$AMC_FIXTURES` when set, else `../shared/fixtures` from the
/// workspace root.
pub fn fixtures_dir() -> PathBuf {
    match std::env::var_os("AMC_FIXTURES") {
        Some(dir) => PathBuf::from(dir),
        None => workspace_root().join("../shared/fixtures"),
    }
}

/// Reads and parses one fixture file, `rel` relative to [`fixtures_dir`]. Panics with the path when the
/// file is missing or malformed: a fixture test without its fixture must fail, not pass.
pub fn load_fixture(rel: &str) -> serde_json::Value {
    let path = fixtures_dir().join(rel);
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read fixture {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("bad fixture {}: {e}", path.display()))
}

/// A JSON number as `f64` (panics with context otherwise).
pub fn num(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("expected a number, found {v}"))
}

/// A JSON array of numbers as `Vec<f64>`.
pub fn nums(v: &serde_json::Value) -> Vec<f64> {
    v.as_array().unwrap_or_else(|| panic!("expected an array, found {v}")).iter().map(num).collect()
}

/// A JSON array of arrays of numbers as rows.
pub fn rows(v: &serde_json::Value) -> Vec<Vec<f64>> {
    v.as_array().unwrap_or_else(|| panic!("expected an array, found {v}")).iter().map(nums).collect()
}
