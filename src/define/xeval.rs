//! The exact evaluator: a typed node → [`ExactMatrix`], or a `NotExact` failure that
//! sends the definition to the numeric evaluator.

use nalgebra::DMatrix;

use super::builtins::{Arg, Builtins};
use super::error::{Dims, Fail, FailKind};
use super::exact::{self, constant, matmul, mul, powi, small_integer, zero, ExactMatrix, Linear};
use super::funcs::{self, Func};
use super::program::{integer_args, Node, NodeKind};
use super::store::Store;
use super::syntax::BinOp;
use super::xlinalg;
use crate::symbolic::linalg::StageBudget;
use num_rational::BigRational;
use num_traits::One;

use crate::symbolic::{Angle, Expr, RatFun, Var};

pub(crate) struct XCtx<'a> {
    pub model: &'a dyn Builtins,
    pub store: &'a Store,
    pub state: usize,
    pub budget: StageBudget,
    /// Read the robot's built-ins exactly even where the domain is numeric (the argument
    /// of sup_norm and subs, which only exist exactly).
    pub force: bool,
}

impl XCtx<'_> {
    pub fn new<'a>(model: &'a dyn Builtins, store: &'a Store, state: usize, key: &str) -> XCtx<'a> {
        XCtx {
            model,
            store,
            state,
            budget: StageBudget::stage(format!("exact evaluation of `{key}`")),
            force: false,
        }
    }

    pub fn eval(&mut self, n: &Node) -> Result<ExactMatrix, Fail> {
        let pos = n.pos;
        match &n.kind {
            NodeKind::Num(_, text) => Ok(ExactMatrix::scalar(constant(exact::decimal(text, pos)?))),
            NodeKind::Text(_) => Err(Fail::new(pos, "a string is only an option of norm()")),
            NodeKind::Pi => Ok(ExactMatrix::scalar(RatFun::from(
                Expr::var(exact::pi_var()),
            ))),
            NodeKind::Var(v) => Ok(ExactMatrix::scalar(RatFun::from(Expr::var(*v)))),
            NodeKind::Vector(vs) => Ok(ExactMatrix::from_fn(vs.len(), 1, |i, _| {
                RatFun::from(Expr::var(vs[i]))
            })),
            NodeKind::Def { name, at, targets } => self.definition(name, *at, targets, pos),
            NodeKind::Builtin(name, args) => self.builtin(name, args, n.dims, pos),
            NodeKind::Neg(x) => self.eval(x)?.map(|e| Ok(-e)),
            NodeKind::Transpose(x) => Ok(self.eval(x)?.transpose()),
            NodeKind::Bin(op, l, r) => {
                let (a, b) = (self.eval(l)?, self.eval(r)?);
                self.binary(*op, &a, &b, r, pos)
            }
            NodeKind::Matrix(rows) => self.literal(rows, pos),
            NodeKind::Index(x, idx) => {
                let a = self.eval(x)?;
                funcs::index(a.dims(), idx, pos)?;
                let k = if idx.len() == 2 {
                    (idx[0] - 1) * a.cols + idx[1] - 1
                } else {
                    idx[0] - 1
                };
                Ok(ExactMatrix::scalar(a.entries[k].clone()))
            }
            NodeKind::Call(f, args) => self.call(*f, args, pos),
            NodeKind::Diff(f, body, wrt) => {
                let a = self.eval(body)?;
                funcs::call(*f, &[a.dims()], &[], wrt.len(), pos)?;
                Ok(diff(*f, &a, wrt))
            }
            NodeKind::Subs(body, v, value) => {
                let a = self.eval(body)?;
                let angle = constant_angle(value, self)?;
                // An angle such as pi has no exact value of its own, only inside cos/sin.
                let x = match self.eval(value) {
                    Ok(val) => Some(val.entries[0].clone()),
                    Err(f) if f.kind == FailKind::NotExact && angle.is_some() => None,
                    Err(f) => return Err(f),
                };
                let b = &mut self.budget;
                a.map(|e| exact::subs(b, e, *v, x.as_ref(), angle.as_ref(), pos))
            }
        }
    }

    fn definition(
        &mut self,
        name: &str,
        at: Option<usize>,
        targets: &[Option<usize>],
        pos: usize,
    ) -> Result<ExactMatrix, Fail> {
        let j = targets[self.state].expect("resolved for the states the entry applies to");
        let slot = self.store.get(j, at.unwrap_or(self.state));
        match &slot.exact {
            Some(x) => Ok((**x).clone()),
            None => Err(Fail::not_exact(
                pos,
                format!("`{name}` is numeric ({})", slot.why_numeric()),
            )),
        }
    }

    fn builtin(
        &mut self,
        name: &str,
        args: &[Node],
        dims: Dims,
        pos: usize,
    ) -> Result<ExactMatrix, Fail> {
        let sig = self.model.signature(name).expect("resolved built-in");
        if !sig.exact && !self.force {
            return Err(Fail::not_exact(
                pos,
                format!("`{name}` has no exact form in this model"),
            ));
        }
        let args = args
            .iter()
            .map(|a| self.arg(a))
            .collect::<Result<Vec<_>, _>>()?;
        let rows = self
            .model
            .exact(name, &args)
            .map_err(|m| Fail::new(pos, format!("{name}: {m}")))?;
        let r = rows.len();
        let c = rows.first().map_or(0, Vec::len);
        if Some((r, c)) != dims.known() || rows.iter().any(|x| x.len() != c) {
            return Err(Fail::new(
                pos,
                format!("the model's exact `{name}` is {r}×{c}, its signature says {dims}"),
            ));
        }
        Ok(ExactMatrix::from_fn(r, c, |i, j| {
            RatFun::from(rows[i][j].clone())
        }))
    }

    /// A built-in's argument, in both domains where it has them.
    pub fn arg(&mut self, a: &Node) -> Result<Arg, Fail> {
        let x = match self.eval(a) {
            Ok(x) => Some(x),
            Err(f) if f.kind == FailKind::NotExact => None,
            Err(f) => return Err(f),
        };
        let numeric = x
            .as_ref()
            .and_then(|x| values(x, &|v| super::builtins::number(self.model, v)));
        Ok(Arg {
            numeric,
            exact: x.map(|x| x.to_rows()),
        })
    }

    fn binary(
        &mut self,
        op: BinOp,
        a: &ExactMatrix,
        b: &ExactMatrix,
        rhs: &Node,
        pos: usize,
    ) -> Result<ExactMatrix, Fail> {
        funcs::binary(op, a.dims(), b.dims(), pos)?;
        let bud = &mut self.budget;
        match op {
            BinOp::Add | BinOp::Sub => {
                let s = if op == BinOp::Add { 1 } else { -1 };
                let mut out = a.clone();
                for (x, y) in out.entries.iter_mut().zip(&b.entries) {
                    let minus;
                    let y = if s > 0 {
                        y
                    } else {
                        minus = -y;
                        &minus
                    };
                    *x = exact::add_into(bud, std::mem::replace(x, exact::zero()), y, pos)?;
                }
                Ok(out)
            }
            BinOp::Mul if a.rows * a.cols == 1 => b.map(|y| mul(bud, &a.entries[0], y, pos)),
            BinOp::Mul if b.rows * b.cols == 1 => a.map(|x| mul(bud, x, &b.entries[0], pos)),
            BinOp::Mul => matmul(bud, a, b, pos),
            BinOp::Div => {
                let d = &b.entries[0];
                if d.is_zero() {
                    return Err(Fail::new(pos, "division by zero"));
                }
                let inv = d.inv().map_err(|e| Fail::new(pos, e.message))?;
                a.map(|x| mul(bud, x, &inv, pos))
            }
            BinOp::Pow => {
                let Some(n) = small_integer(&b.entries[0]) else {
                    return Err(Fail::not_exact(rhs.pos, "a power with an exponent that is not an integer constant (|n| ≤ 1000) is computed numerically"));
                };
                self.power(a, n, pos)
            }
        }
    }

    fn power(&mut self, a: &ExactMatrix, n: i64, pos: usize) -> Result<ExactMatrix, Fail> {
        let bud = &mut self.budget;
        if a.rows * a.cols == 1 {
            let x = &a.entries[0];
            if n < 0 && x.is_zero() {
                return Err(Fail::new(pos, "a negative power of zero"));
            }
            let p = powi(bud, x, n.unsigned_abs() as u32, pos)?;
            return Ok(ExactMatrix::scalar(if n < 0 {
                p.inv().map_err(|e| Fail::new(pos, e.message))?
            } else {
                p
            }));
        }
        let base = if n < 0 {
            xlinalg::inv(bud, a, pos)?
        } else {
            a.clone()
        };
        let mut out = ExactMatrix::from_fn(a.rows, a.rows, |i, j| {
            if i == j {
                RatFun::from(Expr::one())
            } else {
                zero()
            }
        });
        for _ in 0..n.unsigned_abs() {
            out = matmul(bud, &out, &base, pos)?;
        }
        Ok(out)
    }

    fn literal(&mut self, rows: &[Vec<Node>], pos: usize) -> Result<ExactMatrix, Fail> {
        let blocks: Vec<Vec<ExactMatrix>> = rows
            .iter()
            .map(|r| r.iter().map(|x| self.eval(x)).collect())
            .collect::<Result<_, _>>()?;
        let shapes: Vec<Vec<(Dims, usize)>> = blocks
            .iter()
            .zip(rows)
            .map(|(r, n)| r.iter().zip(n).map(|(b, x)| (b.dims(), x.pos)).collect())
            .collect();
        let d = funcs::literal(&shapes, pos)?;
        let (nr, nc) = d.known().expect("blocks have known shapes");
        let mut out = vec![zero(); nr * nc];
        let mut r0 = 0;
        for row in &blocks {
            let mut c0 = 0;
            for b in row {
                for i in 0..b.rows {
                    for j in 0..b.cols {
                        out[(r0 + i) * nc + c0 + j] = b.at(i, j).clone();
                    }
                }
                c0 += b.cols;
            }
            r0 += row[0].rows;
        }
        Ok(ExactMatrix {
            rows: nr,
            cols: nc,
            entries: out,
        })
    }
}

