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

use std::borrow::Cow;
use std::rc::Rc;

use nalgebra::DMatrix;

use super::builtins::{Arg, Builtins, Signature, Tangent};
use super::error::{DefineError, Dims, Fail};
use super::funcs::Func;
use super::jet::JMat;
use super::program::{integer_args, Definition, Node, NodeKind, Program};
use super::robot::{ChainShape, LazyChain, Robot};
use super::step_model::{BuiltinSlot, StepModel, StepRegressor};
use super::syntax::BinOp;
use super::{neval, nlinalg, spectral};

mod flat;

use crate::algorithms::dynamics::Workspace;
use crate::model::RobotModel;
use crate::symbolic::{Expr, Var, VarKind};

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
    /// A built-in's value at the state (its slot, the position of its name, its static
    /// shape).
    BuiltinSlot(usize, usize, Option<(usize, usize)>),
    /// An earlier definition.
    Entry(usize),
    /// A value the caller sets at each state.
    Input,
    /// `M x + c + g` in one Newton–Euler pass (x n×1), as written in a sum.
    InverseDynamics(Box<Op>),
    /// The regressor Y(q, q̇, q̇_r, q̈_r) at the values of q̇_r and q̈_r, at its
    /// position.
    Regressor(Box<Op>, Box<Op>, usize),
    Neg(Box<Op>),
    Transpose(Box<Op>),
    Bin(BinOp, Box<Op>, Box<Op>, usize),
    /// A literal: each block with its row and column offset, and the full shape.
    Matrix(Vec<(Op, usize, usize)>, usize, usize),
    /// The entry (row, col), 0-based.
    Index(Box<Op>, usize, usize),
    /// A function, with `norm(A, 'fro')` flagged, at its position, with the static
    /// shape of its value.
    Call(Func, Vec<Op>, bool, usize, Option<(usize, usize)>),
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
    slots: Vec<BuiltinSlot>,
    n: usize,
    /// The regressor behind `Y` and `a_Y`, when the program was given one.
    regressor: Option<StepRegressor>,
    /// The program flattened for evaluation without allocation (`None`: the tree
    /// interpreter evaluates it).
    flat: Option<flat::Flat>,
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
        Self::compile_with(defs, inputs, shape, params, None)
    }

    /// [`StepProgram::compile`] with the built-ins `Y` (the regressor at the
    /// definitions `qdot_r`, `qddot_r`) and `a_Y` of `regressor`.
    pub fn compile_with(
        defs: &[Definition],
        inputs: &[(&str, usize, usize)],
        shape: &ChainShape,
        params: &BTreeMap<String, f64>,
        regressor: Option<StepRegressor>,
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
        let model = WithRegressor {
            robot,
            dims: regressor.as_ref().map(|r| (r.n, r.p)),
        };
        let prog = Program::compile(defs, &model, &[])?;
        let keys: Vec<&str> = prog.entries.iter().map(|e| e.key.as_str()).collect();
        let mut out = StepProgram {
            entries: Vec::new(),
            slots: Vec::new(),
            n: shape.n,
            regressor,
            flat: None,
        };
        for (i, e) in prog.entries.iter().enumerate() {
            let fail = |f: Fail| DefineError::from_fail(&e.key, &e.text, None, f);

            let lower = Lower {
                params,
                keys: &keys,
                prog: &prog,
            };
            let op = if i < inputs.len() {
                Op::Input
            } else {
                lower.node(&e.node, &mut out).map_err(fail)?
            };
            let dims = e.node.dims.known().ok_or_else(|| {
                fail(Fail::new(0, "the shape of this value is only known at evaluation: a simulation law needs fixed shapes"))
            })?;
            out.entries.push(Compiled {
                key: e.key.clone(),
                text: e.text.clone(),
                dims,
                op,
            });
        }
        out.check_regressor_order()?;
        out.flat = flat::Flat::build(&out);
        Ok(out)
    }

    /// `qdot_r` and `qddot_r` must not read `Y` (which reads them).
    fn check_regressor_order(&self) -> Result<(), DefineError> {
        for name in REFERENCE_RATES {
            let Some(i) = self.index(name) else { continue };
            if self.reaches_regressor(i) {
                let e = &self.entries[i];
                let f = Fail::new(0, format!("`{name}` reads the regressor Y, which is evaluated at `{name}`: define it without Y"));
                return Err(DefineError::from_fail(&e.key, &e.text, None, f));
            }
        }
        Ok(())
    }

    /// Whether definition `i` reads `Y` (directly or through others).
    fn reaches_regressor(&self, i: usize) -> bool {
        let mut seen = vec![false; self.entries.len()];
        let mut stack = vec![&self.entries[i].op];
        while let Some(op) = stack.pop() {
            match op {
                Op::Regressor(..) => return true,
                Op::Entry(j) if !seen[*j] => {
                    seen[*j] = true;
                    stack.push(&self.entries[*j].op);
                }
                other => stack.extend(children(other)),
            }
        }
        false
    }

    /// The regressor of `Y` and `a_Y`, when the program has one.
    pub fn regressor(&self) -> Option<&StepRegressor> {
        self.regressor.as_ref()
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
                other => stack.extend(children(other)),
            }
        }
        false
    }

    /// An evaluator over `model` (the controller's model): the flattened program where
    /// it has one, else the tree interpreter.
    pub fn evaluator<'a>(&'a self, model: &'a RobotModel) -> StepEval<'a> {
        let engine = match &self.flat {
            Some(f) => Engine::Flat(Box::new(f.machine(self, model))),
            None => Engine::Tree(Box::new(self.tree(model))),
        };
        StepEval { prog: self, engine }
    }

    /// An evaluator by the tree interpreter (the reference the flattened program is
    /// checked against).
    #[cfg(test)]
    fn tree_evaluator<'a>(&'a self, model: &'a RobotModel) -> StepEval<'a> {
        StepEval {
            prog: self,
            engine: Engine::Tree(Box::new(self.tree(model))),
        }
    }

    fn tree<'a>(&'a self, model: &'a RobotModel) -> State<'a> {
        State {
            model: StepModel::new(model, &self.slots),
            t: 0.0,
            q: vec![0.0; self.n],
            qd: vec![0.0; self.n],
            memo: vec![None; self.entries.len()],
            y: None,
        }
    }

    /// The slot of a built-in (one per distinct name and arguments).
    fn slot(&mut self, s: BuiltinSlot) -> usize {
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
    /// The key of every definition of the program, in order.
    keys: &'a [&'a str],
    prog: &'a Program,
}

