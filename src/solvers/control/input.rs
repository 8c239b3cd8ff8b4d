//! The typed input of `solver = "control"`: the `[robot]`'s exact chain, the `[law]`
//! section read into a [`Scheme`] with its gains (exact expressions of numbers and
//! symbols), and every check of the file (unknown scheme, missing gain, a gain of the
//! wrong size or sign, a key the scheme does not use) with its key and hint.

use std::collections::{BTreeSet, HashMap};
use std::ops::Range;

use crate::error::InputError;
use crate::model::exact::SymChain;
use crate::problem::law::LawSection;
use crate::problem::robot::RobotSection;
use crate::problem::{Env, MatOrDiag, Num, NumVec, Problem};
use crate::symbolic::{to_angle, to_expr, Angle, Expr, Symbols, Var};

/// The control schemes of the course.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scheme {
    /// τ = K_P (q_d − q) − K_D q̇ + g(q).
    PdGravity,
    /// τ = K_P (q_d − q) − K_D q̇ + g(q_d), K_P,min > α.
    PdGravityDesired,
    /// τ = M (q̈_d + K_D ė + K_P e) + c + g.
    FeedbackLinearization,
    /// τ = M q̈_r + S q̇_r + g + K_P e + K_D ė (Slotine–Li, known model).
    Passivity,
    /// τ = Y(q, q̇, q̇_r, q̈_r) â + K_P e + K_D ė, dâ/dt = Γ Yᵀ (q̇_r − q̇).
    AdaptiveSlotineLi,
    /// τ = Jᵀ K_P (p_d − f(q)) − K_D q̇ + g(q).
    CartesianPdGravity,
    /// τ = M J⁻¹ (ẍ_d + K_D (ẋ_d − ẋ) + K_P (x_d − x) − J̇ q̇) + c + g (square J).
    CartesianFeedbackLinearization,
    /// u = β K_P (q_d − q) − K_D q̇ + u_{k−1}, u_k = β K_P (q_d − q_k) + u_{k−1}.
    IterativeLearning,
}

/// The set-point of a regulation law.
#[derive(Clone, Debug)]
pub enum Setpoint {
    /// q_d stays a symbol (q_d1, q_d2, …).
    Symbolic,
    /// Constant values, exact.
    Given(Vec<Angle>),
}

/// The data of the scheme.
#[derive(Clone, Debug)]
pub struct Learning {
    /// β > 0.
    pub beta: f64,
    /// ‖q_k − q_d‖ to reach.
    pub tolerance: Option<f64>,
    /// u_0.
    pub u0: Vec<f64>,
    /// The iteration budget.
    pub iterations: usize,
}

/// Every scheme name with its variant.
pub const SCHEMES: &[(&str, Scheme)] = &[
    ("pd_gravity", Scheme::PdGravity),
    ("pd_gravity_desired", Scheme::PdGravityDesired),
    ("feedback_linearization", Scheme::FeedbackLinearization),
    ("passivity", Scheme::Passivity),
    ("adaptive_slotine_li", Scheme::AdaptiveSlotineLi),
    ("cartesian_pd_gravity", Scheme::CartesianPdGravity),
    ("iterative_learning", Scheme::IterativeLearning),
    (
        "cartesian_feedback_linearization",
        Scheme::CartesianFeedbackLinearization,
    ),
];

/// The keys of `[law]` each scheme takes besides `scheme`, `kp`, `kd`, `friction`.
fn extra_keys(s: Scheme) -> &'static [&'static str] {
    match s {
        Scheme::PdGravity | Scheme::PdGravityDesired => &["q_d", "torque_bound"],
        Scheme::FeedbackLinearization => &[],
        Scheme::Passivity => &["lambda"],
        Scheme::AdaptiveSlotineLi => &["lambda", "gamma", "known"],
        Scheme::CartesianPdGravity | Scheme::CartesianFeedbackLinearization => &["p_d"],
        Scheme::IterativeLearning => &["q_d", "beta", "tolerance", "u0", "iterations"],
    }
}

