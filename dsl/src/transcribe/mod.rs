//! Direct transcription of a checked [`Model`] into a sparse NLP ([`brace_solvers::Nlp`]).
//!
//! - [`lower`]: checked expressions to traced graph values.
//! - [`stages`]: the stage functions (the dynamics defect of one interval, each
//!   constraint at one mesh point, the objective's interval and final terms), traced once
//!   whatever N is, then differentiated and compiled ([`crate::eval::CompiledFunction`]).
//! - [`layout`]: the decision vector, mesh point by mesh point.
//! - [`nlp`]: the NLP assembled from the stage patterns at precomputed offsets.
//!
//! Mesh: N equal intervals of `h = T / N` (T a var for a free horizon), states at the
//! N + 1 points, controls constant on each interval, node controls `c` at the N + 1
//! points (and, for Hermite-Simpson, at each midpoint). Defects per integrator, with
//! `f_k = f(x_k, c_k, u_k, t_k)` and `f_{k+1} = f(x_{k+1}, c_{k+1}, u_k, t_{k+1})`:
//! - explicit Euler (the paper's eq. 14): `x_{k+1} - x_k - h f_k`;
//! - backward Euler: `x_{k+1} - x_k - h f_{k+1}`;
//! - trapezoidal: `x_{k+1} - x_k - h/2 (f_k + f_{k+1})`;
//! - Hermite-Simpson (compressed): `x_m = (x_k + x_{k+1})/2 + h/8 (f_k - f_{k+1})`,
//!   `x_{k+1} - x_k - h/6 (f_k + 4 f(x_m, c_m, u_k, t_k + h/2) + f_{k+1})`, `c_m` a
//!   decision.
//!
//! Implicit dynamics (a residual `R(x, u, der(x)) = 0` such as `M(q) der(v) + h = tau`)
//! make the slopes unknowns of the interval (`w_k`): one slope for the Euler variants,
//! two for trapezoidal, three and the midpoint state for Hermite-Simpson, with `R = 0` at
//! each collocation point and the same quadrature formulas in the slopes.
//!
//! `integral(e)` uses the integrator's quadrature, `sum(e)` sums `e` at k = 0..N-1 with
//! no step, `final(e)` is `e` at k = N (controls there are those of the last interval).
//! `maximize e` is solved as `minimize -e`; reported objectives are in the user's sense.
//!
//! From source to a solution read by name:
//! ```
//! use brace_solvers::{Solver, Status, ipm::IpmSolver};
//! let src = "problem di {\n  horizon 2\n  mesh 50\n  integrator trapezoidal\n  \
//!            state x: vec[2]\n  control u: real init 0\n  dynamics { der(x) == [x[1], u] }\n  \
//!            at start: x == [0, 0]\n  at end: x == [1, 0]\n  minimize integral(u^2)\n}";
//! let compiled = brace_dsl::compile(src).unwrap();
//! let mut t = brace_dsl::transcribe::transcribe(&compiled.model).unwrap();
//! let mut solver = IpmSolver::default();
//! solver.set_option("print_level", "0").unwrap();
//! let s = solver.solve(&mut t.nlp, None).unwrap();
//! assert_eq!(s.status, Status::Optimal);
//! // 12 d^2 / T^3 = 1.5 for d = 1, T = 2, up to the piecewise-constant controls.
//! assert!((s.objective - 1.5).abs() < 1e-3);
//! let traj = t.trajectory(&compiled.model, &s.x);
//! assert_eq!(traj.states[0].name, "x");
//! assert!((traj.states[0].values[50][0] - 1.0).abs() < 1e-8);
//! assert_eq!(traj.controls[0].values.len(), 50);
//! ```

pub mod layout;
pub mod lower;
pub mod nlp;
pub mod readout;
pub mod robust;
pub mod stages;
pub mod warm;

use crate::check::ir::{Decl, Horizon, Init, Model};
use crate::diagnostics::Diagnostic;
use crate::eval::CompiledFunction;
use crate::graph::{Function, Sym};
pub use layout::Layout;
use lower::{Lowerer, Point};
pub use nlp::{StageTimes, TranscribedNlp, Violation};
use stages::{Builder, Dynamics};