/// The definitions the regressor `Y` is evaluated at: q̇_r, q̈_r.
const REFERENCE_RATES: [&str; 2] = ["qdot_r", "qddot_r"];

/// The operands of an op (not through definitions).
fn children(op: &Op) -> Vec<&Op> {
    match op {
        Op::Neg(x) | Op::Transpose(x) | Op::Index(x, ..) | Op::InverseDynamics(x) => vec![x],
        Op::Bin(_, l, r, _) | Op::Regressor(l, r, _) => vec![l, r],
        Op::Matrix(blocks, ..) => blocks.iter().map(|b| &b.0).collect(),
        Op::Call(_, args, ..) => args.iter().collect(),
        _ => Vec::new(),
    }
}

/// The robot's built-ins and, with a regressor, `Y` (n×p) and `a_Y` (p×1).
struct WithRegressor<'a> {
    robot: Robot<'a>,
    dims: Option<(usize, usize)>,
}

impl WithRegressor<'_> {
    fn own(&self, name: &str) -> Option<Signature> {
        let (n, p) = self.dims?;
        let (rows, cols) = match name {
            "Y" => (n, p),
            "a_Y" => (p, 1),
            _ => return None,
        };
        Some(Signature {
            rows,
            cols,
            args: 0,
            exact: false,
        })
    }
}

impl Builtins for WithRegressor<'_> {
    fn dof(&self) -> usize {
        self.robot.dof()
    }
    fn is_revolute(&self, i: usize) -> bool {
        self.robot.is_revolute(i)
    }
    fn signature(&self, name: &str) -> Option<Signature> {
        self.own(name).or_else(|| self.robot.signature(name))
    }
    fn names(&self) -> Vec<String> {
        let mut v = self.robot.names();
        if self.dims.is_some() {
            v.extend(["Y".to_string(), "a_Y".to_string()]);
        }
        v
    }
    fn is_parameter(&self, name: &str) -> bool {
        self.robot.is_parameter(name)
    }
    fn value(&self, var: Var) -> Option<f64> {
        self.robot.value(var)
    }
    fn exact(&self, name: &str, args: &[Arg]) -> Result<Vec<Vec<Expr>>, String> {
        match self.own(name) {
            Some(_) => Err(format!("`{name}` is evaluated per step only")),
            None => self.robot.exact(name, args),
        }
    }
    fn numeric(
        &self,
        name: &str,
        args: &[Arg],
        wrt: &[Var],
        order: usize,
    ) -> Result<Tangent, String> {
        match self.own(name) {
            Some(_) => Err(format!("`{name}` is evaluated per step only")),
            None => self.robot.numeric(name, args, wrt, order),
        }
    }
}

/// Whether an op reads the state (q, q̇, t, a built-in, an input or a definition that
/// does).
fn varies(op: &Op) -> bool {
    match op {
        Op::Const(_) => false,
        Op::Time
        | Op::Q(_)
        | Op::Qd(_)
        | Op::QVec
        | Op::QdVec
        | Op::BuiltinSlot(..)
        | Op::Entry(_) => true,
        Op::Input | Op::InverseDynamics(_) | Op::Regressor(..) => true,
        Op::Neg(x) | Op::Transpose(x) | Op::Index(x, ..) => varies(x),
        Op::Bin(_, l, r, _) => varies(l) || varies(r),
        Op::Matrix(blocks, ..) => blocks.iter().any(|b| varies(&b.0)),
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
            NodeKind::Builtin(name, args) => match self.builtin(name, args, pos, out)? {
                Op::BuiltinSlot(s, p, _) => Op::BuiltinSlot(s, p, n.dims.known()),
                other => other,
            },
            NodeKind::Neg(x) => Op::Neg(bx(self.node(x, out)?)),
            NodeKind::Transpose(x) => Op::Transpose(bx(self.node(x, out)?)),
            NodeKind::Bin(op, l, r) => match self.fused(n, out)? {
                Some(f) => f,
                None => Op::Bin(*op, bx(self.node(l, out)?), bx(self.node(r, out)?), pos),
            },
            NodeKind::Matrix(rows) => self.literal(rows, n.dims, out)?,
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
            NodeKind::Call(f, args) => match self.call(*f, args, pos, out)? {
                Op::Call(f, a, fro, p, _) => Op::Call(f, a, fro, p, n.dims.known()),
                other => other,
            },
            NodeKind::Diff(f, ..) => return Err(per_step(f.name(), pos)),
            NodeKind::Subs(..) => return Err(per_step("subs", pos)),
        })
    }

    /// A literal `[a, b; c, d]`: its blocks at their offsets (shapes known statically).
    fn literal(&self, rows: &[Vec<Node>], dims: Dims, out: &mut StepProgram) -> Result<Op, Fail> {
        let mut blocks = Vec::new();
        let mut r0 = 0;
        for row in rows {
            let mut c0 = 0;
            for b in row {
                blocks.push((self.node(b, out)?, r0, c0));
                c0 += b.dims.cols.expect("known shape");
            }
            r0 += row[0].dims.rows.expect("known shape");
        }
        let (nr, nc) = dims.known().expect("known shape");
        Ok(Op::Matrix(blocks, nr, nc))
    }

    /// A sum with the terms `M*x`, `c` and `g` (x n×1, in any order, once each): those
    /// three as one inverse-dynamics pass, plus the other terms.
    fn fused(&self, n: &Node, out: &mut StepProgram) -> Result<Option<Op>, Fail> {
        if !matches!(n.kind, NodeKind::Bin(BinOp::Add, ..)) {
            return Ok(None);
        }
        let mut terms = Vec::new();
        flatten_sum(n, &mut terms);
        let named = |t: &Node, name: &str| matches!(&t.kind, NodeKind::Builtin(b, a) if b == name && a.is_empty());
        let is_mx = |t: &Node| match &t.kind {
            NodeKind::Bin(BinOp::Mul, m, x) => named(m, "M") && x.dims.known() == Some((out.n, 1)),
            _ => false,
        };
        let find = |f: &dyn Fn(&Node) -> bool| terms.iter().position(|t| f(t));
        let (Some(i), Some(j), Some(k)) = (
            find(&is_mx),
            find(&|t| named(t, "c")),
            find(&|t| named(t, "g")),
        ) else {
            return Ok(None);
        };
        let NodeKind::Bin(_, _, x) = &terms[i].kind else {
            unreachable!("matched M*x")
        };
        let mut op = Op::InverseDynamics(Box::new(self.node(x, out)?));
        for (p, t) in terms.iter().enumerate() {
            if p != i && p != j && p != k {
                op = Op::Bin(
                    BinOp::Add,
                    Box::new(op),
                    Box::new(self.node(t, out)?),
                    t.pos,
                );
            }
        }
        Ok(Some(op))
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
        Ok(Op::Call(f, ops, fro, pos, None))
    }

    /// A built-in: its slot; the arguments of `J_point`/`p_point` are constants.
    fn builtin(
        &self,
        name: &str,
        args: &[Node],
        pos: usize,
        out: &mut StepProgram,
    ) -> Result<Op, Fail> {
        if let Some(r) = &out.regressor {
            match name {
                "a_Y" => return Ok(Op::Const(DMatrix::from_column_slice(r.p, 1, &r.a))),
                "Y" => return self.regressor_at(pos, r.n),
                _ => {}
            }
        }
        let slot = match args {
            [] => BuiltinSlot::named(name),
            [link, point] => {
                let num = |a: &Node, out: &mut StepProgram| match self.node(a, out)? {
                    Op::Const(m) => Ok(m),
                    _ => Err(Fail::new(a.pos, "must not depend on the state")),
                };
                let (l, p) = (num(link, out)?, num(point, out)?);
                BuiltinSlot::point(name, &l, &p, out.n)
                    .map_err(|m| Fail::new(pos, format!("{name}: {m}")))?
            }
            _ => unreachable!("built-ins take 0 or 2 arguments"),
        };
        Ok(Op::BuiltinSlot(out.slot(slot), pos, None))
    }
}

