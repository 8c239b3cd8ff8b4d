//! User-written functions of a solver's variables: an objective H(q) or an implicit task
//! h(q) = 0 of `redundancy`, a potential U(x) of `linear_system`, written in the
//! `[define]` language and evaluated over a space of n variables without robot built-ins
//! ([`JointSpace`]).
//!
//! [`UserFn::compile`] checks the text once (syntax, names, shape); [`UserFn::at`] gives
//! the second-order Taylor model at a point: the value f(x), the Jacobian ∂f/∂x and,
//! when asked, the Hessian ∂²f_i/∂x∂x of each component. Each derivative is exact
//! (the symbolic core's rational functions of x, then their numbers) where every
//! operation has an exact rule, and forward-mode automatic differentiation otherwise:
//! never finite differences.

use std::collections::{BTreeSet, HashMap};

use nalgebra::{DMatrix, DVector};

use super::builtins::{Arg, Builtins, Signature, Tangent};
use super::error::{DefineError, Dims};
use super::eval::Evaluation;
use super::program::{Definition, Program};
use crate::symbolic::{Expr, Var};

/// The names of the definitions this module writes (the user's text is `USER`).
const USER: &str = "user_fn";
const JAC: &str = "user_fn_jacobian";

/// n variables q1…qn (revolute where asked, for exact trigonometry) and declared
/// symbols, with their numbers at the point; no built-in.
pub struct JointSpace<'a> {
    pub revolute: &'a [bool],
    pub params: &'a BTreeSet<String>,
    pub values: HashMap<Var, f64>,
}

impl<'a> JointSpace<'a> {
    /// The space at `q` (q̇ = q̈ = 0, t = 0) with the symbols' numbers `symbols`.
    pub fn at(
        revolute: &'a [bool],
        params: &'a BTreeSet<String>,
        symbols: &HashMap<String, f64>,
        q: &[f64],
    ) -> Self {
        let mut values: HashMap<Var, f64> =
            symbols.iter().map(|(k, v)| (Var::param(k), *v)).collect();
        for (i, x) in q.iter().enumerate() {
            let j = i as u16 + 1;
            values.insert(Var::q(j), *x);
            values.insert(Var::qd(j), 0.0);
            values.insert(Var::qdd(j), 0.0);
        }
        values.insert(Var::free("t"), 0.0);
        JointSpace {
            revolute,
            params,
            values,
        }
    }
}

impl Builtins for JointSpace<'_> {
    fn dof(&self) -> usize {
        self.revolute.len()
    }

    fn is_revolute(&self, i: usize) -> bool {
        self.revolute
            .get(i.wrapping_sub(1))
            .copied()
            .unwrap_or(false)
    }

    fn signature(&self, _name: &str) -> Option<Signature> {
        None
    }

    fn names(&self) -> Vec<String> {
        Vec::new()
    }

    fn is_parameter(&self, name: &str) -> bool {
        self.params.contains(name)
    }

    fn value(&self, var: Var) -> Option<f64> {
        self.values.get(&var).copied()
    }

    fn exact(&self, name: &str, _args: &[Arg]) -> Result<Vec<Vec<Expr>>, String> {
        Err(format!("`{name}` is not a quantity here"))
    }

    fn numeric(&self, name: &str, _: &[Arg], _: &[Var], _: usize) -> Result<Tangent, String> {
        Err(format!("`{name}` is not a quantity here"))
    }
}

/// Why a user function is refused before any evaluation.
#[derive(Clone, Debug, PartialEq)]
pub enum UserFnError {
    /// The language's own error (syntax, unknown name, shapes); `definition` is
    /// internal, the message, the position and the text are the user's.
    Define(DefineError),
    /// The value has the wrong shape: a scalar or a column of `rows` entries expected.
    Shape { got: Dims, want: Dims },
}

impl std::fmt::Display for UserFnError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            UserFnError::Define(e) => write!(
                f,
                "{} (at character {} of `{}`)",
                e.message,
                e.column(),
                super::error::echo(&e.text)
            ),
            UserFnError::Shape { got, want } => {
                write!(f, "the expression is {got}, a {want} was expected")
            }
        }
    }
}

