//! `brace simulate SOLUTION.json`: the plan run in MuJoCo (dsl/src/sim) under the paper's
//! tracking controller, with an optional push, payload or lower friction; writes sim.json
//! (settings, figures, verdict) and plots of planned against simulated q, v and tau per
//! limb (docs/simulate.md).
//!
//! The model is the one the solution's provenance names, compiled with its `--set`
//! values (or `--model FILE`); a solution of another version of the file is an error.
//! Exit codes: 0 the run completed (whatever its verdict, which sim.json and the output
//! state); 1 the model cannot be simulated; 2 bad arguments or solution; 3 MuJoCo missing.

use std::path::{Path, PathBuf};

use serde_json::{Value, json};

use super::plot::{Curve, Panel, Plot, svg};
use super::{FAILURE, SUCCESS, USAGE_ERROR, USER_ERROR};
use crate::sim::{
    ContactSettings, Limits, Plan, Push, RunOptions, StationaryContact, Trace, friction_use_max,
    gains_for, planned_contact_forces, report, simulate, stationary_contacts,
};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// A solution.json written by `brace solve`.
    pub solution: PathBuf,
    /// Control ticks per second (the paper's 400 Hz).
    #[arg(long, default_value_t = 400.0)]
    pub rate: f64,
    /// A push at the plan's disturbance point: `N@T0-T1[:DIR]`, N newtons from T0 to T1 s,
    /// DIR `x`, `-y`, ... or `a,b,c` (normalised; default `x`).
    #[arg(long)]
    pub push: Option<String>,
    /// A mass (kg) at the disturbance point, its weight from the start.
    #[arg(long, default_value_t = 0.0)]
    pub payload: f64,
    /// The friction coefficient of every terrain surface (default: the model's).
    #[arg(long)]
    pub friction: Option<f64>,
    /// Add the plan's recourse tau += K f with the true disturbance f (robust plans).
    #[arg(long)]
    pub oracle: bool,
    /// Seconds simulated after the plan's end, holding its final point (with the static
    /// balance torques there as feed-forward).
    #[arg(long, default_value_t = 0.5)]
    pub hold: f64,
    /// The model file (default: the one in the solution's provenance).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Bisect the failure force along +-x, +-y, +-z for a push over the window `T0-T1`
    /// (s); writes sweep.json. Not with --push.
    #[arg(long, value_name = "T0-T1")]
    pub sweep: Option<String>,
    /// The largest push a sweep tries (N).
    #[arg(long, default_value_t = 256.0)]
    pub sweep_max: f64,
    /// The sweep's resolution (N).
    #[arg(long, default_value_t = 0.5)]
    pub sweep_resolution: f64,
    /// MuJoCo's friction cones: `elliptic` (default) or `pyramidal` (docs/simulate.md).
    #[arg(long)]
    pub cone: Option<String>,
    /// MuJoCo's ratio of frictional to normal constraint impedance (default 100; at least 1).
    #[arg(long)]
    pub impratio: Option<f64>,
    /// MuJoCo's contact softness `solref`: `TIME_CONSTANT,DAMPING_RATIO` (default
    /// `0.005,1`; both positive).
    #[arg(long, value_name = "T,D")]
    pub solref: Option<String>,
    /// The physics step (s; default 0.0005): it must divide the control period.
    #[arg(long)]
    pub timestep: Option<f64>,
    /// Output folder (default: `sim` beside the solution).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Also write the replay page (docs/view.md) with the planned and the simulated
    /// motion (default FILE: `replay.html` in the output folder).
    #[arg(long, value_name = "FILE", num_args = 0..=1)]
    pub view: Option<Option<PathBuf>>,
}

/// The contact model: the defaults with the options given.
fn contact_settings(args: &Args) -> Result<ContactSettings, String> {
    let mut s = ContactSettings::default();
    if let Some(cone) = &args.cone {
        s.cone = match cone.trim() {
            "elliptic" => "elliptic",
            "pyramidal" => "pyramidal",
            other => {
                return Err(format!(
                    "--cone `{other}`: expected `elliptic` or `pyramidal`"
                ));
            }
        };
    }
    if let Some(r) = args.impratio {
        if !(r.is_finite() && r >= 1.0) {
            return Err(format!("--impratio {r}: must be a number of at least 1"));
        }
        s.impratio = r;
    }
    if let Some(text) = &args.solref {
        let parts: Vec<f64> = text
            .split(',')
            .map(|p| p.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| {
                format!("--solref `{text}`: expected TIME_CONSTANT,DAMPING_RATIO, e.g. 0.005,1")
            })?;
        match parts[..] {
            [t, d] if t.is_finite() && t > 0.0 && d.is_finite() && d > 0.0 => s.solref = [t, d],
            _ => {
                return Err(format!(
                    "--solref `{text}`: expected two positive numbers TIME_CONSTANT,DAMPING_RATIO"
                ));
            }
        }
    }
    if let Some(dt) = args.timestep {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(format!(
                "--timestep {dt}: must be a positive number of seconds"
            ));
        }
        let ratio = 1.0 / (args.rate * dt);
        if (ratio - ratio.round()).abs() > 1e-9 || ratio.round() < 1.0 {
            return Err(format!(
                "--timestep {dt}: the control period 1/{} s is not a whole number of such steps",
                args.rate
            ));
        }
        s.timestep = dt;
    }
    Ok(s)
}

