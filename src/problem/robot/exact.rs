//! `[robot]` → the exact chain of [`crate::model::exact`]: every value read exactly
//! ([`Conv`]), each link's body (mass, centre of mass, inertia, and its `payload`)
//! turned into the polynomial inertial data of [`SymBody`], with a message that names
//! the key and says what to write when a quantity has no polynomial form.
//!
//! Every solver that needs the exact chain (the dynamic model, `[define]`'s built-ins)
//! reads it here, after the numeric builder [`super::build`] has checked every key,
//! sign and shape.

use super::{LinkSpec, PayloadSpec, RobotSection};
use crate::error::InputError;
use crate::model::chain::DhConvention;
use crate::model::exact::body::{BodyError, SymBody};
use crate::model::exact::{self, DhSpec, PlanarSpec, SymChain};
use crate::model::JointKind;
use crate::problem::{Env, MatOrDiag, Num, NumOrVec, Problem};
use crate::symbolic::SymbolicError;
use crate::symbolic::{to_angle, to_expr, to_ratfun, Angle, Budget, Expr, RatFun, Symbols};
use std::collections::BTreeSet;
use std::ops::Range;

/// What to change when the exact model is too large.
pub const MODEL_HINT: &str =
    "give some symbols numbers (write the value in [robot]), shorten long \
     decimals (each becomes an exact fraction), or use \
     fewer joints or shorter expressions for the link data";

/// A stage that ran out of its [`Budget`] (or out of the f64 range): exit 2, naming the
/// stage, with what to change.
pub fn over_budget(e: SymbolicError, hint: &str) -> anyhow::Error {
    let interrupted = crate::symbolic::interrupt::requested(); // Ctrl-C: nothing to change
    crate::error::unsolvable(e.message, (!interrupted).then(|| hint.to_string()))
}

/// Reads the problem's values as exact expressions.
pub struct Conv<'p> {
    pub problem: &'p Problem,
    pub sy: Symbols,
}

/// The hint for an expression outside the grammar of the exact core.
const WRITE_IT: &str = "write it with + - * / ^, sqrt of numbers and cos/sin of constants";

/// A message quotes at most this many characters of an expression.
const QUOTE: usize = 120;

fn quote(text: &str) -> String {
    match text.char_indices().nth(QUOTE) {
        Some((i, _)) => format!("{}…", &text[..i]),
        None => text.to_string(),
    }
}

impl<'p> Conv<'p> {
    /// Every declared symbol is a parameter; other names are errors.
    pub fn new(problem: &'p Problem) -> Self {
        let declared: BTreeSet<String> = problem.symbols.iter().map(|s| s.name.clone()).collect();
        Conv {
            problem,
            sy: Symbols {
                params: Some(declared),
                ..Default::default()
            },
        }
    }

    /// A polynomial value (lengths, offsets, gravity, friction).
    pub fn expr(&self, n: &Num, key: &str) -> Result<Expr, InputError> {
        let e = to_expr(&self.ast(n, key)?, &self.sy).map_err(|m| {
            let hint = if m.message.contains("division by the non-constant") {
                "this value must be a polynomial in the symbols (it multiplies positions): \
                 declare a symbol for the quotient"
            } else {
                WRITE_IT
            };
            self.no_form(n, key, &m.message, hint)
        })?;
        self.constant(&e, n, key)?;
        Ok(e)
    }

    /// A rational value (masses, centres of mass, inertias: see [`SymBody`]).
    fn ratfun(&self, n: &Num, key: &str) -> Result<RatFun, InputError> {
        let r = to_ratfun(&self.ast(n, key)?, &self.sy)
            .map_err(|m| self.no_form(n, key, &m.message, WRITE_IT))?;
        self.constant(&r.num, n, key)?;
        self.constant(&r.den, n, key)?;
        Ok(r)
    }

    fn ast(&self, n: &Num, key: &str) -> Result<crate::symbolic::grammar::Ast, InputError> {
        n.ast()
            .map_err(|m| self.problem.error(key, n.span.clone(), m, None))
    }

    fn no_form(&self, n: &Num, key: &str, why: &str, hint: &str) -> InputError {
        self.problem.error(
            key,
            n.span.clone(),
            format!(
                "`{}` has no exact symbolic form: {why}",
                quote(&n.to_string())
            ),
            Some(hint.into()),
        )
    }

    /// Robot data are constants: no joint variable.
    fn constant(&self, e: &Expr, n: &Num, key: &str) -> Result<(), InputError> {
        if e.vars().iter().any(|v| v.is_joint()) {
            return Err(self.problem.error(
                key,
                n.span.clone(),
                format!("`{}` uses a joint variable", quote(&n.to_string())),
                Some("robot data are constants; q1, qd1, qdd1 are the joint variables".into()),
            ));
        }
        Ok(())
    }

