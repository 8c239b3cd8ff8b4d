//! Printers of [`Expr`] and [`RatFun`]: course text notation, LaTeX, and plain infix.
//!
//! Owns every textual form of a symbolic value:
//! - text (`to_text`): `2 a1 (m3 + m4) q3 c2 - a2 s12 qd1^2`: `c124` = cos(q1 + q2 + q4),
//!   implicit products, rational denominators at the end (`m2 a1^2/2`), terms grouped
//!   by their function of q (harmonic × joint/free-variable monomial) with the
//!   parameter polynomial in parentheses after its common rational and monomial factor;
//! - LaTeX (`to_latex`): the same grouping with `c_{12}`, `\dot q_{1}`, `\frac{1}{2}`,
//!   `\sqrt{2}`, `K_{P1}`, `d_{c3}`;
//! - infix (`to_infix`): `2*a1*m3*q3*cos(q2) - sqrt(2)/2*qd1`, explicit `*` and `^`,
//!   one term at a time; it parses back through [`crate::problem::expr::parse`] and
//!   [`super::convert`] to the identical expression (SymPy's `parse_expr` reads it with
//!   the `convert_xor` transformation).
//!
//! Order is by variable names, never by interning order, so output is deterministic.

use num_bigint::BigInt;
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Signed, Zero};
use std::cmp::Ordering;

use super::expr::{Expr, Freq, Harmonic, Key, Monomial, Var, VarKind};
use super::number::Number;
use super::ratfun::RatFun;

/// Options of the course text notation.
#[derive(Clone, Debug, Default)]
pub struct TextOptions {
    /// Velocities and accelerations as `q̇1`, `q̈1` instead of `qd1`, `qdd1`.
    pub unicode_dots: bool,
}

/// Course text notation with default options.
pub fn to_text(e: &Expr) -> String {
    to_text_with(e, &TextOptions::default())
}

/// Course text notation.
pub fn to_text_with(e: &Expr, opts: &TextOptions) -> String {
    grouped(e, &Text(opts.clone()))
}

/// LaTeX (math mode, no delimiters).
pub fn to_latex(e: &Expr) -> String {
    grouped(e, &Latex)
}

/// Plain infix that [`crate::problem::expr::parse`] and SymPy read back.
pub fn to_infix(e: &Expr) -> String {
    let mut terms: Vec<_> = e.terms().collect();
    terms.sort_by_cached_key(|t| term_key(t.0));
    let mut out = String::new();
    for (i, ((m, h), c)) in terms.into_iter().enumerate() {
        let (neg, c) = split_sign(c);
        out.push_str(match (i, neg) {
            (0, false) => "",
            (0, true) => "-",
            (_, false) => " + ",
            (_, true) => " - ",
        });
        let mut factors: Vec<String> = sorted_factors(m)
            .into_iter()
            .map(|(v, e)| pow_infix(&v.name(), e))
            .collect();
        if let Some(h) = harmonic_infix(h) {
            factors.push(h);
        }
        if !c.is_one() || factors.is_empty() {
            factors.insert(0, c.to_string());
        }
        out.push_str(&factors.join("*"));
    }
    if out.is_empty() {
        out.push('0');
    }
    out
}

impl RatFun {
    /// Text notation: `num` or `(num)/(den)`.
    pub fn to_text(&self) -> String {
        self.print(to_text, |n, d| format!("({n})/({d})"))
    }
    /// LaTeX: `\frac{num}{den}`.
    pub fn to_latex(&self) -> String {
        self.print(to_latex, |n, d| format!("\\frac{{{n}}}{{{d}}}"))
    }
    /// Infix: `(num)/(den)`, re-parseable with [`super::convert::to_ratfun`].
    pub fn to_infix(&self) -> String {
        self.print(to_infix, |n, d| format!("({n})/({d})"))
    }

    fn print(&self, f: fn(&Expr) -> String, frac: fn(String, String) -> String) -> String {
        match self.as_expr() {
            Some(e) => f(e),
            None => frac(f(&self.num), f(&self.den)),
        }
    }
}

impl std::fmt::Display for Expr {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&to_text(self))
    }
}

impl std::fmt::Display for RatFun {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.to_text())
    }
}

// --- ordering ---

