//! The robot as the `[define]` language sees it: the [`Builtins`] of a serial chain at
//! a state, from the exact chain and Lagrangian model of the symbolic core (the same
//! derivation as `solver = "dynamic_model"`), so that every built-in has an exact form
//! and exact derivatives.
//!
//! Built-ins (n joints; planar chains move in the x–y plane):
//! - `M` (n×n), `c`, `g` (n×1), `C` = `S` (n×n, the Christoffel factorization
//!   c = S q̇ with Ṁ − 2S skew-symmetric), `Mdot` = Ṁ, `T` and `U` (1×1, kinetic and
//!   potential energy);
//! - `p` (end-effector position: 2×1 planar, 3×1 spatial), `R` (its orientation: 2×2
//!   planar, 3×3 spatial), `J` = ∂p/∂q (2×n planar; 6×n geometric [J_v; J_ω] spatial),
//!   `J_pose` (planar: 3×n, J with the orientation row ∂φ/∂q), `Jdot` = dJ/dt;
//! - `p_point(link, point)`, `J_point(link, point)`: the position and positional
//!   Jacobian of a point of body `link` (1-based) given in that body's frame (planar:
//!   the distance along the link or a 2-vector; spatial: a 3-vector).
//!
//! Numbers at the state come from the numeric model (Newton–Euler, CRBA, forward
//! kinematics); J̇ and the derivatives with respect to state variables or symbols
//! (for grad, jacobian, hessian) differentiate the exact forms, never by finite
//! differences. The exact chain is derived on first use only.

use std::cell::OnceCell;
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::rc::Rc;

use nalgebra::{DMatrix, DVector, Vector3};

use super::builtins::{Arg, Builtins, Signature, Tangent};
use crate::algorithms::lagrange::{self, LinkKinematics, Model};
use crate::model::exact::{SymChain, M3, V3};
use crate::model::{JointKind, RobotModel};
use crate::symbolic::{compile, Budget, Expr, Number, SymbolicError, Var};

/// Rows of exact entries.
pub type Rows = Vec<Vec<Expr>>;

/// The exact quantities of one chain (no state: functions of q, q̇, q̈ and symbols).
#[derive(Clone, Debug)]
pub struct Chain {
    n: usize,
    planar: bool,
    revolute: Vec<bool>,
    /// Body frames: origin and orientation of each link frame.
    frames: Vec<(V3, M3)>,
    /// The end-effector point in the last body frame.
    tool: V3,
    /// p, R, J, J̇ (kinematics only).
    fixed: BTreeMap<&'static str, Rows>,
    /// The chain, for the Lagrangian derived on first use of M, c, g, C, S, Ṁ, T, U.
    sym: SymChain,
    dynamics: OnceCell<Result<BTreeMap<&'static str, Rows>, String>>,
}

fn column(v: &[Expr]) -> Rows {
    v.iter().map(|x| vec![x.clone()]).collect()
}

/// ∂v/∂q (rows: entries of v, columns: joints).
fn jacobian_of(v: &[Expr], n: usize) -> Rows {
    v.iter()
        .map(|x| (1..=n).map(|j| x.diff(Var::q(j as u16))).collect())
        .collect()
}

fn dt_rows(a: &Rows) -> Rows {
    a.iter().map(|r| r.iter().map(Expr::dt).collect()).collect()
}

/// `o + r x`.
fn place(o: &V3, r: &M3, x: &V3, b: &Budget) -> Result<V3, SymbolicError> {
    let mut out = o.clone();
    for i in 0..3 {
        for k in 0..3 {
            if !r[i][k].is_zero() && !x[k].is_zero() {
                out[i] += r[i][k].mul_within(&x[k], b)?;
            }
        }
    }
    Ok(out)
}

/// M, c, g, C = S, Ṁ, T, U of the Lagrangian model.
fn dynamics(m: &Model) -> BTreeMap<&'static str, Rows> {
    let sum = |v: &[Expr]| v.iter().fold(Expr::zero(), |a, x| a + x);
    let mut d = BTreeMap::new();
    d.insert("M", m.m.clone());
    d.insert("Mdot", dt_rows(&m.m));
    d.insert("c", column(&m.c));
    d.insert("g", column(&m.g));
    d.insert("C", m.s.clone());
    d.insert("S", m.s.clone());
    d.insert("T", vec![vec![sum(&m.kinetic)]]);
    d.insert("U", vec![vec![sum(&m.potential)]]);
    d
}