/// `N@T0-T1[:DIR]`.
pub fn parse_push(text: &str) -> Result<Push, String> {
    let bad = || format!("--push `{text}`: expected N@T0-T1[:DIR], e.g. 50@0.2-0.4:-y");
    let (force, rest) = text.split_once('@').ok_or_else(bad)?;
    let (window, dir) = rest.split_once(':').unwrap_or((rest, "x"));
    let (t0, t1) = window.split_once('-').ok_or_else(bad)?;
    let number = |s: &str| {
        s.trim()
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(bad)
    };
    let (force, start, end) = (number(force)?, number(t0)?, number(t1)?);
    if force < 0.0 || start < 0.0 || end <= start {
        return Err(format!(
            "--push `{text}`: the force must be >= 0 and T0 < T1"
        ));
    }
    let axes = [
        ("x", [1.0, 0.0, 0.0]),
        ("y", [0.0, 1.0, 0.0]),
        ("z", [0.0, 0.0, 1.0]),
    ];
    let (sign, axis) = match dir.strip_prefix('-') {
        Some(a) => (-1.0, a),
        None => (1.0, dir.strip_prefix('+').unwrap_or(dir)),
    };
    let direction: [f64; 3] = if let Some((_, a)) = axes.iter().find(|(n, _)| *n == axis) {
        a.map(|x| sign * x)
    } else {
        let parts: Vec<f64> = dir.split(',').map(number).collect::<Result<_, _>>()?;
        let [a, b, c] = parts[..] else {
            return Err(bad());
        };
        let n = (a * a + b * b + c * c).sqrt();
        if n == 0.0 {
            return Err(format!("--push `{text}`: the direction is zero"));
        }
        [a / n, b / n, c / n]
    };
    Ok(Push {
        force,
        start,
        end,
        direction,
    })
}

/// Planned against simulated curves of entries `offset..` of `reference`/`sim`, one panel
/// per limb (the joint name's prefix up to its first `_`).
fn limb_plot(
    names: &[&str],
    times: &[f64],
    reference: &[Vec<f64>],
    sim: &[Vec<f64>],
    offset: usize,
) -> Plot {
    let mut panels: Vec<Panel> = Vec::new();
    for (j, name) in names.iter().enumerate() {
        let (limb, joint) = name.split_once('_').unwrap_or((name, name));
        let curve = |label: String, rows: &[Vec<f64>]| Curve {
            label,
            points: times
                .iter()
                .zip(rows)
                .map(|(&t, r)| (t, r[offset + j]))
                .collect(),
            steps: None,
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
        };
        let pair = [
            curve(format!("{joint} plan"), reference),
            curve(format!("{joint} sim"), sim),
        ];
        match panels.last_mut() {
            Some(p) if p.title == limb => p.curves.extend(pair),
            _ => panels.push(Panel {
                title: limb.to_string(),
                curves: pair.into(),
            }),
        }
    }
    Plot {
        panels,
        not_drawn: Vec::new(),
    }
}

