//! The input pass of `solver = "dynamic_model"`: the `[robot]` read into the exact chain
//! (in the coordinates asked for), or a given inertia matrix M(q); the options of
//! `[dynamic_model]` (friction, known symbols, limits, factorizations to test), each
//! checked once, here, with the key, the span and what to write instead.
//!
//! Every input error of the solver is built in this file; computation starts only after
//! the whole section has been read (a file with two faults reports the first one of this
//! order: the sections, the symbols, the chain, coordinates, friction, known symbols,
//! limits, factorizations, symbol values).

#![allow(clippy::needless_range_loop)] // index loops over the entries of M

use super::{equilibria, MAX_JOINTS};
use crate::algorithms::parametrization;
use crate::error::InputError;
use crate::model::exact::{self, SymChain};
use crate::model::JointKind;
use crate::problem::robot::exact::{sym_chain, Conv};
use crate::problem::robot::RobotSection;
use crate::problem::{Bound, DynamicModelSection, Env, Num, NumMat, Problem};
use crate::symbolic::sign::Assumptions;
use crate::symbolic::{to_expr, Expr, Symbols, Var};
use std::collections::{BTreeSet, HashMap};
use toml::Spanned;

/// What to print besides the model.
#[derive(Clone, Copy, Debug)]
pub struct ModelOptions {
    /// The Christoffel matrices C_i(q).
    pub christoffel: bool,
    /// The linear parametrizations M q̈ = Y_M a_M, g = Y_g a_g, τ = Y a.
    pub parametrization: bool,
    /// The open-loop equilibria g(q) = 0 (robots only).
    pub equilibria: bool,
    /// The work allowance of the three parametrizations (`parametrization_budget`).
    pub parametrization_budget: u64,
    /// The work allowance of the elimination of g(q) = 0 (`equilibria_budget`).
    pub equilibria_budget: u64,
}

/// A named factorization S(q, q̇) to test.
pub type Factorization = (String, Vec<Vec<Expr>>);

/// The solver's input: a robot, or a given inertia matrix.
pub enum ModelInput {
    Robot(RobotInput),
    Given(GivenInput),
}

/// A `[robot]` and its options.
pub struct RobotInput {
    /// The exact chain, switched to absolute coordinates when asked.
    pub chain: SymChain,
    /// Absolute link angles (planar chains).
    pub absolute: bool,
    /// Whether each joint is revolute.
    pub revolute: Vec<bool>,
    /// F_v q̇, one entry per joint [N·m | N].
    pub friction: Option<Vec<Expr>>,
    /// The symbols known in the parametrization (in Y).
    pub known: BTreeSet<String>,
    /// Limits of the prismatic joint variables for the equilibria [m].
    pub limits: Vec<Option<(f64, f64)>>,
    pub factorizations: Option<Vec<Factorization>>,
    /// The exact values of the symbols that have one (read when the equilibria are
    /// asked for).
    pub values: HashMap<Var, Expr>,
    pub options: ModelOptions,
}

/// A given M(q) and its options.
pub struct GivenInput {
    /// M(q), square and symmetric.
    pub m: Vec<Vec<Expr>>,
    pub friction: Option<Vec<Expr>>,
    /// The symbols declared positive (for the definiteness test).
    pub positive: Assumptions,
    pub known: BTreeSet<String>,
    pub factorizations: Option<Vec<Factorization>>,
    pub options: ModelOptions,
}

/// Reads and checks the whole problem.
pub fn read(problem: &Problem) -> anyhow::Result<ModelInput> {
    problem.reject_unused(&["robot", "dynamic_model"])?;
    let opts = problem.doc.dynamic_model.as_ref();
    let options = ModelOptions {
        christoffel: opts.and_then(|o| o.christoffel).unwrap_or(true),
        parametrization: opts.and_then(|o| o.parametrization).unwrap_or(true),
        equilibria: opts.and_then(|o| o.equilibria).unwrap_or(true),
        parametrization_budget: read_budget(
            problem,
            "parametrization_budget",
            opts.and_then(|o| o.parametrization_budget.as_ref()),
            parametrization::BUDGET,
        )?,
        equilibria_budget: read_budget(
            problem,
            "equilibria_budget",
            opts.and_then(|o| o.equilibria_budget.as_ref()),
            equilibria::BUDGET,
        )?,
    };
    if let Some(m) = opts.and_then(|o| o.inertia.as_ref()) {
        if problem.doc.robot.is_some() {
            return Err(problem
                .error(
                    "dynamic_model.inertia",
                    m.span(),
                    "a given inertia matrix and a [robot] exclude each other",
                    Some(
                        "remove `inertia` to derive M(q) from the robot, or remove [robot]".into(),
                    ),
                )
                .into());
        }
        return Ok(ModelInput::Given(given(problem, opts, m, options)?));
    }
    Ok(ModelInput::Robot(robot(problem, opts, options)?))
}

