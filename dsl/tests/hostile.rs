//! Every hostile input of issue 15 (tests/inputs/hostile/README.md): an error that names
//! what is wrong and exit 1 or 2, never a panic (exit 101), an abort, a stack overflow
//! or a hang. The big inputs are generated here, in a temporary folder.
//! Release mode: `cargo test --release --workspace --test hostile`.

mod cli_common;
use cli_common::{brace_in, read_json, scratch, text};
use std::path::{Path, PathBuf};
use std::process::Output;

fn hostile(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/inputs/hostile")
        .join(name)
}

/// The problem of the table's generated files, with `extra` lines inside it.
fn problem(extra: &str) -> String {
    format!(
        "problem p {{\n    horizon 1\n    mesh 10\n    state x: real\n    control u: real\n    \
         dynamics {{ der(x) == u }}\n{extra}    minimize integral(u^2)\n}}\n"
    )
}

/// Exit code `code`, and stderr containing each of `needles`.
fn expect(out: &Output, code: i32, needles: &[&str]) -> String {
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "stderr: {err}");
    for n in needles {
        assert!(err.contains(n), "stderr lacks `{n}`: {err}");
    }
    err
}

#[test]
fn a_joint_that_is_its_own_parent_is_an_error_naming_it() {
    let dir = hostile("");
    let out = brace_in(&dir, &["robot", "info", "self_loop.urdf"]);
    expect(
        &out,
        1,
        &["joint `j1` has link `base` as both parent and child"],
    );
    let out = brace_in(&dir, &["check", "use_self_loop.brace"]);
    expect(&out, 1, &["joint `j1`", "use_self_loop.brace:1:18"]);
}

/// Thousands of repeated mistakes: the first 100 rendered, the rest counted; the count
/// in the last line is the true one.
#[test]
fn many_errors_render_the_first_hundred_and_count_the_rest() {
    let dir = scratch("many-errors");
    let n = 20_000;
    let files = [
        ("err.brace", problem(&"    always: y <= 1\n".repeat(n)), 1),
        (
            "dup_controls.brace",
            problem(&"    control u: real in [-1, 1]\n".repeat(n)),
            1,
        ),
        (
            "consts.brace",
            (0..n)
                .map(|i| format!("const c{i} = {i}\n"))
                .collect::<String>()
                + &problem(""),
            0,
        ),
    ];
    for (name, source, code) in files {
        std::fs::write(dir.join(name), source).unwrap();
        let out = brace_in(&dir, &["check", name]);
        let err = text(&out.stderr);
        assert_eq!(
            out.status.code(),
            Some(code),
            "{name}: {}",
            &err[err.len().saturating_sub(2000)..]
        );
        let shown = err
            .lines()
            .filter(|l| l.starts_with("Error:") || l.starts_with("Warning:"))
            .count();
        assert_eq!(shown, 100, "{name}: diagnostics rendered");
        let kind = if code == 1 { "errors" } else { "warnings" };
        assert!(
            err.contains(&format!(
                "... and {} more {kind} (only the first 100 are shown)",
                n - 100
            )),
            "{name}: {}",
            &err[err.len().saturating_sub(500)..]
        );
        if code == 1 {
            assert!(err.contains(&format!("has {n} errors")), "{name}");
        }
    }
}

/// A chain of 100,000 consts each defined by the one before (2.6 MB, under the limit):
/// checked, not refused, and the warning of the unused last one shown.
#[test]
fn a_long_chain_of_definitions_is_checked() {
    let dir = scratch("chain");
    let mut source = String::from("const c0 = 1\n");
    for i in 1..100_000 {
        source.push_str(&format!("const c{i} = c{} + 1\n", i - 1));
    }
    source.push_str(&problem(""));
    std::fs::write(dir.join("chain.brace"), source).unwrap();
    let out = brace_in(&dir, &["check", "chain.brace"]);
    expect(&out, 0, &["const `c99999` is never used"]);
    assert!(text(&out.stdout).contains("p: 1 state"));
}