/// A transcribed problem: the NLP and what is needed to read its solution.
pub struct Transcription {
    pub nlp: TranscribedNlp,
    pub layout: Layout,
    /// Whether the interval unknowns `w_k` are slopes of implicit dynamics.
    pub implicit: bool,
    /// How many entries of each `w_k` are slopes (and midpoints); the node controls'
    /// midpoint values (Hermite-Simpson), then robust auxiliaries follow them.
    pub slopes: usize,
    /// Where the node controls' Hermite-Simpson midpoint values start in each `w_k`.
    pub node_midpoints: usize,
    /// -1 for a maximisation (the NLP minimises the negated objective), else 1.
    pub objective_sign: f64,
    /// Time spent tracing, differentiating and compiling, in seconds.
    pub compile_seconds: f64,
    /// How the NLP holds robust gains (scaled by a decision radius, or eliminated).
    pub gains: robust::RobustGains,
}

/// Choices of the transcription that do not change the problem's solutions.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Solve robust gains that coefficient equations determine (a selection, as K_tau in
    /// the paper's eq. 29) and drop those equations; off keeps every coefficient
    /// equation and every gain a decision.
    pub eliminate_gains: bool,
    /// Overrides every robust block's norm smoothing eps.
    pub robust_eps: Option<f64>,
    /// Raises every robust block's norm smoothing eps to at least this (the first stage
    /// of the smoothing continuation, cli/continuation.rs). `None`: as the model says.
    pub robust_eps_floor: Option<f64>,
    /// The second stage of a lexicographic objective (`then minimize ... within tol`): its
    /// objective is minimised and the first one, in the NLP's minimising sign, is held at
    /// most this bound by one constraint row. `None` transcribes the first stage.
    pub first_objective_bound: Option<f64>,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            eliminate_gains: true,
            robust_eps: None,
            robust_eps_floor: None,
            first_objective_bound: None,
        }
    }
}

/// The bound on the first objective in the second stage of a lexicographic objective,
/// from the first stage's optimum in the NLP's minimising sign: it may get worse by
/// `within x max(|optimum|, 1)` (relative, or absolute near 0). `None` when the model has
/// no second stage.
pub fn first_objective_bound(model: &Model, optimum: f64) -> Option<f64> {
    let second = model.objective.second.as_ref()?;
    Some(optimum + second.within * optimum.abs().max(1.0))
}

/// Transcribes `model`; unsupported constructs are errors pointing at their source.
pub fn transcribe(model: &Model) -> Result<Transcription, Box<Diagnostic>> {
    transcribe_with(model, &Options::default())
}

/// [`transcribe`] with explicit [`Options`].
pub fn transcribe_with(model: &Model, options: &Options) -> Result<Transcription, Box<Diagnostic>> {
    let start = std::time::Instant::now();
    if model.intervals == 0 {
        return Err(Box::new(Diagnostic::error(
            model.span,
            "the mesh needs at least one interval",
        )));
    }
    let mut builder = Builder::new(model)?;
    builder.robust_eps = options.robust_eps;
    builder.robust_eps_floor = options.robust_eps_floor.unwrap_or(0.0);
    let layout = builder.layout;
    let mut stage_functions = vec![builder.defect()?];
    for i in 0..model.constraints.len() {
        stage_functions.push(builder.constraint(i)?);
    }
    let mut eliminated = Vec::with_capacity(model.robust.len());
    for (i, &aux) in builder.robust_aux.iter().enumerate() {
        let (stage, gains) = builder.robust(i, aux, options.eliminate_gains)?;
        stage_functions.push(stage);
        eliminated.push(gains);
    }
    let objective_sign = match options.first_objective_bound {
        None => {
            stage_functions.extend(builder.objective()?);
            model.objective.sense
        }
        Some(bound) => {
            let Some(second) = &model.objective.second else {
                return Err(Box::new(Diagnostic::error(
                    model.objective.span,
                    "a bound on the first objective needs a second stage (`then minimize ...`)",
                )));
            };
            stage_functions.extend(builder.objective_terms(second.sense, &second.expr)?);
            for mut first in builder.objective()? {
                first.bounds = Some((vec![f64::NEG_INFINITY], vec![bound]));
                first.label = "the first objective".into();
                first.span = Some(model.objective.span);
                first.shared_row = true;
                stage_functions.push(first);
            }
            second.sense
        }
    };
    let mut compiled = Vec::with_capacity(stage_functions.len());
    for s in stage_functions {
        let c = CompiledFunction::new(s.function.clone()).map_err(|e| {
            Box::new(Diagnostic::error(
                model.span,
                format!("cannot compile the stage function `{}`: {e}", s.label),
            ))
        })?;
        compiled.push((s, c));
    }
    let mut vars = variables(model, &builder)?;
    let gains = robust::RobustGains::new(&builder, &eliminated, options.eliminate_gains)?;
    gains.to_nlp(model, &layout, &mut vars.init);
    // Derived gains are computed from the other decisions: their fixed entries are fixed.
    let control_offsets = lower::offsets_of(&model.controls);
    for (id, entry) in gains.fixed() {
        for k in 0..model.intervals {
            let col = layout.u(k) + control_offsets[id.0] + entry;
            vars.lower[col] = 0.0;
            vars.upper[col] = 0.0;
            vars.init[col] = 0.0;
        }
    }
    let blocks = nlp::Blocks {
        nx: layout.point(),
        nu: layout.nu,
        nw: layout.nw,
        nv: layout.nv,
        intervals: layout.intervals,
        x: Box::new(move |k| layout.x(k)),
        u: Box::new(move |k| layout.u(k)),
        w: Box::new(move |k| layout.w(k)),
        vars: layout.vars(),
    };
    let nlp = TranscribedNlp::assemble(vars, &blocks, compiled);
    Ok(Transcription {
        nlp,
        layout,
        implicit: builder.dynamics == Dynamics::Implicit,
        slopes: builder.slopes,
        node_midpoints: builder.node_midpoints,
        objective_sign: objective_sign.sign(),
        compile_seconds: start.elapsed().as_secs_f64(),
        gains,
    })
}

