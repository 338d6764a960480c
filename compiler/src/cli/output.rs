//! Writing outputs so that nothing already written is lost: every file and directory is first written
//! under a temporary name beside its destination and then renamed into place.
//!
//! A directory (a rosbag2 bag) replaces a previous one atomically where the kernel allows it
//! (`renameat2(RENAME_EXCHANGE)` on Linux), and otherwise by moving the old one aside first; either way a
//! reader sees the complete old bag or the complete new one, never a half-written mix, and a failed write
//! leaves the old bag untouched.

use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// A unique temporary sibling of `dest`: `.<name>.<tag>-<pid>-<n>` in the same directory (so the final
/// rename never crosses file systems).
fn temporary_sibling(dest: &Path, tag: &str) -> io::Result<PathBuf> {
    let parent = parent_of(dest);
    let name = dest
        .file_name()
        .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "output path has no file name"))?
        .to_string_lossy()
        .into_owned();
    let pid = std::process::id();
    for n in 0..1000u32 {
        let candidate = parent.join(format!(".{name}.{tag}-{pid}-{n}"));
        if !candidate.exists() {
            return Ok(candidate);
        }
    }
    Err(io::Error::new(io::ErrorKind::AlreadyExists, "no free temporary name next to the output"))
}

fn parent_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Writes `bytes` to `dest` through a temporary file and a rename.
pub fn write_file_atomically(dest: &Path, bytes: &[u8]) -> io::Result<()> {
    let tmp = temporary_sibling(dest, "tmp")?;
    let result = (|| {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        fs::rename(&tmp, dest)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// Writes a directory holding `files` (name, bytes) at `dest`, replacing any previous directory there only
/// once the new one is complete.
pub fn write_dir_atomically(dest: &Path, files: &[(String, Vec<u8>)]) -> io::Result<()> {
    if let Some(bad) =
        files.iter().find(|(name, _)| name.contains('/') || name.contains('\\') || name.is_empty())
    {
        return Err(io::Error::new(io::ErrorKind::InvalidInput, format!("bad file name `{}`", bad.0)));
    }
    if dest.exists() && !dest.is_dir() {
        return Err(io::Error::new(
            io::ErrorKind::AlreadyExists,
            format!("{} exists and is not a directory", dest.display()),
        ));
    }
    let tmp = temporary_sibling(dest, "tmp")?;
    let written = (|| {
        fs::create_dir(&tmp)?;
        for (name, bytes) in files {
            let mut f = fs::File::create(tmp.join(name))?;
            f.write_all(bytes)?;
            f.sync_all()?;
        }
        Ok(())
    })();
    if let Err(e) = written {
        let _ = fs::remove_dir_all(&tmp);
        return Err(e);
    }
    let swapped = if dest.exists() { replace_dir(&tmp, dest) } else { fs::rename(&tmp, dest) };
    if swapped.is_err() {
        let _ = fs::remove_dir_all(&tmp);
    }
    swapped
}

/// Puts the complete directory `new` at `dest`, where a directory already exists, and removes the old one.
fn replace_dir(new: &Path, dest: &Path) -> io::Result<()> {
    #[cfg(target_os = "linux")]
    {
        use rustix::fs::{CWD, RenameFlags, renameat_with};
        if renameat_with(CWD, new, CWD, dest, RenameFlags::EXCHANGE).is_ok() {
            // `new` now names the old directory.
            let _ = fs::remove_dir_all(new);
            return Ok(());
        }
    }
    let old = temporary_sibling(dest, "old")?;
    fs::rename(dest, &old)?;
    if let Err(e) = fs::rename(new, dest) {
        // Put the old output back before reporting.
        let _ = fs::rename(&old, dest);
        return Err(e);
    }
    let _ = fs::remove_dir_all(&old);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .expect("read_dir")
            .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_new_directory_replaces_the_old_one_completely() {
        let root = tempfile::tempdir().expect("tempdir");
        let dest = root.path().join("m.bag");
        write_dir_atomically(&dest, &[("a".into(), b"1".to_vec()), ("stale".into(), b"x".to_vec())])
            .expect("first");
        write_dir_atomically(&dest, &[("a".into(), b"2".to_vec()), ("b".into(), b"3".to_vec())])
            .expect("second");
        assert_eq!(names(&dest), vec!["a", "b"]);
        assert_eq!(fs::read(dest.join("a")).expect("a"), b"2");
        // No temporary or old directories are left behind.
        assert_eq!(names(root.path()), vec!["m.bag"]);
    }

    #[test]
    fn a_failed_write_keeps_the_previous_output() {
        let root = tempfile::tempdir().expect("tempdir");
        let dest = root.path().join("m.bag");
        write_dir_atomically(&dest, &[("a".into(), b"1".to_vec())]).expect("first");
        let bad = write_dir_atomically(&dest, &[("ok".into(), vec![]), ("../escape".into(), vec![])]);
        assert!(bad.is_err());
        assert_eq!(names(&dest), vec!["a"]);
        assert_eq!(names(root.path()), vec!["m.bag"]);
    }

    #[test]
    fn a_file_in_the_way_is_an_error_not_a_deletion() {
        let root = tempfile::tempdir().expect("tempdir");
        let dest = root.path().join("m.bag");
        fs::write(&dest, b"precious").expect("write");
        assert!(write_dir_atomically(&dest, &[("a".into(), vec![])]).is_err());
        assert_eq!(fs::read(&dest).expect("read"), b"precious");
    }

    #[test]
    fn files_are_replaced_through_a_rename() {
        let root = tempfile::tempdir().expect("tempdir");
        let dest = root.path().join("plot.svg");
        write_file_atomically(&dest, b"old").expect("old");
        write_file_atomically(&dest, b"new").expect("new");
        assert_eq!(fs::read(&dest).expect("read"), b"new");
        assert_eq!(names(root.path()), vec!["plot.svg"]);
    }
}
