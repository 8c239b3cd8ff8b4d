//! A grammar [`Ast`] compiled for evaluation at many points: its nodes in postfix order,
//! each symbol resolved once to its place in a list of names, so a point is a slice of
//! values rather than a lookup by name at every leaf.
//!
//! The arithmetic is [`Ast::eval`]'s, node for node and in its order (left operand, then
//! right), with its `power` and `call`, so every value is the same bits; where the tree
//! evaluator gives an error (a division by zero, a function outside its domain, a value
//! that is not finite), [`Postfix::eval`] gives `None`, and the caller asks the tree for
//! the message. The checks of expected expressions (`src/check.rs`) evaluate each
//! expression at five or more random points; the tree evaluation with a name lookup at
//! every leaf was most of their cost.

use super::grammar::{self, Ast};

/// One instruction of the postfix program (operands on a stack).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Step {
    /// A literal or π (checked finite when pushed, as every value is).
    Const(f64),
    /// The value at this place of the point.
    Var(usize),
    Neg,
    Add,
    Sub,
    Mul,
    Div,
    Pow,
    /// A function of one argument (its name as the grammar spells it).
    Call1(&'static str),
    /// A function of two arguments (`atan2`).
    Call2(&'static str),
}

/// An expression compiled against a list of symbol names.
#[derive(Clone, Debug)]
pub struct Postfix {
    steps: Vec<Step>,
}

impl Postfix {
    /// `ast` with each symbol at its place in `names`; `None` where a symbol is not in
    /// `names` or a call is not one the grammar knows with its number of arguments (the
    /// tree evaluator then says why).
    pub fn compile(ast: &Ast, names: &[&str]) -> Option<Postfix> {
        let mut steps = Vec::new();
        emit(ast, names, &mut steps)?;
        Some(Postfix { steps })
    }

    /// The value at the point `values` (one per name, in the order of compilation),
    /// bit for bit [`Ast::eval`]'s; `None` where that gives an error. `stack` is scratch
    /// space (kept by the caller across points).
    pub fn eval(&self, values: &[f64], stack: &mut Vec<f64>) -> Option<f64> {
        stack.clear();
        for step in &self.steps {
            let v = match *step {
                Step::Const(c) => c,
                Step::Var(i) => *values.get(i)?,
                Step::Neg => -stack.pop()?,
                Step::Call1(f) => grammar::call(f, stack.pop()?, None).ok()?,
                binary => {
                    let b = stack.pop()?;
                    let a = stack.pop()?;
                    apply(binary, a, b)?
                }
            };
            if !v.is_finite() {
                return None;
            }
            stack.push(v);
        }
        match stack.len() {
            1 => stack.pop(),
            _ => None,
        }
    }
}

/// `a op b` for the binary steps, as [`Ast::eval`] computes them.
fn apply(op: Step, a: f64, b: f64) -> Option<f64> {
    Some(match op {
        Step::Add => a + b,
        Step::Sub => a - b,
        Step::Mul => a * b,
        Step::Div if b == 0.0 => return None,
        Step::Div => a / b,
        Step::Pow => grammar::power(a, b).ok()?,
        Step::Call2(f) => grammar::call(f, a, Some(b)).ok()?,
        _ => return None,
    })
}

/// The steps of `ast` appended to `out` in postfix order (operands left to right).
fn emit(ast: &Ast, names: &[&str], out: &mut Vec<Step>) -> Option<()> {
    let pair = |a: &Ast, b: &Ast, op: Step, out: &mut Vec<Step>| {
        emit(a, names, out)?;
        emit(b, names, out)?;
        out.push(op);
        Some(())
    };
    match ast {
        Ast::Num(v, _) => out.push(Step::Const(*v)),
        Ast::Pi => out.push(Step::Const(std::f64::consts::PI)),
        Ast::Sym(s) => out.push(Step::Var(names.iter().position(|n| n == s)?)),
        Ast::Neg(a) => {
            emit(a, names, out)?;
            out.push(Step::Neg);
        }
        Ast::Add(a, b) => pair(a, b, Step::Add, out)?,
        Ast::Sub(a, b) => pair(a, b, Step::Sub, out)?,
        Ast::Mul(a, b) => pair(a, b, Step::Mul, out)?,
        Ast::Div(a, b) => pair(a, b, Step::Div, out)?,
        Ast::Pow(a, b) => pair(a, b, Step::Pow, out)?,
        Ast::Call(f, args) => {
            let (name, arity) = *grammar::FUNCTIONS.iter().find(|(n, _)| n == f)?;
            if args.len() != arity {
                return None;
            }
            args.iter().try_for_each(|a| emit(a, names, out))?;
            out.push(match arity {
                1 => Step::Call1(name),
                2 => Step::Call2(name),
                _ => return None,
            });
        }
    }
    Some(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Texts that exercise every node, function and error of the grammar.
    const TEXTS: &[&str] = &[
        "pi/4",
        "m*l^2/12",
        "-x^2 + 3*y - (x - y)/(x + y)",
        "sqrt(x) + sin(y)*cos(x) - tan(x*y) + atan(y) + atan2(y, -x)",
        "exp(x) - ln(y) + abs(x - 2*y) + asin(x/2) + acos(y/2)",
        "x^y + y^-2 + (x - y)^3 + x^0.5",
        "x/(y - y)",
        "ln(x - 10)",
        "(x - 10)^0.5",
        "0^(-x)",
        "exp(1000*x)",
        "asin(x + 5)",
        "1e300*1e300*x",
        "q1 + x",
    ];

    /// Postfix values are the tree evaluator's bits, and `None` exactly where it errs,
    /// at many points (errors included: each text above hits one somewhere).
    #[test]
    fn postfix_values_are_the_tree_values_bit_for_bit() {
        let names = ["l", "m", "x", "y"];
        let mut stack = Vec::new();
        let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
        for text in TEXTS {
            let ast = grammar::parse(text).unwrap();
            let compiled = Postfix::compile(&ast, &names);
            if text.contains("q1") {
                assert!(compiled.is_none(), "{text}: a symbol outside the names");
                continue;
            }
            let p = compiled.unwrap();
            for _ in 0..200 {
                let values: Vec<f64> = (0..names.len())
                    .map(|_| {
                        seed ^= seed << 13;
                        seed ^= seed >> 7;
                        seed ^= seed << 17;
                        (seed >> 11) as f64 / (1u64 << 53) as f64 * 4.0 - 1.0
                    })
                    .collect();
                let look = |s: &str| names.iter().position(|n| *n == s).map(|i| values[i]);
                let tree = ast.eval(&look).ok().map(f64::to_bits);
                let post = p.eval(&values, &mut stack).map(f64::to_bits);
                assert_eq!(tree, post, "{text} at {values:?}");
            }
        }
    }

    /// A wrong program (an operator short of operands) is refused, not a panic.
    #[test]
    fn a_short_stack_is_none() {
        let p = Postfix {
            steps: vec![Step::Const(1.0), Step::Add],
        };
        assert_eq!(p.eval(&[], &mut Vec::new()), None);
        let p = Postfix {
            steps: vec![Step::Const(1.0), Step::Const(2.0)],
        };
        assert_eq!(p.eval(&[], &mut Vec::new()), None);
    }
}