impl Lower<'_> {
    /// `Y` at the definitions `qdot_r` and `qddot_r` (n×1 each).
    fn regressor_at(&self, pos: usize, n: usize) -> Result<Op, Fail> {
        let mut at = Vec::new();
        for name in REFERENCE_RATES {
            let j = self.keys.iter().position(|k| *k == name).ok_or_else(|| {
                Fail::new(pos, format!("the regressor Y(q, q̇, q̇_r, q̈_r) is evaluated at the definitions qdot_r and qddot_r: define `{name}` (n×1), e.g. qdot_r = \"qdot_d + Lambda*(q_d - q)\""))
            })?;
            let dims = self.prog.entries[j].node.dims.known();
            if dims != Some((n, 1)) {
                return Err(Fail::new(
                    pos,
                    format!("the regressor Y is evaluated at `{name}`, which must be {n}×1"),
                ));
            }
            at.push(Box::new(Op::Entry(j)));
        }
        let w = at.pop().expect("two");
        let v = at.pop().expect("two");
        Ok(Op::Regressor(v, w, pos))
    }
}

/// The terms of a sum `a + b + …` (through `+` only).
fn flatten_sum<'n>(n: &'n Node, out: &mut Vec<&'n Node>) {
    match &n.kind {
        NodeKind::Bin(BinOp::Add, l, r) => {
            flatten_sum(l, out);
            flatten_sum(r, out);
        }
        _ => out.push(n),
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
    memo: Vec<Option<Rc<DMatrix<f64>>>>,
    /// Y at this state, once computed.
    y: Option<Rc<DMatrix<f64>>>,
}

/// A [`StepProgram`] bound to a model, at one state at a time.
pub struct StepEval<'a> {
    prog: &'a StepProgram,
    engine: Engine<'a>,
}

/// How a [`StepEval`] evaluates: the flattened program or the tree interpreter.
enum Engine<'a> {
    Flat(Box<flat::Machine<'a>>),
    Tree(Box<State<'a>>),
}

impl StepEval<'_> {
    /// Moves to the state (t, q, q̇): forgets every value of the previous one.
    pub fn set_state(&mut self, t: f64, q: &[f64], qd: &[f64]) {
        let st = match &mut self.engine {
            Engine::Flat(m) => return m.set_state(t, q, qd),
            Engine::Tree(st) => st,
        };
        st.t = t;
        st.q.copy_from_slice(q);
        st.qd.copy_from_slice(qd);
        st.memo.iter_mut().for_each(|m| *m = None);
        st.y = None;
        st.model.clear();
    }

    /// The model of the built-ins and its dynamics workspace, at the q of the last
    /// built-in that ran Newton–Euler or the CRBA (none without a model).
    pub fn dynamics_workspace(&self) -> Option<(&RobotModel, &Workspace)> {
        match &self.engine {
            Engine::Flat(m) => m.step_model().dynamics_workspace(),
            Engine::Tree(st) => st.model.dynamics_workspace(),
        }
    }

    /// Sets input `i` (entry `i`, in the order given to [`StepProgram::compile`]) at the
    /// current state to `value` (its entries column by column).
    pub fn set_input(&mut self, i: usize, value: &[f64]) {
        let (r, c) = self.prog.entries[i].dims;
        match &mut self.engine {
            Engine::Flat(m) => m.set_input(i, value),
            Engine::Tree(st) => st.memo[i] = Some(Rc::new(DMatrix::from_column_slice(r, c, value))),
        }
    }

    /// Definition `i` at the current state, its entries column by column (the shape
    /// is [`StepProgram::dims`]).
    pub fn get(&mut self, i: usize) -> Result<&[f64], StepError> {
        let e = &self.prog.entries[i];
        let (st, t) = match &mut self.engine {
            Engine::Flat(m) => {
                let t = m.time();
                return m.get(i).map_err(|f| StepError {
                    error: DefineError::from_fail(&e.key, &e.text, None, f),
                    t,
                });
            }
            Engine::Tree(st) => {
                let t = st.t;
                (st, t)
            }
        };
        let fail = |f: Fail| StepError {
            error: DefineError::from_fail(&e.key, &e.text, None, f),
            t,
        };
        if st.memo[i].is_none() {
            let v = st.op(&e.op, self.prog).map_err(fail)?.matrix();
            if let Some(bad) = v.iter().find(|x| !x.is_finite()) {
                let f = Fail::new(0, format!("the value is not a finite number ({bad})"));
                return Err(fail(f));
            }
            st.memo[i] = Some(Rc::new(v));
        }
        Ok(st.memo[i].as_deref().expect("just set").as_slice())
    }

    /// [`StepEval::get`] as a matrix of its shape.
    pub fn get_matrix(&mut self, i: usize) -> Result<DMatrix<f64>, StepError> {
        let (r, c) = self.prog.entries[i].dims;
        self.get(i).map(|v| DMatrix::from_column_slice(r, c, v))
    }
}

