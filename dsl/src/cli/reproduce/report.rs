//! `report.md`: the runs, Table IV, the ramp sweep (Fig. 4), Table III and Fig. 7 as
//! markdown tables beside the paper's figures and the specification's reference values.

use std::fmt::Write as _;

use serde_json::Value;

use super::study::stats;

/// The paper's Table IV (Julia + Knitro, i7-6700K, flat ground, 5 runs): M, then mean and
/// deviation in s of G1, G2, G3.
const PAPER_TABLE_IV: [(u64, [(f64, f64); 3]); 3] = [
    (11, [(0.46, 0.007), (115.45, 0.27), (229.34, 0.39)]),
    (21, [(0.74, 0.009), (143.48, 5.56), (608.09, 8.04)]),
    (41, [(1.21, 0.005), (835.81, 15.59), (1775.23, 12.85)]),
];

/// An independent CasADi + Ipopt implementation of the same NLPs on this machine, end to
/// end in s (issue 11 of the tracker): M, G1, G2, G3.
const CASADI: [(u64, [f64; 3]); 3] = [
    (11, [1.9, 2.3, 4.2]),
    (21, [3.6, 4.0, 20.4]),
    (41, [7.6, 9.4, 54.0]),
];

/// The specification's reference SUF means (SCENARIOS.md section 8, Ipopt 3.14 on an
/// independent implementation; locally optimal, for orders of magnitude): scenario,
/// incline, M, then G1, G2, G3.
const REFERENCE_SUF: [(&str, f64, u64, [f64; 3]); 9] = [
    ("flat", 0.0, 11, [50.25, 60.28, 75.83]),
    ("flat", 0.0, 21, [50.52, 61.88, 75.83]),
    ("flat", 0.0, 41, [49.99, 60.94, 74.66]),
    ("handstand", 0.0, 11, [12.25, 8.89, 75.83]),
    ("slabs", 0.0, 11, [55.71, 64.04, 75.83]),
    ("ramp", 0.0, 11, [50.25, 60.28, 75.83]),
    ("ramp", 20.0, 11, [48.48, 46.10, 75.83]),
    ("ramp", 40.0, 11, [43.15, 44.37, 73.27]),
    ("ramp", 60.0, 11, [22.31, 2.26, 60.72]),
];

fn num(v: &Value, digits: usize) -> String {
    v.as_f64()
        .map_or("-".to_string(), |x| format!("{x:.digits$}"))
}

fn reference_suf(r: &Value) -> String {
    let objective = match r["objective"].as_str() {
        Some("G1") => 0,
        Some("G2") => 1,
        Some("G3") => 2,
        _ => return "-".into(),
    };
    REFERENCE_SUF
        .iter()
        .find(|(s, a, m, _)| {
            r["scenario"] == *s
                && r["incline_deg"].as_f64() == Some(*a)
                && r["mesh_points"].as_u64() == Some(*m)
        })
        .map_or("-".into(), |(_, _, _, v)| format!("{:.2}", v[objective]))
}

fn runs_table(out: &mut String, runs: &[&Value]) {
    out.push_str(
        "| scenario | incline | M | solver | objective | status | iterations | total s | solve s | SUF mean | min | max | reference mean | check | audit | motion sum v'v |\n\
         | --- | ---: | ---: | --- | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- | --- | ---: |\n",
    );
    for r in runs {
        let failures = r["suf_check_failures"].as_array().map_or(0, Vec::len);
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r["scenario"].as_str().unwrap_or("?"),
            r["incline_deg"],
            r["mesh_points"],
            r["solver"].as_str().unwrap_or("?"),
            r["objective"].as_str().unwrap_or("?"),
            r["status"].as_str().unwrap_or("?"),
            r["iterations"],
            num(&r["total_time_s"], 2),
            num(&r["solve_time_s"], 2),
            num(&r["suf_mean"], 2),
            num(&r["suf_min"], 2),
            num(&r["suf_max"], 2),
            reference_suf(r),
            if failures == 0 {
                "ok".to_string()
            } else {
                format!("{failures} failures")
            },
            audit_cell(&r["audit"]),
            num(&r["motion_vv"], 1)
        );
    }
}

