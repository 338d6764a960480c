//! The on-disk artifact cache of `amc build`: `.amc-cache/` next to the mission, one file per stage
//! artifact, named by the stage's cache key (see `amc_runtime::executor`).

use std::fs;
use std::path::{Path, PathBuf};

use amc_runtime::executor::{ArtifactCache, CacheKey};

use super::output::write_file_atomically;

/// Artifacts stored as `<dir>/<key hex>.bin`.
pub struct FileCache {
    dir: PathBuf,
}

impl FileCache {
    /// The cache of the mission at `mission_path`: `.amc-cache/` in the mission's directory. The directory
    /// is created on the first store.
    pub fn beside(mission_path: &Path) -> FileCache {
        let parent = match mission_path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        FileCache { dir: parent.join(".amc-cache") }
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    fn path(&self, key: &CacheKey) -> PathBuf {
        self.dir.join(format!("{}.bin", key.to_hex()))
    }
}

impl ArtifactCache for FileCache {
    fn load(&self, key: &CacheKey) -> Option<Vec<u8>> {
        fs::read(self.path(key)).ok()
    }

    fn store(&self, key: &CacheKey, bytes: &[u8]) {
        // A cache that cannot be written only costs a rebuild next time.
        if fs::create_dir_all(&self.dir).is_ok() {
            let _ = write_file_atomically(&self.path(key), bytes);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stores_and_loads_by_key_beside_the_mission() {
        let root = tempfile::tempdir().expect("tempdir");
        let cache = FileCache::beside(&root.path().join("m.mission"));
        let key = CacheKey([7; 32]);
        assert_eq!(cache.load(&key), None);
        cache.store(&key, b"artifact");
        assert_eq!(cache.load(&key).as_deref(), Some(&b"artifact"[..]));
        assert!(root.path().join(".amc-cache").join(format!("{}.bin", key.to_hex())).is_file());
    }
}
