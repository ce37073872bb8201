//! Loading errors, `robot_info_text` and `robot_eval_json` (what `brace robot info|eval`
//! print), checked against the golden file where numbers are involved.

use std::path::{Path, PathBuf};

use brace_dsl::robot::{
    BaseKind, Model, RobotError, UrdfSource, robot_eval_json, robot_info_text, summarize_urdf,
};
use serde_json::{Value, json};

const FLAGSHIP: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../std-lib/robots/anymal_kinova/anymal_kinova.urdf"
);
const GOLDEN: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../tests/data/anymal_kinova/golden_rbd.json"
);

fn load(text: &str) -> Result<Model, RobotError> {
    Model::from_urdf_str(text, BaseKind::Fixed, "test.urdf")
}

const LINK: &str = r#"<inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>"#;

fn joint(name: &str, kind: &str, parent: &str, child: &str) -> String {
    format!(
        r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#
    )
}

fn err(result: Result<Model, RobotError>) -> String {
    result.expect_err("expected an error").message
}

#[test]
fn loading_errors_are_clear() {
    let unreadable = Model::from_urdf_file(Path::new("/nonexistent/robot.urdf"), BaseKind::Fixed);
    assert!(err(unreadable).contains("cannot read robot file `/nonexistent/robot.urdf`"));

    assert!(err(load("<robot name=\"x\"><link name=")).contains("`test.urdf` is not a valid URDF"));

    let planar = format!(
        r#"<robot name="x"><link name="a">{LINK}</link><link name="b">{LINK}</link>{}</robot>"#,
        joint("slide", "planar", "a", "b")
    );
    let m = err(load(&planar));
    assert!(m.contains("joint `slide`") && m.contains("Planar"), "{m}");

    let two_roots = format!(
        r#"<robot name="x"><link name="a">{LINK}</link><link name="b">{LINK}</link><link name="c">{LINK}</link>{}</robot>"#,
        joint("j", "revolute", "a", "b")
    );
    let m = err(load(&two_roots));
    assert!(m.contains("2 root links (a, c)"), "{m}");

    let looped = format!(
        r#"<robot name="x"><link name="a">{LINK}</link><link name="b">{LINK}</link>{}{}</robot>"#,
        joint("j1", "revolute", "a", "b"),
        joint("j2", "revolute", "b", "a")
    );
    assert!(err(load(&looped)).contains("no root link"));

    // A joint whose parent is its child (the hostile input self_loop.urdf), and a loop
    // hanging beside a tree from the root: errors naming the joint and the link.
    let self_loop = format!(
        r#"<robot name="x"><link name="base">{LINK}</link><link name="l1">{LINK}</link>{}</robot>"#,
        joint("j1", "revolute", "base", "base")
    );
    assert!(err(load(&self_loop)).contains("joint `j1` has link `base` as both parent and child"));
    let detached_loop = format!(
        r#"<robot name="x"><link name="base">{LINK}</link><link name="a">{LINK}</link><link name="b">{LINK}</link>{}{}</robot>"#,
        joint("j1", "revolute", "a", "b"),
        joint("j2", "revolute", "b", "a")
    );
    let m = err(load(&detached_loop));
    assert!(
        m.contains("link `a` is not connected to the root link `base`"),
        "{m}"
    );

    let two_parents = format!(
        r#"<robot name="x"><link name="a">{LINK}</link><link name="b">{LINK}</link><link name="c">{LINK}</link>{}{}</robot>"#,
        joint("j1", "revolute", "a", "c"),
        joint("j2", "revolute", "b", "c")
    );
    assert!(err(load(&two_parents)).contains("link `c` is the child of more than one joint"));

    let dangling = format!(
        r#"<robot name="x"><link name="a">{LINK}</link>{}</robot>"#,
        joint("j", "revolute", "a", "ghost")
    );
    assert!(err(load(&dangling)).contains("joint `j` refers to link `ghost`"));

    let no_limit = format!(
        r#"<robot name="x"><link name="a">{LINK}</link><link name="b">{LINK}</link><joint name="elbow" type="revolute"><parent link="a"/><child link="b"/></joint></robot>"#
    );
    let m = err(load(&no_limit));
    assert!(
        m.contains("joint `elbow` is Revolute but has no <limit>"),
        "{m}"
    );
    let inverted = format!(
        r#"<robot name="x"><link name="a">{LINK}</link><link name="b">{LINK}</link><joint name="elbow" type="prismatic"><parent link="a"/><child link="b"/><limit lower="1" upper="-1" effort="1" velocity="1"/></joint></robot>"#
    );
    assert!(err(load(&inverted)).contains("lower limit 1 above its upper limit -1"));
    let spin = format!(
        r#"<robot name="x"><link name="a">{LINK}</link><link name="b">{LINK}</link><joint name="wheel" type="continuous"><parent link="a"/><child link="b"/></joint></robot>"#
    );
    let l = load(&spin).unwrap().bodies[1].limits.unwrap();
    assert_eq!(
        (l.lower, l.upper, l.effort, l.velocity),
        (
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::INFINITY,
            f64::INFINITY
        )
    );

    // A moving joint that carries no inertia makes M singular.
    let massless = format!(
        r#"<robot name="x"><link name="a">{LINK}</link><link name="b"/><link name="tip"/>{}{}</robot>"#,
        joint("hinge", "revolute", "a", "b"),
        joint("weld", "fixed", "b", "tip")
    );
    let m = err(load(&massless));
    assert!(
        m.contains("joint `hinge` moves link `b`") && m.contains("missing <inertial>"),
        "{m}"
    );
    // ...but a massless welded tip on a massive link is fine.
    let fine = format!(
        r#"<robot name="x"><link name="a">{LINK}</link><link name="b">{LINK}</link><link name="tip"/>{}{}</robot>"#,
        joint("hinge", "revolute", "a", "b"),
        joint("weld", "fixed", "b", "tip")
    );
    let model = load(&fine).unwrap();
    assert_eq!((model.nv(), model.frames.len()), (1, 3));
}

