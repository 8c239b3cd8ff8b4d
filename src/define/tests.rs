//! Unit tests of the language against independent computations, on a mock planar 2R
//! whose quantities are written out by hand (not derived by the symbolic chain):
//! finite differences for grad/jacobian/hessian, nalgebra's SVD for pinv/null/rank,
//! nalgebra's eigen-decomposition for eig, a grid search for sup_norm's bound, and the
//! hand formulas of M, c, g, p, J.

use std::collections::{BTreeMap, HashMap};

use nalgebra::{DMatrix, DVector};

use super::builtins::{Arg, Builtins, Signature, Tangent};
use super::{evaluate, DefineError, Definition, Evaluation, Program};
use crate::symbolic::{compile, parse_expr, Expr, Symbols, Var};

/// A planar 2R with dynamic coefficients a1 = 3, a2 = 1, a3 = 1.5, l1 = 1, l2 = 0.5.
struct Mock {
    values: HashMap<Var, f64>,
    exact: bool,
    table: BTreeMap<&'static str, Vec<Vec<Expr>>>,
}

const TABLE: &[(&str, &[&[&str]])] = &[
    (
        "M",
        &[
            &["3 + 2*cos(q2)", "1.5 + cos(q2)"],
            &["1.5 + cos(q2)", "1.5"],
        ],
    ),
    (
        "c",
        &[&["-sin(q2)*(qd2^2 + 2*qd1*qd2)"], &["sin(q2)*qd1^2"]],
    ),
    (
        "g",
        &[&["20*cos(q1) + 5*cos(q1 + q2)"], &["5*cos(q1 + q2)"]],
    ),
    (
        "p",
        &[
            &["cos(q1) + 0.5*cos(q1 + q2)"],
            &["sin(q1) + 0.5*sin(q1 + q2)"],
        ],
    ),
    (
        "J",
        &[
            &["-sin(q1) - 0.5*sin(q1 + q2)", "-0.5*sin(q1 + q2)"],
            &["cos(q1) + 0.5*cos(q1 + q2)", "0.5*cos(q1 + q2)"],
        ],
    ),
];

fn mock(q: [f64; 2], qd: [f64; 2], qdd: [f64; 2], exact: bool) -> Mock {
    let mut values = HashMap::new();
    for i in 0..2 {
        values.insert(Var::q(i as u16 + 1), q[i]);
        values.insert(Var::qd(i as u16 + 1), qd[i]);
        values.insert(Var::qdd(i as u16 + 1), qdd[i]);
    }
    values.insert(Var::free("t"), 0.0);
    values.insert(Var::param("k"), 2.0);
    let sy = Symbols::default();
    let table = TABLE
        .iter()
        .map(|(n, rows)| {
            (
                *n,
                rows.iter()
                    .map(|r| r.iter().map(|s| parse_expr(s, &sy).unwrap()).collect())
                    .collect(),
            )
        })
        .collect();
    Mock {
        values,
        exact,
        table,
    }
}

const Q: [f64; 2] = [0.4, 1.1];
const QD: [f64; 2] = [0.7, -0.3];
const QDD: [f64; 2] = [0.2, 0.5];

impl Mock {
    fn number(&self, e: &Expr) -> f64 {
        let vars: Vec<Var> = e.vars().into_iter().collect();
        let xs: Vec<f64> = vars.iter().map(|v| self.values[v]).collect();
        compile(e, &vars).unwrap().eval(&xs)
    }
    fn mat(&self, rows: &[Vec<Expr>], f: &dyn Fn(&Expr) -> Expr) -> DMatrix<f64> {
        DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| {
            self.number(&f(&rows[i][j]))
        })
    }
}

impl Builtins for Mock {
    fn dof(&self) -> usize {
        2
    }
    fn signature(&self, name: &str) -> Option<Signature> {
        let r = self.table.get(name)?;
        Some(Signature {
            rows: r.len(),
            cols: r[0].len(),
            args: 0,
            exact: self.exact,
        })
    }
    fn names(&self) -> Vec<String> {
        self.table.keys().map(|k| k.to_string()).collect()
    }
    fn is_parameter(&self, name: &str) -> bool {
        name == "k" || name == "m"
    }
    fn value(&self, var: Var) -> Option<f64> {
        self.values.get(&var).copied()
    }
    fn exact(&self, name: &str, _: &[Arg]) -> Result<Vec<Vec<Expr>>, String> {
        Ok(self.table[name].clone())
    }
    fn numeric(&self, name: &str, _: &[Arg], wrt: &[Var], order: usize) -> Result<Tangent, String> {
        let r = &self.table[name];
        let mut t = Tangent::value(self.mat(r, &|e| e.clone()));
        for &a in wrt.iter().filter(|_| order >= 1) {
            t.first.push(self.mat(r, &|e| e.diff(a)));
        }
        for &a in wrt.iter().filter(|_| order >= 2) {
            for &b in wrt {
                t.second.push(self.mat(r, &|e| e.diff(a).diff(b)));
            }
        }
        Ok(t)
    }
}