fn sorted_factors(m: &Monomial) -> Vec<(Var, u32)> {
    let mut f = m.factors().to_vec();
    f.sort_by_cached_key(|(v, _)| v.kind());
    f
}

fn display_key(m: &Monomial) -> Vec<(VarKind, u32)> {
    let mut f: Vec<_> = m.factors().iter().map(|&(v, e)| (v.kind(), e)).collect();
    f.sort();
    f
}

/// The sort key of a term's display order (see [`term_order`]); sorting by cached
/// keys avoids rebuilding them (and looking up variable names) at every comparison.
pub(crate) type TermKey = (bool, Option<Freq>, u8, Vec<(VarKind, u32)>);

/// The display sort key of a term.
pub(crate) fn term_key(k: &Key) -> TermKey {
    let (rank, freq) = match &k.1 {
        Harmonic::One => (0, None),
        Harmonic::Cos(f) => (1, Some(f.clone())),
        Harmonic::Sin(f) => (2, Some(f.clone())),
    };
    (rank > 0, freq, rank, display_key(&k.0))
}

/// Display order of terms: constant harmonic first, then by frequency (cos before
/// sin), then by monomial (variables compared by kind and name).
pub(crate) fn term_order(a: &Key, b: &Key) -> Ordering {
    term_key(a).cmp(&term_key(b))
}

// --- styles ---

trait Style {
    fn var(&self, v: Var) -> String;
    fn pow(&self, base: String, e: u32) -> String;
    fn harmonic(&self, h: &Harmonic) -> Option<String>;
    /// (text before the factors, text after them) for a positive coefficient.
    fn coef(&self, c: &Number, has_factors: bool) -> (String, String);
    fn paren(&self, s: &str) -> String;
}

struct Text(TextOptions);
struct Latex;

impl Style for Text {
    fn var(&self, v: Var) -> String {
        match (v.kind(), self.0.unicode_dots) {
            (VarKind::Qd(i), true) => format!("q\u{307}{i}"),
            (VarKind::Qdd(i), true) => format!("q\u{308}{i}"),
            _ => v.name(),
        }
    }
    fn pow(&self, base: String, e: u32) -> String {
        if e == 1 {
            base
        } else {
            format!("{base}^{e}")
        }
    }
    fn harmonic(&self, h: &Harmonic) -> Option<String> {
        let (f, k) = match h {
            Harmonic::One => return None,
            Harmonic::Cos(k) => ("c", k),
            Harmonic::Sin(k) => ("s", k),
        };
        if let Some(ix) = unit_indices(k) {
            return Some(format!("{f}{ix}"));
        }
        let name = if f == "c" { "cos" } else { "sin" };
        Some(format!(
            "{name}({})",
            angle_text(k, " ", |j| format!("q{j}"))
        ))
    }
    fn coef(&self, c: &Number, has_factors: bool) -> (String, String) {
        let (num, den) = common_denominator(c);
        let lead = numerator_text(&num, "sqrt(", ")", "(", ")");
        let lead = if lead == "1" && has_factors {
            String::new()
        } else {
            lead
        };
        let trail = if den.is_one() {
            String::new()
        } else {
            format!("/{den}")
        };
        (lead, trail)
    }
    fn paren(&self, s: &str) -> String {
        format!("({s})")
    }
}

impl Style for Latex {
    fn var(&self, v: Var) -> String {
        match v.kind() {
            VarKind::Q(i) => format!("q_{{{i}}}"),
            VarKind::Qd(i) => format!("\\dot q_{{{i}}}"),
            VarKind::Qdd(i) => format!("\\ddot q_{{{i}}}"),
            VarKind::Param(s) | VarKind::Free(s) => latex_name(&s),
        }
    }
    fn pow(&self, base: String, e: u32) -> String {
        if e == 1 {
            base
        } else {
            format!("{base}^{{{e}}}")
        }
    }
    fn harmonic(&self, h: &Harmonic) -> Option<String> {
        let (f, k) = match h {
            Harmonic::One => return None,
            Harmonic::Cos(k) => ("c", k),
            Harmonic::Sin(k) => ("s", k),
        };
        if let Some(ix) = unit_indices(k) {
            return Some(format!("{f}_{{{ix}}}"));
        }
        let name = if f == "c" { "\\cos" } else { "\\sin" };
        Some(format!(
            "{name}({})",
            angle_text(k, " ", |j| format!("q_{{{j}}}"))
        ))
    }
    fn coef(&self, c: &Number, has_factors: bool) -> (String, String) {
        let (num, den) = common_denominator(c);
        let lead = numerator_text(&num, "\\sqrt{", "}", "\\left(", "\\right)");
        if den.is_one() {
            let lead = if lead == "1" && has_factors {
                String::new()
            } else {
                lead
            };
            (lead, String::new())
        } else {
            (format!("\\frac{{{lead}}}{{{den}}}"), String::new())
        }
    }
    fn paren(&self, s: &str) -> String {
        format!("\\left({s}\\right)")
    }
}