impl Chain {
    /// The quantities of `chain` with the end-effector point `tool` in the last body
    /// frame (planar: (length_n, 0, 0)); an error when the derivation exceeds the
    /// budget of the Lagrangian.
    pub fn new(chain: &SymChain, tool: V3) -> Result<Chain, SymbolicError> {
        let budget = Budget::new("kinematics of [define]", lagrange::BUDGET);
        let links = lagrange::kinematics(chain, &budget)?;
        let n = links.len();
        let frames: Vec<(V3, M3)> = links.iter().map(|l| (l.p_o.clone(), l.r.clone())).collect();
        let revolute = chain
            .joints
            .iter()
            .map(|j| j.kind == JointKind::Revolute)
            .collect();
        let mut out = Chain {
            n,
            planar: chain.planar,
            revolute,
            frames,
            tool,
            fixed: BTreeMap::new(),
            sym: chain.clone(),
            dynamics: OnceCell::new(),
        };
        out.end_effector(&links, &budget)?;
        Ok(out)
    }

    /// The exact rows of a built-in without arguments.
    fn get(&self, name: &str) -> Result<Rows, String> {
        if let Some(r) = self.fixed.get(name) {
            return Ok(r.clone());
        }
        let d = self.dynamics.get_or_init(|| {
            let budget = Budget::new("Lagrangian model of [define]", lagrange::BUDGET);
            lagrange::lagrange(&self.sym, &budget)
                .map(|m| dynamics(&m))
                .map_err(|e| e.message)
        });
        let d = d.as_ref().map_err(Clone::clone)?;
        d.get(name)
            .cloned()
            .ok_or_else(|| format!("no built-in `{name}`"))
    }

    /// The number of joints.
    pub fn dof(&self) -> usize {
        self.n
    }

    /// p, R, J (J_pose), J̇ of the end effector.
    fn end_effector(&mut self, links: &[LinkKinematics], b: &Budget) -> Result<(), SymbolicError> {
        let Some((o, r)) = self.frames.last().cloned() else {
            return Ok(());
        };
        let p = place(&o, &r, &self.tool, b)?;
        let n = self.n;
        let (p, rot, j) = if self.planar {
            let jp = jacobian_of(&p[..2], n);
            let phi: Vec<Expr> = self
                .revolute
                .iter()
                .map(|&rv| if rv { Expr::one() } else { Expr::zero() })
                .collect();
            let mut pose = jp.clone();
            pose.push(phi);
            self.fixed.insert("J_pose", pose);
            let rot = vec![
                vec![r[0][0].clone(), r[0][1].clone()],
                vec![r[1][0].clone(), r[1][1].clone()],
            ];
            (p[..2].to_vec(), rot, jp)
        } else {
            let mut j = jacobian_of(&p, n);
            let omega = &links[n - 1].omega;
            j.extend(omega.iter().map(|w| {
                (1..=n)
                    .map(|k| w.diff(Var::qd(k as u16)))
                    .collect::<Vec<_>>()
            }));
            (p.to_vec(), r.iter().map(|x| x.to_vec()).collect(), j)
        };
        self.fixed.insert("Jdot", dt_rows(&j));
        self.fixed.insert("J", j);
        self.fixed.insert("R", rot);
        self.fixed.insert("p", column(&p));
        Ok(())
    }

    /// The position of a point of body `link` (1-based) given in its frame.
    fn point(&self, link: usize, point: &V3) -> Result<Vec<Expr>, String> {
        let (o, r) = self
            .frames
            .get(link.wrapping_sub(1))
            .ok_or_else(|| format!("the link number {link} is not between 1 and {}", self.n))?;
        let b = Budget::new("point of a link", lagrange::BUDGET);
        let p = place(o, r, point, &b).map_err(|e| e.message)?;
        Ok(if self.planar {
            p[..2].to_vec()
        } else {
            p.to_vec()
        })
    }
}

/// `christoffel(k)`: the Christoffel matrix of joint k,
/// (C_k)_ij = ½(∂M_ki/∂q_j + ∂M_kj/∂q_i − ∂M_ij/∂q_k), so that c_k = q̇ᵀ C_k q̇.
fn christoffel(m: &Rows, args: &[Arg], n: usize) -> Result<Rows, String> {
    let k = args
        .first()
        .and_then(|a| a.numeric.as_ref())
        .filter(|v| v.len() == 1 && v[0].fract() == 0.0 && v[0] >= 1.0 && v[0] <= n as f64)
        .ok_or_else(|| format!("the joint k is a whole number between 1 and {n}"))?[0]
        as usize
        - 1;
    let q = |i: usize| Var::q(i as u16 + 1);
    let half = Expr::ratio(1, 2);
    Ok((0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    let d = m[k][i].diff(q(j)) + m[k][j].diff(q(i)) - m[i][j].diff(q(k));
                    &d * &half
                })
                .collect()
        })
        .collect())
}