/// A value during evaluation: a number (no allocation), a matrix, or a constant of the
/// program borrowed.
enum V<'p> {
    S(f64),
    M(DMatrix<f64>),
    R(&'p DMatrix<f64>),
    /// A definition's value at this state.
    Shared(Rc<DMatrix<f64>>),
}

impl V<'_> {
    /// The number of a 1×1 value.
    fn scalar(&self) -> Option<f64> {
        match self {
            V::S(x) => Some(*x),
            V::M(m) if m.len() == 1 => Some(m[0]),
            V::R(m) if m.len() == 1 => Some(m[0]),
            V::Shared(m) if m.len() == 1 => Some(m[0]),
            _ => None,
        }
    }

    fn matrix(self) -> DMatrix<f64> {
        match self {
            V::S(x) => DMatrix::from_element(1, 1, x),
            V::M(m) => m,
            V::R(m) => m.clone(),
            V::Shared(m) => Rc::try_unwrap(m).unwrap_or_else(|m| (*m).clone()),
        }
    }

    /// A matrix operand (a 1×1 for a number).
    fn view(&self) -> Cow<'_, DMatrix<f64>> {
        match self {
            V::S(x) => Cow::Owned(DMatrix::from_element(1, 1, *x)),
            V::M(m) => Cow::Borrowed(m),
            V::R(m) => Cow::Borrowed(*m),
            V::Shared(m) => Cow::Borrowed(&**m),
        }
    }

    fn shape(&self) -> (usize, usize) {
        match self {
            V::S(_) => (1, 1),
            V::M(m) => m.shape(),
            V::R(m) => m.shape(),
            V::Shared(m) => m.shape(),
        }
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
            y: None,
        };
        Ok(st.op(op, prog)?.matrix())
    }

    fn op<'p>(&mut self, op: &'p Op, prog: &'p StepProgram) -> Result<V<'p>, Fail> {
        let col = |v: &[f64]| V::M(DMatrix::from_column_slice(v.len(), 1, v));
        Ok(match op {
            Op::Const(m) if m.len() == 1 => V::S(m[0]),
            Op::Const(m) => V::R(m),
            Op::Input => return Err(Fail::new(0, "an input without a value at this state")),
            Op::InverseDynamics(x) => {
                let a = self.op(x, prog)?;
                V::M(
                    self.model
                        .inverse_dynamics(&self.q, &self.qd, a.view().as_slice()),
                )
            }
            Op::Regressor(v, w, pos) => V::Shared(self.regressor(v, w, *pos, prog)?),
            Op::Time => V::S(self.t),
            Op::Q(i) => V::S(self.q[*i]),
            Op::Qd(i) => V::S(self.qd[*i]),
            Op::QVec => col(&self.q),
            Op::QdVec => col(&self.qd),
            Op::BuiltinSlot(s, pos, _) => V::M(
                self.model
                    .value(*s, &self.q, &self.qd)
                    .map_err(|m| Fail::new(*pos, m))?
                    .clone(),
            ),
            // A 1×1 definition is read as a number (the scalar paths, no allocation).
            Op::Entry(j) => match &self.memo[*j] {
                Some(m) if m.len() == 1 => V::S(m[0]),
                Some(m) => V::Shared(m.clone()),
                None => {
                    let v = Rc::new(self.op(&prog.entries[*j].op, prog)?.matrix());
                    self.memo[*j] = Some(v.clone());
                    match v.len() {
                        1 => V::S(v[0]),
                        _ => V::Shared(v),
                    }
                }
            },
            Op::Neg(x) => match self.op(x, prog)? {
                V::S(a) => V::S(-a),
                v => V::M(-v.matrix()),
            },
            Op::Transpose(x) => match self.op(x, prog)? {
                V::S(a) => V::S(a),
                v => V::M(v.view().transpose()),
            },
            Op::Bin(b, l, r, pos) => {
                let (l, r) = (self.op(l, prog)?, self.op(r, prog)?);
                binary(*b, l, r, *pos)?
            }
            Op::Matrix(blocks, nr, nc) => V::M(self.literal(blocks, (*nr, *nc), prog)?),
            Op::Index(x, i, j) => V::S(self.op(x, prog)?.view()[(*i, *j)]),
            Op::Call(f, args, fro, pos, _) => self.call(*f, args, *fro, *pos, prog)?,
        })
    }

    /// Y(q, q̇, v, w), computed once per state.
    fn regressor(
        &mut self,
        v: &Op,
        w: &Op,
        pos: usize,
        prog: &StepProgram,
    ) -> Result<Rc<DMatrix<f64>>, Fail> {
        if let Some(y) = &self.y {
            return Ok(y.clone());
        }
        let r = prog.regressor.as_ref().expect("lowered with a regressor");
        let (v, w) = (self.op(v, prog)?.matrix(), self.op(w, prog)?.matrix());
        let y = r.at(&self.q, &self.qd, v.as_slice(), w.as_slice());
        if y.iter().any(|x| !x.is_finite()) {
            return Err(Fail::new(
                pos,
                "the regressor Y is not a finite number here",
            ));
        }
        let y = Rc::new(y);
        self.y = Some(y.clone());
        Ok(y)
    }

    /// A function call; one numeric argument without collecting a Vec.
    fn call<'p>(
        &mut self,
        f: Func,
        args: &'p [Op],
        fro: bool,
        pos: usize,
        prog: &'p StepProgram,
    ) -> Result<V<'p>, Fail> {
        if let [a] = args {
            return match self.op(a, prog)? {
                V::S(x) => match scalar_function(f, &[V::S(x)]) {
                    Some(y) => Ok(V::S(y)),
                    None => call(f, vec![V::S(x)], fro, pos),
                },
                a => call(f, vec![a], fro, pos),
            };
        }
        let vals = args
            .iter()
            .map(|a| self.op(a, prog))
            .collect::<Result<Vec<_>, _>>()?;
        call(f, vals, fro, pos)
    }

    fn literal(
        &mut self,
        blocks: &[(Op, usize, usize)],
        (nr, nc): (usize, usize),
        prog: &StepProgram,
    ) -> Result<DMatrix<f64>, Fail> {
        let mut out = DMatrix::zeros(nr, nc);
        for (op, r0, c0) in blocks {
            match self.op(op, prog)? {
                V::S(x) => out[(*r0, *c0)] = x,
                b => out.view_mut((*r0, *c0), b.shape()).copy_from(&*b.view()),
            }
        }
        Ok(out)
    }
}

