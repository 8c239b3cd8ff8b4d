//! `solver = "evaluate"` and the `[define]` table of every solver: the definitions
//! evaluated at the problem's state(s) by the language of [`crate::define`], into the
//! report section `define`.
//!
//! - With a state (`[configuration]` or `[[state]]`), every symbol has a number (its
//!   value, or a probe value of the parametric driver, which then factors each result
//!   as m^a l^b × numbers) and every definition is reported as numbers at the state.
//! - Without a state, the robot's built-ins are exact (functions of q, q̇, q̈ and the
//!   symbols) and each definition is reported exactly where it has an exact form.
//!
//! The exact chain comes from [`crate::problem::robot::exact`], like the dynamic
//! model's.

pub mod input;
pub mod report;

use std::cell::RefCell;
use std::collections::HashMap;
use std::rc::Rc;

use nalgebra::DVector;

use crate::define::robot::{Chain, Fast, LazyChain, Robot};
use crate::define::{Builtins, DefineError, Evaluation, Program};
use crate::error::InputError;
use crate::problem::{Env, Problem};
use crate::report::{Report, Section};
use crate::symbolic::Var;
use input::{chain, input_error, params, read_table, shape, state_values, DefineInput};
pub use input::{check_sections, check_solver, has_state};

/// The definitions at the problem's state(s), as numbers (run by the parametric driver).
pub fn numeric(env: &Env) -> anyhow::Result<Report> {
    let problem = env.problem;
    let table = read_table(problem)?;
    let model = match &problem.doc.robot {
        Some(r) => Some(crate::problem::robot::build(env, r)?),
        None => None,
    };
    let lazy = shape(problem).map(|s| LazyChain::shared(s, move || shared_chain(problem)));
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
    let states = state_numbers(env, n)?;
    let robots: Vec<Robot> = states
        .into_iter()
        .map(|v| Robot::new(lazy.as_ref(), fast(&v), params(problem), v, false))
        .collect();
    let out = run(problem, &table, &robots)?;
    let s = numeric_section(&out);
    Ok(Report {
        sections: vec![s],
        ..Default::default()
    })
}

thread_local! {
    /// The exact chain of the last file evaluated numerically on this thread, with the
    /// file's name and text it was derived from: the parametric driver runs [`numeric`]
    /// at many points of the symbols, and the chain (its Lagrangian model derived on
    /// first use, inside it) depends on the file alone, so it is derived once per file.
    static LAST_CHAIN: RefCell<Option<(String, String, ChainResult)>> = const { RefCell::new(None) };
}

type ChainResult = Result<Rc<Chain>, String>;

/// The exact chain of `problem` ([`chain`]), derived once per file and thread.
fn shared_chain(problem: &Problem) -> ChainResult {
    LAST_CHAIN.with(|last| {
        if let Some((file, text, r)) = &*last.borrow() {
            if *file == problem.file && *text == problem.text {
                return r.clone();
            }
        }
        let r = match chain(problem) {
            Ok(c) => c.map(Rc::new).ok_or_else(|| "no [robot]".to_string()),
            Err(e) => Err(e.to_string()),
        };
        let key = (problem.file.clone(), problem.text.clone());
        *last.borrow_mut() = Some((key.0, key.1, r.clone()));
        r
    })
}

/// The numbers of every state: the `[[state]]` entries, else `[configuration]`.
fn state_numbers(env: &Env, n: usize) -> Result<Vec<HashMap<Var, f64>>, InputError> {
    let problem = env.problem;
    match &problem.doc.state {
        Some(states) => states
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let key = format!("state[{i}]");
                let (qd, qdd) = (s.qdot.as_ref(), s.qddot.as_ref());
                state_values(env, n, &s.q, qd, qdd, s.t.as_ref(), &key)
            })
            .collect(),
        None => {
            let c = problem.doc.configuration.as_ref().expect("a state");
            let (qd, qdd) = (c.qdot.as_ref(), c.qddot.as_ref());
            Ok(vec![state_values(
                env,
                n,
                &c.q,
                qd,
                qdd,
                None,
                "configuration",
            )?])
        }
    }
}

/// The `define` section of numeric outcomes: numbers, and the methods of the bounds.
fn numeric_section(out: &[Evaluation]) -> Section {
    let mut s = Section::new("define", "Definitions");
    for o in out {
        let value = match o.numbers() {
            Some(m) => report::numbers(o, m),
            None => report::value(o),
        };
        let key = report::item_key(o);
        s.push(&key, &key, value);
        s.notes
            .extend(o.methods.iter().map(|m| format!("{key}: {m}")));
    }
    s.notes.push("Evaluated numerically at the given state: the robot's built-ins from its numeric model, derivatives and J̇ from its exact model.".into());
    s
}

/// The definitions without a state: exact where they have an exact form.
pub fn exact(problem: &Problem) -> anyhow::Result<Report> {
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

fn run(
    problem: &Problem,
    table: &DefineInput,
    robots: &[Robot],
) -> Result<Vec<Evaluation>, InputError> {
    let fail = |e: DefineError| input_error(problem, table, e);
    let prog = Program::compile(&table.defs, &robots[0], &table.states).map_err(fail)?;
    let models: Vec<&dyn Builtins> = robots.iter().map(|r| r as &dyn Builtins).collect();
    prog.evaluate(&models).map_err(fail)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn problem(text: &str) -> Problem {
        crate::problem::parse_str("chain.toml", text).expect("a problem")
    }

    const TWO_R: &str = r#"
title = "2R"
solver = "evaluate"
[symbols]
l1 = { description = "length" }
[robot]
type = "planar"
gravity = [0, -9.81]
links = [{ joint = "R", length = "l1", mass = 1 }, { joint = "R", length = 1, mass = 1 }]
[configuration]
q = [0.1, 0.2]
[define]
J2 = "J"
"#;

    #[test]
    fn the_chain_is_derived_once_per_file_and_thread() {
        let a = problem(TWO_R);
        let first = shared_chain(&a).expect("a chain");
        let again = shared_chain(&problem(TWO_R)).expect("a chain");
        assert!(
            Rc::ptr_eq(&first, &again),
            "same file, same text: one chain"
        );
        let other = problem(&TWO_R.replace("length = 1,", "length = 2,"));
        let changed = shared_chain(&other).expect("a chain");
        assert!(!Rc::ptr_eq(&first, &changed), "another text: derived again");
        assert!(Rc::ptr_eq(&changed, &shared_chain(&other).unwrap()));
    }
}