impl XCtx<'_> {
    fn call(&mut self, f: Func, args: &[Node], pos: usize) -> Result<ExactMatrix, Fail> {
        if numeric_here(f) {
            return Err(Fail::not_exact(
                pos,
                format!("{}() is computed numerically", f.name()),
            ));
        }
        if matches!(f, Func::Sin | Func::Cos) {
            return self.harmonic(f == Func::Cos, &args[0], pos);
        }
        let vals: Vec<ExactMatrix> = args
            .iter()
            .map(|a| self.eval(a))
            .collect::<Result<_, _>>()?;
        let ints = integer_args(args);
        let dims: Vec<Dims> = vals.iter().map(ExactMatrix::dims).collect();
        funcs::call(f, &dims, &ints, 0, pos)?;
        let b = &mut self.budget;
        let a = &vals[0];
        Ok(match f {
            Func::Sqrt => a.map(|x| exact::sqrt(x, pos))?,
            Func::Abs => a.map(|x| exact::abs(x, pos))?,
            Func::Sign | Func::Step => a.map(|x| exact::jump(f == Func::Sign, x, pos))?,
            Func::Min | Func::Max => exact::min_max(f == Func::Min, a, &vals[1], pos)?,
            Func::Inv => xlinalg::inv(b, a, pos)?,
            Func::Det => ExactMatrix::scalar(xlinalg::det(b, a, pos)?),
            Func::Trace => ExactMatrix::scalar(xlinalg::trace(b, a, pos)?),
            Func::Null => xlinalg::null(b, a, pos)?,
            Func::Minors => xlinalg::minors(b, a, ints[1].unwrap_or(1), pos)?,
            Func::LeadingMinors => xlinalg::leading_minors(b, a, pos)?,
            Func::Solve => xlinalg::solve(b, a, &vals[1], pos)?,
            Func::Eye | Func::Zeros | Func::Ones => constant_matrix(f, &ints),
            Func::Diag => diag(a),
            Func::Skew => skew(a),
            _ => {
                return Err(Fail::not_exact(
                    pos,
                    format!("{}() is computed numerically", f.name()),
                ))
            }
        })
    }

    /// sin/cos elementwise of exact linear angles.
    fn harmonic(&mut self, is_cos: bool, arg: &Node, pos: usize) -> Result<ExactMatrix, Fail> {
        if arg.dims.is_scalar() {
            if let Some(lin) = linear_node(arg, self)? {
                return Ok(ExactMatrix::scalar(RatFun::from(
                    lin.harmonic(is_cos, pos)?,
                )));
            }
        }
        let a = self.eval(arg)?;
        let model = self.model;
        a.map(|x| {
            let lin = Linear::of(x, &|j| model.is_revolute(j as usize), arg.pos)?;
            Ok(RatFun::from(lin.harmonic(is_cos, pos)?))
        })
    }
}

