//! The numeric evaluator: a typed node → a matrix of jets at one state. With no
//! differentiation variables the jets are plain numbers; `grad`, `jacobian` and
//! `hessian` of numeric-only expressions evaluate their argument again with one or two
//! more orders of derivatives (forward-mode automatic differentiation, never finite
//! differences), starting from the built-ins' own derivatives ([`Builtins::numeric`]).

use std::cell::RefCell;
use std::collections::HashMap;

use nalgebra::DMatrix;

use super::bound;
use super::builtins::{Arg, Builtins};
use super::error::{Dims, Fail, FailKind};
use super::exact::ExactMatrix;
use super::funcs::{self, Func};
use super::jet::{JMat, Jet2};
use super::nlinalg;
use super::program::{integer_args, Node, NodeKind, Program};
use super::spectral;
use super::store::Store;
use super::syntax::BinOp;
use super::xeval::XCtx;
use super::xlinalg;
use crate::symbolic::{Expr, Harmonic, RatFun, Var};

/// The highest order of derivatives of numeric-only expressions.
pub const MAX_ORDER: usize = 2;

pub(crate) struct NCtx<'a> {
    pub prog: &'a Program,
    pub models: &'a [&'a dyn Builtins],
    pub store: &'a Store,
    pub state: usize,
    pub key: &'a str,
    /// The differentiation variables (empty: plain numbers).
    pub vars: Vec<Var>,
    pub order: usize,
    memo: RefCell<HashMap<usize, JMat>>,
    pub methods: RefCell<Vec<String>>,
}

