//! The compute pass of `solver = "residual"`: the residual's model terms and, for each
//! contact or fault, the torque it excites, evaluated by the `[define]` language over
//! the robot's built-ins (`M`, `S`, `g`, `T`, `U`, `J_point`, `p_point`: exact without
//! a state, numbers at one), then the detection and isolation verdicts and the time
//! response.
//!
//! - Momentum residual r = K_I (p(t) − ∫₀ᵗ(τ + Sᵀq̇ − g + r) ds − p(0)), p = M q̇, with
//!   S the Christoffel factorization (Ṁ = S + Sᵀ, so ṗ = τ + τ_ext + Sᵀq̇ − g): it
//!   realizes the filter ṙ = K_I (τ_ext − r).
//! - Energy residual r_E = k_E (E(t) − ∫₀ᵗ(q̇ᵀτ + r_E) ds − E(0)), E = T + U: the
//!   filter ṙ_E = k_E (q̇ᵀτ_ext − r_E), excited by the contact power q̇ᵀτ_ext = v_cᵀF.
//! - A contact force F at a point of link k: τ_ext = J_kᵀ F, J_k the point's positional
//!   Jacobian, whose columns after k are zero: the last non-zero residual component j
//!   places the contact on a link ≥ j (isolated correctly when j = k).
//! - A step at t_c: r_i(t) = (1 − e^{−k_i (t − t_c)}) τ_ext,i, 63.2 % at t_c + 1/k_i.

use super::input::{ForceFrame, ResidualCase, ResidualInput, ResidualKind, Source};
use crate::algorithms::residual::{self as sim, SimOptions, SimSource, Simulated};
use crate::define::{Builtins, DefValue, DefineError, Definition, Evaluation};

/// A component of a residual: zero, non-zero at the state, or a non-zero expression.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Component {
    Zero,
    NonZero,
    /// An exact expression that is not identically zero (zero only for special values).
    Expression,
}

/// The verdicts on one case.
#[derive(Clone, Debug, PartialEq)]
pub struct Isolation {
    /// One per joint: the momentum residual's components at steady state (τ_ext).
    pub components: Vec<Component>,
    /// The last non-zero component (1-based), `None` when nothing is detected.
    pub last: Option<usize>,
    /// Contact on link k / fault on joint k: whether the residual pattern places it
    /// right (`None`: not detected).
    pub correct: Option<bool>,
    /// The energy residual's excitation q̇ᵀτ_ext is non-zero.
    pub energy: Option<Component>,
}

/// One case's results.
#[derive(Clone, Debug)]
pub struct CaseOut {
    /// The force in the base frame and the point's Jacobian (contacts only).
    pub force: Option<Evaluation>,
    pub jacobian: Option<Evaluation>,
    /// τ_ext = J_kᵀ F, or the fault's generalized force.
    pub tau: Evaluation,
    /// K_I τ_ext: ṙ just after the step (r = 0 before it).
    pub rdot: Evaluation,
    /// q̇ᵀτ_ext (with the energy residual).
    pub power: Option<Evaluation>,
    pub verdict: Isolation,
    pub sim: Option<Simulated>,
}

/// The residual terms and every case.
#[derive(Clone, Debug)]
pub struct ResidualOutcome {
    /// M q̇, Sᵀq̇, g, β = g − Sᵀq̇.
    pub p: Evaluation,
    pub st_qdot: Evaluation,
    pub g: Evaluation,
    pub beta: Evaluation,
    /// E = T + U (with the energy residual).
    pub energy: Option<Evaluation>,
    pub cases: Vec<CaseOut>,
    /// One per `estimates` entry.
    pub estimates: Vec<sim::Estimate>,
}

/// Why the run failed.
#[derive(Debug)]
pub enum ResidualError {
    /// A generated definition failed (the message names the quantity).
    Define {
        case: Option<String>,
        error: Box<DefineError>,
    },
    Simulation {
        case: String,
        error: sim::ResidualSimError,
    },
}

impl std::fmt::Display for ResidualError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ResidualError::Define {
                case: Some(c),
                error,
            } => {
                write!(f, "case `{c}`: {} (in `{}`)", error.message, error.text)
            }
            ResidualError::Define { case: None, error } => {
                write!(
                    f,
                    "the residual terms: {} (in `{}`)",
                    error.message, error.text
                )
            }
            ResidualError::Simulation { case, error } => write!(f, "case `{case}`: {error}"),
        }
    }
}

const TERMS: &[(&str, &str)] = &[
    ("rs_p", "M*qdot"),
    ("rs_STq", "S'*qdot"),
    ("rs_g", "g"),
    ("rs_beta", "g - S'*qdot"),
];

