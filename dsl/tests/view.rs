//! `brace view`: the replay page of a flagship solution, its data against the solution
//! and the model's constraints, and the page itself opened in headless Chromium from a
//! file URL with the network blocked (screenshots at two times: not blank, the robot
//! moved; no error logged). Without Debian's `chromium` the browser part is skipped,
//! unless `BRACE_REQUIRE_BACKENDS=1` (scripts/test.sh), which makes it a failure.
//! Release mode: `cargo test --release --workspace --test view`.

mod cli_common;
use cli_common::{brace, read_json, scratch, text};
use std::path::{Path, PathBuf};

use serde_json::Value;

mod browser_common;
use browser_common::{chromium, headless, page_data, status};

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)
}

/// Solves the flagship (flat ground, M = 11) with `objective`; the solution's path.
fn flagship(dir: &Path, objective: &str) -> PathBuf {
    let model = repo("std-lib/models/anymal_kinova/pick_and_place.brace");
    let out = dir.join(objective);
    let set = format!("objective={objective}");
    let run = brace(&[
        "solve",
        model.to_str().unwrap(),
        "--set",
        &set,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", text(&run.stderr));
    out.join("solution.json")
}

/// Frame `name`'s position at sample `k` of motion `m`.
fn position(data: &Value, m: usize, k: usize, name: &str) -> [f64; 3] {
    let frames = data["frames"].as_array().unwrap();
    let f = frames
        .iter()
        .position(|n| n == name)
        .unwrap_or_else(|| panic!("no frame {name}"));
    let p = &data["motions"][m]["poses"][k];
    [0, 1, 2].map(|i| p[7 * f + i].as_f64().unwrap())
}

fn close(a: [f64; 3], b: [f64; 3], tol: f64) -> bool {
    (0..3).all(|i| (a[i] - b[i]).abs() <= tol)
}

#[test]
fn the_flagship_page_holds_the_motion_the_model_requires() {
    let dir = scratch("data");
    let solution_path = flagship(&dir, "G3");
    let page_path = dir.join("replay.html");
    let run = brace(&[
        "view",
        solution_path.to_str().unwrap(),
        "--out",
        page_path.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", text(&run.stderr));
    let page = std::fs::read_to_string(&page_path).unwrap();
    let data = page_data(&page);
    let solution = read_json(&solution_path);
    assert_eq!(data["format"], "brace-replay");
    assert_eq!(data["motions"][0]["name"], "planned");
    let times = data["motions"][0]["times"].as_array().unwrap();
    assert_eq!(times.len(), 51, "1 s at 50 Hz, both ends");
    let last = times.len() - 1;

    // The gripper where the model's start and end constraints put it, and the feet where
    // the stationary-contact constraints hold them, from brace's kinematics of the plan.
    let ee = "j2s6s200_end_effector";
    assert!(close(position(&data, 0, 0, ee), [0.80, 0.15, 0.70], 1e-5));
    assert!(close(
        position(&data, 0, last, ee),
        [0.80, -0.15, 0.70],
        1e-5
    ));
    let (xf, yf) = (0.369915, 0.198573);
    let feet = [
        ("LF_FOOT", xf, yf),
        ("LH_FOOT", -xf, yf),
        ("RF_FOOT", xf, -yf),
        ("RH_FOOT", -xf, -yf),
    ];
    // At the mesh points (every fifth sample) to the rounding of the page (1e-6); between
    // them q is linear, which moves a foot (the page shows what the plan says, no more).
    for k in (0..=last).step_by(5) {
        for (name, x, y) in feet {
            assert!(
                close(position(&data, 0, k, name), [x, y, 0.0], 1e-5),
                "{name} at sample {k}"
            );
        }
    }
    let mut slip: f64 = 0.0;
    for k in 0..=last {
        for (name, x, y) in feet {
            let p = position(&data, 0, k, name);
            slip = slip.max(((p[0] - x).powi(2) + (p[1] - y).powi(2) + p[2].powi(2)).sqrt());
        }
    }
    // A figure, not a check: this plan moves fast between its 11 mesh points (docs/view.md).
    eprintln!(
        "largest foot offset between mesh points: {:.1} mm",
        1e3 * slip
    );
    // The gripper moves between the ends: the motion is not one pose repeated. (Where
    // it is at mid-time is the plan's choice: G3's optimum is not unique once rho is at
    // its ceiling, and an equally good plan was at y = 0.141 at the middle sample.)
    let y: Vec<f64> = (0..=last).map(|k| position(&data, 0, k, ee)[1]).collect();
    assert!(y.iter().any(|y| y.abs() < 0.1), "{y:?}");

    // The contacts, cones and targets found from the model's structure.
    let contacts = data["contacts"].as_array().unwrap();
    let names: Vec<&str> = contacts
        .iter()
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["LF_FOOT", "LH_FOOT", "RF_FOOT", "RH_FOOT"]);
    for (i, c) in contacts.iter().enumerate() {
        assert_eq!(c["force"], format!("lambda[{}..{}]", 3 * i, 3 * i + 3));
        assert_eq!(c["normal"], serde_json::json!([0.0, 0.0, 1.0]));
        assert_eq!(c["mu"], 0.7);
    }
    assert_eq!(data["disturbance"]["name"], ee);
    assert_eq!(data["disturbance"]["radius"], "rho");
    let targets: Vec<(&str, f64)> = data["targets"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| (t["name"].as_str().unwrap(), t["time"].as_f64().unwrap()))
        .collect();
    assert_eq!(targets, [(ee, 0.0), (ee, 1.0)]);

    // Forces and SUF: interval k's values, held over it (sample 12 at t = 0.24 s is in
    // interval 2).
    let lambda = &solution["controls"]["lambda"];
    let rho = &solution["controls"]["rho"];
    for (k, interval) in [(0, 0), (12, 2), (last, 9)] {
        let forces = &data["motions"][0]["forces"][k];
        for i in 0..12 {
            let planned = lambda[interval][i].as_f64().unwrap();
            let drawn = forces[i / 3][i % 3].as_f64().unwrap();
            assert!((planned - drawn).abs() <= 1e-6, "sample {k}, lambda[{i}]");
        }
        let suf = data["motions"][0]["suf"][k].as_f64().unwrap();
        assert!((suf - rho[interval].as_f64().unwrap()).abs() <= 1e-6);
        assert!(suf > 10.0, "the G3 plan has a SUF: {suf}");
    }
    // The URDF's primitive shapes are drawn: 44 collision primitives on its links.
    let shapes: usize = data["shapes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_array().unwrap().len())
        .sum();
    assert!(shapes >= 40, "{shapes} shapes");
    std::fs::remove_dir_all(&dir).unwrap();
}

struct Image {
    width: usize,
    height: usize,
    rgb: Vec<[u8; 3]>,
}

fn decode(path: &Path) -> Image {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    let channels = info.color_type.samples();
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    let rgb = buf[..info.buffer_size()]
        .chunks(channels)
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    Image {
        width: info.width as usize,
        height: info.height as usize,
        rgb,
    }
}

fn distance(a: [u8; 3], b: [u8; 3]) -> u32 {
    (0..3).map(|i| a[i].abs_diff(b[i]) as u32).sum()
}

#[test]
fn the_page_opens_from_a_file_url_and_the_robot_moves() {
    let Some(browser) = chromium() else { return };
    let dir = scratch("browser");
    let solution = flagship(&dir, "G3");
    let page = dir.join("replay.html");
    let start = std::time::Instant::now();
    let run = brace(&[
        "view",
        solution.to_str().unwrap(),
        "--out",
        page.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", text(&run.stderr));
    eprintln!(
        "brace view: {:.3} s, {} bytes",
        start.elapsed().as_secs_f64(),
        std::fs::metadata(&page).unwrap().len()
    );
    let url = format!("file://{}", page.canonicalize().unwrap().display());
    let profile = dir.join("profile");

    // The page reports its own errors: a bad fragment must show as one, so that the
    // checks below could fail.
    let (bad, errors) = status(&headless(
        &browser,
        &profile,
        &format!("{url}#t=soon"),
        "--dump-dom",
    ));
    assert_eq!(bad, "error", "a bad #t is reported");
    assert!(errors.contains("#t=soon"), "{errors}");

    let mut images = Vec::new();
    for t in ["0", "end"] {
        let at = format!("{url}#t={t}&hud=0");
        let (state, errors) = status(&headless(&browser, &profile, &at, "--dump-dom"));
        assert_eq!((state.as_str(), errors.as_str()), ("ready", ""), "#t={t}");
        let shot = dir.join(format!("t_{t}.png"));
        let started = std::time::Instant::now();
        headless(
            &browser,
            &profile,
            &at,
            &format!("--screenshot={}", shot.display()),
        );
        eprintln!(
            "screenshot #t={t}: {:.1} s",
            started.elapsed().as_secs_f64()
        );
        images.push(decode(&shot));
    }
    let (a, b) = (&images[0], &images[1]);
    assert_eq!((a.width, a.height), (1000, 700));
    assert_eq!((b.width, b.height), (1000, 700));
    // Not blank: the background is the most common colour; the robot, grid, cones and
    // arrows cover a good part of the picture in many colours.
    let background = {
        let mut counts = std::collections::HashMap::new();
        for p in &a.rgb {
            *counts.entry(*p).or_insert(0usize) += 1;
        }
        *counts.iter().max_by_key(|(_, n)| **n).unwrap().0
    };
    for (image, t) in [(a, "0"), (b, "end")] {
        let drawn = image
            .rgb
            .iter()
            .filter(|p| distance(**p, background) > 60)
            .count();
        let colours: std::collections::HashSet<[u8; 3]> = image.rgb.iter().copied().collect();
        let share = drawn as f64 / image.rgb.len() as f64;
        eprintln!(
            "#t={t}: {:.1} % drawn, {} colours",
            100.0 * share,
            colours.len()
        );
        assert!(
            share > 0.03,
            "#t={t}: only {:.2} % of the pixels are drawn",
            100.0 * share
        );
        assert!(colours.len() > 200, "#t={t}: {} colours", colours.len());
    }
    // The robot moved: the camera is the same (set from the whole motion), so the pixels
    // that changed are the robot's, its forces' and its SUF's; a part of the picture,
    // not all of it.
    let changed = a
        .rgb
        .iter()
        .zip(&b.rgb)
        .filter(|(p, q)| distance(**p, **q) > 60)
        .count();
    let share = changed as f64 / a.rgb.len() as f64;
    eprintln!(
        "changed between #t=0 and #t=end: {:.2} % of the pixels",
        100.0 * share
    );
    assert!(
        share > 0.005 && share < 0.5,
        "{:.3} % changed",
        100.0 * share
    );

    // Two motions on one page (G3 and G1 of the scenario): both drawn, no error; a
    // motion the page does not have is one.
    let g1 = flagship(&dir, "G1");
    let both = dir.join("both.html");
    let run = brace(&[
        "view",
        solution.to_str().unwrap(),
        "--compare",
        g1.to_str().unwrap(),
        "--out",
        both.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", text(&run.stderr));
    let data = page_data(&std::fs::read_to_string(&both).unwrap());
    let names: Vec<&str> = data["motions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        ["scenario=flat, objective=G3", "scenario=flat, objective=G1"]
    );
    assert!(data["motions"][1]["suf"].is_null() && data["motions"][1]["forces"].is_array());
    let both_url = format!("file://{}", both.canonicalize().unwrap().display());
    let dom = headless(
        &browser,
        &profile,
        &format!("{both_url}#t=0.5"),
        "--dump-dom",
    );
    assert_eq!(status(&dom), ("ready".to_string(), String::new()));
    let one = format!("{both_url}#motion=scenario%3Dflat%2C%20objective%3DG1");
    assert_eq!(
        status(&headless(&browser, &profile, &one, "--dump-dom")).0,
        "ready"
    );
    let (state, errors) = status(&headless(
        &browser,
        &profile,
        &format!("{both_url}#motion=G2"),
        "--dump-dom",
    ));
    assert_eq!(state, "error");
    assert!(errors.contains("no motion of that name"), "{errors}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_solution_without_a_robot_is_refused_and_nothing_is_written() {
    let dir = scratch("norobot");
    let out = dir.join("cart_pole");
    let model = repo("examples/cart_pole.brace");
    let run = brace(&[
        "solve",
        model.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", text(&run.stderr));
    let page = dir.join("replay.html");
    let solution = out.join("solution.json");
    let run = brace(&[
        "view",
        solution.to_str().unwrap(),
        "--out",
        page.to_str().unwrap(),
    ]);
    assert_eq!(run.status.code(), Some(1), "{}", text(&run.stderr));
    let err = text(&run.stderr);
    assert!(err.contains("declares no robot"), "{err}");
    assert!(!page.exists() && !dir.join(".replay.html.brace-tmp").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_model_comes_from_the_provenance_or_from_model_and_a_changed_one_is_refused() {
    let dir = scratch("provenance");
    let solution_path = flagship(&dir, "G1");
    let mut solution = read_json(&solution_path);
    let page = dir.join("replay.html");
    let model = repo("std-lib/models/anymal_kinova/pick_and_place.brace");
    let edited = dir.join("edited.json");
    let view = |extra: &[&str]| {
        let mut args = vec![
            "view",
            edited.to_str().unwrap(),
            "--out",
            page.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        brace(&args)
    };

    // Another version of the model file: an error, unless --model says to go on.
    solution["provenance"]["model"]["hash"] = "fnv1a64:0000000000000000".into();
    std::fs::write(&edited, solution.to_string()).unwrap();
    let run = view(&[]);
    assert_eq!(run.status.code(), Some(2));
    assert!(
        text(&run.stderr).contains("another version of the model"),
        "{}",
        text(&run.stderr)
    );
    assert!(!page.exists());
    let run = view(&["--model", model.to_str().unwrap()]);
    assert!(run.status.success(), "{}", text(&run.stderr));
    assert!(text(&run.stderr).contains("warning: the solution came from another version"));
    assert!(page.exists());
    std::fs::remove_file(&page).unwrap();

    // No provenance (a solution of an older brace): --model is needed.
    solution.as_object_mut().unwrap().remove("provenance");
    std::fs::write(&edited, solution.to_string()).unwrap();
    let run = view(&[]);
    assert_eq!(run.status.code(), Some(2));
    assert!(
        text(&run.stderr).contains("--model FILE"),
        "{}",
        text(&run.stderr)
    );
    // The recorded --set values are gone too: with the model's default (G3) the solution
    // lacks rho and the gains, which is named.
    let run = view(&["--model", model.to_str().unwrap()]);
    assert_eq!(run.status.code(), Some(2));
    assert!(text(&run.stderr).contains("rho"), "{}", text(&run.stderr));
    let run = view(&["--model", model.to_str().unwrap(), "--set", "objective=G1"]);
    assert!(run.status.success(), "{}", text(&run.stderr));

    std::fs::remove_file(&page).unwrap();

    // Malformed solutions: an error naming what is wrong, exit 2, no page, no panic.
    let good = read_json(&solution_path);
    let shifted = |scale: f64, shift: f64| -> Value {
        let mut v = good.clone();
        for t in v["time"].as_array_mut().unwrap() {
            *t = (t.as_f64().unwrap() * scale + shift).into();
        }
        v
    };
    let mut numeric_set = good.clone();
    numeric_set["provenance"]["set"]["objective"] = 3.into();
    let mut no_lambda = good.clone();
    no_lambda["controls"]
        .as_object_mut()
        .unwrap()
        .remove("lambda");
    let cases: [(Value, &str); 5] = [
        (shifted(1.0, -1.0), "starts at -1"),
        (shifted(1e6, 0.0), "lower --rate"),
        (numeric_set, "`provenance.set.objective` is 3"),
        (no_lambda, "no values for control `lambda`"),
        (serde_json::json!([1, 2]), "not a JSON object"),
    ];
    for (bad, named) in &cases {
        std::fs::write(&edited, bad.to_string()).unwrap();
        let run = view(&[]);
        let err = text(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "{named}: {err}");
        assert!(err.contains(named), "expected `{named}` in: {err}");
        assert!(!page.exists(), "{named}: nothing written");
    }

    // Not JSON; a folder as --out; a bad rate.
    std::fs::write(&edited, "{ not json").unwrap();
    assert_eq!(view(&[]).status.code(), Some(2));
    let run = brace(&[
        "view",
        solution_path.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(run.status.code(), Some(2));
    assert!(text(&run.stderr).contains("is a folder"));
    let run = brace(&["view", solution_path.to_str().unwrap(), "--rate", "0"]);
    assert_eq!(run.status.code(), Some(2));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A hinge about y with a rod (a box and a cylinder), a ball at its tip (a sphere) and a
/// mesh that the page leaves out; the tip 1 m below the hinge at q = 0.
const PENDULUM: &str = r#"<robot name="pend">
  <link name="base"/>
  <joint name="hinge" type="revolute">
    <parent link="base"/><child link="rod"/>
    <origin xyz="0 0 1.5"/><axis xyz="0 1 0"/>
    <limit lower="-10" upper="10" effort="100" velocity="100"/>
  </joint>
  <link name="rod">
    <inertial><origin xyz="0 0 -1"/><mass value="1"/>
      <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.5"/><geometry><box size="0.04 0.04 1"/></geometry></visual>
    <visual><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.05" length="0.1"/></geometry></visual>
    <visual><geometry><mesh filename="package://pend/rod.stl"/></geometry></visual>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="rod"/><child link="tip"/><origin xyz="0 0 -1"/>
  </joint>
  <link name="tip">
    <collision><geometry><sphere radius="0.08"/></geometry></collision>
  </link>
</robot>
"#;

const SWING: &str = r#"robot pend = urdf("pend.urdf")

problem swing {
    horizon 4.0
    mesh 40
    integrator trapezoidal
    state q: vec[pend.nq] init linspace([0], [pi])
    state v: vec[pend.nv] in [-10, 10]
    control u: vec[pend.nu] in [-5, 5]
    dynamics {
        der(q) == v
        pend.mass_matrix(q) * der(v) + pend.bias(q, v) == pend.selection()' * u
    }
    at start: [q, v] == [0, 0]
    at end: [q, v] == [pi, 0]
    minimize integral(dot(u, u))
}
"#;

#[test]
fn a_fixed_base_robot_from_a_file_is_drawn_from_its_shapes_at_its_kinematics() {
    let dir = scratch("pendulum");
    std::fs::write(dir.join("pend.urdf"), PENDULUM).unwrap();
    let model = dir.join("swing.brace");
    std::fs::write(&model, SWING).unwrap();
    let out = dir.join("out");
    let run = brace(&[
        "solve",
        model.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", text(&run.stderr));
    let solution_path = out.join("solution.json");
    let run = brace(&["view", solution_path.to_str().unwrap(), "--rate", "20"]);
    assert!(run.status.success(), "{}", text(&run.stderr));
    let err = text(&run.stderr);
    assert!(
        err.contains("1 mesh shape(s) of the URDF left out"),
        "{err}"
    );
    assert!(
        err.contains("0 contacts") && err.contains("no robust disturbance"),
        "{err}"
    );
    let page = std::fs::read_to_string(out.join("replay.html")).unwrap();
    let data = page_data(&page);
    let frames: Vec<&str> = data["frames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap())
        .collect();
    assert_eq!(frames, ["base", "rod", "tip"]);
    let types = |f: usize| -> Vec<String> {
        data["shapes"][f]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["type"].as_str().unwrap().to_string())
            .collect()
    };
    assert_eq!(types(1), ["box", "cylinder"]);
    assert_eq!(types(2), ["sphere"]);
    assert_eq!(data["bones"], serde_json::json!([[0, 1]]));
    // The cylinder's origin rotates its axis (URDF z) onto y: a quarter turn about x.
    let q = &data["shapes"][1][1]["origin"]["q"];
    let half = std::f64::consts::FRAC_1_SQRT_2;
    assert!(
        (q[0].as_f64().unwrap() - half).abs() < 1e-6
            && (q[3].as_f64().unwrap() - half).abs() < 1e-6
    );

    // At 20 Hz every second sample is a mesh point (h = 0.1 s): the tip is where the
    // hinge angle puts it, (-sin q, 0, 1.5 - cos q), and the rod turns by q about y.
    let solution = read_json(&solution_path);
    let angles = solution["states"]["q"].as_array().unwrap();
    assert_eq!(data["motions"][0]["times"].as_array().unwrap().len(), 81);
    for (k, angle) in angles.iter().enumerate() {
        // A one-entry vector is written as a number.
        let theta = angle.as_f64().or(angle[0].as_f64()).unwrap();
        let tip = position(&data, 0, 2 * k, "tip");
        let expected = [-theta.sin(), 0.0, 1.5 - theta.cos()];
        assert!(
            close(tip, expected, 2e-6),
            "mesh point {k}: {tip:?} against {expected:?}"
        );
        let pose = &data["motions"][0]["poses"][2 * k];
        let (qy, qw) = (pose[7 + 4].as_f64().unwrap(), pose[7 + 6].as_f64().unwrap());
        let turned = 2.0 * qy.atan2(qw);
        let wrapped = (turned - theta + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        assert!(
            wrapped.abs() < 1e-5,
            "mesh point {k}: {turned} against {theta}"
        );
    }
    assert!(data["contacts"].as_array().unwrap().is_empty());
    assert!(data["disturbance"].is_null() && data["motions"][0]["suf"].is_null());
    std::fs::remove_dir_all(&dir).unwrap();
}
