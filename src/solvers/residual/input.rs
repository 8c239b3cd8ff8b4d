//! The input pass of `solver = "residual"`: `[residual]` read into a typed [`ResidualInput`]
//! (the residual kinds, the gains K_I and k_E, the contacts and faults, the simulation
//! options), every keyword, range and length checked here with the file, the key and a
//! hint. The only file of the solver that builds an [`InputError`].

use std::collections::HashMap;

use crate::error::InputError;
use crate::model::RobotModel;
use crate::problem::residual::{
    ContactDecl, EstimateDecl, FaultDecl, ResidualSection, ResidualSimulation,
};
use crate::problem::{Bound, Env, Name, Num, NumOrVec, Problem, Raw};
use crate::symbolic::Var;

/// A residual of the course.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ResidualKind {
    /// r = K_I (p(t) − ∫(τ + Sᵀq̇ − g + r) dt − p(0)), p = M q̇: ṙ = K_I (τ_ext − r).
    Momentum,
    /// r_E = k_E (E(t) − ∫(q̇ᵀτ + r_E) dt − E(0)), E = T + U: ṙ_E = k_E (q̇ᵀτ_ext − r_E).
    Energy,
}

impl ResidualKind {
    pub const ALL: &'static [(&'static str, ResidualKind)] = &[
        ("momentum", ResidualKind::Momentum),
        ("energy", ResidualKind::Energy),
    ];
}

/// The frame a contact force is written in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ForceFrame {
    Base,
    /// The frame of the link hit (planar: x along the link).
    Link,
}

impl ForceFrame {
    pub const ALL: &'static [(&'static str, ForceFrame)] =
        &[("base", ForceFrame::Base), ("link", ForceFrame::Link)];
}

/// The torque applied in the simulation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SimulatedLaw {
    /// τ = c + g − τ_ext: the contact is compensated, q̈ = 0.
    Compensated,
    /// τ = g(q): the robot moves under the contact force.
    Gravity,
}

impl SimulatedLaw {
    pub const ALL: &'static [(&'static str, SimulatedLaw)] = &[
        ("compensated", SimulatedLaw::Compensated),
        ("gravity", SimulatedLaw::Gravity),
    ];
}

/// A value as the [define] language reads it (its text) and its number in this run.
#[derive(Clone, Debug, PartialEq)]
pub struct Given {
    pub text: String,
    pub value: f64,
}

/// What hits the robot.
#[derive(Clone, Debug, PartialEq)]
pub enum Source {
    /// A force on link `link` (1-based) at `point` (link frame), in `frame`.
    Contact {
        link: usize,
        point: Vec<Given>,
        force: Vec<Given>,
        frame: ForceFrame,
    },
    /// An extra generalized force on joint `joint` (1-based).
    Fault { joint: usize, torque: Given },
}

/// One contact or fault to assess.
#[derive(Clone, Debug, PartialEq)]
pub struct ResidualCase {
    /// The report section (`contact1`, `fault1`, or the file's `name`).
    pub name: String,
    pub source: Source,
    /// The instant of the step [s].
    pub time: f64,
}

/// A force (and point) to estimate from residual values (numeric state only).
#[derive(Clone, Debug, PartialEq)]
pub struct EstimateInput {
    pub name: String,
    /// 1-based.
    pub link: usize,
    /// The point in the link frame; `None`: estimated on 0 ≤ x ≤ `length`.
    pub point: Option<[f64; 3]>,
    pub length: f64,
    pub residual: Vec<f64>,
}

/// The numeric state and model (a run with `[configuration]`).
#[derive(Clone, Debug)]
pub struct ResidualState {
    pub model: RobotModel,
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    /// The numbers of q, q̇, q̈, t and the symbols, for the [define] robot.
    pub values: HashMap<Var, f64>,
}

/// `[residual.simulation]`, checked.
#[derive(Clone, Debug, PartialEq)]
pub struct SimInput {
    pub horizon: Option<f64>,
    pub law: SimulatedLaw,
    pub from_rest: bool,
    pub rtol: f64,
}

/// The typed input.
#[derive(Clone, Debug)]
pub struct ResidualInput {
    pub n: usize,
    pub planar: bool,
    pub kinds: Vec<ResidualKind>,
    /// The diagonal of K_I.
    pub gain: Vec<Given>,
    pub energy_gain: Given,
    pub tolerance: f64,
    pub cases: Vec<ResidualCase>,
    pub estimates: Vec<EstimateInput>,
    /// `None`: no state, the residual terms are exact.
    pub state: Option<ResidualState>,
    pub sim: Option<SimInput>,
}