#[test]
fn summary_uses_the_model_order_and_limits() {
    let s = summarize_urdf(Path::new(FLAGSHIP), BaseKind::FloatingMrp).unwrap();
    assert_eq!((s.nq, s.nv, s.nu), (24, 24, 18));
    let golden: Value = serde_json::from_str(&std::fs::read_to_string(GOLDEN).unwrap()).unwrap();
    let names: Vec<String> = serde_json::from_value(golden["meta"]["joint_names"].clone()).unwrap();
    assert_eq!(s.joint_names, names);
    for (i, n) in names.iter().enumerate() {
        let lim = &golden["meta"]["joint_limits"][n];
        assert_eq!(
            s.position_lower[i],
            lim["lower"].as_f64().unwrap(),
            "{n} lower"
        );
        assert_eq!(
            s.position_upper[i],
            lim["upper"].as_f64().unwrap(),
            "{n} upper"
        );
        assert_eq!(
            s.velocity_limit[i],
            lim["velocity"].as_f64().unwrap(),
            "{n} velocity"
        );
        assert_eq!(
            s.effort_limit[i],
            lim["effort"].as_f64().unwrap(),
            "{n} effort"
        );
    }
    assert!(s.frame_names.iter().any(|f| f == "j2s6s200_end_effector"));
    assert!(s.frame_names.iter().any(|f| f == "LF_FOOT"));
}

#[test]
fn info_text_lists_joints_frames_and_mass() {
    let text = robot_info_text(&UrdfSource::File(FLAGSHIP.into()), BaseKind::FloatingMrp).unwrap();
    assert!(text.contains("nq = 24, nv = 24, nu = 18"), "{text}");
    assert!(text.contains("total mass: 35.693337462"), "{text}");
    // Joints appear in v order with their v index and limits.
    let lf = text.find("    6  LF_HAA").expect("LF_HAA at v index 6");
    let lh = text.find("    9  LH_HAA").expect("LH_HAA at v index 9");
    let rf = text.find("   12  RF_HAA").expect("RF_HAA at v index 12");
    assert!(lf < lh && lh < rf);
    assert!(text.contains("j2s6s200_joint_2") && text.contains("0.820304748437"));
    assert!(
        text.contains("LF_FOOT") && text.contains("on LF_SHANK"),
        "{text}"
    );
    assert!(text.contains("j2s6s200_end_effector") && text.contains("on j2s6s200_link_6"));
    assert!(
        text.contains("named postures") && text.contains("standing_with_arm_up"),
        "{text}"
    );
}

fn golden_state(k: usize) -> Value {
    let golden: Value = serde_json::from_str(&std::fs::read_to_string(GOLDEN).unwrap()).unwrap();
    golden["states"][k].clone()
}

