//! `[define]` and `[[state]]` of a problem file: reading them, choosing the domain and
//! evaluating the table into the report section `define`.
//!
//! - With a state (`[configuration]` or `[[state]]`), every symbol has a number (its
//!   value, or a probe value of the parametric driver, which then factors each result
//!   as m^a l^b × numbers) and every definition is reported as numbers at the state.
//! - Without a state, the robot's built-ins are exact (functions of q, q̇, q̈ and the
//!   symbols) and each definition is reported exactly where it has an exact form.

use std::collections::{BTreeSet, HashMap};
use std::ops::Range;

use nalgebra::DVector;
use serde::{Deserialize, Deserializer};
use toml::Spanned;

use super::error::echo;
use super::robot::{Chain, Fast, LazyChain, Robot, Shape};
use super::{report, Builtins, DefineError, Definition, Outcome, Program};
use crate::error::InputError;
use crate::problem::{line_col, Env, Name, Num, NumVec, Problem};
use crate::report::{Report, Section};
use crate::solvers::dynamic_model::sym_chain;
use crate::solvers::parametric;
use crate::symbolic::{to_expr, Expr, Symbols, Var};

/// `[define]`: the definitions in the order written, each key and value with its span.
#[derive(Debug, Clone)]
pub struct DefineTable {
    pub entries: Vec<(Spanned<String>, Spanned<toml::Value>)>,
}

impl<'de> Deserialize<'de> for DefineTable {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = DefineTable;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a table of definitions: name = \"expression\"")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut m: A,
            ) -> Result<DefineTable, A::Error> {
                let mut entries = Vec::new();
                while let Some(k) = m.next_key::<Spanned<String>>()? {
                    entries.push((k, m.next_value::<Spanned<toml::Value>>()?));
                }
                Ok(DefineTable { entries })
            }
        }
        d.deserialize_map(V)
    }
}

/// `[[state]]`: one named state of the robot.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateDecl {
    /// The state's name (`t0`): definitions are reported as `define.<name>.<def>`.
    pub name: Name,
    /// Joint positions [rad | m].
    pub q: NumVec,
    /// Joint velocities [rad/s | m/s]; zero when omitted.
    pub qdot: Option<NumVec>,
    /// Joint accelerations [rad/s² | m/s²]; zero when omitted.
    pub qddot: Option<NumVec>,
    /// Time [s]; 0 when omitted.
    pub t: Option<Num>,
}

/// The largest number of named states.
pub const MAX_STATES: usize = 64;

fn err(
    problem: &Problem,
    key: &str,
    span: Range<usize>,
    msg: impl Into<String>,
    hint: Option<&str>,
) -> InputError {
    problem.error(key, span, msg, hint.map(str::to_string))
}

/// The definitions, their value spans, and the named states.
struct Table {
    defs: Vec<Definition>,
    spans: Vec<Range<usize>>,
    states: Vec<String>,
}

fn read_table(problem: &Problem) -> Result<Table, InputError> {
    let t = problem.doc.define.as_ref().expect("called with a [define]");
    let (mut defs, mut spans) = (Vec::new(), Vec::new());
    for (k, v) in &t.get_ref().entries {
        let key = format!("define.{}", echo(k.get_ref()));
        let Some(text) = v.get_ref().as_str() else {
            let hint = format!(
                "write the expression as a string: {} = \"M*qddot + c + g\"",
                echo(k.get_ref())
            );
            return Err(err(
                problem,
                &key,
                v.span(),
                "a definition is an expression in a string",
                Some(&hint),
            ));
        };
        defs.push(Definition::new(k.get_ref(), text));
        spans.push(v.span());
    }
    if defs.is_empty() {
        return Err(err(
            problem,
            "define",
            t.span(),
            "[define] holds no definitions",
            Some("add name = \"expression\" lines or remove [define]"),
        ));
    }
    if let Some(shape) = shape(problem) {
        let names = shape.names();
        if let Some(s) = problem.symbols.iter().find(|s| names.contains(&s.name)) {
            let msg = format!(
                "the symbol `{}` has the name of a built-in of [define] (the robot's `{}`)",
                s.name, s.name
            );
            return Err(err(
                problem,
                &format!("symbols.{}", s.name),
                0..0,
                msg,
                Some("rename the symbol (e.g. `mp` for a payload mass)"),
            ));
        }
    }
    let mut states: Vec<String> = Vec::new();
    for (i, s) in problem.doc.state.iter().flatten().enumerate() {
        let name = s.name.get_ref();
        let key = format!("state[{i}].name");
        let ident = name.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
            && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !ident || states.contains(name) {
            let why = if ident {
                "is the name of two states"
            } else {
                "is not a state name (a letter, then letters, digits or `_`)"
            };
            return Err(err(
                problem,
                &key,
                s.name.span(),
                format!("`{}` {why}", echo(name)),
                None,
            ));
        }
        if i >= MAX_STATES {
            return Err(err(
                problem,
                "state",
                s.name.span(),
                format!("more than {MAX_STATES} states"),
                None,
            ));
        }
        states.push(name.clone());
    }
    Ok(Table {
        defs,
        spans,
        states,
    })
}

