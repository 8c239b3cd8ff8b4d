//! The evaluation environment: every symbol bound to a number (its declared value, or a
//! probe value when it is free), the file's values evaluated with errors that name the
//! key and the position, and the checks of signs that hold for the symbols, not for one
//! choice of numbers.
//!
//! A value that uses a free symbol has no number of its own: the number it takes here
//! comes from a probe value the program chose. Such a value is checked symbolically,
//! under the declared signs ([`sign`](super::sign)); what the signs cannot decide is
//! checked at the probe point only when the run computes with those numbers
//! ([`Env::probing`], the numeric driver, which then looks for another point), and not at
//! all when the symbols are carried exactly ([`Env::new`]).

use super::sign::Signs;
use super::{MatOrDiag, Num, NumVec, Problem, Raw, Symbol};
use crate::error::InputError;
use crate::symbolic::grammar::{short, Ast};
use std::cell::{Cell, RefCell};
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::rc::Rc;

/// An expression of the file read once, with the symbols it uses.
#[derive(Debug)]
struct Parsed {
    ast: Ast,
    uses: BTreeSet<String>,
}

/// Most expressions, and most bytes of their texts, a thread keeps read ([`parsed`]);
/// past either the cache starts over, so that a batch's memory does not grow with its
/// files (a file's expressions hold a few hundred bytes; the limit of one is 10 000).
const PARSED_CACHE: usize = 1024;
const PARSED_CACHE_BYTES: usize = 64 << 10;

/// The expressions of the file being read by one thread, by text, the bytes of those
/// texts and the file's number ([`super::files_read`]).
type ParsedCache = (HashMap<String, Rc<Parsed>>, usize, u64);

thread_local! {
    /// The expressions of the file this thread is reading: the parametric driver
    /// evaluates the same values at many points, each in a new [`Env`]. It starts over
    /// with each file, so no file reuses an earlier one's work.
    static PARSED: RefCell<ParsedCache> = RefCell::new((HashMap::new(), 0, 0));
}

/// A value's expression and symbols, read once per thread (`Err`: [`Num::ast`]'s message).
fn parsed(n: &Num) -> Result<Rc<Parsed>, String> {
    let super::Raw::Text(text) = &n.raw else {
        let ast = n.ast()?;
        let uses = ast.symbols();
        return Ok(Rc::new(Parsed { ast, uses }));
    };
    let file = super::files_read();
    let hit = PARSED.with(|c| {
        let c = c.borrow();
        (c.2 == file)
            .then(|| c.0.get(text.as_str()).cloned())
            .flatten()
    });
    if let Some(p) = hit {
        return Ok(p);
    }
    let ast = n.ast()?;
    let uses = ast.symbols();
    let p = Rc::new(Parsed { ast, uses });
    PARSED.with(|c| {
        let (map, bytes, of) = &mut *c.borrow_mut();
        if *of != file || map.len() >= PARSED_CACHE || *bytes + text.len() > PARSED_CACHE_BYTES {
            map.clear();
            *bytes = 0;
            *of = file;
        }
        *bytes += text.len();
        map.insert(text.clone(), Rc::clone(&p));
    });
    Ok(p)
}

/// Binds every symbol to a number and evaluates the file's values.
#[derive(Debug, Clone)]
pub struct Env<'p> {
    pub problem: &'p Problem,
    /// Value of every symbol (declared values and probe values of free symbols).
    pub values: BTreeMap<String, f64>,
    /// The symbols whose number here is a probe value: the free symbols and the declared
    /// values that use them.
    probed: BTreeSet<String>,
    /// Whether the run computes with the probe values (so a check the declared signs
    /// cannot decide is applied to the numbers).
    numeric: bool,
    /// Set once a value that uses a probe value has been evaluated.
    touched: Cell<bool>,
}

/// A failure to bind the symbols at a probe point ([`Env::at_probe_point`]).
#[derive(Debug)]
pub struct PointError {
    pub error: InputError,
    /// Whether the failing value used a probe value.
    pub touched: bool,
}

/// What a sign check admits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bound {
    /// ≥ 0.
    NonNegative,
    /// > 0.
    Positive,
}