impl UserFnError {
    /// Where the error is in a file whose TOML string at `span` holds `text`: the
    /// character of the expression when the string is written as is (no escapes), else
    /// the string's start (a byte offset into the file).
    pub fn offset_in(&self, file: &str, span: std::ops::Range<usize>, text: &str) -> usize {
        let body = span.start + 1;
        let literal = file.get(body..body + text.len()) == Some(text);
        match self {
            UserFnError::Define(d) if literal => body + d.position,
            _ => span.start,
        }
    }
}

/// The second-order Taylor model of f at a point.
#[derive(Clone, Debug, PartialEq)]
pub struct Taylor2 {
    /// f(x), m entries.
    pub value: DVector<f64>,
    /// ∂f/∂x, m × n.
    pub jacobian: DMatrix<f64>,
    /// ∂²f_i/∂x∂x (n × n) per component, when asked for.
    pub hessians: Vec<DMatrix<f64>>,
    /// Whether every derivative came from the exact form.
    pub exact: bool,
}

impl Taylor2 {
    /// The k-th time derivative (k ≤ 2) of f along x + u t + ½ w t² at t = 0:
    /// f, J u, J w + (uᵀ ∇²f_i u)_i.
    pub fn along(&self, u: &[f64], w: &[f64], k: usize) -> DVector<f64> {
        let (u, w) = (DVector::from_column_slice(u), DVector::from_column_slice(w));
        match k {
            0 => self.value.clone(),
            1 => &self.jacobian * u,
            2 => {
                let quad =
                    DVector::from_fn(self.value.len(), |i, _| u.dot(&(&self.hessians[i] * &u)));
                &self.jacobian * w + quad
            }
            _ => unreachable!("second-order model"),
        }
    }
}

/// A checked user function f: Rⁿ → Rᵐ and the definitions of its derivatives.
#[derive(Clone, Debug)]
pub struct UserFn {
    program: Program,
    /// m, the number of components.
    pub rows: usize,
    hessians: bool,
}

impl UserFn {
    /// Checks `text` over `space` (its n variables and symbols): a scalar when `rows`
    /// is `None`, else a column of `rows` entries (or of any length with `Some(0)`);
    /// with `hessians`, the Hessian of each component is derived too.
    pub fn compile(
        text: &str,
        space: &JointSpace,
        rows: Option<usize>,
        hessians: bool,
    ) -> Result<UserFn, UserFnError> {
        UserFn::build(text, space, rows, hessians, None)
    }

    /// A scalar function of one declared variable `x` of `space` (a spring's
    /// deformation `delta`), with its first and second derivatives.
    pub fn of_variable(text: &str, space: &JointSpace, x: &str) -> Result<UserFn, UserFnError> {
        UserFn::build(text, space, None, true, Some(x))
    }

    fn build(
        text: &str,
        space: &JointSpace,
        rows: Option<usize>,
        hessians: bool,
        wrt: Option<&str>,
    ) -> Result<UserFn, UserFnError> {
        let head = [Definition::new(USER, text)];
        let prog = Program::compile(&head, space, &[]).map_err(UserFnError::Define)?;
        let got = prog.shapes()[0];
        let m = shape(got, rows)?;
        let by = wrt.map(|x| format!(", {x}")).unwrap_or_default();
        let mut defs = vec![
            head[0].clone(),
            Definition::new(JAC, &format!("jacobian({USER}{by})")),
        ];
        if hessians {
            for i in 1..=m {
                let idx = if m == 1 {
                    String::new()
                } else {
                    format!("({i})")
                };
                defs.push(Definition::new(
                    &format!("{USER}_hessian_{i}"),
                    &format!("hessian({USER}{idx}{by})"),
                ));
            }
        }
        let program = Program::compile(&defs, space, &[]).map_err(UserFnError::Define)?;
        Ok(UserFn {
            program,
            rows: m,
            hessians,
        })
    }