/// The robot, its symbols and its options.
fn robot(
    problem: &Problem,
    opts: Option<&DynamicModelSection>,
    options: ModelOptions,
) -> anyhow::Result<RobotInput> {
    let r = problem.require(&problem.doc.robot, "robot")?;
    no_joint_names(problem)?;
    let n = r.links.get_ref().len();
    if n > MAX_JOINTS {
        return Err(problem
            .error(
                "robot.links",
                r.links.span(),
                format!("the symbolic model takes up to {MAX_JOINTS} joints, this robot has {n}"),
                Some("split the chain or use a numeric solver".into()),
            )
            .into());
    }
    let mut chain = sym_chain(problem, r)?;
    let absolute = read_coordinates(problem, opts, chain.planar)?;
    if absolute {
        exact::use_absolute_coordinates(&mut chain);
    }
    let friction = read_friction(problem, opts, n)?;
    let revolute: Vec<bool> = chain
        .joints
        .iter()
        .map(|j| j.kind == JointKind::Revolute)
        .collect();
    let known = match opts.and_then(|o| o.known.as_ref()) {
        Some(k) => read_known(problem, k.get_ref(), true)?,
        None => geometric_symbols(r),
    };
    let limits = read_limits(problem, opts, &revolute)?;
    let factorizations = read_factorizations(problem, opts, n)?;
    let values = if options.equilibria {
        symbol_values(problem)?
    } else {
        HashMap::new()
    };
    Ok(RobotInput {
        chain,
        absolute,
        revolute,
        friction,
        known,
        limits,
        factorizations,
        values,
        options,
    })
}

/// A declared symbol may not be named like a joint variable.
fn no_joint_names(problem: &Problem) -> Result<(), InputError> {
    for s in &problem.symbols {
        let as_joint = Symbols::default().var(&s.name).map(|v| v.is_joint());
        if as_joint == Ok(true) {
            return Err(problem.error(
                &format!("symbols.{}", s.name),
                0..0,
                format!("`{}` is the name of a joint variable", s.name),
                Some("q1.., qd1.., qdd1.. are the joint positions, velocities and accelerations; rename the symbol".into()),
            ));
        }
    }
    Ok(())
}

/// A given M(q) and the options that apply to it.
fn given(
    problem: &Problem,
    opts: Option<&DynamicModelSection>,
    m: &NumMat,
    options: ModelOptions,
) -> anyhow::Result<GivenInput> {
    // Keys that need a robot.
    for (key, set) in [
        ("coordinates", opts.is_some_and(|o| o.coordinates.is_some())),
        ("limits", opts.is_some_and(|o| o.limits.is_some())),
        (
            "equilibria",
            opts.is_some_and(|o| o.equilibria == Some(true)),
        ),
        (
            "equilibria_budget",
            opts.is_some_and(|o| o.equilibria_budget.is_some()),
        ),
    ] {
        if set {
            return Err(problem
                .error(
                    &format!("dynamic_model.{key}"),
                    m.span(),
                    format!("`{key}` needs a [robot]: a given M(q) has no kinematics or gravity"),
                    Some(format!("remove `{key}`")),
                )
                .into());
        }
    }
    let mm = read_inertia(problem, m)?;
    let n = mm.len();
    let friction = read_friction(problem, opts, n)?;
    let positive = Assumptions::new(
        problem
            .symbols
            .iter()
            .filter(|s| s.positive)
            .map(|s| Var::param(&s.name)),
    );
    let factorizations = read_factorizations(problem, opts, n)?;
    let known = match opts.and_then(|o| o.known.as_ref()) {
        Some(k) if options.parametrization => read_known(problem, k.get_ref(), false)?,
        _ => BTreeSet::new(),
    };
    Ok(GivenInput {
        m: mm,
        friction,
        positive,
        known,
        factorizations,
        options,
    })
}