impl Bound {
    fn holds(self, v: f64) -> bool {
        match self {
            Bound::NonNegative => v >= 0.0,
            Bound::Positive => v > 0.0,
        }
    }
    fn proven(self, s: Signs) -> bool {
        match self {
            Bound::NonNegative => s.non_negative(),
            Bound::Positive => s.positive(),
        }
    }
    /// The signs show that the bound fails for every admissible value.
    fn refuted(self, s: Signs) -> bool {
        match self {
            Bound::NonNegative => s.negative(),
            Bound::Positive => !s.pos,
        }
    }
    fn text(self) -> &'static str {
        match self {
            Bound::NonNegative => "≥ 0",
            Bound::Positive => "> 0",
        }
    }
}

impl<'p> Env<'p> {
    /// An environment where every free symbol stands for itself and takes the value
    /// `probe(name)`: for solvers that carry the symbols exactly and evaluate only to
    /// validate. Sign checks of values that use free symbols are symbolic only.
    pub fn new(problem: &'p Problem, probe: &dyn Fn(&str) -> f64) -> Result<Self, InputError> {
        Self::build(problem, probe, false).map_err(|e| e.error)
    }

    /// An environment at a probe point of a numeric run: every free symbol takes the value
    /// `probe(name)` and the run computes with it. A sign check that the declared signs
    /// cannot decide is applied to the probe numbers (and fails there, for the driver to
    /// try another point).
    pub fn probing(problem: &'p Problem, probe: &dyn Fn(&str) -> f64) -> Result<Self, InputError> {
        Self::build(problem, probe, true).map_err(|e| e.error)
    }

    /// [`Env::probing`], and on failure whether the failing value used a probe value (an
    /// error that may belong to the point rather than to the file).
    pub fn at_probe_point(
        problem: &'p Problem,
        probe: &dyn Fn(&str) -> f64,
    ) -> Result<Self, Box<PointError>> {
        Self::build(problem, probe, true)
    }

    fn build(
        problem: &'p Problem,
        probe: &dyn Fn(&str) -> f64,
        numeric: bool,
    ) -> Result<Self, Box<PointError>> {
        let mut env = Env {
            problem,
            values: BTreeMap::new(),
            probed: BTreeSet::new(),
            numeric,
            touched: Cell::new(false),
        };
        let mut pending: Vec<&Symbol> = Vec::new();
        for s in &problem.symbols {
            match &s.value {
                None => {
                    env.values.insert(s.name.clone(), probe(&s.name));
                    env.probed.insert(s.name.clone());
                }
                Some(_) => pending.push(s),
            }
        }
        let checked = env
            .resolve(pending)
            .and_then(|()| env.check_declared_signs());
        if let Err(error) = checked {
            let touched = env.touched();
            return Err(Box::new(PointError { error, touched }));
        }
        env.touched.set(false);
        Ok(env)
    }

    /// Declared values may use other declared values: resolves them in passes.
    fn resolve(&mut self, mut pending: Vec<&Symbol>) -> Result<(), InputError> {
        let problem = self.problem;
        while !pending.is_empty() {
            let before = pending.len();
            let mut rest = Vec::new();
            for s in pending {
                let num = s.value.as_ref().expect("pending symbols have values");
                let p = parsed(num).map_err(|m| {
                    problem.error(&format!("symbols.{}", s.name), num.span.clone(), m, None)
                })?;
                let uses = &p.uses;
                if uses.iter().all(|n| self.values.contains_key(n)) {
                    let v = self.eval_ast(&p, num, &|| format!("symbols.{}.value", s.name))?;
                    self.values.insert(s.name.clone(), v);
                    if uses.iter().any(|n| self.probed.contains(n)) {
                        self.probed.insert(s.name.clone());
                    }
                } else {
                    rest.push(s);
                }
            }
            if rest.len() == before {
                let s = rest[0];
                let num = s.value.as_ref().expect("pending symbols have values");
                return Err(problem.error(
                    &format!("symbols.{}.value", s.name),
                    num.span.clone(),
                    "the value uses an undeclared symbol or depends on itself",
                    Some("give symbol values as numbers or in terms of other symbols".into()),
                ));
            }
            pending = rest;
        }
        Ok(())
    }

    /// A symbol declared positive with a value must have a positive value.
    fn check_declared_signs(&self) -> Result<(), InputError> {
        for s in &self.problem.symbols {
            let (true, Some(num)) = (s.positive, &s.value) else {
                continue;
            };
            let key = format!("symbols.{}.value", s.name);
            if self.probed.contains(&s.name) {
                // The value uses free symbols: it must be positive for all of them.
                self.bounded(
                    num,
                    &key,
                    &format!("`{}` (declared positive)", s.name),
                    Bound::Positive,
                )?;
                continue;
            }
            let v = self.values[&s.name];
            if v <= 0.0 {
                return Err(self.problem.error(
                    &key,
                    num.span.clone(),
                    format!("`{}` is declared positive but its value is {v}", s.name),
                    Some("give a positive value or remove `positive = true`".into()),
                ));
            }
        }
        Ok(())
    }