/// The infix print of an exact entry (as the report prints it).
fn infix(r: &crate::symbolic::RatFun) -> String {
    r.as_expr()
        .map_or_else(|| r.to_infix(), |e| crate::symbolic::to_notations(e).infix)
}

fn defs(list: &[(&str, &str)]) -> Vec<Definition> {
    list.iter().map(|(k, t)| Definition::new(k, t)).collect()
}

fn run(list: &[(&str, &str)], m: &Mock) -> Vec<Evaluation> {
    evaluate(&defs(list), m).unwrap_or_else(|e| panic!("{e}"))
}

fn err(list: &[(&str, &str)]) -> DefineError {
    evaluate(&defs(list), &mock(Q, QD, QDD, false)).expect_err("an error")
}

/// The numbers of the definition `key`.
fn num(out: &[Evaluation], key: &str) -> DMatrix<f64> {
    out.iter()
        .find(|o| o.key == key)
        .and_then(|o| o.numbers().cloned())
        .unwrap_or_else(|| panic!("no numbers for {key}"))
}

fn close(a: &DMatrix<f64>, b: &DMatrix<f64>, tol: f64) {
    assert_eq!(a.shape(), b.shape(), "{a} vs {b}");
    let d = (a - b).abs().max();
    assert!(d <= tol, "{a} vs {b}: difference {d:e} > {tol:e}");
}

fn hand_m(q: [f64; 2]) -> DMatrix<f64> {
    let c2 = q[1].cos();
    DMatrix::from_row_slice(2, 2, &[3.0 + 2.0 * c2, 1.5 + c2, 1.5 + c2, 1.5])
}

fn hand_tau() -> DVector<f64> {
    let (s2, c1, c12) = (Q[1].sin(), Q[0].cos(), (Q[0] + Q[1]).cos());
    let c = DVector::from_vec(vec![
        -s2 * (QD[1] * QD[1] + 2.0 * QD[0] * QD[1]),
        s2 * QD[0] * QD[0],
    ]);
    let g = DVector::from_vec(vec![20.0 * c1 + 5.0 * c12, 5.0 * c12]);
    hand_m(Q) * DVector::from_vec(QDD.to_vec()) + c + g
}

#[test]
fn tau_in_both_domains_matches_the_hand_model() {
    let list = [
        ("tau", "M*qddot + c + g"),
        ("id", "inverse_dynamics(qddot)"),
        ("fd", "forward_dynamics(tau)"),
    ];
    for exact in [false, true] {
        let out = run(&list, &mock(Q, QD, QDD, exact));
        assert_eq!(out[0].is_exact(), exact);
        let tau = DMatrix::from_column_slice(2, 1, hand_tau().as_slice());
        close(&num(&out, "tau"), &tau, 1e-12);
        close(&num(&out, "id"), &tau, 1e-12);
        close(
            &num(&out, "fd"),
            &DMatrix::from_column_slice(2, 1, &QDD),
            1e-12,
        );
    }
}

/// Central finite difference of definition `key` with respect to q_i.
fn fd(list: &[(&str, &str)], key: &str, i: usize) -> DMatrix<f64> {
    let h = 1e-6;
    let at = |s: f64| {
        let mut q = Q;
        q[i] += s * h;
        num(&run(list, &mock(q, QD, QDD, false)), key)
    };
    (at(1.0) - at(-1.0)) / (2.0 * h)
}

