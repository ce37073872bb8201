//! The HTML of a replay: one file with three.js, the page script and the data inline, so
//! that it opens from a file URL with no network (dsl/vendor/three/README.md).

use serde_json::Value;

const TEMPLATE: &str = include_str!("page.html");
const PAGE_SCRIPT: &str = include_str!("page.js");
const THREE_CORE: &str = include_str!("../../vendor/three/three.core.js");
const THREE_MODULE: &str = include_str!("../../vendor/three/three.module.js");
const ORBIT_CONTROLS: &str = include_str!("../../vendor/three/OrbitControls.js");

/// The import of three.module.js that an inline module cannot resolve, and its
/// import-map name in the page.
const CORE_IMPORT: &str = "'./three.core.js'";
const CORE_NAME: &str = "'three/core'";

/// The page for `data` (the scene and its motions, docs/view.md "The page's data").
pub fn html(title: &str, data: &Value) -> String {
    // Inside <script> only `</script` ends the element: JSON escapes `/` after `<`.
    let json = data.to_string().replace("</", "<\\/");
    let module = THREE_MODULE.replace(CORE_IMPORT, CORE_NAME);
    // The parts in the order of the template, each put in once (no part is searched for
    // the next placeholder, whatever text it holds).
    let parts: [(&str, String); 6] = [
        ("__TITLE__", escape_text(title)),
        ("__DATA__", json),
        ("__THREE_CORE__", raw_text(THREE_CORE)),
        ("__THREE_MODULE__", raw_text(&module)),
        ("__ORBIT_CONTROLS__", raw_text(ORBIT_CONTROLS)),
        ("__PAGE__", raw_text(PAGE_SCRIPT)),
    ];
    let mut out =
        String::with_capacity(TEMPLATE.len() + parts.iter().map(|(_, p)| p.len()).sum::<usize>());
    let mut rest = TEMPLATE;
    for (placeholder, text) in &parts {
        let at = rest
            .find(placeholder)
            .expect("the template holds every placeholder in order");
        out.push_str(&rest[..at]);
        out.push_str(text);
        rest = &rest[at + placeholder.len()..];
    }
    out.push_str(rest);
    out
}

/// Script text inside `<script type="text/plain">`: a `</script` would end it early
/// (none of the vendored files has one; the escape keeps JavaScript's meaning in strings,
/// regular expressions and comments alike).
fn raw_text(source: &str) -> String {
    source
        .replace("</script", "<\\/script")
        .replace("</SCRIPT", "<\\/SCRIPT")
}

fn escape_text(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_vendored_module_imports_its_core_where_the_page_renames_it() {
        // Two imports (the names it uses and those it re-exports); a newer three.js that
        // changes them must change the page too.
        assert_eq!(THREE_MODULE.matches(CORE_IMPORT).count(), 2);
        assert!(ORBIT_CONTROLS.contains("from 'three'"));
        for source in [THREE_CORE, THREE_MODULE, ORBIT_CONTROLS, PAGE_SCRIPT] {
            assert!(!source.to_ascii_lowercase().contains("</script"));
        }
    }

    #[test]
    fn data_cannot_end_its_script_element() {
        let page = html(
            "a <b> & c",
            &serde_json::json!({"title": "</script><script>alert(1)"}),
        );
        assert!(page.contains("<title>a &lt;b&gt; &amp; c</title>"));
        assert!(page.contains(r#"<\/script><script>alert(1)"#));
        assert!(!page.contains("</script><script>alert(1)"));
        assert!(!page.contains("__DATA__") && !page.contains("__PAGE__"));
    }
}