impl<'a> NCtx<'a> {
    pub fn new(
        prog: &'a Program,
        models: &'a [&'a dyn Builtins],
        store: &'a Store,
        state: usize,
        key: &'a str,
    ) -> Self {
        NCtx {
            prog,
            models,
            store,
            state,
            key,
            vars: Vec::new(),
            order: 0,
            memo: RefCell::default(),
            methods: RefCell::default(),
        }
    }

    fn model(&self) -> &'a dyn Builtins {
        self.models[self.state]
    }

    /// A context with more derivatives over `vars` (this one's first).
    fn deeper(
        &self,
        wrt: &[Var],
        extra: usize,
        pos: usize,
    ) -> Result<(NCtx<'a>, Vec<usize>), Fail> {
        let order = self.order + extra;
        if order > MAX_ORDER {
            return Err(Fail::new(pos, format!("derivatives of order {order} of a numeric-only expression (at most {MAX_ORDER}: write the expression exactly or nest fewer grad/jacobian/hessian)")));
        }
        let mut vars = self.vars.clone();
        for v in wrt {
            if !vars.contains(v) {
                vars.push(*v);
            }
        }
        let idx = wrt
            .iter()
            .map(|v| vars.iter().position(|x| x == v).expect("just added"))
            .collect();
        let ctx = NCtx {
            prog: self.prog,
            models: self.models,
            store: self.store,
            state: self.state,
            key: self.key,
            vars,
            order,
            memo: RefCell::default(),
            methods: RefCell::default(),
        };
        Ok((ctx, idx))
    }

    /// The jet of a variable at this state.
    fn var(&self, v: Var, pos: usize) -> Result<Jet2, Fail> {
        let x = super::builtins::number(self.model(), v).ok_or_else(|| {
            Fail::missing(
                pos,
                format!("`{}` has no numeric value at the state", v.name()),
            )
        })?;
        Ok(match self.vars.iter().position(|w| *w == v) {
            Some(i) => Jet2::var(x, i, self.vars.len(), self.order),
            None => Jet2::c(x),
        })
    }

    pub fn eval(&self, n: &Node) -> Result<JMat, Fail> {
        let pos = n.pos;
        let out = match &n.kind {
            NodeKind::Num(x, _) => JMat::scalar(Jet2::c(*x)),
            NodeKind::Text(_) => {
                return Err(Fail::new(pos, "a string is only an option of norm()"))
            }
            NodeKind::Pi => JMat::scalar(Jet2::c(std::f64::consts::PI)),
            NodeKind::Var(v) => JMat::scalar(self.var(*v, pos)?),
            NodeKind::Vector(vs) => {
                let data = vs
                    .iter()
                    .map(|v| self.var(*v, pos))
                    .collect::<Result<Vec<_>, _>>()?;
                JMat {
                    rows: data.len(),
                    cols: 1,
                    data,
                }
            }
            NodeKind::Def { at, targets, .. } => self.definition(*at, targets, pos)?,
            NodeKind::Builtin(name, args) => self.builtin(name, args, n.dims, pos)?,
            NodeKind::Neg(x) => self.eval(x)?.map(Jet2::neg),
            NodeKind::Transpose(x) => self.eval(x)?.transpose(),
            NodeKind::Bin(op, l, r) => self.binary(*op, &self.eval(l)?, &self.eval(r)?, pos)?,
            NodeKind::Matrix(rows) => self.literal(rows, pos)?,
            NodeKind::Index(x, idx) => {
                let a = self.eval(x)?;
                funcs::index(Dims::new(a.rows, a.cols), idx, pos)?;
                let k = if idx.len() == 2 {
                    (idx[0] - 1) * a.cols + idx[1] - 1
                } else {
                    idx[0] - 1
                };
                JMat::scalar(a.data[k].clone())
            }
            NodeKind::Call(f, args) => self.call(*f, args, pos)?,
            NodeKind::Diff(f, body, wrt) => self.diff(*f, body, wrt, pos)?,
            NodeKind::Subs(..) => {
                let x = self.exact_of(n, "subs()")?;
                self.exact_jets(&x, pos)?
            }
        };
        if let Some(bad) = out.data.iter().find(|x| !x.is_finite()) {
            let what = if bad.v.is_finite() {
                "a derivative that is not a finite number"
            } else {
                "a value that is not a finite number"
            };
            return Err(Fail::shapes(pos, format!("the operation here gives {what} (a division by zero or a function outside its domain)"), &[Dims::new(out.rows, out.cols)]));
        }
        Ok(out)
    }

    fn definition(
        &self,
        at: Option<usize>,
        targets: &[Option<usize>],
        pos: usize,
    ) -> Result<JMat, Fail> {
        let j = targets[self.state].expect("resolved for the states the entry applies to");
        let s = at.unwrap_or(self.state);
        let slot = self.store.get(j, s);
        if s != self.state || self.vars.is_empty() {
            return match &slot.numeric {
                Ok(m) => Ok(JMat::from_values(m)),
                Err(f) => Err(Fail { pos, ..f.clone() }),
            };
        }
        if let Some(m) = self.memo.borrow().get(&j) {
            return Ok(m.clone());
        }
        let m = match &slot.exact {
            Some(x) => {
                let cache = &self.store.compiled;
                let has_vars = || !x.vars().is_empty();
                match cache.constant_jets((j, s), has_vars, || self.exact_jets(x, pos))? {
                    Some(m) => m,
                    None => self.exact_jets(x, pos)?,
                }
            }
            None => self.eval(&self.prog.entries[j].node)?,
        };
        self.memo.borrow_mut().insert(j, m.clone());
        Ok(m)
    }

    /// The exact value of a node (for subs, sup_norm), or why it has none.
    fn exact_of(&self, n: &Node, what: &str) -> Result<ExactMatrix, Fail> {
        let mut x = XCtx::new(self.model(), self.store, self.state, self.key);
        x.force = true;
        x.eval(n).map_err(|f| match f.kind {
            FailKind::NotExact => Fail::new(
                n.pos,
                format!("{what} needs an exact expression, but {}", f.message),
            ),
            _ => f,
        })
    }

    /// An exact matrix evaluated with jets at this state.
    pub fn exact_jets(&self, x: &ExactMatrix, pos: usize) -> Result<JMat, Fail> {
        let mut vals: HashMap<Var, Jet2> = HashMap::new();
        for v in x.vars() {
            vals.insert(v, self.var(v, pos)?);
        }
        let data = x.entries.iter().map(|r| ratfun_jet(r, &vals)).collect();
        Ok(JMat {
            rows: x.rows,
            cols: x.cols,
            data,
        })
    }

    fn builtin(&self, name: &str, args: &[Node], dims: Dims, pos: usize) -> Result<JMat, Fail> {
        let args = args
            .iter()
            .map(|a| self.arg(a))
            .collect::<Result<Vec<_>, _>>()?;
        let t = self
            .model()
            .numeric(name, &args, &self.vars, self.order)
            .map_err(|m| Fail::new(pos, format!("{name}: {m}")))?;
        let k = self.vars.len();
        let shape_ok = |m: &DMatrix<f64>| Some(m.shape()) == dims.known();
        let counts_ok =
            self.order == 0 || (t.first.len() == k && (self.order < 2 || t.second.len() == k * k));
        if !shape_ok(&t.value) || !t.first.iter().chain(&t.second).all(shape_ok) || !counts_ok {
            return Err(Fail::new(pos, format!("the model's `{name}` does not match its signature {dims} or the {k} derivatives of order {} asked for", self.order)));
        }
        Ok(if self.order == 0 {
            JMat::from_values(&t.value)
        } else {
            JMat::from_parts(
                &t.value,
                &t.first,
                if self.order >= 2 { &t.second } else { &[] },
            )
        })
    }

    /// A built-in's argument: exact where it can be, with its numbers.
    fn arg(&self, a: &Node) -> Result<Arg, Fail> {
        let mut x = XCtx::new(self.model(), self.store, self.state, self.key);
        let mut arg = x.arg(a)?;
        if arg.numeric.is_none() {
            let plain = NCtx::new(self.prog, self.models, self.store, self.state, self.key);
            arg.numeric = match plain.eval(a) {
                Ok(m) => Some(m.values()),
                Err(f) if f.kind == FailKind::Missing => None,
                Err(f) => return Err(f),
            };
        }
        Ok(arg)
    }

    fn binary(&self, op: BinOp, a: &JMat, b: &JMat, pos: usize) -> Result<JMat, Fail> {
        let (da, db) = (Dims::new(a.rows, a.cols), Dims::new(b.rows, b.cols));
        funcs::binary(op, da, db, pos)?;
        Ok(match op {
            BinOp::Add => a.zip(b, Jet2::add),
            BinOp::Sub => a.zip(b, Jet2::sub),
            BinOp::Mul if da.is_scalar() => b.map(|y| a.data[0].mul(y)),
            BinOp::Mul if db.is_scalar() => a.map(|x| x.mul(&b.data[0])),
            BinOp::Mul => a.matmul(b),
            BinOp::Div => {
                if b.data[0].v == 0.0 {
                    return Err(Fail::new(pos, "division by zero"));
                }
                a.map(|x| x.div(&b.data[0]))
            }
            BinOp::Pow => self.power(a, &b.data[0], pos)?,
        })
    }

    fn power(&self, a: &JMat, e: &Jet2, pos: usize) -> Result<JMat, Fail> {
        let int =
            (e.is_constant() && e.v.fract() == 0.0 && e.v.abs() <= 1000.0).then_some(e.v as i32);
        if a.rows * a.cols == 1 {
            let x = &a.data[0];
            return Ok(JMat::scalar(match int {
                Some(n) => {
                    if n < 0 && x.v == 0.0 {
                        return Err(Fail::new(pos, "a negative power of zero"));
                    }
                    x.powi(n)
                }
                None if x.v > 0.0 => {
                    // x^e = exp(e ln x).
                    let l = x.lift(x.v.ln(), 1.0 / x.v, -1.0 / (x.v * x.v));
                    let p = l.mul(e);
                    p.lift(p.v.exp(), p.v.exp(), p.v.exp())
                }
                None => {
                    return Err(Fail::new(
                        pos,
                        format!("a non-integer power of the non-positive number {}", x.v),
                    ))
                }
            }));
        }
        let Some(n) = int else {
            return Err(Fail::new(
                pos,
                "a matrix power needs an integer constant exponent",
            ));
        };
        let base = if n < 0 {
            nlinalg::inv(a, pos)?
        } else {
            a.clone()
        };
        let mut out = JMat::eye(a.rows);
        for _ in 0..n.unsigned_abs() {
            out = out.matmul(&base);
        }
        Ok(out)
    }

    fn literal(&self, rows: &[Vec<Node>], pos: usize) -> Result<JMat, Fail> {
        let blocks: Vec<Vec<JMat>> = rows
            .iter()
            .map(|r| r.iter().map(|x| self.eval(x)).collect())
            .collect::<Result<_, _>>()?;
        let shapes: Vec<Vec<(Dims, usize)>> = blocks
            .iter()
            .zip(rows)
            .map(|(r, n)| {
                r.iter()
                    .zip(n)
                    .map(|(b, x)| (Dims::new(b.rows, b.cols), x.pos))
                    .collect()
            })
            .collect();
        let (nr, nc) = funcs::literal(&shapes, pos)?.known().expect("known blocks");
        let mut out = JMat::zeros(nr, nc);
        let mut r0 = 0;
        for row in &blocks {
            let mut c0 = 0;
            for b in row {
                for i in 0..b.rows {
                    for j in 0..b.cols {
                        out.data[(r0 + i) * nc + c0 + j] = b.at(i, j).clone();
                    }
                }
                c0 += b.cols;
            }
            r0 += row[0].rows;
        }
        Ok(out)
    }
}