#[test]
fn grad_jacobian_hessian_match_finite_differences() {
    // Exact (H uses no built-in) and numeric-only (norm, J, M) bodies.
    let list = [
        ("H", "sin(q2)^2 + q1*q2^3"),
        ("dH", "grad(H)"),
        ("HH", "hessian(H)"),
        ("w", "sqrt(det(J*J'))"),
        ("dw", "grad(w)"),
        ("Jv", "J"),
        ("Jp", "jacobian(p)"),
        ("K", "qdot'*M*qdot/2"),
        ("dK", "grad(K)"),
        ("n", "norm(M*q)"),
        ("dn", "grad(n)"),
        ("hn", "hessian(n)"),
        ("jv", "jacobian(inv(M)*q)"),
    ];
    let out = run(&list, &mock(Q, QD, QDD, false));
    assert!(out[1].is_exact() && !out[4].is_exact());
    for (f, d) in [("H", "dH"), ("w", "dw"), ("K", "dK"), ("n", "dn")] {
        let fds = DMatrix::from_fn(2, 1, |i, _| fd(&list, f, i)[(0, 0)]);
        close(&num(&out, d), &fds, 1e-7);
    }
    for (f, d) in [("p", "Jp"), ("jvsrc", "jv")] {
        let src = if f == "p" { "p" } else { "inv(M)*q" };
        let l2 = [("x", src)];
        let fds = DMatrix::from_fn(2, 2, |r, i| fd(&l2, "x", i)[(r, 0)]);
        close(&num(&out, d), &fds, 1e-7);
    }
    close(&num(&out, "Jp"), &num(&out, "Jv"), 1e-14);
    for (g, h) in [("dH", "HH"), ("dn", "hn")] {
        let fds = DMatrix::from_fn(2, 2, |r, i| fd(&list, g, i)[(r, 0)]);
        close(&num(&out, h), &fds, 1e-6);
    }
}

fn mat(out: &[Evaluation], key: &str) -> DMatrix<f64> {
    num(out, key)
}

/// The number of singular values of `m` above 1e-10.
fn numeric_rank(m: &DMatrix<f64>) -> usize {
    let svd = m.clone().svd(false, false);
    svd.singular_values.iter().filter(|s| **s > 1e-10).count()
}

#[test]
fn pinv_null_rank_against_the_svd() {
    let list = [
        ("A", "[1, 2, 3; 2, 4, 6.5]"),
        ("B", "[1, 2, 3; 2, 4, 6]"),
        ("P", "pinv(A)"),
        ("PB", "pinv(B)"),
        ("NA", "null(A)"),
        ("NB", "null(B)"),
        ("rA", "rank(A)"),
        ("rB", "rank(B)"),
        ("Jv", "J"),
        ("PJ", "pinv(J)"),
        ("JB", "[J, [1; 1]]"),
        ("NJ", "null(JB)"),
        ("rJ", "rank(JB)"),
        ("W", "diag([1; 2; 3])"),
        ("PW", "pinv(A, W)"),
        ("D", "dls(A, 0.1)"),
    ];
    let out = run(&list, &mock(Q, QD, QDD, false));
    for (a, p) in [("A", "P"), ("B", "PB"), ("Jv", "PJ")] {
        let m = mat(&out, a);
        close(
            &mat(&out, p),
            &m.clone().pseudo_inverse(1e-12).unwrap(),
            1e-10,
        );
    }
    for (a, n, r) in [("A", "NA", "rA"), ("B", "NB", "rB")] {
        let m = mat(&out, a);
        let rank = numeric_rank(&m);
        assert_eq!(mat(&out, r)[(0, 0)] as usize, rank);
        let nb = mat(&out, n);
        assert_eq!(nb.ncols(), 3 - rank);
        assert!((&m * &nb).abs().max() < 1e-12);
        // The exact basis is not normalized: its columns are independent.
        assert_eq!(numeric_rank(&nb), 3 - rank);
    }
    // A numeric null space (J is numeric) is orthonormal.
    let jb = mat(&out, "JB");
    let nj = mat(&out, "NJ");
    assert_eq!(nj.shape(), (3, 1));
    assert!((&jb * &nj).abs().max() < 1e-12);
    close(&(nj.transpose() * &nj), &DMatrix::identity(1, 1), 1e-12);
    assert_eq!(mat(&out, "rJ")[(0, 0)], 2.0);
    let (a, w) = (mat(&out, "A"), mat(&out, "W"));
    let wi = w.clone().try_inverse().unwrap();
    let pw = &wi * a.transpose() * (&a * &wi * a.transpose()).try_inverse().unwrap();
    close(&mat(&out, "PW"), &pw, 1e-12);
    let dls = a.transpose()
        * (&a * a.transpose() + DMatrix::identity(2, 2) * 0.01)
            .try_inverse()
            .unwrap();
    close(&mat(&out, "D"), &dls, 1e-12);
}

