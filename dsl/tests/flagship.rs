//! The flagship model, `std-lib/models/anymal_kinova/pick_and_place.brace`, against the
//! reference values of its specification (SCENARIOS.md of the flagship study, copied in
//! part into the model's comments): the SUF of the constant initial guess, the cases of
//! the one model text, and the paper's pipeline G1 then G3 on flat ground.
//! Release mode: `cargo test --release --workspace --test flagship`.

mod cli_common;
use cli_common::{brace, read_json, scratch, text};
use std::path::{Path, PathBuf};

use brace_dsl::suf::{self, Options};
use serde_json::Value;

fn model() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../std-lib/models/anymal_kinova/pick_and_place.brace")
}

/// `brace solve` of the flagship into `out`, quietly, with `extra` arguments.
fn solve(out: &Path, extra: &[&str]) -> std::process::Output {
    let (model, out) = (model(), out.to_str().unwrap().to_string());
    let mut args = vec!["solve", model.to_str().unwrap(), "--out", &out];
    args.extend(["--option", "print_level=0"]);
    args.extend(extra);
    brace(&args)
}

/// SCENARIOS.md section 8: the SUF of the constant guess (static balance, the least-norm
/// contact forces of a 6 x 6 solve) on flat ground, the same at every mesh point, for
/// three friction coefficients. Independent of any solver path.
#[test]
fn the_guess_has_the_reference_suf_for_three_frictions() {
    for (mu, reference) in [("0.7", 43.8429), ("0.5", 37.3544), ("1.0", 49.8126)] {
        let options = brace_dsl::Options::default().set("mu", mu);
        let compiled = brace_dsl::load_file_with(&model(), &options).unwrap();
        let m = &compiled.model;
        let t = brace_dsl::transcribe::transcribe(m).unwrap();
        let nominal = suf::nominal::from_guess(m, &t);
        let options = Options {
            lp: false,
            ..Default::default()
        };
        let report = suf::check(m, &nominal, &compiled.sources, &options).unwrap();
        assert_eq!(report.points.len(), 10);
        for p in &report.points {
            assert!(
                (p.suf_affine - reference).abs() < 1e-4,
                "mu = {mu}, k = {}: {} against {reference}",
                p.k,
                p.suf_affine
            );
        }
    }
}

/// Four scenarios times four objectives, each checked; G1 and G2 without the robust
/// block and its decisions (78 M - 30 variables of the specification plus the slopes of
/// the residual dynamics, 48 per interval), G3 and G3calm with rho and the gains, G3calm
/// with its second stage.
#[test]
fn every_case_of_the_model_checks() {
    let out = brace(&["check", model().to_str().unwrap()]);
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{stdout}{}", text(&out.stderr));
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 16, "{stdout}");
    for scenario in ["flat", "slabs", "ramp", "handstand"] {
        for objective in ["G1", "G2", "G3", "G3calm"] {
            let label = format!("[scenario={scenario}, objective={objective}]");
            let line = lines.iter().find(|l| l.starts_with(&label)).expect(&label);
            // The specification's 78 M - 30, the 48 slopes per interval, and for G3 rho,
            // K_tau (18 x 3) and K_lambda (12 x 3) per interval.
            let n = 10;
            let robust_case = objective.starts_with("G3");
            let robust = if robust_case { 1 + 54 + 36 } else { 0 };
            let expected = format!("NLP: {} variables", 78 * (n + 1) - 30 + (48 + robust) * n);
            assert!(line.contains(&expected), "{line}");
            assert_eq!(line.contains("robust block"), robust_case, "{line}");
            assert_eq!(
                line.contains("then a second objective"),
                objective == "G3calm"
            );
        }
    }
    // --set picks one scenario: four cases remain.
    let out = brace(&["check", model().to_str().unwrap(), "--set", "scenario=ramp"]);
    assert_eq!(text(&out.stdout).lines().count(), 4);
}