/// A work allowance (`parametrization_budget`, `equilibria_budget`): a positive
/// integer, `default` when absent.
fn read_budget(
    problem: &Problem,
    key: &str,
    value: Option<&Spanned<i64>>,
    default: u64,
) -> Result<u64, InputError> {
    let Some(v) = value else {
        return Ok(default);
    };
    u64::try_from(*v.get_ref())
        .ok()
        .filter(|&b| b > 0)
        .ok_or_else(|| {
            problem.error(
                &format!("dynamic_model.{key}"),
                v.span(),
                format!("the budget must be a positive integer, got {}", v.get_ref()),
                Some(format!(
                    "write a number of work units such as `{key} = {default}` (the default), \
                     or remove the key"
                )),
            )
        })
}

/// `known`: declared symbols only (`list_them`: the hint lists the declared ones).
fn read_known(
    problem: &Problem,
    names: &[Spanned<String>],
    list_them: bool,
) -> Result<BTreeSet<String>, InputError> {
    let declared: BTreeSet<String> = problem.symbols.iter().map(|s| s.name.clone()).collect();
    let mut out = BTreeSet::new();
    for name in names {
        if !declared.contains(name.get_ref()) {
            let hint = if list_them {
                format!(
                    "list symbols of [symbols] ({})",
                    declared.iter().cloned().collect::<Vec<_>>().join(", ")
                )
            } else {
                "list symbols of [symbols]".to_string()
            };
            return Err(problem.error(
                "dynamic_model.known",
                name.span(),
                format!("`{}` is not a declared symbol", name.get_ref()),
                Some(hint),
            ));
        }
        out.insert(name.get_ref().clone());
    }
    Ok(out)
}

/// Symbols of the geometric keys and gravity: the default known symbols.
fn geometric_symbols(r: &RobotSection) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut add = |n: &Option<Num>| {
        if let Some(ast) = n.as_ref().and_then(|n| n.ast().ok()) {
            out.extend(ast.symbols());
        }
    };
    for l in r.links.get_ref() {
        let l = l.get_ref();
        add(&l.length);
        add(&l.a);
        add(&l.d);
    }
    for n in r.gravity.get_ref() {
        add(&Some(n.clone()));
    }
    out
}

/// Exact values of the symbols that have one (values may use other symbols).
fn symbol_values(problem: &Problem) -> Result<HashMap<Var, Expr>, InputError> {
    let sy = declared_symbols(problem);
    let mut raw: HashMap<Var, Expr> = HashMap::new();
    for s in &problem.symbols {
        if let Some(n) = &s.value {
            let key = format!("symbols.{}.value", s.name);
            let ast = n
                .ast()
                .map_err(|m| problem.error(&key, n.span.clone(), m, None))?;
            let e = to_expr(&ast, &sy).map_err(|m| {
                problem.error(
                    &key,
                    n.span.clone(),
                    format!("no exact value: {m}"),
                    Some("give the value as a number or an expression of numbers".into()),
                )
            })?;
            raw.insert(Var::param(&s.name), e);
        }
    }
    // Resolve values that use other symbols (Env::new already rejected cycles).
    let mut out = raw.clone();
    for _ in 0..raw.len() {
        let snapshot = out.clone();
        for e in out.values_mut() {
            for v in e.vars() {
                if let Some(by) = snapshot.get(&v) {
                    *e = e.subst(v, by).expect("parameters are polynomial");
                }
            }
        }
    }
    Ok(out)
}

/// The declared symbols as parameters; other names are errors.
fn declared_symbols(problem: &Problem) -> Symbols {
    let declared: BTreeSet<String> = problem.symbols.iter().map(|s| s.name.clone()).collect();
    Symbols {
        params: Some(declared),
        ..Default::default()
    }
}