/// Whether the problem gives a numeric state for the definitions.
fn has_state(problem: &Problem) -> bool {
    problem.doc.state.is_some() || problem.doc.configuration.is_some()
}

/// `[[state]]` only serves `[define]`.
pub fn check_sections(problem: &Problem) -> Result<(), InputError> {
    if problem.doc.state.is_some() && problem.doc.define.is_none() {
        return Err(err(
            problem,
            "state",
            0..0,
            "[[state]] names states for [define], but the file has no [define]",
            Some("add a [define] table or remove [[state]]"),
        ));
    }
    Ok(())
}

/// The `define` report of the problem: numeric at its state(s), exact without one.
pub fn report(problem: &Problem) -> anyhow::Result<Report> {
    check_sections(problem)?;
    if has_state(problem) {
        parametric::numeric(problem, numeric)
    } else {
        exact(problem)
    }
}

/// `solver = "evaluate"`: only the definitions.
pub fn solve(problem: &Problem) -> anyhow::Result<Report> {
    problem.reject_unused(&["robot", "configuration"])?;
    problem.require(&problem.doc.define, "define")?;
    report(problem)
}

/// The exact chain of the `[robot]`, with its end-effector point.
fn chain(problem: &Problem) -> anyhow::Result<Option<Chain>> {
    let Some(r) = &problem.doc.robot else {
        return Ok(None);
    };
    let sym = sym_chain(problem, r)?;
    let declared: BTreeSet<String> = problem.symbols.iter().map(|s| s.name.clone()).collect();
    let sy = Symbols {
        params: Some(declared),
        ..Default::default()
    };
    let conv = |n: &Num, key: &str| -> Result<Expr, InputError> {
        let ast = n
            .ast()
            .map_err(|m| err(problem, key, n.span.clone(), m, None))?;
        to_expr(&ast, &sy).map_err(|e| err(problem, key, n.span.clone(), e.message, None))
    };
    let links = r.links.get_ref();
    let tool = if sym.planar {
        let last = links.last().and_then(|l| l.get_ref().length.as_ref());
        let x = match last {
            Some(n) => conv(n, &format!("robot.links[{}].length", links.len() - 1))?,
            None => Expr::zero(),
        };
        [x, Expr::zero(), Expr::zero()]
    } else {
        match &r.tool {
            Some(t) if t.get_ref().len() == 3 => {
                let v: Vec<Expr> = t
                    .get_ref()
                    .iter()
                    .map(|n| conv(n, "robot.tool"))
                    .collect::<Result<_, _>>()?;
                [v[0].clone(), v[1].clone(), v[2].clone()]
            }
            _ => [Expr::zero(), Expr::zero(), Expr::zero()],
        }
    };
    let c = Chain::new(&sym, tool).map_err(|e| {
        crate::error::unsolvable(
            format!("the robot's model for [define]: {}", e.message),
            Some("use fewer symbols or a smaller robot".into()),
        )
    })?;
    Ok(Some(c))
}

/// The joints of the `[robot]`.
fn shape(problem: &Problem) -> Option<Shape> {
    let r = problem.doc.robot.as_ref()?;
    let links = r.links.get_ref();
    Some(Shape {
        n: links.len(),
        planar: r.kind.get_ref() == "planar",
        revolute: links
            .iter()
            .map(|l| l.get_ref().joint.get_ref() == "R")
            .collect(),
    })
}

fn params(problem: &Problem) -> BTreeSet<String> {
    problem.symbols.iter().map(|s| s.name.clone()).collect()
}

/// The numbers of one state: q, q̇, q̈ (zero when omitted) and t.
fn state_values(
    env: &Env,
    n: usize,
    q: &NumVec,
    qd: Option<&NumVec>,
    qdd: Option<&NumVec>,
    t: Option<&Num>,
    key: &str,
) -> Result<HashMap<Var, f64>, InputError> {
    let mut out: HashMap<Var, f64> = env
        .values
        .iter()
        .map(|(k, v)| (Var::param(k), *v))
        .collect();
    let read = |v: Option<&NumVec>, name: &str| -> Result<Vec<f64>, InputError> {
        match v {
            Some(v) => env.vec(v, &format!("{key}.{name}"), Some(n)),
            None => Ok(vec![0.0; n]),
        }
    };
    let (q, qd, qdd) = (read(Some(q), "q")?, read(qd, "qdot")?, read(qdd, "qddot")?);
    for i in 0..n {
        let j = i as u16 + 1;
        out.insert(Var::q(j), q[i]);
        out.insert(Var::qd(j), qd[i]);
        out.insert(Var::qdd(j), qdd[i]);
    }
    let t = match t {
        Some(t) => env.num(t, &format!("{key}.t"))?,
        None => 0.0,
    };
    out.insert(Var::free("t"), t);
    Ok(out)
}

