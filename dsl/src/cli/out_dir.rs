//! The output folder of `brace solve`, checked before the solve so that a long run does
//! not end in an error it could have given at the start.

use std::path::Path;

/// Why `dir` cannot hold the outputs, or `Ok` if it is a folder or can be created.
pub fn check(dir: &Path) -> Result<(), String> {
    let Ok(link) = std::fs::symlink_metadata(dir) else {
        return Ok(()); // Created with its parents when the results are written.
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
        Ok(m) if m.is_dir() => Ok(()),
        Ok(_) => Err(format!("`{}` is a file, not a folder", dir.display())),
        Err(e) => Err(format!("`{}`: {e}", dir.display())),
    }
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
        std::fs::remove_dir_all(&root).unwrap();
    }
}
