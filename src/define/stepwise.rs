//! `[define]` definitions compiled once for evaluation at many states, in plain f64:
//! what a simulation's control law `tau = "M*(qddot_d + KD*(qdot_d - qdot) + KP*(q_d - q)) + c + g"`
//! and its references `q_d = "[sin(t); …]"` need at every integrator stage.
//!
//! [`StepProgram::compile`] runs the language's static pass ([`Program::compile`]:
//! names, order, cycles, shapes), then lowers every definition to an [`Op`] tree:
//! state-independent subtrees (gains, set-points, constant matrices) are evaluated once
//! and kept as numbers; each built-in the program uses (`M`, `c`, `g`, `J`, `Jdot`,
//! `J_point(2, 0.5)`, …) becomes a slot computed at most once per state
//! ([`super::step_model`]); definitions are memoized per state. No string is parsed
//! after compilation. What has no per-step rule (q̈, which the law determines;
//! `grad`, `eig`, `sup_norm`, …) is refused at compilation, naming the definition.

use std::collections::BTreeMap;

use nalgebra::DMatrix;

use super::error::{DefineError, Fail};
use super::funcs::Func;
use super::jet::JMat;
use super::program::{integer_args, Definition, Node, NodeKind, Program};
use super::robot::{ChainShape, LazyChain, Robot};
use super::step_model::{Slot, StepModel};
use super::syntax::BinOp;
use super::{neval, nlinalg, spectral};

use crate::model::RobotModel;
use crate::symbolic::{Var, VarKind};

/// A lowered node.
#[derive(Clone, Debug)]
enum Op {
    Const(DMatrix<f64>),
    Time,
    /// q_i, q̇_i (0-based).
    Q(usize),
    Qd(usize),
    QVec,
    QdVec,
    /// A built-in's value at the state (its slot, the position of its name).
    Slot(usize, usize),
    /// An earlier definition.
    Entry(usize),
    /// A value the caller sets at each state.
    Input,
    Neg(Box<Op>),
    Transpose(Box<Op>),
    Bin(BinOp, Box<Op>, Box<Op>, usize),
    Matrix(Vec<Vec<Op>>),
    /// The entry (row, col), 0-based.
    Index(Box<Op>, usize, usize),
    /// A function, with `norm(A, 'fro')` flagged, at its position.
    Call(Func, Vec<Op>, bool, usize),
}

/// One compiled definition.
#[derive(Clone, Debug)]
struct Compiled {
    key: String,
    text: String,
    dims: (usize, usize),
    op: Op,
}

/// A checked, lowered table of definitions over a robot model.
#[derive(Clone, Debug)]
pub struct StepProgram {
    entries: Vec<Compiled>,
    slots: Vec<Slot>,
    n: usize,
}

/// A definition that failed at a state: which, when, why.
#[derive(Clone, Debug, PartialEq)]
pub struct StepError {
    pub error: DefineError,
    /// The time of the state [s].
    pub t: f64,
}

impl StepProgram {
    /// Checks and lowers `defs` (in order) for a chain of `shape`; `params` are the
    /// declared symbols with their values; `inputs` (name, rows, cols) are values the
    /// caller sets at each state ([`StepEval::set_input`]), entries `0..inputs.len()`,
    /// readable by every definition.
    pub fn compile(
        defs: &[Definition],
        inputs: &[(&str, usize, usize)],
        shape: &ChainShape,
        params: &BTreeMap<String, f64>,
    ) -> Result<StepProgram, DefineError> {
        let mut all: Vec<Definition> = inputs
            .iter()
            .map(|(name, r, c)| Definition::new(name, &format!("zeros({r}, {c})")))
            .collect();
        all.extend_from_slice(defs);
        let defs = all.as_slice();
        let lazy = LazyChain::new(shape.clone(), || {
            Err("a simulation law is evaluated numerically".into())
        });
        let values = params.iter().map(|(k, v)| (Var::param(k), *v)).collect();
        let names = params.keys().cloned().collect();
        let robot = Robot::new(Some(&lazy), None, names, values, false);
        let prog = Program::compile(defs, &robot, &[])?;
        let mut out = StepProgram {
            entries: Vec::new(),
            slots: Vec::new(),
            n: shape.n,
        };
        for (i, e) in prog.entries.iter().enumerate() {
            let fail = |f: Fail| DefineError::from_fail(&e.key, &e.text, None, f);
            let dims = e
                .node
                .dims
                .known()
                .expect("per-step nodes have known shapes");
            let lower = Lower { params };
            let op = if i < inputs.len() {
                Op::Input
            } else {
                lower.node(&e.node, &mut out).map_err(fail)?
            };
            out.entries.push(Compiled {
                key: e.key.clone(),
                text: e.text.clone(),
                dims,
                op,
            });
        }
        Ok(out)
    }

