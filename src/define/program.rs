//! The static pass: an ordered table of definitions → a typed program.
//!
//! Resolves every name (earlier definitions, the model's built-ins, q, q̇, q̈, t and
//! their components, declared symbols, `pi`, functions), refuses unknown names, uses of
//! later definitions, cycles and definitions that reuse a reserved name, and infers
//! every shape (rows × cols) with the rules of [`super::funcs`].

use std::collections::BTreeSet;

use super::beyond;
use super::builtins::{Builtins, Signature};
use super::error::{DefineError, Dims, Fail};
use super::extremum;
use super::funcs::{self, Func};
use super::grasp;
use super::nsolve;
use super::syntax::{self, AstKind, BinOp, SyntaxTree};
use crate::symbolic::Var;

/// One `[define]` entry: its key (`tau`, or `tau@t0` for one named state) and its
/// string.
#[derive(Clone, Debug, PartialEq)]
pub struct Definition {
    pub key: String,
    pub text: String,
}

impl Definition {
    pub fn new(key: &str, text: &str) -> Self {
        Definition {
            key: key.to_string(),
            text: text.to_string(),
        }
    }
}

/// A typed node: its position, static shape and meaning.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Node {
    pub pos: usize,
    pub dims: Dims,
    pub kind: NodeKind,
}

#[derive(Clone, Debug, PartialEq)]
pub(crate) enum NodeKind {
    Num(f64, String),
    Text(String),
    Pi,
    /// q_i, q̇_i, q̈_i, t or a parameter.
    Var(Var),
    /// q, qdot or qddot.
    Vector(Vec<Var>),
    /// A definition: `targets[s]` is the entry read when evaluating at state s, `at`
    /// the state named by `@` (else the state being evaluated).
    Def {
        name: String,
        at: Option<usize>,
        targets: Vec<Option<usize>>,
    },
    Builtin(String, Vec<Node>),
    Neg(Box<Node>),
    Transpose(Box<Node>),
    Bin(BinOp, Box<Node>, Box<Node>),
    Matrix(Vec<Vec<Node>>),
    /// 1-based indices.
    Index(Box<Node>, Vec<usize>),
    Call(Func, Vec<Node>),
    /// grad / jacobian / hessian of f with respect to the variables.
    Diff(Func, Box<Node>, Vec<Var>),
    /// subs(f, x, value).
    Subs(Box<Node>, Var, Box<Node>),
}

/// One resolved entry.
#[derive(Clone, Debug)]
pub(crate) struct Entry {
    pub key: String,
    pub name: String,
    pub state: Option<usize>,
    pub text: String,
    pub node: Node,
    /// Every operation may have an exact rule (the evaluator still decides).
    pub may_exact: bool,
    /// Depends on q, q̇, q̈, t or a built-in.
    pub state_dep: bool,
}

/// A checked table of definitions, ready to evaluate at the states it was built for.
#[derive(Clone, Debug)]
pub struct Program {
    pub(crate) entries: Vec<Entry>,
    /// Named states (empty: one unnamed state).
    pub(crate) states: Vec<String>,
}

/// Names no definition may take besides functions and built-ins.
const RESERVED: &[&str] = &["q", "qdot", "qddot", "t", "pi"];

struct Head {
    name: String,
    state: Option<usize>,
    ast: SyntaxTree,
}

impl Program {
    /// Parses and checks `defs` (in order) against the model's built-ins; `states` are
    /// the named states (`[[state]]`, empty for the single state of `[configuration]`).
    pub fn compile(
        defs: &[Definition],
        model: &dyn Builtins,
        states: &[String],
    ) -> Result<Program, DefineError> {
        let mut heads = Vec::with_capacity(defs.len());
        for d in defs {
            let err = |f: Fail| DefineError::from_fail(&d.key, &d.text, None, f);
            let (name, state) =
                split_key(&d.key, model, states).map_err(|m| err(Fail::new(0, m)))?;
            let ast = syntax::parse(&d.text).map_err(err)?;
            heads.push(Head { name, state, ast });
        }
        check_duplicates(defs, &heads, states)?;
        let refs: Vec<BTreeSet<usize>> = heads.iter().map(|h| references(&h.ast, &heads)).collect();
        let mut entries: Vec<Entry> = Vec::with_capacity(defs.len());
        for (i, (d, h)) in defs.iter().zip(&heads).enumerate() {
            let r = Resolver {
                model,
                heads: &heads,
                refs: &refs,
                done: &entries,
                current: i,
                states,
                n: model.dof(),
                locals: Default::default(),
            };
            let node = r
                .resolve(&h.ast)
                .map_err(|f| DefineError::from_fail(&d.key, &d.text, None, f))?;
            let may_exact = may_exact(&node, &entries);
            let state_dep = state_dependent(&node, &entries);
            entries.push(Entry {
                key: d.key.clone(),
                name: h.name.clone(),
                state: h.state,
                text: d.text.clone(),
                node,
                may_exact,
                state_dep,
            });
        }
        Ok(Program {
            entries,
            states: states.to_vec(),
        })
    }