/// Everything compute needs.
pub struct ControlInput {
    pub scheme: Scheme,
    pub chain: SymChain,
    /// The end-effector point in the last body frame.
    pub tool: [Expr; 3],
    pub kp: Vec<Vec<Expr>>,
    pub kd: Vec<Vec<Expr>>,
    pub lambda: Option<Vec<Vec<Expr>>>,
    pub gamma: Option<Vec<Vec<Expr>>>,
    pub setpoint: Setpoint,
    pub p_d: Option<Vec<Expr>>,
    pub friction: Option<Vec<Expr>>,
    /// The symbols known to the controller (in Y).
    pub known: Vec<Var>,
    /// The declared values of the symbols (numbers where every symbol has one).
    pub values: HashMap<Var, f64>,
    pub learning: Option<Learning>,
    /// (bounds T, q, q̇) of the largest gains under torque bounds.
    pub torque_bound: Option<(Vec<f64>, Vec<f64>, Vec<f64>)>,
}

pub(super) fn err(
    p: &Problem,
    key: &str,
    span: Range<usize>,
    msg: String,
    hint: &str,
) -> InputError {
    p.error(key, span, msg, (!hint.is_empty()).then(|| hint.to_string()))
}

/// Reads and checks the file.
pub fn read(p: &Problem) -> anyhow::Result<ControlInput> {
    p.reject_unused(&["robot", "law", "configuration"])?;
    let robot = p.require(&p.doc.robot, "robot")?;
    let law = p.require(&p.doc.law, "law")?;
    let scheme = scheme(p, law)?;
    check_keys(p, law, scheme)?;
    let chain = crate::problem::robot::exact::sym_chain(p, robot)?;
    let n = chain.joints.len();
    let conv = Conv::new(p);
    let task = if chain.planar { 2 } else { 3 };
    let cart_fbl = scheme == Scheme::CartesianFeedbackLinearization;
    if cart_fbl && task != n {
        return Err(square(p, law, n, task).into());
    }
    let kdim = if scheme == Scheme::CartesianPdGravity || cart_fbl {
        task
    } else {
        n
    };
    let kp = conv
        .gain(law.kp.as_ref(), "law.kp", kdim, false)?
        .expect("required");
    let friction = law.friction.is_some();
    let kd = match &law.kd {
        None if friction => vec![vec![Expr::zero(); n]; n],
        kd => conv
            .gain(
                kd.as_ref(),
                "law.kd",
                if cart_fbl { task } else { n },
                friction,
            )?
            .expect("required"),
    };
    let opt = |m: &Option<MatOrDiag>, key: &str| match m {
        Some(_) => conv.gain(m.as_ref(), key, n, false),
        None => Ok(None),
    };
    Ok(ControlInput {
        scheme,
        tool: conv.tool(robot)?,
        kp,
        kd,
        lambda: opt(&law.lambda, "law.lambda")?,
        gamma: opt(&law.gamma, "law.gamma")?,
        setpoint: conv.setpoint(law.q_d.as_ref(), &chain)?,
        p_d: conv.opt_vec(law.p_d.as_ref(), "law.p_d", task)?,
        friction: conv.friction(law.friction.as_ref(), n)?,
        known: known(p, law, robot)?,
        values: conv.values(),
        learning: learning(&conv, law, scheme, n)?,
        torque_bound: torque_bound(&conv, law, n)?,
        chain,
    })
}

/// Cartesian feedback linearization needs J⁻¹: as many joints as task coordinates.
fn square(p: &Problem, law: &LawSection, n: usize, task: usize) -> InputError {
    err(
        p,
        "law.scheme",
        law.scheme.span(),
        format!(
            "scheme `cartesian_feedback_linearization` needs a square Jacobian: the robot has \
             {n} joints and the task {task} coordinates"
        ),
        "use a robot with as many joints as task coordinates (2 planar, 3 spatial), or a \
         joint-space scheme",
    )
}

fn scheme(p: &Problem, law: &LawSection) -> Result<Scheme, InputError> {
    let name = law.scheme.get_ref();
    SCHEMES
        .iter()
        .find(|s| s.0 == name)
        .map(|s| s.1)
        .ok_or_else(|| {
            let all: Vec<&str> = SCHEMES.iter().map(|s| s.0).collect();
            err(
                p,
                "law.scheme",
                law.scheme.span(),
                format!("unknown scheme `{}`", crate::problem::value::echo(name)),
                &format!("use one of: {}", all.join(", ")),
            )
        })
}

