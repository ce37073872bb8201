//! `brace check` on files of many repeated lines (issue 15): the time of parse, check and
//! rendering the diagnostics as the CLI does, from 1,000 to 100,000 lines, with the time
//! per line against the 1,000-line file of the same kind in the same run (a ratio near 1
//! is linear; the quadratic renderer this replaced gave 100 at 100,000 lines). Fastest of
//! 3 runs. Run: `cargo bench --workspace --bench check`.

use std::time::{Duration, Instant};

use brace_dsl::compile;

const PROBLEM: &str = "problem p {\n    horizon 1\n    mesh 10\n    state x: real\n    control u: real\n    dynamics { der(x) == u }\nEXTRA    minimize integral(u^2)\n}\n";

/// The kinds of the hostile-inputs table: repeated errors, unused consts, a chain.
fn source(kind: &str, n: usize) -> String {
    match kind {
        "repeated errors" => PROBLEM.replace("EXTRA", &"    always: y <= 1\n".repeat(n)),
        "unused consts" => {
            (0..n)
                .map(|i| format!("const c{i} = {i}\n"))
                .collect::<String>()
                + &PROBLEM.replace("EXTRA", "")
        }
        _ => {
            let mut s = String::from("const c0 = 1\n");
            for i in 1..n {
                s.push_str(&format!("const c{i} = c{} + 1\n", i - 1));
            }
            s + &PROBLEM.replace("EXTRA", "")
        }
    }
}

/// Compile and render everything the CLI prints.
fn check(src: &str) -> usize {
    match compile(src) {
        Ok(c) => c.render_warnings(false).len(),
        Err(e) => e.to_string().len(),
    }
}

fn fastest(src: &str) -> Duration {
    (0..3)
        .map(|_| {
            let t = Instant::now();
            std::hint::black_box(check(src));
            t.elapsed()
        })
        .min()
        .unwrap()
}

fn main() {
    println!(
        "{:<16} {:>8} {:>10} {:>10} {:>12} {:>16}",
        "kind", "lines", "bytes", "time", "us per line", "vs 1,000 lines"
    );
    for kind in ["repeated errors", "unused consts", "chained consts"] {
        let mut base = None;
        for n in [1_000, 10_000, 100_000] {
            let src = source(kind, n);
            let t = fastest(&src);
            let per_line = t.as_secs_f64() * 1e6 / n as f64;
            let base = *base.get_or_insert(per_line);
            println!(
                "{kind:<16} {n:>8} {:>10} {:>8.1}ms {per_line:>12.2} {:>16.2}",
                src.len(),
                t.as_secs_f64() * 1e3,
                per_line / base
            );
        }
    }
}