    /// The definitions' keys in order.
    pub fn keys(&self) -> Vec<&str> {
        self.entries.iter().map(|e| e.key.as_str()).collect()
    }

    /// The static shape of each definition, in order.
    pub fn shapes(&self) -> Vec<Dims> {
        self.entries.iter().map(|e| e.node.dims).collect()
    }

    /// The states an entry is evaluated at.
    pub(crate) fn applies(&self, e: &Entry) -> Vec<usize> {
        match e.state {
            Some(s) => vec![s],
            None => (0..self.states.len().max(1)).collect(),
        }
    }
}

/// Whether `name` is taken by the language or the model.
fn reserved(name: &str, model: &dyn Builtins) -> Option<&'static str> {
    if funcs::lookup(name).is_some() {
        return Some("a function");
    }
    if model.signature(name).is_some() {
        return Some("a built-in of the robot");
    }
    if RESERVED.contains(&name) || component(name, usize::MAX).is_some() {
        return Some("a variable of the state");
    }
    if model.is_parameter(name) {
        return Some("a declared symbol");
    }
    None
}

/// `name` or `name@state`, checked.
fn split_key(
    key: &str,
    model: &dyn Builtins,
    states: &[String],
) -> Result<(String, Option<usize>), String> {
    let (name, state) = match key.split_once('@') {
        Some((n, s)) => (n, Some(s)),
        None => (key, None),
    };
    let ident = |s: &str| {
        s.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
            && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
    };
    if !ident(name) {
        return Err(format!(
            "`{key}` is not a definition name (a letter, then letters, digits or `_`)"
        ));
    }
    if let Some(what) = reserved(name, model) {
        return Err(format!("the definition `{name}` reuses the name of {what} (choose another name, e.g. `{name}_1`)"));
    }
    let state = match state {
        None => None,
        Some(s) => Some(state_index(s, states).ok_or_else(|| unknown_state(s, states))?),
    };
    Ok((name.to_string(), state))
}

fn state_index(s: &str, states: &[String]) -> Option<usize> {
    states.iter().position(|x| x == s)
}

fn unknown_state(s: &str, states: &[String]) -> String {
    if states.is_empty() {
        format!("`@{s}` names a state, but the problem has no named states ([[state]] with `name`)")
    } else {
        format!("no state is named `{s}` (states: {})", states.join(", "))
    }
}

/// A name defined twice for one state.
fn check_duplicates(
    defs: &[Definition],
    heads: &[Head],
    states: &[String],
) -> Result<(), DefineError> {
    for (i, h) in heads.iter().enumerate() {
        for (j, o) in heads[..i].iter().enumerate() {
            if o.name == h.name && (o.state.is_none() || h.state.is_none() || o.state == h.state) {
                let at = h
                    .state
                    .or(o.state)
                    .map(|s| format!(" at state `{}`", states[s]))
                    .unwrap_or_default();
                let msg = format!(
                    "`{}` is defined twice{at} (also as `{}`)",
                    h.name, defs[j].key
                );
                return Err(DefineError::from_fail(
                    &defs[i].key,
                    &defs[i].text,
                    None,
                    Fail::new(0, msg),
                ));
            }
        }
    }
    Ok(())
}

/// `q2` → Q(2), `qd2` → Qd(2), `qdd2` → Qdd(2) for joints 1..=n.
pub(crate) fn component(name: &str, n: usize) -> Option<Var> {
    let idx = |p: &str| -> Option<u16> {
        let d = name.strip_prefix(p)?;
        if d.is_empty() || d.starts_with('0') || !d.bytes().all(|b| b.is_ascii_digit()) {
            return None;
        }
        d.parse::<u16>().ok().filter(|&i| (i as usize) <= n)
    };
    if let Some(i) = idx("qdd") {
        return Some(Var::qdd(i));
    }
    if let Some(i) = idx("qd") {
        return Some(Var::qd(i));
    }
    idx("q").map(Var::q)
}

/// Entries whose names the AST mentions (any state): the edges of the cycle check.
fn references(ast: &SyntaxTree, heads: &[Head]) -> BTreeSet<usize> {
    let mut out = BTreeSet::new();
    let mut stack = vec![ast];
    while let Some(a) = stack.pop() {
        match &a.kind {
            AstKind::Name(n, _) | AstKind::Call(n, _, _) => {
                out.extend(
                    heads
                        .iter()
                        .enumerate()
                        .filter(|(_, h)| &h.name == n)
                        .map(|(i, _)| i),
                );
                if let AstKind::Call(_, _, args) = &a.kind {
                    stack.extend(args);
                }
            }
            AstKind::Neg(x) | AstKind::Transpose(x) => stack.push(x),
            AstKind::Bin(_, l, r) => stack.extend([&**l, &**r]),
            AstKind::Matrix(rows) => stack.extend(rows.iter().flatten()),
            AstKind::Slice(Some((a, b))) => stack.extend([&**a, &**b]),
            AstKind::Num(..) | AstKind::Str(_) | AstKind::Slice(None) => {}
        }
    }
    out
}