fn err(
    p: &Problem,
    key: &str,
    span: std::ops::Range<usize>,
    msg: String,
    hint: &str,
) -> InputError {
    p.error(key, span, msg, Some(hint.to_string()))
}

/// A keyword of `ALL`, or an error that lists them.
pub fn keyword<K: Copy>(
    p: &Problem,
    all: &[(&str, K)],
    name: &Name,
    key: &str,
    what: &str,
) -> Result<K, InputError> {
    let s = name.get_ref();
    if let Some((_, k)) = all.iter().find(|(n, _)| n == s) {
        return Ok(*k);
    }
    let names: Vec<&str> = all.iter().map(|(n, _)| *n).collect();
    let msg = format!("unknown {what} `{}`", crate::problem::value::echo(s));
    Err(err(
        p,
        key,
        name.span(),
        msg,
        &format!("use one of: {}", names.join(", ")),
    ))
}

/// The text [define] reads for a value (parenthesized) and its number.
fn quantity(env: &Env, n: &Num, key: &str) -> Result<Given, InputError> {
    let value = env.num(n, key)?;
    let text = match &n.raw {
        Raw::Number(v) => format!("{v:?}"),
        Raw::Text(s) => format!("({s})"),
    };
    Ok(Given { text, value })
}

fn positive(env: &Env, n: &Num, key: &str, what: &str) -> Result<Given, InputError> {
    env.bounded(n, key, what, Bound::Positive)?;
    quantity(env, n, key)
}

/// Reads and checks the file; `env` binds every symbol (its value or a probe); the
/// state is read when the file has a `[configuration]`.
pub fn read(env: &Env) -> Result<ResidualInput, InputError> {
    let p = env.problem;
    p.reject_unused(&["robot", "configuration", "residual"])?;
    let robot = p.require(&p.doc.robot, "robot")?;
    let sec = p.require(&p.doc.residual, "residual")?;
    let n = robot.links.get_ref().len();
    let planar = robot.kind.get_ref() == "planar";
    let kinds = kinds(p, sec)?;
    let gain = gains(env, sec, n)?;
    let (energy_gain, tolerance) = energy_and_tolerance(env, sec, &gain)?;
    let state = match &p.doc.configuration {
        Some(_) => Some(state(env, robot, n)?),
        None => None,
    };
    let cases = cases(env, sec, n, planar)?;
    let estimates = estimates(env, sec, n, planar, state.is_some())?;
    check_cases(p, &cases, &estimates)?;
    let sim = match &sec.simulation {
        Some(s) => Some(simulation(env, s, state.is_some())?),
        None => None,
    };
    Ok(ResidualInput {
        n,
        planar,
        kinds,
        gain,
        energy_gain,
        tolerance,
        cases,
        estimates,
        state,
        sim,
    })
}

/// k_E (default: the first entry of K_I) and the detection tolerance (default 1e-9).
fn energy_and_tolerance(
    env: &Env,
    sec: &ResidualSection,
    gain: &[Given],
) -> Result<(Given, f64), InputError> {
    let what = "the energy residual gain k_E";
    let energy_gain = match &sec.energy_gain {
        Some(k) => positive(env, k, "residual.energy_gain", what)?,
        None => gain[0].clone(),
    };
    let tolerance = match &sec.tolerance {
        Some(t) => {
            let what = "the detection tolerance";
            env.bounded(t, "residual.tolerance", what, Bound::Positive)?
        }
        None => 1e-9,
    };
    Ok((energy_gain, tolerance))
}

/// Names unique, and something to assess.
fn check_cases(
    p: &Problem,
    cases: &[ResidualCase],
    estimates: &[EstimateInput],
) -> Result<(), InputError> {
    let names = cases.iter().map(|c| &c.name);
    unique(p, names.chain(estimates.iter().map(|e| &e.name)))?;
    if cases.is_empty() && estimates.is_empty() {
        return Err(p.key_error(
            "residual.contacts",
            "[residual] names no contact, fault or estimate",
            Some("add contacts = [{ link = 2, point = 0.5, force = [0, 1] }] or faults = [{ joint = 1, torque = 2 }]"),
        ));
    }
    Ok(())
}

