//! The input pass of `solver = "linear_system"`: `[symbols]`, `[system]`,
//! `[[control]]` and `[analysis]` read once, exactly (declared values substituted, free
//! symbols kept), into the plant, the laws (names resolved to indices, gains designed
//! from poles) and the typed analysis options. Every check of the file lives here, with
//! its key, span and hint; so do the messages of the checks that are only decidable
//! after a computation (the simulation's work limit), which name a key of the file.

use super::compute::closed_loop::{
    couple, subst_all, zeros, ActuatorLaw, Instance, MechanicalSystem, Sensor, Spring, MAX_BODIES,
};
use super::nonlinear::{NlSpring, Search};
use super::number_text;
use crate::define::user::{JointSpace, UserFn, UserFnError};
use crate::error::{unsolvable, InputError};
use crate::problem::system::SpringDecl;
use crate::problem::system::{AnalysisSection, ControlDecl, SimulateDecl, SystemSection};
use crate::problem::{Env, Num, Problem};
use crate::symbolic::expr::{Expr, Var};
use crate::symbolic::linalg::StageBudget;
use crate::symbolic::sign::{number_sign, Assumptions, Sign};
use crate::symbolic::{to_expr, to_ratfun, Number, RatFun, Symbols};
use std::collections::BTreeSet;
use std::collections::HashMap;

/// Reads the file's values exactly: declared values substituted, free symbols kept.
pub struct Reader<'p> {
    pub problem: &'p Problem,
    symbols: Symbols,
    /// Declared values of bound symbols, exact.
    bound: Vec<(Var, Expr)>,
    pub assumptions: Assumptions,
    /// The free symbols, in declaration order.
    pub free: Vec<String>,
}

impl<'p> Reader<'p> {
    pub fn new(problem: &'p Problem) -> Result<Self, InputError> {
        let names: BTreeSet<String> = problem.symbols.iter().map(|s| s.name.clone()).collect();
        let symbols = Symbols {
            params: Some(names),
            ..Default::default()
        };
        let mut r = Reader {
            problem,
            symbols,
            bound: Vec::new(),
            assumptions: Assumptions::default(),
            free: problem.free_symbols(),
        };
        for s in &problem.symbols {
            if s.positive {
                r.assumptions.positive.insert(Var::param(&s.name));
            }
        }
        r.bound = r.bound_values()?;
        Ok(r)
    }

    /// The declared values, exact, with the bound symbols they use substituted until
    /// none is left (each substitution under a budget).
    fn bound_values(&self) -> Result<Vec<(Var, Expr)>, InputError> {
        let mut bound = Vec::new();
        for s in &self.problem.symbols {
            if let Some(v) = &s.value {
                let key = format!("symbols.{}.value", s.name);
                bound.push((
                    Var::param(&s.name),
                    self.expr(v, &key)?,
                    key,
                    v.span.clone(),
                ));
            }
        }
        for _ in 0..=bound.len() {
            let snapshot: Vec<(Var, Expr)> = bound.iter().map(|b| (b.0, b.1.clone())).collect();
            for (_, e, key, span) in bound.iter_mut() {
                *e = substitute_all(e, &snapshot)
                    .map_err(|m| self.budget_error(key, span.clone(), m))?;
            }
        }
        Ok(bound.into_iter().map(|b| (b.0, b.1)).collect())
    }

    pub(crate) fn budget_error(
        &self,
        key: &str,
        span: std::ops::Range<usize>,
        e: crate::symbolic::SymbolicError,
    ) -> InputError {
        self.problem.error(
            key,
            span,
            e.message,
            Some("give the symbols it uses numbers, or write it with fewer terms".into()),
        )
    }

    fn convert(&self, n: &Num, key: &str) -> Result<RatFun, InputError> {
        let ast = n
            .ast()
            .map_err(|m| self.problem.error(key, n.span.clone(), m, None))?;
        to_ratfun(&ast, &self.symbols).map_err(|e| {
            self.problem.error(
                key,
                n.span.clone(),
                e.message,
                Some("declare every symbol in [symbols]".into()),
            )
        })
    }

    fn substitute(&self, e: &Expr, n: &Num, key: &str) -> Result<Expr, InputError> {
        substitute_all(e, &self.bound).map_err(|m| self.budget_error(key, n.span.clone(), m))
    }

    /// A value that may be a rational function of the symbols (references, forces).
    pub fn ratfun(&self, n: &Num, key: &str) -> Result<RatFun, InputError> {
        let r = self.convert(n, key)?;
        RatFun::new(
            self.substitute(&r.num, n, key)?,
            self.substitute(&r.den, n, key)?,
        )
        .map_err(|e| self.problem.error(key, n.span.clone(), e.message, None))
    }

    /// A value that enters a matrix: a polynomial in the symbols.
    pub fn expr(&self, n: &Num, key: &str) -> Result<Expr, InputError> {
        let ast = n
            .ast()
            .map_err(|m| self.problem.error(key, n.span.clone(), m, None))?;
        let e = to_expr(&ast, &self.symbols).map_err(|e| {
            self.problem.error(
                key,
                n.span.clone(),
                e.message,
                Some(
                    "masses, stiffnesses, dampings and gains must be polynomials in the symbols: \
                     declare a symbol for a quotient such as k/T"
                        .into(),
                ),
            )
        })?;
        self.substitute(&e, n, key)
    }
}

/// e with the declared values substituted, under the budget of one substitution.
fn substitute_all(e: &Expr, bound: &[(Var, Expr)]) -> Result<Expr, crate::symbolic::SymbolicError> {
    let mut budget = StageBudget::stage("substitution of the declared values");
    let mut e = e.clone();
    for (v, by) in bound {
        if e.vars().contains(v) {
            e = budget.subst(&e, *v, by)?;
        }
    }
    Ok(e)
}