/// Per contact, two panels: how far the foot moved from its start (cm), and the friction
/// use of its planned force (per interval) against the simulated one (1 = the cone's
/// surface, where it slides).
fn feet_plot(
    contacts: &[StationaryContact],
    trace: &Trace,
    plan_times: &[f64],
    planned: &[Vec<[f64; 3]>],
) -> Plot {
    let curve = |label: &str, points: Vec<(f64, f64)>, steps: Option<f64>| Curve {
        label: label.to_string(),
        points,
        steps,
        lower: f64::NEG_INFINITY,
        upper: f64::INFINITY,
    };
    let mut panels = Vec::new();
    for (k, contact) in contacts.iter().enumerate() {
        let start = trace.feet.first().map(|f| f[k]).unwrap_or_default();
        let moved = trace
            .times
            .iter()
            .zip(&trace.feet)
            .map(|(&t, f)| {
                let d: f64 = (0..3).map(|i| (f[k][i] - start[i]).powi(2)).sum();
                (t, 100.0 * d.sqrt())
            })
            .collect();
        panels.push(Panel {
            title: format!("{} moved (cm)", contact.frame),
            curves: vec![curve("sim", moved, None)],
        });
        let plan_use = plan_times
            .iter()
            .zip(&planned[k])
            .filter_map(|(&t, f)| Some((t, contact.friction_use(f)?)))
            .collect();
        let sim_use = trace
            .times
            .iter()
            .zip(trace.foot_forces.iter().zip(&trace.touching))
            .filter(|(_, (_, touching))| touching[k])
            .filter_map(|(&t, (f, _))| Some((t, contact.friction_use(&f[k])?)))
            .collect();
        let mut plan_curve = curve("plan", plan_use, plan_times.last().copied());
        plan_curve.upper = 1.0;
        panels.push(Panel {
            title: format!("{} friction use", contact.frame),
            curves: vec![plan_curve, curve("sim", sim_use, None)],
        });
    }
    Plot {
        panels,
        not_drawn: Vec::new(),
    }
}

fn write_atomic(path: &Path, text: &str) -> Result<(), String> {
    super::out_dir::write_whole(path, text)
        .map_err(|e| format!("cannot write `{}`: {e}", path.display()))
}

pub fn run(args: &Args) -> u8 {
    match execute(args) {
        Ok(()) => SUCCESS,
        Err((code, message)) => {
            eprintln!("error: {message}");
            code
        }
    }
}