fn kinds(p: &Problem, sec: &ResidualSection) -> Result<Vec<ResidualKind>, InputError> {
    let Some(list) = &sec.kind else {
        return Ok(vec![ResidualKind::Momentum]);
    };
    let mut out = Vec::new();
    for (i, name) in list.get_ref().iter().enumerate() {
        let k = keyword(
            p,
            ResidualKind::ALL,
            name,
            &format!("residual.kind[{i}]"),
            "residual kind",
        )?;
        if !out.contains(&k) {
            out.push(k);
        }
    }
    if out.is_empty() {
        let hint = "give momentum, energy or both";
        return Err(err(
            p,
            "residual.kind",
            list.span(),
            "names no residual".into(),
            hint,
        ));
    }
    Ok(out)
}

/// The diagonal of K_I: one value for all joints, or one per joint; every entry > 0.
fn gains(env: &Env, sec: &ResidualSection, n: usize) -> Result<Vec<Given>, InputError> {
    let p = env.problem;
    let what = "the residual gain K_I";
    match &sec.gain {
        None => Err(p.key_error(
            "residual.gain",
            "the residual needs its gain K_I",
            Some("add gain = 10 (K_I = 10 I) or one value per joint, each > 0"),
        )),
        Some(NumOrVec::One(k)) => Ok(vec![positive(env, k, "residual.gain", what)?; n]),
        Some(NumOrVec::Many(ks, span)) => {
            if ks.len() != n {
                let msg = format!("has {} entries, expected {n} (one per joint)", ks.len());
                let hint = "give one value for K_I = k I, or the diagonal of K_I";
                return Err(err(p, "residual.gain", span.clone(), msg, hint));
            }
            ks.iter()
                .enumerate()
                .map(|(i, k)| positive(env, k, &format!("residual.gain[{i}]"), what))
                .collect()
        }
    }
}

/// The numeric model and the numbers of the state.
fn state(
    env: &Env,
    robot: &crate::problem::robot::RobotSection,
    n: usize,
) -> Result<ResidualState, InputError> {
    let c = env.problem.doc.configuration.as_ref().expect("checked");
    let model = crate::problem::robot::build(env, robot)?;
    let q = env.vec(&c.q, "configuration.q", Some(n))?;
    let qd = match &c.qdot {
        Some(v) => env.vec(v, "configuration.qdot", Some(n))?,
        None => vec![0.0; n],
    };
    let mut values: HashMap<Var, f64> = env
        .values
        .iter()
        .map(|(k, v)| (Var::param(k), *v))
        .collect();
    for i in 0..n {
        let j = i as u16 + 1;
        values.insert(Var::q(j), q[i]);
        values.insert(Var::qd(j), qd[i]);
        values.insert(Var::qdd(j), 0.0);
    }
    values.insert(Var::free("t"), 0.0);
    Ok(ResidualState {
        model,
        q,
        qd,
        values,
    })
}

/// Every contact and fault, in the file's order (contacts first).
fn cases(
    env: &Env,
    sec: &ResidualSection,
    n: usize,
    planar: bool,
) -> Result<Vec<ResidualCase>, InputError> {
    let mut out = Vec::new();
    for (i, c) in sec.contacts.iter().enumerate() {
        out.push(contact(env, c, i, n, planar)?);
    }
    for (i, f) in sec.faults.iter().enumerate() {
        out.push(fault(env, f, i, n)?);
    }
    Ok(out)
}

/// Every case and estimate names its own report section.
fn unique<'a>(p: &Problem, names: impl Iterator<Item = &'a String>) -> Result<(), InputError> {
    let mut seen: Vec<&str> = Vec::new();
    for n in names {
        if seen.contains(&n.as_str()) {
            let msg = format!("two cases are named `{n}`");
            return Err(p.key_error(
                "residual.contacts",
                msg,
                Some("give each case its own name"),
            ));
        }
        seen.push(n);
    }
    Ok(())
}

/// A 1-based index in 1..=n.
fn index(env: &Env, v: &Num, key: &str, n: usize, what: &str) -> Result<usize, InputError> {
    let x = env.num(v, key)?;
    if x.fract() != 0.0 || x < 1.0 || x > n as f64 {
        let msg = format!(
            "{what} {} does not exist: the robot has {n} joints",
            v.echo()
        );
        let hint = format!("give a whole number from 1 to {n}");
        return Err(err(env.problem, key, v.span.clone(), msg, &hint));
    }
    Ok(x as usize)
}

/// Sections of the report a case may not take the name of.
const RESERVED: &[&str] = &["residual", "define", "expect"];

