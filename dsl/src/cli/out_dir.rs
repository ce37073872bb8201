//! The output folder of a command: checked before the work (a long solve should not end
//! in an error it could have given at the start), and filled with a set of files whole or
//! not at all (no partial file, no mix of two runs' files).

use std::path::{Path, PathBuf};

/// Why `dir` cannot hold the outputs, or `Ok` if it is a folder that can be written or can
/// be created.
pub fn check(dir: &Path) -> Result<(), String> {
    let Ok(link) = std::fs::symlink_metadata(dir) else {
        return creatable(dir);
    };
    if link.file_type().is_symlink() && std::fs::metadata(dir).is_err() {
        let target = std::fs::read_link(dir)
            .map(|t| format!(" (to `{}`, which does not exist)", t.display()))
            .unwrap_or_default();
        return Err(format!(
            "`{}` is a dangling symbolic link{target}; remove it or create its target folder",
            dir.display()
        ));
    }
    match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => writable(dir),
        Ok(_) => Err(format!("`{}` is a file, not a folder", dir.display())),
        Err(e) => Err(format!("`{}`: {e}", dir.display())),
    }
}

/// A folder that does not exist yet: its nearest existing ancestor must be a folder that
/// can be written (it is created with its parents when the results are written).
fn creatable(dir: &Path) -> Result<(), String> {
    let absolute = std::path::absolute(dir).map_err(|e| format!("`{}`: {e}", dir.display()))?;
    // the nearest ancestor that is there, a link to nowhere included
    let Some(ancestor) = absolute
        .ancestors()
        .skip(1)
        .find(|a| a.symlink_metadata().is_ok())
    else {
        return Ok(());
    };
    if !ancestor.exists() {
        return Err(format!(
            "`{}` cannot be created: `{}` is a dangling symbolic link",
            dir.display(),
            ancestor.display()
        ));
    }
    if !ancestor.is_dir() {
        return Err(format!(
            "`{}` cannot be created: `{}` is a file, not a folder",
            dir.display(),
            ancestor.display()
        ));
    }
    writable(ancestor).map_err(|e| format!("`{}` cannot be created: {e}", dir.display()))
}

/// Whether a file can be created in the folder `dir` (tried: permissions alone do not
/// tell, e.g. for root, a read-only mount or /proc).
fn writable(dir: &Path) -> Result<(), String> {
    let probe = dir.join(format!(".brace-probe-{}", std::process::id()));
    match std::fs::File::create(&probe) {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(format!("cannot write in `{}`: {e}", dir.display())),
    }
}

/// The temporary name of `path` while it is written: hidden, beside it (so the rename
/// stays on one file system), and not a name brace writes otherwise.
fn temporary(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.brace-tmp"))
}

/// `contents` to `path`, flushed to the disk (a full disk or a quota can report itself
/// only then).
fn write_synced(path: &Path, contents: &str) -> std::io::Result<()> {
    use std::io::Write as _;
    let mut file = std::fs::File::create(path)?;
    file.write_all(contents.as_bytes())?;
    file.sync_all()
}

/// Writes every `(name, contents)` into `dir` (created with its parents) whole or not at
/// all: each to a temporary file first (a folder in the way of a name is an error before
/// any), then all renamed. If any write fails, the temporaries are removed and the
/// folder keeps the files it had. Only a rename failing midway (the folder's file system
/// failing) could leave a mix; the temporaries are removed then too.
pub fn write_set(dir: &Path, files: &[(&str, &str)]) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    if let Some((name, _)) = files.iter().find(|(name, _)| dir.join(name).is_dir()) {
        return Err(std::io::Error::other(format!(
            "`{}` is a folder",
            dir.join(name).display()
        )));
    }
    let temporaries: Vec<PathBuf> = files
        .iter()
        .map(|(name, _)| temporary(&dir.join(name)))
        .collect();
    let remove_all = || {
        for t in &temporaries {
            let _ = std::fs::remove_file(t);
        }
    };
    for ((_, contents), tmp) in files.iter().zip(&temporaries) {
        if let Err(e) = write_synced(tmp, contents) {
            remove_all();
            return Err(e);
        }
    }
    for ((name, _), tmp) in files.iter().zip(&temporaries) {
        if let Err(e) = std::fs::rename(tmp, dir.join(name)) {
            remove_all();
            return Err(e);
        }
    }
    Ok(())
}

