//! From the problem file to exact matrices: the plant M q̈ + D q̇ + K q = f + B u, its
//! sensors y = C q + C_v q̇, the control laws, and the closed loop
//!
//!   M̄ q̈ + D̄ q̇ + K̄ q − B K_I z = b,   ż = r_I − C_I q − C_vI q̇,
//!
//! with, for a law u = K_P (r − y) + K_I z − K_D ẏ + Σ g y_k + u_ffw on body a:
//! K̄_a += K_P c − Σ g c_k, D̄_a += K_P c_v + K_D c − Σ g c_{v,k}, M̄_a += K_D c_v,
//! b_a += K_P r + u_ffw. In the Laplace domain the loop is P(s) x = b with x = (q, z).

// Index loops mirror the matrix formulas (Σ_j a_ij x_j).
#![allow(clippy::needless_range_loop)]

use crate::error::InputError;
use crate::problem::system::{ControlDecl, SystemSection};
use crate::problem::{Num, Problem};
use crate::symbolic::expr::{Expr, Var};
use crate::symbolic::linalg::Budget;
use crate::symbolic::sign::{Assumptions, Sign};
use crate::symbolic::{to_expr, to_ratfun, RatFun, Symbols};
use std::collections::{BTreeMap, BTreeSet};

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
    let mut budget = Budget::stage("substitution of the declared values");
    let mut e = e.clone();
    for (v, by) in bound {
        if e.vars().contains(v) {
            e = budget.subst(&e, *v, by)?;
        }
    }
    Ok(e)
}

/// A sensor y = c·q + c_v·q̇.
#[derive(Clone, Debug)]
pub struct Sensor {
    pub name: String,
    pub c: Vec<Expr>,
    pub cv: Vec<Expr>,
    /// Bodies whose coordinates the sensor reads.
    pub bodies: BTreeSet<usize>,
    /// `position of q1`, `force of spring K`.
    pub what: String,
}

/// A spring between body a and body b (or the ground).
#[derive(Clone, Debug)]
pub struct Spring {
    pub name: String,
    pub a: usize,
    pub b: Option<usize>,
    pub k: Expr,
}

/// The plant: M q̈ + D q̇ + K q = f + B u.
#[derive(Clone, Debug)]
pub struct MechanicalSystem {
    pub names: Vec<String>,
    pub rotational: Vec<bool>,
    pub m: Vec<Vec<Expr>>,
    pub d: Vec<Vec<Expr>>,
    pub k: Vec<Vec<Expr>>,
    pub f: Vec<RatFun>,
    pub springs: Vec<Spring>,
    pub sensors: Vec<Sensor>,
}

/// One control law, read.
#[derive(Clone, Debug)]
pub struct ActuatorLaw {
    pub name: String,
    pub actuator: usize,
    pub sensor: usize,
    pub r: RatFun,
    pub kp: Expr,
    pub ki: Option<Expr>,
    pub kd: Option<Expr>,
    pub ff: RatFun,
    pub feedback: Vec<(usize, Expr)>,
    /// K_P and K_D were computed from requested poles.
    pub designed: bool,
}

impl ActuatorLaw {
    /// `PD`, `PID`, ...
    pub fn letters(&self) -> String {
        let mut s = String::from("P");
        if self.ki.is_some() {
            s.push('I');
        }
        if self.kd.is_some() {
            s.push('D');
        }
        s
    }
}

/// The closed loop (see the module header).
#[derive(Clone, Debug)]
pub struct Loop {
    pub n: usize,
    pub m: Vec<Vec<Expr>>,
    pub d: Vec<Vec<Expr>>,
    pub k: Vec<Vec<Expr>>,
    pub b: Vec<RatFun>,
    pub integrators: Vec<Integrator>,
}

/// An integrator z with ż = r − c·q − c_v·q̇, adding K_I z to the force on `actuator`.
#[derive(Clone, Debug)]
pub struct Integrator {
    pub actuator: usize,
    pub ki: Expr,
    pub c: Vec<Expr>,
    pub cv: Vec<Expr>,
    pub r: RatFun,
}

fn zeros(n: usize) -> Vec<Vec<Expr>> {
    vec![vec![Expr::zero(); n]; n]
}

/// Adds w to the entries of a between bodies a and b (b = ground: only a).
fn couple(m: &mut [Vec<Expr>], a: usize, b: Option<usize>, w: &Expr) {
    m[a][a] += w;
    if let Some(b) = b {
        m[b][b] += w;
        m[a][b] -= w;
        m[b][a] -= w;
    }
}