/// The horizon length at the initial guess (within the final time's bounds).
pub fn initial_horizon(model: &Model) -> f64 {
    match model.horizon {
        Horizon::Fixed(t) => t,
        Horizon::Free(id) => {
            let d = &model.vars[id.0];
            initial_guess(model, d, &[])
                .map(|g| g(0.0, 1.0))
                .ok()
                .and_then(|v| v.first().copied())
                .map_or(1.0, |g| g.clamp(d.lower.data[0], d.upper.data[0]))
        }
    }
}

/// A declaration's initial guess as a function of the time `t` and the fraction
/// `s = t / T` of the horizon; an expression guess is traced once, with the robots
/// loaded (a guess may call robot functions, e.g. a static balance).
type Guess = Box<dyn Fn(f64, f64) -> Vec<f64>>;

fn initial_guess(
    model: &Model,
    d: &Decl,
    robots: &[crate::robot::Model],
) -> Result<Guess, Box<Diagnostic>> {
    let n = d.shape.len();
    let fill = move |v: Vec<f64>| {
        if v.len() == 1 { vec![v[0]; n] } else { v }
    };
    Ok(match &d.init {
        Init::Const(v) => {
            let v = fill(v.data.clone());
            Box::new(move |_, _| v.clone())
        }
        Init::Linspace(a, b) => {
            let (a, b) = (fill(a.data.clone()), fill(b.data.clone()));
            Box::new(move |_, s| a.iter().zip(&b).map(|(a, b)| a + (b - a) * s).collect())
        }
        Init::OfTime(e) => {
            let mut failure = None;
            let f = Function::trace("init", &[("t", 1)], |args| {
                let mut lower = Lowerer::new(
                    model,
                    Point {
                        x: &[],
                        u: None,
                        vars: &[],
                        t: args[0][0],
                        der: None,
                        disturbance: None,
                        robots,
                    },
                );
                match lower.lower(e) {
                    Ok(v) => v.data,
                    Err(err) => {
                        failure = Some(err);
                        vec![Sym::constant(0.0)]
                    }
                }
            });
            if let Some(err) = failure {
                return Err(err);
            }
            let f = f.map_err(|err| {
                Box::new(Diagnostic::error(d.span, format!("initial guess: {err}")))
            })?;
            Box::new(move |t, _| fill(f.eval(&[t])))
        }
    })
}

