//! Parametric factors: a monomial in the free symbols (`m·l²`, `1/l`, `√(g0/l)`) that
//! multiplies a result's numbers, as the official solutions print `τ = m l · (…)`.

use crate::symbolic::grammar::{self as expr, Ast};
use std::collections::BTreeMap;

/// A monomial Π sᵢ^(pᵢ/2) in the free symbols (exponents in halves), or the statement
/// that a result is not such a monomial.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Factor {
    /// Symbol → exponent in halves (`m·l²` is {m: 2, l: 4}); empty is 1.
    Monomial(BTreeMap<String, i32>),
    /// The result depends on the symbols in another way; numbers are at all symbols = 1.
    NotMonomial,
}

impl Factor {
    pub fn one() -> Self {
        Factor::Monomial(BTreeMap::new())
    }

    pub fn is_one(&self) -> bool {
        matches!(self, Factor::Monomial(m) if m.is_empty())
    }

    /// Exponents as numbers (`{l: 1.0, m: 1.0}`), for JSON.
    pub fn exponents(&self) -> Option<BTreeMap<String, f64>> {
        match self {
            Factor::Monomial(m) => Some(
                m.iter()
                    .map(|(k, v)| (k.clone(), *v as f64 / 2.0))
                    .collect(),
            ),
            Factor::NotMonomial => None,
        }
    }

    /// From exponents in halves, dropping zeros.
    pub fn from_halves(m: BTreeMap<String, i32>) -> Self {
        Factor::Monomial(m.into_iter().filter(|(_, v)| *v != 0).collect())
    }

    /// Reads a factor written in a problem or answers file: `"m*l^2"`, `"1/l"`,
    /// `"sqrt(g0/l)"`.
    pub fn parse(text: &str) -> Result<Factor, String> {
        let ast = expr::parse(text).map_err(|e| e.to_string())?;
        let mut m = BTreeMap::new();
        collect(&ast, 2, &mut m)?;
        Ok(Factor::from_halves(m))
    }

    /// Plain text: `m·l²`, `1/l`, `m/l`, `1/(m·l²)`, `l^(1/2)`.
    pub fn text(&self) -> String {
        self.render(
            &|out, name, e| {
                out.push_str(name);
                match e {
                    2 => {}
                    e if e % 2 == 0 => superscript(out, e / 2),
                    e => push_fmt(out, format_args!("^({e}/2)")),
                }
            },
            "·",
        )
    }

    /// Infix that the expression grammar reads back: `m*l^2`, `1/l`.
    pub fn infix(&self) -> String {
        self.render(
            &|out, name, e| {
                out.push_str(name);
                match e {
                    2 => {}
                    e if e % 2 == 0 => push_fmt(out, format_args!("^{}", e / 2)),
                    e => push_fmt(out, format_args!("^({e}/2)")),
                }
            },
            "*",
        )
    }

    /// LaTeX: `m\,l^{2}`, `\frac{1}{l}`.
    pub fn latex(&self) -> String {
        match self {
            Factor::NotMonomial => String::new(),
            Factor::Monomial(m) => {
                let part = |sign: i32| {
                    m.iter()
                        .filter(|(_, e)| e.signum() == sign)
                        .map(|(n, e)| {
                            let e = e.abs();
                            if e == 2 {
                                n.clone()
                            } else if e % 2 == 0 {
                                format!("{n}^{{{}}}", e / 2)
                            } else {
                                format!("{n}^{{{e}/2}}")
                            }
                        })
                        .collect::<Vec<_>>()
                        .join("\\,")
                };
                let (num, den) = (part(1), part(-1));
                match (num.is_empty(), den.is_empty()) {
                    (true, true) => String::new(),
                    (false, true) => num,
                    (true, false) => format!("\\frac{{1}}{{{den}}}"),
                    (false, false) => format!("\\frac{{{num}}}{{{den}}}"),
                }
            }
        }
    }