/// Most bodies a system may have (the symbolic determinants index columns by bits).
pub const MAX_BODIES: usize = 24;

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
        let st = rd.expr(&s.stiffness, &format!("{key}.stiffness"))?;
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
            let Some(spring) = springs.iter().find(|x| &x.name == sp.get_ref()) else {
                let known: Vec<&str> = springs.iter().map(|x| x.name.as_str()).collect();
                return Err(rd.problem.error(
                    &format!("{key}.spring_force"),
                    sp.span(),
                    format!("unknown spring `{}`", sp.get_ref()),
                    Some(format!("use one of: {}", known.join(", "))),
                ));
            };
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

/// Reads `[[control]]`.
pub fn laws(
    rd: &Reader,
    plant: &MechanicalSystem,
    decls: &[ControlDecl],
) -> Result<Vec<ActuatorLaw>, InputError> {
    let p = rd.problem;
    let sensor = |n: &crate::problem::Name, key: &str| {
        plant
            .sensors
            .iter()
            .position(|s| &s.name == n.get_ref())
            .ok_or_else(|| {
                let known: Vec<&str> = plant.sensors.iter().map(|s| s.name.as_str()).collect();
                p.error(
                    key,
                    n.span(),
                    format!("the law uses the undefined measurement `{}`", n.get_ref()),
                    Some(if known.is_empty() {
                        "define it in [system] sensors, e.g. { name = \"y1\", position = \"q1\" }"
                            .into()
                    } else {
                        format!("defined measurements: {}", known.join(", "))
                    }),
                )
            })
    };
    let mut out = Vec::new();
    for (j, c) in decls.iter().enumerate() {
        let key = format!("control[{j}]");
        let actuator = plant
            .names
            .iter()
            .position(|b| b == c.actuator.get_ref())
            .ok_or_else(|| {
                p.error(
                    &format!("{key}.actuator"),
                    c.actuator.span(),
                    format!("unknown body `{}`", c.actuator.get_ref()),
                    Some(format!("use one of: {}", plant.names.join(", "))),
                )
            })?;
        let s = sensor(&c.measurement, &format!("{key}.measurement"))?;
        let law = c.law.get_ref().to_ascii_uppercase();
        if !["P", "PD", "PI", "PID"].contains(&law.as_str()) {
            return Err(p.error(
                &format!("{key}.law"),
                c.law.span(),
                format!("unknown law `{}`", c.law.get_ref()),
                Some("use P, PD, PI or PID".into()),
            ));
        }
        let gain = |letter: char, v: &Option<Num>, k: &str| -> Result<Option<Expr>, InputError> {
            match (law.contains(letter), v) {
                (true, Some(v)) => Ok(Some(rd.expr(v, &format!("{key}.{k}"))?)),
                (false, None) => Ok(None),
                (true, None) => Err(p.error(
                    &format!("{key}.{k}"),
                    c.law.span(),
                    format!("a {law} law needs `{k}`"),
                    Some(format!("add {k} = ... or change `law`")),
                )),
                (false, Some(v)) => Err(p.error(
                    &format!("{key}.{k}"),
                    v.span.clone(),
                    format!("a {law} law has no `{k}`"),
                    Some(format!("remove `{k}` or change `law`")),
                )),
            }
        };
        let designed = c.poles.is_some() || c.natural_frequency.is_some();
        let (kp, ki, kd) = if designed {
            (Expr::zero(), gain('I', &c.ki, "ki")?, None)
        } else {
            let kp = gain('P', &c.kp, "kp")?.expect("every law has P");
            (kp, gain('I', &c.ki, "ki")?, gain('D', &c.kd, "kd")?)
        };
        let r = match &c.reference {
            Some(v) => rd.ratfun(v, &format!("{key}.reference"))?,
            None => RatFun::from(Expr::zero()),
        };
        let ff = match &c.feedforward {
            Some(v) => rd.ratfun(v, &format!("{key}.feedforward"))?,
            None => RatFun::from(Expr::zero()),
        };
        let mut feedback = Vec::new();
        for (i, t) in c.feedback.iter().enumerate() {
            let fk = format!("{key}.feedback[{i}]");
            let si = sensor(&t.measurement, &format!("{fk}.measurement"))?;
            feedback.push((si, rd.expr(&t.gain, &format!("{fk}.gain"))?));
        }
        let (kp, kd) = if designed {
            let (kp, kd) = design(rd, plant, c, &key, &law, actuator, s, &feedback)?;
            (kp, Some(kd))
        } else {
            (kp, kd)
        };
        let name = c
            .name
            .as_ref()
            .map_or(format!("u{}", j + 1), |n| n.get_ref().clone());
        out.push(ActuatorLaw {
            name,
            actuator,
            sensor: s,
            r,
            kp,
            ki,
            kd,
            ff,
            feedback,
            designed,
        });
    }
    // A designed law fixes the poles of its body only if nothing else acts on it.
    for (j, c) in decls.iter().enumerate() {
        if !out[j].designed {
            continue;
        }
        if let Some(other) = out
            .iter()
            .enumerate()
            .find(|(i, l)| *i != j && l.actuator == out[j].actuator)
        {
            return Err(p.error(
                &format!("control[{j}].poles"),
                design_span(c),
                format!(
                    "the law `{}` also acts on `{}`: the poles of one body need one law",
                    other.1.name, plant.names[out[j].actuator]
                ),
                Some("give kp and kd instead".into()),
            ));
        }
    }
    Ok(out)
}

