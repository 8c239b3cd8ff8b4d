//! The exact model and its closed loop: the plant M q̈ + D q̇ + K q = f + B u, its
//! sensors y = C q + C_v q̇, the control laws, and the closed loop
//!
//!   M̄ q̈ + D̄ q̇ + K̄ q − B K_I z = b,   ż = r_I − C_I q − C_vI q̇,
//!
//! with, for a law u = K_P (r − y) + K_I z − K_D ẏ + Σ g y_k + u_ffw on body a:
//! K̄_a += K_P c − Σ g c_k, D̄_a += K_P c_v + K_D c − Σ g c_{v,k}, M̄_a += K_D c_v,
//! b_a += K_P r + u_ffw. In the Laplace domain the loop is P(s) x = b with x = (q, z).

// Index loops mirror the matrix formulas (Σ_j a_ij x_j).
#![allow(clippy::needless_range_loop)]

use crate::symbolic::expr::{Expr, Var};
use crate::symbolic::RatFun;
use std::collections::{BTreeMap, BTreeSet};

/// A sensor y = c·q + c_v·q̇.
#[derive(Clone, Debug)]
pub struct Sensor {
    pub name: String,
    pub c: Vec<Expr>,
    pub cv: Vec<Expr>,
    /// Bodies whose coordinates the sensor reads.
    pub bodies: BTreeSet<usize>,
    /// `position of q1`, `force of spring K`.
    pub what: String,
}

/// A spring between body a and body b (or the ground).
#[derive(Clone, Debug)]
pub struct Spring {
    pub name: String,
    pub a: usize,
    pub b: Option<usize>,
    pub k: Expr,
}

/// The plant: M q̈ + D q̇ + K q = f + B u.
#[derive(Clone, Debug)]
pub struct MechanicalSystem {
    pub names: Vec<String>,
    pub rotational: Vec<bool>,
    pub m: Vec<Vec<Expr>>,
    pub d: Vec<Vec<Expr>>,
    pub k: Vec<Vec<Expr>>,
    pub f: Vec<RatFun>,
    pub springs: Vec<Spring>,
    pub sensors: Vec<Sensor>,
}

/// One control law, read.
#[derive(Clone, Debug)]
pub struct ActuatorLaw {
    pub name: String,
    pub actuator: usize,
    pub sensor: usize,
    pub r: RatFun,
    pub kp: Expr,
    pub ki: Option<Expr>,
    pub kd: Option<Expr>,
    pub ff: RatFun,
    pub feedback: Vec<(usize, Expr)>,
    /// K_P and K_D were computed from requested poles.
    pub designed: bool,
}

impl ActuatorLaw {
    /// `PD`, `PID`, ...
    pub fn letters(&self) -> String {
        let mut s = String::from("P");
        if self.ki.is_some() {
            s.push('I');
        }
        if self.kd.is_some() {
            s.push('D');
        }
        s
    }
}

/// The closed loop (see the module header).
#[derive(Clone, Debug)]
pub struct Loop {
    pub n: usize,
    pub m: Vec<Vec<Expr>>,
    pub d: Vec<Vec<Expr>>,
    pub k: Vec<Vec<Expr>>,
    pub b: Vec<RatFun>,
    pub integrators: Vec<Integrator>,
}

/// An integrator z with ż = r − c·q − c_v·q̇, adding K_I z to the force on `actuator`.
#[derive(Clone, Debug)]
pub struct Integrator {
    pub actuator: usize,
    pub ki: Expr,
    pub c: Vec<Expr>,
    pub cv: Vec<Expr>,
    pub r: RatFun,
}

pub(crate) fn zeros(n: usize) -> Vec<Vec<Expr>> {
    vec![vec![Expr::zero(); n]; n]
}

/// Adds w to the entries of a between bodies a and b (b = ground: only a).
pub(crate) fn couple(m: &mut [Vec<Expr>], a: usize, b: Option<usize>, w: &Expr) {
    m[a][a] += w;
    if let Some(b) = b {
        m[b][b] += w;
        m[a][b] -= w;
        m[b][a] -= w;
    }
}