/// A path from `from` to `to` in the reference graph.
fn path(refs: &[BTreeSet<usize>], from: usize, to: usize) -> Option<Vec<usize>> {
    let mut seen = vec![false; refs.len()];
    let mut stack = vec![vec![from]];
    while let Some(p) = stack.pop() {
        let last = *p.last().expect("non-empty path");
        if last == to {
            return Some(p);
        }
        if std::mem::replace(&mut seen[last], true) {
            continue;
        }
        for &next in &refs[last] {
            let mut q = p.clone();
            q.push(next);
            stack.push(q);
        }
    }
    None
}

struct Resolver<'a> {
    model: &'a dyn Builtins,
    heads: &'a [Head],
    refs: &'a [BTreeSet<usize>],
    done: &'a [Entry],
    current: usize,
    states: &'a [String],
    n: usize,
    /// Names bound inside an `nsolve` call (its new unknowns), innermost last.
    locals: std::cell::RefCell<Vec<(String, Var)>>,
}

fn node(pos: usize, dims: Dims, kind: NodeKind) -> Node {
    Node { pos, dims, kind }
}

impl Resolver<'_> {
    fn resolve(&self, a: &SyntaxTree) -> Result<Node, Fail> {
        let pos = a.pos;
        match &a.kind {
            AstKind::Num(x, s) => Ok(node(pos, Dims::scalar(), NodeKind::Num(*x, s.clone()))),
            AstKind::Str(s) => Ok(node(pos, Dims::scalar(), NodeKind::Text(s.clone()))),
            AstKind::Name(n, st) => self.name(n, st.as_deref(), pos),
            AstKind::Call(n, st, args) => self.call(n, st.as_deref(), args, pos),
            AstKind::Neg(x) => {
                let x = self.resolve(x)?;
                Ok(node(pos, x.dims, NodeKind::Neg(Box::new(x))))
            }
            AstKind::Transpose(x) => {
                let x = self.resolve(x)?;
                let d = Dims {
                    rows: x.dims.cols,
                    cols: x.dims.rows,
                };
                Ok(node(pos, d, NodeKind::Transpose(Box::new(x))))
            }
            AstKind::Bin(op, l, r) => {
                let (l, r) = (self.resolve(l)?, self.resolve(r)?);
                let d = funcs::binary(*op, l.dims, r.dims, pos)?;
                Ok(node(pos, d, NodeKind::Bin(*op, Box::new(l), Box::new(r))))
            }
            AstKind::Matrix(rows) => {
                let rows: Vec<Vec<Node>> = rows
                    .iter()
                    .map(|r| r.iter().map(|x| self.resolve(x)).collect())
                    .collect::<Result<_, _>>()?;
                let shapes: Vec<Vec<(Dims, usize)>> = rows
                    .iter()
                    .map(|r| r.iter().map(|x| (x.dims, x.pos)).collect())
                    .collect();
                let d = funcs::literal(&shapes, pos)?;
                Ok(node(pos, d, NodeKind::Matrix(rows)))
            }
            AstKind::Slice(_) => Err(Fail::new(
                pos,
                "`:` is only an index range: A(:, j), A(i, :), A(i1:i2, j)",
            )),
        }
    }

    /// A bare name.
    fn name(&self, n: &str, st: Option<&str>, pos: usize) -> Result<Node, Fail> {
        if let Some((_, v)) = self.locals.borrow().iter().rev().find(|(l, _)| l == n) {
            return Ok(node(pos, Dims::scalar(), NodeKind::Var(*v)));
        }
        if self.heads.iter().any(|h| h.name == n) {
            return self.definition(n, st, pos);
        }
        if st.is_some() {
            return Err(Fail::new(
                pos,
                format!("`{n}@…`: only definitions can be read at another state"),
            ));
        }
        if let Some(sig) = self.model.signature(n) {
            if sig.args > 0 {
                return Err(Fail::new(
                    pos,
                    format!(
                        "the built-in `{n}` takes {} arguments: write {n}(…)",
                        sig.args
                    ),
                ));
            }
            return Ok(node(
                pos,
                Dims::new(sig.rows, sig.cols),
                NodeKind::Builtin(n.to_string(), Vec::new()),
            ));
        }
        if let Some(state) = self.state_name(n, pos) {
            return state;
        }
        if self.model.is_parameter(n) {
            return Ok(node(pos, Dims::scalar(), NodeKind::Var(Var::param(n))));
        }
        if funcs::lookup(n).is_some() {
            return Err(Fail::new(pos, format!("`{n}` is a function: write {n}(…)")));
        }
        Err(Fail::new(pos, self.unknown(n)))
    }

    /// The state's names: q, q̇, q̈ (n-vectors), their components q1…, qd1…, qdd1… (an
    /// error past the robot's joints), t and π; `None` for any other name.
    fn state_name(&self, n: &str, pos: usize) -> Option<Result<Node, Fail>> {
        let vector = |f: fn(u16) -> Var| NodeKind::Vector((1..=self.n as u16).map(f).collect());
        let n_dims = Dims::new(self.n, 1);
        match n {
            "q" => return Some(Ok(node(pos, n_dims, vector(Var::q)))),
            "qdot" => return Some(Ok(node(pos, n_dims, vector(Var::qd)))),
            "qddot" => return Some(Ok(node(pos, n_dims, vector(Var::qdd)))),
            "t" => return Some(Ok(node(pos, Dims::scalar(), NodeKind::Var(Var::free("t"))))),
            "pi" => return Some(Ok(node(pos, Dims::scalar(), NodeKind::Pi))),
            _ => {}
        }
        if let Some(v) = component(n, self.n) {
            return Some(Ok(node(pos, Dims::scalar(), NodeKind::Var(v))));
        }
        component(n, usize::MAX)?;
        let message = if self.n == 0 {
            format!(
                "`{n}` is a joint variable and this file has no robot (q1…, qd1…, \
                 qdd1… come from the joints of a [robot] section: declare one)"
            )
        } else {
            format!("`{n}`: the robot has {} joints", self.n)
        };
        Some(Err(Fail::new(pos, message)))
    }

    fn unknown(&self, n: &str) -> String {
        let mut names: Vec<String> = self.heads[..self.current]
            .iter()
            .map(|h| h.name.clone())
            .collect();
        names.extend(self.model.names());
        names.extend(["q", "qdot", "qddot", "t"].map(String::from));
        names.dedup();
        format!("unknown name `{n}` (known: {}, the components q1…, qd1…, qdd1…, declared symbols and pi)", names.join(", "))
    }

    /// A reference to a definition: earlier, for every state it is read at.
    fn definition(&self, n: &str, st: Option<&str>, pos: usize) -> Result<Node, Fail> {
        let at = match st {
            Some(s) => Some(
                state_index(s, self.states)
                    .ok_or_else(|| Fail::new(pos, unknown_state(s, self.states)))?,
            ),
            None => None,
        };
        let own = self.heads[self.current].state;
        let evals: Vec<usize> = match own {
            Some(s) => vec![s],
            None => (0..self.states.len().max(1)).collect(),
        };
        let mut targets = vec![None; self.states.len().max(1)];
        let mut dims: Option<Dims> = None;
        for s in evals {
            let t = at.unwrap_or(s);
            let found = self
                .heads
                .iter()
                .enumerate()
                .find(|(_, h)| h.name == n && h.state == Some(t))
                .or_else(|| {
                    self.heads
                        .iter()
                        .enumerate()
                        .find(|(_, h)| h.name == n && h.state.is_none())
                });
            let Some((j, _)) = found else {
                return Err(Fail::new(
                    pos,
                    format!("`{n}` is not defined at state `{}`", self.states[t]),
                ));
            };
            if j >= self.current {
                return Err(Fail::new(pos, self.order_message(n, j)));
            }
            let d = self.done[j].node.dims;
            dims = Some(match dims {
                None => d,
                Some(o) => Dims {
                    rows: o.rows.filter(|_| o.rows == d.rows),
                    cols: o.cols.filter(|_| o.cols == d.cols),
                },
            });
            targets[s] = Some(j);
        }
        Ok(node(
            pos,
            dims.unwrap_or_else(Dims::unknown),
            NodeKind::Def {
                name: n.to_string(),
                at,
                targets,
            },
        ))
    }

    fn order_message(&self, n: &str, j: usize) -> String {
        let me = &self.heads[self.current].name;
        if j == self.current {
            return format!("`{me}` uses itself (a cycle)");
        }
        if let Some(p) = path(self.refs, j, self.current) {
            let names: Vec<&str> = std::iter::once(self.current)
                .chain(p)
                .map(|i| self.heads[i].name.as_str())
                .collect();
            return format!("a cycle: {}", names.join(" → "));
        }
        format!("`{n}` is defined later in the table (definitions may only use earlier ones: move `{n}` above `{me}`)")
    }
}