/// The linear angle of a scalar node read from its syntax (keeps `pi` exact), or
/// `None` when the syntax is not linear (the value is then read from its exact form).
fn linear_node(n: &Node, x: &mut XCtx) -> Result<Option<Linear>, Fail> {
    let rat = |l: &Option<Linear>| l.as_ref().and_then(|l| l.as_rational().cloned());
    Ok(match &n.kind {
        NodeKind::Num(_, text) => Some(Linear::constant(Angle::rational(exact::decimal(
            text, n.pos,
        )?))),
        NodeKind::Pi => Some(Linear::constant(Angle::pi_times(1, 1))),
        NodeKind::Var(v) => match (v.joint_q(), v.angle_index()) {
            (Some(j), _) if x.model.is_revolute(j as usize) => Some(Linear::joint(j)),
            (None, Some(j)) => Some(Linear::joint(j)),
            _ => None,
        },
        NodeKind::Neg(a) => linear_node(a, x)?.map(|l| l.scale(&-BigRational::one())),
        NodeKind::Bin(op @ (BinOp::Add | BinOp::Sub), l, r) => {
            let (a, b) = (linear_node(l, x)?, linear_node(r, x)?);
            match (a, b) {
                (Some(a), Some(b)) => Some(if *op == BinOp::Add {
                    a.plus(b)
                } else {
                    a.plus(b.scale(&-BigRational::one()))
                }),
                _ => None,
            }
        }
        NodeKind::Bin(BinOp::Mul, l, r) => {
            let (a, b) = (linear_node(l, x)?, linear_node(r, x)?);
            match (rat(&a), rat(&b)) {
                (Some(q), _) => b.map(|b| b.scale(&q)),
                (_, Some(q)) => a.map(|a| a.scale(&q)),
                _ => None,
            }
        }
        NodeKind::Bin(BinOp::Div, l, r) => {
            let q = rat(&linear_node(r, x)?).filter(|q| !num_traits::Zero::is_zero(q));
            match q {
                Some(q) => linear_node(l, x)?.map(|a| a.scale(&q.recip())),
                None => None,
            }
        }
        _ => None,
    })
}