/// The link number and the point of `J_point(link, point)`, exactly.
fn point_args(args: &[Arg], planar: bool) -> Result<(usize, V3), String> {
    let num = |a: &Arg| {
        a.numeric
            .as_ref()
            .map(|m| m.iter().copied().collect::<Vec<f64>>())
    };
    let link = num(&args[0])
        .filter(|v| v.len() == 1 && v[0].fract() == 0.0 && v[0] >= 1.0)
        .ok_or("the link is a whole number (1 for the first link)")?[0] as usize;
    let entries: Vec<Expr> = match &args[1].exact {
        Some(rows) => rows
            .iter()
            .flatten()
            .map(|x| x.as_expr().cloned().ok_or("the point has a denominator"))
            .collect::<Result<_, _>>()?,
        None => num(&args[1])
            .ok_or("the point has no value")?
            .into_iter()
            .map(|x| {
                Number::from_f64(x)
                    .map(Expr::constant)
                    .map_err(|e| e.message)
            })
            .collect::<Result<_, _>>()?,
    };
    let z = Expr::zero;
    let p = match (entries.as_slice(), planar) {
        ([x], true) => [x.clone(), z(), z()],
        ([x, y], true) => [x.clone(), y.clone(), z()],
        ([x, y, w], false) => [x.clone(), y.clone(), w.clone()],
        _ => {
            let want = if planar {
                "a distance along the link or a 2-vector"
            } else {
                "a 3-vector"
            };
            return Err(format!(
                "the point is {want} in the link frame, not {} numbers",
                entries.len()
            ));
        }
    };
    Ok((link, p))
}

/// The joints of a chain, known before any derivation: what the static pass needs.
#[derive(Clone, Debug)]
pub struct ChainShape {
    pub n: usize,
    pub planar: bool,
    pub revolute: Vec<bool>,
}

impl ChainShape {
    /// `(rows, cols, arguments)` of a built-in.
    fn dims(&self, name: &str) -> Option<(usize, usize, usize)> {
        let (n, k) = (self.n, if self.planar { 2 } else { 3 });
        Some(match name {
            "M" | "Mdot" | "C" | "S" => (n, n, 0),
            "c" | "g" => (n, 1, 0),
            "T" | "U" => (1, 1, 0),
            "p" => (k, 1, 0),
            "R" => (k, k, 0),
            "J" | "Jdot" if self.planar => (2, n, 0),
            "J" | "Jdot" => (6, n, 0),
            "J_pose" if self.planar => (3, n, 0),
            "J_point" => (k, n, 2),
            "p_point" => (k, 1, 2),
            "christoffel" => (n, n, 1),
            _ => return None,
        })
    }

    /// Every built-in name.
    pub fn names(&self) -> Vec<String> {
        let mut v = vec![
            "M",
            "Mdot",
            "C",
            "S",
            "c",
            "g",
            "T",
            "U",
            "p",
            "R",
            "J",
            "Jdot",
            "J_point",
            "p_point",
            "christoffel",
        ];
        if self.planar {
            v.push("J_pose");
        }
        v.into_iter().map(String::from).collect()
    }
}

/// The exact chain, derived on first use (a numeric evaluation that asks for no
/// derivative and no J̇ never derives it).
pub struct LazyChain<'a> {
    pub shape: ChainShape,
    build: Box<dyn Fn() -> Result<Rc<Chain>, String> + 'a>,
    cell: OnceCell<Result<Rc<Chain>, String>>,
}

impl<'a> LazyChain<'a> {
    pub fn new(shape: ChainShape, build: impl Fn() -> Result<Chain, String> + 'a) -> Self {
        LazyChain::shared(shape, move || build().map(Rc::new))
    }

    /// A chain derived on first use by `build`, which may hand out a chain shared with
    /// other evaluations of the same file (its Lagrangian model, derived on first use,
    /// shared with it).
    pub fn shared(shape: ChainShape, build: impl Fn() -> Result<Rc<Chain>, String> + 'a) -> Self {
        LazyChain {
            shape,
            build: Box::new(build),
            cell: OnceCell::new(),
        }
    }