    /// Whether the run computes with the probe values ([`Env::probing`]).
    pub fn is_numeric(&self) -> bool {
        self.numeric
    }

    /// Whether some value evaluated so far used a probe value (so an error may belong to
    /// the probe point rather than to the file).
    pub fn touched(&self) -> bool {
        self.touched.get()
    }

    /// The free symbols (and the declared values that use them) an expression uses.
    pub fn probe_symbols(&self, ast: &Ast) -> Vec<String> {
        ast.symbols()
            .into_iter()
            .filter(|s| self.probed.contains(s))
            .collect()
    }

    /// Whether the value uses a free symbol (its number here is a probe value's).
    pub fn uses_probes(&self, n: &Num) -> bool {
        n.ast().is_ok_and(|a| !self.probe_symbols(&a).is_empty())
    }

    /// The signs a value can take over every value of its free symbols allowed by their
    /// declared signs (`positive = true`); a value without free symbols has one sign.
    pub fn signs(&self, n: &Num) -> Signs {
        match n.ast() {
            Ok(ast) => self.ast_signs(&ast, 0),
            Err(_) => Signs::ANY,
        }
    }

    fn ast_signs(&self, ast: &Ast, depth: usize) -> Signs {
        ast.signs(&|name| self.symbol_signs(name, depth))
    }

    fn symbol_signs(&self, name: &str, depth: usize) -> Signs {
        let decl = self.problem.symbols.iter().find(|s| s.name == name);
        match decl {
            Some(s) if s.positive => Signs::POS,
            Some(s) if !self.probed.contains(name) => self
                .values
                .get(&s.name)
                .map_or(Signs::ANY, |v| Signs::of(*v)),
            // A declared value that uses free symbols: its own expression's signs.
            Some(Symbol {
                value: Some(num), ..
            }) if depth < super::limits::MAX_SYMBOLS => num
                .ast()
                .map_or(Signs::ANY, |a| self.ast_signs(&a, depth + 1)),
            _ => Signs::ANY,
        }
    }

    /// Evaluates a value that must satisfy `bound` (`what` names it in the message). A
    /// value written with numbers only is checked as a number; one that uses free
    /// symbols is checked under their declared signs: refused when the bound fails for
    /// every admissible value, accepted when it holds for all, and otherwise checked at
    /// the probe numbers only in a numeric run ([`Env::probing`]).
    pub fn bounded(&self, n: &Num, key: &str, what: &str, bound: Bound) -> Result<f64, InputError> {
        self.bounded_at(n, || key.to_string(), what, bound)
    }

    /// [`Env::bounded`] with the key written only for an error (`key()`).
    pub fn bounded_at(
        &self,
        n: &Num,
        key: impl Fn() -> String,
        what: &str,
        bound: Bound,
    ) -> Result<f64, InputError> {
        // A number literal uses no symbol: no expression to read (once) or sign to infer.
        let p = match &n.raw {
            Raw::Number(_) => None,
            Raw::Text(_) => {
                Some(parsed(n).map_err(|m| self.problem.error(&key(), n.span.clone(), m, None))?)
            }
        };
        let v = match &p {
            Some(p) => self.eval_ast(p, n, &key)?,
            None => self.num_keyed(n, &key)?,
        };
        // Only a value that uses a free symbol is checked under the signs (the list of
        // those symbols is written only for an error's message).
        let p = p.filter(|p| p.uses.iter().any(|s| self.probed.contains(s)));
        let Some(p) = p else {
            if bound.holds(v) {
                return Ok(v);
            }
            return Err(self.problem.error(
                &key(),
                n.span.clone(),
                format!("{what} must be {}, got {}", bound.text(), short(v)),
                Some(format!("give a value {}", bound.text())),
            ));
        };
        self.bounded_by_signs(&p, v, (n, &key), what, bound)
    }