/// The definitions at the problem's state(s), as numbers (a [`parametric`] solver).
pub fn numeric(env: &Env) -> anyhow::Result<Report> {
    let problem = env.problem;
    let table = read_table(problem)?;
    let model = match &problem.doc.robot {
        Some(r) => Some(crate::problem::robot::build(env, r)?),
        None => None,
    };
    let lazy = shape(problem).map(|s| {
        LazyChain::new(s, move || match chain(problem) {
            Ok(c) => c.ok_or_else(|| "no [robot]".to_string()),
            Err(e) => Err(e.to_string()),
        })
    });
    let n = lazy.as_ref().map_or(0, |c| c.shape.n);
    let fast = |v: &HashMap<Var, f64>| {
        let m = model.as_ref()?;
        let get = |f: fn(u16) -> Var| DVector::from_fn(n, |i, _| v[&f(i as u16 + 1)]);
        Some(Fast {
            model: m,
            q: get(Var::q),
            qd: get(Var::qd),
            qdd: get(Var::qdd),
        })
    };
    let mut robots = Vec::new();
    match &problem.doc.state {
        Some(states) => {
            for (i, s) in states.iter().enumerate() {
                let v = state_values(
                    env,
                    n,
                    &s.q,
                    s.qdot.as_ref(),
                    s.qddot.as_ref(),
                    s.t.as_ref(),
                    &format!("state[{i}]"),
                )?;
                robots.push(Robot::new(
                    lazy.as_ref(),
                    fast(&v),
                    params(problem),
                    v,
                    false,
                ));
            }
        }
        None => {
            let c = problem.doc.configuration.as_ref().expect("a state");
            let v = state_values(
                env,
                n,
                &c.q,
                c.qdot.as_ref(),
                c.qddot.as_ref(),
                None,
                "configuration",
            )?;
            robots.push(Robot::new(
                lazy.as_ref(),
                fast(&v),
                params(problem),
                v,
                false,
            ));
        }
    }
    let out = run(problem, &table, &robots)?;
    let mut s = Section::new("define", "Definitions");
    for o in &out {
        let value = match o.numbers() {
            Some(m) => report::numeric_value(m),
            None => report::value(o),
        };
        s.push(&report::item_key(o), &report::item_key(o), value);
        s.notes.extend(
            o.methods
                .iter()
                .map(|m| format!("{}: {m}", report::item_key(o))),
        );
    }
    s.notes.push("Evaluated numerically at the given state: the robot's built-ins from its numeric model, derivatives and J̇ from its exact model.".into());
    Ok(Report {
        sections: vec![s],
        ..Default::default()
    })
}

/// The definitions without a state: exact where they have an exact form.
fn exact(problem: &Problem) -> anyhow::Result<Report> {
    let table = read_table(problem)?;
    if !table.states.is_empty() {
        unreachable!("[[state]] makes the evaluation numeric");
    }
    let chain = chain(problem)?;
    let env = Env::new(problem, &|_| 1.0)?;
    let values: HashMap<Var, f64> = problem
        .symbols
        .iter()
        .filter(|s| s.value.as_ref().is_some_and(|n| !env.uses_probes(n)))
        .filter_map(|s| env.values.get(&s.name).map(|v| (Var::param(&s.name), *v)))
        .collect();
    let lazy = match (shape(problem), chain) {
        (Some(s), Some(c)) => Some(LazyChain::ready(s, c)),
        _ => None,
    };
    let robot = Robot::new(lazy.as_ref(), None, params(problem), values, true);
    let out = run(problem, &table, &[robot])?;
    let mut s = report::section(&out);
    s.notes.push("Exact where every operation has an exact rule (no state is given: the robot's built-ins are functions of q, q̇, q̈ and the symbols).".into());
    Ok(Report {
        sections: vec![s],
        ..Default::default()
    })
}

fn run(problem: &Problem, table: &Table, robots: &[Robot]) -> Result<Vec<Outcome>, InputError> {
    let fail = |e: DefineError| input_error(problem, table, e);
    let prog = Program::compile(&table.defs, &robots[0], &table.states).map_err(fail)?;
    let models: Vec<&dyn Builtins> = robots.iter().map(|r| r as &dyn Builtins).collect();
    prog.evaluate(&models).map_err(fail)
}