fn column(xs: &[String]) -> String {
    format!("[{}]", xs.join("; "))
}

/// `diag(K_I)` as the language reads it.
fn gain_matrix(input: &ResidualInput) -> String {
    let ks: Vec<String> = input.gain.iter().map(|k| k.text.clone()).collect();
    format!("diag({})", column(&ks))
}

/// The definitions of one case (names `rs_<what>_<i>`).
fn case_defs(input: &ResidualInput, case: &ResidualCase, i: usize) -> Vec<Definition> {
    let name = |what: &str| format!("rs_{what}_{i}");
    let mut d = Vec::new();
    match &case.source {
        Source::Contact {
            link,
            point,
            force,
            frame,
        } => {
            let dim = if input.planar { 2 } else { 3 };
            let pt: Vec<String> = point[..dim].iter().map(|x| x.text.clone()).collect();
            let f: Vec<String> = force.iter().map(|x| x.text.clone()).collect();
            let f = match frame {
                ForceFrame::Base => column(&f),
                ForceFrame::Link => format!("{}*{}", rotation(*link, dim), column(&f)),
            };
            d.push(Definition::new(&name("F"), &f));
            d.push(Definition::new(
                &name("J"),
                &format!("J_point({link}, {})", column(&pt)),
            ));
            d.push(Definition::new(
                &name("tau"),
                &format!("{}'*{}", name("J"), name("F")),
            ));
        }
        Source::Fault { joint, torque } => {
            let v: Vec<String> = (1..=input.n)
                .map(|j| {
                    if j == *joint {
                        torque.text.clone()
                    } else {
                        "0".into()
                    }
                })
                .collect();
            d.push(Definition::new(&name("tau"), &column(&v)));
        }
    }
    d.push(Definition::new(
        &name("rdot"),
        &format!("{}*{}", gain_matrix(input), name("tau")),
    ));
    if input.kinds.contains(&ResidualKind::Energy) {
        d.push(Definition::new(
            &name("power"),
            &format!("qdot'*{}", name("tau")),
        ));
    }
    d
}

/// The rotation of the frame of `link` in the base frame, from points of the link:
/// column j = p_point(link, e_j) − p_point(link, 0).
fn rotation(link: usize, dim: usize) -> String {
    let unit = |j: usize| {
        let v: Vec<String> = (0..dim)
            .map(|i| if i == j { "1".into() } else { "0".into() })
            .collect();
        column(&v)
    };
    let zero = unit(dim);
    let cols: Vec<String> = (0..dim)
        .map(|j| format!("p_point({link}, {}) - p_point({link}, {zero})", unit(j)))
        .collect();
    format!("[{}]", cols.join(", "))
}

fn evaluate(
    defs: &[Definition],
    robot: &dyn Builtins,
    case: Option<&str>,
) -> Result<Vec<Evaluation>, ResidualError> {
    crate::define::evaluate(defs, robot).map_err(|error| ResidualError::Define {
        case: case.map(str::to_string),
        error: Box::new(error),
    })
}

/// Runs every pass at the robot `robot` (exact, or numeric at the input's state).
pub fn run(input: &ResidualInput, robot: &dyn Builtins) -> Result<ResidualOutcome, ResidualError> {
    let mut defs: Vec<Definition> = TERMS.iter().map(|(k, v)| Definition::new(k, v)).collect();
    if input.kinds.contains(&ResidualKind::Energy) {
        defs.push(Definition::new("rs_E", "T + U"));
    }
    let mut terms = evaluate(&defs, robot, None)?.into_iter();
    let mut next = || terms.next().expect("one evaluation per definition");
    let (p, st_qdot, g, beta) = (next(), next(), next(), next());
    let energy = input.kinds.contains(&ResidualKind::Energy).then(&mut next);
    let mut cases = Vec::with_capacity(input.cases.len());
    for (i, case) in input.cases.iter().enumerate() {
        cases.push(one_case(input, case, i, robot)?);
    }
    let estimates = match &input.state {
        Some(state) => input
            .estimates
            .iter()
            .map(|e| estimate(input, e, state))
            .collect(),
        None => Vec::new(),
    };
    Ok(ResidualOutcome {
        p,
        st_qdot,
        g,
        beta,
        energy,
        cases,
        estimates,
    })
}