    /// The part of [`Env::bounded_at`] for a value `v` whose expression `p` uses free
    /// symbols: decided by their declared signs, else at the probe numbers.
    fn bounded_by_signs(
        &self,
        p: &Parsed,
        v: f64,
        (n, key): (&Num, &dyn Fn() -> String),
        what: &str,
        bound: Bound,
    ) -> Result<f64, InputError> {
        let signs = self.ast_signs(&p.ast, 0);
        // The free symbols it uses, in order, for the messages.
        let free = || {
            let names: Vec<&str> = p
                .uses
                .iter()
                .filter(|s| self.probed.contains(*s))
                .map(String::as_str)
                .collect();
            names.join(", ")
        };
        if bound.refuted(signs) {
            return Err(self.problem.error(
                &key(),
                n.span.clone(),
                format!(
                    "{what} must be {}, but `{}` is not, for every value of {} that [symbols] allows",
                    bound.text(),
                    n.echo(),
                    free()
                ),
                Some("correct the expression, or declare the signs of its symbols".into()),
            ));
        }
        if bound.proven(signs) || !self.numeric || bound.holds(v) {
            return Ok(v);
        }
        Err(self.problem.error(
            &key(),
            n.span.clone(),
            format!(
                "{what} must be {}, got `{}` = {}",
                bound.text(),
                n.echo(),
                short(v)
            ),
            Some(format!(
                "declare the signs of {} (`positive = true`) or give them values",
                free()
            )),
        ))
    }

    /// Evaluates one value; `key` names it in errors. Rejects non-finite results.
    pub fn num(&self, n: &Num, key: &str) -> Result<f64, InputError> {
        self.num_keyed(n, &|| key.to_string())
    }

    /// [`Env::num`] with the key written only for an error (`key()`).
    pub fn num_at(&self, n: &Num, key: impl Fn() -> String) -> Result<f64, InputError> {
        self.num_keyed(n, &key)
    }

    fn num_keyed(&self, n: &Num, key: &dyn Fn() -> String) -> Result<f64, InputError> {
        // A finite number literal is its own value (what its expression evaluates to).
        if let Raw::Number(v) = n.raw {
            if v.is_finite() {
                return Ok(v);
            }
        }
        let p = parsed(n).map_err(|m| self.problem.error(&key(), n.span.clone(), m, None))?;
        self.eval_ast(&p, n, key)
    }

    fn eval_ast(&self, p: &Parsed, n: &Num, key: &dyn Fn() -> String) -> Result<f64, InputError> {
        let (ast, uses) = (&p.ast, &p.uses);
        if let Some(undeclared) = uses.iter().find(|s| !self.values.contains_key(*s)) {
            return Err(self.problem.error(
                &key(),
                n.span.clone(),
                format!(
                    "`{n}` uses the undeclared symbol `{}`",
                    super::value::echo(undeclared)
                ),
                Some(format!(
                    "declare it in [symbols], e.g. {} = \"what it is [unit]\"",
                    super::value::echo(undeclared)
                )),
            ));
        }
        if uses.iter().any(|s| self.probed.contains(s)) {
            self.touched.set(true);
        }
        let v = ast.eval(&|s| self.values.get(s).copied()).map_err(|m| {
            self.problem.error(
                &key(),
                n.span.clone(),
                format!("`{n}` is not a finite number: {m}"),
                None,
            )
        })?;
        if !v.is_finite() {
            return Err(self.problem.error(
                &key(),
                n.span.clone(),
                format!(
                    "`{n}` {}",
                    if v.is_nan() {
                        "has no value (not a number)"
                    } else {
                        "overflows (beyond ±1.8e308)"
                    }
                ),
                None,
            ));
        }
        Ok(v)
    }

    /// Evaluates a list; with `len`, its length must be exactly that.
    pub fn vec(&self, v: &NumVec, key: &str, len: Option<usize>) -> Result<Vec<f64>, InputError> {
        if let Some(n) = len {
            if v.get_ref().len() != n {
                return Err(self.problem.error(
                    key,
                    v.span(),
                    format!("has {} entries, expected {n}", v.get_ref().len()),
                    Some(if n == 1 {
                        "give one value (a number, or a list of one)".into()
                    } else {
                        format!("give {n} values, one per entry")
                    }),
                ));
            }
        }
        v.get_ref()
            .iter()
            .enumerate()
            .map(|(i, n)| self.num_keyed(n, &|| format!("{key}[{i}]")))
            .collect()
    }