/// `ok` and the worst residual of eq. 2, or the families violated with their worst.
fn audit_cell(audit: &Value) -> String {
    if let Some(e) = audit["error"].as_str() {
        return format!("not audited: {e}");
    }
    let checks = audit["checks"].as_array().map_or(&[][..], Vec::as_slice);
    let worst = |c: &Value| {
        format!(
            "{} {:.1e}",
            c["name"].as_str().unwrap_or("?"),
            c["worst"].as_f64().unwrap_or(f64::NAN)
        )
    };
    let failed: Vec<String> = checks
        .iter()
        .filter(|c| c["passed"] != true)
        .map(worst)
        .collect();
    if failed.is_empty() {
        let motion = checks.iter().find(|c| {
            c["name"]
                .as_str()
                .is_some_and(|n| n.starts_with("equations of motion"))
        });
        format!(
            "ok{}",
            motion.map_or(String::new(), |c| format!(
                " (eq. 2 {:.0e})",
                c["worst"].as_f64().unwrap_or(0.0)
            ))
        )
    } else {
        format!("**violated**: {}", failed.join(", "))
    }
}

/// Table IV: total time (compile + solve) on flat ground, mean ± deviation over the
/// repetitions, per mesh and objective, each solver beside the paper and CasADi.
fn table_iv(out: &mut String, runs: &[Value], solvers: &[String]) {
    let flat: Vec<&Value> = runs.iter().filter(|r| r["scenario"] == "flat").collect();
    let mut meshes: Vec<u64> = flat
        .iter()
        .filter_map(|r| r["mesh_points"].as_u64())
        .collect();
    meshes.sort_unstable();
    meshes.dedup();
    if meshes.is_empty() {
        return;
    }
    let reps = flat
        .iter()
        .filter_map(|r| r["rep"].as_u64())
        .max()
        .map_or(1, |m| m + 1);
    let _ = writeln!(
        out,
        "\n## Table IV: time to solve, flat ground\n\n\
         Compile + solve in s, mean ± standard deviation over {reps} run(s) (a G2 or G3 run \
         starts from the G1 solution of its repetition; the G1 solve is not counted). The \
         paper: Julia + Knitro on an i7-6700K; CasADi: an independent CasADi + Ipopt \
         implementation of the same NLPs on this machine, end to end.\n"
    );
    let mut header = String::from("| M | objective |");
    let mut rule = String::from("| ---: | --- |");
    for s in solvers {
        let _ = write!(header, " {s} | {s} iterations |");
        rule.push_str(" ---: | ---: |");
    }
    header.push_str(" paper | CasADi + Ipopt |");
    rule.push_str(" ---: | ---: |");
    let _ = writeln!(out, "{header}\n{rule}");
    for m in meshes {
        for (i, objective) in ["G1", "G2", "G3"].iter().enumerate() {
            let mut row = format!("| {m} | {objective} |");
            for s in solvers {
                let sel: Vec<&&Value> = flat
                    .iter()
                    .filter(|r| {
                        r["mesh_points"].as_u64() == Some(m)
                            && r["objective"] == *objective
                            && r["solver"] == s.as_str()
                    })
                    .collect();
                let solved: Vec<&&Value> = sel
                    .iter()
                    .copied()
                    .filter(|r| matches!(r["status"].as_str(), Some("optimal" | "acceptable")))
                    .collect();
                let times: Vec<f64> = solved
                    .iter()
                    .filter_map(|r| r["total_time_s"].as_f64())
                    .collect();
                let (mean, std, _, _) = stats(&times);
                let its = sel
                    .first()
                    .map_or("-".into(), |r| r["iterations"].to_string());
                let cell = if sel.is_empty() {
                    "-".to_string()
                } else if solved.len() < sel.len() {
                    format!(
                        "{mean:.2} ± {std:.2} ({} of {} failed)",
                        sel.len() - solved.len(),
                        sel.len()
                    )
                } else {
                    format!("{mean:.2} ± {std:.2}")
                };
                let _ = write!(row, " {cell} | {its} |");
            }
            let paper = PAPER_TABLE_IV
                .iter()
                .find(|(pm, _)| *pm == m)
                .map_or("-".into(), |(_, v)| format!("{} ± {}", v[i].0, v[i].1));
            let casadi = CASADI
                .iter()
                .find(|(cm, _)| *cm == m)
                .map_or("-".into(), |(_, v)| format!("{}", v[i]));
            let _ = writeln!(out, "{row} {paper} | {casadi} |");
        }
    }
}