impl Resolver<'_> {
    /// `n(args)`: a function of the language, a built-in with arguments, or an index
    /// into a definition, in that order.
    fn call(
        &self,
        n: &str,
        st: Option<&str>,
        args: &[SyntaxTree],
        pos: usize,
    ) -> Result<Node, Fail> {
        if let Some((f, lo, hi)) = funcs::lookup(n) {
            return self.function_call(n, st, (f, lo, hi), args, pos);
        }
        if let Some(sig) = self.model.signature(n).filter(|s| s.args > 0) {
            return self.builtin_call(n, sig, args, pos);
        }
        self.index_call(n, st, args, pos)
    }

    /// A function of the language with `lo..=hi` arguments (no `@state`).
    fn function_call(
        &self,
        n: &str,
        st: Option<&str>,
        (f, lo, hi): (Func, usize, usize),
        args: &[SyntaxTree],
        pos: usize,
    ) -> Result<Node, Fail> {
        if st.is_some() {
            return Err(Fail::new(
                pos,
                format!("`{n}` is a function, not a definition: `@` does not apply"),
            ));
        }
        if args.len() < lo || args.len() > hi {
            let want = if lo == hi {
                lo.to_string()
            } else {
                format!("{lo} or {hi}")
            };
            return Err(Fail::new(
                pos,
                format!("{n}() takes {want} arguments, not {}", args.len()),
            ));
        }
        self.function(f, args, pos)
    }

    /// A built-in with arguments (`sig.args` of them, none depending on the state).
    fn builtin_call(
        &self,
        n: &str,
        sig: Signature,
        args: &[SyntaxTree],
        pos: usize,
    ) -> Result<Node, Fail> {
        if args.len() != sig.args {
            return Err(Fail::new(
                pos,
                format!(
                    "the built-in {n}() takes {} arguments, not {}",
                    sig.args,
                    args.len()
                ),
            ));
        }
        let args: Vec<Node> = args
            .iter()
            .map(|a| self.resolve(a))
            .collect::<Result<_, _>>()?;
        if let Some(a) = args.iter().find(|a| state_dependent(a, self.done)) {
            return Err(Fail::new(a.pos, format!("the arguments of {n}() must not depend on the state (q, q̇, q̈, t or a built-in)")));
        }
        Ok(node(
            pos,
            Dims::new(sig.rows, sig.cols),
            NodeKind::Builtin(n.to_string(), args),
        ))
    }

    /// `A(i)`, `A(i, j)` or a slice of a definition.
    fn index_call(
        &self,
        n: &str,
        st: Option<&str>,
        args: &[SyntaxTree],
        pos: usize,
    ) -> Result<Node, Fail> {
        let target = self.name(n, st, pos)?;
        if args.is_empty() || args.len() > 2 {
            return Err(Fail::new(
                pos,
                format!(
                    "`{n}(…)` indexes with one or two indices, not {}",
                    args.len()
                ),
            ));
        }
        if args.iter().any(|a| matches!(a.kind, AstKind::Slice(_))) {
            return slice(target, args, pos);
        }
        let idx: Vec<usize> = args
            .iter()
            .map(|a| integer(a, "an index"))
            .collect::<Result<_, _>>()?;
        let d = funcs::index(target.dims, &idx, pos)?;
        Ok(node(pos, d, NodeKind::Index(Box::new(target), idx)))
    }

    fn function(&self, f: Func, args: &[SyntaxTree], pos: usize) -> Result<Node, Fail> {
        match f {
            Func::Grad | Func::Jacobian | Func::Hessian => return self.diff(f, args, pos),
            Func::Subs => return self.subs(args, pos),
            Func::InverseDynamics | Func::ForwardDynamics => {
                return self.dynamics(f, &args[0], pos)
            }
            Func::Dt => {
                let dims = self.resolve(&args[0])?.dims;
                return self.resolve(&beyond::dt_tree(&args[0], dims, self.n, pos)?);
            }
            Func::Interaction => return self.resolve(&beyond::interaction_tree(args, pos)),
            Func::NSolve | Func::At | Func::ArgMax | Func::ArgMin => {
                return self.nsolve(f, args, pos)
            }
            Func::Grasp => return self.grasp(args, pos),
            Func::InternalForces | Func::LoadShare => {
                return self.resolve(&grasp::rewrite(f.name(), args, pos))
            }
            _ => {}
        }
        let sizes = matches!(f, Func::Eye | Func::Zeros | Func::Ones);
        let mut nodes = Vec::with_capacity(args.len());
        let mut ints = Vec::with_capacity(args.len());
        for (k, a) in args.iter().enumerate() {
            if sizes || (f == Func::Minors && k == 1) {
                let v = integer(a, "a size")?;
                ints.push(Some(v));
                nodes.push(node(
                    a.pos,
                    Dims::scalar(),
                    NodeKind::Num(v as f64, v.to_string()),
                ));
            } else {
                ints.push(None);
                nodes.push(self.resolve(a)?);
            }
        }
        if f == Func::Norm {
            if let Some(n) = nodes.get(1) {
                if !matches!(&n.kind, NodeKind::Text(s) if s == "fro") {
                    return Err(Fail::new(
                        n.pos,
                        "norm(A, …): the second argument can only be 'fro' (the Frobenius norm)",
                    ));
                }
            }
        } else if let Some(t) = nodes.iter().find(|n| matches!(n.kind, NodeKind::Text(_))) {
            return Err(Fail::new(
                t.pos,
                format!("{}() takes no string argument", f.name()),
            ));
        }
        let dims: Vec<Dims> = nodes.iter().map(|n| n.dims).collect();
        let d = funcs::call(f, &dims, &ints, 0, pos)?;
        Ok(node(pos, d, NodeKind::Call(f, nodes)))
    }

    fn diff(&self, f: Func, args: &[SyntaxTree], pos: usize) -> Result<Node, Fail> {
        let body = self.resolve(&args[0])?;
        let wrt = match args.get(1) {
            None => (1..=self.n as u16).map(Var::q).collect(),
            Some(a) => self.variables(a)?,
        };
        let d = funcs::call(f, &[body.dims], &[], wrt.len(), pos)?;
        Ok(node(pos, d, NodeKind::Diff(f, Box::new(body), wrt)))
    }

    /// The differentiation variables named by `a`: q, qdot, qddot, a component, t, a
    /// symbol, or a literal list of these.
    fn variables(&self, a: &SyntaxTree) -> Result<Vec<Var>, Fail> {
        let bad = || {
            Fail::new(a.pos, "the variables to differentiate by are q, qdot, qddot, a component (q2), a declared symbol, or a list such as [q1, q3]")
        };
        let one = |x: &SyntaxTree| -> Result<Vec<Var>, Fail> {
            let AstKind::Name(n, None) = &x.kind else {
                return Err(bad());
            };
            if self.heads.iter().any(|h| &h.name == n) {
                return Err(bad());
            }
            match self.name(n, None, x.pos)?.kind {
                NodeKind::Var(v) if n != "t" => Ok(vec![v]),
                NodeKind::Vector(v) => Ok(v),
                _ => Err(bad()),
            }
        };
        let vars: Vec<Var> = match &a.kind {
            AstKind::Matrix(rows) => rows
                .iter()
                .flatten()
                .map(one)
                .collect::<Result<Vec<_>, _>>()?
                .concat(),
            _ => one(a)?,
        };
        let distinct: BTreeSet<Var> = vars.iter().copied().collect();
        if distinct.len() != vars.len() {
            return Err(Fail::new(
                a.pos,
                "a variable to differentiate by is listed twice",
            ));
        }
        Ok(vars)
    }

    fn subs(&self, args: &[SyntaxTree], pos: usize) -> Result<Node, Fail> {
        let body = self.resolve(&args[0])?;
        let var = match self.variables(&args[1])?.as_slice() {
            [v] => *v,
            _ => {
                return Err(Fail::new(
                    args[1].pos,
                    "subs(f, x, value): x is one variable (q2, qd1, a symbol)",
                ))
            }
        };
        let value = self.resolve(&args[2])?;
        let d = funcs::call(
            Func::Subs,
            &[body.dims, Dims::scalar(), value.dims],
            &[],
            0,
            pos,
        )?;
        Ok(node(
            pos,
            d,
            NodeKind::Subs(Box::new(body), var, Box::new(value)),
        ))
    }

    /// `inverse_dynamics(x) = M x + c + g`, `forward_dynamics(τ) = solve(M, τ − c − g)`.
    fn dynamics(&self, f: Func, arg: &SyntaxTree, pos: usize) -> Result<Node, Fail> {
        let x = self.resolve(arg)?;
        let get = |n: &str| -> Result<Node, Fail> {
            match self.model.signature(n) {
                Some(s) if s.args == 0 => Ok(node(pos, Dims::new(s.rows, s.cols), NodeKind::Builtin(n.to_string(), Vec::new()))),
                _ => Err(Fail::new(pos, format!("{}() needs the built-in `{n}` of the robot, which this model does not have", f.name()))),
            }
        };
        let (m, c, g) = (get("M")?, get("c")?, get("g")?);
        let xpos = x.pos;
        let bin = |op, l: Node, r: Node| -> Result<Node, Fail> {
            let d = funcs::binary(op, l.dims, r.dims, xpos)?;
            Ok(node(xpos, d, NodeKind::Bin(op, Box::new(l), Box::new(r))))
        };
        let n = Dims::new(self.n, 1);
        if x.dims.known().is_some() && x.dims != n {
            return Err(Fail::shapes(
                x.pos,
                format!("{}() needs an {n} vector, not a {}", f.name(), x.dims),
                &[x.dims],
            ));
        }
        if f == Func::InverseDynamics {
            let mx = bin(BinOp::Mul, m, x)?;
            bin(BinOp::Add, bin(BinOp::Add, mx, c)?, g)
        } else {
            let rhs = bin(BinOp::Sub, bin(BinOp::Sub, x, c)?, g)?;
            let d = funcs::call(Func::Solve, &[m.dims, rhs.dims], &[], 0, pos)?;
            Ok(node(pos, d, NodeKind::Call(Func::Solve, vec![m, rhs])))
        }
    }
}