/// Reads `[system]`.
pub fn plant(rd: &Reader, sys: &SystemSection) -> Result<MechanicalSystem, InputError> {
    let (names, rotational, m) = bodies(rd, sys)?;
    let n = names.len();
    let nm = Names { rd, names: &names };
    let mut k = zeros(n);
    let mut springs = Vec::new();
    for (i, s) in sys.springs.iter().enumerate() {
        let key = format!("system.springs[{i}]");
        let (a, b) = nm.pair(&s.between, &format!("{key}.between"))?;
        let st = match (&s.stiffness, spring_law(rd.problem, s, &key)?) {
            (Some(k), None) => rd.expr(k, &format!("{key}.stiffness"))?,
            (_, Some((law, is_force))) => {
                let k = spring_stiffness(rd.problem, &law, is_force, &key)?;
                substitute_all(&k, &rd.bound).map_err(|m| rd.budget_error(&key, 0..0, m))?
            }
            (None, None) => unreachable!("checked by nonlinear::law"),
        };
        couple(&mut k, a, b, &st);
        let name = s
            .name
            .as_ref()
            .map_or(format!("spring{}", i + 1), |n| n.get_ref().clone());
        springs.push(Spring { name, a, b, k: st });
    }
    let mut d = zeros(n);
    for (i, s) in sys.dampers.iter().enumerate() {
        let key = format!("system.dampers[{i}]");
        let (a, b) = nm.pair(&s.between, &format!("{key}.between"))?;
        let w = rd.expr(&s.damping, &format!("{key}.damping"))?;
        couple(&mut d, a, b, &w);
    }
    let mut f = vec![RatFun::from(Expr::zero()); n];
    for (i, fd) in sys.forces.iter().enumerate() {
        let key = format!("system.forces[{i}]");
        let a = nm.body(fd.body.get_ref(), &format!("{key}.body"), fd.body.span())?;
        f[a] = &f[a] + &rd.ratfun(&fd.force, &format!("{key}.force"))?;
    }
    let mut sensors: Vec<Sensor> = Vec::new();
    for (i, s) in sys.sensors.iter().enumerate() {
        let key = format!("system.sensors[{i}]");
        if sensors.iter().any(|x| &x.name == s.name.get_ref()) {
            let msg = format!("the sensor `{}` is defined twice", s.name.get_ref());
            return Err(rd
                .problem
                .error(&format!("{key}.name"), s.name.span(), msg, None));
        }
        sensors.push(sensor(&nm, s, &key, &springs)?);
    }
    Ok(MechanicalSystem {
        names,
        rotational,
        m,
        d,
        k,
        f,
        springs,
        sensors,
    })
}

/// The bodies: names, which are rotational, and M = diag(masses | inertias).
#[allow(clippy::type_complexity)]
fn bodies(
    rd: &Reader,
    sys: &SystemSection,
) -> Result<(Vec<String>, Vec<bool>, Vec<Vec<Expr>>), InputError> {
    let p = rd.problem;
    let bodies = sys.bodies.get_ref();
    if bodies.is_empty() || bodies.len() > MAX_BODIES {
        let msg = match bodies.len() {
            0 => "the system has no bodies".to_string(),
            n => format!("the system has {n} bodies, more than the limit of {MAX_BODIES}"),
        };
        let hint = "add e.g. bodies = [{ name = \"q1\", mass = \"m1\" }]";
        return Err(p.error("system.bodies", sys.bodies.span(), msg, Some(hint.into())));
    }
    let (mut names, mut rotational) = (Vec::new(), Vec::new());
    let mut m = zeros(bodies.len());
    for (i, b) in bodies.iter().enumerate() {
        let key = format!("system.bodies[{i}]");
        let name = b.name.get_ref().clone();
        if name == "ground" || names.contains(&name) {
            return Err(p.error(
                &format!("{key}.name"),
                b.name.span(),
                format!("`{name}` cannot name a body (reserved or repeated)"),
                Some("give every body its own name other than `ground`".into()),
            ));
        }
        let (e, rot) = body_mass(rd, b, &key)?;
        m[i][i] = e;
        names.push(name);
        rotational.push(rot);
    }
    Ok((names, rotational, m))
}

/// A body's mass or inertia (and whether it is rotational): exactly one given, not
/// zero, not negative under the declared signs.
fn body_mass(
    rd: &Reader,
    b: &crate::problem::system::BodyDecl,
    key: &str,
) -> Result<(Expr, bool), InputError> {
    let p = rd.problem;
    let name = b.name.get_ref();
    let (value, k, rot) = match (&b.mass, &b.inertia) {
        (Some(v), None) => (v, "mass", false),
        (None, Some(v)) => (v, "inertia", true),
        _ => {
            return Err(p.error(
                key,
                b.name.span(),
                "a body needs exactly one of `mass` and `inertia`",
                Some("give mass = ... [kg] or inertia = ... [kg·m²]".into()),
            ))
        }
    };
    let vkey = format!("{key}.{k}");
    let e = rd.expr(value, &vkey)?;
    let (what, hint) = match rd.assumptions.sign(&e) {
        Sign::Zero => (
            "zero".to_string(),
            "every body needs a non-zero mass or inertia",
        ),
        Sign::Negative => (
            format!("negative ({})", crate::symbolic::to_text(&e)),
            "a mass or inertia must be > 0",
        ),
        _ => return Ok((e, rot)),
    };
    let msg = format!("the {k} of `{name}` is {what}");
    Err(p.error(&vkey, value.span.clone(), msg, Some(hint.into())))
}

/// Body names resolved for springs, dampers, forces and sensors.
struct Names<'a> {
    rd: &'a Reader<'a>,
    names: &'a [String],
}