fn execute(args: &Args) -> Result<(), (u8, String)> {
    let usage = |m: String| (USAGE_ERROR, m);
    if !(args.rate.is_finite() && args.rate > 0.0) {
        return Err(usage(
            "--rate must be a positive number of ticks per second".into(),
        ));
    }
    if !(args.hold.is_finite()
        && args.hold >= 0.0
        && args.payload.is_finite()
        && args.payload >= 0.0)
    {
        return Err(usage(
            "--hold and --payload must be non-negative numbers".into(),
        ));
    }
    if let Some(mu) = args.friction
        && !(mu.is_finite() && mu >= 0.0)
    {
        return Err(usage("--friction must be a non-negative number".into()));
    }
    let sweep_window = match &args.sweep {
        None => None,
        Some(_) if args.push.is_some() => {
            return Err(usage(
                "--sweep chooses its own pushes: not with --push".into(),
            ));
        }
        Some(w) => {
            let p = parse_push(&format!("0@{w}"))
                .map_err(|_| usage(format!("--sweep `{w}`: expected a window T0-T1 in seconds")))?;
            if !(args.sweep_max.is_finite()
                && args.sweep_max > 0.0
                && args.sweep_resolution.is_finite()
                && args.sweep_resolution > 0.0)
            {
                return Err(usage(
                    "--sweep-max and --sweep-resolution must be positive".into(),
                ));
            }
            Some((p.start, p.end))
        }
    };
    let push = args
        .push
        .as_deref()
        .map(parse_push)
        .transpose()
        .map_err(usage)?;
    if let Some(reason) = brace_physics::unavailable_reason() {
        return Err((FAILURE, reason));
    }
    let solution = crate::limits::read_json(&args.solution)
        .map_err(|e| usage(format!("cannot read `{}`: {e}", args.solution.display())))?;
    let solved =
        super::provenance::model_of(&solution, &args.solution, args.model.as_deref(), "simulate")?;
    let model = &solved.compiled.model;
    let robot_decl = model
        .robots
        .first()
        .ok_or((USER_ERROR, "the model has no robot".to_string()))?;
    let robot = robot_decl
        .source
        .load(robot_decl.base)
        .map_err(|e| (USER_ERROR, e.to_string()))?;
    let mut contacts = stationary_contacts(model).map_err(|e| (USER_ERROR, e))?;
    if let Some(mu) = args.friction {
        contacts.iter_mut().for_each(|c| c.mu = mu);
    }
    let plan = Plan::from_solution(model, &solution).map_err(usage)?;
    if args.oracle && plan.gain.is_none() {
        return Err(usage(
            "--oracle needs a robust plan (a recourse gain on the torques)".into(),
        ));
    }
    let settings = contact_settings(args).map_err(usage)?;
    let run_options = RunOptions {
        rate: args.rate,
        hold: args.hold,
        oracle: args.oracle,
        push: push.clone(),
        payload: args.payload,
    };
    let started = std::time::Instant::now();
    let trace =
        simulate(&robot, &contacts, &plan, &settings, &run_options).map_err(|e| (USER_ERROR, e))?;
    let wall = started.elapsed().as_secs_f64();
    let names = robot.joint_names();
    let limits = Limits::default();
    let figures = report(&trace, &names, &contacts, args.rate, &limits);
    let planned_forces = planned_contact_forces(model, &solution).map_err(usage)?;

    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.solution.with_file_name("sim"));
    super::out_dir::check(&out).map_err(usage)?;
    std::fs::create_dir_all(&out)
        .map_err(|e| (FAILURE, format!("cannot create `{}`: {e}", out.display())))?;
    let doc = sim_json(
        args,
        &solved.file,
        &solved.sets,
        &plan,
        &contacts,
        &settings,
        &run_options,
        &trace,
        &figures,
        wall,
    );
    let text = serde_json::to_string_pretty(&doc).map_err(|e| (FAILURE, e.to_string()))?;
    write_atomic(&out.join("sim.json"), &text).map_err(|e| (FAILURE, e))?;
    let plots = [
        (
            "q.svg",
            "joint positions (rad): plan and simulation",
            &trace.q_ref,
            &trace.q,
            6,
        ),
        (
            "v.svg",
            "joint velocities (rad/s): plan and simulation",
            &trace.v_ref,
            &trace.v,
            6,
        ),
        (
            "tau.svg",
            "joint torques (N m): planned and applied",
            &trace.tau_ref,
            &trace.tau,
            0,
        ),
    ];
    for (file, title, reference, sim, offset) in plots {
        let plot = limb_plot(&names, &trace.times, reference, sim, offset);
        write_atomic(&out.join(file), &svg(title, &plot)).map_err(|e| (FAILURE, e))?;
    }
    let feet = feet_plot(&contacts, &trace, &plan.times, &planned_forces);
    let title = "feet: movement from the start (cm) and friction use |f_t| / (mu f_n), planned and simulated";
    write_atomic(&out.join("feet.svg"), &svg(title, &feet)).map_err(|e| (FAILURE, e))?;
    println!(
        "simulated {:.3} s ({} mesh points, {} Hz control, {} s physics step) in {wall:.2} s",
        trace.times.last().copied().unwrap_or(0.0),
        plan.times.len(),
        args.rate,
        settings.timestep
    );
    println!(
        "joint tracking: RMS {:.4} rad, max {:.4} rad; feet moved at most {:.4} m; disturbance point off its path by {:.4} m",
        figures.position_rms_all,
        figures.position_max_all,
        figures.feet.iter().fold(0.0f64, |a, f| a.max(f.slip)),
        figures.point_deviation
    );
    let planned_use = friction_use_max(&contacts, &planned_forces);
    println!(
        "friction use |f_t| / (mu f_n), 1 where a foot slides: at most {planned_use:.2} in the plan, {:.2} in simulation",
        figures
            .feet
            .iter()
            .fold(0.0f64, |a, f| a.max(f.friction_use_max))
    );
    if figures.passed {
        println!("verdict: the plan holds in simulation");
    } else {
        println!(
            "verdict: the plan fails in simulation: {}",
            figures.reasons.join("; ")
        );
    }
    if let Some((start, end)) = sweep_window {
        let request = crate::sim::Sweep {
            start,
            end,
            max: args.sweep_max,
            resolution: args.sweep_resolution,
        };
        let started = std::time::Instant::now();
        let results = crate::sim::sweep(
            &robot,
            &contacts,
            &plan,
            &settings,
            &run_options,
            &request,
            &limits,
        )
        .map_err(|e| (USER_ERROR, e))?;
        let suf = plan
            .radius
            .as_ref()
            .map(|r| r.iter().copied().fold(f64::INFINITY, f64::min));
        println!(
            "failure force per direction (push {start}-{end} s{}), to {} N:",
            if args.oracle { ", oracle recourse" } else { "" },
            args.sweep_resolution
        );
        for r in &results {
            match r.fails_n {
                Some(f) => println!(
                    "  {:>3}: holds {:.1} N, fails {:.1} N",
                    r.direction, r.holds_n, f
                ),
                None => println!(
                    "  {:>3}: holds up to {:.1} N (the largest tried)",
                    r.direction, r.holds_n
                ),
            }
        }
        if let Some(suf) = suf {
            println!("  the plan's smallest SUF: {suf:.1} N");
        }
        let doc = json!({
            "window_s": [start, end],
            "max_n": args.sweep_max,
            "resolution_n": args.sweep_resolution,
            "oracle": args.oracle,
            "plan_suf_min": suf,
            "directions": results,
            "limits": limits,
            "wall_time_s": started.elapsed().as_secs_f64(),
        });
        let text = serde_json::to_string_pretty(&doc).map_err(|e| (FAILURE, e.to_string()))?;
        write_atomic(&out.join("sweep.json"), &text).map_err(|e| (FAILURE, e))?;
    }
    eprintln!("wrote {}", out.display());
    if let Some(page) = &args.view {
        let page = page.clone().unwrap_or_else(|| out.join("replay.html"));
        let simulated = simulated_motion(model, &robot, &contacts, &trace)?;
        let view_args = super::view::Args {
            solution: args.solution.clone(),
            out: Some(page),
            model: args.model.clone(),
            set: Vec::new(),
            rate: 50.0,
            name: None,
            compare: Vec::new(),
        };
        let code = super::view::run_with(&view_args, false, vec![simulated]);
        if code != SUCCESS {
            return Err((code, "the replay page was not written".into()));
        }
    }
    Ok(())
}