/// A rational function of the symbolic core evaluated with jets.
fn ratfun_jet(r: &RatFun, vals: &HashMap<Var, Jet2>) -> Jet2 {
    let n = expr_jet(&r.num, vals);
    if r.den == Expr::one() {
        return n;
    }
    n.div(&expr_jet(&r.den, vals))
}

/// Σ c · Π x^e · (1 | cos k·θ | sin k·θ) with jets.
fn expr_jet(e: &Expr, vals: &HashMap<Var, Jet2>) -> Jet2 {
    let mut s = Jet2::c(0.0);
    for ((m, h), c) in e.terms() {
        let mut t = Jet2::c(c.to_f64());
        for &(v, p) in m.factors() {
            t = t.mul(&vals[&v].powi(p as i32));
        }
        if let Some(k) = h.freq() {
            let theta = k.pairs().iter().fold(Jet2::c(0.0), |a, &(j, kj)| {
                a.add(&vals[&Var::of_angle(j)].scale(kj as f64))
            });
            let (sn, cs) = theta.v.sin_cos();
            let hj = match h {
                Harmonic::Cos(_) => theta.lift(cs, -sn, -cs),
                _ => theta.lift(sn, cs, -sn),
            };
            t = t.mul(&hj);
        }
        s = s.add(&t);
    }
    s
}