    /// The index of the definition named `key`.
    pub fn index(&self, key: &str) -> Option<usize> {
        self.entries.iter().position(|e| e.key == key)
    }

    /// The static shape of definition `i`.
    pub fn dims(&self, i: usize) -> (usize, usize) {
        self.entries[i].dims
    }

    /// Whether definition `i` depends on the state (q, q̇, t or a built-in).
    pub fn varies(&self, i: usize) -> bool {
        !matches!(self.entries[i].op, Op::Const(_))
    }

    /// Whether definition `user` reads definition `used` (directly or through others).
    pub fn reads(&self, user: usize, used: usize) -> bool {
        let mut stack = vec![&self.entries[user].op];
        while let Some(op) = stack.pop() {
            match op {
                Op::Entry(j) if *j == used => return true,
                Op::Entry(j) => stack.push(&self.entries[*j].op),
                Op::Neg(x) | Op::Transpose(x) | Op::Index(x, ..) => stack.push(x),
                Op::Bin(_, l, r, _) => stack.extend([&**l, &**r]),
                Op::Matrix(rows) => stack.extend(rows.iter().flatten()),
                Op::Call(_, args, ..) => stack.extend(args),
                _ => {}
            }
        }
        false
    }

    /// An evaluator over `model` (the controller's model).
    pub fn evaluator<'a>(&'a self, model: &'a RobotModel) -> StepEval<'a> {
        StepEval {
            prog: self,
            st: State {
                model: StepModel::new(model, &self.slots),
                t: 0.0,
                q: vec![0.0; self.n],
                qd: vec![0.0; self.n],
                memo: vec![None; self.entries.len()],
            },
        }
    }

    /// The slot of a built-in (one per distinct name and arguments).
    fn slot(&mut self, s: Slot) -> usize {
        match self.slots.iter().position(|x| *x == s) {
            Some(i) => i,
            None => {
                self.slots.push(s);
                self.slots.len() - 1
            }
        }
    }
}

/// The lowering of one definition.
struct Lower<'a> {
    params: &'a BTreeMap<String, f64>,
}

/// Whether an op reads the state (q, q̇, t, a built-in, an input or a definition that
/// does).
fn varies(op: &Op) -> bool {
    match op {
        Op::Const(_) => false,
        Op::Time | Op::Q(_) | Op::Qd(_) | Op::QVec | Op::QdVec | Op::Slot(..) | Op::Entry(_) => {
            true
        }
        Op::Input => true,
        Op::Neg(x) | Op::Transpose(x) | Op::Index(x, ..) => varies(x),
        Op::Bin(_, l, r, _) => varies(l) || varies(r),
        Op::Matrix(rows) => rows.iter().flatten().any(varies),
        Op::Call(_, args, ..) => args.iter().any(varies),
    }
}