/// A key the scheme does not use is an error (it would be silently ignored).
fn check_keys(p: &Problem, law: &LawSection, s: Scheme) -> Result<(), InputError> {
    let present = [
        ("lambda", law.lambda.is_some()),
        ("gamma", law.gamma.is_some()),
        ("q_d", law.q_d.is_some()),
        ("p_d", law.p_d.is_some()),
        ("known", law.known.is_some()),
        ("beta", law.beta.is_some()),
        ("tolerance", law.tolerance.is_some()),
        ("u0", law.u0.is_some()),
        ("iterations", law.iterations.is_some()),
        ("torque_bound", law.torque_bound.is_some()),
    ];
    let name = law.scheme.get_ref();
    for (key, here) in present {
        if here && !extra_keys(s).contains(&key) {
            return Err(err(
                p,
                &format!("law.{key}"),
                0..0,
                format!("scheme `{name}` does not use `{key}`"),
                "remove the key or choose another scheme (docs/control.md lists the keys of each)",
            ));
        }
    }
    if law.kp.is_none() {
        return Err(err(
            p,
            "law.kp",
            law.scheme.span(),
            format!("scheme `{name}` needs the gain `kp`"),
            "add kp = a number, a symbol, a diagonal [k1, k2, ...] or full rows",
        ));
    }
    Ok(())
}

/// The known symbols: `law.known`, else the symbols of the geometry and gravity.
fn known(p: &Problem, law: &LawSection, robot: &RobotSection) -> Result<Vec<Var>, InputError> {
    let declared: BTreeSet<&str> = p.symbols.iter().map(|s| s.name.as_str()).collect();
    let Some(list) = &law.known else {
        return Ok(geometric(robot).iter().map(|s| Var::param(s)).collect());
    };
    list.get_ref()
        .iter()
        .enumerate()
        .map(|(i, n)| {
            if declared.contains(n.get_ref().as_str()) {
                Ok(Var::param(n.get_ref()))
            } else {
                Err(err(
                    p,
                    &format!("law.known[{i}]"),
                    n.span(),
                    format!("`{}` is not a declared symbol", n.get_ref()),
                    "declare it in [symbols] or remove it from `known`",
                ))
            }
        })
        .collect()
}

/// The symbols of the lengths, offsets and gravity of the robot.
fn geometric(r: &RobotSection) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut add = |n: &Option<Num>| {
        if let Some(ast) = n.as_ref().and_then(|n| n.ast().ok()) {
            out.extend(ast.symbols());
        }
    };
    for l in r.links.get_ref() {
        let l = l.get_ref();
        for x in [&l.length, &l.a, &l.d, &l.alpha, &l.theta, &l.angle] {
            add(x);
        }
    }
    for g in r.gravity.get_ref() {
        add(&Some(g.clone()));
    }
    out
}

fn learning(
    c: &Conv,
    law: &LawSection,
    s: Scheme,
    n: usize,
) -> Result<Option<Learning>, InputError> {
    if s != Scheme::IterativeLearning {
        return Ok(None);
    }
    let beta = match &law.beta {
        Some(b) => c.positive(b, "law.beta")?,
        None => 1.0,
    };
    let tolerance = match &law.tolerance {
        Some(t) => Some(c.positive(t, "law.tolerance")?),
        None => None,
    };
    let u0 = match &law.u0 {
        Some(v) => c.env.vec(v, "law.u0", Some(n))?,
        None => vec![0.0; n],
    };
    let iterations = match &law.iterations {
        Some(k) => c.count(k, "law.iterations")?,
        None => 50,
    };
    Ok(Some(Learning {
        beta,
        tolerance,
        u0,
        iterations,
    }))
}

type Bounds = Option<(Vec<f64>, Vec<f64>, Vec<f64>)>;

fn torque_bound(c: &Conv, law: &LawSection, n: usize) -> Result<Bounds, InputError> {
    let Some(t) = &law.torque_bound else {
        return Ok(None);
    };
    let bound = c.env.vec(t, "law.torque_bound", Some(n))?;
    if let Some(i) = bound.iter().position(|x| *x <= 0.0) {
        let s = t.get_ref().get(i).map_or(t.span(), |x| x.span.clone());
        return Err(err(
            c.p,
            &format!("law.torque_bound[{i}]"),
            s,
            format!("the bound {} is not > 0", bound[i]),
            "a torque bound is a positive number",
        ));
    }
    let Some(conf) = &c.p.doc.configuration else {
        return Err(err(
            c.p,
            "configuration",
            0..0,
            "`law.torque_bound` needs the state of [configuration]".into(),
            "add [configuration] with q (and qdot)",
        ));
    };
    let q = c.env.vec(&conf.q, "configuration.q", Some(n))?;
    let qd = match &conf.qdot {
        Some(v) => c.env.vec(v, "configuration.qdot", Some(n))?,
        None => vec![0.0; n],
    };
    Ok(Some((bound, q, qd)))
}