    /// The numerator's powers joined by `times`, then `/` and the denominator's (in
    /// parentheses when there are several), each written by `term(out, name, halves)`;
    /// masses before lengths (m·l², as the course writes), each group by name.
    fn render(&self, term: &dyn Fn(&mut String, &str, i32), times: &str) -> String {
        let Factor::Monomial(m) = self else {
            return "(not a monomial)".into();
        };
        // The printed order: names starting with `m`, then the others, each by name (the
        // map's order).
        let ordered = || {
            let masses = m.iter().filter(|(n, _)| n.starts_with('m'));
            masses.chain(m.iter().filter(|(n, _)| !n.starts_with('m')))
        };
        let mut out = String::new();
        let mut numerator = false;
        for (n, e) in ordered().filter(|(_, e)| **e > 0) {
            if numerator {
                out.push_str(times);
            }
            numerator = true;
            term(&mut out, n, *e);
        }
        if !numerator {
            out.push('1');
        }
        let den = || ordered().filter(|(_, e)| **e < 0);
        match den().count() {
            0 => {}
            1 => {
                out.push('/');
                den().for_each(|(n, e)| term(&mut out, n, -e));
            }
            _ => {
                out.push_str("/(");
                for (i, (n, e)) in den().enumerate() {
                    if i > 0 {
                        out.push_str(times);
                    }
                    term(&mut out, n, -e);
                }
                out.push(')');
            }
        }
        out
    }
}

/// Appends formatted text to `out` (writing to a String cannot fail).
fn push_fmt(out: &mut String, args: std::fmt::Arguments) {
    use std::fmt::Write as _;
    let _ = out.write_fmt(args);
}

/// Appends `n` in superscript digits (`²`, `¹²`).
fn superscript(out: &mut String, n: i32) {
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    out.extend(
        n.to_string()
            .chars()
            .map(|c| DIGITS[c.to_digit(10).unwrap_or(0) as usize]),
    );
}

