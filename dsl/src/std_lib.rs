//! The standard library inside the binary: modules (`import std.NAME` is `NAME.brace`)
//! and robots (`urdf(std.NAME)` is `robots/NAME/NAME.urdf`), every file of `std-lib/`
//! but `models/`, embedded at build time (`build.rs`). `$BRACE_STD_LIB` names a folder of
//! the same layout that is read instead; nothing else reads the std-lib from disk.

use std::path::PathBuf;

/// Every embedded file: its path relative to `std-lib/` (`/`-separated) and its bytes.
pub static FILES: &[(&str, &[u8])] = include!(concat!(env!("OUT_DIR"), "/std_lib.rs"));

/// Where a std-lib file is found.
#[derive(Debug, Clone, PartialEq)]
pub enum Located {
    Embedded(&'static str),
    /// Under `$BRACE_STD_LIB`.
    Disk(PathBuf),
}

/// The folder of `$BRACE_STD_LIB`, if set (and not empty).
pub fn override_dir() -> Option<PathBuf> {
    std::env::var_os("BRACE_STD_LIB")
        .filter(|d| !d.is_empty())
        .map(PathBuf::from)
}

/// The embedded file at `rel`, as text.
pub fn embedded(rel: &str) -> Option<&'static str> {
    FILES
        .iter()
        .find(|(r, _)| *r == rel)
        .and_then(|(_, bytes)| std::str::from_utf8(bytes).ok())
}

/// The file at `rel`: under `$BRACE_STD_LIB` when it is set, else embedded.
pub fn locate(rel: &str) -> Option<Located> {
    match override_dir() {
        Some(dir) => Some(dir.join(rel))
            .filter(|p| p.is_file())
            .map(Located::Disk),
        None => embedded(rel).map(Located::Embedded),
    }
}

/// The text of the file at `rel` (see [`locate`]).
pub fn text(rel: &str) -> Option<String> {
    match locate(rel)? {
        Located::Embedded(text) => Some(text.to_string()),
        Located::Disk(path) => std::fs::read_to_string(path).ok(),
    }
}

/// The file of module `std.NAME`.
pub fn module_file(name: &str) -> String {
    format!("{name}.brace")
}

/// The URDF of robot `std.NAME`.
pub fn robot_file(name: &str) -> String {
    format!("robots/{name}/{name}.urdf")
}

/// The files of the std-lib in use, relative to its root (for the lists of what exists).
fn files() -> Vec<String> {
    let Some(dir) = override_dir() else {
        return FILES.iter().map(|(r, _)| r.to_string()).collect();
    };
    let list = |d: PathBuf| -> Vec<String> {
        std::fs::read_dir(d)
            .map(|rd| {
                rd.filter_map(|e| e.ok()?.file_name().into_string().ok())
                    .collect()
            })
            .unwrap_or_default()
    };
    let mut out = list(dir.clone());
    for robot in list(dir.join("robots")) {
        out.extend(
            list(dir.join("robots").join(&robot))
                .into_iter()
                .map(|f| format!("robots/{robot}/{f}")),
        );
    }
    out
}

/// The modules there are, as `std.NAME`, sorted.
pub fn module_names() -> Vec<String> {
    let mut names: Vec<String> = files()
        .iter()
        .filter_map(|f| f.strip_suffix(".brace"))
        .filter(|n| !n.contains('/'))
        .map(|n| format!("std.{n}"))
        .collect();
    names.sort();
    names
}

/// The robots there are, as `std.NAME`, sorted.
pub fn robot_names() -> Vec<String> {
    let all = files();
    let mut names: Vec<String> = all
        .iter()
        .filter_map(|f| f.strip_prefix("robots/")?.split_once('/'))
        .filter(|(name, file)| *file == format!("{name}.urdf"))
        .map(|(name, _)| format!("std.{name}"))
        .collect();
    names.sort();
    names
}

/// A note for diagnostics about the std-lib, when it is read from `$BRACE_STD_LIB`.
pub fn override_note() -> Option<String> {
    override_dir().map(|dir| {
        format!(
            "the standard library is read from $BRACE_STD_LIB = {}",
            dir.display()
        )
    })
}