/// F̂ = (J_kᵀ)# r at the given point, or with the point along the link that explains r best.
fn estimate(
    input: &ResidualInput,
    e: &super::input::EstimateInput,
    state: &super::input::ResidualState,
) -> sim::Estimate {
    let q = nalgebra::DVector::from_column_slice(&state.q);
    let r = nalgebra::DVector::from_column_slice(&e.residual);
    let dim = if input.planar { 2 } else { 3 };
    match e.point {
        Some(p) => sim::estimate_at(&state.model, &q, e.link - 1, p, &r, dim),
        None => sim::estimate_point(&state.model, &q, e.link - 1, e.length, &r, dim),
    }
}

fn one_case(
    input: &ResidualInput,
    case: &ResidualCase,
    i: usize,
    robot: &dyn Builtins,
) -> Result<CaseOut, ResidualError> {
    let out = evaluate(&case_defs(input, case, i), robot, Some(&case.name))?;
    let get = |what: &str| {
        let key = format!("rs_{what}_{i}");
        out.iter().find(|e| e.name == key).cloned()
    };
    let tau = get("tau").expect("defined for every case");
    let power = get("power");
    let verdict = verdict(input, case, &tau, power.as_ref());
    let sim = match (&input.sim, &input.state) {
        (Some(opts), Some(state)) => Some(simulate(input, case, opts, state)?),
        _ => None,
    };
    Ok(CaseOut {
        force: get("F"),
        jacobian: get("J"),
        rdot: get("rdot").expect("defined for every case"),
        tau,
        power,
        verdict,
        sim,
    })
}

/// Zero / non-zero of every entry: exact entries by their form, numbers against `tol`.
pub fn components(e: &Evaluation, tol: f64) -> Vec<Component> {
    match &e.value {
        DefValue::Exact { value, at_state } => match at_state {
            Some(m) => m.iter().map(|x| numeric_component(*x, tol)).collect(),
            None => value
                .entries
                .iter()
                .map(|x| {
                    if x.is_zero() {
                        Component::Zero
                    } else {
                        Component::Expression
                    }
                })
                .collect(),
        },
        DefValue::Numeric(m) => m.iter().map(|x| numeric_component(*x, tol)).collect(),
    }
}

fn numeric_component(x: f64, tol: f64) -> Component {
    if x.abs() <= tol {
        Component::Zero
    } else {
        Component::NonZero
    }
}

/// Detection (any non-zero component) and isolation (the last non-zero component j:
/// a contact on link k is placed right when j = k; a fault on joint k when only k shows).
fn verdict(
    input: &ResidualInput,
    case: &ResidualCase,
    tau: &Evaluation,
    power: Option<&Evaluation>,
) -> Isolation {
    let components = components(tau, input.tolerance);
    let nonzero = |c: &Component| *c != Component::Zero;
    let last = components.iter().rposition(nonzero).map(|j| j + 1);
    let correct = last.map(|j| match &case.source {
        Source::Contact { link, .. } => j == *link,
        Source::Fault { joint, .. } => {
            j == *joint && components.iter().filter(|c| nonzero(c)).count() == 1
        }
    });
    let energy = power.map(|p| components_of_scalar(p, input.tolerance));
    Isolation {
        components,
        last,
        correct,
        energy,
    }
}

fn components_of_scalar(e: &Evaluation, tol: f64) -> Component {
    components(e, tol)
        .first()
        .copied()
        .unwrap_or(Component::Zero)
}

/// The simulated response of one case (numeric state only).
fn simulate(
    input: &ResidualInput,
    case: &ResidualCase,
    opts: &super::input::SimInput,
    state: &super::input::ResidualState,
) -> Result<Simulated, ResidualError> {
    let source = match &case.source {
        Source::Contact {
            link,
            point,
            force,
            frame,
        } => SimSource::Contact {
            body: link - 1,
            point: [point[0].value, point[1].value, point[2].value],
            force: force.iter().map(|f| f.value).collect(),
            in_link: *frame == ForceFrame::Link,
        },
        Source::Fault { joint, torque } => SimSource::Fault {
            joint: joint - 1,
            torque: torque.value,
        },
    };
    let gains: Vec<f64> = input.gain.iter().map(|k| k.value).collect();
    let k_min = gains.iter().copied().fold(f64::INFINITY, f64::min);
    let qd = if opts.from_rest {
        vec![0.0; input.n]
    } else {
        state.qd.clone()
    };
    let sim_opts = SimOptions {
        gains,
        energy_gain: input.energy_gain.value,
        t_contact: case.time,
        horizon: opts.horizon.unwrap_or(case.time + 5.0 / k_min),
        compensated: opts.law == super::input::SimulatedLaw::Compensated,
        rtol: opts.rtol,
    };
    sim::simulate(&state.model, &state.q, &qd, &source, &sim_opts).map_err(|error| {
        ResidualError::Simulation {
            case: case.name.clone(),
            error,
        }
    })
}