impl Names<'_> {
    /// A body (or the ground, as None, when `ground` is allowed).
    fn find(
        &self,
        name: &str,
        key: &str,
        span: std::ops::Range<usize>,
        ground: bool,
    ) -> Result<Option<usize>, InputError> {
        if ground && name == "ground" {
            return Ok(None);
        }
        self.names
            .iter()
            .position(|b| b == name)
            .map(Some)
            .ok_or_else(|| {
                let also = if ground { ", ground" } else { "" };
                self.rd.problem.error(
                    key,
                    span,
                    format!("unknown body `{name}`"),
                    Some(format!("use one of: {}{also}", self.names.join(", "))),
                )
            })
    }

    /// A body, the ground not allowed.
    fn body(
        &self,
        name: &str,
        key: &str,
        span: std::ops::Range<usize>,
    ) -> Result<usize, InputError> {
        Ok(self
            .find(name, key, span, false)?
            .expect("the ground is not allowed"))
    }

    /// `between = [a, b]`: two different names, at most one of them the ground.
    fn pair(
        &self,
        between: &toml::Spanned<Vec<String>>,
        key: &str,
    ) -> Result<(usize, Option<usize>), InputError> {
        let v = between.get_ref();
        if v.len() != 2 || v[0] == v[1] {
            return Err(self.rd.problem.error(
                key,
                between.span(),
                "needs two different names",
                Some("write between = [\"q1\", \"q2\"] or [\"q1\", \"ground\"]".into()),
            ));
        }
        let a = self.find(&v[0], key, between.span(), true)?;
        let b = self.find(&v[1], key, between.span(), true)?;
        match (a, b) {
            (Some(a), b) => Ok((a, b)),
            (None, Some(b)) => Ok((b, None)),
            (None, None) => unreachable!("different names"),
        }
    }
}

/// A sensor y = c·q + c_v·q̇: a position, a velocity or a spring's force, times `gain`.
fn sensor(
    nm: &Names,
    s: &crate::problem::system::SensorDecl,
    key: &str,
    springs: &[Spring],
) -> Result<Sensor, InputError> {
    let (rd, n) = (nm.rd, nm.names.len());
    let gain = match &s.gain {
        Some(g) => rd.expr(g, &format!("{key}.gain"))?,
        None => Expr::one(),
    };
    let mut c = vec![Expr::zero(); n];
    let mut cv = vec![Expr::zero(); n];
    let mut bodies = BTreeSet::new();
    let what = match (&s.position, &s.velocity, &s.spring_force) {
        (Some(b), None, None) => {
            let a = nm.body(b.get_ref(), &format!("{key}.position"), b.span())?;
            c[a] = gain.clone();
            bodies.insert(a);
            format!("position of {}", nm.names[a])
        }
        (None, Some(b), None) => {
            let a = nm.body(b.get_ref(), &format!("{key}.velocity"), b.span())?;
            cv[a] = gain.clone();
            bodies.insert(a);
            format!("velocity of {}", nm.names[a])
        }
        (None, None, Some(sp)) => {
            let spring = spring_named(nm, sp, key, springs)?;
            let w = &gain * &spring.k;
            c[spring.a] += &w;
            bodies.insert(spring.a);
            if let Some(b) = spring.b {
                c[b] -= &w;
                bodies.insert(b);
            }
            format!("force of spring {}", spring.name)
        }
        _ => {
            return Err(rd.problem.error(
                &format!("{key}.name"),
                s.name.span(),
                "a sensor needs exactly one of `position`, `velocity`, `spring_force`",
                Some("e.g. { name = \"y1\", position = \"q1\" }".into()),
            ))
        }
    };
    Ok(Sensor {
        name: s.name.get_ref().clone(),
        c,
        cv,
        bodies,
        what,
    })
}

/// The spring a sensor reads (`sensor.spring_force`), by name.
fn spring_named<'s>(
    nm: &Names,
    sp: &crate::problem::Name,
    key: &str,
    springs: &'s [Spring],
) -> Result<&'s Spring, InputError> {
    springs
        .iter()
        .find(|x| &x.name == sp.get_ref())
        .ok_or_else(|| {
            let known: Vec<&str> = springs.iter().map(|x| x.name.as_str()).collect();
            nm.rd.problem.error(
                &format!("{key}.spring_force"),
                sp.span(),
                format!("unknown spring `{}`", sp.get_ref()),
                Some(format!("use one of: {}", known.join(", "))),
            )
        })
}

/// `[[control]] law`: which of K_P, K_I, K_D the law has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PidKind {
    P,
    PD,
    PI,
    PID,
}

impl PidKind {
    /// The keywords (matched without regard to case).
    const ALL: &'static [(&'static str, PidKind)] = &[
        ("P", PidKind::P),
        ("PD", PidKind::PD),
        ("PI", PidKind::PI),
        ("PID", PidKind::PID),
    ];

    fn name(self) -> &'static str {
        Self::ALL.iter().find(|l| l.1 == self).expect("listed").0
    }

    /// Whether the law has the term of `letter` (`P`, `I`, `D`).
    fn has(self, letter: char) -> bool {
        self.name().contains(letter)
    }
}

/// Reads `[[control]]`.
pub fn laws(
    rd: &Reader,
    plant: &MechanicalSystem,
    decls: &[ControlDecl],
) -> Result<Vec<ActuatorLaw>, InputError> {
    let mut out = Vec::new();
    for (j, c) in decls.iter().enumerate() {
        out.push(law(rd, plant, c, j)?);
    }
    designed_alone(rd, plant, decls, &out)?;
    Ok(out)
}