/// `l op r` on numbers (shapes checked by the static pass).
fn binary<'p>(op: BinOp, l: V<'p>, r: V<'p>, pos: usize) -> Result<V<'p>, Fail> {
    if let (V::S(a), V::S(b)) = (&l, &r) {
        return Ok(V::S(scalar_binary(op, *a, *b, pos)?));
    }
    let (ls, rs) = (l.scalar(), r.scalar());
    Ok(V::M(match op {
        BinOp::Add => &*l.view() + &*r.view(),
        BinOp::Sub => &*l.view() - &*r.view(),
        BinOp::Mul => match (ls, rs) {
            (Some(a), _) => &*r.view() * a,
            (_, Some(b)) => &*l.view() * b,
            _ => &*l.view() * &*r.view(),
        },
        BinOp::Div if rs == Some(0.0) => return Err(Fail::new(pos, "division by zero")),
        BinOp::Div => &*l.view() / rs.expect("a scalar divisor"),
        BinOp::Pow => power(l.matrix(), rs.expect("a scalar exponent"), pos)?,
    }))
}

/// `a op b` on two numbers.
fn scalar_binary(op: BinOp, a: f64, b: f64, pos: usize) -> Result<f64, Fail> {
    Ok(match op {
        BinOp::Add => a + b,
        BinOp::Sub => a - b,
        BinOp::Mul => a * b,
        BinOp::Div if b == 0.0 => return Err(Fail::new(pos, "division by zero")),
        BinOp::Div => a / b,
        BinOp::Pow => scalar_power(a, b, pos)?,
    })
}

/// `a^e`: a scalar to any power (a non-integer one of a positive base), a square
/// matrix to an integer power (negative: of its inverse), as the language defines it.
fn power(a: DMatrix<f64>, e: f64, pos: usize) -> Result<DMatrix<f64>, Fail> {
    if a.len() == 1 {
        return Ok(DMatrix::from_element(1, 1, scalar_power(a[0], e, pos)?));
    }
    let int = (e.fract() == 0.0 && e.abs() <= 1000.0).then_some(e as i32);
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

/// `x^e` of a number: an integer power (a negative one of a non-zero base), a
/// non-integer one of a positive base.
fn scalar_power(x: f64, e: f64, pos: usize) -> Result<f64, Fail> {
    let int = (e.fract() == 0.0 && e.abs() <= 1000.0).then_some(e as i32);
    Ok(match int {
        Some(k) if k < 0 && x == 0.0 => return Err(Fail::new(pos, "a negative power of zero")),
        Some(k) => x.powi(k),
        None if x > 0.0 => x.powf(e),
        None => {
            return Err(Fail::new(
                pos,
                format!("a non-integer power of the non-positive number {x}"),
            ))
        }
    })
}

/// A function on numbers, through the language's own rules (domains, singularity).
fn call<'p>(f: Func, vals: Vec<V<'p>>, fro: bool, pos: usize) -> Result<V<'p>, Fail> {
    if let Some(y) = scalar_function(f, &vals) {
        return Ok(V::S(y));
    }
    if matches!(f, Func::Inv | Func::Solve) {
        return Ok(V::M(inverse_values(f, &vals, pos)?));
    }
    let j: Vec<JMat> = vals.iter().map(|v| JMat::from_values(&v.view())).collect();
    let scalar = |x: f64| DMatrix::from_element(1, 1, x);
    if f.is_elementwise() {
        return Ok(V::M(neval::elementwise(f, &j, pos)?.values()));
    }
    Ok(V::M(match f {
        Func::Inv => nlinalg::inv(&j[0], pos)?.values(),
        Func::Solve => nlinalg::solve(&j[0], &j[1], pos)?.values(),
        Func::Det => scalar(nlinalg::det(&j[0]).v),
        Func::Trace => scalar(vals[0].view().trace()),
        Func::Pinv if j.len() == 2 => nlinalg::pinv_weighted(&j[0], &j[1], pos)?.values(),
        Func::Pinv => nlinalg::pinv_full_rank(&j[0], pos)?.values(),
        Func::Dls => nlinalg::dls(&j[0], &j[1].data[0], pos)?.values(),
        Func::Norm => scalar(spectral::norm(&j[0], fro, pos)?.v),
        Func::Diag => nlinalg::diag(&j[0]).values(),
        Func::Skew => nlinalg::skew(&j[0]).values(),
        _ => unreachable!("constant sizes (eye, zeros, ones) are folded at compilation"),
    }))
}