fn name_of(
    name: &Option<Name>,
    default: String,
    env: &Env,
    key: &str,
) -> Result<String, InputError> {
    let Some(n) = name else { return Ok(default) };
    let s = n.get_ref();
    let ident = s.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
        && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    if !ident || RESERVED.contains(&s.as_str()) {
        let msg = format!(
            "`{}` is not a free section name",
            crate::problem::value::echo(s)
        );
        return Err(err(
            env.problem,
            key,
            n.span(),
            msg,
            "use a letter, then letters, digits or `_`",
        ));
    }
    Ok(s.clone())
}

fn time(env: &Env, t: &Option<Num>, key: &str) -> Result<f64, InputError> {
    match t {
        Some(t) => env.bounded(t, key, "the instant of the step", Bound::NonNegative),
        None => Ok(0.0),
    }
}

fn contact(
    env: &Env,
    c: &ContactDecl,
    i: usize,
    n: usize,
    planar: bool,
) -> Result<ResidualCase, InputError> {
    let key = format!("residual.contacts[{i}]");
    let p = env.problem;
    let link = index(env, &c.link, &format!("{key}.link"), n, "the link")?;
    let dim = if planar { 2 } else { 3 };
    let point = point(env, &c.point, &format!("{key}.point"), planar, link)?;
    let force_key = format!("{key}.force");
    let xs = c.force.get_ref();
    if xs.len() != dim {
        let msg = format!(
            "has {} entries, expected {dim} (a force in the plane of motion)",
            xs.len()
        );
        return Err(err(
            p,
            &force_key,
            c.force.span(),
            msg,
            "give the force's components [N]",
        ));
    }
    let force = xs
        .iter()
        .enumerate()
        .map(|(j, x)| quantity(env, x, &format!("{force_key}[{j}]")))
        .collect::<Result<Vec<_>, _>>()?;
    let frame = match &c.frame {
        Some(f) => keyword(p, ForceFrame::ALL, f, &format!("{key}.frame"), "frame")?,
        None => ForceFrame::Base,
    };
    Ok(ResidualCase {
        name: name_of(
            &c.name,
            format!("contact{}", i + 1),
            env,
            &format!("{key}.name"),
        )?,
        source: Source::Contact {
            link,
            point,
            force,
            frame,
        },
        time: time(env, &c.time, &format!("{key}.time"))?,
    })
}

/// The contact point in the link frame, 3 entries; planar: on the link, 0 ≤ x ≤ length
/// when the link has a positive length.
fn point(
    env: &Env,
    pv: &NumOrVec,
    key: &str,
    planar: bool,
    link: usize,
) -> Result<Vec<Given>, InputError> {
    let p = env.problem;
    let xs: Vec<&Num> = match pv {
        NumOrVec::One(x) if planar => vec![x],
        NumOrVec::Many(v, _) if v.len() == 2 && planar => v.iter().collect(),
        NumOrVec::Many(v, _) if v.len() == 3 && !planar => v.iter().collect(),
        other => {
            let want = if planar {
                "a distance along the link or a 2-vector"
            } else {
                "a 3-vector"
            };
            let msg = format!("the contact point is {want} in the link frame");
            return Err(err(
                p,
                key,
                other.span(),
                msg,
                "give the point's coordinates [m]",
            ));
        }
    };
    let mut out = xs
        .iter()
        .enumerate()
        .map(|(j, x)| quantity(env, x, &format!("{key}[{j}]")))
        .collect::<Result<Vec<_>, _>>()?;
    while out.len() < 3 {
        out.push(Given {
            text: "0".into(),
            value: 0.0,
        });
    }
    // A point or a length written with free symbols has no number to check here.
    if planar && !env.uses_probes(xs[0]) && !length_uses_probes(env, link) {
        let l = link_length(env, link)?;
        on_link(env, pv, key, link, l, out[0].value)?;
    }
    Ok(out)
}

fn length_uses_probes(env: &Env, link: usize) -> bool {
    let robot = env.problem.doc.robot.as_ref().expect("checked");
    let spec = robot.links.get_ref()[link - 1].get_ref();
    spec.length.as_ref().is_some_and(|l| env.uses_probes(l))
}

/// The length of a planar link (0 when not given).
fn link_length(env: &Env, link: usize) -> Result<f64, InputError> {
    let robot = env.problem.doc.robot.as_ref().expect("checked");
    let spec = robot.links.get_ref()[link - 1].get_ref();
    match &spec.length {
        Some(len) => env.num(len, &format!("robot.links[{}].length", link - 1)),
        None => Ok(0.0),
    }
}