impl Lower<'_> {
    /// The node lowered; a state-independent node evaluated once.
    fn node(&self, n: &Node, out: &mut StepProgram) -> Result<Op, Fail> {
        let op = self.lower(n, out)?;
        if matches!(op, Op::Const(_)) || varies(&op) {
            return Ok(op);
        }
        Ok(Op::Const(State::constant(&op, out)?))
    }

    fn lower(&self, n: &Node, out: &mut StepProgram) -> Result<Op, Fail> {
        let pos = n.pos;
        let bx = |o: Op| Box::new(o);
        Ok(match &n.kind {
            NodeKind::Num(x, _) => Op::Const(DMatrix::from_element(1, 1, *x)),
            NodeKind::Pi => Op::Const(DMatrix::from_element(1, 1, std::f64::consts::PI)),
            NodeKind::Text(_) => {
                return Err(Fail::new(pos, "a string is only an option of norm()"))
            }
            NodeKind::Var(v) => self.var(*v, pos)?,
            NodeKind::Vector(vs) => match vs.first().map(|v| v.kind()) {
                Some(VarKind::Q(_)) => Op::QVec,
                Some(VarKind::Qd(_)) => Op::QdVec,
                _ => return Err(no_qddot(pos)),
            },
            NodeKind::Def { targets, .. } => {
                let j = targets[0].expect("one state");
                match &out.entries[j].op {
                    Op::Const(m) => Op::Const(m.clone()),
                    _ => Op::Entry(j),
                }
            }
            NodeKind::Builtin(name, args) => self.builtin(name, args, pos, out)?,
            NodeKind::Neg(x) => Op::Neg(bx(self.node(x, out)?)),
            NodeKind::Transpose(x) => Op::Transpose(bx(self.node(x, out)?)),
            NodeKind::Bin(op, l, r) => {
                Op::Bin(*op, bx(self.node(l, out)?), bx(self.node(r, out)?), pos)
            }
            NodeKind::Matrix(rows) => Op::Matrix(
                rows.iter()
                    .map(|r| r.iter().map(|x| self.node(x, out)).collect())
                    .collect::<Result<_, _>>()?,
            ),
            NodeKind::Index(x, idx) => {
                let (r, c) = x.dims.known().expect("known shape");
                let (i, j) = match idx.as_slice() {
                    [i, j] => (i - 1, j - 1),
                    [k] if r == 1 => (0, k - 1),
                    [k] => (k - 1, 0),
                    _ => unreachable!("checked by the static pass"),
                };
                debug_assert!(i < r && j < c);
                Op::Index(bx(self.node(x, out)?), i, j)
            }
            NodeKind::Call(f, args) => self.call(*f, args, pos, out)?,
            NodeKind::Diff(f, ..) => return Err(per_step(f.name(), pos)),
            NodeKind::Subs(..) => return Err(per_step("subs", pos)),
        })
    }

    fn var(&self, v: Var, pos: usize) -> Result<Op, Fail> {
        Ok(match v.kind() {
            VarKind::Q(i) => Op::Q(i as usize - 1),
            VarKind::Qd(i) => Op::Qd(i as usize - 1),
            VarKind::Qdd(_) => return Err(no_qddot(pos)),
            VarKind::Free(_) => Op::Time,
            VarKind::Param(name) => match self.params.get(name) {
                Some(x) => Op::Const(DMatrix::from_element(1, 1, *x)),
                None => return Err(Fail::new(pos, format!("`{name}` has no value"))),
            },
        })
    }

    fn call(&self, f: Func, args: &[Node], pos: usize, out: &mut StepProgram) -> Result<Op, Fail> {
        use Func::*;
        let supported = f.is_elementwise()
            || matches!(
                f,
                Inv | Pinv | Dls | Det | Trace | Norm | Eye | Zeros | Ones | Diag | Solve | Skew
            );
        if !supported {
            return Err(per_step(f.name(), pos));
        }
        if matches!(f, Eye | Zeros | Ones) {
            let (r, c) = n_dims(args, pos)?;
            let x = if f == Ones { 1.0 } else { 0.0 };
            let m = DMatrix::from_fn(r, c, |i, j| if f == Eye && i == j { 1.0 } else { x });
            return Ok(Op::Const(m));
        }
        let fro = matches!(args.get(1).map(|a| &a.kind), Some(NodeKind::Text(_)));
        let ops = args
            .iter()
            .filter(|a| !matches!(a.kind, NodeKind::Text(_)))
            .map(|a| self.node(a, out))
            .collect::<Result<_, _>>()?;
        Ok(Op::Call(f, ops, fro, pos))
    }

    /// A built-in: its slot; the arguments of `J_point`/`p_point` are constants.
    fn builtin(
        &self,
        name: &str,
        args: &[Node],
        pos: usize,
        out: &mut StepProgram,
    ) -> Result<Op, Fail> {
        let slot = match args {
            [] => Slot::named(name),
            [link, point] => {
                let num = |a: &Node, out: &mut StepProgram| match self.node(a, out)? {
                    Op::Const(m) => Ok(m),
                    _ => Err(Fail::new(a.pos, "must not depend on the state")),
                };
                let (l, p) = (num(link, out)?, num(point, out)?);
                Slot::point(name, &l, &p, out.n)
                    .map_err(|m| Fail::new(pos, format!("{name}: {m}")))?
            }
            _ => unreachable!("built-ins take 0 or 2 arguments"),
        };
        Ok(Op::Slot(out.slot(slot), pos))
    }
}

/// The size of eye(n), zeros(n), zeros(r, c), ones(…): integer literals.
fn n_dims(args: &[Node], pos: usize) -> Result<(usize, usize), Fail> {
    let ints = integer_args(args);
    let r = ints.first().copied().flatten();
    let c = ints.get(1).copied().flatten().or(r);
    match (r, c) {
        (Some(r), Some(c)) => Ok((r, c)),
        _ => Err(Fail::new(pos, "the size is a whole number literal")),
    }
}