/// `inv(A)` and `solve(A, B)` on numbers: the language's regularity check (σ_min, the
/// same message), then [`gauss_jordan`] on the values without building jets.
fn inverse_values(f: Func, vals: &[V], pos: usize) -> Result<DMatrix<f64>, Fail> {
    let a = vals[0].view();
    let what = if f == Func::Inv {
        "inv()"
    } else {
        "solve(A, b)"
    };
    nlinalg::check_regular(what, &JMat::from_values(&a), pos)?;
    let n = a.nrows();
    let b = match f {
        Func::Inv => DMatrix::identity(n, n),
        _ => vals[1].view().into_owned(),
    };
    Ok(gauss_jordan(&a, &b))
}

/// A⁻¹ B by Gauss–Jordan elimination of [A | B] with partial pivoting: the operations
/// of `nlinalg::eliminate` on constant jets, in the same order (so the same numbers).
fn gauss_jordan(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
    let (n, m) = (a.nrows(), b.ncols());
    let mut rows: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| a[(i, j)])
                .chain((0..m).map(|j| b[(i, j)]))
                .collect()
        })
        .collect();
    for col in 0..n {
        let p = (col..n)
            .max_by(|&x, &y| rows[x][col].abs().total_cmp(&rows[y][col].abs()))
            .expect("a column");
        rows.swap(col, p);
        let inv = 1.0 / rows[col][col];
        rows[col].iter_mut().for_each(|x| *x *= inv);
        let pivot = rows[col].clone();
        for (i, row) in rows.iter_mut().enumerate() {
            if i == col || row[col] == 0.0 {
                continue;
            }
            let f = row[col];
            for (x, p) in row.iter_mut().zip(&pivot) {
                *x -= f * p;
            }
        }
    }
    DMatrix::from_fn(n, m, |i, j| rows[i][n + j])
}