/// `coordinates`: true for absolute link angles (planar chains only).
fn read_coordinates(
    problem: &Problem,
    opts: Option<&DynamicModelSection>,
    planar: bool,
) -> Result<bool, InputError> {
    let Some(c) = opts.and_then(|o| o.coordinates.as_ref()) else {
        return Ok(false);
    };
    match c.get_ref().as_str() {
        "relative" => Ok(false),
        "absolute" if planar => Ok(true),
        "absolute" => Err(problem.error(
            "dynamic_model.coordinates",
            c.span(),
            "absolute link angles are defined for planar chains only",
            Some("use type = \"planar\" in [robot], or coordinates = \"relative\"".into()),
        )),
        other => Err(problem.error(
            "dynamic_model.coordinates",
            c.span(),
            format!("unknown coordinates `{other}`"),
            Some("use \"relative\" (joint angles) or \"absolute\" (link angles from x0)".into()),
        )),
    }
}

/// `friction`: F_v q̇ as exact expressions, one coefficient per joint.
fn read_friction(
    problem: &Problem,
    opts: Option<&DynamicModelSection>,
    n: usize,
) -> Result<Option<Vec<Expr>>, InputError> {
    let Some(f) = opts.and_then(|o| o.friction.as_ref()) else {
        return Ok(None);
    };
    let env = Env::new(problem, &|_| 1.0)?;
    env.vec(f, "dynamic_model.friction", Some(n))?;
    for (i, v) in f.get_ref().iter().enumerate() {
        // Decided under the declared signs for symbols, never at a probe number.
        let key = format!("dynamic_model.friction[{i}]");
        env.bounded(
            v,
            &key,
            "a viscous friction coefficient",
            Bound::NonNegative,
        )?;
    }
    let coeffs = Conv::new(problem).vec(f.get_ref(), "dynamic_model.friction")?;
    Ok(Some(
        coeffs
            .iter()
            .enumerate()
            .map(|(i, c)| c * &Expr::var(Var::qd(i as u16 + 1)))
            .collect(),
    ))
}

/// `limits`: [lower, upper] of prismatic joint variables.
fn read_limits(
    problem: &Problem,
    opts: Option<&DynamicModelSection>,
    revolute: &[bool],
) -> Result<Vec<Option<(f64, f64)>>, InputError> {
    let mut out = vec![None; revolute.len()];
    let Some(l) = opts.and_then(|o| o.limits.as_ref()) else {
        return Ok(out);
    };
    let env = Env::new(problem, &|_| 1.0)?;
    for (name, v) in l.get_ref() {
        let key = format!("dynamic_model.limits.{name}");
        let j = Symbols::default()
            .var(name)
            .ok()
            .and_then(|v| v.joint_q())
            .map(|j| j as usize)
            .filter(|&j| j >= 1 && j <= revolute.len());
        let Some(j) = j else {
            return Err(problem.error(
                &key,
                l.span(),
                format!("`{name}` is not a joint variable of this robot"),
                Some(format!("use q1..q{}", revolute.len())),
            ));
        };
        if revolute[j - 1] {
            return Err(problem.error(
                &key,
                v.span(),
                format!("joint {j} is revolute: angles are reported in (−π, π]"),
                Some("give limits for prismatic joints only".into()),
            ));
        }
        let x = env.vec(v, &key, Some(2))?;
        if x[0] > x[1] {
            return Err(problem.error(
                &key,
                v.span(),
                format!("lower limit {} above upper limit {}", x[0], x[1]),
                Some("write [lower, upper]".into()),
            ));
        }
        out[j - 1] = Some((x[0], x[1]));
    }
    Ok(out)
}

/// `factorizations`: the named S(q, q̇) to test, n × n in q and q̇.
fn read_factorizations(
    problem: &Problem,
    opts: Option<&DynamicModelSection>,
    n: usize,
) -> Result<Option<Vec<Factorization>>, InputError> {
    let Some(f) = opts.and_then(|o| o.factorizations.as_ref()) else {
        return Ok(None);
    };
    let mut out = Vec::new();
    for (name, m) in f.get_ref() {
        let key = format!("dynamic_model.factorizations.{name}");
        let valid_name =
            !name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !valid_name {
            return Err(problem.error(
                &key,
                f.span(),
                format!("`{name}` is not a usable name"),
                Some("use letters, digits and _ (e.g. S1)".into()),
            ));
        }
        let sm = read_matrix(problem, m, &key, Some(n), Allowed::Velocities)?;
        out.push((name.clone(), sm));
    }
    Ok(Some(out))
}