/// Bounds, initial point and names of every decision.
fn variables(model: &Model, builder: &Builder) -> Result<nlp::Variables, Box<Diagnostic>> {
    let layout = builder.layout;
    let n = layout.len();
    let mut lower = vec![f64::NEG_INFINITY; n];
    let mut upper = vec![f64::INFINITY; n];
    let mut init = vec![0.0; n];
    let mut names = vec![String::new(); n];
    let horizon = initial_horizon(model);
    let big_n = model.intervals;
    let entry_name = |d: &Decl, i: usize| {
        if d.shape.len() == 1 {
            d.name.clone()
        } else {
            format!("{}[{i}]", d.name)
        }
    };
    let mut place = |decls: &[Decl],
                     guesses: &[Guess],
                     start: usize,
                     k: Option<usize>|
     -> Result<(), Box<Diagnostic>> {
        let mut offset = start;
        let s = k.map_or(0.0, |k| k as f64 / big_n as f64);
        for (d, guess) in decls.iter().zip(guesses) {
            let values = guess(s * horizon, s);
            for i in 0..d.shape.len() {
                lower[offset + i] = d.lower.data[i];
                upper[offset + i] = d.upper.data[i];
                init[offset + i] = values[i].clamp(d.lower.data[i], d.upper.data[i]);
                names[offset + i] = match k {
                    Some(k) => format!("{} at k = {k}", entry_name(d, i)),
                    None => entry_name(d, i),
                };
            }
            offset += d.shape.len();
        }
        Ok(())
    };
    let guesses = |decls: &[Decl]| -> Result<Vec<Guess>, Box<Diagnostic>> {
        decls
            .iter()
            .map(|d| initial_guess(model, d, &builder.robots))
            .collect()
    };
    let (states, controls, nodes, vars) = (
        guesses(&model.states)?,
        guesses(&model.controls)?,
        guesses(&model.node_controls)?,
        guesses(&model.vars)?,
    );
    for k in 0..=big_n {
        place(&model.states, &states, layout.x(k), Some(k))?;
        place(&model.node_controls, &nodes, layout.c(k), Some(k))?;
        if k < big_n {
            place(&model.controls, &controls, layout.u(k), Some(k))?;
        }
    }
    place(&model.vars, &vars, layout.vars(), None)?;
    // Hermite-Simpson midpoint values of the node controls: bounds and guess of the control
    // at the interval's middle.
    if model.integrator.has_midpoint() {
        for k in 0..big_n {
            let s = (k as f64 + 0.5) / big_n as f64;
            let mut offset = layout.w(k) + builder.node_midpoints;
            for (d, guess) in model.node_controls.iter().zip(&nodes) {
                let values = guess(s * horizon, s);
                for i in 0..d.shape.len() {
                    lower[offset + i] = d.lower.data[i];
                    upper[offset + i] = d.upper.data[i];
                    init[offset + i] = values[i].clamp(d.lower.data[i], d.upper.data[i]);
                    names[offset + i] = format!("midpoint of {} on interval {k}", entry_name(d, i));
                }
                offset += d.shape.len();
            }
        }
    }
    // Interval unknowns of implicit dynamics: slopes from the initial states' differences,
    // the midpoint state (Hermite-Simpson) as their average, within the state bounds.
    let h = horizon / big_n as f64;
    let nx = layout.nx;
    for k in 0..big_n {
        for (j, block) in builder.w_blocks().into_iter().enumerate() {
            let midpoint = j == 3;
            for i in 0..nx {
                let (a, b) = (init[layout.x(k) + i], init[layout.x(k + 1) + i]);
                let col = layout.w(k) + block.start + i;
                names[col] = format!(
                    "{} of {} on interval {k}",
                    if midpoint { "midpoint" } else { "slope" },
                    builder.state_entry(i)
                );
                if midpoint {
                    lower[col] = lower[layout.x(k) + i];
                    upper[col] = upper[layout.x(k) + i];
                    init[col] = 0.5 * (a + b);
                } else {
                    init[col] = (b - a) / h;
                }
            }
        }
    }
    // Robust auxiliaries (bounds on coefficients' magnitudes) are non-negative.
    for k in 0..big_n {
        for (b, (&start, block)) in builder.robust_aux.iter().zip(&model.robust).enumerate() {
            for i in 0..robust::auxiliaries(block) {
                let col = layout.w(k) + start + i;
                names[col] = format!("bound {i} of robust block {b} on interval {k}");
                lower[col] = 0.0;
            }
        }
    }
    Ok(nlp::Variables {
        n,
        lower,
        upper,
        init,
        names,
    })
}