/// The common scalar functions of numbers inside their domains, without allocating;
/// `None` (the general path, with the language's messages) otherwise.
fn scalar_function(f: Func, vals: &[V]) -> Option<f64> {
    let x = match vals {
        [V::S(x)] => *x,
        [V::S(y), V::S(x)] if f == Func::Atan2 && (*x != 0.0 || *y != 0.0) => {
            return Some(y.atan2(*x))
        }
        _ => return None,
    };
    Some(match f {
        Func::Sin => x.sin(),
        Func::Cos => x.cos(),
        Func::Exp => x.exp(),
        Func::Atan => x.atan(),
        Func::Sqrt if x > 0.0 => x.sqrt(),
        Func::Ln if x > 0.0 => x.ln(),
        Func::Abs => x.abs(),
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::algorithms::dynamics;
    use crate::model::build::{planar, PlanarLink};
    use crate::model::JointKind;
    use nalgebra::{DVector, Vector2};

    fn arm() -> RobotModel {
        let link = PlanarLink {
            kind: JointKind::Revolute,
            length: 1.0,
            angle: 0.0,
            mass: 1.3,
            com: Vector2::new(0.4, 0.0),
            inertia: 0.1,
        };
        planar(
            &[link.clone(), link.clone(), link],
            Vector2::new(0.0, -9.81),
        )
    }

    fn shape() -> ChainShape {
        ChainShape {
            n: 3,
            planar: true,
            revolute: vec![true; 3],
        }
    }

    fn compile(defs: &[(&str, &str)]) -> StepProgram {
        let defs: Vec<Definition> = defs.iter().map(|(k, v)| Definition::new(k, v)).collect();
        StepProgram::compile(&defs, &[], &shape(), &BTreeMap::new()).expect("compiles")
    }

    #[test]
    fn a_sum_with_m_x_c_and_g_is_one_inverse_dynamics_pass_with_the_same_value() {
        // `a*1` keeps the second law from matching the fused pattern (M*x needs x
        // unchanged): both must equal M x + c + g from the numeric model.
        let p = compile(&[
            ("a", "[1; -2; 0.5]*(1 + 0*t)"),
            ("fused", "c + M*a + 2*q + g"),
            ("plain", "M*(a*1) + (c + g) + 2*q"),
        ]);
        assert!(
            matches!(p.entries[1].op, Op::Bin(BinOp::Add, ref l, _, _) if matches!(**l, Op::InverseDynamics(_)))
        );
        let m = arm();
        let (q, qd) = ([0.3, -0.7, 1.1], [0.5, 0.2, -0.9]);
        let mut ev = p.evaluator(&m);
        ev.set_state(0.4, &q, &qd);
        let (qv, qdv) = (DVector::from_row_slice(&q), DVector::from_row_slice(&qd));
        let x = DVector::from_vec(vec![1.0, -2.0, 0.5]);
        let want = dynamics::mass_matrix(&m, &qv) * &x
            + dynamics::velocity_terms(&m, &qv, &qdv)
            + dynamics::gravity(&m, &qv)
            + &qv * 2.0;
        for k in ["fused", "plain"] {
            let got = ev.get_matrix(p.index(k).unwrap()).unwrap();
            assert!((&got - &want).norm() < 1e-12, "{k}: {got} vs {want}");
        }
    }

    #[test]
    fn constants_are_folded_and_the_state_is_not() {
        let p = compile(&[
            ("KP", "diag([1, 2, 3])*2"),
            ("e", "KP*(q - [1; 2; 3])"),
            ("s", "sin(2*t)^2"),
        ]);
        assert!(!p.varies(0) && p.varies(1) && p.varies(2));
        assert!(matches!(&p.entries[0].op, Op::Const(m) if m[(2, 2)] == 6.0));
        let m = arm();
        let mut ev = p.evaluator(&m);
        ev.set_state(0.3, &[0.0; 3], &[0.0; 3]);
        assert_eq!(ev.get(1).unwrap(), &[-2.0, -8.0, -18.0]);
        assert!((ev.get(2).unwrap()[0] - (0.6f64).sin().powi(2)).abs() < 1e-15);
    }

    #[test]
    fn inverse_on_numbers_is_bit_for_bit_the_jet_elimination() {
        // Pivot ties, zero entries (rows skipped), a row swap, a 3×3 and a 2-column B;
        // then a singular A: the same message.
        let cases = [
            (DMatrix::from_row_slice(2, 2, &[0.3, -1.7, 2.9, 0.11]), 2),
            (DMatrix::from_row_slice(2, 2, &[1.0, 2.0, -1.0, 0.0]), 2),
            (
                DMatrix::from_row_slice(
                    3,
                    3,
                    &[0.0, 2.0, 1.0, 1.0, 0.0, -3.0, 0.7, 1.0 / 3.0, 0.0],
                ),
                1,
            ),
        ];
        for (a, cols) in cases {
            let n = a.nrows();
            let b = DMatrix::from_fn(n, cols, |i, j| (i as f64 + 1.0) / (j as f64 + 7.0));
            let inv = inverse_values(Func::Inv, &[V::R(&a)], 0).unwrap();
            let want = nlinalg::inv(&JMat::from_values(&a), 0).unwrap().values();
            assert_eq!(inv.as_slice(), want.as_slice(), "inv of {a}");
            let x = inverse_values(Func::Solve, &[V::R(&a), V::R(&b)], 0).unwrap();
            let (ja, jb) = (JMat::from_values(&a), JMat::from_values(&b));
            let want = nlinalg::solve(&ja, &jb, 0).unwrap().values();
            assert_eq!(x.as_slice(), want.as_slice(), "solve with {a}");
        }
        let singular = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 4.0]);
        let got = inverse_values(Func::Inv, &[V::R(&singular)], 3).unwrap_err();
        let want = nlinalg::inv(&JMat::from_values(&singular), 3).unwrap_err();
        assert_eq!(format!("{got:?}"), format!("{want:?}"));
    }

    #[test]
    fn what_has_no_per_step_rule_is_refused_at_compilation() {
        for (text, what) in [
            ("grad(T)", "grad"),
            ("eig(M)", "eig"),
            ("M*qddot", "q̈"),
            ("qdd1", "q̈"),
        ] {
            let defs = [Definition::new("tau", text)];
            let e = StepProgram::compile(&defs, &[], &shape(), &BTreeMap::new()).unwrap_err();
            assert!(e.message.contains(what), "{text}: {}", e.message);
        }
    }

    /// A small deterministic generator of random laws (xorshift).
    struct Laws {
        seed: u64,
        /// The earlier definitions: name and shape.
        defs: Vec<(String, (usize, usize))>,
    }

    const SHAPES: [(usize, usize); 6] = [(1, 1), (3, 1), (3, 3), (1, 3), (2, 3), (2, 1)];

    impl Laws {
        fn next(&mut self, k: usize) -> usize {
            self.seed ^= self.seed << 13;
            self.seed ^= self.seed >> 7;
            self.seed ^= self.seed << 17;
            (self.seed % k as u64) as usize
        }

        fn number(&mut self) -> String {
            format!("({})", (self.next(2001) as f64 - 1000.0) / 397.0)
        }

        /// An earlier definition of this shape, if any.
        fn earlier(&mut self, shape: (usize, usize)) -> Option<String> {
            let same: Vec<String> = self
                .defs
                .iter()
                .filter(|d| d.1 == shape)
                .map(|d| d.0.clone())
                .collect();
            if same.is_empty() {
                return None;
            }
            Some(same[self.next(same.len())].clone())
        }

        fn pick(&mut self, options: &[String]) -> String {
            options[self.next(options.len())].clone()
        }

        /// A random expression of `shape`.
        fn expr(&mut self, shape: (usize, usize), depth: usize) -> String {
            if depth == 0 || self.next(4) == 0 {
                return self.leaf(shape);
            }
            let d = depth - 1;
            let s = (1, 1);
            let any = SHAPES[self.next(SHAPES.len())];
            let mut options = vec![
                format!("({} + {})", self.expr(shape, d), self.expr(shape, d)),
                format!("({} - {})", self.expr(shape, d), self.expr(shape, d)),
                format!("({}*{})", self.expr(s, d), self.expr(shape, d)),
                format!("({}/{})", self.expr(shape, d), self.expr(s, d)),
                format!("-({})", self.expr(shape, d)),
                format!("({})'", self.expr((shape.1, shape.0), d)),
            ];
            if any.0 == shape.0 && shape.1 == 1 && any.1 != 1 {
                options.push(format!(
                    "({}*{})",
                    self.expr(any, d),
                    self.expr((any.1, 1), d)
                ));
            }
            options.extend(self.shaped(shape, d));
            self.pick(&options)
        }

        /// The options particular to a shape: templates whose `{}` are filled in order
        /// with random expressions of the shapes listed.
        fn shaped(&mut self, shape: (usize, usize), d: usize) -> Vec<String> {
            type Shapes = &'static [(usize, usize)];
            const S: (usize, usize) = (1, 1);
            const V: (usize, usize) = (3, 1);
            const M: (usize, usize) = (3, 3);
            const R: (usize, usize) = (1, 3);
            const J: (usize, usize) = (2, 3);
            const P: (usize, usize) = (2, 1);
            let templates: &[(&str, Shapes)] = match shape {
                S => &[
                    ("sin({})", &[S]),
                    ("cos({})", &[S]),
                    ("sqrt({})", &[S]),
                    ("exp({})", &[S]),
                    ("atan({})", &[S]),
                    ("abs({})", &[S]),
                    ("ln({})", &[S]),
                    ("atan2({}, {})", &[S, S]),
                    ("{}^2", &[S]),
                    ("det({})", &[M]),
                    ("trace({})", &[M]),
                    ("norm({})", &[V]),
                    ("({}*{})", &[R, V]),
                ],
                V => &[
                    ("(inv({})*{})", &[M, V]),
                    ("solve({}, {})", &[M, V]),
                    ("[{}; {}; {}]", &[S, S, S]),
                    ("(M*{} + c + g)", &[V]),
                    ("sin({})", &[V]),
                ],
                M => &[
                    ("inv({})", &[M]),
                    ("({}*{})", &[M, M]),
                    ("({}*{})", &[V, R]),
                    ("({}'*{})", &[J, J]),
                    ("diag({})", &[V]),
                    ("{}^2", &[M]),
                    ("(pinv({})*{})", &[J, J]),
                ],
                P => &[("[{}; {}]", &[S, S]), ("({}*{})", &[J, V])],
                J => &[("[{}; {}]", &[R, R]), ("[{}, {}, {}]", &[P, P, P])],
                _ => &[],
            };
            templates
                .iter()
                .map(|(t, shapes)| {
                    let mut out = t.to_string();
                    for sh in shapes.iter() {
                        let e = self.expr(*sh, d);
                        out = out.replacen("{}", &e, 1);
                    }
                    out
                })
                .collect()
        }

        fn leaf(&mut self, shape: (usize, usize)) -> String {
            if let Some(e) = self.earlier(shape).filter(|_| self.next(2) == 0) {
                return e;
            }
            let num = self.number();
            let mut options: Vec<String> = match shape {
                (1, 1) => vec![num, "t".into(), "q1".into(), "qd3".into(), "q2".into()],
                (3, 1) => vec!["q".into(), "qdot".into(), "c".into(), "g".into()],
                (3, 3) => vec!["M".into(), "eye(3)".into()],
                (1, 3) => vec!["q'".into(), "[t, 1, q3]".into()],
                (2, 3) => vec!["J".into(), "Jdot".into(), "J_point(2, 0.5)".into()],
                (2, 1) => vec!["p".into(), format!("[{num}; t]")],
                (r, c) => vec![format!("({})'", self.leaf((c, r)))],
            };
            // An entry of an earlier definition.
            if !self.defs.is_empty() && shape == (1, 1) {
                let k = self.next(self.defs.len());
                let (name, (r, c)) = self.defs[k].clone();
                options.push(format!(
                    "{name}({}, {})",
                    1 + self.next(r),
                    1 + self.next(c)
                ));
            }
            self.pick(&options)
        }
    }

    /// Every value (or error) of the program by both engines at a few states.
    fn both_engines(p: &StepProgram, m: &RobotModel, law: &mut Laws) -> usize {
        let (mut flat, mut tree) = (p.evaluator(m), p.tree_evaluator(m));
        let mut values = 0;
        for _ in 0..3 {
            let t = law.next(1000) as f64 / 250.0;
            let q: Vec<f64> = (0..3)
                .map(|_| (law.next(2001) as f64 - 1000.0) / 300.0)
                .collect();
            let qd: Vec<f64> = (0..3)
                .map(|_| (law.next(2001) as f64 - 1000.0) / 300.0)
                .collect();
            flat.set_state(t, &q, &qd);
            tree.set_state(t, &q, &qd);
            for i in (0..p.entries.len()).rev().chain(0..p.entries.len()) {
                match (flat.get(i), tree.get(i)) {
                    (Ok(a), Ok(b)) => {
                        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                        assert_eq!(bits(a), bits(b), "{}: {a:?} vs {b:?}", p.entries[i].text);
                        values += 1;
                    }
                    (a, b) => assert_eq!(
                        format!("{:?}", a.map(|v| v.to_vec())),
                        format!("{:?}", b.map(|v| v.to_vec())),
                        "{}",
                        p.entries[i].text
                    ),
                }
            }
        }
        values
    }

    #[test]
    fn repeated_subexpressions_are_computed_once_with_the_same_bits() {
        // cos(th), sin(th), R' and R'*e recur across definitions (as in a law written in
        // a rotating frame): each is computed once per state, and every definition has
        // the tree interpreter's bits, whichever definition is asked first.
        let p = compile(&[
            ("th", "pi/2 + 2*t"),
            ("pd", "[cos(th); sin(th); cos(th)*sin(th)]"),
            ("pd_dot", "[-sin(th); cos(th); q1]"),
            ("Rt", "[cos(th), -sin(th), 0; sin(th), cos(th), 0; 0, 0, 1]"),
            ("e", "Rt'*(pd - q)"),
            ("edot", "Rt'*(pd_dot - J'*p) + Rt'*e"),
            (
                "tau",
                "M*(Rt*edot - Rt'*e) + c + g + Rt'*e + [cos(th); -sin(th); 1]",
            ),
        ]);
        let flat = p.flat.as_ref().expect("flattened");
        let shared = flat.shared_count(p.entries.len());
        assert!(shared >= 5, "{shared} shared instructions");
        let m = arm();
        let mut law = Laws {
            seed: 0x1234_5678_9ABC_DEF1,
            defs: Vec::new(),
        };
        for _ in 0..20 {
            assert!(both_engines(&p, &m, &mut law) > 0);
        }
    }

    #[test]
    fn the_flattened_program_is_bit_for_bit_the_tree_interpreter_on_random_laws() {
        // 300 random programs of 6 definitions each over the 3R arm: sums, products of
        // every shape, literals, indexing, transposes, the scalar functions (inside and
        // outside their domains), inv/solve (singular ones too), det, norm, pinv, powers,
        // the fused M x + c + g, built-ins. Every value is the same bits and every error
        // the same message.
        let m = arm();
        let mut law = Laws {
            seed: 0x9E37_79B9_7F4A_7C15,
            defs: Vec::new(),
        };
        let (mut programs, mut values) = (0, 0);
        for _ in 0..300 {
            law.defs.clear();
            let mut defs = Vec::new();
            for k in 0..6 {
                let shape = SHAPES[law.next(SHAPES.len())];
                let text = law.expr(shape, 3);
                let name = format!("d{k}");
                defs.push(Definition::new(&name, &text));
                law.defs.push((name, shape));
            }
            let Ok(p) = StepProgram::compile(&defs, &[], &shape(), &BTreeMap::new()) else {
                continue; // a constant outside a domain (sqrt, ln, inv) at compilation
            };
            assert!(p.flat.is_some(), "flattened: {defs:?}");
            programs += 1;
            values += both_engines(&p, &m, &mut law);
        }
        assert!(
            programs > 100 && values > 2000,
            "{programs} programs, {values} values"
        );
    }
}