impl NCtx<'_> {
    fn call(&self, f: Func, args: &[Node], pos: usize) -> Result<JMat, Fail> {
        match f {
            Func::SupNorm => return self.sup_norm(&args[0], pos),
            Func::Rank => return self.rank(&args[0], pos),
            Func::NSolve | Func::At | Func::ArgMax | Func::ArgMin => {
                return self.nsolve(f, args, pos)
            }
            _ => {}
        }
        let vals: Vec<JMat> = args
            .iter()
            .filter(|a| !matches!(a.kind, NodeKind::Text(_)))
            .map(|a| self.eval(a))
            .collect::<Result<_, _>>()?;
        let ints = integer_args(args);
        let mut dims: Vec<Dims> = vals.iter().map(|m| Dims::new(m.rows, m.cols)).collect();
        dims.resize(args.len(), Dims::scalar());
        funcs::call(f, &dims, &ints, 0, pos)?;
        let a = &vals[0];
        if f.is_elementwise() {
            return elementwise(f, &vals, pos);
        }
        let s = |x: Jet2| JMat::scalar(x);
        Ok(match f {
            Func::Inv => nlinalg::inv(a, pos)?,
            Func::Solve => nlinalg::solve(a, &vals[1], pos)?,
            Func::Det => s(nlinalg::det(a)),
            Func::Trace => s(nlinalg::trace(a)),
            Func::Pinv if vals.len() == 2 => nlinalg::pinv_weighted(a, &vals[1], pos)?,
            Func::Pinv if a.is_constant() => spectral::pinv_svd(a, pos)?,
            Func::Pinv => nlinalg::pinv_full_rank(a, pos)?,
            Func::Dls => nlinalg::dls(a, &vals[1].data[0], pos)?,
            Func::Norm => s(spectral::norm(a, args.len() == 2, pos)?),
            Func::Eig => spectral::eig(a, pos)?,
            Func::Svd => spectral::svd(a, pos)?,
            Func::Null => spectral::null(a, pos)?,
            Func::Minors => nlinalg::minors(a, ints[1].unwrap_or(1)),
            Func::LeadingMinors => nlinalg::leading_minors(a),
            Func::Eye => JMat::eye(ints[0].unwrap_or(1)),
            Func::Zeros | Func::Ones => {
                let (r, c) = (
                    ints[0].unwrap_or(1),
                    ints.get(1).copied().flatten().or(ints[0]).unwrap_or(1),
                );
                JMat::from_fn(r, c, |_, _| {
                    Jet2::c(if f == Func::Ones { 1.0 } else { 0.0 })
                })
            }
            Func::Diag => nlinalg::diag(a),
            Func::Skew => nlinalg::skew(a),
            Func::Cond => super::beyond::cond(a, pos)?,
            Func::Lp => super::linprog::lp(&vals, pos, &self.methods)?,
            Func::Feasible => super::linprog::feasible(&vals, pos)?,
            _ => unreachable!("handled by the resolver or above: {f:?}"),
        })
    }

    fn sup_norm(&self, arg: &Node, pos: usize) -> Result<JMat, Fail> {
        let x = self.exact_of(arg, "sup_norm()")?;
        let model = self.model();
        let (b, method) = bound::sup_norm(&x, &|v| super::builtins::number(model, v), pos)?;
        self.methods.borrow_mut().push(method);
        Ok(JMat::scalar(Jet2::c(b)))
    }

    /// The numerical rank at the state; the generic rank of an exact matrix whose
    /// symbols have no values.
    fn rank(&self, arg: &Node, pos: usize) -> Result<JMat, Fail> {
        let r = match self.eval(arg) {
            Ok(a) => spectral::rank(&a.values(), pos)?,
            Err(f) if f.kind == FailKind::Missing => {
                let x = self.exact_of(arg, "rank() without numbers")?;
                let mut xc = XCtx::new(self.model(), self.store, self.state, self.key);
                xlinalg::rank(&mut xc.budget, &x, pos)?
            }
            Err(f) => return Err(f),
        };
        Ok(JMat::scalar(Jet2::c(r as f64)))
    }

    /// grad / jacobian / hessian by one or two more orders of jets.
    fn diff(&self, f: Func, body: &Node, wrt: &[Var], pos: usize) -> Result<JMat, Fail> {
        let extra = if f == Func::Hessian { 2 } else { 1 };
        let (ctx, idx) = self.deeper(wrt, extra, pos)?;
        let a = ctx.eval(body)?;
        self.methods.borrow_mut().extend(ctx.methods.into_inner());
        funcs::call(f, &[Dims::new(a.rows, a.cols)], &[], wrt.len(), pos)?;
        let m = self.vars.len();
        let d = |x: &Jet2, i: usize| x.derivative(i).project(m);
        let k = idx.len();
        Ok(match f {
            Func::Grad => JMat::from_fn(k, 1, |i, _| d(&a.data[0], idx[i])),
            Func::Hessian => JMat::from_fn(k, k, |i, j| d(&a.data[0].derivative(idx[i]), idx[j])),
            _ => JMat::from_fn(a.data.len(), k, |i, j| d(&a.data[i], idx[j])),
        })
    }
}