impl Resolver<'_> {
    /// `nsolve(f, x, x0)` / `nsolve(f, x, lo, hi)`: the unknowns x as a list of
    /// variables (q, components, symbols, or new names bound while f is resolved); the
    /// starts or bounds are resolved without them.
    fn nsolve(&self, func: Func, args: &[SyntaxTree], pos: usize) -> Result<Node, Fail> {
        let (vars, bound) = self.unknowns(&args[1])?;
        let depth = self.locals.borrow().len();
        self.locals.borrow_mut().extend(bound);
        let f = self.resolve(&args[0]);
        self.locals.borrow_mut().truncate(depth);
        let f = f?;
        let rest: Vec<Node> = args[2..]
            .iter()
            .map(|a| self.resolve(a))
            .collect::<Result<_, _>>()?;
        let dims: Vec<Dims> = rest.iter().map(|r| r.dims).collect();
        let d = match func {
            Func::At => {
                nsolve::shape(Dims::new(vars.len(), 1), vars.len(), &dims, pos)?;
                f.dims
            }
            Func::ArgMax | Func::ArgMin => extremum::shape(func, f.dims, vars.len(), &dims, pos)?,
            _ => nsolve::shape(f.dims, vars.len(), &dims, pos)?,
        };
        let x = node(
            args[1].pos,
            Dims::new(vars.len(), 1),
            NodeKind::Vector(vars),
        );
        let mut all = vec![f, x];
        all.extend(rest);
        Ok(node(pos, d, NodeKind::Call(func, all)))
    }

    /// The variables of an `nsolve`/`at` list: q, components and symbols as they are,
    /// other new names bound as unknowns (returned to bind while f is resolved).
    #[allow(clippy::type_complexity)]
    fn unknowns(&self, list: &SyntaxTree) -> Result<(Vec<Var>, Vec<(String, Var)>), Fail> {
        let items: Vec<&SyntaxTree> = match &list.kind {
            AstKind::Matrix(rows) => rows.iter().flatten().collect(),
            _ => vec![list],
        };
        let mut vars = Vec::new();
        let mut bound = Vec::new();
        for a in items {
            match &a.kind {
                AstKind::Name(n, None)
                    if !self.heads.iter().any(|h| &h.name == n)
                        && reserved(n, self.model).is_none() =>
                {
                    let v = Var::free(n);
                    bound.push((n.clone(), v));
                    vars.push(v);
                }
                _ => vars.extend(self.variables(a)?),
            }
        }
        if vars.iter().collect::<BTreeSet<_>>().len() != vars.len() {
            return Err(Fail::new(
                list.pos,
                "nsolve(f, x, …): an unknown is listed twice",
            ));
        }
        Ok((vars, bound))
    }
}

