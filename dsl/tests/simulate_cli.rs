//! `brace simulate` on flagship solutions solved here (G1, M = 11): on flat ground and on
//! the ramp the plan tracks with small errors and no slip; a push well above the failure
//! force the plain controller measures (45.5 N holds, 46.0 N fails along x at M = 11) fails
//! and one well below it holds, the verdict computed from the run; the payload and
//! low-friction cases run and report; bad arguments and a solution of another model
//! version are errors; `--view` writes the replay page with the planned and the simulated
//! motion (and it opens in headless Chromium if installed). Skipped without MuJoCo unless `BRACE_REQUIRE_BACKENDS=1`.

mod cli_common;
use cli_common::{brace, scratch};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use serde_json::Value;

mod browser_common;

fn mujoco() -> bool {
    if let Some(reason) = brace_physics::unavailable_reason() {
        if std::env::var("BRACE_REQUIRE_BACKENDS").as_deref() == Ok("1") {
            panic!("BRACE_REQUIRE_BACKENDS=1 but MuJoCo is unavailable: {reason}");
        }
        eprintln!("skipped: {reason}");
        return false;
    }
    true
}

fn model_file() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../std-lib/models/anymal_kinova/pick_and_place.brace")
}

/// The G1 solution of a scenario at M = 11, solved once per test process.
fn solution(scenario: &'static str) -> PathBuf {
    static FLAT: OnceLock<PathBuf> = OnceLock::new();
    static RAMP: OnceLock<PathBuf> = OnceLock::new();
    let cell = if scenario == "flat" { &FLAT } else { &RAMP };
    cell.get_or_init(|| {
        let dir = scratch(&format!("solve-{scenario}")).keep();
        let model = model_file();
        let set = format!("scenario={scenario}");
        let out = brace(&[
            "solve",
            model.to_str().unwrap(),
            "--set",
            "objective=G1",
            "--set",
            &set,
            "--out",
            dir.to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        dir.join("solution.json")
    })
    .clone()
}

/// Runs `brace simulate` on `solution` with `args`; sim.json's content.
fn simulate(solution: &Path, name: &str, args: &[&str]) -> Value {
    let out_dir = scratch(name);
    let mut all = vec![
        "simulate",
        solution.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ];
    all.extend_from_slice(args);
    let out = brace(&all);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!("{name}: {stdout}");
    for plot in ["q.svg", "v.svg", "tau.svg"] {
        let svg = std::fs::read_to_string(out_dir.join(plot)).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.contains("LF") && svg.contains("j2s6s200"),
            "{plot}"
        );
    }
    let feet = std::fs::read_to_string(out_dir.join("feet.svg")).unwrap();
    assert!(
        feet.starts_with("<svg") && feet.contains("RH_FOOT friction use"),
        "feet.svg"
    );
    serde_json::from_str(&std::fs::read_to_string(out_dir.join("sim.json")).unwrap()).unwrap()
}

fn f64_at(v: &Value, pointer: &str) -> f64 {
    v.pointer(pointer)
        .and_then(Value::as_f64)
        .unwrap_or_else(|| panic!("no {pointer}"))
}

fn largest_slip(sim: &Value) -> f64 {
    sim["figures"]["feet"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["slip"].as_f64().unwrap())
        .fold(0.0, f64::max)
}

fn largest_friction_use(sim: &Value) -> f64 {
    sim["figures"]["feet"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["friction_use_max"].as_f64().unwrap())
        .fold(0.0, f64::max)
}

/// Small errors and no slip: the limits the figures of M = 11 meet with a margin.
fn assert_tracks(sim: &Value) {
    let figures = &sim["figures"];
    assert_eq!(figures["passed"], true, "{}", figures["reasons"]);
    let rms = f64_at(figures, "/position_rms_all");
    let max = f64_at(figures, "/position_max_all");
    assert!(
        rms < 0.015 && max < 0.08,
        "joint errors RMS {rms}, max {max} rad"
    );
    assert!(
        largest_slip(sim) < 0.002,
        "a foot moved {} m",
        largest_slip(sim)
    );
    assert!(f64_at(figures, "/point_deviation") < 0.08);
    assert_eq!(f64_at(sim, "/mesh_points"), 11.0);
    assert_eq!(sim["contact_settings"]["cone"], "elliptic");
    assert_eq!(f64_at(sim, "/contact_settings/impratio"), 100.0);
    assert_eq!(f64_at(sim, "/substeps"), 5.0);
}

#[test]
fn a_flat_g1_plan_tracks_with_small_errors_and_no_slip() {
    if !mujoco() {
        return;
    }
    let sim = simulate(&solution("flat"), "flat", &[]);
    assert_tracks(&sim);
    // On flat ground G1's feet carry the robot almost vertically.
    assert!(
        largest_friction_use(&sim) < 0.2,
        "{}",
        sim["figures"]["feet"]
    );
    // The contact options reach MuJoCo and sim.json; with four times softer contacts
    // (solref 20 ms, MuJoCo's default) the feet sink and move more.
    let soft = simulate(
        &solution("flat"),
        "flat-soft",
        &[
            "--cone",
            "pyramidal",
            "--impratio",
            "1",
            "--solref",
            "0.02,1",
            "--timestep",
            "0.00025",
        ],
    );
    let settings = &soft["contact_settings"];
    assert_eq!(settings["cone"], "pyramidal");
    assert_eq!(f64_at(settings, "/impratio"), 1.0);
    assert_eq!(f64_at(settings, "/solref/0"), 0.02);
    assert_eq!(f64_at(settings, "/timestep"), 0.00025);
    assert_eq!(f64_at(&soft, "/substeps"), 10.0);
    assert!(
        largest_slip(&soft) > largest_slip(&sim),
        "{} vs {}",
        largest_slip(&soft),
        largest_slip(&sim)
    );
    assert_eq!(sim["disturbance"]["point"], "j2s6s200_end_effector");
    assert_eq!(sim["terrain"].as_array().unwrap().len(), 4);
}

#[test]
fn a_ramp_g1_plan_tracks_with_small_errors_and_no_slip() {
    if !mujoco() {
        return;
    }
    let sim = simulate(&solution("ramp"), "ramp", &[]);
    assert_tracks(&sim);
    let normal_x = f64_at(&sim, "/terrain/0/normal/0");
    assert!((normal_x + 20f64.to_radians().sin()).abs() < 1e-12);
    // Standing still on 20 degrees, the feet's forces sum to the weight: tangential over
    // normal tan(20 deg) in sum, so at least that share of mu at one foot, and inside the
    // cone (the plan holds).
    let share = 20f64.to_radians().tan() / 0.7;
    let used = largest_friction_use(&sim);
    assert!(used > 0.95 * share && used < 1.0, "{used} against {share}");
}

#[test]
fn a_push_well_above_the_failure_force_fails_and_one_well_below_holds() {
    if !mujoco() {
        return;
    }
    let plan = solution("flat");
    let weak = simulate(&plan, "push-2", &["--push", "2@0.3-0.6:x"]);
    assert_eq!(
        weak["figures"]["passed"], true,
        "{}",
        weak["figures"]["reasons"]
    );
    let strong = simulate(&plan, "push-100", &["--push", "100@0.3-0.6:x"]);
    assert_eq!(strong["figures"]["passed"], false);
    assert!(!strong["figures"]["reasons"].as_array().unwrap().is_empty());
    assert!(
        largest_slip(&strong) > 0.01,
        "100 N moved no foot: {}",
        largest_slip(&strong)
    );
    assert!(
        f64_at(&strong, "/figures/point_deviation")
            > 2.0 * f64_at(&weak, "/figures/point_deviation")
    );
    assert_eq!(f64_at(&strong, "/disturbance/push/force_n"), 100.0);
}

#[test]
fn payload_and_low_friction_runs_report_their_figures() {
    if !mujoco() {
        return;
    }
    let plan = solution("flat");
    let calm = simulate(&plan, "calm", &[]);
    let loaded = simulate(&plan, "payload", &["--payload", "0.5"]);
    assert_eq!(f64_at(&loaded, "/disturbance/payload_kg"), 0.5);
    // 4.9 N down at the gripper sags it (0.9 cm under sim/pd.rs's arm gains).
    assert!(
        f64_at(&loaded, "/figures/point_deviation")
            > f64_at(&calm, "/figures/point_deviation") + 0.005
    );
    // Friction: the G1 stance's forces are nearly normal, so 0.2 still holds and no
    // friction at all lets the feet slide.
    let low = simulate(&plan, "mu-0.2", &["--friction", "0.2"]);
    assert!(
        low["terrain"]
            .as_array()
            .unwrap()
            .iter()
            .all(|t| t["mu"] == 0.2)
    );
    assert!(largest_slip(&low) < 0.002);
    let none = simulate(&plan, "mu-0", &["--friction", "0"]);
    assert!(
        largest_slip(&none) > 0.01,
        "frictionless feet held: {}",
        largest_slip(&none)
    );
    assert_eq!(none["figures"]["passed"], false);
}

#[test]
fn bad_arguments_and_another_models_solution_are_errors() {
    if !mujoco() {
        return;
    }
    let plan = solution("flat");
    let plan = plan.to_str().unwrap();
    for (args, needle) in [
        (vec!["--push", "50"], "expected N@T0-T1"),
        (vec!["--push", "50@0.5-0.2"], "T0 < T1"),
        (vec!["--push", "5@0-1:0,0,0"], "direction is zero"),
        (vec!["--rate", "300"], "whole number of physics steps"),
        (vec!["--oracle"], "robust plan"),
        (vec!["--friction=-1"], "non-negative"),
        (vec!["--cone", "conic"], "`elliptic` or `pyramidal`"),
        (vec!["--impratio", "0.5"], "at least 1"),
        (vec!["--solref", "0.005"], "TIME_CONSTANT,DAMPING_RATIO"),
        (vec!["--timestep", "0.0007"], "not a whole number"),
    ] {
        let dir = scratch("bad");
        let mut all = vec!["simulate", plan, "--out", dir.to_str().unwrap()];
        all.extend(args.iter().copied());
        let out = brace(&all);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && stderr.contains(needle),
            "{args:?}: {stderr}"
        );
        assert!(!dir.join("sim.json").exists());
    }
    // A recorded model path that does not exist from here asks for --model.
    let dir = scratch("no-model");
    let mut moved: Value = serde_json::from_str(&std::fs::read_to_string(plan).unwrap()).unwrap();
    moved["provenance"]["model"]["path"] = "no/such/model.brace".into();
    let moved_file = dir.join("solution.json");
    std::fs::write(&moved_file, moved.to_string()).unwrap();
    let out = brace(&["simulate", moved_file.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("give it with --model FILE"), "{stderr}");
    // The same model with one more line is another version: refused.
    let dir = scratch("other-model");
    let edited = dir.join("pick_and_place.brace");
    let text = std::fs::read_to_string(model_file()).unwrap();
    std::fs::write(&edited, format!("{text}\n# edited\n")).unwrap();
    // Its imports resolve from the std-lib built into the binary.
    let out = brace(&[
        "simulate",
        plan,
        "--model",
        edited.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("another version of the model"), "{stderr}");
}

#[test]
fn a_sweep_brackets_the_failure_force_of_each_direction() {
    if !mujoco() {
        return;
    }
    let plan = solution("flat");
    let dir = scratch("sweep");
    let out = brace(&[
        "simulate",
        plan.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
        "--sweep",
        "0.3-0.6",
        "--sweep-max",
        "64",
        "--sweep-resolution",
        "1",
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!("{stdout}");
    let sweep: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("sweep.json")).unwrap()).unwrap();
    let directions = sweep["directions"].as_array().unwrap();
    assert_eq!(directions.len(), 6);
    for d in directions {
        let (holds, fails) = (
            d["holds_n"].as_f64().unwrap(),
            d["fails_n"].as_f64().unwrap(),
        );
        assert!(holds < fails && fails - holds <= 1.0, "{d}");
    }
    // The bracket is what single runs give: the same pushes, the same verdicts.
    let x = &directions[0];
    assert_eq!(x["direction"], "x");
    for (key, passed) in [("holds_n", true), ("fails_n", false)] {
        let push = format!("{}@0.3-0.6:x", x[key].as_f64().unwrap());
        let run = simulate(&plan, &format!("sweep-{key}"), &["--push", &push]);
        assert_eq!(
            run["figures"]["passed"], passed,
            "{push}: {}",
            run["figures"]["reasons"]
        );
    }
}

#[test]
fn view_writes_the_page_with_the_planned_and_the_simulated_motion() {
    if !mujoco() {
        return;
    }
    let plan = solution("flat");
    let dir = scratch("view");
    let out = brace(&[
        "simulate",
        plan.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
        "--view",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let sim: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("sim.json")).unwrap()).unwrap();
    let page = dir.join("replay.html");
    let data = browser_common::page_data(&std::fs::read_to_string(&page).unwrap());
    let motions = data["motions"].as_array().unwrap();
    let names: Vec<&str> = motions
        .iter()
        .map(|m| m["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["planned", "simulated"]);
    let (planned, simulated) = (&motions[0], &motions[1]);
    // The simulated motion is the run at the control rate: 1.0 s plan + 0.5 s hold at
    // 400 Hz.
    let times = simulated["times"].as_array().unwrap();
    assert_eq!(times.len(), 601);
    assert!((times[600].as_f64().unwrap() - 1.5).abs() < 1e-9);
    assert!(simulated["suf"].is_null());
    // It starts where the plan starts (the run is set to the plan's first state).
    let pose = |m: &Value, k: usize| -> Vec<f64> {
        m["poses"][k]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let (p0, s0) = (pose(planned, 0), pose(simulated, 0));
    assert_eq!(p0.len(), s0.len());
    assert!(p0.iter().zip(&s0).all(|(a, b)| (a - b).abs() < 1e-5));
    // Its feet are the run's: each foot frame's largest distance from its start is the
    // slip sim.json reports.
    let frames = data["frames"].as_array().unwrap();
    for foot in sim["figures"]["feet"].as_array().unwrap() {
        let name = foot["frame"].as_str().unwrap();
        let f = frames.iter().position(|n| n == name).unwrap();
        let at = |k: usize| {
            let p = pose(simulated, k);
            [p[7 * f], p[7 * f + 1], p[7 * f + 2]]
        };
        let start = at(0);
        let moved = (0..times.len())
            .map(|k| {
                let p = at(k);
                (0..3)
                    .map(|i| (p[i] - start[i]).powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .fold(0.0, f64::max);
        let slip = foot["slip"].as_f64().unwrap();
        assert!(
            (moved - slip).abs() < 1e-5,
            "{name}: {moved} against {slip}"
        );
    }
    // Its forces are MuJoCo's on the feet, world axes: while the robot holds its final
    // point, the vertical forces carry its weight.
    let model = brace_dsl::load_file_with(
        &model_file(),
        &brace_dsl::Options::default().set("objective", "G1"),
    )
    .unwrap()
    .model;
    let robot = model.robots[0].source.load(model.robots[0].base).unwrap();
    let weight = robot.total_mass() * robot.gravity[2].abs();
    let hold: Vec<f64> = (0..times.len())
        .filter(|&k| times[k].as_f64().unwrap() > 1.25)
        .map(|k| {
            simulated["forces"][k]
                .as_array()
                .unwrap()
                .iter()
                .map(|f| f[2].as_f64().unwrap())
                .sum()
        })
        .collect();
    let mean = hold.iter().sum::<f64>() / hold.len() as f64;
    assert!(
        (mean - weight).abs() < 0.02 * weight,
        "feet carry {mean} N, the weight is {weight} N"
    );
    assert_eq!(
        simulated["forces"][0].as_array().unwrap().len(),
        data["contacts"].as_array().unwrap().len()
    );

    // The page draws both motions without an error.
    let Some(browser) = browser_common::chromium() else {
        return;
    };
    let url = format!("file://{}", page.canonicalize().unwrap().display());
    let profile = dir.join("profile");
    for fragment in ["t=1.2", "motion=simulated&t=end"] {
        let dom = browser_common::headless(
            &browser,
            &profile,
            &format!("{url}#{fragment}"),
            "--dump-dom",
        );
        assert_eq!(
            browser_common::status(&dom),
            ("ready".to_string(), String::new()),
            "#{fragment}"
        );
    }
    let dom = browser_common::headless(
        &browser,
        &profile,
        &format!("{url}#motion=sim"),
        "--dump-dom",
    );
    assert_eq!(
        browser_common::status(&dom).0,
        "error",
        "a motion the page lacks"
    );
}