/// eig(M) (ascending), svd(J) (descending), norm(J) = σ_max and the Frobenius norm.
fn spectra_against_nalgebra(out: &[Evaluation], m: &DMatrix<f64>, j: &DMatrix<f64>) {
    let mut ev: Vec<f64> = m
        .clone()
        .symmetric_eigen()
        .eigenvalues
        .iter()
        .copied()
        .collect();
    ev.sort_by(f64::total_cmp);
    close(
        &mat(out, "eM"),
        &DMatrix::from_column_slice(2, 1, &ev),
        1e-12,
    );
    let mut sv: Vec<f64> = j
        .clone()
        .svd(false, false)
        .singular_values
        .iter()
        .copied()
        .collect();
    sv.sort_by(|a, b| b.total_cmp(a));
    close(
        &mat(out, "sJ"),
        &DMatrix::from_column_slice(2, 1, &sv),
        1e-12,
    );
    assert!((mat(out, "nJ")[(0, 0)] - sv[0]).abs() < 1e-12);
    assert!((mat(out, "fJ")[(0, 0)] - j.norm()).abs() < 1e-12);
}

#[test]
fn matrix_functions_against_nalgebra() {
    let list = [
        ("Mi", "inv(M)"),
        ("dM", "det(M)"),
        ("tM", "trace(M)"),
        ("eM", "eig(M)"),
        ("sJ", "svd(J)"),
        ("nJ", "norm(J)"),
        ("fJ", "norm(J, 'fro')"),
        ("x", "solve(M, g)"),
        ("mi", "minors([1, 2, 3; 4, 5, 7], 2)"),
        ("dg", "diag(M)"),
        ("I", "eye(2) + zeros(2, 2)"),
        ("s", "subs(sin(q1)*q2, q2, 2)"),
        ("Jt", "J'*J"),
        ("L", "[M, g; g', 1]"),
        ("e", "L(3, 2)"),
        ("pw", "M^2 - M*M"),
    ];
    let m0 = mock(Q, QD, QDD, false);
    let out = run(&list, &m0);
    let m = hand_m(Q);
    let j = m0.mat(&m0.table["J"], &|e| e.clone());
    close(&mat(&out, "Mi"), &m.clone().try_inverse().unwrap(), 1e-12);
    assert!((mat(&out, "dM")[(0, 0)] - m.determinant()).abs() < 1e-12);
    assert!((mat(&out, "tM")[(0, 0)] - m.trace()).abs() < 1e-12);
    spectra_against_nalgebra(&out, &m, &j);
    let g = m0.mat(&m0.table["g"], &|e| e.clone());
    close(
        &mat(&out, "x"),
        &(m.clone().try_inverse().unwrap() * &g),
        1e-12,
    );
    // 2×2 minors of [1 2 3; 4 5 7]: columns (1,2), (1,3), (2,3).
    close(
        &mat(&out, "mi"),
        &DMatrix::from_column_slice(3, 1, &[-3.0, -5.0, -1.0]),
        1e-12,
    );
    close(
        &mat(&out, "dg"),
        &DMatrix::from_column_slice(2, 1, &[m[(0, 0)], m[(1, 1)]]),
        1e-12,
    );
    close(&mat(&out, "I"), &DMatrix::identity(2, 2), 0.0);
    assert!((mat(&out, "s")[(0, 0)] - 2.0 * Q[0].sin()).abs() < 1e-12);
    close(&mat(&out, "Jt"), &(j.transpose() * &j), 1e-12);
    assert_eq!(mat(&out, "e")[(0, 0)], g[(1, 0)]);
    assert!(mat(&out, "pw").abs().max() < 1e-12);
}

#[test]
fn exact_values_print_and_agree_with_numbers() {
    let list = [
        ("H", "sin(q2)^2 + k*q1"),
        ("dH", "grad(H)"),
        ("Mi", "inv(M)"),
        ("d", "det(M)"),
    ];
    let out = run(&list, &mock(Q, QD, QDD, true));
    assert!(out.iter().all(Evaluation::is_exact));
    let dh = out[1].exact().unwrap();
    assert_eq!(infix(&dh.entries[0]), "k");
    // The exact inverse at the state equals the numeric inverse.
    close(&num(&out, "Mi"), &hand_m(Q).try_inverse().unwrap(), 1e-12);
    let d = &out[3].exact().unwrap().entries[0];
    assert!(d.as_expr().is_some(), "det M is a polynomial");
    let text = infix(d);
    assert!(text.contains("cos") || text.contains("c2"), "{text}");
}