/// A designed law fixes the poles of its body only if nothing else acts on it.
fn designed_alone(
    rd: &Reader,
    plant: &MechanicalSystem,
    decls: &[ControlDecl],
    laws: &[ActuatorLaw],
) -> Result<(), InputError> {
    for (j, c) in decls.iter().enumerate() {
        if !laws[j].designed {
            continue;
        }
        let a = laws[j].actuator;
        let other = laws
            .iter()
            .enumerate()
            .find(|(i, l)| *i != j && l.actuator == a);
        if let Some((_, other)) = other {
            return Err(rd.problem.error(
                &format!("control[{j}].poles"),
                design_span(c),
                format!(
                    "the law `{}` also acts on `{}`: the poles of one body need one law",
                    other.name, plant.names[a]
                ),
                Some("give kp and kd instead".into()),
            ));
        }
    }
    Ok(())
}

/// The sensor a law names (`measurement`), as its index.
fn measurement(
    rd: &Reader,
    plant: &MechanicalSystem,
    n: &crate::problem::Name,
    key: &str,
) -> Result<usize, InputError> {
    let found = plant.sensors.iter().position(|s| &s.name == n.get_ref());
    found.ok_or_else(|| {
        let known: Vec<&str> = plant.sensors.iter().map(|s| s.name.as_str()).collect();
        rd.problem.error(
            key,
            n.span(),
            format!("the law uses the undefined measurement `{}`", n.get_ref()),
            Some(if known.is_empty() {
                "define it in [system] sensors, e.g. { name = \"y1\", position = \"q1\" }".into()
            } else {
                format!("defined measurements: {}", known.join(", "))
            }),
        )
    })
}

/// `law`, resolved.
fn law_kind(rd: &Reader, c: &ControlDecl, key: &str) -> Result<PidKind, InputError> {
    let upper = c.law.get_ref().to_ascii_uppercase();
    let found = PidKind::ALL.iter().find(|l| l.0 == upper).map(|l| l.1);
    found.ok_or_else(|| {
        rd.problem.error(
            &format!("{key}.law"),
            c.law.span(),
            format!("unknown law `{}`", c.law.get_ref()),
            Some("use P, PD, PI or PID".into()),
        )
    })
}

/// One law: its body, sensor, gains (given or designed), reference, feedforward and
/// extra feedback.
fn law(
    rd: &Reader,
    plant: &MechanicalSystem,
    c: &ControlDecl,
    j: usize,
) -> Result<ActuatorLaw, InputError> {
    let key = format!("control[{j}]");
    let actuator = actuator_of(rd, plant, c, &key)?;
    let sensor = measurement(rd, plant, &c.measurement, &format!("{key}.measurement"))?;
    let kind = law_kind(rd, c, &key)?;
    let gain = |letter: char, v: &Option<Num>, k: &str| gain(rd, c, &key, kind, letter, v, k);
    let designed = c.poles.is_some() || c.natural_frequency.is_some();
    let (kp, ki, kd) = if designed {
        (Expr::zero(), gain('I', &c.ki, "ki")?, None)
    } else {
        let kp = gain('P', &c.kp, "kp")?.expect("every law has P");
        (kp, gain('I', &c.ki, "ki")?, gain('D', &c.kd, "kd")?)
    };
    let r = optional_ratfun(rd, &c.reference, &format!("{key}.reference"))?;
    let ff = optional_ratfun(rd, &c.feedforward, &format!("{key}.feedforward"))?;
    let feedback = extra_feedback(rd, plant, c, &key)?;
    let (kp, kd) = if designed {
        let d = Design {
            rd,
            plant,
            c,
            key: &key,
            a: actuator,
        };
        let (kp, kd) = d.gains(kind, sensor, &feedback)?;
        (kp, Some(kd))
    } else {
        (kp, kd)
    };
    let name = c
        .name
        .as_ref()
        .map_or(format!("u{}", j + 1), |n| n.get_ref().clone());
    Ok(ActuatorLaw {
        name,
        actuator,
        sensor,
        r,
        kp,
        ki,
        kd,
        ff,
        feedback,
        designed,
    })
}

/// The body a law acts on (`control[j].actuator`), by name.
fn actuator_of(
    rd: &Reader,
    plant: &MechanicalSystem,
    c: &ControlDecl,
    key: &str,
) -> Result<usize, InputError> {
    let found = plant.names.iter().position(|b| b == c.actuator.get_ref());
    found.ok_or_else(|| {
        rd.problem.error(
            &format!("{key}.actuator"),
            c.actuator.span(),
            format!("unknown body `{}`", c.actuator.get_ref()),
            Some(format!("use one of: {}", plant.names.join(", "))),
        )
    })
}

/// The extra feedback terms of a law (`control[j].feedback`): measurement and gain.
fn extra_feedback(
    rd: &Reader,
    plant: &MechanicalSystem,
    c: &ControlDecl,
    key: &str,
) -> Result<Vec<(usize, Expr)>, InputError> {
    let mut feedback = Vec::new();
    for (i, t) in c.feedback.iter().enumerate() {
        let fk = format!("{key}.feedback[{i}]");
        let si = measurement(rd, plant, &t.measurement, &format!("{fk}.measurement"))?;
        feedback.push((si, rd.expr(&t.gain, &format!("{fk}.gain"))?));
    }
    Ok(feedback)
}

