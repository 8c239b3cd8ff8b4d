//! The sign of an expression over every admissible value of its symbols: what can be
//! decided about `m*l^2/12` or `I - 10` without choosing numbers, from the declared signs
//! (`positive = true`) and the values the file gives.
//!
//! A [`Signs`] is the set of signs an expression can take (negative, zero, positive).
//! The rules are sound and conservative: the set always contains every sign the
//! expression takes, and may contain more (`I - 10` with `I > 0` is "any sign").

use crate::symbolic::grammar::Ast;

/// A set of possible signs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Signs {
    pub neg: bool,
    pub zero: bool,
    pub pos: bool,
}

impl Signs {
    /// Any sign: nothing is known.
    pub const ANY: Signs = Signs::new(true, true, true);
    /// Strictly positive.
    pub const POS: Signs = Signs::new(false, false, true);
    pub const ZERO: Signs = Signs::new(false, true, false);
    pub const NEG: Signs = Signs::new(true, false, false);
    /// No value at all (an expression that is undefined everywhere).
    const NONE: Signs = Signs::new(false, false, false);

    const fn new(neg: bool, zero: bool, pos: bool) -> Self {
        Signs { neg, zero, pos }
    }

    /// The sign of one number.
    pub fn of(x: f64) -> Signs {
        if x > 0.0 {
            Signs::POS
        } else if x < 0.0 {
            Signs::NEG
        } else if x == 0.0 {
            Signs::ZERO
        } else {
            Signs::ANY
        }
    }

    fn union(self, o: Signs) -> Signs {
        Signs::new(self.neg || o.neg, self.zero || o.zero, self.pos || o.pos)
    }

    fn flip(self) -> Signs {
        Signs::new(self.pos, self.zero, self.neg)
    }

    fn members(self) -> impl Iterator<Item = i8> {
        [(self.neg, -1), (self.zero, 0), (self.pos, 1)]
            .into_iter()
            .filter(|(m, _)| *m)
            .map(|(_, s)| s)
    }

    fn single(s: i8) -> Signs {
        Signs::of(f64::from(s))
    }

    /// Every value is ≥ 0.
    pub fn non_negative(self) -> bool {
        !self.neg
    }

    /// Every value is > 0.
    pub fn positive(self) -> bool {
        !self.neg && !self.zero
    }

    /// Every value is < 0 (and there is one).
    pub fn negative(self) -> bool {
        self.neg && !self.zero && !self.pos
    }
}

/// Sum: (+) + (+) = (+), (+) + (0) = (+), (+) + (−) = any sign, ...
fn add(a: Signs, b: Signs) -> Signs {
    let mut out = Signs::NONE;
    for x in a.members() {
        for y in b.members() {
            out = out.union(match (x, y) {
                (0, s) | (s, 0) => Signs::single(s),
                (x, y) if x == y => Signs::single(x),
                _ => Signs::ANY,
            });
        }
    }
    out
}

/// Product (and quotient, with a divisor that is never zero).
fn mul(a: Signs, b: Signs) -> Signs {
    let mut out = Signs::NONE;
    for x in a.members() {
        for y in b.members() {
            out = out.union(Signs::single(x * y));
        }
    }
    out
}

/// `x^y`: an even integer exponent gives ≥ 0, an odd one keeps the sign, a positive base
/// stays positive.
fn pow(base: Signs, exp: &Ast) -> Signs {
    let constant = exp.symbols().is_empty().then(|| exp.eval(&|_| None).ok());
    match constant.flatten() {
        Some(0.0) => Signs::POS,
        Some(e) if e.fract() == 0.0 && (e / 2.0).fract() == 0.0 => {
            Signs::new(false, base.zero, base.neg || base.pos)
        }
        Some(e) if e.fract() == 0.0 => base,
        _ if base.positive() => Signs::POS,
        _ if base.non_negative() => Signs::new(false, true, base.pos),
        _ => Signs::ANY,
    }
}

/// A function of the grammar over its real domain.
fn call(f: &str, x: Signs) -> Signs {
    match f {
        "sqrt" => Signs::new(false, x.zero || x.neg, x.pos),
        "exp" => Signs::POS,
        "abs" => Signs::new(false, x.zero, x.neg || x.pos),
        // Odd and sign-preserving on their domains.
        "asin" | "atan" => x,
        "acos" => Signs::new(false, true, true),
        _ => Signs::ANY,
    }
}

impl Ast {
    /// The signs the expression can take when each symbol ranges over `symbol(name)`.
    pub fn signs(&self, symbol: &dyn Fn(&str) -> Signs) -> Signs {
        match self {
            Ast::Num(v, _) => Signs::of(*v),
            Ast::Pi => Signs::POS,
            Ast::Sym(s) => symbol(s),
            Ast::Neg(a) => a.signs(symbol).flip(),
            Ast::Add(a, b) => add(a.signs(symbol), b.signs(symbol)),
            Ast::Sub(a, b) => add(a.signs(symbol), b.signs(symbol).flip()),
            Ast::Mul(a, b) => mul(a.signs(symbol), b.signs(symbol)),
            Ast::Div(a, b) => {
                // Where the divisor is zero the quotient is undefined (evaluation refuses it).
                let d = b.signs(symbol);
                if !(d.neg || d.pos) {
                    return Signs::ANY;
                }
                mul(a.signs(symbol), Signs::new(d.neg, false, d.pos))
            }
            Ast::Pow(a, b) => pow(a.signs(symbol), b),
            Ast::Call(f, args) => call(f, args[0].signs(symbol)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::symbolic::grammar::parse;

    fn signs(text: &str) -> Signs {
        parse(text).unwrap().signs(&|s| match s {
            "m" | "l" | "I" => Signs::POS,
            _ => Signs::ANY,
        })
    }

    #[test]
    fn signs_under_declared_positive_symbols() {
        assert!(signs("m*l^2/12").positive());
        assert!(signs("m*l^2/12 + I").positive());
        assert_eq!(signs("I - 10"), Signs::ANY);
        assert!(signs("-m").negative());
        assert!(signs("-m*l - I").negative());
        assert!(signs("x^2").non_negative());
        assert!(!signs("x^2").positive());
        assert_eq!(signs("x*m"), Signs::ANY);
        assert!(signs("sqrt(x)").non_negative());
        assert!(signs("exp(x) - 0").positive());
        assert!(signs("abs(x) + m").positive());
        assert!(signs("0*m").non_negative() && !signs("0*m").positive());
        assert!(signs("m^x").positive());
        assert_eq!(signs("cos(m)"), Signs::ANY);
        assert!(signs("-(m/l)^3").negative());
    }
}