#[test]
fn sup_norm_bounds_a_grid_search() {
    let list = [("dg", "jacobian(g)"), ("a", "sup_norm(dg)")];
    let out = run(&list, &mock(Q, QD, QDD, true));
    let bound = num(&out, "a")[(0, 0)];
    assert!(out[1].methods[0].contains("‖B‖₂"), "{:?}", out[1].methods);
    let mut worst = 0.0f64;
    for i in 0..60 {
        for k in 0..60 {
            let q = [i as f64 * 0.105, k as f64 * 0.105];
            let m = mock(q, QD, QDD, false);
            let o = run(&[("dg", "jacobian(g)")], &m);
            worst = worst.max(num(&o, "dg").svd(false, false).singular_values.max());
        }
    }
    assert!(
        bound >= worst - 1e-12,
        "bound {bound} < grid maximum {worst}"
    );
    assert!(
        bound <= 2.0 * worst,
        "bound {bound} is loose against {worst}"
    );
}

#[test]
fn bad_input_names_definition_position_and_shapes() {
    let e = err(&[("x", "inv([1, 2, 3; 4, 5, 6])")]);
    assert_eq!(e.definition, "x");
    assert!(e.message.contains("2×3"), "{e}");
    let e = err(&[("y", "J*[1, 2, 3]")]);
    assert_eq!((e.position, e.column()), (1, 2));
    assert!(
        e.message.contains("2×2") && e.message.contains("1×3"),
        "{e}"
    );
    assert!(err(&[("z", "inv([1, 2; 2, 4])")])
        .message
        .contains("singular"));
    let e = err(&[("a", "b + 1"), ("b", "2")]);
    assert!(e.message.contains("defined later"), "{e}");
    let e = err(&[("a", "b"), ("b", "a")]);
    assert!(e.message.contains("cycle"), "{e}");
    assert!(err(&[("a", "grad(J)")]).message.contains("scalar"));
    assert!(err(&[("M", "1")]).message.contains("reuses the name"));
    let e = err(&[("u", "q + foo")]);
    assert!(
        e.message.contains("unknown name `foo`") && e.column() == 5,
        "{e}"
    );
    for text in ["sqrt(-1)", "1/(q1 - q1)", "ln(0)", "acos(2)"] {
        let e = err(&[("n", text)]);
        assert!(
            !e.to_string().contains("NaN") && !e.to_string().contains("inf"),
            "{e}"
        );
    }
}

#[test]
fn named_states_and_at_references() {
    let list = defs(&[("tau", "M*qddot + c + g"), ("d@s2", "tau - tau@s1")]);
    let states = vec!["s1".to_string(), "s2".to_string()];
    let m1 = mock(Q, QD, QDD, false);
    let m2 = mock([0.0, 0.0], QD, QDD, false);
    let prog = Program::compile(&list, &m1, &states).unwrap();
    let out = prog.evaluate(&[&m1, &m2]).unwrap();
    assert_eq!(out.len(), 3);
    let t1 = out[0].numbers().unwrap().clone();
    let t2 = out[1].numbers().unwrap().clone();
    close(out[2].numbers().unwrap(), &(&t2 - &t1), 1e-12);
    assert_eq!(
        (out[2].state.as_deref(), out[2].name.as_str()),
        (Some("s2"), "d")
    );
    let bad = Program::compile(&defs(&[("x@s3", "1")]), &m1, &states).unwrap_err();
    assert!(bad.message.contains("no state is named `s3`"), "{bad}");
}

#[test]
fn subs_of_an_angle_by_pi_stays_exact() {
    // pi has an exact form inside cos/sin only: g2 = 5 cos(q1 + q2) at q2 = pi/2.
    let out = run(
        &[("sp", "subs(subs(g, q2, pi/2), k, 3)")],
        &mock(Q, QD, QDD, true),
    );
    let sp = out[0].exact().expect("exact");
    let g2 = infix(&sp.entries[1]);
    assert_eq!(g2, "-5*sin(q1)");
    // q2 outside cos/sin as well: q2 cos q2 at q2 = pi is -pi.
    let out = run(
        &[("e", "subs(q2*cos(q2), q2, pi)")],
        &mock(Q, QD, QDD, true),
    );
    assert!((num(&out, "e")[(0, 0)] + std::f64::consts::PI).abs() < 1e-15);
}