/// A gain the law `kind` has (`letter`) or has not: required or refused accordingly.
fn gain(
    rd: &Reader,
    c: &ControlDecl,
    key: &str,
    kind: PidKind,
    letter: char,
    v: &Option<Num>,
    k: &str,
) -> Result<Option<Expr>, InputError> {
    let law = kind.name();
    match (kind.has(letter), v) {
        (true, Some(v)) => Ok(Some(rd.expr(v, &format!("{key}.{k}"))?)),
        (false, None) => Ok(None),
        (true, None) => Err(rd.problem.error(
            &format!("{key}.{k}"),
            c.law.span(),
            format!("a {law} law needs `{k}`"),
            Some(format!("add {k} = ... or change `law`")),
        )),
        (false, Some(v)) => Err(rd.problem.error(
            &format!("{key}.{k}"),
            v.span.clone(),
            format!("a {law} law has no `{k}`"),
            Some(format!("remove `{k}` or change `law`")),
        )),
    }
}

/// A rational value, 0 when absent.
fn optional_ratfun(rd: &Reader, v: &Option<Num>, key: &str) -> Result<RatFun, InputError> {
    match v {
        Some(v) => rd.ratfun(v, key),
        None => Ok(RatFun::from(Expr::zero())),
    }
}

/// Where a law's design keys are written.
fn design_span(c: &ControlDecl) -> std::ops::Range<usize> {
    c.poles
        .as_ref()
        .map(|p| p.span())
        .or_else(|| c.natural_frequency.as_ref().map(|n| n.span.clone()))
        .unwrap_or_else(|| c.law.span())
}

/// A law whose PD gains are designed from poles, on body `a`.
struct Design<'a> {
    rd: &'a Reader<'a>,
    plant: &'a MechanicalSystem,
    c: &'a ControlDecl,
    key: &'a str,
    a: usize,
}

impl Design<'_> {
    /// A design error at the design keys.
    fn fail(&self, k: &str, msg: String, hint: &str) -> InputError {
        let key = format!("{}.{k}", self.key);
        let span = design_span(self.c);
        self.rd.problem.error(&key, span, msg, Some(hint.into()))
    }

    /// The PD gains that give the body `a` the requested poles: its row of the closed
    /// loop is m s² + (d + K_D − Σ g c_v) s + (k + K_P − Σ g c) = m (s² − σ s + π),
    /// σ = p1 + p2, π = p1 p2 (or σ = −2ζω_n, π = ω_n²), so K_P = m π − k + Σ g c and
    /// K_D = −m σ − d + Σ g c_v (the law's own extra feedback g y_k already adds −g c to
    /// K̄ and −g c_v to D̄). Needs a position measurement of the body itself (unit gain)
    /// and a body decoupled from the others in M, D and K (else the poles are not the
    /// body's own).
    fn gains(
        &self,
        kind: PidKind,
        sensor: usize,
        feedback: &[(usize, Expr)],
    ) -> Result<(Expr, Expr), InputError> {
        self.keys(kind)?;
        let (sigma, pi) = pole_sums(self.rd, self.c, self.key)?;
        self.own_body(sensor, feedback)?;
        let (plant, a) = (self.plant, self.a);
        let (mut g, mut gv) = (Expr::zero(), Expr::zero());
        for (si, gain) in feedback {
            g += &(gain * &plant.sensors[*si].c[a]);
            gv += &(gain * &plant.sensors[*si].cv[a]);
        }
        let m = &plant.m[a][a];
        let mut budget = StageBudget::stage("pole placement gains m p1 p2, m (p1 + p2)");
        let (m_pi, m_sigma) = match (budget.mul(m, &pi), budget.mul(m, &sigma)) {
            (Ok(a), Ok(b)) => (a, b),
            (Err(e), _) | (_, Err(e)) => {
                let key = format!("{}.poles", self.key);
                return Err(self.rd.budget_error(&key, design_span(self.c), e));
            }
        };
        let kp = &(&m_pi - &plant.k[a][a]) + &g;
        let kd = &(&(-m_sigma) - &plant.d[a][a]) + &gv;
        Ok((kp, kd))
    }

    /// A PD law, without `kp` and `kd`.
    fn keys(&self, kind: PidKind) -> Result<(), InputError> {
        if kind != PidKind::PD {
            return Err(self.fail(
                "law",
                format!("poles are placed for a PD law, not {}", kind.name()),
                "use law = \"PD\", or give the gains",
            ));
        }
        for (k, given) in [("kp", self.c.kp.is_some()), ("kd", self.c.kd.is_some())] {
            if given {
                return Err(self.fail(
                    k,
                    format!("`{k}` and the poles both fix the gains"),
                    "remove kp and kd, or remove the poles",
                ));
            }
        }
        Ok(())
    }

    /// The poles are the body's own: a unit position measurement of it, feedback terms
    /// that read only it, no coupling in M, D, K.
    fn own_body(&self, sensor: usize, feedback: &[(usize, Expr)]) -> Result<(), InputError> {
        let (plant, a) = (self.plant, self.a);
        let sn = &plant.sensors[sensor];
        let own = |cc: &[Expr]| cc.iter().enumerate().all(|(i, e)| i == a || e.is_zero());
        let unit = (&sn.c[a] - &Expr::one()).is_zero();
        if !(unit && own(&sn.c) && sn.cv.iter().all(Expr::is_zero)) {
            return Err(self.fail(
                "measurement",
                format!(
                    "poles are placed on a position measurement of `{}` with unit gain; `{}` is the {}",
                    plant.names[a], sn.name, sn.what
                ),
                "measure the body's position (sensors: { name = \"y\", position = \"...\" })",
            ));
        }
        for (si, _) in feedback {
            let f = &plant.sensors[*si];
            if !(own(&f.c) && own(&f.cv)) {
                return Err(self.fail(
                    "feedback",
                    format!("the feedback term `{}` reads other bodies", f.name),
                    "remove it, or give kp and kd",
                ));
            }
        }
        for (what, mat) in [("M", &plant.m), ("D", &plant.d), ("K", &plant.k)] {
            if (0..mat.len()).any(|i| i != a && !mat[a][i].is_zero()) {
                return Err(self.fail(
                    "poles",
                    format!(
                        "`{}` is coupled to other bodies in {what}: its poles are not its own",
                        plant.names[a]
                    ),
                    "give kp and kd, and read the poles from the instance eigenvalues",
                ));
            }
        }
        Ok(())
    }
}