fn fig4_table(out: &mut String, sweep: &[Value]) {
    if sweep.is_empty() {
        return;
    }
    out.push_str(
        "\n## Fig. 4: SUF on the ramp\n\n\
         Mean ± standard deviation over the motion of the SUF per interval (N), M = 11, the \
         first solver. G3 above 0 degrees is started twice, from G1 (the chain) and from \
         the previous incline's G3, and the better kept; the last columns are each \
         start's mean radius.\n\n| incline (deg) | G1 | G2 | G3 | G3 from G1 alone | G3 from the previous incline |\n\
         | ---: | ---: | ---: | ---: | ---: | ---: |\n",
    );
    for row in sweep {
        let cell = |o: &str| format!("{} ± {}", num(&row[o]["mean"], 2), num(&row[o]["std"], 2));
        let starts = &row["G3_starts"];
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} |",
            row["incline_deg"],
            cell("G1"),
            cell("G2"),
            cell("G3"),
            num(&starts["chain_mean"], 2),
            num(&starts["also_from_mean"], 2)
        );
    }
}

fn table_iii(out: &mut String, families: &[Value]) {
    let Some(first) = families.first() else {
        return;
    };
    let _ = writeln!(
        out,
        "\n## Table III: time to evaluate the constraints\n\n\
         The G3 NLP at M = {} evaluated at {}, {} time(s), one thread: per family and mesh \
         point, the function and its Jacobian (every constraint function of the family at \
         that point), mean ± standard deviation in microseconds over {} samples or so. The \
         paper: Julia on an i7-6700K.\n\n\
         | family | constraints | function (us) | Jacobian (us) | paper function | paper Jacobian |\n\
         | --- | --- | ---: | ---: | ---: | ---: |",
        first["mesh_points"],
        first["at"].as_str().unwrap_or("?"),
        first["reps"],
        first["samples"]
    );
    for f in families {
        let paper = |key: &str| {
            let p = &f["paper"];
            if p.is_null() {
                "-".to_string()
            } else {
                format!(
                    "{} ± {}",
                    num(&p[format!("{key}_us_mean")], 2),
                    num(&p[format!("{key}_us_std")], 2)
                )
            }
        };
        let lines = f["constraints"]
            .as_array()
            .map(|a| {
                a.iter()
                    .filter_map(Value::as_str)
                    .collect::<Vec<_>>()
                    .join(", ")
            })
            .unwrap_or_default();
        let _ = writeln!(
            out,
            "| {} | {} | {} ± {} | {} ± {} | {} | {} |",
            f["family"].as_str().unwrap_or("?"),
            lines,
            num(&f["function_us_mean"], 2),
            num(&f["function_us_std"], 2),
            num(&f["jacobian_us_mean"], 2),
            num(&f["jacobian_us_std"], 2),
            paper("function"),
            paper("jacobian")
        );
    }
}

fn fig7_table(out: &mut String, sampling: &Value) {
    let Some(rates) = sampling["rates"].as_array() else {
        return;
    };
    let _ = writeln!(
        out,
        "\n## Fig. 7: the SUF of a resampled plan\n\n\
         The G3 plan of {} at M = {} (the finest solved) resampled at each rate (states linear, \
         controls held); its affine SUF per sample, interpolated linearly to the {} Hz grid, \
         against the SUF of the {} Hz samples. The paper: about 0.5 N at 100 Hz.\n\n\
         | rate (Hz) | RMSE (N) | mean SUF (N) |\n| ---: | ---: | ---: |",
        sampling["scenario"].as_str().unwrap_or("?"),
        sampling["mesh_points"],
        num(&sampling["reference_rate_hz"], 0),
        num(&sampling["reference_rate_hz"], 0)
    );
    for r in rates {
        let _ = writeln!(
            out,
            "| {} | {} | {} |",
            num(&r["rate_hz"], 0),
            num(&r["rmse_n"], 3),
            num(&r["suf_mean"], 2)
        );
    }
}