    fn opt(&self, n: &Option<Num>, key: &str) -> Result<Expr, InputError> {
        n.as_ref().map_or(Ok(Expr::zero()), |n| self.expr(n, key))
    }

    fn angle(&self, n: &Option<Num>, key: &str) -> Result<Angle, InputError> {
        let Some(n) = n else {
            return Ok(Angle::pi_times(0, 1));
        };
        to_angle(&self.ast(n, key)?).map_err(|m| {
            self.problem.error(
                key,
                n.span.clone(),
                format!(
                    "`{}` must be a constant angle for the symbolic model ({m})",
                    quote(&n.to_string())
                ),
                Some("write a number or a multiple of pi, e.g. \"pi/2\"".into()),
            )
        })
    }

    pub fn vec(&self, v: &[Num], key: &str) -> Result<Vec<Expr>, InputError> {
        v.iter()
            .enumerate()
            .map(|(i, n)| self.expr(n, &format!("{key}[{i}]")))
            .collect()
    }
}

fn joint_kind(l: &LinkSpec) -> JointKind {
    match l.joint.get_ref().as_str() {
        "P" | "p" | "prismatic" => JointKind::Prismatic,
        _ => JointKind::Revolute,
    }
}

/// The exact chain of a `[robot]` section (validated first by the numeric builder).
pub fn sym_chain(problem: &Problem, r: &RobotSection) -> anyhow::Result<SymChain> {
    let env = Env::new(problem, &|_| 1.0)?;
    super::build(&env, r)?; // every key, sign and shape checked once, there
    let conv = Conv::new(problem);
    let links = r.links.get_ref();
    let k = |i: usize, name: &str| format!("robot.links[{i}].{name}");
    let g = conv.vec(r.gravity.get_ref(), "robot.gravity")?;
    let budget = Budget::new("kinematic chain", exact::BUDGET);
    let data = Budget::new("link inertial data", exact::BUDGET);
    let planar = r.kind.get_ref() == "planar";
    let chain = if planar {
        let mut specs = Vec::new();
        for (i, l) in links.iter().enumerate() {
            let (span, l) = (l.span(), l.get_ref());
            specs.push(PlanarSpec {
                kind: joint_kind(l),
                length: conv.opt(&l.length, &k(i, "length"))?,
                angle: conv.angle(&l.angle, &k(i, "angle"))?,
                body: link_body(&conv, l, i, span, true, &data)?,
            });
        }
        exact::planar(&specs, [g[0].clone(), g[1].clone()], &budget)
    } else {
        let modified = r
            .convention
            .as_ref()
            .is_some_and(|c| c.get_ref() == "modified");
        let convention = if modified {
            DhConvention::Modified
        } else {
            DhConvention::Standard
        };
        let mut specs = Vec::new();
        for (i, l) in links.iter().enumerate() {
            let (span, l) = (l.span(), l.get_ref());
            specs.push(DhSpec {
                kind: joint_kind(l),
                a: conv.opt(&l.a, &k(i, "a"))?,
                alpha: conv.angle(&l.alpha, &k(i, "alpha"))?,
                d: conv.opt(&l.d, &k(i, "d"))?,
                theta: conv.angle(&l.theta, &k(i, "theta"))?,
                body: link_body(&conv, l, i, span, false, &data)?,
            });
        }
        let g = [g[0].clone(), g[1].clone(), g[2].clone()];
        exact::dh(&specs, convention, g, &budget)
    };
    chain.map_err(|e| over_budget(e, MODEL_HINT))
}

/// The keys of one body: a link's `mass`, `com`, `inertia`, or its payload's `mass`,
/// `at`, `inertia`.
struct BodyKeys<'a> {
    mass: Option<&'a Num>,
    com: Option<&'a NumOrVec>,
    inertia: Option<&'a MatOrDiag>,
    /// `robot.links[i].` or `robot.links[i].payload.`
    prefix: String,
    /// The name of the COM key (`com` or `at`).
    com_key: &'static str,
    span: Range<usize>,
}

/// The link's body, with its payload lumped in.
fn link_body(
    conv: &Conv,
    l: &LinkSpec,
    i: usize,
    span: Range<usize>,
    planar: bool,
    budget: &Budget,
) -> anyhow::Result<SymBody> {
    let own = BodyKeys {
        mass: l.mass.as_ref(),
        com: l.com.as_ref(),
        inertia: l.inertia.as_ref(),
        prefix: format!("robot.links[{i}]."),
        com_key: "com",
        span: span.clone(),
    };
    let body = read_body(conv, &own, planar, budget)?;
    let Some(p) = &l.payload else {
        return Ok(body);
    };
    let payload = payload_keys(p, i, span);
    Ok(body.plus(&read_body(conv, &payload, planar, budget)?))
}

