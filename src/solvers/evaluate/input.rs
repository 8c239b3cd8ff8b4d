//! The input pass of `[define]`: the definitions and named states, checked; the robot's
//! exact chain and numeric state; a definition's error at its place in the file.

use std::collections::{BTreeSet, HashMap};

use std::ops::Range;

use crate::define::error::echo;
use crate::define::robot::{Chain, ChainShape};
use crate::define::{DefineError, Definition};
use crate::error::InputError;
use crate::problem::robot::exact::sym_chain;
use crate::problem::{line_col, Env, Num, NumVec, Problem};
use crate::symbolic::{to_expr, Expr, Symbols, Var};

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
pub(super) struct DefineInput {
    pub defs: Vec<Definition>,
    pub spans: Vec<Range<usize>>,
    pub states: Vec<String>,
}

pub(super) fn read_table(problem: &Problem) -> Result<DefineInput, InputError> {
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
    check_symbols(problem)?;
    let states = read_states(problem)?;
    Ok(DefineInput {
        defs,
        spans,
        states,
    })
}

/// A declared symbol named like a built-in would be read as the built-in: refused.
fn check_symbols(problem: &Problem) -> Result<(), InputError> {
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
    joint_named_symbols(problem)
}

/// A declared symbol named like a joint variable (`q1`, `qd2`, `qdot2`) is read as the
/// joint's variable by [define], never as the symbol: refused on its key.
fn joint_named_symbols(problem: &Problem) -> Result<(), InputError> {
    let has_robot = problem.doc.robot.is_some();
    let joint_like = |n: &str| {
        let d = ["qddot", "qdot", "qdd", "qd", "q"]
            .iter()
            .find_map(|p| n.strip_prefix(p))
            .unwrap_or("");
        !d.is_empty() && !d.starts_with('0') && d.bytes().all(|b| b.is_ascii_digit())
    };
    let bad = problem.symbols.iter().find(|s| {
        joint_like(&s.name)
            && (!has_robot || crate::define::program::component(&s.name, usize::MAX).is_some())
    });
    let Some(s) = bad else {
        return Ok(());
    };
    let (msg, hint) = if has_robot {
        (
            format!("the symbol `{}` has the name of a joint variable of the robot", s.name),
            "rename the symbol: q1…, qd1…, qdd1… are the joints' position, velocity and acceleration",
        )
    } else {
        (
            format!("the symbol `{}` is named like a joint variable and this file has no robot", s.name),
            "rename the symbol (e.g. `theta1`), or add a [robot] section whose joints give q1…, qd1…, qdd1…",
        )
    };
    Err(err(
        problem,
        &format!("symbols.{}", s.name),
        0..0,
        msg,
        Some(hint),
    ))
}

/// The names of the `[[state]]` entries, checked.
fn read_states(problem: &Problem) -> Result<Vec<String>, InputError> {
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
    Ok(states)
}

/// Whether the problem gives a numeric state for the definitions.
pub fn has_state(problem: &Problem) -> bool {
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

/// `solver = "evaluate"`: a [define] table and no section but [robot] and
/// [configuration].
pub fn check_solver(problem: &Problem) -> Result<(), InputError> {
    problem.reject_unused(&["robot", "configuration"])?;
    problem.require(&problem.doc.define, "define")?;
    Ok(())
}

/// The exact chain of the `[robot]`, with its end-effector point.
pub fn chain(problem: &Problem) -> anyhow::Result<Option<Chain>> {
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
pub fn shape(problem: &Problem) -> Option<ChainShape> {
    let r = problem.doc.robot.as_ref()?;
    let links = r.links.get_ref();
    Some(ChainShape {
        n: links.len(),
        planar: r.kind.get_ref() == "planar",
        revolute: links
            .iter()
            .map(|l| l.get_ref().joint.get_ref() == "R")
            .collect(),
    })
}

pub(super) fn params(problem: &Problem) -> BTreeSet<String> {
    problem.symbols.iter().map(|s| s.name.clone()).collect()
}

/// The numbers of one state: q, q̇, q̈ (zero when omitted) and t.
pub fn state_values(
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

/// A definition's error at its place in the file: the character of the string when
/// the string is written without escapes, else the string's start.
pub(super) fn input_error(problem: &Problem, table: &DefineInput, e: DefineError) -> InputError {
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