impl Resolver<'_> {
    /// `grasp(P[, kind])`: the matrix of [`grasp::layout`] over the entries of P.
    fn grasp(&self, args: &[SyntaxTree], pos: usize) -> Result<Node, Fail> {
        let p = self.resolve(&args[0])?;
        let rows = grasp::layout(p.dims, grasp::rigid(args.get(1))?, pos)?;
        let scalar = |kind| node(pos, Dims::scalar(), kind);
        let entry =
            |i: usize, j: usize| scalar(NodeKind::Index(Box::new(p.clone()), vec![i + 1, j + 1]));
        let nodes: Vec<Vec<Node>> = rows
            .iter()
            .map(|r| {
                r.iter()
                    .map(|e| match *e {
                        grasp::GraspEntry::Zero => scalar(NodeKind::Num(0.0, "0".into())),
                        grasp::GraspEntry::One => scalar(NodeKind::Num(1.0, "1".into())),
                        grasp::GraspEntry::P(i, j) => entry(i, j),
                        grasp::GraspEntry::MinusP(i, j) => {
                            scalar(NodeKind::Neg(Box::new(entry(i, j))))
                        }
                    })
                    .collect()
            })
            .collect();
        let d = Dims::new(rows.len(), rows[0].len());
        Ok(node(pos, d, NodeKind::Matrix(nodes)))
    }
}