/// The simulated run as a replay motion: q at every control tick and the terrain's force
/// on each foot (MuJoCo's contact forces, world axes), in the order of the page's
/// contacts (matched by frame; a contact the run does not have shows no force).
fn simulated_motion(
    model: &crate::check::ir::Model,
    robot: &crate::robot::Model,
    contacts: &[crate::sim::StationaryContact],
    trace: &Trace,
) -> Result<crate::replay::Motion, (u8, String)> {
    let roles = crate::replay::roles(model).map_err(|e| (USER_ERROR, e))?;
    let order: Vec<Option<usize>> = roles
        .contacts
        .iter()
        .map(|c| contacts.iter().position(|s| s.frame == c.frame))
        .collect();
    let forces = trace
        .foot_forces
        .iter()
        .map(|tick| {
            order
                .iter()
                .map(|k| k.map_or([0.0; 3], |k| tick[k]))
                .collect()
        })
        .collect();
    crate::replay::motion::from_configurations(
        "simulated",
        trace.times.clone(),
        &trace.q,
        robot,
        Some(forces),
        None,
    )
    .map_err(|e| (FAILURE, format!("the simulated motion: {e}")))
}

#[allow(clippy::too_many_arguments)]
fn sim_json(
    args: &Args,
    model_file: &Path,
    sets: &[(String, String)],
    plan: &Plan,
    contacts: &[crate::sim::StationaryContact],
    settings: &ContactSettings,
    options: &RunOptions,
    trace: &Trace,
    figures: &crate::sim::Report,
    wall: f64,
) -> Value {
    let names: Vec<String> = figures
        .position_errors
        .iter()
        .map(|e| e.joint.clone())
        .collect();
    let gains = gains_for(&names.iter().map(String::as_str).collect::<Vec<_>>());
    json!({
        "solution": args.solution.display().to_string(),
        "model": model_file.display().to_string(),
        "set": sets.iter().map(|(k, v)| (k.clone(), json!(v))).collect::<serde_json::Map<_, _>>(),
        "mesh_points": plan.times.len(),
        "plan_duration_s": plan.duration(),
        "control_rate_hz": options.rate,
        "hold_s": options.hold,
        "substeps": trace.substeps,
        "contact_settings": settings,
        "terrain": contacts.iter().map(|c| json!({"frame": c.frame, "point": c.point, "normal": c.normal, "mu": c.mu})).collect::<Vec<_>>(),
        "controller": {
            "law": "tau = tau_plan + kp (q_plan - q) + kd (v_plan - v), q_plan and v_plan linear between mesh points, tau_plan held per interval",
            "gains": names.iter().zip(&gains).map(|(n, g)| json!({"joint": n, "kp": g.kp, "kd": g.kd})).collect::<Vec<_>>(),
            "oracle": options.oracle,
        },
        "disturbance": {
            "point": plan.point,
            "push": options.push.as_ref().map(|p| json!({"force_n": p.force, "start_s": p.start, "end_s": p.end, "direction": p.direction})),
            "payload_kg": options.payload,
            "friction_override": args.friction,
        },
        "plan_suf_min": plan.radius.as_ref().map(|r| r.iter().copied().fold(f64::INFINITY, f64::min)),
        "figures": figures,
        "wall_time_s": wall,
    })
}