#[test]
fn a_rank_is_a_count_reported_as_an_integer() {
    use crate::report::Value;
    use crate::solvers::evaluate::report::{numbers, value};
    let list = [
        ("A", "[1, 2, 3; 2, 4, 6.5]"),
        ("r", "rank(A)"),
        ("twice", "2*rank(A)"),
        ("n", "norm(A)"),
    ];
    let out = run(&list, &mock([0.3, 0.4], [0.0; 2], [0.0; 2], false));
    let get = |k: &str| out.iter().find(|o| o.key == k).unwrap();
    assert!(get("r").count && !get("twice").count && !get("n").count);
    // The SVD says 2: printed as the integer 2, not 2.0000.
    assert_eq!(value(get("r")), Value::Int(2));
    assert!(matches!(value(get("twice")), Value::Scalar(x) if x == 4.0));
    assert!(matches!(value(get("n")), Value::Scalar(_)));
    // At a state too (the numbers of the outcome).
    let at_state = numbers(get("r"), get("r").numbers().unwrap());
    assert_eq!(at_state, Value::Int(2));
}

/// Issue 13, language gaps: an angle symbol (the parameter k, value 2) inside cos/sin
/// stays exact, with numbers and derivatives against the hand formulas; π outside
/// cos/sin is exact and folds into exact angles.
#[test]
fn angle_symbols_and_pi_are_exact() {
    let list = [
        ("h", "k*cos(q1 + k)"),
        ("dk", "grad(h, k)"),
        ("x", "pi*k"),
        ("y", "cos(x/k)"),
        ("z", "subs(q1*sin(q1), q1, pi/2)"),
    ];
    let out = run(&list, &mock(Q, QD, QDD, true));
    assert!(out.iter().all(Evaluation::is_exact));
    let (k, q1) = (2.0f64, Q[0]);
    let one = |x: f64| DMatrix::from_element(1, 1, x);
    close(&num(&out, "h"), &one(k * (q1 + k).cos()), 1e-12);
    let dk = (q1 + k).cos() - k * (q1 + k).sin();
    close(&num(&out, "dk"), &one(dk), 1e-12);
    close(&num(&out, "x"), &one(2.0 * std::f64::consts::PI), 1e-12);
    let exact = |key: &str| match &out.iter().find(|o| o.key == key).unwrap().value {
        super::DefValue::Exact { value, .. } => infix(&value.entries[0]),
        _ => panic!("{key} is exact"),
    };
    assert_eq!(exact("y"), "-1");
    assert_eq!(exact("z"), "1/2*pi");
    assert_eq!(exact("h"), "k*cos(q1 + k)");
}

/// Index ranges read the same entries as single indices; min, max, sign and step take
/// the branch at the value, with derivatives against central differences.
#[test]
fn index_ranges_and_piecewise_functions() {
    let list = [
        ("Mc", "M(:, 2)"),
        ("Mb", "M(1:2, 1:1)"),
        ("mx", "max(q1, q2)^2 + min(q1, 2*q2)"),
        ("dmx", "grad(mx)"),
        ("st", "step(q1 - 1)*q2 + sign(q2) + step(q1)*q1"),
        ("dst", "grad(st)"),
    ];
    let out = run(&list, &mock(Q, QD, QDD, false));
    let m = hand_m(Q);
    close(&num(&out, "Mc"), &m.columns(1, 1).into_owned(), 1e-12);
    close(&num(&out, "Mb"), &m.columns(0, 1).into_owned(), 1e-12);
    // q1 = 0.4 < q2 = 1.1: max = q2, min = q1.
    let want = Q[1] * Q[1] + Q[0];
    close(&num(&out, "mx"), &DMatrix::from_element(1, 1, want), 1e-12);
    close(
        &num(&out, "st"),
        &DMatrix::from_element(1, 1, 1.0 + Q[0]),
        1e-12,
    );
    for (f, d) in [("mx", "dmx"), ("st", "dst")] {
        let fds = DMatrix::from_fn(2, 1, |i, _| fd(&list, f, i)[(0, 0)]);
        close(&num(&out, d), &fds, 1e-7);
    }
    let e = err(&[("x", "grad(max(q1, 0.4))")]);
    assert!(e.to_string().contains("meet"), "{e}");
}