/// What a matrix of the section may contain.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Allowed {
    /// Positions q1..qn only (an inertia matrix).
    Positions,
    /// Positions and velocities qd1..qdn (a factorization S(q, q̇)).
    Velocities,
}

fn read_entry(
    problem: &Problem,
    sy: &Symbols,
    x: &Num,
    key: &str,
    n: usize,
    allowed: Allowed,
) -> Result<Expr, InputError> {
    let ast = x
        .ast()
        .map_err(|m| problem.error(key, x.span.clone(), m, None))?;
    let e = to_expr(&ast, sy).map_err(|m| {
        problem.error(
            key,
            x.span.clone(),
            format!("`{x}` has no exact symbolic form: {m}"),
            Some(
                "write it with + - * / ^ of the symbols, q1..qn, and cos/sin of joint angles"
                    .into(),
            ),
        )
    })?;
    for v in e.vars() {
        let bad = if let Some(j) = v.joint_q() {
            j as usize > n
        } else if let Some(j) = v.joint_qd() {
            allowed == Allowed::Positions || j as usize > n
        } else {
            v.is_joint()
        };
        if bad {
            let what = match allowed {
                Allowed::Positions => format!("q1..q{n}"),
                Allowed::Velocities => format!("q1..q{n} and qd1..qd{n}"),
            };
            return Err(problem.error(
                key,
                x.span.clone(),
                format!("`{x}` uses `{}`", v.name()),
                Some(format!("this {n}×{n} matrix may use {what} only")),
            ));
        }
    }
    Ok(e)
}

/// Reads an n × n matrix of expressions (n = its row count unless given).
fn read_matrix(
    problem: &Problem,
    m: &NumMat,
    key: &str,
    n: Option<usize>,
    allowed: Allowed,
) -> Result<Vec<Vec<Expr>>, InputError> {
    let rows = m.get_ref();
    let n = n.unwrap_or(rows.len());
    if n == 0 || n > MAX_JOINTS {
        return Err(problem.error(
            key,
            m.span(),
            format!("a {}×{} matrix", rows.len(), rows.len()),
            Some(format!("give 1 to {} rows", MAX_JOINTS)),
        ));
    }
    let sy = declared_symbols(problem);
    let mut out = Vec::with_capacity(n);
    if rows.len() != n {
        return Err(problem.error(
            key,
            m.span(),
            format!("has {} rows, expected {n}", rows.len()),
            Some(format!("give an {n}×{n} matrix, one list per row")),
        ));
    }
    for (i, row) in rows.iter().enumerate() {
        if row.len() != n {
            return Err(problem.error(
                key,
                m.span(),
                format!("row {} has {} entries, expected {n}", i + 1, row.len()),
                Some(format!("give an {n}×{n} matrix, one list per row")),
            ));
        }
        let mut r = Vec::with_capacity(n);
        for (j, x) in row.iter().enumerate() {
            r.push(read_entry(
                problem,
                &sy,
                x,
                &format!("{key}[{i}][{j}]"),
                n,
                allowed,
            )?);
        }
        out.push(r);
    }
    Ok(out)
}

/// The given M(q), checked square and symmetric.
fn read_inertia(problem: &Problem, m: &NumMat) -> Result<Vec<Vec<Expr>>, InputError> {
    let key = "dynamic_model.inertia";
    let out = read_matrix(problem, m, key, None, Allowed::Positions)?;
    let n = out.len();
    for i in 0..n {
        for j in i + 1..n {
            if !(&out[i][j] - &out[j][i]).is_zero() {
                return Err(problem.error(
                    key,
                    m.span(),
                    format!("M is not symmetric: M[{i}][{j}] ≠ M[{j}][{i}]"),
                    Some(
                        "an inertia matrix is symmetric; give equal entries across the diagonal"
                            .into(),
                    ),
                ));
            }
        }
    }
    Ok(out)
}
