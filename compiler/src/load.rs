//! How the compiler reads files it does not hold: the [`Loader`] trait, an in-memory loader for tests,
//! and the lexical path arithmetic that resolves relative paths against the file that names them.
//!
//! The compiler never touches the file system itself: the CLI implements [`Loader`] with `std::fs`,
//! tests with [`MemoryLoader`]. `use stdlib::...` never reaches the loader: the standard library is
//! embedded in the compiler ([`crate::stdlib`]).

use std::collections::BTreeMap;

/// Largest file the compiler accepts from a loader (16 MiB), so no input can exhaust memory.
pub const MAX_FILE_BYTES: usize = 16 * 1024 * 1024;

/// Why a file could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LoadError {
    #[error("no such file")]
    NotFound,
    /// `size`: the file's length, or at least `limit + 1` for a stream read up to the limit.
    #[error("the file is larger than the limit of {limit} bytes")]
    TooLarge { size: u64, limit: u64 },
    #[error("{0}")]
    Other(String),
}

/// Reads files by path. Paths are as the compiler resolved them: `/`-separated, relative to the
/// current directory of whoever runs the check unless absolute (see [`join_relative`]).
pub trait Loader {
    /// The whole contents of the file at `path`, or why it cannot be read. Implementations should return
    /// [`LoadError::TooLarge`] rather than read files larger than [`MAX_FILE_BYTES`].
    fn read(&self, path: &str) -> Result<Vec<u8>, LoadError>;
}

/// A loader over an in-memory map of path → contents.
#[derive(Debug, Clone, Default)]
pub struct MemoryLoader {
    files: BTreeMap<String, Vec<u8>>,
}

impl MemoryLoader {
    pub fn new() -> MemoryLoader {
        MemoryLoader::default()
    }

    /// Adds (or replaces) a file; the path is normalised like the compiler's.
    pub fn with(mut self, path: &str, contents: impl Into<Vec<u8>>) -> MemoryLoader {
        self.insert(path, contents);
        self
    }

    pub fn insert(&mut self, path: &str, contents: impl Into<Vec<u8>>) {
        self.files.insert(normalize(path), contents.into());
    }
}

impl Loader for MemoryLoader {
    fn read(&self, path: &str) -> Result<Vec<u8>, LoadError> {
        let bytes = self.files.get(&normalize(path)).ok_or(LoadError::NotFound)?;
        if bytes.len() > MAX_FILE_BYTES {
            return Err(LoadError::TooLarge { size: bytes.len() as u64, limit: MAX_FILE_BYTES as u64 });
        }
        Ok(bytes.clone())
    }
}

/// The directory part of a `/`-separated path (`"a/b/c.mission"` → `"a/b"`, `"c.mission"` → `""`).
pub fn parent_dir(path: &str) -> &str {
    path.rfind('/').map_or("", |i| if i == 0 { "/" } else { &path[..i] })
}

/// `relative` resolved against the directory of `base_file`, normalised lexically (`.` and `..`
/// removed where possible). Absolute `relative` paths are returned normalised.
pub fn join_relative(base_file: &str, relative: &str) -> String {
    if relative.starts_with('/') {
        return normalize(relative);
    }
    let dir = parent_dir(base_file);
    if dir.is_empty() { normalize(relative) } else { normalize(&format!("{dir}/{relative}")) }
}

/// Lexical normalisation: `\` → `/`, `a/./b` → `a/b`, `a/x/../b` → `a/b`, leading `..` kept.
pub fn normalize(path: &str) -> String {
    let path = path.replace('\\', "/");
    let absolute = path.starts_with('/');
    let mut parts: Vec<&str> = Vec::new();
    for seg in path.split('/') {
        match seg {
            "" | "." => {}
            ".." => {
                if parts.last().is_some_and(|p| *p != "..") {
                    parts.pop();
                } else if !absolute {
                    parts.push("..");
                }
            }
            s => parts.push(s),
        }
    }
    let joined = parts.join("/");
    if absolute { format!("/{joined}") } else { joined }
}

/// The file name without directory and extension (`"missions/peg.mission"` → `"peg"`).
pub fn file_stem(path: &str) -> &str {
    let name = path.rsplit('/').next().unwrap_or(path);
    match name.rfind('.') {
        Some(0) | None => name,
        Some(i) => &name[..i],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_resolve_lexically() {
        assert_eq!(
            join_relative("missions/peg.mission", "robots/arm.mission"),
            "missions/robots/arm.mission"
        );
        assert_eq!(join_relative("missions/peg.mission", "../stdlib/x.mission"), "stdlib/x.mission");
        assert_eq!(join_relative("peg.mission", "./a.stl"), "a.stl");
        assert_eq!(join_relative("peg.mission", "../../a.stl"), "../../a.stl");
        assert_eq!(join_relative("/w/m/peg.mission", "a.stl"), "/w/m/a.stl");
        assert_eq!(join_relative("m/peg.mission", "/abs/a.stl"), "/abs/a.stl");
        assert_eq!(normalize("a\\b\\..\\c"), "a/c");
        assert_eq!(file_stem("missions/peg_in_hole.mission"), "peg_in_hole");
        assert_eq!(parent_dir("/peg.mission"), "/");
    }

    #[test]
    fn memory_loader_normalises() {
        let l = MemoryLoader::new().with("./m/a.mission", "x");
        assert_eq!(l.read("m/a.mission"), Ok(b"x".to_vec()));
        assert_eq!(l.read("m/b.mission"), Err(LoadError::NotFound));
    }
}
