//! Shared helpers of the replay-page tests (`view`, `simulate_cli`): the page's embedded
//! data, and headless Chromium on a file URL with the network blocked.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

/// The JSON the page embeds.
pub fn page_data(page: &str) -> Value {
    let open = r#"<script type="application/json" id="replay-data">"#;
    let start = page.find(open).expect("the page holds its data") + open.len();
    let end = start + page[start..].find("</script>").unwrap();
    serde_json::from_str(&page[start..end]).expect("the data is JSON")
}

/// The Chromium binary, or `None` (a skip) unless the backends are required.
pub fn chromium() -> Option<PathBuf> {
    let found = std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|p| p.join("chromium"))
            .find(|p| p.is_file())
    });
    if found.is_none() {
        let required = std::env::var("BRACE_REQUIRE_BACKENDS").as_deref() == Ok("1");
        assert!(
            !required,
            "BRACE_REQUIRE_BACKENDS=1 but `chromium` is not installed (apt-get install chromium)"
        );
        eprintln!("skipped: `chromium` is not installed (apt-get install chromium)");
    }
    found
}

/// Runs headless Chromium on `url` with the network blocked; `what` is `--dump-dom` or
/// `--screenshot=FILE`. Returns stdout.
pub fn headless(browser: &Path, profile: &Path, url: &str, what: &str) -> String {
    let run = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--enable-unsafe-swiftshader",
            "--host-resolver-rules=MAP * ~NOTFOUND",
            "--window-size=1000,700",
            "--virtual-time-budget=10000",
            "--hide-scrollbars",
            &format!("--user-data-dir={}", profile.display()),
            what,
            url,
        ])
        .output()
        .expect("run chromium");
    assert!(
        run.status.success(),
        "chromium failed: {}",
        String::from_utf8_lossy(&run.stderr)
    );
    String::from_utf8_lossy(&run.stdout).into_owned()
}

/// The page's status marker (`ready`, or `error` with the errors it logged).
pub fn status(dom: &str) -> (String, String) {
    let marker = "data-status=\"";
    let at = dom.find(marker).expect("the page has a status") + marker.len();
    let status = dom[at..at + dom[at..].find('"').unwrap()].to_string();
    let open = "<pre id=\"errors\">";
    let errors = dom.find(open).map_or(String::new(), |i| {
        let rest = &dom[i + open.len()..];
        rest[..rest.find("</pre>").unwrap()].to_string()
    });
    (status, errors)
}