/// G1 from the guess crawls: the filter cuts every full step to about 1/64 (the
/// constraints' curvature makes each raise the violation first). The watchdog
/// (solver-backends/src/ipm/watchdog.rs, off by default, on here with Ipopt's trigger)
/// ends the crawl with unchecked full steps: measured 46 iterations against 59 without it,
/// both optimal.
#[test]
fn the_watchdog_shortens_g1s_crawl() {
    let iterations = |trigger: &str| {
        let dir = scratch(&format!("flagship-watchdog-{trigger}"));
        let trigger = format!("watchdog_shortened_iter_trigger={trigger}");
        let out = solve(&dir, &["--set", "objective=G1", "--option", &trigger]);
        assert!(out.status.success(), "{}", text(&out.stderr));
        let solution = read_json(&dir.join("solution.json"));
        assert_eq!(solution["status"], "optimal");
        solution["iterations"].as_u64().unwrap()
    };
    let (with, without) = (iterations("10"), iterations("0"));
    assert!(
        with + 5 < without,
        "{with} iterations with the watchdog, {without} without"
    );
}

/// A gripper target 2 m ahead, out of the arm's reach from any stance on the four feet:
/// G1 has no feasible point. ipm's restoration must end at a stationary point of the l1
/// violation and say so (before the restoration stepped its slack pairs it ran to 3,000
/// iterations), at the violation Ipopt reaches on the same NLP (0.191, `--solver ipopt`,
/// 1,254 iterations, measured 2026-12-25), and the report must name the start position.
#[test]
fn a_gripper_target_out_of_reach_is_locally_infeasible_and_named() {
    let dir = scratch("flagship-out-of-reach");
    let out = solve(
        &dir,
        &[
            "--set",
            "objective=G1",
            "--set",
            "gripper_start=[2.0,0.15,0.7]",
        ],
    );
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(5), "{stderr}");
    let solution = read_json(&dir.join("solution.json"));
    assert_eq!(solution["status"], "locally_infeasible", "{stderr}");
    let iterations = solution["iterations"].as_u64().unwrap();
    assert!(iterations <= 2500, "{iterations} iterations");
    let violation = solution["constraint_violation"].as_f64().unwrap();
    assert!((violation - 0.191).abs() < 0.01, "violation {violation}");
    let worst = &solution["violations"][0];
    assert!(
        worst["source"]
            .as_str()
            .unwrap_or("")
            .contains("== gripper_start")
            && worst["where"] == "mesh point 0, row 1 of 3",
        "{worst}"
    );
}