/// Values of the file turned into exact expressions.
struct Conv<'p> {
    p: &'p Problem,
    env: Env<'p>,
    sy: Symbols,
}

impl<'p> Conv<'p> {
    fn new(p: &'p Problem) -> Self {
        let declared: BTreeSet<String> = p.symbols.iter().map(|s| s.name.clone()).collect();
        Conv {
            p,
            env: Env::new(p, &|_| 1.0).expect("the symbols were checked on reading"),
            sy: Symbols {
                params: Some(declared),
                ..Default::default()
            },
        }
    }

    fn expr(&self, n: &Num, key: &str) -> Result<Expr, InputError> {
        let ast = n
            .ast()
            .map_err(|m| err(self.p, key, n.span.clone(), m, ""))?;
        to_expr(&ast, &self.sy).map_err(|e| {
            err(
                self.p,
                key,
                n.span.clone(),
                e.message,
                "use numbers and the symbols declared in [symbols]",
            )
        })
    }

    fn positive(&self, n: &Num, key: &str) -> Result<f64, InputError> {
        let x = self.env.num(n, key)?;
        if x > 0.0 {
            return Ok(x);
        }
        Err(err(
            self.p,
            key,
            n.span.clone(),
            format!("must be > 0, not {x}"),
            "give a positive number",
        ))
    }

    fn count(&self, n: &Num, key: &str) -> Result<usize, InputError> {
        let x = self.env.num(n, key)?;
        if (1.0..=10_000.0).contains(&x) && x.fract() == 0.0 {
            return Ok(x as usize);
        }
        Err(err(
            self.p,
            key,
            n.span.clone(),
            format!("must be a whole number from 1 to 10000, not {x}"),
            "",
        ))
    }

    /// The declared values that need no probe.
    fn values(&self) -> HashMap<Var, f64> {
        self.p
            .symbols
            .iter()
            .filter(|s| s.value.as_ref().is_some_and(|n| !self.env.uses_probes(n)))
            .filter_map(|s| {
                self.env
                    .values
                    .get(&s.name)
                    .map(|v| (Var::param(&s.name), *v))
            })
            .collect()
    }

    /// An n×n gain: a scalar (times I), a diagonal or full rows; its diagonal entries
    /// must not be negative or zero where their sign is known.
    /// `zero_ok`: zero diagonal entries allowed (K_D with viscous friction).
    fn gain(
        &self,
        m: Option<&MatOrDiag>,
        key: &str,
        n: usize,
        zero_ok: bool,
    ) -> Result<Option<Vec<Vec<Expr>>>, InputError> {
        let Some(m) = m else {
            let hint = "add it (a number, a symbol, a diagonal [k1, k2, ...] or full rows)";
            return Err(err(
                self.p,
                key,
                0..0,
                format!("the scheme needs the gain `{key}`"),
                hint,
            ));
        };
        let z = || vec![vec![Expr::zero(); n]; n];
        let mut out = z();
        let size = |len: usize| {
            err(
                self.p,
                key,
                m.span(),
                format!("has {len} entries, expected a scalar, {n} or {n}×{n}"),
                &format!("give a scalar, {n} diagonal entries or {n} rows of {n}"),
            )
        };
        let mut diag: Vec<(&Num, String)> = Vec::new();
        match m {
            MatOrDiag::Scalar(x) => (0..n).for_each(|_| diag.push((x, key.to_string()))),
            MatOrDiag::Diagonal(v, _) if v.len() != n => return Err(size(v.len())),
            MatOrDiag::Diagonal(v, _) => v
                .iter()
                .enumerate()
                .for_each(|(i, x)| diag.push((x, format!("{key}[{i}]")))),
            MatOrDiag::Full(rows, _) => {
                if rows.len() != n || rows.iter().any(|r| r.len() != n) {
                    return Err(size(rows.iter().map(Vec::len).sum()));
                }
                for (i, r) in rows.iter().enumerate() {
                    for (j, x) in r.iter().enumerate() {
                        out[i][j] = self.expr(x, &format!("{key}[{i}][{j}]"))?;
                    }
                }
                (0..n).for_each(|i| diag.push((&rows[i][i], format!("{key}[{i}][{i}]"))));
            }
        }
        for (i, (x, k)) in diag.iter().enumerate() {
            self.not_negative(x, k, zero_ok)?;
            out[i][i] = self.expr(x, k)?;
        }
        Ok(Some(out))
    }