/// A definition's error at its place in the file: the character of the string when
/// the string is written without escapes, else the string's start.
fn input_error(problem: &Problem, table: &Table, e: DefineError) -> InputError {
    let i = table
        .defs
        .iter()
        .position(|d| d.key == e.definition)
        .unwrap_or(0);
    let span = table.spans.get(i).cloned().unwrap_or(0..0);
    let body = span.start + 1;
    let literal = problem.text.get(body..body + e.text.len()) == Some(e.text.as_str());
    let at = if literal {
        body + e.position
    } else {
        span.start
    };
    let state = e
        .state
        .as_ref()
        .map(|s| format!("at state `{s}`: "))
        .unwrap_or_default();
    InputError {
        file: problem.file.clone(),
        key: format!("define.{}", echo(&e.definition)),
        position: (span.end > 0).then(|| line_col(&problem.text, at)),
        message: format!(
            "{state}{} (at character {} of `{}`)",
            e.message,
            e.column(),
            echo(&e.text)
        ),
        hint: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::define::Arg;
    use nalgebra::DMatrix;

    const PLANAR: &str = r#"
solver = "evaluate"
[robot]
type = "planar"
gravity = [0, -9.81]
links = [
  { joint = "R", length = 1.0, mass = 2.0, com = 0.5, inertia = 0.2 },
  { joint = "P", length = 0.3, mass = 1.5, com = [0.1, 0.05], inertia = 0.1, angle = "pi/3" },
  { joint = "R", length = 0.5, mass = 1.0, com = 0.25, inertia = 0.05 },
]
[configuration]
q = [0.3, 0.6, -0.4]
qdot = [0.5, -0.2, 0.1]
[define]
x = "1"
"#;

    const SPATIAL: &str = r#"
solver = "evaluate"
[robot]
type = "dh"
gravity = [0, 0, -9.81]
tool = [0.1, 0, 0.05]
links = [
  { joint = "R", a = 0, alpha = "pi/2", d = 0.4, mass = 3, com = [0, -0.1, 0], inertia = [0.1, 0.2, 0.3] },
  { joint = "R", a = 0.7, alpha = 0, mass = 2, com = [-0.35, 0, 0], inertia = [0.05, 0.1, 0.1] },
  { joint = "P", a = 0, alpha = 0, mass = 1, com = [0, 0, -0.1] },
]
[configuration]
q = [0.4, -0.7, 0.2]
qdot = [0.3, 0.5, -0.2]
[define]
x = "1"
"#;

    /// Every built-in from the numeric model (Newton–Euler, CRBA, kinematics) against
    /// the exact model evaluated at the same state.
    fn numeric_model_matches_exact(text: &str) {
        let problem = crate::problem::parse_str("t.toml", text).unwrap();
        let env = Env::new(&problem, &|_| 1.0).unwrap();
        let model =
            crate::problem::robot::build(&env, problem.doc.robot.as_ref().unwrap()).unwrap();
        let chain = chain(&problem).unwrap().unwrap();
        let s = shape(&problem).unwrap();
        let lazy = LazyChain::ready(s.clone(), chain);
        let c = problem.doc.configuration.as_ref().unwrap();
        let v = state_values(
            &env,
            s.n,
            &c.q,
            c.qdot.as_ref(),
            None,
            None,
            "configuration",
        )
        .unwrap();
        let get = |f: fn(u16) -> Var| DVector::from_fn(s.n, |i, _| v[&f(i as u16 + 1)]);
        let fast = Fast {
            model: &model,
            q: get(Var::q),
            qd: get(Var::qd),
            qdd: get(Var::qdd),
        };
        let with = Robot::new(Some(&lazy), Some(fast), BTreeSet::new(), v.clone(), false);
        let without = Robot::new(Some(&lazy), None, BTreeSet::new(), v, false);
        let arg = |x: &[f64]| Arg {
            numeric: Some(DMatrix::from_column_slice(x.len(), 1, x)),
            exact: None,
        };
        let point = if s.planar {
            vec![0.2, -0.1]
        } else {
            vec![0.1, 0.2, -0.3]
        };
        for name in s.names() {
            let args = if name.ends_with("_point") {
                vec![arg(&[2.0]), arg(&point)]
            } else {
                Vec::new()
            };
            let a = with.numeric(&name, &args, &[], 0).unwrap().value;
            let b = without.numeric(&name, &args, &[], 0).unwrap().value;
            assert_eq!(a.shape(), b.shape(), "{name}");
            let d = (&a - &b).abs().max();
            assert!(d < 1e-12, "{name}: numeric {a} vs exact {b}");
        }
    }

    #[test]
    fn numeric_model_matches_exact_planar() {
        numeric_model_matches_exact(PLANAR);
    }

    #[test]
    fn numeric_model_matches_exact_spatial() {
        numeric_model_matches_exact(SPATIAL);
    }
}