#[test]
fn eval_json_matches_the_golden_outputs() {
    let state = golden_state(3);
    let mut input = json!({"q": state["q"], "v": state["v"], "a": state["a"]});
    input["frames"] = json!(["LF_FOOT", "j2s6s200_end_effector"]);
    let out = robot_eval_json(&UrdfSource::File(FLAGSHIP.into()), &input).unwrap();
    assert_eq!(out["v_names"].as_array().unwrap().len(), 24);
    assert_eq!(out["v_names"][6], "LF_HAA");
    let expect = &state["outputs"];
    let close = |a: &Value, b: &Value| {
        (a.as_f64().unwrap() - b.as_f64().unwrap()).abs()
            <= 1e-9 * (1.0 + b.as_f64().unwrap().abs())
    };
    for k in 0..24 {
        assert!(close(&out["tau"][k], &expect["tau"][k]), "tau[{k}]");
        assert!(
            close(&out["M"][k][(k * 7) % 24], &expect["M"][k][(k * 7) % 24]),
            "M[{k}]"
        );
        assert!(
            close(&out["dtau_dq"][k][3], &expect["dtau_dq"][k][3]),
            "dtau_dq[{k}][3]"
        );
    }
    for r in 0..6 {
        for c in 0..24 {
            let (a, b) = (
                &out["frames"]["j2s6s200_end_effector"]["jacobian_lwa"][r][c],
                &expect["frames"]["j2s6s200_end_effector"]["jacobian_lwa"][r][c],
            );
            assert!(close(a, b), "gripper jacobian [{r}][{c}]");
        }
    }
    assert_eq!(out["frames"].as_object().unwrap().len(), 2);
}

#[test]
fn eval_json_rejects_bad_states() {
    let path = PathBuf::from(FLAGSHIP);
    let state = golden_state(0);
    let base = json!({"q": state["q"], "v": state["v"], "a": state["a"]});

    let mut missing = base.clone();
    missing["q"]["joints"]
        .as_object_mut()
        .unwrap()
        .remove("RH_KFE");
    assert!(
        robot_eval_json(&UrdfSource::File(path.clone()), &missing)
            .unwrap_err()
            .message
            .contains("`q.joints` lacks joint `RH_KFE`")
    );

    let mut unknown = base.clone();
    unknown["v"]["joints"]["elbow"] = json!(1.0);
    assert!(
        robot_eval_json(&UrdfSource::File(path.clone()), &unknown)
            .unwrap_err()
            .message
            .contains("names `elbow`")
    );

    let mut not_unit = base.clone();
    not_unit["q"]["base_quaternion_xyzw"] = json!([0.0, 0.0, 0.0, 2.0]);
    assert!(
        robot_eval_json(&UrdfSource::File(path.clone()), &not_unit)
            .unwrap_err()
            .message
            .contains("unit quaternion")
    );

    let mut short = base.clone();
    short["a"]["base_linear_local"] = json!([1.0, 2.0]);
    assert!(
        robot_eval_json(&UrdfSource::File(path.clone()), &short)
            .unwrap_err()
            .message
            .contains("`a.base_linear_local` must be a list of 3 numbers")
    );

    let mut frames = base.clone();
    frames["frames"] = json!(["no_such_frame"]);
    assert!(
        robot_eval_json(&UrdfSource::File(path.clone()), &frames)
            .unwrap_err()
            .message
            .contains("unknown frame `no_such_frame`")
    );

    assert!(
        robot_eval_json(&UrdfSource::File(path.clone()), &json!({"v": {}}))
            .unwrap_err()
            .message
            .contains("missing `q`")
    );
}

#[test]
fn eval_json_fixed_base_without_v_and_a_is_gravity() {
    let state = golden_state(5);
    let input = json!({"q": {"joints": state["q"]["joints"]}});
    let out = robot_eval_json(&UrdfSource::File(FLAGSHIP.into()), &input).unwrap();
    assert_eq!(out["v_names"].as_array().unwrap().len(), 18);
    assert_eq!(out["tau"], out["g"]);
    assert_eq!(out["h"], out["g"]);
    // A base position without orientation is an incomplete floating-base state.
    let half = json!({"q": {"joints": state["q"]["joints"], "base_position": [0, 0, 0]}});
    let m = robot_eval_json(&UrdfSource::File(FLAGSHIP.into()), &half)
        .unwrap_err()
        .message;
    assert!(
        m.contains("`q.base_quaternion_xyzw` must be a list of 4 numbers"),
        "{m}"
    );
}