/// σ = p1 + p2 and π = p1 p2 of the requested poles (or σ = −2ζω_n, π = ω_n²).
fn pole_sums(rd: &Reader, c: &ControlDecl, key: &str) -> Result<(Expr, Expr), InputError> {
    let p = rd.problem;
    let span = design_span(c);
    let fail = |k: &str, msg: String, hint: &str| {
        p.error(&format!("{key}.{k}"), span.clone(), msg, Some(hint.into()))
    };
    Ok(match (&c.poles, &c.natural_frequency, &c.damping_ratio) {
        (Some(poles), None, None) => {
            let v = poles.get_ref();
            if v.len() != 2 {
                return Err(p.error(
                    &format!("{key}.poles"),
                    poles.span(),
                    format!("a PD law places 2 poles, not {}", v.len()),
                    Some(
                        "give poles = [p1, p2] (real), or natural_frequency and damping_ratio"
                            .into(),
                    ),
                ));
            }
            let p1 = rd.expr(&v[0], &format!("{key}.poles[0]"))?;
            let p2 = rd.expr(&v[1], &format!("{key}.poles[1]"))?;
            let pi = StageBudget::stage("pole placement p1 p2")
                .mul(&p1, &p2)
                .map_err(|e| rd.budget_error(&format!("{key}.poles"), poles.span(), e))?;
            (&p1 + &p2, pi)
        }
        (None, Some(w), Some(z)) => {
            let w = rd.expr(w, &format!("{key}.natural_frequency"))?;
            let z = rd.expr(z, &format!("{key}.damping_ratio"))?;
            (-(&(&Expr::int(2) * &z) * &w), &w * &w)
        }
        (None, Some(_), None) => {
            return Err(fail(
                "natural_frequency",
                "natural_frequency needs damping_ratio".into(),
                "add damping_ratio = ...",
            ))
        }
        (None, None, Some(z)) => {
            return Err(p.error(
                &format!("{key}.damping_ratio"),
                z.span.clone(),
                "damping_ratio needs natural_frequency",
                Some("add natural_frequency = ...".into()),
            ))
        }
        _ => {
            return Err(fail(
                "poles",
                "give either poles or natural_frequency with damping_ratio".into(),
                "keep one of the two",
            ))
        }
    })
}

/// Refuses a mass or inertia that is not positive at the instance (its sign was left
/// open by the symbols), naming its key.
pub fn check_masses(
    rd: &Reader,
    sys: &SystemSection,
    plant: &MechanicalSystem,
    inst: &Instance,
) -> Result<(), InputError> {
    for (i, b) in sys.bodies.get_ref().iter().enumerate() {
        let (Some(v), k) = (
            b.mass.as_ref().or(b.inertia.as_ref()),
            if b.mass.is_some() { "mass" } else { "inertia" },
        ) else {
            continue;
        };
        let Some(x) = subst_all(&plant.m[i][i], inst).as_constant() else {
            continue;
        };
        if number_sign(&x) != Sign::Positive {
            return Err(rd.problem.error(
                &format!("system.bodies[{i}].{k}"),
                v.span.clone(),
                format!(
                    "the {k} of `{}` is {} at the instance",
                    plant.names[i],
                    x.to_f64()
                ),
                Some("a mass or inertia must be > 0: change the instance values".into()),
            ));
        }
    }
    Ok(())
}

/// A linear system, read and checked.
pub struct SystemInput {
    /// The signs declared for the symbols.
    pub assumptions: Assumptions,
    /// The free symbols, in declaration order.
    pub free: Vec<String>,
    pub plant: MechanicalSystem,
    pub laws: Vec<ActuatorLaw>,
    /// `[analysis] instance`.
    pub inst: Instance,
    pub analysis: Analysis,
    /// The springs given by a potential or a force law, and where their equilibria are
    /// searched.
    pub nonlinear: Vec<NlSpring>,
    pub search: Search,
}

/// `[analysis]`, read.
#[derive(Debug, Clone, Default)]
pub struct Analysis {
    pub feedforward: Option<bool>,
    pub routh: Option<bool>,
    pub transfer: Option<bool>,
    /// `input` (read without laws only): the body a force u acts on.
    pub input: Option<usize>,
    /// `integral_gains`: one K_I per law, in order.
    pub integral_gains: Option<Vec<Expr>>,
    pub simulate: Option<Simulate>,
}

/// `[analysis] simulate`.
#[derive(Debug, Clone)]
pub struct Simulate {
    /// T > 0 [s].
    pub duration: f64,
    /// h > 0 [s], when given.
    pub step: Option<f64>,
    /// Where `duration` is written (for the checks after the instance is computed).
    pub span: std::ops::Range<usize>,
}

/// Reads the file.
pub fn read(p: &Problem) -> anyhow::Result<SystemInput> {
    p.reject_unused(&["system", "control", "analysis"])?;
    // The declared values against the declared signs.
    let env = Env::new(p, &|_| 1.0)?;
    let rd = Reader::new(p)?;
    let sys = p.require(&p.doc.system, "system")?;
    let plant = plant(&rd, sys)?;
    let decls = p.doc.control.as_deref().unwrap_or(&[]);
    if decls.len() > MAX_BODIES {
        let msg = format!(
            "{} control laws, more than the limit of {MAX_BODIES}",
            decls.len()
        );
        return Err(unsolvable(msg, Some("one law per actuator".into())));
    }
    let laws = laws(&rd, &plant, decls)?;
    let an = p.doc.analysis.clone().unwrap_or_default();
    let inst = instance(&rd, &an)?;
    check_masses(&rd, sys, &plant, &inst)?;
    let analysis = analysis(&rd, &env, &an, &plant, &laws)?;
    let nonlinear = nonlinear_springs(p, sys, &plant, &laws)?;
    let search = search(&env, &an, &nonlinear)?;
    Ok(SystemInput {
        assumptions: rd.assumptions,
        free: rd.free,
        plant,
        laws,
        inst,
        analysis,
        nonlinear,
        search,
    })
}