/// The scalar functions, entry by entry, with their domains checked.
/// sign(x): −1, 0 or 1.
fn sign(v: f64) -> f64 {
    if v == 0.0 {
        0.0
    } else {
        v.signum()
    }
}

/// The elementwise functions on jets (min, max, sign and step piecewise: the branch
/// taken at the value, refused where the branches meet with different derivatives).
pub(crate) fn elementwise(f: Func, vals: &[JMat], pos: usize) -> Result<JMat, Fail> {
    let a = &vals[0];
    let mut out = Vec::with_capacity(a.data.len());
    for (k, x) in a.data.iter().enumerate() {
        let outside = |what: &str| Fail::new(pos, format!("{}() of {}: {what}", f.name(), x.v));
        let y = match f {
            Func::Atan2 => atan2(x, &vals[1].data[k], pos)?,
            Func::Min | Func::Max => extremum(f, x, &vals[1].data[k]).map_err(outside)?,
            Func::Asin | Func::Acos | Func::Atan => inverse_trig(f, x).map_err(outside)?,
            _ => unary(f, x).map_err(outside)?,
        };
        out.push(y);
    }
    Ok(JMat {
        rows: a.rows,
        cols: a.cols,
        data: out,
    })
}

/// sqrt, sin, cos, tan, exp, ln, abs, sign and step of one jet entry: f(v), f′(v), f″(v);
/// the error says why the value or its derivative does not exist.
fn unary(f: Func, x: &Jet2) -> Result<Jet2, &'static str> {
    let v = x.v;
    Ok(match f {
        Func::Sqrt if v < 0.0 => return Err("the argument is negative"),
        Func::Sqrt if v == 0.0 && !x.is_constant() => return Err("sqrt has no derivative at 0"),
        Func::Sqrt if v == 0.0 => Jet2::c(0.0),
        Func::Sqrt => x.sqrt(),
        Func::Sin => x.lift(v.sin(), v.cos(), -v.sin()),
        Func::Cos => x.lift(v.cos(), -v.sin(), -v.cos()),
        Func::Tan if v.cos().abs() < 1e-300 => return Err("tan is infinite there"),
        Func::Tan => {
            let t = v.tan();
            x.lift(t, 1.0 + t * t, 2.0 * t * (1.0 + t * t))
        }
        Func::Exp => x.lift(v.exp(), v.exp(), v.exp()),
        Func::Ln if v <= 0.0 => return Err("the argument is not positive"),
        Func::Ln => x.lift(v.ln(), 1.0 / v, -1.0 / (v * v)),
        Func::Abs if v == 0.0 && !x.is_constant() => return Err("abs has no derivative at 0"),
        Func::Abs => x.lift(v.abs(), v.signum(), 0.0),
        Func::Sign | Func::Step if v == 0.0 && !x.is_constant() => {
            return Err("the jump at 0 has no derivative")
        }
        Func::Sign => x.lift(sign(v), 0.0, 0.0),
        Func::Step => x.lift(if v >= 0.0 { 1.0 } else { 0.0 }, 0.0, 0.0),
        _ => unreachable!("elementwise functions only"),
    })
}