/// Adds `weight` (in halves) × the exponents of `ast` into `m`.
fn collect(ast: &Ast, weight: i32, m: &mut BTreeMap<String, i32>) -> Result<(), String> {
    match ast {
        Ast::Num(v, _) if *v == 1.0 => Ok(()),
        Ast::Sym(s) => {
            *m.entry(s.clone()).or_default() += weight;
            Ok(())
        }
        Ast::Mul(a, b) => {
            collect(a, weight, m)?;
            collect(b, weight, m)
        }
        Ast::Div(a, b) => {
            collect(a, weight, m)?;
            collect(b, -weight, m)
        }
        Ast::Pow(a, b) => {
            let e = b
                .eval(&|_| None)
                .map_err(|_| "exponents must be numbers".to_string())?;
            let w = e * weight as f64;
            if (w - w.round()).abs() > 1e-9 {
                return Err("exponents must be multiples of 1/2".into());
            }
            collect(a, w.round() as i32, m)
        }
        Ast::Call(f, args) if f == "sqrt" => {
            if weight % 2 != 0 {
                return Err("nested square roots are not supported".into());
            }
            collect(&args[0], weight / 2, m)
        }
        _ => Err("a factor is a product of powers of symbols, e.g. \"m*l^2\" or \"1/l\"".into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// xorshift64: the next of a reproducible sequence of pseudo-random numbers.
    fn next(s: &mut u64) -> u64 {
        *s ^= *s << 13;
        *s ^= *s >> 7;
        *s ^= *s << 17;
        *s
    }

    /// The printed order (masses first, then by name) is the order of the former sort
    /// key, which copied each name into a String per comparison.
    #[test]
    fn names_sort_as_with_owned_keys() {
        let pool = [
            "m", "m1", "m2", "l", "l1", "a", "mu", "I", "g0", "k", "M", "x_m",
        ];
        let mut s = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..500 {
            let s = next(&mut s);
            let m: BTreeMap<String, i32> = pool
                .iter()
                .enumerate()
                .filter(|(i, _)| s >> (i * 2) & 3 != 0)
                .map(|(i, n)| (n.to_string(), (s >> (i * 3 + 20) & 7) as i32 - 3))
                .collect();
            let mut old: Vec<&String> = m.keys().collect();
            old.sort_by_key(|n| (!n.starts_with('m'), n.to_string()));
            let mut new: Vec<&String> = m.keys().collect();
            new.sort_by_key(|n| (!n.starts_with('m'), *n));
            assert_eq!(old, new);
        }
    }

    /// The former renderer (a string per term, joined), the reference of the one that
    /// writes into one string.
    fn old_render(f: &Factor, times: &str, infix: bool) -> String {
        let term = |name: &str, e: i32| {
            const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
            if e == 2 {
                name.to_string()
            } else if e % 2 == 0 && infix {
                format!("{name}^{}", e / 2)
            } else if e % 2 == 0 {
                let sup: String = (e / 2)
                    .to_string()
                    .chars()
                    .map(|c| DIGITS[c.to_digit(10).unwrap_or(0) as usize])
                    .collect();
                format!("{name}{sup}")
            } else {
                format!("{name}^({e}/2)")
            }
        };
        let Factor::Monomial(m) = f else {
            return "(not a monomial)".into();
        };
        let mut names: Vec<&String> = m.keys().collect();
        names.sort_by_key(|n| (!n.starts_with('m'), *n));
        let num: Vec<String> = names
            .iter()
            .filter(|n| m[**n] > 0)
            .map(|n| term(n, m[*n]))
            .collect();
        let den: Vec<String> = names
            .iter()
            .filter(|n| m[**n] < 0)
            .map(|n| term(n, -m[*n]))
            .collect();
        let num_s = if num.is_empty() {
            "1".to_string()
        } else {
            num.join(times)
        };
        match den.len() {
            0 => num_s,
            1 => format!("{num_s}/{}", den[0]),
            _ => format!("{num_s}/({})", den.join(times)),
        }
    }

    #[test]
    fn text_and_infix_are_the_former_renderer_s() {
        let pool = ["m", "m1", "l", "l1", "a", "mu", "I", "g0", "M", "x_m"];
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..2000 {
            // A quarter of the names, each with halves from -24 to 24 (zeros dropped, as
            // from_halves does).
            let mut m = BTreeMap::new();
            for n in pool {
                let r = next(&mut seed);
                if r & 3 == 0 {
                    m.insert(n.to_string(), ((r >> 8) % 49) as i32 - 24);
                }
            }
            let f = Factor::from_halves(m);
            assert_eq!(f.text(), old_render(&f, "·", false), "{f:?}");
            assert_eq!(f.infix(), old_render(&f, "*", true), "{f:?}");
        }
        let not = Factor::NotMonomial;
        assert_eq!(not.text(), old_render(&not, "·", false));
        assert_eq!(not.infix(), old_render(&not, "*", true));
    }

    #[test]
    fn parse_and_print() {
        let f = Factor::parse("m*l^2").unwrap();
        assert_eq!(f.text(), "m·l²");
        assert_eq!(f.infix(), "m*l^2");
        assert_eq!(Factor::parse("1/l").unwrap().text(), "1/l");
        assert_eq!(
            Factor::parse("l^-1").unwrap(),
            Factor::parse("1/l").unwrap()
        );
        assert_eq!(Factor::parse("m*l").unwrap().text(), "m·l");
        assert_eq!(
            Factor::parse("sqrt(g/l)").unwrap().text(),
            "g^(1/2)/l^(1/2)"
        );
        assert_eq!(Factor::parse("1/(m*l^2)").unwrap().text(), "1/(m·l²)");
        assert_eq!(Factor::parse("m/l").unwrap().latex(), "\\frac{m}{l}");
        assert!(Factor::parse("2*m").is_err());
        assert!(Factor::parse("1").unwrap().is_one());
    }
}