/// Where a law's design keys are written.
fn design_span(c: &ControlDecl) -> std::ops::Range<usize> {
    c.poles
        .as_ref()
        .map(|p| p.span())
        .or_else(|| c.natural_frequency.as_ref().map(|n| n.span.clone()))
        .unwrap_or_else(|| c.law.span())
}

/// The PD gains that give the body `a` the requested poles: its row of the closed loop is
/// m s² + (d + K_D − Σ g c_v) s + (k + K_P − Σ g c) = m (s² − σ s + π), σ = p1 + p2,
/// π = p1 p2 (or σ = −2ζω_n, π = ω_n²), so K_P = m π − k + Σ g c and K_D = −m σ − d +
/// Σ g c_v (the law's own extra feedback g y_k already adds −g c to K̄ and −g c_v to D̄). Needs a position measurement of the body itself (unit gain) and a body
/// decoupled from the others in M, D and K (else the poles are not the body's own).
#[allow(clippy::too_many_arguments)]
fn design(
    rd: &Reader,
    plant: &MechanicalSystem,
    c: &ControlDecl,
    key: &str,
    law: &str,
    a: usize,
    sensor: usize,
    feedback: &[(usize, Expr)],
) -> Result<(Expr, Expr), InputError> {
    let p = rd.problem;
    let span = design_span(c);
    let fail = |k: &str, msg: String, hint: &str| {
        p.error(&format!("{key}.{k}"), span.clone(), msg, Some(hint.into()))
    };
    if law != "PD" {
        return Err(fail(
            "law",
            format!("poles are placed for a PD law, not {law}"),
            "use law = \"PD\", or give the gains",
        ));
    }
    for (k, given) in [("kp", c.kp.is_some()), ("kd", c.kd.is_some())] {
        if given {
            return Err(fail(
                k,
                format!("`{k}` and the poles both fix the gains"),
                "remove kp and kd, or remove the poles",
            ));
        }
    }
    let (sigma, pi) = pole_sums(rd, c, key)?;
    let sn = &plant.sensors[sensor];
    let own = |cc: &[Expr]| cc.iter().enumerate().all(|(i, e)| i == a || e.is_zero());
    if !((&sn.c[a] - &Expr::one()).is_zero() && own(&sn.c) && sn.cv.iter().all(Expr::is_zero)) {
        return Err(fail(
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
            return Err(fail(
                "feedback",
                format!("the feedback term `{}` reads other bodies", f.name),
                "remove it, or give kp and kd",
            ));
        }
    }
    for (what, mat) in [("M", &plant.m), ("D", &plant.d), ("K", &plant.k)] {
        if (0..mat.len()).any(|i| i != a && !mat[a][i].is_zero()) {
            return Err(fail(
                "poles",
                format!(
                    "`{}` is coupled to other bodies in {what}: its poles are not its own",
                    plant.names[a]
                ),
                "give kp and kd, and read the poles from the instance eigenvalues",
            ));
        }
    }
    let (mut g, mut gv) = (Expr::zero(), Expr::zero());
    for (si, gain) in feedback {
        g += &(gain * &plant.sensors[*si].c[a]);
        gv += &(gain * &plant.sensors[*si].cv[a]);
    }
    let m = &plant.m[a][a];
    let mut budget = Budget::stage("pole placement gains m p1 p2, m (p1 + p2)");
    let (m_pi, m_sigma) = (budget.mul(m, &pi), budget.mul(m, &sigma));
    let (m_pi, m_sigma) = match (m_pi, m_sigma) {
        (Ok(a), Ok(b)) => (a, b),
        (Err(e), _) | (_, Err(e)) => return Err(rd.budget_error(&format!("{key}.poles"), span, e)),
    };
    let kp = &(&m_pi - &plant.k[a][a]) + &g;
    let kd = &(&(-m_sigma) - &plant.d[a][a]) + &gv;
    Ok((kp, kd))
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
            let pi = Budget::stage("pole placement p1 p2")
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

/// The closed loop of the plant under the laws.
pub fn close(plant: &MechanicalSystem, laws: &[ActuatorLaw]) -> Loop {
    let n = plant.names.len();
    let (mut m, mut d, mut k) = (plant.m.clone(), plant.d.clone(), plant.k.clone());
    let mut b = plant.f.clone();
    let mut integrators = Vec::new();
    for law in laws {
        let a = law.actuator;
        let s = &plant.sensors[law.sensor];
        for i in 0..n {
            k[a][i] += &law.kp * &s.c[i];
            d[a][i] += &law.kp * &s.cv[i];
            if let Some(kd) = &law.kd {
                d[a][i] += kd * &s.c[i];
                m[a][i] += kd * &s.cv[i];
            }
            for (si, g) in &law.feedback {
                let t = &plant.sensors[*si];
                k[a][i] -= g * &t.c[i];
                d[a][i] -= g * &t.cv[i];
            }
        }
        b[a] = &(&b[a] + &(&RatFun::from(law.kp.clone()) * &law.r)) + &law.ff;
        if let Some(ki) = &law.ki {
            integrators.push(Integrator {
                actuator: a,
                ki: ki.clone(),
                c: s.c.clone(),
                cv: s.cv.clone(),
                r: law.r.clone(),
            });
        }
    }
    Loop {
        n,
        m,
        d,
        k,
        b,
        integrators,
    }
}

impl Loop {
    /// Size of x = (q, z).
    pub fn size(&self) -> usize {
        self.n + self.integrators.len()
    }

    /// P(s) with `s` the given expression (P(0) is the equilibrium matrix).
    pub fn matrix(&self, s: &Expr) -> Vec<Vec<Expr>> {
        let (n, size) = (self.n, self.size());
        let s2 = s * s;
        let mut p = vec![vec![Expr::zero(); size]; size];
        for i in 0..n {
            for j in 0..n {
                p[i][j] = &(&(&self.m[i][j] * &s2) + &(&self.d[i][j] * s)) + &self.k[i][j];
            }
        }
        for (l, it) in self.integrators.iter().enumerate() {
            p[it.actuator][n + l] = -&it.ki;
            for j in 0..n {
                p[n + l][j] = &it.c[j] + &(&it.cv[j] * s);
            }
            p[n + l][n + l] = s.clone();
        }
        p
    }

    /// The constant right-hand side (b, r_I).
    pub fn rhs(&self) -> Vec<RatFun> {
        let mut v = self.b.clone();
        v.extend(self.integrators.iter().map(|i| i.r.clone()));
        v
    }
}

/// Values of the free symbols for the numeric checks.
pub type Instance = BTreeMap<Var, crate::symbolic::Number>;

/// Evaluates an expression at an instance (None when a symbol has no value).
pub fn at(e: &Expr, inst: &Instance) -> Option<f64> {
    e.eval_exact(&|v| inst.get(&v).cloned(), &|_| None)
        .ok()
        .map(|x| x.to_f64())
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
        if crate::symbolic::sign::number_sign(&x) != Sign::Positive {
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

/// Substitutes the instance exactly.
pub fn subst_all(e: &Expr, inst: &Instance) -> Expr {
    let mut out = e.clone();
    for (v, x) in inst {
        if out.vars().contains(v) {
            out = out
                .subst(*v, &Expr::constant(x.clone()))
                .expect("parameters are polynomial");
        }
    }
    out
}

/// Substitutes the instance into a rational function (None when the denominator
/// vanishes there).
pub fn subst_ratfun(r: &RatFun, inst: &Instance) -> Option<RatFun> {
    RatFun::new(subst_all(&r.num, inst), subst_all(&r.den, inst)).ok()
}