pub fn text(results: &Value, solvers: &[String]) -> String {
    let mut out = String::from(
        "# The flagship study reproduced\n\n\
         `brace reproduce` on std-lib/models/anymal_kinova/pick_and_place.brace: G1, then G2 and \
         G3 from the G1 solution. SUF in N per interval: the independent check of `brace suf` \
         (affine SUF) for G1 and G2, the radius rho for G3 (checked: rho <= suf_affine <= suf_lp). \
         Times in s: compile (check and transcription) + solve. G3calm is G3 then the least \
         motion (sum of v'v over the intervals) that keeps sum(rho) within 1% of its optimum \
         (its first stage starts from the G3 solution; iterations of both stages). The audit \
         re-evaluates each solution in plain f64 rigid-body code, not the NLP's graph or tapes \
         (`brace audit`: stationary feet, friction pyramids, URDF limits, the Euler step, eq. 2, \
         the gripper targets; `ok` with eq. 2's worst residual in N or N m). The \
         reference mean is the specification's (an independent implementation with Ipopt; G1 is a feasibility \
         problem, so its solution and everything started from it depend on the solver's \
         path).\n\n",
    );
    let runs: Vec<Value> = results["runs"].as_array().cloned().unwrap_or_default();
    let first: Vec<&Value> = runs
        .iter()
        .filter(|r| r["rep"].as_u64() == Some(0))
        .collect();
    runs_table(&mut out, &first);
    table_iv(&mut out, &runs, solvers);
    fig4_table(
        &mut out,
        results["ramp_sweep"].as_array().map_or(&[], Vec::as_slice),
    );
    table_iii(
        &mut out,
        results["evaluation_times"]
            .as_array()
            .map_or(&[], Vec::as_slice),
    );
    fig7_table(&mut out, &results["sampling"]);
    physics_tables(&mut out, &results["physics"]);
    out
}

/// A run's verdict in a cell: `holds` or `fails` with the largest foot movement (cm).
fn verdict_cell(figures: &Value) -> String {
    let moved = figures["feet_moved_max"].as_f64().unwrap_or(f64::NAN) * 100.0;
    let used = figures["friction_use_max"].as_f64().unwrap_or(f64::NAN);
    match figures["passed"].as_bool() {
        Some(true) => format!("holds, feet {moved:.1} cm, use {used:.2}"),
        Some(false) => format!("fails, feet {moved:.1} cm, use {used:.2}"),
        None => "-".into(),
    }
}

