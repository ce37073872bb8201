//! A pre-scan of XML text for its element nesting, before the URDF reader sees it: that
//! reader recurses once per nested element (unknown elements included), so a file of
//! 100,000 nested elements would overflow the stack instead of being refused.

/// Deeper than any robot description needs (URDF's deepest path,
/// robot/link/visual/geometry/mesh, is 5) with room for vendor extensions.
pub const MAX_XML_DEPTH: usize = 100;

/// `Err(line)` of the first element nested deeper than [`MAX_XML_DEPTH`]. Comments, CDATA,
/// declarations, processing instructions and quoted attribute values are skipped; malformed
/// XML is left to the reader, which reports it.
pub fn check_depth(text: &str) -> Result<(), usize> {
    let bytes = text.as_bytes();
    let mut depth = 0usize;
    let mut i = 0;
    let line_at = |i: usize| bytes[..i].iter().filter(|&&b| b == b'\n').count() + 1;
    let skip_past = |i: usize, end: &[u8]| {
        bytes[i..]
            .windows(end.len())
            .position(|w| w == end)
            .map_or(bytes.len(), |p| i + p + end.len())
    };
    while let Some(p) = bytes[i..].iter().position(|&b| b == b'<') {
        let start = i + p;
        let rest = &bytes[start..];
        if rest.starts_with(b"<!--") {
            i = skip_past(start, b"-->");
        } else if rest.starts_with(b"<![CDATA[") {
            i = skip_past(start, b"]]>");
        } else if rest.starts_with(b"<?") {
            i = skip_past(start, b"?>");
        } else if rest.starts_with(b"<!") || rest.starts_with(b"</") {
            depth = depth.saturating_sub(usize::from(rest.starts_with(b"</")));
            i = skip_past(start, b">");
        } else {
            // A start tag: find its `>` outside quoted attribute values.
            let mut j = start + 1;
            let mut quote = None;
            while j < bytes.len() {
                match (quote, bytes[j]) {
                    (None, b'"' | b'\'') => quote = Some(bytes[j]),
                    (Some(q), b) if b == q => quote = None,
                    (None, b'>') => break,
                    _ => {}
                }
                j += 1;
            }
            let self_closing = j > start + 1 && bytes.get(j - 1) == Some(&b'/');
            if !self_closing {
                depth += 1;
                if depth > MAX_XML_DEPTH {
                    return Err(line_at(start));
                }
            }
            i = (j + 1).min(bytes.len());
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shallow_files_pass_and_deep_ones_name_the_line() {
        let ok =
            "<?xml version=\"1.0\"?>\n<!-- <a><a><a> -->\n<robot a=\"<x>\"><link/><b></b></robot>";
        assert_eq!(check_depth(ok), Ok(()));
        let deep = format!(
            "<robot>\n{}{}</robot>",
            "<a>".repeat(200),
            "</a>".repeat(200)
        );
        assert_eq!(check_depth(&deep), Err(2));
        let siblings = "<a></a>".repeat(1000);
        assert_eq!(check_depth(&format!("<r>{siblings}</r>")), Ok(()));
    }
}