/// The paper's pipeline by default: G1 from the guess, then G3 from G1's solution with
/// rho at 0.9 x its SUF. On flat ground at M = 11 G3 reaches the ceiling that joint 5's
/// torque limit sets at every mesh point: rho_k <= (20 - |tau_k, joint 5|) / 0.26375 <=
/// 75.8294 N (the lever from joint 5's axis to the gripper is 0.26375 m in any posture).
#[test]
fn g1_then_g3_reaches_the_joint_5_ceiling_on_flat_ground() {
    let dir = scratch("flagship");
    let out = solve(&dir, &[]);
    let stderr = text(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let g1 = read_json(&dir.join("stages/scenario=flat_objective=G1/solution.json"));
    assert_eq!(g1["status"], "optimal");
    assert_eq!(g1["parameters"]["objective"], "G1");
    // The stage records the `--set` values it was solved with, so that it can be
    // re-read (view, simulate) as the case it is.
    assert_eq!(
        g1["provenance"]["set"]["objective"], "G1",
        "{}",
        g1["provenance"]
    );
    assert!(stderr.contains("`rho` starts at 0.9 x the SUF"), "{stderr}");
    let g3 = read_json(&dir.join("solution.json"));
    assert_eq!(g3["status"], "optimal");
    assert_eq!(g3["parameters"]["objective"], "G3");
    let rho: Vec<f64> = g3["controls"]["rho"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let tau = g3["controls"]["tau"].as_array().unwrap();
    assert_eq!(rho.len(), 10);
    for (k, r) in rho.iter().enumerate() {
        let joint5 = tau[k][16].as_f64().unwrap();
        let ceiling = (20.0 - joint5.abs()) / 0.26375;
        assert!(*r <= ceiling + 1e-3, "k = {k}: rho {r} above {ceiling}");
        assert!(*r > 75.8, "k = {k}: rho {r} short of the 75.83 N ceiling");
    }
    satisfies_its_constraints_in_plain_rigid_body_code(&g1);
    satisfies_its_constraints_in_plain_rigid_body_code(&g3);
    // Output a person can read: columns and plots named after the robot's joints, the
    // plots grouped per limb.
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    for column in [
        "q.base_mrp_z",
        "q.LF_HAA",
        "v.base_wx",
        "tau.j2s6s200_joint_5",
        "rho",
    ] {
        assert!(
            header.split(',').any(|c| c == column),
            "{column} in {header}"
        );
    }
    let states = std::fs::read_to_string(dir.join("states.svg")).unwrap();
    for panel in [
        "q: base position",
        "q: LF",
        "q: j2s6s200",
        "v: base angular velocity (base)",
    ] {
        assert!(states.contains(panel), "{panel}");
    }
    let controls = std::fs::read_to_string(dir.join("controls.svg")).unwrap();
    assert!(
        controls.contains("not drawn (matrices"),
        "the gains are listed"
    );
    // The independent check: the radius is no larger than the exact affine SUF.
    let out = brace(&[
        "suf",
        model().to_str().unwrap(),
        "--solution",
        dir.join("solution.json").to_str().unwrap(),
        "--directions",
        "50",
        "--json",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
}

/// The handstand at M = 11: G3's optimum is a face once rho sits at its ceiling, and the
/// monotone barrier problems at mu = 0.1 and below are solved by no Newton iteration in
/// sight (measured: 1500 iterations at mu = 0.1, sum rho 614.18). With `mu_stall_iter=30`
/// a barrier problem whose error has stopped falling counts as solved, and G3 reaches
/// joint 5's ceiling at every interval (measured: 132 iterations).
#[test]
fn mu_stall_iter_lets_g3_reach_the_ceiling_on_the_handstand() {
    let dir = scratch("flagship-handstand-stall");
    let out = solve(
        &dir,
        &[
            "--set",
            "scenario=handstand",
            "--option",
            "max_iter=600",
            "--option",
            "mu_stall_iter=30",
        ],
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let g3 = read_json(&dir.join("solution.json"));
    assert_eq!(g3["status"], "optimal");
    assert_eq!(g3["parameters"]["objective"], "G3");
    let rho = g3["controls"]["rho"].as_array().unwrap();
    assert_eq!(rho.len(), 10);
    for (k, r) in rho.iter().enumerate() {
        let r = r.as_f64().unwrap();
        assert!(r > 75.8, "k = {k}: rho {r} short of the 75.83 N ceiling");
    }
    let violation = g3["constraint_violation"].as_f64().unwrap();
    assert!(violation < 1e-6, "constraint violation {violation}");
}

/// A second start (`brace solve --also-from`, docs/solve.md): the 40 degree ramp at
/// M = 11, solved by the chain (G1, then G3 from it) and also from the G3 trajectory of
/// the 30 degree ramp (`tests/data/anymal_kinova/ramp30_M11_G3_trajectory.json`, its
/// radius and gains afresh from that trajectory's SUF on this ramp). The better is kept,
/// so it is never below the chain's; from the neighbouring incline's optimum it reaches
/// joint 5's ceiling at every interval. Measured: the chain ends at a local optimum,
/// sum rho 744.20 (rho 64.83 and 72.74 N at k = 0, 1, where the nominal motion spends
/// 2.9 and 0.8 N m of joint 5's 20), in 102 iterations; the second start at 758.29 (75.83 N
/// throughout) in 15.
#[test]
fn a_second_start_from_the_30_degree_ramp_reaches_the_ceiling_on_the_40_degree_ramp() {
    let dir = scratch("flagship-ramp");
    let start = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/data/anymal_kinova/ramp30_M11_G3_trajectory.json");
    let ramp = ["--set", "scenario=ramp", "--set", "incline_deg=40"];
    let out = solve(
        &dir,
        &[&ramp[..], &["--also-from", start.to_str().unwrap()]].concat(),
    );
    let stderr = text(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let kept = read_json(&dir.join("solution.json"));
    let chain = read_json(&dir.join("stages/start=chain/solution.json"));
    let second = read_json(&dir.join("stages/start=also_from/solution.json"));
    let objective = |v: &Value| v["objective"].as_f64().unwrap();
    assert!(objective(&kept) >= objective(&chain), "{stderr}");
    assert!(objective(&kept) >= objective(&second), "{stderr}");
    assert_eq!(second["status"], "optimal");
    let tau = kept["controls"]["tau"].as_array().unwrap();
    let rho = kept["controls"]["rho"].as_array().unwrap();
    assert_eq!(rho.len(), 10);
    for (k, r) in rho.iter().enumerate() {
        let r = r.as_f64().unwrap();
        let ceiling = (20.0 - tau[k][16].as_f64().unwrap().abs()) / 0.26375;
        assert!(r <= ceiling + 1e-3, "k = {k}: rho {r} above {ceiling}");
        assert!(r > 75.8, "k = {k}: rho {r} short of the 75.83 N ceiling");
    }
    // The independent check on this ramp: the radius is no larger than the affine SUF.
    let (model, solution) = (model(), dir.join("solution.json"));
    let suf = [
        "suf",
        model.to_str().unwrap(),
        "--solution",
        solution.to_str().unwrap(),
    ];
    let out = brace(&[&suf[..], &ramp, &["--directions", "20"]].concat());
    assert!(out.status.success(), "{}", text(&out.stderr));
    // The radius starts from the SUF at this mesh's points: another mesh's trajectory is
    // refused before any solve, with the way to bring it onto this one.
    let out = solve(
        &dir,
        &[
            "--set",
            "intervals=20",
            "--also-from",
            start.to_str().unwrap(),
        ],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("brace resample"),
        "{}",
        text(&out.stderr)
    );
}

/// `brace reproduce --quick`: flat ground at M = 11, G1, G2 and G3 with both solvers; the
/// report, the results with the documented fields, and G3's SUF above G1's and G2's.
#[test]
fn reproduce_quick_writes_the_report_and_g3_is_the_most_robust() {
    let dir = scratch("reproduce");
    let out = brace(&["reproduce", "--quick", "--out", dir.to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let results = read_json(&dir.join("results.json"));
    let runs = results["runs"].as_array().unwrap();
    // G1, G2, G3 with each solver, and the calm G3 with ipm.
    assert_eq!(runs.len(), 7);
    let fields = [
        "scenario",
        "incline_deg",
        "objective",
        "mesh_points",
        "solver",
        "threads",
        "status",
        "total_time_s",
        "compile_time_s",
        "solve_time_s",
        "iterations",
        "suf_mean",
        "suf_min",
        "suf_max",
    ];
    for r in runs {
        for f in fields {
            assert!(!r[f].is_null(), "{f} in {r}");
        }
        assert_eq!(r["status"], "optimal", "{r}");
        assert_eq!(r["threads"], 1);
        assert_eq!(r["suf_check_failures"].as_array().unwrap().len(), 0, "{r}");
        assert_eq!(r["audit"]["passed"], true, "{r}");
    }
    for solver in ["ipm", "ipopt"] {
        let mean = |objective: &str| {
            runs.iter()
                .find(|r| r["solver"] == solver && r["objective"] == objective)
                .and_then(|r| r["suf_mean"].as_f64())
                .unwrap()
        };
        assert!(
            mean("G3") > mean("G1") && mean("G3") > mean("G2"),
            "{solver}"
        );
        // ipm reaches the ceiling; Ipopt from its own G1 a local optimum just below
        // (75.54 N: two points at 72.9 and 75.8 N).
        let floor = if solver == "ipm" { 75.8 } else { 75.0 };
        assert!(mean("G3") > floor, "{solver}: G3 near the ceiling");
    }
    // The calm G3 keeps sum(rho) within 1% of G3's optimum and moves less than G3.
    let ipm = |objective: &str| {
        runs.iter()
            .find(|r| r["solver"] == "ipm" && r["objective"] == objective)
            .unwrap()
    };
    let (g3, calm) = (ipm("G3"), ipm("G3calm"));
    let sum_rho = |r: &Value| r["suf_mean"].as_f64().unwrap() * 10.0;
    assert!(sum_rho(calm) >= 0.99 * sum_rho(g3) - 1e-6, "{calm}");
    assert!(
        calm["motion_vv"].as_f64().unwrap() < g3["motion_vv"].as_f64().unwrap(),
        "{calm} {g3}"
    );
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(
        report.contains("| flat | 0.0 | 11 | ipm | G3 | optimal |"),
        "{report}"
    );
    for figure in ["fig3", "conservatism", "motion", "fig7"] {
        assert!(
            dir.join(format!("{figure}_flat_0_M11.svg")).exists(),
            "{figure}"
        );
    }
    // Table III: every constraint family timed; the dynamics' and the SUF rows' Jacobians
    // cost more than their values, as in the paper.
    let families = results["evaluation_times"].as_array().unwrap();
    let family = |name: &str| {
        families
            .iter()
            .find(|f| f["family"] == name)
            .unwrap_or_else(|| panic!("{name} in {families:?}"))
    };
    for name in [
        "System Dynamics",
        "SUF Constraints",
        "Gripper Task",
        "Stationary Feet",
    ] {
        let f = family(name);
        assert_eq!(f["at"], "the G3 solution");
        let (value, jac) = (
            f["function_us_mean"].as_f64().unwrap(),
            f["jacobian_us_mean"].as_f64().unwrap(),
        );
        assert!(value > 0.0 && jac > 0.0, "{f}");
        if name == "System Dynamics" || name == "SUF Constraints" {
            assert!(jac > value, "{f}");
        }
    }
    assert!(report.contains("## Table III"), "{report}");
    // Fig. 7: the G3 plan resampled; finer sampling tracks the 400 Hz SUF more closely,
    // and every sampled SUF stays at most the ceiling.
    let rates = results["sampling"]["rates"].as_array().unwrap();
    let rmse = |hz: f64| {
        rates
            .iter()
            .find(|r| r["rate_hz"].as_f64() == Some(hz))
            .and_then(|r| r["rmse_n"].as_f64())
            .unwrap()
    };
    assert!(rmse(200.0) < rmse(10.0), "{rates:?}");
    assert!(rmse(100.0) < 2.0, "{rates:?}");
    for r in rates {
        assert!(
            r["suf_mean"].as_f64().unwrap() <= 20.0 / 0.26375 + 1e-3,
            "{r}"
        );
    }
    physics_study_of_the_quick_plans(&results["physics"], &report);
}

/// The plans in physics of `brace reproduce --quick` (MuJoCo is installed by the test
/// command): every flat plan of ipm simulated; where the plan holds unpushed, a bisected
/// failure force per direction; on each robust plan a push of 0.9 x its smallest SUF in
/// all six directions, under which the oracle recourse (tau += K f) moves the feet less
/// than the plain controller.
fn physics_study_of_the_quick_plans(physics: &Value, report: &str) {
    assert!(
        report.contains("## The plans in physics (MuJoCo)"),
        "{report}"
    );
    let plans = physics["plans"]
        .as_array()
        .unwrap_or_else(|| panic!("{physics}"));
    let plan = |objective: &str| {
        plans
            .iter()
            .find(|p| p["objective"] == objective)
            .unwrap_or_else(|| panic!("{objective} in {physics}"))
    };
    for objective in ["G1", "G2", "G3", "G3calm"] {
        let p = plan(objective);
        assert_eq!(p["mesh_points"], 11, "{p}");
        assert!(p["error"].is_null(), "{p}");
        let u = &p["unpushed"];
        assert!(u["position_rms"].as_f64().unwrap() < u["position_max"].as_f64().unwrap());
        // A plan that holds unpushed has its sweeps, one that fails has none.
        assert_eq!(
            u["passed"].as_bool().unwrap(),
            !p["sweep_plain"].is_null(),
            "{p}"
        );
        if let Some(sweep) = p["sweep_plain"].as_array() {
            assert_eq!(sweep.len(), 6, "{p}");
            for d in sweep {
                let (holds, fails) = (d["holds_n"].as_f64().unwrap(), d["fails_n"].as_f64());
                if let Some(fails) = fails {
                    assert!(fails > holds && fails - holds <= 0.5 + 1e-9, "{d}");
                }
            }
        }
        let robust = objective.starts_with("G3");
        assert_eq!(robust, !p["suf_test"].is_null(), "{p}");
        // The model's friction pyramid is inscribed in the cone: no plan leaves the cone.
        let used = p["plan_friction_use_max"].as_f64().unwrap();
        assert!((0.0..=1.0 + 1e-6).contains(&used), "{p}");
    }
    // G1, the nominal plan, tracks its joints to a few milliradians and keeps its feet.
    let g1 = &plan("G1")["unpushed"];
    assert_eq!(g1["passed"], true, "{g1}");
    assert!(g1["position_rms"].as_f64().unwrap() < 0.01, "{g1}");
    let calm = plan("G3calm");
    let test = &calm["suf_test"];
    let suf = calm["plan_suf_min"].as_f64().unwrap();
    assert!(
        (test["force_n"].as_f64().unwrap() - 0.9 * suf).abs() < 1e-9,
        "{test}"
    );
    // The calm plan's hind feet slip unpushed: each reason names when its force reached
    // the cone, and the report gives the plan's friction use there.
    for slide in calm["unpushed"]["sliding"].as_array().unwrap() {
        let from = slide["from_s"].as_f64().unwrap();
        assert!(from > 0.0 && from <= 1.5, "{slide}");
    }
    let directions = test["directions"].as_array().unwrap();
    assert_eq!(directions.len(), 6);
    for d in directions {
        let feet = |c: &str| d[c]["feet_moved_max"].as_f64().unwrap();
        assert!(feet("oracle") < feet("plain"), "{d}");
    }
}

fn series(solution: &Value, section: &str, name: &str) -> Vec<Vec<f64>> {
    solution[section][name]
        .as_array()
        .unwrap()
        .iter()
        .map(|row| {
            row.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect()
}

/// A flat-ground solution re-evaluated with brace's rigid-body algorithms in plain f64
/// (not the traced graph and its tapes): stationary feet, friction pyramids, joint limits,
/// the configuration defect, eq. 2's residual in inverse-dynamics form and the gripper's
/// targets (the model's defaults), each to the solver's tolerance.
fn satisfies_its_constraints_in_plain_rigid_body_code(solution: &Value) {
    use brace_dsl::robot::{
        BaseKind, Model, frame_jacobian_mrp, frame_position, frame_rotation, rnea_mrp,
    };
    let urdf = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../std-lib/robots/anymal_kinova/anymal_kinova.urdf");
    let robot = Model::from_urdf_file(&urdf, BaseKind::FloatingMrp).unwrap();
    let limits = brace_dsl::robot::summarize_urdf(&urdf, BaseKind::FloatingMrp).unwrap();
    let (q, v) = (
        series(solution, "states", "q"),
        series(solution, "states", "v"),
    );
    let (tau, lambda) = (
        series(solution, "controls", "tau"),
        series(solution, "controls", "lambda"),
    );
    let n = tau.len();
    let h = 1.0 / n as f64;
    let feet = ["LF_FOOT", "LH_FOOT", "RF_FOOT", "RH_FOOT"];
    let (xf, yf) = (0.369915, 0.198573);
    let points = [[xf, yf], [-xf, yf], [xf, -yf], [-xf, -yf]];
    let c = 0.7 / 2f64.sqrt();
    let tol = 1e-6;
    let mut worst_dynamics: f64 = 0.0;
    for k in 0..=n {
        let config = robot.configuration(&q[k]);
        for (i, foot) in feet.iter().enumerate() {
            let p = frame_position(&robot, &config, robot.frame_index(foot).unwrap()).0;
            let target = [points[i][0], points[i][1], 0.0];
            for a in 0..3 {
                assert!((p[a] - target[a]).abs() < tol, "k = {k}, {foot}: {p:?}");
            }
        }
        for j in 0..18 {
            let (lo, hi) = (limits.position_lower[j], limits.position_upper[j]);
            assert!(
                q[k][6 + j] >= lo - tol && q[k][6 + j] <= hi + tol,
                "k = {k}, joint {j}"
            );
            assert!(
                v[k][6 + j].abs() <= limits.velocity_limit[j] + tol,
                "k = {k}, rate {j}"
            );
        }
        if k == n {
            break;
        }
        // All 18 joints, by index: a shorter `tau[k]` must fail.
        #[allow(clippy::needless_range_loop)]
        for j in 0..18 {
            assert!(
                tau[k][j].abs() <= limits.effort_limit[j] + tol,
                "k = {k}, torque {j}"
            );
        }
        for i in 0..4 {
            let f = &lambda[k][3 * i..3 * i + 3];
            assert!(
                f[0].abs() <= c * f[2] + tol && f[1].abs() <= c * f[2] + tol,
                "k = {k}, cone {i}: {f:?}"
            );
        }
        // q_{k+1} = q_k + h qdot(q_k, v_k).
        let qdot = robot.qdot(&q[k], &v[k]);
        for e in 0..24 {
            let defect = q[k + 1][e] - q[k][e] - h * qdot[e];
            assert!(
                defect.abs() < tol,
                "k = {k}, configuration defect {e}: {defect}"
            );
        }
        // ID(q_k, v_k, (v_{k+1} - v_k) / h) = [0; tau_k] + sum_i J_i(q_k)' lambda_i.
        let a: Vec<f64> = (0..24).map(|e| (v[k + 1][e] - v[k][e]) / h).collect();
        let mut residual = rnea_mrp(&robot, &q[k], &v[k], &a);
        for j in 0..18 {
            residual[6 + j] -= tau[k][j];
        }
        for (i, foot) in feet.iter().enumerate() {
            let jac = frame_jacobian_mrp(&robot, &q[k], robot.frame_index(foot).unwrap());
            for (col, r) in residual.iter_mut().enumerate() {
                *r -= (0..3)
                    .map(|row| jac[row][col] * lambda[k][3 * i + row])
                    .sum::<f64>();
            }
        }
        worst_dynamics = residual.iter().fold(worst_dynamics, |m, r| m.max(r.abs()));
    }
    assert!(worst_dynamics < 1e-5, "eq. 2 residual {worst_dynamics:e}");
    let gripper = robot.frame_index("j2s6s200_end_effector").unwrap();
    for (k, target) in [(0, [0.80, 0.15, 0.70]), (n, [0.80, -0.15, 0.70])] {
        let config = robot.configuration(&q[k]);
        let p = frame_position(&robot, &config, gripper).0;
        let r = frame_rotation(&robot, &config, gripper).0;
        for a in 0..3 {
            assert!((p[a] - target[a]).abs() < tol, "gripper at k = {k}: {p:?}");
        }
        assert!(
            r[0][2].abs() < tol && r[1][2].abs() < tol,
            "gripper upright at k = {k}"
        );
    }
}