/// The law of a spring with `potential` or `force`, checked: `Ok(None)` for a linear
/// spring. Exactly one of `stiffness`, `potential` and `force`.
pub fn spring_law(
    p: &Problem,
    s: &SpringDecl,
    key: &str,
) -> Result<Option<(UserFn, bool)>, InputError> {
    let given = [
        s.stiffness.is_some(),
        s.potential.is_some(),
        s.force.is_some(),
    ];
    if given.iter().filter(|x| **x).count() != 1 {
        return Err(p.key_error(
            key,
            "a spring needs exactly one of `stiffness`, `potential` and `force`",
            Some("stiffness = \"k\" (linear), potential = \"k1*delta^2/2 + k3*delta^4/4\" or force = \"-k1*delta - k3*delta^3\""),
        ));
    }
    let (text, is_force, name) = match (&s.potential, &s.force) {
        (Some(t), _) => (t, false, "potential"),
        (_, Some(t)) => (t, true, "force"),
        _ => return Ok(None),
    };
    let params = super::nonlinear::params(p);
    let space = JointSpace::at(&[], &params, &HashMap::new(), &[]);
    let law = UserFn::of_variable(text.get_ref(), &space, super::nonlinear::DELTA)
        .map_err(|e| law_refusal(p, &format!("{key}.{name}"), text, &e))?;
    Ok(Some((law, is_force)))
}

/// U″(0) (or −F′(0)), exact in the symbols: the stiffness of the linearized spring.
pub fn spring_stiffness(
    p: &Problem,
    law: &UserFn,
    is_force: bool,
    key: &str,
) -> Result<Expr, InputError> {
    let params = super::nonlinear::params(p);
    let space = JointSpace::at(&[], &params, &HashMap::new(), &[]);
    let order = if is_force { 1 } else { 2 };
    let k = law
        .exact_derivative_at_zero(&space, super::nonlinear::DELTA, order)
        .map_err(|e| p.key_error(key, e.message, None))?;
    let Some(k) = k else {
        return Err(p.key_error(
            key,
            "the spring's stiffness at δ = 0 (U″(0) = −F′(0)) has no exact polynomial form in the symbols",
            Some("write the law with polynomial coefficients (e.g. k1*delta + k3*delta^3)"),
        ));
    };
    Ok(if is_force { -k } else { k })
}

/// A law's compile error at its character in the file.
fn law_refusal(
    p: &Problem,
    key: &str,
    text: &toml::Spanned<String>,
    e: &UserFnError,
) -> InputError {
    let at = e.offset_in(&p.text, text.span(), text.get_ref());
    let hint = match e {
        UserFnError::Shape { .. } => "the law is one number: a function of the deformation `delta`",
        UserFnError::Define(_) => {
            "write it in the [define] language over `delta` (the deformation x₁ − x₂) and \
             the declared symbols"
        }
    };
    p.error(key, at..at + 1, e.to_string(), Some(hint.into()))
}

/// The springs with `potential` or `force` (their bodies from the plant's springs, in
/// the same order); refused with integral action, whose equilibrium also fixes z.
fn nonlinear_springs(
    p: &Problem,
    sys: &SystemSection,
    plant: &MechanicalSystem,
    laws: &[ActuatorLaw],
) -> Result<Vec<NlSpring>, InputError> {
    let mut out = Vec::new();
    for (i, (s, ps)) in sys.springs.iter().zip(&plant.springs).enumerate() {
        let key = format!("system.springs[{i}]");
        let Some((law, is_force)) = spring_law(p, s, &key)? else {
            continue;
        };
        if laws.iter().any(|l| l.ki.is_some()) {
            return Err(p.key_error(
                &key,
                "a nonlinear spring is analysed with P and PD laws only (integral action also fixes the integrator's state at the equilibrium)",
                Some("use `stiffness` for this spring, or a law without `ki`"),
            ));
        }
        out.push(NlSpring {
            name: ps.name.clone(),
            a: ps.a,
            b: ps.b,
            law,
            is_force,
        });
    }
    Ok(out)
}

/// `[analysis] equilibria`: the interval (default [−10, 10]) and the starts per
/// coordinate (default 200), only with nonlinear springs.
fn search(env: &Env, an: &AnalysisSection, nl: &[NlSpring]) -> Result<Search, InputError> {
    let p = env.problem;
    let mut out = Search {
        lower: -10.0,
        upper: 10.0,
        samples: 200,
    };
    let Some(e) = &an.equilibria else {
        return Ok(out);
    };
    if nl.is_empty() {
        return Err(p.key_error(
            "analysis.equilibria",
            "`equilibria` searches the equilibria of nonlinear springs, and the system has none",
            Some("remove it, or give a spring a `potential` or `force`"),
        ));
    }
    if let Some(iv) = &e.interval {
        let v = env.vec(iv, "analysis.equilibria.interval", Some(2))?;
        if v[0] >= v[1] || v.iter().any(|x| !x.is_finite()) {
            return Err(p.error(
                "analysis.equilibria.interval",
                iv.span(),
                "needs lower < upper",
                None,
            ));
        }
        (out.lower, out.upper) = (v[0], v[1]);
    }
    if let Some(n) = &e.samples {
        let k = *n.get_ref();
        if !(2..=super::nonlinear::MAX_STARTS as i64).contains(&k) {
            let msg = format!("must be between 2 and {}", super::nonlinear::MAX_STARTS);
            return Err(p.error("analysis.equilibria.samples", n.span(), msg, None));
        }
        out.samples = k as usize;
    }
    Ok(out)
}