/// The plans in physics: the unpushed runs, the failure forces per direction and the
/// push of 0.9 x SUF (`physics.rs`).
fn physics_tables(out: &mut String, physics: &Value) {
    out.push_str("\n## The plans in physics (MuJoCo)\n\n");
    if let Some(reason) = physics["left_out"].as_str() {
        let _ = writeln!(out, "Left out: {reason}.");
        return;
    }
    let plans = physics["plans"].as_array().map_or(&[][..], Vec::as_slice);
    out.push_str(
        "Each flat-ground plan of the first solver tracked at 400 Hz by the paper's PD + \
         feed-forward controller (`brace simulate`, docs/simulate.md), 0.5 s held after its \
         end. Verdict limits: a foot moving 1 cm, off its terrain 20 ms, the gripper 8 cm \
         off its path, a joint at its effort limit 50 ms. Pushes at the gripper from 0.3 to \
         0.6 s. Friction use is |f_t| / (mu f_n) at its largest over the feet, 1 at the \
         friction cone's surface, where a foot slides; the plan's pyramid is inscribed in \
         the cone, so a plan reaches 1 only at a pyramid's corner.\n\n\
         | objective | M | plan SUF min (N) | joint RMS / max (rad) | feet moved (cm) | friction use plan / sim | gripper off path (cm) | unpushed |\n\
         | --- | ---: | ---: | --- | ---: | --- | ---: | --- |\n",
    );
    for p in plans {
        let u = &p["unpushed"];
        let verdict = if let Some(e) = p["error"].as_str() {
            format!("not simulated: {e}")
        } else if u["passed"].as_bool() == Some(true) {
            "holds".into()
        } else {
            let reasons: Vec<&str> = u["reasons"]
                .as_array()
                .map(|a| a.iter().filter_map(Value::as_str).collect())
                .unwrap_or_default();
            format!("fails: {}", reasons.join("; "))
        };
        let cm = |v: &Value| num(&json_cm(v), 1);
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} / {} | {} | {} / {} | {} | {verdict} |",
            p["objective"].as_str().unwrap_or("?"),
            p["mesh_points"],
            num(&p["plan_suf_min"], 1),
            num(&u["position_rms"], 3),
            num(&u["position_max"], 3),
            cm(&u["feet_moved_max"]),
            num(&p["plan_friction_use_max"], 2),
            num(&u["friction_use_max"], 2),
            cm(&u["point_deviation"]),
        );
    }
    sliding_lines(out, plans);
    let swept: Vec<(&Value, &str, &Value)> = plans
        .iter()
        .flat_map(|p| {
            [("plain", "sweep_plain"), ("oracle", "sweep_oracle")]
                .into_iter()
                .filter(|(_, key)| p.get(*key).is_some())
                .map(move |(name, key)| (p, name, &p[key]))
        })
        .collect();
    if swept.is_empty() {
        out.push_str("\nNo plan holds unpushed, so none has a failure force.\n");
    } else {
        out.push_str(
            "\nThe failure force per push direction, where the plan holds unpushed: the \
             largest push that holds / the smallest that fails (N), bisected to 0.5 N up to \
             256 N; the oracle adds the plan's recourse tau += K f with the true push.\n\n\
             | objective | M | controller | +x | -x | +y | -y | +z | -z | plan SUF min (N) |\n\
             | --- | ---: | --- | --- | --- | --- | --- | --- | --- | ---: |\n",
        );
        for (p, controller, sweep) in swept {
            let cells: Vec<String> = sweep
                .as_array()
                .map(|a| {
                    a.iter()
                        .map(|d| match d["fails_n"].as_f64() {
                            Some(f) => format!("{} / {f:.1}", num(&d["holds_n"], 1)),
                            None => format!("> {}", num(&d["holds_n"], 0)),
                        })
                        .collect()
                })
                .unwrap_or_default();
            let _ = writeln!(
                out,
                "| {} | {} | {controller} | {} | {} |",
                p["objective"].as_str().unwrap_or("?"),
                p["mesh_points"],
                cells.join(" | "),
                num(&p["plan_suf_min"], 1),
            );
        }
    }
    let tested: Vec<&Value> = plans
        .iter()
        .filter(|p| p.get("suf_test").is_some())
        .collect();
    if tested.is_empty() {
        return;
    }
    out.push_str(
        "\nThe SUF claim tested directly: a push of 0.9 x the plan's smallest SUF along each \
         direction, with the oracle recourse and with the plain controller (verdict, the \
         largest foot movement and the largest friction use: 1.00 where a foot slid). A plan that fails unpushed fails these too; the feet's \
         movement beside the unpushed run's then shows what the push adds.\n\n\
         | objective | M | push (N) | controller | +x | -x | +y | -y | +z | -z | held | feet unpushed (cm) |\n\
         | --- | ---: | ---: | --- | --- | --- | --- | --- | --- | --- | ---: | ---: |\n",
    );
    for p in tested {
        let test = &p["suf_test"];
        let directions = test["directions"].as_array().map_or(&[][..], Vec::as_slice);
        for controller in ["oracle", "plain"] {
            let cells: Vec<String> = directions
                .iter()
                .map(|d| verdict_cell(&d[controller]))
                .collect();
            let held = directions
                .iter()
                .filter(|d| d[controller]["passed"].as_bool() == Some(true))
                .count();
            let _ = writeln!(
                out,
                "| {} | {} | {} | {controller} | {} | {held} of {} | {} |",
                p["objective"].as_str().unwrap_or("?"),
                p["mesh_points"],
                num(&test["force_n"], 1),
                cells.join(" | "),
                directions.len(),
                num(&json_cm(&p["unpushed"]["feet_moved_max"]), 1),
            );
        }
    }
}

/// Where the unpushed runs' feet reached their friction cones, beside what the plan asks
/// of the cone there: the reason a plan's feet slide.
fn sliding_lines(out: &mut String, plans: &[Value]) {
    let lines: Vec<String> = plans
        .iter()
        .filter_map(|p| {
            let feet = p["unpushed"]["sliding"]
                .as_array()
                .filter(|a| !a.is_empty())?;
            let parts: Vec<String> = feet
                .iter()
                .map(|f| {
                    let asks = match f["plan_use"].as_f64() {
                        Some(u) => format!("the plan asks {u:.2} of it there"),
                        None => "after the plan".into(),
                    };
                    format!(
                        "{} at {} s ({asks})",
                        f["frame"].as_str().unwrap_or("?"),
                        num(&f["from_s"], 2)
                    )
                })
                .collect();
            Some(format!(
                "- {} (M = {}): {}",
                p["objective"].as_str().unwrap_or("?"),
                p["mesh_points"],
                parts.join("; ")
            ))
        })
        .collect();
    if lines.is_empty() {
        return;
    }
    out.push_str(
        "\nWhere a foot's simulated force reached its friction cone in the unpushed run (a \
         slide can begin there):\n\n",
    );
    for l in lines {
        let _ = writeln!(out, "{l}");
    }
}

/// Metres as centimetres (NaN passes through as `-`).
fn json_cm(v: &Value) -> Value {
    v.as_f64()
        .map_or(Value::Null, |m| serde_json::json!(m * 100.0))
}
