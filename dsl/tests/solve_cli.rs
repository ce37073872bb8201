//! `brace solve` end to end: exit codes, the summary, solution.json and trajectory.csv.
//! Release mode: `cargo test --release -p brace-dsl --test solve_cli`.

mod cli_common;
use cli_common::{brace_in, read_json, scratch, text};
use std::path::Path;

fn example(name: &str) -> String {
    format!("{}/../examples/{name}.brace", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn solve_writes_a_solution_and_a_trajectory_and_exits_0() {
    let dir = scratch("brach");
    let out = brace_in(
        &dir,
        &["solve", &example("brachistochrone"), "--out", "result"],
    );
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "stderr: {stderr}");
    for line in [
        "status: optimal",
        "objective: ",
        "iterations: ",
        "in evaluation",
        "constraint violation: ",
    ] {
        assert!(stderr.contains(line), "summary lacks `{line}`: {stderr}");
    }
    let sol = read_json(&dir.join("result/solution.json"));
    assert_eq!(sol["status"], "optimal");
    let t_final = sol["objective"].as_f64().unwrap();
    assert!((t_final - 0.8243387).abs() < 0.01 * 0.8243387, "{t_final}");
    assert_eq!(sol["vars"]["T"].as_f64().unwrap(), t_final);
    assert_eq!(sol["parameters"]["x_f"].as_f64(), Some(2.0));
    let times = sol["time"].as_array().unwrap();
    assert_eq!(times.len(), 51);
    assert!((times[50].as_f64().unwrap() - t_final).abs() < 1e-12);
    let p = sol["states"]["p"].as_array().unwrap();
    assert_eq!(p.len(), 51);
    let end: Vec<f64> = p[50]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert!(
        (end[0] - 2.0).abs() < 1e-6 && (end[1] - 2.0).abs() < 1e-6,
        "{end:?}"
    );
    assert_eq!(sol["controls"]["theta"].as_array().unwrap().len(), 50);
    assert!(sol["iterations"].as_u64().unwrap() > 0);
    // ipm counts its linear algebra: at least one factorisation and solve per iteration.
    let la = &sol["linear_algebra"];
    let iterations = sol["iterations"].as_f64().unwrap();
    let factorizations = la["factorizations"].as_f64().unwrap();
    assert!(factorizations >= iterations, "{la}");
    assert!(la["solves"].as_f64().unwrap() >= iterations, "{la}");
    assert!(la["refinement_steps"].as_u64().is_some(), "{la}");
    assert_eq!(
        la["factorizations_per_iteration"].as_f64().unwrap(),
        factorizations / iterations
    );
    assert_eq!(
        sol["multipliers"]["constraints"].as_array().unwrap().len(),
        sol["multipliers"]["constraint_names"]
            .as_array()
            .unwrap()
            .len()
    );

    let csv = std::fs::read_to_string(dir.join("result/trajectory.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "t,p[0],p[1],v,theta");
    assert_eq!(lines.len(), 52);
    assert!(
        lines[51].ends_with(','),
        "no control at the last point: {}",
        lines[51]
    );
    let first: Vec<f64> = lines[1].split(',').map(|v| v.parse().unwrap()).collect();
    assert_eq!(first.len(), 5);
    assert!(first[0] == 0.0 && first[1].abs() < 1e-8 && first[3].abs() < 1e-8);
    let names: Vec<String> = std::fs::read_dir(dir.join("result"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        names.iter().all(|n| !n.ends_with(".brace-tmp")),
        "{names:?}"
    );
    for plot in ["states.svg", "controls.svg"] {
        let svg = std::fs::read_to_string(dir.join("result").join(plot)).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
            "{plot}"
        );
    }
    let states = std::fs::read_to_string(dir.join("result/states.svg")).unwrap();
    assert_eq!(states.matches("<polyline").count(), 3, "p[0], p[1], v");
}

#[test]
fn set_changes_the_problem_and_is_recorded() {
    let dir = scratch("set");
    let out = brace_in(
        &dir,
        &[
            "solve",
            &example("brachistochrone"),
            "--set",
            "x_f=3",
            "--out",
            "r",
        ],
    );
    assert_eq!(out.status.code(), Some(0), "stderr: {}", text(&out.stderr));
    let sol = read_json(&dir.join("r/solution.json"));
    assert_eq!(sol["parameters"]["x_f"].as_f64(), Some(3.0));
    assert!(
        sol["objective"].as_f64().unwrap() > 0.83,
        "farther takes longer"
    );
}

#[test]
fn default_output_folder_is_named_after_the_problem() {
    let dir = scratch("default");
    let out = brace_in(
        &dir,
        &["solve", &example("cart_pole"), "--option", "print_level=0"],
    );
    assert_eq!(out.status.code(), Some(0), "stderr: {}", text(&out.stderr));
    assert_eq!(
        read_json(&dir.join("cart_pole/solution.json"))["status"],
        "optimal"
    );
    assert!(dir.join("cart_pole/trajectory.csv").exists());
}

#[test]
fn bad_arguments_get_clear_errors() {
    let dir = scratch("bad");
    let out = brace_in(
        &dir,
        &["solve", &example("cart_pole"), "--set", "no_such=1"],
    );
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("no_such"),
        "{}",
        text(&out.stderr)
    );
    let out = brace_in(
        &dir,
        &[
            "solve",
            &example("cart_pole"),
            "--option",
            "no_such_option=1",
        ],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("no_such_option"),
        "{}",
        text(&out.stderr)
    );
    let out = brace_in(
        &dir,
        &["solve", &example("cart_pole"), "--option", "max_iter"],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("KEY=VALUE"));
    let out = brace_in(&dir, &["solve", "missing.brace"]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn an_unsolvable_problem_exits_5_with_its_status_in_the_file() {
    let dir = scratch("infeasible");
    // |u| <= 1 for one second cannot move x by 5.
    let src = "problem stuck {\n  horizon 1\n  mesh 10\n  state x: real\n  control u: real in [-1, 1] init 0\n  \
               dynamics { der(x) == u }\n  at start: x == 0\n  at end: x == 5\n  minimize integral(u^2)\n}\n";
    std::fs::write(dir.join("stuck.brace"), src).unwrap();
    let out = brace_in(&dir, &["solve", "stuck.brace", "--option", "print_level=0"]);
    assert_eq!(out.status.code(), Some(5), "stderr: {}", text(&out.stderr));
    let sol = read_json(&dir.join("stuck/solution.json"));
    assert_ne!(sol["status"], "optimal");
}

#[test]
fn an_untranscribable_construct_is_a_diagnostic() {
    let dir = scratch("unsupported");
    // An aggregate inside a nonlinear function: the objective cannot be split into terms.
    let src = "problem arc {\n  horizon 1\n  mesh 4\n  state x: real\n  control u: real init 0\n  \
               dynamics { der(x) == atan(u) }\n  at start: x == 0\n  \
               minimize sqrt(integral(u^2) + 1)\n}\n";
    std::fs::write(dir.join("arc.brace"), src).unwrap();
    let out = brace_in(&dir, &["solve", "arc.brace"]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = text(&out.stderr);
    assert!(stderr.contains("cannot be split into terms"), "{stderr}");
    assert!(!dir.join("arc").exists());
}

fn iterations(dir: &Path, out: &str) -> u64 {
    read_json(&dir.join(out).join("solution.json"))["iterations"]
        .as_u64()
        .unwrap()
}

#[test]
fn init_from_a_solution_converges_in_fewer_iterations() {
    let dir = scratch("init");
    let quiet = ["--option", "print_level=0"];
    let run = |args: &[&str]| {
        let mut all = vec!["solve"];
        all.extend_from_slice(args);
        all.extend_from_slice(&quiet);
        let out = brace_in(&dir, &all);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{args:?}: {}",
            text(&out.stderr)
        );
    };
    let arm = example("two_link_arm");
    run(&[&arm, "--out", "cold"]);
    run(&[&arm, "--out", "warm", "--init", "cold/solution.json"]);
    let (cold, warm) = (iterations(&dir, "cold"), iterations(&dir, "warm"));
    assert!(warm < cold, "same mesh: {warm} vs {cold}");
    let cold_objective = read_json(&dir.join("cold/solution.json"))["objective"]
        .as_f64()
        .unwrap();
    let warm_objective = read_json(&dir.join("warm/solution.json"))["objective"]
        .as_f64()
        .unwrap();
    assert!((warm_objective - cold_objective).abs() < 1e-6 * cold_objective);

    // Another mesh: the 60-interval solution interpolated onto 30 intervals.
    let coarse = std::fs::read_to_string(&arm)
        .unwrap()
        .replace("mesh 60", "mesh 30");
    let coarse_path = dir.join("arm30.brace");
    std::fs::write(&coarse_path, coarse).unwrap();
    let coarse_path = coarse_path.display().to_string();
    run(&[&coarse_path, "--out", "cold30"]);
    run(&[
        &coarse_path,
        "--out",
        "warm30",
        "--init",
        "cold/solution.json",
    ]);
    let (cold, warm) = (iterations(&dir, "cold30"), iterations(&dir, "warm30"));
    assert!(warm < cold, "interpolated: {warm} vs {cold}");
}

#[test]
fn a_bad_init_file_is_a_usage_error() {
    let dir = scratch("badinit");
    std::fs::write(
        dir.join("bad.json"),
        "{\"time\": [0, 1], \"states\": {}, \"controls\": {}}",
    )
    .unwrap();
    let out = brace_in(
        &dir,
        &["solve", &example("cart_pole"), "--init", "bad.json"],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("no values for state `x`"),
        "{}",
        text(&out.stderr)
    );
    let out = brace_in(
        &dir,
        &["solve", &example("cart_pole"), "--init", "missing.json"],
    );
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn resample_writes_the_trajectory_at_the_requested_rate() {
    let dir = scratch("resample");
    let out = brace_in(
        &dir,
        &[
            "solve",
            &example("cart_pole"),
            "--out",
            "cp",
            "--option",
            "print_level=0",
        ],
    );
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let out = brace_in(&dir, &["resample", "cp/solution.json", "--rate", "400"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let csv = std::fs::read_to_string(dir.join("cp/trajectory_400hz.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "t,x[0],x[1],x[2],x[3],u");
    assert_eq!(lines.len(), 1 + 801, "2 s at 400 Hz, both ends");
    // Mesh point 20 (t = 1 s) is sample 400 exactly: same state as in trajectory.csv.
    let mesh = std::fs::read_to_string(dir.join("cp/trajectory.csv")).unwrap();
    let at_mesh: Vec<f64> = mesh
        .lines()
        .nth(21)
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    let sampled: Vec<f64> = lines[401].split(',').map(|v| v.parse().unwrap()).collect();
    for i in 0..5 {
        assert!(
            (at_mesh[i] - sampled[i]).abs() < 1e-9,
            "column {i}: {} vs {}",
            at_mesh[i],
            sampled[i]
        );
    }
    let out = brace_in(&dir, &["resample", "cp/solution.json", "--rate", "0"]);
    assert_eq!(out.status.code(), Some(2));
}

/// `--format json`: a solution file on the sample mesh, which `solve --init` reads; mesh
/// values are kept at the samples that fall on mesh points, controls held per interval.
#[test]
fn resample_as_a_solution_file_keeps_the_mesh_values_and_warm_starts() {
    let dir = scratch("resample-json");
    let solve = brace_in(
        &dir,
        &[
            "solve",
            &example("cart_pole"),
            "--out",
            "cp",
            "--option",
            "print_level=0",
        ],
    );
    assert_eq!(solve.status.code(), Some(0), "{}", text(&solve.stderr));
    let out = brace_in(
        &dir,
        &[
            "resample",
            "cp/solution.json",
            "--rate",
            "40",
            "--format",
            "json",
        ],
    );
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let read = |p: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.join(p)).unwrap()).unwrap()
    };
    let original = read("cp/solution.json");
    let sampled = read("cp/trajectory_40hz.json");
    assert_eq!(sampled["intervals"], 80, "2 s at 40 Hz");
    assert_eq!(sampled["resampled"]["from_intervals"], 40);
    assert!(sampled.get("nlp").is_none() && sampled.get("multipliers").is_none());
    let x = |v: &serde_json::Value, k: usize| -> Vec<f64> {
        v["states"]["x"][k]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e.as_f64().unwrap())
            .collect()
    };
    let u = |v: &serde_json::Value, k: usize| {
        v["controls"]["u"][k]
            .as_f64()
            .or_else(|| v["controls"]["u"][k][0].as_f64())
            .unwrap()
    };
    for k in [0, 13, 40] {
        let (a, b) = (x(&original, k), x(&sampled, 2 * k));
        assert!(
            a.iter().zip(&b).all(|(p, q)| (p - q).abs() < 1e-12),
            "mesh point {k}"
        );
    }
    for k in [0, 21, 39] {
        assert_eq!(u(&sampled, 2 * k), u(&original, k));
        assert_eq!(u(&sampled, 2 * k + 1), u(&original, k));
    }
    // The file is a solution that `--init` takes (on the original mesh again).
    let warm = brace_in(
        &dir,
        &[
            "solve",
            &example("cart_pole"),
            "--init",
            "cp/trajectory_40hz.json",
            "--out",
            "warm",
        ],
    );
    assert_eq!(warm.status.code(), Some(0), "{}", text(&warm.stderr));
    assert_eq!(read("warm/solution.json")["status"], "optimal");
    // A rate that does not divide the horizon into whole intervals is refused.
    let out = brace_in(
        &dir,
        &[
            "resample",
            "cp/solution.json",
            "--rate",
            "7.3",
            "--format",
            "json",
        ],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("whole intervals"),
        "{}",
        text(&out.stderr)
    );
}

/// Malformed solutions (tests/inputs/hostile/resample: an empty control, a short state, a
/// state under a wrong key) and a rate that would write 1e8 rows: exit 2 with the entry
/// named, no panic, nothing written.
#[test]
fn resample_refuses_malformed_solutions_and_huge_rates() {
    let dir = scratch("hostile-resample");
    let inputs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/inputs/hostile/resample");
    for (file, named) in [
        ("ctrl_empty.json", "control `u` has 0 values"),
        ("state_short.json", "state `theta` has 5 values"),
        ("state_wrongkey.json", "state `zzz` has 2 values"),
    ] {
        let path = inputs.join(file);
        let out_csv = dir.join(format!("{file}.csv"));
        let out = brace_in(
            &dir,
            &[
                "resample",
                path.to_str().unwrap(),
                "--rate",
                "400",
                "--out",
                out_csv.to_str().unwrap(),
            ],
        );
        assert_eq!(out.status.code(), Some(2), "{file}: {}", text(&out.stderr));
        assert!(
            text(&out.stderr).contains(named),
            "{file}: {}",
            text(&out.stderr)
        );
        assert!(!out_csv.exists());
    }
    // A sound solution at a rate that would give 1e8 rows.
    let src = "problem hop {\n  horizon 1\n  mesh 4\n  state x: real\n  control u: real in [-1, 1]\n  \
               dynamics { der(x) == u }\n  at start: x == 0\n  minimize integral(u^2) - final(x)\n}\n";
    std::fs::write(dir.join("hop.brace"), src).unwrap();
    let out = brace_in(&dir, &["solve", "hop.brace", "--option", "print_level=0"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let out = brace_in(&dir, &["resample", "hop/solution.json", "--rate", "1e8"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("more than the limit"),
        "{}",
        text(&out.stderr)
    );
    let mut sol = read_json(&dir.join("hop/solution.json"));
    sol["time"][2] = serde_json::json!(0.1);
    std::fs::write(dir.join("bad_time.json"), sol.to_string()).unwrap();
    let out = brace_in(&dir, &["resample", "bad_time.json", "--rate", "10"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("must increase strictly"),
        "{}",
        text(&out.stderr)
    );
}

/// A mistyped `--option` gets the closest keys and the docs' list, before any compilation.
#[test]
fn an_unknown_option_suggests_the_closest_keys() {
    let dir = scratch("option-typo");
    let solve = |solver: &str, option: &str| {
        let out = brace_in(
            &dir,
            &[
                "solve",
                &example("cart_pole"),
                "--solver",
                solver,
                "--option",
                option,
            ],
        );
        assert_eq!(out.status.code(), Some(2));
        let stderr = text(&out.stderr);
        assert!(
            !stderr.contains("compiled in"),
            "the option is checked before compiling: {stderr}"
        );
        assert!(
            stderr.contains("docs/solve.md (\"Solver options\") lists all"),
            "{stderr}"
        );
        stderr
    };
    let stderr = solve("ipm", "max_iters=5");
    assert!(
        stderr.contains("`max_iters` is not an option of ipm"),
        "{stderr}"
    );
    assert!(
        stderr.contains("help: did you mean `max_iter`?"),
        "{stderr}"
    );
    assert!(
        !stderr.contains("kappa_sigma"),
        "not the whole list: {stderr}"
    );
    let stderr = solve("ipm", "mu_int=0.1");
    assert!(
        stderr.contains("did you mean `mu_init` or `mu_min`?"),
        "{stderr}"
    );
    let stderr = solve("ipm", "tolerance=1e-9");
    assert!(!stderr.contains("did you mean"), "{stderr}");
    let stderr = solve("nlopt", "maxeval=10");
    assert!(stderr.contains("did you mean `max_eval`?"), "{stderr}");
}

/// `--also-from`: the same case solved from its own start and from another solution,
/// the better kept. The two-link arm has several local minima (docs/solve.md, "Solvers"):
/// from the file's guess ipm ends at 69.93, from a guess with dq = 0 at 58.98. Started
/// also from the latter's solution, the result is no worse than either start.
#[test]
fn also_from_keeps_the_better_of_two_starts() {
    let dir = scratch("alsofrom");
    let quiet = ["--option", "print_level=0"];
    let arm = example("two_link_arm");
    let source = std::fs::read_to_string(&arm).unwrap();
    let still = source.replace("init [pi / 2, 0]", "init [0, 0]");
    assert_ne!(source, still, "the dq guess of the example changed");
    std::fs::write(dir.join("still.brace"), still).unwrap();
    let out = brace_in(
        &dir,
        &["solve", "still.brace", "--out", "still", quiet[0], quiet[1]],
    );
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let objective = |path: &str| read_json(&dir.join(path))["objective"].as_f64().unwrap();
    let still = objective("still/solution.json");
    let out = brace_in(
        &dir,
        &[
            "solve",
            &arm,
            "--out",
            "both",
            "--also-from",
            "still/solution.json",
            quiet[0],
            quiet[1],
        ],
    );
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let chain = objective("both/stages/start=chain/solution.json");
    let second = objective("both/stages/start=also_from/solution.json");
    let kept = read_json(&dir.join("both/solution.json"));
    let best = chain.min(second);
    assert_eq!(kept["objective"].as_f64().unwrap(), best);
    let record = &kept["second_start"];
    assert_eq!(
        record["kept"],
        if second < chain { "also_from" } else { "chain" }
    );
    assert_eq!(record["chain"]["objective"].as_f64().unwrap(), chain);
    // A start at a minimum of the same problem stays there (or descends).
    assert!(second <= still * (1.0 + 1e-6), "{second} from {still}");
    assert!(best <= still * (1.0 + 1e-6), "{best} vs {still}");
    // The kept start's files are the ones in the output folder.
    let csv = |p: &str| std::fs::read_to_string(dir.join(p)).unwrap();
    let kept_dir = format!("both/stages/start={}", record["kept"].as_str().unwrap());
    assert_eq!(
        csv("both/trajectory.csv"),
        csv(&format!("{kept_dir}/trajectory.csv"))
    );

    // A missing or unreadable file is refused before the solve, as is --init beside it.
    let out = brace_in(&dir, &["solve", &arm, "--also-from", "missing.json"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("missing.json"),
        "{}",
        text(&out.stderr)
    );
    std::fs::write(
        dir.join("bad.json"),
        "{\"time\": [0, 1], \"states\": {\"q\": 1}}",
    )
    .unwrap();
    let out = brace_in(&dir, &["solve", &arm, "--also-from", "bad.json"]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    let out = brace_in(
        &dir,
        &[
            "solve",
            &arm,
            "--also-from",
            "still/solution.json",
            "--init",
            "still/solution.json",
        ],
    );
    assert_eq!(out.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&dir);
}