/// `124` when k = e1 + e2 + e4 with all indices < 10.
fn unit_indices(k: &Freq) -> Option<String> {
    k.pairs()
        .iter()
        .all(|&(j, c)| c == 1 && j < 10)
        .then(|| k.pairs().iter().map(|p| p.0.to_string()).collect())
}

/// `q2 - q4`, `2 q1 + q3` (sep between coefficient and name).
fn angle_text(k: &Freq, sep: &str, name: impl Fn(u16) -> String) -> String {
    let mut s = String::new();
    for (i, &(j, c)) in k.pairs().iter().enumerate() {
        s.push_str(match (i, c < 0) {
            (0, false) => "",
            (0, true) => "-",
            (_, false) => " + ",
            (_, true) => " - ",
        });
        if c.abs() != 1 {
            s.push_str(&format!("{}{sep}", c.abs()));
        }
        s.push_str(&name(j));
    }
    s
}

fn harmonic_infix(h: &Harmonic) -> Option<String> {
    let (f, k) = match h {
        Harmonic::One => return None,
        Harmonic::Cos(k) => ("cos", k),
        Harmonic::Sin(k) => ("sin", k),
    };
    Some(format!("{f}({})", angle_text(k, "*", |j| format!("q{j}"))))
}

fn pow_infix(base: &str, e: u32) -> String {
    if e == 1 {
        base.to_string()
    } else {
        format!("{base}^{e}")
    }
}

/// c = sign · |c| with the leading part of |c| positive.
fn split_sign(c: &Number) -> (bool, Number) {
    if c.leading_sign() < 0 {
        (true, -c)
    } else {
        (false, c.clone())
    }
}

/// c = num / den with integer parts in num and den > 0 their common denominator.
fn common_denominator(c: &Number) -> (Vec<(u64, BigInt)>, BigInt) {
    let parts = c.parts();
    let den = parts
        .iter()
        .fold(BigInt::one(), |d, (_, q)| d.lcm(q.denom()));
    let num = parts
        .into_iter()
        .map(|(r, q)| (r, (q * BigRational::from_integer(den.clone())).to_integer()))
        .collect();
    (num, den)
}

fn numerator_text(num: &[(u64, BigInt)], sq0: &str, sq1: &str, p0: &str, p1: &str) -> String {
    let part = |r: u64, n: &BigInt| match (r == 1, n.is_one()) {
        (true, _) => n.to_string(),
        (false, true) => format!("{sq0}{r}{sq1}"),
        (false, false) => format!("{n} {sq0}{r}{sq1}"),
    };
    if num.len() == 1 {
        return part(num[0].0, &num[0].1);
    }
    let mut s = String::new();
    for (i, (r, n)) in num.iter().enumerate() {
        if i > 0 {
            s.push_str(if n.is_negative() { " - " } else { " + " });
        } else if n.is_negative() {
            s.push('-');
        }
        s.push_str(&part(*r, &n.abs()));
    }
    format!("{p0}{s}{p1}")
}