/// `[analysis]` besides the instance: the flags, the body of `input`, the integral
/// gains and the simulation's duration and step.
fn analysis(
    rd: &Reader,
    env: &Env,
    an: &AnalysisSection,
    plant: &MechanicalSystem,
    laws: &[ActuatorLaw],
) -> Result<Analysis, InputError> {
    let p = rd.problem;
    let input = match &an.input {
        Some(input) if laws.is_empty() => {
            let found = plant.names.iter().position(|b| b == input.get_ref());
            Some(found.ok_or_else(|| {
                p.error(
                    "analysis.input",
                    input.span(),
                    format!("unknown body `{}`", input.get_ref()),
                    Some(format!("use one of: {}", plant.names.join(", "))),
                )
            })?)
        }
        _ => None,
    };
    Ok(Analysis {
        feedforward: an.feedforward,
        routh: an.routh,
        transfer: an.transfer,
        input,
        integral_gains: integral_gains(rd, an, laws.len())?,
        simulate: an.simulate.as_ref().map(|s| simulate(env, s)).transpose()?,
    })
}

/// `integral_gains`: one per law.
fn integral_gains(
    rd: &Reader,
    an: &AnalysisSection,
    laws: usize,
) -> Result<Option<Vec<Expr>>, InputError> {
    let Some(gains) = &an.integral_gains else {
        return Ok(None);
    };
    let g = gains.get_ref();
    if g.len() != laws {
        let msg = format!(
            "has {} entries, one per control law ({laws}) expected",
            g.len(),
        );
        let span = gains.span();
        return Err(rd.problem.error("analysis.integral_gains", span, msg, None));
    }
    let exprs = g.iter().enumerate();
    let exprs = exprs.map(|(i, gi)| rd.expr(gi, &format!("analysis.integral_gains[{i}]")));
    Ok(Some(exprs.collect::<Result<_, _>>()?))
}

/// `simulate = { duration, step }`, both > 0.
fn simulate(env: &Env, s: &SimulateDecl) -> Result<Simulate, InputError> {
    let p = env.problem;
    let duration = env.num(&s.duration, "analysis.simulate.duration")?;
    if duration <= 0.0 {
        let span = s.duration.span.clone();
        return Err(p.error("analysis.simulate.duration", span, "must be > 0", None));
    }
    let step = match &s.step {
        Some(v) => {
            let h = env.num(v, "analysis.simulate.step")?;
            if h <= 0.0 {
                let span = v.span.clone();
                return Err(p.error("analysis.simulate.step", span, "must be > 0", None));
            }
            Some(h)
        }
        None => None,
    };
    Ok(Simulate {
        duration,
        step,
        span: s.duration.span.clone(),
    })
}

/// The simulation asked for without numbers for the loop.
pub fn simulate_needs_numbers(p: &Problem, s: &Simulate) -> anyhow::Error {
    p.error(
        "analysis.simulate",
        s.span.clone(),
        "the simulation needs numbers for every free symbol",
        Some("give [analysis] instance = { ... } for every free symbol".into()),
    )
    .into()
}

/// The simulation's duration beyond the work limit (known once the eigenvalues are).
pub fn simulate_too_long(p: &Problem, s: &Simulate, message: String) -> anyhow::Error {
    p.error(
        "analysis.simulate.duration",
        s.span.clone(),
        message,
        Some("shorten the duration, or give gains of a realistic size".into()),
    )
    .into()
}

/// Reads `[analysis] instance`: numbers for free symbols, checked against the declared
/// signs.
fn instance(rd: &Reader, a: &AnalysisSection) -> Result<Instance, InputError> {
    let mut out = Instance::new();
    let Some(map) = &a.instance else {
        return Ok(out);
    };
    for (name, num) in map.get_ref() {
        let key = format!("analysis.instance.{name}");
        let (var, value) = instance_value(rd, name, num, &key)?;
        out.insert(var, value);
    }
    Ok(out)
}

/// One entry of the instance: a free symbol, a number, of the declared sign.
fn instance_value(
    rd: &Reader,
    name: &str,
    num: &Num,
    key: &str,
) -> Result<(Var, Number), InputError> {
    let p = rd.problem;
    if !rd.free.iter().any(|f| f == name) {
        return Err(p.error(
            key,
            num.span.clone(),
            format!("`{name}` is not a free symbol"),
            Some(format!(
                "the instance gives values to free symbols: {}",
                rd.free.join(", ")
            )),
        ));
    }
    let consts = Symbols {
        params: Some(Default::default()),
        ..Default::default()
    };
    let ast = num
        .ast()
        .map_err(|m| p.error(key, num.span.clone(), m, None))?;
    let value = to_expr(&ast, &consts).ok().and_then(|e| e.as_constant());
    let value = value.ok_or_else(|| {
        p.error(
            key,
            num.span.clone(),
            "an instance value must be a number",
            None,
        )
    })?;
    let var = Var::param(name);
    if rd.assumptions.positive.contains(&var) && number_sign(&value) != Sign::Positive {
        return Err(p.error(
            key,
            num.span.clone(),
            format!(
                "`{name}` is declared positive but the instance gives it {}",
                number_text(&value)
            ),
            Some("the sign assumption contradicts the value: change one of them".into()),
        ));
    }
    Ok((var, value))
}