/// asin, acos, atan of one jet entry: d asin = 1/√(1 − v²), d acos = −1/√(1 − v²),
/// d atan = 1/(1 + v²), with their second derivatives.
fn inverse_trig(f: Func, x: &Jet2) -> Result<Jet2, &'static str> {
    let v = x.v;
    Ok(match f {
        Func::Asin | Func::Acos if v.abs() > 1.0 => return Err("the argument is outside [-1, 1]"),
        Func::Asin | Func::Acos if v.abs() == 1.0 && !x.is_constant() => {
            return Err("no derivative at ±1")
        }
        Func::Asin => x.lift(
            v.asin(),
            1.0 / (1.0 - v * v).sqrt(),
            v / (1.0 - v * v).powf(1.5),
        ),
        Func::Acos => x.lift(
            v.acos(),
            -1.0 / (1.0 - v * v).sqrt(),
            -v / (1.0 - v * v).powf(1.5),
        ),
        _ => x.lift(
            v.atan(),
            1.0 / (1.0 + v * v),
            -2.0 * v / (1.0 + v * v).powi(2),
        ),
    })
}

/// min(x, y) or max(x, y) of one entry: the branch taken at the values, refused where
/// the two meet with different derivatives.
fn extremum(f: Func, x: &Jet2, y: &Jet2) -> Result<Jet2, &'static str> {
    if x.v == y.v && !x.is_constant() && x != y {
        return Err("the two branches meet there with different derivatives");
    }
    let first = (x.v <= y.v) == (f == Func::Min);
    Ok(if first { x.clone() } else { y.clone() })
}