    fn not_negative(&self, x: &Num, key: &str, zero_ok: bool) -> Result<(), InputError> {
        let s = self.env.signs(x);
        if s.pos || (zero_ok && !s.neg) {
            return Ok(());
        }
        let what = if s.zero && !s.neg { "zero" } else { "negative" };
        Err(err(
            self.p,
            key,
            x.span.clone(),
            format!("a gain's diagonal entry is {what} (`{x}`)"),
            "a gain matrix is positive definite: its diagonal entries are > 0",
        ))
    }

    fn opt_vec(
        &self,
        v: Option<&NumVec>,
        key: &str,
        len: usize,
    ) -> Result<Option<Vec<Expr>>, InputError> {
        let Some(v) = v else { return Ok(None) };
        let v = v.get_ref();
        if v.len() != len {
            return Err(err(
                self.p,
                key,
                0..0,
                format!("has {} entries, expected {len}", v.len()),
                "",
            ));
        }
        let out = v
            .iter()
            .enumerate()
            .map(|(i, x)| self.expr(x, &format!("{key}[{i}]")));
        out.collect::<Result<_, _>>().map(Some)
    }

    fn friction(&self, v: Option<&NumVec>, n: usize) -> Result<Option<Vec<Expr>>, InputError> {
        if let Some(v) = v {
            for (i, x) in v.get_ref().iter().enumerate() {
                if self.env.signs(x).neg && !self.env.signs(x).pos {
                    return Err(err(
                        self.p,
                        &format!("law.friction[{i}]"),
                        x.span.clone(),
                        format!("a viscous friction coefficient is negative (`{x}`)"),
                        "friction dissipates: F_v ≥ 0",
                    ));
                }
            }
        }
        self.opt_vec(v, "law.friction", n)
    }

    /// q_d: exact constant angles of the revolute joints, expressions of the prismatic.
    fn setpoint(&self, v: Option<&NumVec>, chain: &SymChain) -> Result<Setpoint, InputError> {
        let Some(v) = v else {
            return Ok(Setpoint::Symbolic);
        };
        let n = chain.joints.len();
        let (span, v) = (v.span(), v.get_ref());
        if v.len() != n {
            return Err(err(
                self.p,
                "law.q_d",
                span,
                format!("has {} entries, the robot has {n} joints", v.len()),
                "",
            ));
        }
        let mut out = Vec::new();
        for (i, x) in v.iter().enumerate() {
            let key = format!("law.q_d[{i}]");
            let ast = x
                .ast()
                .map_err(|m| err(self.p, &key, x.span.clone(), m, ""))?;
            let angle: Angle = to_angle(&ast).map_err(|e| {
                err(
                    self.p,
                    &key,
                    x.span.clone(),
                    format!("`{x}` must be a constant ({})", e.message),
                    "write a number or a multiple of pi, e.g. \"pi/2\"",
                )
            })?;
            out.push(angle);
        }
        Ok(Setpoint::Given(out))
    }

    fn tool(&self, r: &RobotSection) -> Result<[Expr; 3], InputError> {
        let links = r.links.get_ref();
        let z = Expr::zero;
        if r.kind.get_ref() == "planar" {
            let last = links.last().and_then(|l| l.get_ref().length.as_ref());
            let key = format!("robot.links[{}].length", links.len().saturating_sub(1));
            let x = last
                .map(|n| self.expr(n, &key))
                .transpose()?
                .unwrap_or_else(z);
            return Ok([x, z(), z()]);
        }
        match &r.tool {
            Some(t) if t.get_ref().len() == 3 => {
                let v: Vec<Expr> = t
                    .get_ref()
                    .iter()
                    .map(|n| self.expr(n, "robot.tool"))
                    .collect::<Result<_, _>>()?;
                Ok([v[0].clone(), v[1].clone(), v[2].clone()])
            }
            _ => Ok([z(), z(), z()]),
        }
    }
}
