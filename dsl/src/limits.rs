//! The sizes of input brace accepts: one table, documented in docs/language.md ("Limits").
//!
//! Each reader of user files goes through [`read`], so that a huge file is refused with a
//! message naming the limit before anything is allocated for it (the parser needs about
//! 200 bytes per byte of a problem file at worst, a long vector literal; see the limit).

use std::io::Read;
use std::path::Path;

/// What kind of file is read, with the largest size accepted for it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Input {
    /// A problem file or an imported file. 4 MiB is a thousand times the largest shipped
    /// model and keeps the parser's worst case under 1 GB.
    Source,
    /// A URDF or SRDF robot description (meshes live in their own files).
    Robot,
    /// A solution, state or multipliers JSON file (a solution with mesh 100,000 of a
    /// legged robot is about 300 MB).
    Json,
}

impl Input {
    pub const fn max_bytes(self) -> u64 {
        match self {
            Input::Source => 4 << 20,
            Input::Robot => 64 << 20,
            Input::Json => 1 << 30,
        }
    }

    fn what(self) -> &'static str {
        match self {
            Input::Source => "problem files",
            Input::Robot => "robot files",
            Input::Json => "JSON inputs",
        }
    }
}

/// `n` bytes in words: `4 MiB`, `1.2 GiB`, `512 bytes`.
pub fn human_bytes(n: u64) -> String {
    const UNITS: [&str; 4] = ["KiB", "MiB", "GiB", "TiB"];
    if n < 1024 {
        return format!("{n} bytes");
    }
    let mut value = n as f64 / 1024.0;
    let mut unit = 0;
    while value >= 1024.0 && unit + 1 < UNITS.len() {
        value /= 1024.0;
        unit += 1;
    }
    if value.fract() == 0.0 {
        format!("{value:.0} {}", UNITS[unit])
    } else {
        format!("{value:.1} {}", UNITS[unit])
    }
}

fn too_big(kind: Input, size: Option<u64>) -> String {
    let size = match size {
        Some(n) => format!("is {}", human_bytes(n)),
        None => "is larger".to_string(),
    };
    format!(
        "the file {size}, over the limit of {} for {} (docs/language.md, \"Limits\")",
        human_bytes(kind.max_bytes()),
        kind.what()
    )
}

/// The bytes of the file at `path`, or a message (without the path) saying why not:
/// the system's error, or that the file is over the limit of its kind.
pub fn read(path: &Path, kind: Input) -> Result<Vec<u8>, String> {
    let file = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let limit = kind.max_bytes();
    // The length on disk refuses a big file at once; reading at most one byte past the
    // limit also catches files whose length is not known in advance (pipes, /proc).
    let known = file
        .metadata()
        .ok()
        .filter(|m| m.is_file())
        .map(|m| m.len());
    if let Some(n) = known
        && n > limit
    {
        return Err(too_big(kind, Some(n)));
    }
    let mut bytes = Vec::with_capacity(known.unwrap_or(0) as usize);
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| e.to_string())?;
    if bytes.len() as u64 > limit {
        return Err(too_big(kind, None));
    }
    Ok(bytes)
}

/// [`read`] of a file that must be UTF-8 text.
pub fn read_text(path: &Path, kind: Input) -> Result<String, String> {
    String::from_utf8(read(path, kind)?).map_err(|e| {
        format!(
            "the file is not UTF-8 text (invalid byte at offset {})",
            e.utf8_error().valid_up_to()
        )
    })
}

/// A JSON input (solution, state, multipliers) read within [`Input::Json`]'s limit.
pub fn read_json(path: &Path) -> Result<serde_json::Value, String> {
    let bytes = read(path, Input::Json)?;
    serde_json::from_slice(&bytes).map_err(|e| format!("not JSON: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_read_in_words() {
        assert_eq!(human_bytes(512), "512 bytes");
        assert_eq!(human_bytes(4 << 20), "4 MiB");
        assert_eq!(human_bytes(3 << 29), "1.5 GiB");
    }

    #[test]
    fn a_file_over_the_limit_is_refused_before_it_is_read() {
        let dir = std::env::temp_dir().join(format!("brace-limits-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("big.brace");
        let file = std::fs::File::create(&path).unwrap();
        // A sparse file: its length is over the limit without writing the bytes.
        file.set_len(Input::Source.max_bytes() + 1).unwrap();
        let err = read(&path, Input::Source).unwrap_err();
        assert!(
            err.contains("over the limit of 4 MiB for problem files"),
            "{err}"
        );
        file.set_len(10).unwrap();
        assert_eq!(read(&path, Input::Source).unwrap().len(), 10);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