    /// An already derived chain.
    pub fn ready(shape: ChainShape, chain: Chain) -> Self {
        let cell = OnceCell::new();
        let _ = cell.set(Ok(Rc::new(chain)));
        LazyChain {
            shape,
            build: Box::new(|| Err("unreachable".into())),
            cell,
        }
    }

    fn get(&self) -> Result<&Chain, String> {
        match self.cell.get_or_init(|| (self.build)()) {
            Ok(c) => Ok(c),
            Err(e) => Err(e.clone()),
        }
    }
}

/// The numeric model at one state, for values without derivatives (Newton–Euler, CRBA,
/// forward kinematics).
pub struct Fast<'a> {
    pub model: &'a RobotModel,
    pub q: DVector<f64>,
    pub qd: DVector<f64>,
    pub qdd: DVector<f64>,
}

impl Fast<'_> {
    /// The built-in's numbers, or `None` when it has no numeric routine (J̇).
    pub(crate) fn value(
        &self,
        name: &str,
        args: &[Arg],
        planar: bool,
    ) -> Result<Option<DMatrix<f64>>, String> {
        use crate::algorithms::{dynamics as dy, kinematics as ki};
        let (m, q, qd) = (self.model, &self.q, &self.qd);
        let k = if planar { 2 } else { 3 };
        let col = |v: DVector<f64>| DMatrix::from_column_slice(v.len(), 1, v.as_slice());
        let scalar = |x: f64| DMatrix::from_element(1, 1, x);
        Ok(Some(match name {
            "M" => dy::mass_matrix(m, q),
            "Mdot" => dy::mass_matrix_dot(m, q, qd),
            "C" | "S" => dy::coriolis_matrix(m, q, qd),
            "c" => col(dy::velocity_terms(m, q, qd)),
            "g" => col(dy::gravity(m, q)),
            "T" => scalar(dy::kinetic_energy(m, q, qd)),
            "U" => scalar(dy::potential_energy(m, q)),
            "p" => DMatrix::from_fn(k, 1, |i, _| ki::end_effector(m, q).p[i]),
            "R" => {
                let r = ki::end_effector(m, q).r;
                DMatrix::from_fn(k, k, |i, j| r[(i, j)])
            }
            "J" | "J_pose" => {
                let j = ki::jacobian(m, q);
                match (planar, name) {
                    (true, "J") => j.linear.rows(0, 2).into_owned(),
                    (true, _) => DMatrix::from_fn(3, m.dof(), |i, c| {
                        if i < 2 {
                            j.linear[(i, c)]
                        } else {
                            j.angular[(2, c)]
                        }
                    }),
                    _ => j.stacked(),
                }
            }
            "J_point" | "p_point" => {
                let (link, p) = point_args(args, planar)?;
                let x = point_numbers(&args[1], &p)?;
                if link == 0 || link > m.dof() {
                    return Err(format!(
                        "the link number {link} is not between 1 and {}",
                        m.dof()
                    ));
                }
                if name == "p_point" {
                    let y = ki::forward(m, q)[link - 1].apply(&x);
                    DMatrix::from_fn(k, 1, |i, _| y[i])
                } else {
                    ki::jacobian_point(m, q, link - 1, &x)
                        .linear
                        .rows(0, k)
                        .into_owned()
                }
            }
            _ => return Ok(None),
        }))
    }
}

/// The number of a constant exact entry.
fn number_of(e: &Expr) -> f64 {
    compile(e, &[]).map_or(f64::NAN, |c| c.eval(&[]))
}

/// The numbers of the point of `J_point`/`p_point` in the link frame: the argument's
/// numbers at the state (zero-padded like [`point_args`]), else its constant exact
/// entries; an error naming a symbol of the point that has no number.
fn point_numbers(arg: &Arg, p: &V3) -> Result<Vector3<f64>, String> {
    if let Some(m) = &arg.numeric {
        let v: Vec<f64> = m.iter().copied().collect();
        return Ok(Vector3::from_fn(|i, _| v.get(i).copied().unwrap_or(0.0)));
    }
    if let Some(v) = p.iter().flat_map(|e| e.vars()).next() {
        return Err(format!(
            "the point uses `{}`, which has no numeric value at the state",
            v.name()
        ));
    }
    Ok(Vector3::from_fn(|i, _| number_of(&p[i])))
}

/// The robot (or no robot) at one state.
pub struct Robot<'a> {
    chain: Option<&'a LazyChain<'a>>,
    fast: Option<Fast<'a>>,
    params: BTreeSet<String>,
    values: HashMap<Var, f64>,
    exact: bool,
}