    /// The exact `order`-th derivative (1 or 2) of a scalar function of `x` at x = 0, as
    /// an expression in the symbols of `space` (which gives them no values): `None` when
    /// it has no exact polynomial form.
    pub fn exact_derivative_at_zero(
        &self,
        space: &JointSpace,
        x: &str,
        order: usize,
    ) -> Result<Option<Expr>, DefineError> {
        let d = if order == 1 { "jacobian" } else { "hessian" };
        let defs = [
            Definition::new(USER, &self.program.entries[0].text),
            Definition::new(JAC, &format!("subs({d}({USER}, {x}), {x}, 0)")),
        ];
        let out = Program::compile(&defs, space, &[])?.evaluate(&[space as &dyn Builtins])?;
        Ok(out[1]
            .exact()
            .and_then(|x| x.polynomial_rows())
            .map(|rows| rows[0][0].clone()))
    }

    /// The Taylor model at the point of `space`.
    pub fn at(&self, space: &JointSpace) -> Result<Taylor2, DefineError> {
        let out = self.program.evaluate(&[space as &dyn Builtins])?;
        let numbers = |e: &Evaluation| -> Result<DMatrix<f64>, DefineError> {
            e.numbers().cloned().ok_or_else(|| DefineError {
                definition: e.key.clone(),
                state: None,
                position: 0,
                text: self.program.entries[0].text.clone(),
                message: "a symbol in the expression has no value".into(),
                shapes: Vec::new(),
            })
        };
        let value = numbers(&out[0])?;
        let jacobian = numbers(&out[1])?;
        let mut hessians = Vec::new();
        if self.hessians {
            for e in &out[2..] {
                hessians.push(numbers(e)?);
            }
        }
        Ok(Taylor2 {
            value: DVector::from_column_slice(value.as_slice()),
            jacobian,
            hessians,
            exact: out[1..].iter().all(Evaluation::is_exact),
        })
    }
}