/// The integer literal arguments of a call (sizes of eye, zeros, ones, minors), `None`
/// for the others.
pub(crate) fn integer_args(args: &[Node]) -> Vec<Option<usize>> {
    args.iter()
        .map(|a| match a.kind {
            NodeKind::Num(x, _) => Some(x as usize),
            _ => None,
        })
        .collect()
}

/// `A(rows, cols)` or `v(range)` with `:` or `i1:i2` among the indices (1-based,
/// inclusive): the literal of the selected entries, `[A(i, j) …]`, so both domains read
/// them like single indices. The target's size must be known before evaluation.
fn slice(target: Node, args: &[SyntaxTree], pos: usize) -> Result<Node, Fail> {
    let a = target.dims;
    let Some((r, c)) = a.known() else {
        return Err(Fail::new(pos, "an index range needs a matrix whose size is known before evaluation (not the result of null() or eig())"));
    };
    let vector = args.len() == 1;
    if vector && r != 1 && c != 1 {
        return Err(Fail::shapes(
            pos,
            format!(
                "a single index range needs a vector, not a {a} matrix (write A(i, :) or A(:, j))"
            ),
            &[a],
        ));
    }
    let sizes: Vec<usize> = if vector { vec![r * c] } else { vec![r, c] };
    let mut sets = Vec::new();
    for (k, (arg, &n)) in args.iter().zip(&sizes).enumerate() {
        sets.push(index_set(arg, n, k, a)?);
    }
    let entry = |i: usize, j: usize| -> Node {
        let idx = if vector { vec![i] } else { vec![i, j] };
        node(
            pos,
            Dims::scalar(),
            NodeKind::Index(Box::new(target.clone()), idx),
        )
    };
    let rows: Vec<Vec<Node>> = if vector && r == 1 {
        vec![sets[0].iter().map(|&j| entry(j, 0)).collect()]
    } else if vector {
        sets[0].iter().map(|&i| vec![entry(i, 0)]).collect()
    } else {
        sets[0]
            .iter()
            .map(|&i| sets[1].iter().map(|&j| entry(i, j)).collect())
            .collect()
    };
    let d = Dims::new(rows.len(), rows[0].len());
    Ok(node(pos, d, NodeKind::Matrix(rows)))
}

