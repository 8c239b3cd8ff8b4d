//! The Slotine–Li regressor of a written law: `Y(q, q̇, q̇_r, q̈_r) a = M(q) q̈_r +
//! S(q, q̇) q̇_r + g(q)` for the simulated robot, built once before the run.
//!
//! The exact chain of `[robot]` (its kinematics and gravity exactly as written) gets a
//! symbol for every standard dynamic parameter of each link (mass m_i, first moment
//! h_i = m_i c_i, inertia about the body-frame origin I_O,i: four per planar link, ten
//! per spatial one); the Lagrangian model over that chain is linear in them, and the
//! minimal linear parametrization of `algorithms::parametrization` (the control
//! solver's) splits M q̈_r + S q̇_r + g into Y a. Y is compiled for f64 evaluation per
//! step ([`StepRegressor`]); a is evaluated at the controller's model (its masses,
//! centres of mass and inertias after `mass_scale`).

use std::collections::BTreeMap;

use crate::algorithms::{lagrange, parametrization};
use crate::define::step_model::StepRegressor;
use crate::model::exact::{SymBody, SymChain, M3, V3};
use crate::model::RobotModel;
use crate::symbolic::{compile, compile_set, Budget, Expr, Var};

/// The work allowance of the model and the parametrization (a 3R arm uses about 1 %).
const BUDGET: u64 = 2_000_000;

/// A regressor with its coefficients in the standard parameters (for the report).
pub struct Built {
    pub step: StepRegressor,
    /// a_k as polynomials in the standard parameters (`m1`, `h1x`, `I1zz`, …).
    pub coefficients: Vec<Expr>,
}

/// Body i (1-based) of the chain with a symbol for each standard parameter that is
/// not identically zero in `[robot]` (a centre of mass on the link's axis keeps
/// h_y = 0, as the course's parametrizations assume), pushed to `params` with its
/// number at `b` (the controller model's body): m, h = m c, I_O = I_c + m (|c|² 1 − c cᵀ).
fn symbolic_body(
    i: usize,
    exact: &SymBody,
    b: &crate::model::Body,
    planar: bool,
    params: &mut Vec<(Var, f64)>,
) -> SymBody {
    let mut var = |name: String, given: &Expr, x: f64| {
        if given.is_zero() {
            return Expr::zero();
        }
        let v = Var::param(&name);
        params.push((v, x));
        Expr::var(v)
    };
    let (m, c) = (b.mass, b.com);
    let io = b.inertia + (nalgebra::Matrix3::identity() * c.norm_squared() - c * c.transpose()) * m;
    let mass = var(format!("m{i}"), &exact.mass, m);
    let axes = ["x", "y", "z"];
    let first: V3 = std::array::from_fn(|k| {
        if planar && k == 2 {
            Expr::zero()
        } else {
            var(format!("h{i}{}", axes[k]), &exact.first[k], m * c[k])
        }
    });
    let mut inertia_o: M3 = Default::default();
    for a in 0..3 {
        for k in a..3 {
            if planar && (a, k) != (2, 2) {
                continue;
            }
            let e = var(
                format!("I{i}{}{}", axes[a], axes[k]),
                &exact.inertia_o[a][k],
                io[(a, k)],
            );
            inertia_o[k][a] = e.clone();
            inertia_o[a][k] = e;
        }
    }
    SymBody {
        com: first.clone(),
        com_den: mass.clone(),
        mass,
        first,
        inertia_o,
    }
}

/// The regressor of `chain` (the exact `[robot]`) with a at `model`; `values` are the
/// numbers of the file's symbols (kinematic symbols stay known symbols of Y).
pub fn build(
    chain: &SymChain,
    model: &RobotModel,
    values: &BTreeMap<String, f64>,
) -> Result<Built, String> {
    let n = chain.joints.len();
    let mut sym = chain.clone();
    let mut standard = Vec::new();
    for (i, b) in sym.bodies.iter_mut().enumerate() {
        *b = symbolic_body(i + 1, b, &model.bodies[i], chain.planar, &mut standard);
    }
    let dynamic: Vec<Var> = standard.iter().map(|s| s.0).collect();
    let known: Vec<Var> = values
        .keys()
        .map(|k| Var::param(k))
        .filter(|v| !dynamic.contains(v))
        .collect();
    let budget = Budget::new("the regressor Y of the written law", BUDGET);
    let m = lagrange::lagrange(&sym, &budget).map_err(|e| e.message)?;
    let (v, w) = (signals("dq_r", n), signals("ddq_r", n));
    let f: Vec<Expr> = (0..n)
        .map(|i| {
            (0..n).fold(m.g[i].clone(), |acc, j| {
                acc + &m.m[i][j] * &w[j] + &m.s[i][j] * &v[j]
            })
        })
        .collect();
    let p = parametrization::parametrize_with_known(&f, &known, &budget).map_err(|e| e.message)?;
    if p.rest.iter().any(|r| !r.is_zero()) || !p.verified {
        return Err("M q̈_r + S q̇_r + g is not linear in the dynamic parameters".into());
    }
    let mut inputs: Vec<Var> = Vec::new();
    for kind in [Var::q as fn(u16) -> Var, Var::qd] {
        inputs.extend((1..=n as u16).map(kind));
    }
    inputs.extend(
        v.iter()
            .chain(&w)
            .map(|e| e.vars().into_iter().next().expect("a signal")),
    );
    inputs.extend(&known);
    let entries: Vec<Expr> = p.y.iter().flatten().cloned().collect();
    let y = compile_set(&entries, &inputs).map_err(|e| e.message)?;
    let known_values: Vec<f64> = known.iter().map(|k| values[&k.name()]).collect();
    let mut x: Vec<f64> = standard.iter().map(|s| s.1).collect();
    x.extend_from_slice(&known_values);
    let vars: Vec<Var> = dynamic.iter().chain(&known).copied().collect();
    let a = p
        .coefficients
        .iter()
        .map(|a| compile(a, &vars).map(|c| c.eval(&x)).map_err(|e| e.message))
        .collect::<Result<Vec<f64>, String>>()?;
    Ok(Built {
        step: StepRegressor::new(n, p.coefficients.len(), y, known_values, a),
        coefficients: p.coefficients,
    })
}

/// The free variables `name1` … `namen`.
fn signals(name: &str, n: usize) -> Vec<Expr> {
    (1..=n)
        .map(|i| Expr::var(Var::free(&format!("{name}{i}"))))
        .collect()
}