impl<'a> Robot<'a> {
    /// A robot whose built-ins are exact (`exact`) or numeric at the state; `values`
    /// holds the numbers of the state variables and symbols that have one; `fast`, the
    /// numeric model at the state for values without derivatives.
    pub fn new(
        chain: Option<&'a LazyChain<'a>>,
        fast: Option<Fast<'a>>,
        params: BTreeSet<String>,
        values: HashMap<Var, f64>,
        exact: bool,
    ) -> Self {
        Robot {
            chain,
            fast,
            params,
            values,
            exact,
        }
    }

    fn rows(&self, name: &str, args: &[Arg]) -> Result<Rows, String> {
        let c = self
            .chain
            .ok_or_else(|| format!("`{name}` needs a [robot]"))?
            .get()?;
        match name {
            "J_point" | "p_point" => {
                let (link, point) = point_args(args, c.planar)?;
                let p = c.point(link, &point)?;
                Ok(if name == "p_point" {
                    column(&p)
                } else {
                    jacobian_of(&p, c.n)
                })
            }
            "christoffel" => christoffel(&c.get("M")?, args, c.n),
            _ => c.get(name),
        }
    }

    /// The number of an exact entry at the state.
    fn number(&self, e: &Expr) -> Result<f64, String> {
        let vars: Vec<Var> = e.vars().into_iter().collect();
        let mut xs = Vec::with_capacity(vars.len());
        for v in &vars {
            xs.push(
                super::builtins::number(self, *v)
                    .ok_or_else(|| format!("`{}` has no numeric value at the state", v.name()))?,
            );
        }
        let x = compile(e, &vars).map_err(|e| e.message)?.eval(&xs);
        if x.is_finite() {
            Ok(x)
        } else {
            Err("a value that is not a finite number".into())
        }
    }

    fn matrix(&self, rows: &Rows, f: &dyn Fn(&Expr) -> Expr) -> Result<DMatrix<f64>, String> {
        let (r, c) = (rows.len(), rows.first().map_or(0, Vec::len));
        let mut m = DMatrix::zeros(r, c);
        for i in 0..r {
            for j in 0..c {
                m[(i, j)] = self.number(&f(&rows[i][j]))?;
            }
        }
        Ok(m)
    }

    fn shape(&self) -> Option<&ChainShape> {
        self.chain.map(|c| &c.shape)
    }
}

impl Builtins for Robot<'_> {
    fn dof(&self) -> usize {
        self.shape().map_or(0, |s| s.n)
    }

    fn is_revolute(&self, i: usize) -> bool {
        self.shape()
            .and_then(|s| s.revolute.get(i.wrapping_sub(1)).copied())
            .unwrap_or(false)
    }

    fn signature(&self, name: &str) -> Option<Signature> {
        let (rows, cols, args) = self.shape()?.dims(name)?;
        Some(Signature {
            rows,
            cols,
            args,
            exact: self.exact,
        })
    }

    fn names(&self) -> Vec<String> {
        self.shape().map(ChainShape::names).unwrap_or_default()
    }

    fn is_parameter(&self, name: &str) -> bool {
        self.params.contains(name)
    }

    fn value(&self, var: Var) -> Option<f64> {
        self.values.get(&var).copied()
    }

    fn exact(&self, name: &str, args: &[Arg]) -> Result<Vec<Vec<Expr>>, String> {
        self.rows(name, args)
    }

    fn numeric(
        &self,
        name: &str,
        args: &[Arg],
        wrt: &[Var],
        order: usize,
    ) -> Result<Tangent, String> {
        if let (0, Some(f), Some(s)) = (order, &self.fast, self.shape()) {
            if let Some(m) = f.value(name, args, s.planar)? {
                if m.iter().all(|x| x.is_finite()) {
                    return Ok(Tangent::value(m));
                }
                return Err("a value that is not a finite number".into());
            }
        }
        let rows = self.rows(name, args)?;
        let mut t = Tangent::value(self.matrix(&rows, &|e| e.clone())?);
        if order >= 1 {
            for &a in wrt {
                t.first.push(self.matrix(&rows, &|e| e.diff(a))?);
            }
        }
        if order >= 2 {
            for &a in wrt {
                for &b in wrt {
                    t.second.push(self.matrix(&rows, &|e| e.diff(a).diff(b))?);
                }
            }
        }
        Ok(t)
    }
}