fn latex_name(name: &str) -> String {
    const GREEK: &[&str] = &[
        "alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa",
        "lambda", "mu", "nu", "xi", "pi", "rho", "sigma", "tau", "phi", "chi", "psi", "omega",
        "Gamma", "Delta", "Theta", "Lambda", "Xi", "Pi", "Sigma", "Phi", "Psi", "Omega",
    ];
    let base = |b: &str| {
        if GREEK.contains(&b) {
            format!("\\{b}")
        } else if b.chars().count() <= 1 {
            b.to_string()
        } else {
            format!("\\mathit{{{b}}}")
        }
    };
    if let Some((b, sub)) = name.split_once('_') {
        return format!("{}_{{{sub}}}", base(b));
    }
    match name.find(|c: char| c.is_ascii_digit()) {
        Some(0) | None => base(name),
        Some(p) => {
            let (b, sub) = name.split_at(p);
            if b == "dc" {
                format!("d_{{c{sub}}}")
            } else {
                format!("{}_{{{sub}}}", base(b))
            }
        }
    }
}

// --- grouped sums (text and LaTeX) ---

fn product(st: &dyn Style, c: &Number, factors: Vec<String>) -> String {
    let (lead, trail) = st.coef(c, !factors.is_empty());
    let mut parts = Vec::new();
    if !lead.is_empty() {
        parts.push(lead);
    }
    parts.extend(factors);
    format!("{}{trail}", parts.join(" "))
}

fn monomial_factors(st: &dyn Style, m: &Monomial) -> Vec<String> {
    sorted_factors(m)
        .into_iter()
        .map(|(v, e)| st.pow(st.var(v), e))
        .collect()
}

/// Plain sum, one term at a time, in display order: `(negative?, text)` per term.
fn flat_terms(st: &dyn Style, e: &Expr) -> Vec<(bool, String)> {
    let mut terms: Vec<_> = e.terms().collect();
    terms.sort_by_cached_key(|t| term_key(t.0));
    terms
        .into_iter()
        .map(|((m, h), c)| {
            let (neg, c) = split_sign(c);
            let mut f = monomial_factors(st, m);
            f.extend(st.harmonic(h));
            (neg, product(st, &c, f))
        })
        .collect()
}

fn join_terms(terms: Vec<(bool, String)>) -> String {
    let mut s = String::new();
    for (i, (neg, t)) in terms.into_iter().enumerate() {
        s.push_str(match (i, neg) {
            (0, false) => "",
            (0, true) => "-",
            (_, false) => " + ",
            (_, true) => " - ",
        });
        s.push_str(&t);
    }
    if s.is_empty() {
        s.push('0');
    }
    s
}

/// The positive rational content of a polynomial with rational coefficients
/// (gcd of numerators / lcm of denominators), else 1.
fn rational_content(e: &Expr) -> BigRational {
    let mut num = BigInt::zero();
    let mut den = BigInt::one();
    for (_, c) in e.terms() {
        let Some(q) = c.as_rational() else {
            return BigRational::one();
        };
        num = num.gcd(q.numer());
        den = den.lcm(q.denom());
    }
    if num.is_zero() {
        BigRational::one()
    } else {
        BigRational::new(num, den)
    }
}