/// m from the static shape: a scalar, or a column of the given (or any) length.
fn shape(got: Dims, rows: Option<usize>) -> Result<usize, UserFnError> {
    let Some((r, c)) = got.known() else {
        return Ok(rows.unwrap_or(1).max(1));
    };
    match rows {
        None if (r, c) == (1, 1) => Ok(1),
        None => Err(UserFnError::Shape {
            got,
            want: Dims::scalar(),
        }),
        Some(m) if c == 1 && (m == 0 || r == m) => Ok(r),
        Some(m) => Err(UserFnError::Shape {
            got,
            want: Dims::new(m.max(1), 1),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn space<'a>(rev: &'a [bool], params: &'a BTreeSet<String>, q: &[f64]) -> JointSpace<'a> {
        let sym = HashMap::from([("k".to_string(), 2.0)]);
        JointSpace::at(rev, params, &sym, q)
    }

    /// Central differences of f at q with step h (error O(h²)).
    fn fd(f: &UserFn, rev: &[bool], p: &BTreeSet<String>, q: &[f64], h: f64) -> DMatrix<f64> {
        let val = |q: &[f64]| f.at(&space(rev, p, q)).unwrap().value;
        let m = f.rows;
        DMatrix::from_fn(m, q.len(), |i, j| {
            let (mut a, mut b) = (q.to_vec(), q.to_vec());
            a[j] += h;
            b[j] -= h;
            (val(&a)[i] - val(&b)[i]) / (2.0 * h)
        })
    }

    /// ∇H of a user H (exact trigonometry) against central differences: h = 1e−5 gives
    /// a truncation error ~ h² ‖H‴‖ ≈ 1e−10; tolerance 1e−8.
    #[test]
    fn gradient_matches_finite_differences() {
        let rev = [true, true, true];
        let p = BTreeSet::from(["k".to_string()]);
        let q = [0.3, -0.8, 1.2];
        let s = space(&rev, &p, &q);
        let f = UserFn::compile("k*sin(q2)^2 + sin(q3)^2 + q1*q3", &s, None, true).unwrap();
        let t = f.at(&s).unwrap();
        let num = fd(&f, &rev, &p, &q, 1e-5);
        assert!(
            (&t.jacobian - &num).amax() < 1e-8,
            "{} vs {num}",
            t.jacobian
        );
        let want = 2.0 * (-0.8f64).sin().powi(2) + 1.2f64.sin().powi(2) + 0.3 * 1.2;
        assert!((t.value[0] - want).abs() < 1e-14);
        // the Hessian: ∂²H/∂q1∂q3 = 1, ∂²H/∂q2² = 2k cos(2 q2).
        assert!((t.hessians[0][(0, 2)] - 1.0).abs() < 1e-14);
        assert!((t.hessians[0][(1, 1)] - 4.0 * (-1.6f64).cos()).abs() < 1e-13);
    }

    /// A vector h with a numeric-only operation (norm): the Jacobian by automatic
    /// differentiation against central differences (tolerance 1e−8).
    #[test]
    fn implicit_jacobian_matches_finite_differences() {
        let rev = [true, false, true];
        let p = BTreeSet::new();
        let q = [0.4, 0.7, -0.5];
        let s = space(&rev, &p, &q);
        let text = "[cos(q1) + q2*cos(q1 + q3) - 1; norm([q1; q2; q3])^3 - 2]";
        let f = UserFn::compile(text, &s, Some(0), true).unwrap();
        assert_eq!(f.rows, 2);
        let t = f.at(&s).unwrap();
        let num = fd(&f, &rev, &p, &q, 1e-5);
        assert!(
            (&t.jacobian - &num).amax() < 1e-8,
            "{} vs {num}",
            t.jacobian
        );
        // J̇ u along u: d/dt (J u) = (uᵀ ∇²h_i u)_i against differences of J u.
        let u = [0.3, -0.2, 0.5];
        let ju = |q: &[f64]| f.at(&space(&rev, &p, q)).unwrap().along(&u, &[0.0; 3], 1);
        let h = 1e-5;
        let qp: Vec<f64> = (0..3).map(|i| q[i] + h * u[i]).collect();
        let qm: Vec<f64> = (0..3).map(|i| q[i] - h * u[i]).collect();
        let num2 = (ju(&qp) - ju(&qm)) / (2.0 * h);
        let got = t.along(&u, &[0.0; 3], 2);
        assert!((got - num2).amax() < 1e-8);
    }

    #[test]
    fn wrong_shapes_are_refused() {
        let rev = [true, true];
        let p = BTreeSet::new();
        let s = space(&rev, &p, &[0.1, 0.2]);
        let e = UserFn::compile("[q1; q2]", &s, None, false).unwrap_err();
        assert!(e.to_string().contains("a 1×1 was expected"), "{e}");
        let e = UserFn::compile("[q1; q2]", &s, Some(3), false).unwrap_err();
        assert!(e.to_string().contains("3×1"), "{e}");
        let e = UserFn::compile("sin(q7)", &s, None, false).unwrap_err();
        assert!(matches!(e, UserFnError::Define(_)), "{e}");
    }

    /// A function of a declared variable: U(δ) = k δ²/2 + c δ⁴/4 has U′ = k δ + c δ³,
    /// U″ = k + 3 c δ² (to 1e−12 at δ = 0.7), and U″(0) = k exactly.
    #[test]
    fn a_function_of_a_declared_variable() {
        let p = BTreeSet::from(["k".to_string(), "c".to_string(), "delta".to_string()]);
        let sym = HashMap::from([
            ("k".to_string(), 3.0),
            ("c".to_string(), 2.0),
            ("delta".to_string(), 0.7),
        ]);
        let s = JointSpace::at(&[], &p, &sym, &[]);
        let f = UserFn::of_variable("k*delta^2/2 + c*delta^4/4", &s, "delta").unwrap();
        let t = f.at(&s).unwrap();
        assert!((t.jacobian[(0, 0)] - (3.0 * 0.7 + 2.0 * 0.343)).abs() < 1e-12);
        assert!((t.hessians[0][(0, 0)] - (3.0 + 6.0 * 0.49)).abs() < 1e-12);
        let bare = JointSpace::at(&[], &p, &HashMap::new(), &[]);
        let k0 = f
            .exact_derivative_at_zero(&bare, "delta", 2)
            .unwrap()
            .unwrap();
        assert_eq!(k0, Expr::param("k"));
    }
}