/// The constant angle of a `subs` value, when it is one: read from its syntax, else
/// from its exact value (a definition or an entry holding r + r'·π).
fn constant_angle(n: &Node, x: &mut XCtx) -> Result<Option<Angle>, Fail> {
    if let Some(l) = linear_node(n, x)? {
        return Ok(l.joints.is_empty().then_some(l.offset));
    }
    let Ok(v) = x.eval(n) else {
        return Ok(None);
    };
    if v.entries.len() != 1 {
        return Ok(None);
    }
    Ok(Linear::of(&v.entries[0], &|_| false, n.pos)
        .ok()
        .filter(|l| l.joints.is_empty())
        .map(|l| l.offset))
}

/// ∂/∂wrt: grad (column), jacobian (rows of a vector), hessian.
fn diff(f: Func, a: &ExactMatrix, wrt: &[Var]) -> ExactMatrix {
    let k = wrt.len();
    match f {
        Func::Grad => ExactMatrix::from_fn(k, 1, |i, _| a.entries[0].diff(wrt[i])),
        Func::Hessian => {
            let g: Vec<RatFun> = wrt.iter().map(|v| a.entries[0].diff(*v)).collect();
            ExactMatrix::from_fn(k, k, |i, j| g[i].diff(wrt[j]))
        }
        _ => ExactMatrix::from_fn(a.entries.len(), k, |i, j| a.entries[i].diff(wrt[j])),
    }
}