fn grouped(e: &Expr, st: &dyn Style) -> String {
    let mut groups = e.split(Var::is_param);
    let key = |o: &Expr| o.terms().next().map(|(k, _)| k.clone()).unwrap();
    groups.sort_by_cached_key(|g| term_key(&key(&g.0)));
    let mut out = Vec::new();
    for (outer, inner) in groups {
        let (m, h) = key(&outer);
        let mut outer_factors = monomial_factors(st, &m);
        outer_factors.extend(st.harmonic(&h));
        if inner.len() == 1 {
            let ((im, _), c) = inner.terms().next().unwrap();
            let (neg, c) = split_sign(c);
            let mut f = monomial_factors(st, im);
            f.extend(outer_factors);
            out.push((neg, product(st, &c, f)));
            continue;
        }
        if outer_factors.is_empty() {
            out.extend(flat_terms(st, &inner)); // the constant part, term by term
            continue;
        }
        // c · g · (rest) · outer, with rest's display-first coefficient positive.
        let g = inner.monomial_content();
        let content = rational_content(&inner);
        let rest = inner.div_monomial(&g).expect("content divides");
        let mut rest_terms: Vec<_> = rest.terms().collect();
        rest_terms.sort_by_cached_key(|t| term_key(t.0));
        let neg = rest_terms[0].1.leading_sign() < 0;
        let mut scale = content.recip();
        if neg {
            scale = -scale;
        }
        let rest = rest.scale_rational(&scale);
        let mut f = monomial_factors(st, &g);
        f.push(st.paren(&join_terms(flat_terms(st, &rest))));
        f.extend(outer_factors);
        out.push((neg, product(st, &Number::rational(content), f)));
    }
    join_terms(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::symbolic::convert::{parse_expr, Symbols};

    fn ex(s: &str) -> Expr {
        parse_expr(s, &Symbols::default()).unwrap()
    }

    #[test]
    fn course_text_notation() {
        assert_eq!(to_text(&ex("cos(q1 + q2 + q4)")), "c124");
        assert_eq!(to_text(&ex("sin(q2 - q4)")), "sin(q2 - q4)");
        assert_eq!(to_text(&ex("sin(2*q1)")), "sin(2 q1)");
        assert_eq!(to_text(&ex("cos(q1 + q10)")), "cos(q1 + q10)");
        assert_eq!(to_text(&ex("(m3 + m4)*q3^2")), "(m3 + m4) q3^2");
        assert_eq!(
            to_text(&ex("2*a1*(m3 + m4)*q3*cos(q2) - 2*a1*dc3*m3*cos(q2)")),
            "-2 a1 dc3 m3 c2 + 2 a1 (m3 + m4) q3 c2"
        );
        assert_eq!(to_text(&ex("I1 + a1^2*m2 + m2*a1^2/2")), "I1 + 3 a1^2 m2/2");
        assert_eq!(to_text(&ex("-qd1^2*sin(q2)*a2")), "-a2 qd1^2 s2");
        assert_eq!(to_text(&ex("sqrt(2)/2*qd1")), "sqrt(2) qd1/2");
        assert_eq!(to_text(&ex("cos(pi/12)")), "(sqrt(2) + sqrt(6))/4");
        assert_eq!(to_text(&ex("1/2")), "1/2");
        assert_eq!(to_text(&Expr::zero()), "0");
        assert_eq!(to_text(&ex("-(a - b)*q1")), "-(a - b) q1");
        let opts = TextOptions { unicode_dots: true };
        assert_eq!(to_text_with(&ex("qd1*qdd2"), &opts), "q\u{307}1 q\u{308}2");
    }

    #[test]
    fn latex_notation() {
        assert_eq!(to_latex(&ex("cos(q1 + q2)")), "c_{12}");
        assert_eq!(to_latex(&ex("qd1 * qdd2")), "\\dot q_{1} \\ddot q_{2}");
        assert_eq!(to_latex(&ex("q3^2")), "q_{3}^{2}");
        assert_eq!(to_latex(&ex("sqrt(2)")), "\\sqrt{2}");
        assert_eq!(to_latex(&ex("m2/2")), "\\frac{1}{2} m_{2}");
        assert_eq!(
            to_latex(&ex("K_P1 + dc3 + alpha")),
            "K_{P1} + \\alpha + d_{c3}"
        );
        assert_eq!(
            to_latex(&ex("(m3 + m4)*sin(q1 - q2)")),
            "\\left(m_{3} + m_{4}\\right) \\sin(q_{1} - q_{2})"
        );
    }

    #[test]
    fn infix_notation() {
        assert_eq!(
            to_infix(&ex(
                "I1 + a1^2*m2 + 2*a1*m3*q3*cos(q2) - dc4*m4*sin(q2 + q4) + sqrt(2)/2*qd1"
            )),
            "I1 + a1^2*m2 + sqrt(2)/2*qd1 + 2*a1*m3*q3*cos(q2) - dc4*m4*sin(q2 + q4)"
        );
        assert_eq!(to_infix(&ex("-cos(2*q1 - q3)/3")), "-1/3*cos(2*q1 - q3)");
        assert_eq!(to_infix(&ex("cos(pi/12)*x")), "(sqrt(2)/4 + sqrt(6)/4)*x");
    }

    #[test]
    fn ratfun_printing() {
        let r = RatFun::new(ex("m3*dc3"), ex("m3 + m4")).unwrap();
        assert_eq!(r.to_text(), "(dc3 m3)/(m3 + m4)");
        assert_eq!(r.to_latex(), "\\frac{d_{c3} m_{3}}{m_{3} + m_{4}}");
        assert_eq!(r.to_infix(), "(dc3*m3)/(m3 + m4)");
    }
}