/// Most bodies a system may have (the symbolic determinants index columns by bits).
pub const MAX_BODIES: usize = 24;

/// The closed loop of the plant under the laws.
pub fn close(plant: &MechanicalSystem, laws: &[ActuatorLaw]) -> Loop {
    let n = plant.names.len();
    let (mut m, mut d, mut k) = (plant.m.clone(), plant.d.clone(), plant.k.clone());
    let mut b = plant.f.clone();
    let mut integrators = Vec::new();
    for law in laws {
        let a = law.actuator;
        let s = &plant.sensors[law.sensor];
        for i in 0..n {
            k[a][i] += &law.kp * &s.c[i];
            d[a][i] += &law.kp * &s.cv[i];
            if let Some(kd) = &law.kd {
                d[a][i] += kd * &s.c[i];
                m[a][i] += kd * &s.cv[i];
            }
            for (si, g) in &law.feedback {
                let t = &plant.sensors[*si];
                k[a][i] -= g * &t.c[i];
                d[a][i] -= g * &t.cv[i];
            }
        }
        b[a] = &(&b[a] + &(&RatFun::from(law.kp.clone()) * &law.r)) + &law.ff;
        if let Some(ki) = &law.ki {
            integrators.push(Integrator {
                actuator: a,
                ki: ki.clone(),
                c: s.c.clone(),
                cv: s.cv.clone(),
                r: law.r.clone(),
            });
        }
    }
    Loop {
        n,
        m,
        d,
        k,
        b,
        integrators,
    }
}

impl Loop {
    /// Size of x = (q, z).
    pub fn size(&self) -> usize {
        self.n + self.integrators.len()
    }

    /// P(s) with `s` the given expression (P(0) is the equilibrium matrix).
    pub fn matrix(&self, s: &Expr) -> Vec<Vec<Expr>> {
        let (n, size) = (self.n, self.size());
        let s2 = s * s;
        let mut p = vec![vec![Expr::zero(); size]; size];
        for i in 0..n {
            for j in 0..n {
                p[i][j] = &(&(&self.m[i][j] * &s2) + &(&self.d[i][j] * s)) + &self.k[i][j];
            }
        }
        for (l, it) in self.integrators.iter().enumerate() {
            p[it.actuator][n + l] = -&it.ki;
            for j in 0..n {
                p[n + l][j] = &it.c[j] + &(&it.cv[j] * s);
            }
            p[n + l][n + l] = s.clone();
        }
        p
    }

    /// The constant right-hand side (b, r_I).
    pub fn rhs(&self) -> Vec<RatFun> {
        let mut v = self.b.clone();
        v.extend(self.integrators.iter().map(|i| i.r.clone()));
        v
    }
}

/// Values of the free symbols for the numeric checks.
pub type Instance = BTreeMap<Var, crate::symbolic::Number>;

/// Evaluates an expression at an instance (None when a symbol has no value).
pub fn at(e: &Expr, inst: &Instance) -> Option<f64> {
    e.eval_exact(&|v| inst.get(&v).cloned(), &|_| None)
        .ok()
        .map(|x| x.to_f64())
}

/// Substitutes the instance exactly.
pub fn subst_all(e: &Expr, inst: &Instance) -> Expr {
    let mut out = e.clone();
    for (v, x) in inst {
        if out.vars().contains(v) {
            out = out
                .subst(*v, &Expr::constant(x.clone()))
                .expect("parameters are polynomial");
        }
    }
    out
}

/// Substitutes the instance into a rational function (None when the denominator
/// vanishes there).
pub fn subst_ratfun(r: &RatFun, inst: &Instance) -> Option<RatFun> {
    RatFun::new(subst_all(&r.num, inst), subst_all(&r.den, inst)).ok()
}