fn no_qddot(pos: usize) -> Fail {
    Fail::new(
        pos,
        "a control law cannot read q̈ (the acceleration is what the torque determines): use \
         the reference qddot_d or the model terms",
    )
}

fn per_step(name: &str, pos: usize) -> Fail {
    Fail::new(
        pos,
        format!(
            "`{name}` has no per-step numeric rule in a simulation law (available: + - * / ^ ', \
             [..], indexing, the scalar functions, inv, solve, det, trace, pinv, dls, norm, eye, \
             zeros, ones, diag, skew, inverse_dynamics, forward_dynamics)"
        ),
    )
}

/// The state being evaluated, its built-ins and memoized definitions.
struct State<'a> {
    model: StepModel<'a>,
    t: f64,
    q: Vec<f64>,
    qd: Vec<f64>,
    memo: Vec<Option<DMatrix<f64>>>,
}

/// A [`StepProgram`] bound to a model, at one state at a time.
pub struct StepEval<'a> {
    prog: &'a StepProgram,
    st: State<'a>,
}

impl StepEval<'_> {
    /// Moves to the state (t, q, q̇): forgets every value of the previous one.
    pub fn set_state(&mut self, t: f64, q: &[f64], qd: &[f64]) {
        let st = &mut self.st;
        st.t = t;
        st.q.copy_from_slice(q);
        st.qd.copy_from_slice(qd);
        st.memo.iter_mut().for_each(|m| *m = None);
        st.model.clear();
    }

    /// Sets input `i` (entry `i`, in the order given to [`StepProgram::compile`]) at the
    /// current state.
    pub fn set_input(&mut self, i: usize, value: DMatrix<f64>) {
        self.st.memo[i] = Some(value);
    }

    /// Definition `i` at the current state.
    pub fn get(&mut self, i: usize) -> Result<&DMatrix<f64>, StepError> {
        if self.st.memo[i].is_none() {
            let e = &self.prog.entries[i];
            let v = self.st.op(&e.op, self.prog).map_err(|f| StepError {
                error: DefineError::from_fail(&e.key, &e.text, None, f),
                t: self.st.t,
            })?;
            self.st.memo[i] = Some(v);
        }
        Ok(self.st.memo[i].as_ref().expect("just set"))
    }
}

impl State<'_> {
    /// The value of a state-independent op.
    fn constant(op: &Op, prog: &StepProgram) -> Result<DMatrix<f64>, Fail> {
        let mut st = State {
            model: StepModel::none(),
            t: 0.0,
            q: Vec::new(),
            qd: Vec::new(),
            memo: Vec::new(),
        };
        st.op(op, prog)
    }

    fn op(&mut self, op: &Op, prog: &StepProgram) -> Result<DMatrix<f64>, Fail> {
        let col = |v: &[f64]| DMatrix::from_column_slice(v.len(), 1, v);
        let one = |x: f64| DMatrix::from_element(1, 1, x);
        Ok(match op {
            Op::Const(m) => m.clone(),
            Op::Input => return Err(Fail::new(0, "an input without a value at this state")),
            Op::Time => one(self.t),
            Op::Q(i) => one(self.q[*i]),
            Op::Qd(i) => one(self.qd[*i]),
            Op::QVec => col(&self.q),
            Op::QdVec => col(&self.qd),
            Op::Slot(s, pos) => self
                .model
                .value(*s, &self.q, &self.qd)
                .map_err(|m| Fail::new(*pos, m))?
                .clone(),
            Op::Entry(j) => match &self.memo[*j] {
                Some(m) => m.clone(),
                None => {
                    let v = self.op(&prog.entries[*j].op, prog)?;
                    self.memo[*j] = Some(v.clone());
                    v
                }
            },
            Op::Neg(x) => -self.op(x, prog)?,
            Op::Transpose(x) => self.op(x, prog)?.transpose(),
            Op::Bin(b, l, r, pos) => {
                let (l, r) = (self.op(l, prog)?, self.op(r, prog)?);
                binary(*b, l, r, *pos)?
            }
            Op::Matrix(rows) => self.literal(rows, prog)?,
            Op::Index(x, i, j) => one(self.op(x, prog)?[(*i, *j)]),
            Op::Call(f, args, fro, pos) => {
                let vals = args
                    .iter()
                    .map(|a| self.op(a, prog))
                    .collect::<Result<Vec<_>, _>>()?;
                call(*f, &vals, *fro, *pos)?
            }
        })
    }

    fn literal(&mut self, rows: &[Vec<Op>], prog: &StepProgram) -> Result<DMatrix<f64>, Fail> {
        let blocks: Vec<Vec<DMatrix<f64>>> = rows
            .iter()
            .map(|r| r.iter().map(|x| self.op(x, prog)).collect())
            .collect::<Result<_, _>>()?;
        let nr: usize = blocks.iter().map(|r| r[0].nrows()).sum();
        let nc: usize = blocks[0].iter().map(|b| b.ncols()).sum();
        let mut out = DMatrix::zeros(nr, nc);
        let mut r0 = 0;
        for row in &blocks {
            let mut c0 = 0;
            for b in row {
                out.view_mut((r0, c0), b.shape()).copy_from(b);
                c0 += b.ncols();
            }
            r0 += row[0].nrows();
        }
        Ok(out)
    }
}