fn diag(a: &ExactMatrix) -> ExactMatrix {
    if a.rows == 1 || a.cols == 1 {
        let n = a.entries.len();
        ExactMatrix::from_fn(
            n,
            n,
            |i, j| if i == j { a.entries[i].clone() } else { zero() },
        )
    } else {
        ExactMatrix::from_fn(a.rows, 1, |i, _| a.at(i, i).clone())
    }
}

/// [v]×: the matrix with [v]× w = v × w.
fn skew(a: &ExactMatrix) -> ExactMatrix {
    let v = &a.entries;
    let z = zero;
    let rows = [
        [z(), -&v[2], v[1].clone()],
        [v[2].clone(), z(), -&v[0]],
        [-&v[1], v[0].clone(), z()],
    ];
    ExactMatrix::from_fn(3, 3, |i, j| rows[i][j].clone())
}

/// The numbers of an exact matrix when every variable has a value.
pub(crate) fn values(x: &ExactMatrix, value: &dyn Fn(Var) -> Option<f64>) -> Option<DMatrix<f64>> {
    let vars: Vec<Var> = x.vars().into_iter().collect();
    let xs: Vec<f64> = vars.iter().map(|v| value(*v)).collect::<Option<_>>()?;
    let mut out = DMatrix::zeros(x.rows, x.cols);
    for i in 0..x.rows {
        for j in 0..x.cols {
            let v = x.at(i, j).compile(&vars).ok()?.eval(&xs);
            if !v.is_finite() {
                return None;
            }
            out[(i, j)] = v;
        }
    }
    Some(out)
}

/// The functions without an exact form here (computed numerically): the numeric-only
/// ones and the transcendental functions other than sin and cos.
fn numeric_here(f: Func) -> bool {
    f.numeric_only()
        || matches!(
            f,
            Func::Tan | Func::Asin | Func::Acos | Func::Atan | Func::Atan2 | Func::Exp | Func::Ln
        )
}

/// `eye(n)`, `zeros(r[, c])`, `ones(r[, c])` from their integer arguments.
fn constant_matrix(f: Func, ints: &[Option<usize>]) -> ExactMatrix {
    let one = || RatFun::from(Expr::one());
    if f == Func::Eye {
        let n = ints[0].unwrap_or(1);
        return ExactMatrix::from_fn(n, n, |i, j| if i == j { one() } else { zero() });
    }
    let (r, c) = (
        ints[0].unwrap_or(1),
        ints.get(1).copied().flatten().or(ints[0]).unwrap_or(1),
    );
    ExactMatrix::from_fn(r, c, |_, _| if f == Func::Ones { one() } else { zero() })
}