fn payload_keys(p: &PayloadSpec, i: usize, span: Range<usize>) -> BodyKeys<'_> {
    BodyKeys {
        mass: Some(&p.mass),
        com: Some(&p.at),
        inertia: p.inertia.as_ref(),
        prefix: format!("robot.links[{i}].payload."),
        com_key: "at",
        span,
    }
}

/// One body's inertial data (shapes already checked by the numeric builder).
fn read_body(
    conv: &Conv,
    keys: &BodyKeys,
    planar: bool,
    budget: &Budget,
) -> anyhow::Result<SymBody> {
    let key = |name: &str| format!("{}{name}", keys.prefix);
    let zero = || RatFun::from(Expr::zero());
    let mass = match keys.mass {
        Some(n) => conv.ratfun(n, &key("mass"))?,
        None => zero(),
    };
    let mut com: [RatFun; 3] = std::array::from_fn(|_| zero());
    match keys.com {
        None => {}
        Some(NumOrVec::One(n)) => com[0] = conv.ratfun(n, &key(keys.com_key))?,
        Some(NumOrVec::Many(v, _)) => {
            for (k, n) in v.iter().enumerate().take(3) {
                com[k] = conv.ratfun(n, &format!("{}[{k}]", key(keys.com_key)))?;
            }
        }
    }
    let inertia = read_inertia(conv, keys.inertia, &key("inertia"), planar)?;
    SymBody::from_com(&mass, &com, &inertia, planar, budget)
        .map_err(|e| body_error(conv.problem, keys, e))
}

/// The barycentric inertia: planar I_zz; DH a scalar times 1, a diagonal or 3×3.
fn read_inertia(
    conv: &Conv,
    m: Option<&MatOrDiag>,
    key: &str,
    planar: bool,
) -> Result<[[RatFun; 3]; 3], InputError> {
    let mut out: [[RatFun; 3]; 3] =
        std::array::from_fn(|_| std::array::from_fn(|_| RatFun::from(Expr::zero())));
    match m {
        None => {}
        Some(MatOrDiag::Scalar(n)) => {
            let x = conv.ratfun(n, key)?;
            let axes = if planar { 2..3 } else { 0..3 };
            for d in axes {
                out[d][d] = x.clone();
            }
        }
        Some(MatOrDiag::Diagonal(v, _)) => {
            for (d, n) in v.iter().enumerate().take(3) {
                out[d][d] = conv.ratfun(n, &format!("{key}[{d}]"))?;
            }
        }
        Some(MatOrDiag::Full(rows, _)) => {
            for (a, row) in rows.iter().enumerate().take(3) {
                for (b, n) in row.iter().enumerate().take(3) {
                    out[a][b] = conv.ratfun(n, &format!("{key}[{a}][{b}]"))?;
                }
            }
        }
    }
    Ok(out)
}

/// The message for a body quantity without a polynomial form.
fn body_error(problem: &Problem, keys: &BodyKeys, e: BodyError) -> anyhow::Error {
    let key = |name: &str| format!("{}{name}", keys.prefix);
    let lump = "lump the parts exactly instead, each with its own centre of mass: \
                payload = { mass = \"mp\", at = \"l\" } on the link";
    let e = match e {
        BodyError::Budget(e) => return over_budget(e, MODEL_HINT),
        BodyError::Mass(r) => problem.error(
            &key("mass"),
            keys.mass.map_or(keys.span.clone(), |n| n.span.clone()),
            format!(
                "the mass `{}` is not a polynomial in the symbols (the model is linear in the masses)",
                quote(&r.to_text())
            ),
            Some("declare a symbol for the quotient".into()),
        ),
        BodyError::FirstMoment(r) => problem.error(
            &key(keys.com_key),
            keys.com.map_or(keys.span.clone(), |c| c.span()),
            format!(
                "mass × {} = `{}` is not a polynomial in the symbols; the model needs this \
                 first moment (the mass and the centre of mass enter only through it)",
                keys.com_key,
                quote(&r.to_text())
            ),
            Some(format!(
                "write the centre of mass so that the mass cancels its denominator \
                 (mass = \"m + mp\", com = \"(m*l/2 + mp*l)/(m + mp)\"), or {lump}"
            )),
        ),
        BodyError::Inertia(r) => problem.error(
            &key("inertia"),
            keys.inertia
                .map(MatOrDiag::span)
                .or_else(|| keys.com.map(NumOrVec::span))
                .unwrap_or_else(|| keys.span.clone()),
            format!(
                "the inertia about the link frame's origin, inertia + mass·(|{0}|² − {0} {0}ᵀ) \
                 = `{1}`, is not a polynomial in the symbols",
                keys.com_key,
                quote(&r.to_text())
            ),
            Some(format!(
                "{lump}; or give a barycentric inertia that cancels the denominator"
            )),
        ),
    };
    e.into()
}