/// `l op r` on numbers (shapes checked by the static pass).
fn binary(op: BinOp, l: DMatrix<f64>, r: DMatrix<f64>, pos: usize) -> Result<DMatrix<f64>, Fail> {
    let scalar = |m: &DMatrix<f64>| m.len() == 1;
    Ok(match op {
        BinOp::Add => l + r,
        BinOp::Sub => l - r,
        BinOp::Mul if scalar(&l) => r * l[0],
        BinOp::Mul if scalar(&r) => l * r[0],
        BinOp::Mul => l * r,
        BinOp::Div if r[0] == 0.0 => return Err(Fail::new(pos, "division by zero")),
        BinOp::Div => l / r[0],
        BinOp::Pow => power(l, r[0], pos)?,
    })
}

/// `a^e`: a scalar to any power (a non-integer one of a positive base), a square
/// matrix to an integer power (negative: of its inverse), as the language defines it.
fn power(a: DMatrix<f64>, e: f64, pos: usize) -> Result<DMatrix<f64>, Fail> {
    let int = (e.fract() == 0.0 && e.abs() <= 1000.0).then_some(e as i32);
    if a.len() == 1 {
        let x = a[0];
        let y = match int {
            Some(k) if k < 0 && x == 0.0 => return Err(Fail::new(pos, "a negative power of zero")),
            Some(k) => x.powi(k),
            None if x > 0.0 => x.powf(e),
            None => {
                return Err(Fail::new(
                    pos,
                    format!("a non-integer power of the non-positive number {x}"),
                ))
            }
        };
        return Ok(DMatrix::from_element(1, 1, y));
    }
    let Some(k) = int else {
        return Err(Fail::new(
            pos,
            "a matrix power needs an integer constant exponent",
        ));
    };
    let base = if k < 0 {
        nlinalg::inv(&JMat::from_values(&a), pos)?.values()
    } else {
        a.clone()
    };
    let mut out = DMatrix::identity(a.nrows(), a.nrows());
    for _ in 0..k.unsigned_abs() {
        out = &out * &base;
    }
    Ok(out)
}

/// A function on numbers, through the language's own rules (domains, singularity).
fn call(f: Func, vals: &[DMatrix<f64>], fro: bool, pos: usize) -> Result<DMatrix<f64>, Fail> {
    let j: Vec<JMat> = vals.iter().map(JMat::from_values).collect();
    let scalar = |x: f64| DMatrix::from_element(1, 1, x);
    if f.is_elementwise() {
        return Ok(neval::elementwise(f, &j, pos)?.values());
    }
    Ok(match f {
        Func::Inv => nlinalg::inv(&j[0], pos)?.values(),
        Func::Solve => nlinalg::solve(&j[0], &j[1], pos)?.values(),
        Func::Det => scalar(nlinalg::det(&j[0]).v),
        Func::Trace => scalar(vals[0].trace()),
        Func::Pinv if j.len() == 2 => nlinalg::pinv_weighted(&j[0], &j[1], pos)?.values(),
        Func::Pinv => nlinalg::pinv_full_rank(&j[0], pos)?.values(),
        Func::Dls => nlinalg::dls(&j[0], &j[1].data[0], pos)?.values(),
        Func::Norm => scalar(spectral::norm(&j[0], fro, pos)?.v),
        Func::Diag => nlinalg::diag(&j[0]).values(),
        Func::Skew => nlinalg::skew(&j[0]).values(),
        _ => unreachable!("constant sizes (eye, zeros, ones) are folded at compilation"),
    })
}