    /// Evaluates an n×n matrix given in full, by its diagonal, or as a scalar times I.
    pub fn square(&self, m: &MatOrDiag, key: &str, n: usize) -> Result<Vec<Vec<f64>>, InputError> {
        let mut out = vec![vec![0.0; n]; n];
        match m {
            MatOrDiag::Scalar(x) => {
                let v = self.num(x, key)?;
                (0..n).for_each(|i| out[i][i] = v);
            }
            MatOrDiag::Diagonal(d, span) => {
                if d.len() != n {
                    return Err(self.problem.error(
                        key,
                        span.clone(),
                        format!("has {} diagonal entries, expected {n}", d.len()),
                        Some(format!("give a scalar, {n} diagonal entries or {n} rows")),
                    ));
                }
                for (i, x) in d.iter().enumerate() {
                    out[i][i] = self.num_keyed(x, &|| format!("{key}[{i}]"))?;
                }
            }
            MatOrDiag::Full(rows, span) => {
                if rows.len() != n || rows.iter().any(|r| r.len() != n) {
                    return Err(self.problem.error(
                        key,
                        span.clone(),
                        format!("must be {n}×{n}"),
                        Some(format!("give {n} rows of {n} values")),
                    ));
                }
                for (i, r) in rows.iter().enumerate() {
                    for (j, x) in r.iter().enumerate() {
                        out[i][j] = self.num_keyed(x, &|| format!("{key}[{i}][{j}]"))?;
                    }
                }
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::super::parse_str;
    use super::*;

    #[test]
    fn symbol_values_resolve_in_order() {
        let p = parse_str(
            "x.toml",
            "solver = \"redundancy\"\n[symbols]\nl = { value = \"2*h\" }\nh = { value = 0.5 }\nm = \"mass\"\n",
        )
        .unwrap();
        let env = Env::new(&p, &|_| 3.0).unwrap();
        assert_eq!(env.values["l"], 1.0);
        assert_eq!(env.values["m"], 3.0);
        assert_eq!(p.free_symbols(), vec!["m"]);
    }

    #[test]
    fn expressions_are_read_once_per_thread_within_a_bound() {
        let n = |t: &str| Num {
            raw: Raw::Text(t.into()),
            span: 0..0,
        };
        let a = parsed(&n("2*x + 1")).unwrap();
        assert!(Rc::ptr_eq(&a, &parsed(&n("2*x + 1")).unwrap()));
        assert_eq!(a.uses, BTreeSet::from(["x".to_string()]));
        assert_eq!(parsed(&n("2*")).unwrap_err(), n("2*").ast().unwrap_err());
        for i in 0..=PARSED_CACHE {
            parsed(&n(&format!("x + {i}"))).unwrap();
        }
        assert!(PARSED.with(|c| c.borrow().0.len()) <= PARSED_CACHE);
        let long = "x".repeat(7000);
        for i in 0..10 {
            parsed(&n(&format!("{long} + {i}"))).unwrap();
        }
        let bytes = PARSED.with(|c| c.borrow().1);
        assert!(bytes <= PARSED_CACHE_BYTES, "{bytes}");
    }

    fn problem(symbols: &str) -> Problem {
        parse_str(
            "x.toml",
            &format!("solver = \"redundancy\"\n[symbols]\n{symbols}"),
        )
        .unwrap()
    }

    #[test]
    fn signs_follow_declarations_and_declared_values() {
        let p = problem(
            "m = { positive = true }\nI = \"free\"\nh = { value = \"2*m\" }\nk = { value = -3 }\n",
        );
        let env = Env::new(&p, &|_| 1.0).unwrap();
        let n = |t: &str| Num {
            raw: super::super::Raw::Text(t.into()),
            span: 0..0,
        };
        assert!(env.signs(&n("h*m")).positive());
        assert!(env.signs(&n("k*m")).negative());
        assert_eq!(env.signs(&n("I - 10")), Signs::ANY);
        // Symbolic: undecided passes; refuted fails without citing a probe number.
        assert!(env
            .bounded(&n("I - 10"), "k", "inertia", Bound::NonNegative)
            .is_ok());
        let e = env
            .bounded(&n("-h"), "k", "inertia", Bound::NonNegative)
            .unwrap_err();
        assert!(e.message.contains("for every value of h"), "{}", e.message);
        // Numeric at a probe point: undecided is checked at the numbers.
        let probe = Env::probing(&p, &|_| 1.0).unwrap();
        assert!(!probe.touched());
        let e = probe
            .bounded(&n("I - 10"), "k", "inertia", Bound::NonNegative)
            .unwrap_err();
        assert!(e.message.contains("`I - 10` = -9"), "{}", e.message);
        assert!(probe.touched());
        assert!(probe
            .bounded(&n("I + 10"), "k", "inertia", Bound::NonNegative)
            .is_ok());
    }
}