/// A planar link of length L > 0 is the segment 0 ≤ x ≤ L of its frame.
fn on_link(
    env: &Env,
    pv: &NumOrVec,
    key: &str,
    link: usize,
    l: f64,
    x: f64,
) -> Result<(), InputError> {
    let eps = 1e-12 * l.abs().max(1.0);
    if l > 0.0 && (x < -eps || x > l + eps) {
        let msg = format!(
            "the contact point x = {} is outside link {link}, which spans 0 ≤ x ≤ {}",
            crate::symbolic::grammar::short(x),
            crate::symbolic::grammar::short(l)
        );
        return Err(err(
            env.problem,
            key,
            pv.span(),
            msg,
            "give a point on the link (its distance from the joint)",
        ));
    }
    Ok(())
}

fn fault(env: &Env, f: &FaultDecl, i: usize, n: usize) -> Result<ResidualCase, InputError> {
    let key = format!("residual.faults[{i}]");
    let joint = index(env, &f.joint, &format!("{key}.joint"), n, "the joint")?;
    Ok(ResidualCase {
        name: name_of(
            &f.name,
            format!("fault{}", i + 1),
            env,
            &format!("{key}.name"),
        )?,
        source: Source::Fault {
            joint,
            torque: quantity(env, &f.torque, &format!("{key}.torque"))?,
        },
        time: time(env, &f.time, &format!("{key}.time"))?,
    })
}

fn simulation(env: &Env, s: &ResidualSimulation, numeric: bool) -> Result<SimInput, InputError> {
    let p = env.problem;
    if !numeric {
        return Err(p.key_error(
            "residual.simulation",
            "the simulation needs a numeric state",
            Some("add [configuration] with q (and qdot), or remove [residual.simulation]"),
        ));
    }
    let horizon = match &s.horizon {
        Some(h) => Some(env.bounded(
            h,
            "residual.simulation.horizon",
            "the horizon",
            Bound::Positive,
        )?),
        None => None,
    };
    let law = match &s.law {
        Some(l) => keyword(p, SimulatedLaw::ALL, l, "residual.simulation.law", "law")?,
        None => SimulatedLaw::Compensated,
    };
    let rtol = match &s.rtol {
        Some(r) => env.bounded(
            r,
            "residual.simulation.rtol",
            "the tolerance",
            Bound::Positive,
        )?,
        None => 1e-10,
    };
    if !(1e-14..=1e-2).contains(&rtol) {
        let msg = format!("rtol = {rtol} is outside 1e-14 … 1e-2");
        return Err(p.key_error("residual.simulation.rtol", msg, Some("use e.g. 1e-10")));
    }
    Ok(SimInput {
        horizon,
        law,
        from_rest: s.from_rest.unwrap_or(false),
        rtol,
    })
}

fn estimates(
    env: &Env,
    sec: &ResidualSection,
    n: usize,
    planar: bool,
    numeric: bool,
) -> Result<Vec<EstimateInput>, InputError> {
    if !sec.estimates.is_empty() && !numeric {
        return Err(env.problem.key_error(
            "residual.estimates",
            "estimating a contact force needs a numeric state",
            Some("add [configuration] with q, or remove residual.estimates"),
        ));
    }
    sec.estimates
        .iter()
        .enumerate()
        .map(|(i, e)| estimate(env, e, i, n, planar))
        .collect()
}

fn estimate(
    env: &Env,
    e: &EstimateDecl,
    i: usize,
    n: usize,
    planar: bool,
) -> Result<EstimateInput, InputError> {
    let key = format!("residual.estimates[{i}]");
    let link = index(env, &e.link, &format!("{key}.link"), n, "the link")?;
    let residual = env.vec(&e.residual, &format!("{key}.residual"), Some(n))?;
    let length = if planar { link_length(env, link)? } else { 0.0 };
    let point = match &e.point {
        Some(pv) => {
            let q = point(env, pv, &format!("{key}.point"), planar, link)?;
            Some([q[0].value, q[1].value, q[2].value])
        }
        None if planar && length > 0.0 => None,
        None => {
            let msg =
                "the contact point can be estimated only along a planar link of positive length"
                    .to_string();
            return Err(err(
                env.problem,
                &format!("{key}.point"),
                e.link.span.clone(),
                msg,
                "give the point",
            ));
        }
    };
    Ok(EstimateInput {
        name: name_of(
            &e.name,
            format!("estimate{}", i + 1),
            env,
            &format!("{key}.name"),
        )?,
        link,
        point,
        length,
        residual,
    })
}