/// Over the documented limit (docs/language.md, "Limits"): refused before reading, with
/// the size and the limit; a sparse 1 GiB file costs no disk.
#[test]
fn files_over_the_size_limit_are_refused_cleanly() {
    let dir = scratch("size-limit");
    let huge = std::fs::File::create(dir.join("huge.brace")).unwrap();
    huge.set_len(1 << 30).unwrap();
    let out = brace_in(&dir, &["check", "huge.brace"]);
    expect(
        &out,
        2,
        &["the file is 1 GiB, over the limit of 4 MiB for problem files"],
    );
    // A 50 MB vector literal (about 9 GB of parser memory before the limit).
    let big_vec = format!(
        "const a = [{}]\n{}",
        vec!["1"; 50 << 20 >> 2].join(", "),
        problem("")
    );
    std::fs::write(dir.join("big_vec.brace"), big_vec).unwrap();
    let out = brace_in(&dir, &["check", "big_vec.brace"]);
    expect(&out, 2, &["over the limit of 4 MiB for problem files"]);
    // An import over the limit: an error at the import.
    std::fs::write(
        dir.join("uses.brace"),
        format!("import \"huge.brace\"\n{}", problem("")),
    )
    .unwrap();
    let out = brace_in(&dir, &["check", "uses.brace"]);
    expect(&out, 1, &["over the limit of 4 MiB", "uses.brace:1:8"]);
    // Solutions, states and URDFs have their limits too.
    let json = std::fs::File::create(dir.join("huge.json")).unwrap();
    json.set_len((1 << 30) + 1).unwrap();
    let out = brace_in(&dir, &["resample", "huge.json", "--rate", "10"]);
    expect(&out, 2, &["over the limit of 1 GiB for JSON inputs"]);
    let urdf = std::fs::File::create(dir.join("huge.urdf")).unwrap();
    urdf.set_len((64 << 20) + 1).unwrap();
    let out = brace_in(&dir, &["robot", "info", "huge.urdf"]);
    expect(&out, 1, &["over the limit of 64 MiB for robot files"]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// 100,000 nested elements (the URDF reader recursed once per element).
#[test]
fn a_deeply_nested_urdf_is_refused_without_overflowing_the_stack() {
    let dir = scratch("deep-urdf");
    let deep = format!(
        "<robot name=\"r\">{}{}</robot>\n",
        "<a>".repeat(100_000),
        "</a>".repeat(100_000)
    );
    std::fs::write(dir.join("deep.urdf"), deep).unwrap();
    std::fs::write(
        dir.join("use_deep.brace"),
        format!(
            "robot arm = urdf(\"deep.urdf\", base = fixed)\n{}",
            problem("")
        ),
    )
    .unwrap();
    let out = brace_in(&dir, &["robot", "info", "deep.urdf"]);
    expect(&out, 1, &["nests elements more than 100 deep"]);
    let out = brace_in(&dir, &["check", "use_deep.brace"]);
    expect(
        &out,
        1,
        &["nests elements more than 100 deep", "use_deep.brace:1:18"],
    );
}

/// The table's NaN at the initial guess: the solve ends `evaluation_error` and says which
/// function, interval and entry gave NaN.
#[test]
fn a_nan_during_a_solve_names_the_function_interval_and_entry() {
    let dir = scratch("nan");
    let file = hostile("nan_sqrt.brace");
    let out = brace_in(&dir, &["solve", file.to_str().unwrap(), "--out", "out"]);
    expect(
        &out,
        5,
        &[
            "status: evaluation_error",
            "a constraint of defect at interval 0 (entry 0) is NaN",
        ],
    );
}

/// An objective that cannot be evaluated at the guess (1/x at x = 0) ends the solve
/// there, and the summary still reports the violation of `x == 1` at that point (it said
/// 0 beside a report of the row violated by 1).
#[test]
fn an_unevaluable_objective_still_reports_the_constraint_violation() {
    let dir = scratch("unevaluable_objective");
    let text = problem("    at start: x == 1\n")
        .replace("state x: real", "state x: real init 0")
        .replace("integral(u^2)", "integral(1 / x + u^2)");
    std::fs::write(dir.join("p.brace"), text).unwrap();
    let out = brace_in(&dir, &["solve", "p.brace", "--out", "out"]);
    expect(
        &out,
        5,
        &[
            "status: evaluation_error",
            "constraint violation: 1.000e0",
            "x == 1  by 1.000e0",
        ],
    );
    let solution = read_json(&dir.join("out/solution.json"));
    assert_eq!(solution["constraint_violation"].as_f64(), Some(1.0));
}

/// The double integrator at mesh 100,000 (before the l1 restoration ipm ended
/// `locally_infeasible` after 5 iterations): optimal, with the optimum of the continuous
/// problem, integral of a^2 = 12 for a = 6 - 12 t, to the discretisation's accuracy, in
/// about as many iterations as at mesh 1,000 (6; Ipopt 8 here): its pivot-shifted solves
/// cannot refine to 1e-10 of their right-hand side in floating point, and before the
/// retry that confirms them (ipm/inertia.rs) the first step was rejected and a
/// restoration phase followed (17 iterations).
#[test]
fn a_mesh_of_100000_intervals_solves_to_the_optimum() {
    let dir = scratch("move_100000");
    let out = brace_in(
        &dir,
        &[
            "solve",
            hostile("move_100000.brace").to_str().unwrap(),
            "--option",
            "print_level=0",
            "--out",
            "out",
        ],
    );
    let stderr = expect(&out, 0, &["status: optimal"]);
    let solution = read_json(&dir.join("out/solution.json"));
    let objective = solution["objective"].as_f64().unwrap();
    assert!((objective - 12.0).abs() < 1e-3, "{objective}: {stderr}");
    let iterations = solution["iterations"].as_u64().unwrap();
    assert!(iterations <= 9, "{iterations} iterations: {stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_mesh_beyond_the_limit_says_the_limit() {
    let dir = scratch("mesh");
    std::fs::write(
        dir.join("m.brace"),
        problem("").replace("mesh 10", "mesh 10000000000"),
    )
    .unwrap();
    let out = brace_in(&dir, &["check", "m.brace"]);
    expect(
        &out,
        1,
        &[
            "must be at most 1,000,000, found 10000000000",
            "m.brace:3:10",
        ],
    );
}

#[test]
fn out_as_a_dangling_link_is_refused_before_the_solve() {
    let dir = scratch("dangling");
    std::fs::write(dir.join("p.brace"), problem("")).unwrap();
    std::os::unix::fs::symlink(dir.join("missing/folder"), dir.join("out")).unwrap();
    let out = brace_in(&dir, &["solve", "p.brace", "--out", "out"]);
    let err = expect(
        &out,
        2,
        &["`out` is a dangling symbolic link", "missing/folder"],
    );
    assert!(!err.contains("iter"), "refused before solving: {err}");
}

/// An infinite constant on the constant side of a constraint (here from `--set`) once
/// reached the solver as a row without a finite bound, which it dropped as free: the solve
/// said `optimal` with x(0) = 0 under `x == inf`. Now the checker refuses it, and a bound
/// that excludes nothing (`x <= inf`) is a warning, the row left to the solver as free.
#[test]
fn an_infinite_bound_is_refused_before_the_solve_and_a_free_one_warned_of() {
    let dir = scratch("infinite_bound");
    let start = problem("    at start: x == x0\n");
    std::fs::write(dir.join("p.brace"), format!("param x0: real = 0\n{start}")).unwrap();
    let out = brace_in(
        &dir,
        &["solve", "p.brace", "--set", "x0=inf", "--out", "out"],
    );
    let err = expect(
        &out,
        1,
        &[
            "this constraint can never hold: its bound is inf",
            "p.brace:8:",
        ],
    );
    assert!(!err.contains("status:"), "refused before solving: {err}");
    assert!(!dir.join("out").exists());
    let free = problem("    at start: x == 1\n    always: x <= inf\n");
    std::fs::write(dir.join("free.brace"), free).unwrap();
    let out = brace_in(
        &dir,
        &[
            "solve",
            "free.brace",
            "--option",
            "print_level=0",
            "--out",
            "free",
        ],
    );
    expect(
        &out,
        0,
        &["this bound is inf, so it bounds nothing", "status: optimal"],
    );
}

#[test]
fn out_below_a_file_or_in_an_unwritable_folder_is_refused_before_the_solve() {
    let dir = scratch("unwritable_out");
    std::fs::write(dir.join("p.brace"), problem("")).unwrap();
    std::fs::write(dir.join("afile"), "x").unwrap();
    let out = brace_in(&dir, &["solve", "p.brace", "--out", "afile/sub"]);
    let err = expect(
        &out,
        2,
        &["`afile/sub` cannot be created", "is a file, not a folder"],
    );
    assert!(!err.contains("iter"), "refused before solving: {err}");
    let out = brace_in(&dir, &["solve", "p.brace", "--out", "/proc/brace-out"]);
    let err = expect(&out, 2, &["cannot write in `/proc`"]);
    assert!(!err.contains("iter"), "refused before solving: {err}");
}

/// A negative number given to an option reaches the option's own check (clap read `-1`
/// as a flag and suggested `-- -1`, which does not work for an option's value).
#[test]
fn a_negative_option_value_gets_the_options_own_message() {
    let dir = scratch("negative_value");
    std::fs::write(dir.join("p.brace"), problem("")).unwrap();
    let out = brace_in(&dir, &["solve", "p.brace", "--robust-eps", "-1"]);
    let err = expect(&out, 2, &["expected a positive finite number, found `-1`"]);
    assert!(!err.contains("-- -1"), "{err}");
}

/// A generated objective of 300 terms (more than the 256 levels an expression may nest)
/// was refused as "nested more than 256 levels deep"; a sum is now added as a balanced
/// tree: 300 u^2 - u^2 with u = 1 costs 299.
#[test]
fn a_sum_of_300_terms_solves_to_its_optimum() {
    let dir = scratch("long_sum");
    let terms = vec!["u^2"; 300].join(" + ");
    let text = problem("    at start: x == 0\n    at end: x == 1\n")
        .replace("integral(u^2)", &format!("integral({terms} - u^2)"));
    std::fs::write(dir.join("p.brace"), text).unwrap();
    let out = brace_in(
        &dir,
        &[
            "solve",
            "p.brace",
            "--option",
            "print_level=0",
            "--out",
            "out",
        ],
    );
    expect(&out, 0, &["status: optimal"]);
    let solution = read_json(&dir.join("out/solution.json"));
    let objective = solution["objective"].as_f64().unwrap();
    assert!((objective - 299.0).abs() < 1e-6, "{objective}");
}

/// A two-link URDF whose `arm` link has the given mass and principal moments, and a
/// massless `tip` fixed to it with inertia `tip`.
fn arm_urdf(mass: &str, moments: [&str; 3], tip: &str) -> String {
    let [a, b, c] = moments;
    format!(
        r#"<robot name="r">
  <link name="base"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <link name="arm"><inertial><origin xyz="0 0 0.5"/><mass value="{mass}"/><inertia ixx="{a}" ixy="0" ixz="0" iyy="{b}" iyz="0" izz="{c}"/></inertial></link>
  <link name="tip"><inertial><mass value="0"/><inertia ixx="{tip}" ixy="0" ixz="0" iyy="{tip}" iyz="0" izz="{tip}"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
  <joint name="weld" type="fixed"><parent link="arm"/><child link="tip"/></joint>
</robot>
"#
    )
}

/// Inertias checked per link, then per body once fixed links are merged; the shipped robot
/// (whose `base` link of 1e-6 kg with a singular inertia is merged into the trunk) passes.
#[test]
fn unphysical_inertias_are_errors_naming_the_link() {
    let dir = scratch("inertia");
    let cases = [
        (
            arm_urdf("NaN", ["1", "1", "1"], "0"),
            "link `arm` has mass NaN",
        ),
        (
            arm_urdf("-2", ["1", "1", "1"], "0"),
            "link `arm` has mass -2",
        ),
        (
            arm_urdf("1", ["1", "NaN", "1"], "0"),
            "link `arm` has an inertia or inertial origin that is not finite",
        ),
        (
            arm_urdf("1", ["-1", "1", "1"], "0"),
            "link `arm` (with the links fixed to it) has an inertia about its centre of mass that is not positive semi-definite",
        ),
        (arm_urdf("1", ["1", "1", "3"], "0"), "break the triangle"),
    ];
    for (i, (urdf, message)) in cases.iter().enumerate() {
        let name = format!("bad{i}.urdf");
        std::fs::write(dir.join(&name), urdf).unwrap();
        let out = brace_in(&dir, &["robot", "info", &name]);
        expect(&out, 1, &[message]);
    }
    // Physical, singular or not: a point mass, a massless link fixed to a heavy one; the
    // massless link's own inertia is fine once merged.
    for (i, urdf) in [
        arm_urdf("2", ["0", "0", "0"], "0"),
        arm_urdf("2", ["0.1", "0.2", "0.25"], "1e-6"),
    ]
    .iter()
    .enumerate()
    {
        let name = format!("good{i}.urdf");
        std::fs::write(dir.join(&name), urdf).unwrap();
        let out = brace_in(&dir, &["robot", "info", &name]);
        assert_eq!(out.status.code(), Some(0), "{name}: {}", text(&out.stderr));
    }
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../std-lib/robots/anymal_kinova/anymal_kinova.urdf");
    let out = brace_in(&dir, &["robot", "info", shipped.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("total mass: 35.69"));
}

/// `v` with `edit` applied, written to `dir/name`.
fn variant(
    dir: &Path,
    name: &str,
    v: &serde_json::Value,
    edit: impl FnOnce(&mut serde_json::Value),
) -> String {
    let mut v = v.clone();
    edit(&mut v);
    std::fs::write(dir.join(name), v.to_string()).unwrap();
    name.to_string()
}

/// Each command that reads a solution or state, fed it truncated, with wrong-length lists,
/// non-numbers (JSON's NaN is `null`) and missing keys: exit 2 (1 for `robot eval`) with
/// the entry named, never a panic or a silent cold start.
#[test]
fn malformed_json_inputs_are_refused_naming_the_entry() {
    use serde_json::{Value, json};
    let dir = scratch("json");
    let cart_pole = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/cart_pole.brace");
    let model = cart_pole.to_str().unwrap();
    let out = brace_in(&dir, &["solve", model, "--out", "good"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let good: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("good/solution.json")).unwrap())
            .unwrap();
    std::fs::write(dir.join("truncated.json"), &good.to_string()[..1000]).unwrap();
    let cases: Vec<(String, &str)> = vec![
        ("truncated.json".into(), "not JSON: EOF while parsing"),
        (
            variant(&dir, "x_string.json", &good, |v| {
                v["nlp"]["x"] = json!("abc")
            }),
            "`nlp.x` is not a list of numbers",
        ),
        (
            variant(&dir, "x_null.json", &good, |v| {
                v["nlp"]["x"][5] = Value::Null
            }),
            "`nlp.x` entry 5 is null",
        ),
        (
            variant(&dir, "x_short.json", &good, |v| {
                v["nlp"]["x"].as_array_mut().unwrap().truncate(10);
                v.as_object_mut().unwrap().remove("multipliers");
            }),
            "`nlp.x` has 10 entries, but on the same mesh and integrator this problem has 204 variables",
        ),
        (
            variant(&dir, "states_short.json", &good, |v| {
                v["states"]["x"].as_array_mut().unwrap().truncate(5)
            }),
            "state `x` has 5 values, but the solution has 41 mesh points",
        ),
        (
            variant(&dir, "entry_short.json", &good, |v| {
                v["states"]["x"][3] = json!([1, 2])
            }),
            "state `x` has 2 entries at point 3 but 4 at point 0",
        ),
        (
            variant(&dir, "state_null.json", &good, |v| {
                v["states"]["x"][3][1] = Value::Null
            }),
            "`states.x` at point 3 is",
        ),
        (
            variant(&dir, "no_states.json", &good, |v| {
                v.as_object_mut().unwrap().remove("states");
            }),
            "the solution has no `states` object",
        ),
        (
            variant(&dir, "extra_state.json", &good, |v| {
                v["states"]["zzz"] = v["states"]["x"].clone()
            }),
            "state `zzz`, which this problem does not declare",
        ),
        (
            variant(&dir, "controls_empty.json", &good, |v| {
                v["controls"]["u"] = json!([])
            }),
            "control `u` has 0 values, but the solution has 40 intervals",
        ),
        (
            variant(&dir, "time_reversed.json", &good, |v| {
                v["time"].as_array_mut().unwrap().reverse()
            }),
            "`time` must increase strictly",
        ),
        (
            variant(&dir, "time_zero.json", &good, |v| {
                v["time"] = json!(vec![0; 41])
            }),
            "`time` must increase strictly, but entry 1 (0) follows 0 (0)",
        ),
        (
            variant(&dir, "mult_short.json", &good, |v| {
                v["multipliers"]["constraints"]
                    .as_array_mut()
                    .unwrap()
                    .truncate(4)
            }),
            "`multipliers.constraints` has 4 entries",
        ),
        (
            variant(&dir, "mult_null.json", &good, |v| {
                v["multipliers"]["constraints"][0] = Value::Null
            }),
            "`multipliers.constraints` entry 0 is null",
        ),
    ];
    for (file, named) in &cases {
        let out = brace_in(&dir, &["solve", model, "--init", file, "--out", "init"]);
        expect(&out, 2, &[&format!("cannot start from `{file}`"), named]);
        assert!(
            !text(&out.stderr).contains("iter"),
            "{file}: refused before solving"
        );
    }
    for (file, named) in [&cases[5], &cases[10], &cases[11], &cases[9]] {
        let out = brace_in(&dir, &["resample", file, "--rate", "100", "--out", "r.csv"]);
        expect(&out, 2, &[named]);
        assert!(!dir.join("r.csv").exists(), "{file}: nothing written");
    }
    for (file, named) in [&cases[0], &cases[12], &cases[13]] {
        let out = brace_in(&dir, &["derivatives", model, "--multipliers", file]);
        expect(&out, 2, &[named]);
    }
    // `derivatives --at` a solution reads it as `--init` does.
    let out = brace_in(&dir, &["derivatives", model, "--at", &cases[4].0]);
    expect(&out, 2, &[cases[4].1]);

    // robot eval: the state names its joints.
    let urdf = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../std-lib/robots/anymal_kinova/anymal_kinova.urdf");
    let urdf = urdf.to_str().unwrap();
    for (name, state, named) in [
        ("no_q.json", json!({"v": {}}), "state: missing `q`"),
        (
            "short_base.json",
            json!({"q": {"base_position": [0, 0], "base_quaternion_xyzw": [0, 0, 0, 1]}}),
            "q.base_position",
        ),
        (
            "bad_quat.json",
            json!({"q": {"base_position": [0, 0, 0], "base_quaternion_xyzw": [0, 0, 0, 2]}}),
            "must be a unit quaternion",
        ),
    ] {
        std::fs::write(dir.join(name), state.to_string()).unwrap();
        let out = brace_in(&dir, &["robot", "eval", urdf, "--state", name]);
        let err = text(&out.stderr);
        assert!(matches!(out.status.code(), Some(1 | 2)), "{name}: {err}");
        assert!(err.contains(named), "{name}: {err}");
    }
}

/// Functions that each call the one before twice: `f30(x)` is 2^30 calls, but only 31
/// distinct values. Checking, counting and transcribing it trace each call once (the
/// transcription traced every call, and never finished).
#[test]
fn functions_calling_functions_twice_over_transcribe_at_once() {
    let mut src = String::from("fn f0(a: real) -> real { a }\n");
    for i in 1..=30 {
        src.push_str(&format!(
            "fn f{i}(a: real) -> real {{ f{j}(a) * f{j}(a) / 2 }}\n",
            j = i - 1
        ));
    }
    src.push_str(&problem("").replace("der(x) == u", "der(x) == u + f30(x)"));
    let started = std::time::Instant::now();
    let compiled = brace_dsl::compile(&src).unwrap_or_else(|e| panic!("{e}"));
    let summary = compiled.summary().unwrap();
    assert_eq!(summary.decision_variables, 11 + 10);
    brace_dsl::transcribe::transcribe(&compiled.model).unwrap_or_else(|e| panic!("{e:?}"));
    let took = started.elapsed();
    assert!(took.as_secs() < 10, "took {took:?}");
}

/// 100,000 unrolled constraints on the largest mesh: checking counts their
/// 100,000,100,000 rows without listing the mesh points of each (20 s before), and
/// refuses the NLP, over the limit, naming its size at the mesh.
#[test]
fn many_constraints_on_the_largest_mesh_are_counted_at_once() {
    let src = problem("    for i in 0..100000 {\n        always: x <= i\n    }\n")
        .replace("mesh 10", "mesh 1000000");
    let started = std::time::Instant::now();
    let err = brace_dsl::compile(&src).expect_err("over the NLP limit");
    let took = started.elapsed();
    let message = &err.report().unwrap().diagnostics[0].message;
    assert!(
        message.contains(
            "has 2,000,001 variables and 100,001,100,000 constraints, over the limit of 100,000,000"
        ),
        "{message}"
    );
    assert!(took.as_secs() < 5, "took {took:?}");
}