/// The indices of one position of an index: `:` (1..=n), `i1:i2` or a single index,
/// checked against the size n of that position (the `k`-th, 0-based).
fn index_set(arg: &SyntaxTree, n: usize, k: usize, a: Dims) -> Result<Vec<usize>, Fail> {
    let place = ["first", "second"][k];
    let (lo, hi) = match &arg.kind {
        AstKind::Slice(None) => (1, n),
        AstKind::Slice(Some((x, y))) => (integer(x, "an index")?, integer(y, "an index")?),
        _ => {
            let i = integer(arg, "an index")?;
            (i, i)
        }
    };
    if lo == 0 || lo > hi || hi > n {
        let at = if lo == hi {
            lo.to_string()
        } else {
            format!("{lo}:{hi}")
        };
        return Err(Fail::shapes(
            arg.pos,
            format!("the {place} index {at} is outside 1:{n} of the {a} matrix (indices start at 1, i1 ≤ i2)"),
            &[a],
        ));
    }
    Ok((lo..=hi).collect())
}

/// A positive integer literal.
fn integer(a: &SyntaxTree, what: &str) -> Result<usize, Fail> {
    match &a.kind {
        AstKind::Num(x, _) if x.fract() == 0.0 && *x >= 1.0 && *x <= 10_000.0 => Ok(*x as usize),
        _ => Err(Fail::new(
            a.pos,
            format!("{what} must be a whole number literal between 1 and 10000 (such as 3)"),
        )),
    }
}

/// Whether every operation of the node may have an exact rule.
pub(crate) fn may_exact(n: &Node, entries: &[Entry]) -> bool {
    let all = |v: &[Node]| v.iter().all(|x| may_exact(x, entries));
    match &n.kind {
        NodeKind::Num(..)
        | NodeKind::Text(_)
        | NodeKind::Pi
        | NodeKind::Var(_)
        | NodeKind::Vector(_) => true,
        NodeKind::Def { targets, .. } => targets.iter().flatten().all(|&j| entries[j].may_exact),
        NodeKind::Builtin(_, args) => all(args),
        NodeKind::Neg(x) | NodeKind::Transpose(x) | NodeKind::Index(x, _) => may_exact(x, entries),
        NodeKind::Bin(_, l, r) => may_exact(l, entries) && may_exact(r, entries),
        NodeKind::Matrix(rows) => rows.iter().all(|r| all(r)),
        NodeKind::Call(f, args) => !f.numeric_only() && all(args),
        NodeKind::Diff(_, f, _) => may_exact(f, entries),
        NodeKind::Subs(f, _, v) => may_exact(f, entries) && may_exact(v, entries),
    }
}

/// Whether the node depends on the state (q, q̇, q̈, t, a built-in).
pub(crate) fn state_dependent(n: &Node, entries: &[Entry]) -> bool {
    let any = |v: &[Node]| v.iter().any(|x| state_dependent(x, entries));
    match &n.kind {
        NodeKind::Num(..) | NodeKind::Text(_) | NodeKind::Pi => false,
        NodeKind::Var(v) => !v.is_param(),
        NodeKind::Vector(_) | NodeKind::Builtin(..) => true,
        NodeKind::Def { targets, .. } => targets.iter().flatten().any(|&j| entries[j].state_dep),
        NodeKind::Neg(x)
        | NodeKind::Transpose(x)
        | NodeKind::Index(x, _)
        | NodeKind::Diff(_, x, _) => state_dependent(x, entries),
        NodeKind::Bin(_, l, r) | NodeKind::Subs(l, _, r) => {
            state_dependent(l, entries) || state_dependent(r, entries)
        }
        NodeKind::Matrix(rows) => rows.iter().any(|r| any(r)),
        NodeKind::Call(_, args) => any(args),
    }
}
