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
            &|name, e| {
                if e == 2 {
                    name.to_string()
                } else if e % 2 == 0 {
                    format!("{name}{}", superscript(e / 2))
                } else {
                    format!("{name}^({e}/2)")
                }
            },
            "·",
        )
    }

    /// Infix that the expression grammar reads back: `m*l^2`, `1/l`.
    pub fn infix(&self) -> String {
        self.render(
            &|name, e| {
                if e == 2 {
                    name.to_string()
                } else if e % 2 == 0 {
                    format!("{name}^{}", e / 2)
                } else {
                    format!("{name}^({e}/2)")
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

    fn render(&self, term: &dyn Fn(&str, i32) -> String, times: &str) -> String {
        match self {
            Factor::NotMonomial => "(not a monomial)".into(),
            Factor::Monomial(m) => {
                // Conventional order: masses before lengths (m·l², as the course writes).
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
        }
    }
}

fn superscript(n: i32) -> String {
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    n.to_string()
        .chars()
        .map(|c| DIGITS[c.to_digit(10).unwrap_or(0) as usize])
        .collect()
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

    /// The printed order (masses first, then by name) is the order of the former sort
    /// key, which copied each name into a String per comparison.
    #[test]
    fn names_sort_as_with_owned_keys() {
        let pool = [
            "m", "m1", "m2", "l", "l1", "a", "mu", "I", "g0", "k", "M", "x_m",
        ];
        let mut s = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..500 {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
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