/// atan2(y, x) with ∂/∂y = x/r², ∂/∂x = −y/r² and their second partials.
fn atan2(y: &Jet2, x: &Jet2, pos: usize) -> Result<Jet2, Fail> {
    let r2 = x.v * x.v + y.v * y.v;
    if r2 == 0.0 {
        return Err(Fail::new(pos, "atan2(0, 0) is undefined"));
    }
    let (fy, fx) = (x.v / r2, -y.v / r2);
    let r4 = r2 * r2;
    let fyy = -2.0 * x.v * y.v / r4;
    let fxx = 2.0 * x.v * y.v / r4;
    let fxy = (y.v * y.v - x.v * x.v) / r4;
    Ok(y.lift2(x, y.v.atan2(x.v), [fy, fx], [fyy, fxy, fxx]))
}

impl NCtx<'_> {
    /// `nsolve` and `at` ([`super::nsolve`]): f evaluated again, with jets over the
    /// variables asked for, at the trial model that replaces the state's.
    fn nsolve(&self, func: Func, args: &[Node], pos: usize) -> Result<JMat, Fail> {
        let NodeKind::Vector(unknowns) = &args[1].kind else {
            return Err(Fail::new(pos, "nsolve(f, x, …): x lists the unknowns"));
        };
        let rest: Vec<JMat> = args[2..]
            .iter()
            .map(|a| self.eval(a))
            .collect::<Result<_, _>>()?;
        let f = |m: &dyn Builtins, vars: Vec<Var>| -> Result<JMat, Fail> {
            let models: Vec<&dyn Builtins> = (0..self.models.len())
                .map(|s| if s == self.state { m } else { self.models[s] })
                .collect();
            let mut inner = NCtx::new(self.prog, &models, self.store, self.state, self.key);
            inner.vars = vars;
            inner.order = 1;
            inner.eval(&args[0])
        };
        let call = super::nsolve::Call {
            unknowns,
            model: self.model(),
            state: self.state,
            cache: &self.store.compiled,
            outer: &self.vars,
            order: self.order,
            f: &f,
            methods: &self.methods,
        };
        match func {
            Func::At => super::nsolve::at(&call, &rest[0], pos),
            Func::ArgMax => super::extremum::search(&call, &rest, true, pos),
            Func::ArgMin => super::extremum::search(&call, &rest, false, pos),
            _ => super::nsolve::solve(&call, &rest, pos),
        }
    }
}