/// [`write_set`] of one file at `path`.
pub fn write_whole(path: &Path, contents: &str) -> std::io::Result<()> {
    let (dir, name) = match (path.parent(), path.file_name()) {
        (Some(d), Some(n)) => (
            if d.as_os_str().is_empty() {
                Path::new(".")
            } else {
                d
            },
            n,
        ),
        _ => {
            return Err(std::io::Error::other(format!(
                "`{}` is not a file name",
                path.display()
            )));
        }
    };
    write_set(dir, &[(&name.to_string_lossy(), contents)])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dangling_link_and_a_file_are_refused_a_folder_or_nothing_accepted() {
        let root = std::env::temp_dir().join(format!("brace-out-dir-{}", std::process::id()));
        std::fs::create_dir_all(&root).unwrap();
        assert_eq!(check(&root), Ok(()));
        assert_eq!(check(&root.join("new/deeper")), Ok(()));
        let file = root.join("file");
        std::fs::write(&file, "x").unwrap();
        assert!(check(&file).unwrap_err().contains("is a file"));
        let link = root.join("link");
        std::os::unix::fs::symlink(root.join("missing"), &link).unwrap();
        let err = check(&link).unwrap_err();
        assert!(
            err.contains("dangling symbolic link") && err.contains("missing"),
            "{err}"
        );
        assert!(
            check(&file.join("sub"))
                .unwrap_err()
                .contains("is a file, not a folder")
        );
        assert!(
            check(Path::new("/proc/brace-out"))
                .unwrap_err()
                .contains("cannot write in `/proc`")
        );
        let err = check(&link.join("sub")).unwrap_err();
        assert!(err.contains("is a dangling symbolic link"), "{err}");
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn a_set_that_cannot_be_written_whole_leaves_the_old_files_and_no_temporaries() {
        let root = std::env::temp_dir().join(format!("brace-out-set-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        write_set(&root, &[("a.txt", "old a"), ("b.txt", "old b")]).unwrap();
        // A folder in the way of b.txt's temporary file makes its write fail.
        std::fs::create_dir(root.join(".b.txt.brace-tmp")).unwrap();
        assert!(write_set(&root, &[("a.txt", "new a"), ("b.txt", "new b")]).is_err());
        assert_eq!(
            std::fs::read_to_string(root.join("a.txt")).unwrap(),
            "old a"
        );
        assert_eq!(
            std::fs::read_to_string(root.join("b.txt")).unwrap(),
            "old b"
        );
        assert!(!root.join(".a.txt.brace-tmp").exists());
        std::fs::remove_dir(root.join(".b.txt.brace-tmp")).unwrap();
        write_set(&root, &[("a.txt", "new a"), ("b.txt", "new b")]).unwrap();
        assert_eq!(
            std::fs::read_to_string(root.join("b.txt")).unwrap(),
            "new b"
        );
        let names: Vec<_> = std::fs::read_dir(&root)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 2, "{names:?}");
        // a folder where a file goes: refused before anything is written
        std::fs::create_dir(root.join("d.txt")).unwrap();
        let err = write_set(&root, &[("a.txt", "newer a"), ("d.txt", "d")]).unwrap_err();
        assert!(err.to_string().contains("is a folder"), "{err}");
        assert_eq!(
            std::fs::read_to_string(root.join("a.txt")).unwrap(),
            "new a"
        );
        std::fs::remove_dir(root.join("d.txt")).unwrap();
        write_whole(&root.join("c.txt"), "c").unwrap();
        assert_eq!(std::fs::read_to_string(root.join("c.txt")).unwrap(), "c");
        std::fs::remove_dir_all(&root).unwrap();
    }
}
