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
//!   one term at a time; it parses back through [`crate::symbolic::grammar::parse`] and
//!   [`super::convert`] to the identical expression (SymPy's `parse_expr` reads it with
//!   the `convert_xor` transformation).
//!
//! [`to_notations`] prints the three notations together, in the process's [`TrigForm`]:
//! the harmonic form above, or the product form of [`super::product`] (`c2 s23`,
//! `cos(q2)^2*sin(q2 + q3)` in infix, which parses back to the same expression), by
//! default the product form where it has fewer terms. [`to_text`], [`to_latex`] and
//! [`to_infix`] always print the harmonic form.
//!
//! Order is by variable names, never by interning order, so output is deterministic.

use num_bigint::BigInt;
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Signed, ToPrimitive, Zero};

use std::sync::atomic::{AtomicU8, Ordering};

use super::expr::{Expr, Freq, Harmonic, Monomial, Var, VarKind};
use super::number::{float_text, Number};
use super::order::harmonic_key;
use super::product::{ProductForm, ProductForms, TrigMono};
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
    let view = View::new(e, false);
    let mut out = String::new();
    view.grouped(&mut out, Notation::Text(opts.unicode_dots));
    out
}

/// LaTeX (math mode, no delimiters).
pub fn to_latex(e: &Expr) -> String {
    let view = View::new(e, true);
    let mut out = String::new();
    view.grouped(&mut out, Notation::Latex);
    out
}

/// Plain infix that [`crate::symbolic::grammar::parse`] and SymPy read back.
pub fn to_infix(e: &Expr) -> String {
    let mut out = String::new();
    View::new(e, false).infix(&mut out);
    out
}

/// One expression in the three notations (default text options), sharing the
/// display order and the grouping between them.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Notations {
    pub text: String,
    pub infix: String,
    pub latex: String,
    /// The number of terms printed (of the product form when that is the one printed).
    pub terms: usize,
}

/// Which of the three notations a [`Notations`] is built with: a run prints one format
/// (a table its text, LaTeX its LaTeX, JSON all three), and an unbuilt notation is left
/// empty. A built notation is the same string whatever else is built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NotationSet {
    pub text: bool,
    pub infix: bool,
    pub latex: bool,
}

impl NotationSet {
    /// The three notations.
    pub const ALL: NotationSet = NotationSet {
        text: true,
        infix: true,
        latex: true,
    };
    /// The course text only (`--format table`, `markdown`).
    pub const TEXT: NotationSet = NotationSet {
        text: true,
        infix: false,
        latex: false,
    };
    /// LaTeX only (`--format latex`).
    pub const LATEX: NotationSet = NotationSet {
        text: false,
        infix: false,
        latex: true,
    };
}

/// How [`to_notations`] prints the harmonics of an expression (`--trig`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum TrigForm {
    /// The product form where it has fewer terms than the harmonic form, else the
    /// harmonic form (which is the course's `c2`, `c23`, `c123` for planar chains).
    #[default]
    Auto = 0,
    /// Always the product form of [`super::product`] (`c2 s23`).
    Product = 1,
    /// Always the canonical harmonics (`cos(2 q2 + q3)`).
    Harmonic = 2,
}

/// The form [`to_notations`] uses, for the whole process.
static TRIG_FORM: AtomicU8 = AtomicU8::new(TrigForm::Auto as u8);

/// Sets the form of [`to_notations`] and [`to_notations_with`] for the whole process:
/// the command line's `--trig`, set once before any solving.
pub fn set_trig_form(form: TrigForm) {
    TRIG_FORM.store(form as u8, Ordering::Relaxed);
}

/// The form [`to_notations`] uses ([`set_trig_form`]; [`TrigForm::Auto`] unless set).
pub fn trig_form() -> TrigForm {
    match TRIG_FORM.load(Ordering::Relaxed) {
        1 => TrigForm::Product,
        2 => TrigForm::Harmonic,
        _ => TrigForm::Auto,
    }
}

/// [`to_text`], [`to_infix`] and [`to_latex`] of one expression, computed together, in
/// the process's [`trig_form`].
pub fn to_notations(e: &Expr) -> Notations {
    to_notations_with(e, &TextOptions::default())
}

/// [`to_text_with`], [`to_infix`] and [`to_latex`] of one expression, computed together,
/// in the process's [`trig_form`].
pub fn to_notations_with(e: &Expr, opts: &TextOptions) -> Notations {
    to_notations_in(e, opts, trig_form())
}

/// The three notations of `e` in the trig form `form`: the harmonic form is the one of
/// [`to_text_with`], [`to_infix`] and [`to_latex`]; the product form prints the
/// [`ProductForm`] of `e` (its infix parses back to `e` itself).
pub fn to_notations_in(e: &Expr, opts: &TextOptions, form: TrigForm) -> Notations {
    notations_by(e, opts, form, NotationSet::ALL, ProductForm::of)
}

/// [`to_notations_in`] building only the notations of `set` (the others empty), with the
/// product forms converted by `forms`, which reuses the pieces that the expressions
/// printed before share with `e` (the same notations).
pub fn to_notations_only(
    e: &Expr,
    opts: &TextOptions,
    form: TrigForm,
    set: NotationSet,
    forms: &mut ProductForms,
) -> Notations {
    notations_by(e, opts, form, set, |e| forms.of(e))
}

/// The notations `set` of `e` in `form`, its product form (where printed) by
/// `product_form`.
fn notations_by(
    e: &Expr,
    opts: &TextOptions,
    form: TrigForm,
    set: NotationSet,
    product_form: impl FnOnce(&Expr) -> ProductForm,
) -> Notations {
    let product = match form {
        _ if e.is_polynomial() => None,
        TrigForm::Harmonic => None,
        TrigForm::Product => Some(product_form(e)),
        TrigForm::Auto => Some(product_form(e)).filter(|p| p.len() < e.len()),
    };
    match &product {
        Some(p) => View::of_product(p, set.latex).notations(opts, set),
        None => View::new(e, set.latex).notations(opts, set),
    }
}

impl RatFun {
    /// Text notation: `num` or `(num)/(den)` ([`RatFun::notations`]).
    pub fn to_text(&self) -> String {
        self.notations().text
    }
    /// LaTeX: `\\frac{num}{den}` ([`RatFun::notations`]).
    pub fn to_latex(&self) -> String {
        self.notations().latex
    }
    /// Infix: `(num)/(den)` ([`RatFun::notations`]), re-parseable with
    /// [`super::convert::to_ratfun`].
    pub fn to_infix(&self) -> String {
        self.notations().infix
    }

    /// The three notations in the process's [`trig_form`]: a polynomial as
    /// [`to_notations`] prints it; a fraction with both parts in one form (under
    /// [`TrigForm::Auto`] the product form where the two parts have fewer terms in it
    /// together), and in the product form both parts divided by the rational content of
    /// the denominator ([`content`]: `c2² (…)/(l2² c1² c2⁴)`, not `(16 c2² (…)/3)/(16
    /// l2² c1² c2⁴/3)`).
    pub fn notations(&self) -> Notations {
        self.notations_in(trig_form())
    }

    /// [`RatFun::notations`] in the trig form `form`.
    pub fn notations_in(&self, form: TrigForm) -> Notations {
        let opts = TextOptions::default();
        if let Some(e) = self.as_expr() {
            return to_notations_in(e, &opts, form);
        }
        let (n, d) = match self.product_parts(form) {
            Some((pn, pd, k)) => (
                part_notations(&self.num, &pn, &k, &opts),
                part_notations(&self.den, &pd, &k, &opts),
            ),
            None => (
                to_notations_in(&self.num, &opts, TrigForm::Harmonic),
                to_notations_in(&self.den, &opts, TrigForm::Harmonic),
            ),
        };
        Notations {
            text: format!("({})/({})", n.text, d.text),
            infix: format!("({})/({})", n.infix, d.infix),
            latex: format!("\\frac{{{}}}{{{}}}", n.latex, d.latex),
            terms: n.terms + d.terms,
        }
    }

    /// The product forms to print the parts in, both divided by the denominator's
    /// [`content`] (and the factor 1/content they are multiplied by); `None` for the
    /// harmonic form.
    fn product_parts(&self, form: TrigForm) -> Option<(ProductForm, ProductForm, BigRational)> {
        let (num, den) = (&self.num, &self.den);
        if form == TrigForm::Harmonic || num.is_polynomial() && den.is_polynomial() {
            return None;
        }
        let (pn, pd) = (ProductForm::of(num), ProductForm::of(den));
        if form == TrigForm::Auto && pn.len() + pd.len() >= num.len() + den.len() {
            return None;
        }
        Some(match content(&pd).map(|k| k.recip()) {
            Some(k) => (pn.scaled(&k), pd.scaled(&k), k),
            None => (pn, pd, BigRational::one()),
        })
    }
}

/// One part `e` of a fraction, times `k`, printed from its product form `p` (already
/// times k); a polynomial part as the harmonic printer prints it, as
/// [`to_notations_in`] does.
fn part_notations(e: &Expr, p: &ProductForm, k: &BigRational, opts: &TextOptions) -> Notations {
    if e.is_polynomial() {
        let scaled = e.scale_rational(k);
        return View::new(&scaled, true).notations(opts, NotationSet::ALL);
    }
    View::of_product(p, true).notations(opts, NotationSet::ALL)
}

/// The rational content of a product form's coefficients, the factor both parts of a
/// fraction are divided by: the coefficient itself for one term, else the positive
/// gcd of the numerators over the lcm of the denominators; `None` when it is 1 or a
/// coefficient is not rational.
fn content(p: &ProductForm) -> Option<BigRational> {
    let mut coefs = Vec::with_capacity(p.len());
    for (_, _, c) in p.terms() {
        coefs.push(c.as_rational()?.clone());
    }
    let k = match coefs.as_slice() {
        [one] => one.clone(),
        _ => {
            let num = coefs.iter().fold(BigInt::zero(), |g, c| g.gcd(c.numer()));
            let den = coefs.iter().fold(BigInt::one(), |l, c| l.lcm(c.denom()));
            BigRational::new(num, den)
        }
    };
    (!k.is_one() && !k.is_zero()).then_some(k)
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

// --- the display view of one expression ---

#[derive(Clone, Copy)]
enum Notation {
    /// Course text; `true`: q̇/q̈ with combining dots.
    Text(bool),
    Latex,
}

/// The variables of one expression ranked in display order (by kind, then name), so
/// monomials compare as `(rank, power)` lists exactly as [`super::order`] orders them,
/// without touching the interner again.
struct Vars {
    /// Sorted by id, for lookup.
    ids: Vec<Var>,
    /// Display rank of `ids[i]`.
    rank: Vec<u32>,
    /// Kinds by rank.
    kinds: Vec<VarKind>,
    /// Ranks `0..params` are parameters (they sort first).
    params: u32,
    /// LaTeX names of the named variables by rank (when LaTeX is printed).
    latex: Vec<String>,
}

impl Vars {
    fn new<'m>(monomials: impl Iterator<Item = &'m Monomial>, latex: bool) -> Vars {
        let mut ids: Vec<Var> = Vec::new();
        for m in monomials {
            for &(v, _) in m.factors() {
                if let Err(i) = ids.binary_search(&v) {
                    ids.insert(i, v);
                }
            }
        }
        let kinds_by_id: Vec<VarKind> = ids.iter().map(|v| v.kind()).collect();
        let mut order: Vec<usize> = (0..ids.len()).collect();
        order.sort_by(|&a, &b| kinds_by_id[a].cmp(&kinds_by_id[b]));
        let mut rank = vec![0; ids.len()];
        for (r, &i) in order.iter().enumerate() {
            rank[i] = r as u32;
        }
        let kinds: Vec<VarKind> = order.iter().map(|&i| kinds_by_id[i]).collect();
        let params = kinds
            .iter()
            .filter(|k| matches!(k, VarKind::Param(_)))
            .count() as u32;
        let latex = if latex {
            kinds
                .iter()
                .map(|k| match k {
                    VarKind::Param(s) | VarKind::Free(s) => latex_name(s),
                    _ => String::new(),
                })
                .collect()
        } else {
            Vec::new()
        };
        Vars {
            ids,
            rank,
            kinds,
            params,
            latex,
        }
    }

    fn rank(&self, v: Var) -> u32 {
        self.rank[self
            .ids
            .binary_search(&v)
            .expect("a variable of the expression")]
    }

    /// A monomial as `(rank, power)` pairs in display order.
    fn disp(&self, m: &Monomial) -> Disp {
        let mut disp: Disp = m
            .factors()
            .iter()
            .map(|&(v, p)| (self.rank(v), p))
            .collect();
        disp.sort_unstable();
        disp
    }
}

/// A monomial as `(display rank, power)` pairs in display order.
type Disp = Vec<(u32, u32)>;

/// The trigonometric part of a printed term: a harmonic (harmonic form) or a product of
/// the basis angles' factors (product form); one view holds one kind.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Trig<'a> {
    H(&'a Harmonic),
    P(&'a TrigMono),
}

impl Trig<'_> {
    fn is_one(self) -> bool {
        match self {
            Trig::H(h) => *h == Harmonic::One,
            Trig::P(t) => t.is_one(),
        }
    }

    /// Display order: 1 first, then by frequency (cos before sin) or by factors.
    fn cmp(self, o: Trig) -> std::cmp::Ordering {
        match (self, o) {
            (Trig::H(a), Trig::H(b)) => harmonic_key(a).cmp(&harmonic_key(b)),
            (Trig::P(a), Trig::P(b)) => a.cmp(b),
            (Trig::H(_), Trig::P(_)) => std::cmp::Ordering::Less,
            (Trig::P(_), Trig::H(_)) => std::cmp::Ordering::Greater,
        }
    }
}

struct Term<'a> {
    disp: Disp,
    h: Trig<'a>,
    c: &'a Number,
}

/// Terms with a common function of q (trig part × joint/free-variable monomial) and
/// their parameter monomials, in display order.
struct Group<'t> {
    outer: &'t [(u32, u32)],
    h: Trig<'t>,
    inner: Vec<(&'t [(u32, u32)], &'t Number)>,
}

/// One expression prepared for printing: its variables ranked and every term's
/// monomial in display order, computed once for all notations.
struct View<'a> {
    vars: Vars,
    terms: Vec<Term<'a>>,
    /// The basis angles of a product form (empty for the harmonic form).
    angles: &'a [Freq],
}

impl<'a> View<'a> {
    fn new(e: &'a Expr, latex: bool) -> View<'a> {
        let vars = Vars::new(e.terms().map(|((m, _), _)| m), latex);
        let terms = e
            .terms()
            .map(|((m, h), c)| Term {
                disp: vars.disp(m),
                h: Trig::H(h),
                c,
            })
            .collect();
        View {
            vars,
            terms,
            angles: &[],
        }
    }

    fn of_product(p: &'a ProductForm, latex: bool) -> View<'a> {
        let vars = Vars::new(p.terms().map(|(m, _, _)| m), latex);
        let terms = p
            .terms()
            .map(|(m, t, c)| Term {
                disp: vars.disp(m),
                h: Trig::P(t),
                c,
            })
            .collect();
        View {
            vars,
            terms,
            angles: p.angles(),
        }
    }

    /// The notations of `set` (the others empty), text and LaTeX sharing one grouping.
    fn notations(&self, opts: &TextOptions, set: NotationSet) -> Notations {
        let mut text = String::new();
        let mut latex = String::new();
        let mut infix = String::new();
        if set.text || set.latex {
            let groups = self.groups();
            if set.text {
                self.render_groups(&groups, &mut text, Notation::Text(opts.unicode_dots));
            }
            if set.latex {
                self.render_groups(&groups, &mut latex, Notation::Latex);
            }
        }
        if set.infix {
            self.infix(&mut infix);
        }
        Notations {
            text,
            infix,
            latex,
            terms: self.terms.len(),
        }
    }

    /// Plain infix, one term at a time in display order.
    fn infix(&self, out: &mut String) {
        let mut order: Vec<&Term> = self.terms.iter().collect();
        order.sort_by(|a, b| a.h.cmp(b.h).then_with(|| a.disp.cmp(&b.disp)));
        for (i, t) in order.iter().enumerate() {
            push_sign(out, i, t.c.leading_sign() < 0);
            let mut first = true;
            if !is_plus_minus_one(t.c) || (t.disp.is_empty() && t.h.is_one()) {
                push_abs_infix(out, t.c);
                first = false;
            }
            for &(r, p) in &t.disp {
                if !first {
                    out.push('*');
                }
                first = false;
                push_plain_name(out, self.vars.kinds[r as usize]);
                if p != 1 {
                    push_u(out, '^', p);
                }
            }
            self.infix_trig(out, t.h, first);
        }
        if self.terms.is_empty() {
            out.push('0');
        }
    }

    /// `cos(q2 + q3)` or `cos(q2)^2*sin(q2 + q3)` after a term's other factors.
    fn infix_trig(&self, out: &mut String, h: Trig, mut first: bool) {
        let mut factor = |f: &str, k: &Freq, p: u32| {
            if !first {
                out.push('*');
            }
            first = false;
            out.push_str(f);
            push_angle(out, k, "*", "q", "");
            out.push(')');
            if p != 1 {
                push_u(out, '^', p);
            }
        };
        match h {
            Trig::H(Harmonic::One) => {}
            Trig::H(Harmonic::Cos(k)) => factor("cos(", k, 1),
            Trig::H(Harmonic::Sin(k)) => factor("sin(", k, 1),
            Trig::P(t) => {
                for &(i, s, p) in t.factors() {
                    let k = &self.angles[i as usize];
                    if p > 0 {
                        factor("cos(", k, p);
                    }
                    if s > 0 {
                        factor("sin(", k, s);
                    }
                }
            }
        }
    }

    /// The grouping of the text and LaTeX notations (see the module docs).
    fn groups(&self) -> Vec<Group<'_>> {
        let split = |t: &Term| t.disp.partition_point(|&(r, _)| r < self.vars.params);
        let mut order: Vec<(&Term, usize)> = self.terms.iter().map(|t| (t, split(t))).collect();
        order.sort_by(|(a, sa), (b, sb)| {
            a.h.cmp(b.h)
                .then_with(|| a.disp[*sa..].cmp(&b.disp[*sb..]))
                .then_with(|| a.disp[..*sa].cmp(&b.disp[..*sb]))
        });
        let mut groups: Vec<Group> = Vec::new();
        for (t, s) in order {
            let (inner, outer) = t.disp.split_at(s);
            match groups.last_mut() {
                Some(g) if g.h == t.h && g.outer == outer => g.inner.push((inner, t.c)),
                _ => groups.push(Group {
                    outer,
                    h: t.h,
                    inner: vec![(inner, t.c)],
                }),
            }
        }
        groups
    }

    fn grouped(&self, out: &mut String, nt: Notation) {
        let groups = self.groups();
        self.render_groups(&groups, out, nt);
    }

    /// The groups in turn: a group of one term (or the constant part) term by term, the
    /// others factored ([`View::render_factored`]).
    fn render_groups(&self, groups: &[Group], out: &mut String, nt: Notation) {
        let mut i = 0;
        for g in groups {
            let outer_empty = g.outer.is_empty() && g.h.is_one();
            if g.inner.len() == 1 || outer_empty {
                for &(im, c) in &g.inner {
                    push_sign(out, i, c.leading_sign() < 0);
                    i += 1;
                    let has_factors = !im.is_empty() || !outer_empty;
                    self.product(out, nt, c, has_factors, |f| {
                        f.mono(im);
                        f.mono(g.outer);
                        f.trig(g.h, self.angles);
                    });
                }
            } else {
                self.render_factored(g, out, i, nt);
                i += 1;
            }
        }
        if i == 0 {
            out.push('0');
        }
    }

    /// `c · g · (rest) · outer` for the i-th printed term: the rational content c and the
    /// monomial gcd g of the parameter polynomial out, rest's display-first coefficient
    /// positive.
    fn render_factored(&self, g: &Group, out: &mut String, i: usize, nt: Notation) {
        let gcd = disp_gcd(&g.inner);
        let content = rational_content(g.inner.iter().map(|x| x.1));
        let mut rest: Vec<(Disp, &Number)> = g
            .inner
            .iter()
            .map(|&(m, c)| (div_disp(m, &gcd), c))
            .collect();
        rest.sort_by(|a, b| a.0.cmp(&b.0));
        let neg = rest[0].1.leading_sign() < 0;
        let inv = (!content.is_one()).then(|| content.recip());
        push_sign(out, i, neg);
        self.product(out, nt, &Number::rational(content), true, |f| {
            f.mono(&gcd);
            f.sep();
            f.out.push_str(match nt {
                Notation::Text(_) => "(",
                Notation::Latex => "\\left(",
            });
            self.render_rest(f.out, nt, &rest, neg, inv.as_ref());
            f.out.push_str(match nt {
                Notation::Text(_) => ")",
                Notation::Latex => "\\right)",
            });
            f.mono(g.outer);
            f.trig(g.h, self.angles);
        });
    }

    /// The parameter polynomial inside the parentheses, each coefficient times `inv`
    /// (the inverse content) and its sign relative to the group's sign `neg`.
    fn render_rest(
        &self,
        out: &mut String,
        nt: Notation,
        rest: &[(Disp, &Number)],
        neg: bool,
        inv: Option<&BigRational>,
    ) {
        for (j, (m, c)) in rest.iter().enumerate() {
            push_sign(out, j, (c.leading_sign() < 0) != neg);
            let scaled;
            let c = match inv {
                Some(q) => {
                    scaled = c.scale(q);
                    &scaled
                }
                None => *c,
            };
            self.product(out, nt, c, !m.is_empty(), |f| f.mono(m));
        }
    }

    /// `|c| · factors`: the coefficient's lead, the factors separated by spaces, then
    /// the coefficient's trailing denominator (text).
    fn product(
        &self,
        out: &mut String,
        nt: Notation,
        c: &Number,
        has_factors: bool,
        body: impl FnOnce(&mut Factors),
    ) {
        let (written, trail) = push_coef_lead(out, nt, c, has_factors);
        let mut f = Factors {
            out,
            first: !written,
            nt,
            vars: &self.vars,
        };
        body(&mut f);
        match trail {
            Trail::None => {}
            Trail::Den(d) => {
                out.push('/');
                push_int(out, d);
            }
            Trail::Text(t) => out.push_str(&t),
        }
    }
}

/// The greatest common monomial (minimum powers) of the parameter monomials of a group.
fn disp_gcd(inner: &[(&[(u32, u32)], &Number)]) -> Disp {
    let mut gcd: Disp = inner[0].0.to_vec();
    for (m, _) in &inner[1..] {
        if gcd.is_empty() {
            break;
        }
        gcd.retain_mut(|(r, p)| match m.binary_search_by_key(r, |x| x.0) {
            Ok(j) => {
                *p = (*p).min(m[j].1);
                true
            }
            Err(_) => false,
        });
    }
    gcd
}

/// Writes the factors of one product, space-separated.
struct Factors<'o> {
    out: &'o mut String,
    first: bool,
    nt: Notation,
    vars: &'o Vars,
}

impl Factors<'_> {
    fn sep(&mut self) {
        if !self.first {
            self.out.push(' ');
        }
        self.first = false;
    }

    fn mono(&mut self, m: &[(u32, u32)]) {
        for &(r, p) in m {
            self.sep();
            let kind = self.vars.kinds[r as usize];
            match self.nt {
                Notation::Text(dots) => {
                    push_text_name(self.out, kind, dots);
                    if p != 1 {
                        push_u(self.out, '^', p);
                    }
                }
                Notation::Latex => {
                    match kind {
                        VarKind::Param(_) | VarKind::Free(_) => {
                            self.out.push_str(&self.vars.latex[r as usize])
                        }
                        _ => push_latex_var(self.out, kind),
                    }
                    self.power(p);
                }
            }
        }
    }

    /// `^2` (text) or `^{2}` (LaTeX) for p ≠ 1.
    fn power(&mut self, p: u32) {
        if p == 1 {
            return;
        }
        match self.nt {
            Notation::Text(_) => push_u(self.out, '^', p),
            Notation::Latex => {
                self.out.push_str("^{");
                push_u(self.out, ' ', p);
                self.out.push('}');
            }
        }
    }

    /// A harmonic, or the factors `c2^2 s23` of a product (`angles`: its basis).
    fn trig(&mut self, h: Trig, angles: &[Freq]) {
        match h {
            Trig::H(Harmonic::One) => {}
            Trig::H(Harmonic::Cos(k)) => self.trig_factor('c', k, 1),
            Trig::H(Harmonic::Sin(k)) => self.trig_factor('s', k, 1),
            Trig::P(t) => {
                for &(i, s, p) in t.factors() {
                    let k = &angles[i as usize];
                    if p > 0 {
                        self.trig_factor('c', k, p);
                    }
                    if s > 0 {
                        self.trig_factor('s', k, s);
                    }
                }
            }
        }
    }

    /// `c124` / `c_{124}` for unit coefficients on joints below 10, else `cos(q2 - q4)`
    /// (`f`: 'c' or 's'), to the power p.
    fn trig_factor(&mut self, f: char, k: &Freq, p: u32) {
        self.sep();
        let out = &mut *self.out;
        let unit = k.pairs().iter().all(|&(j, c)| c == 1 && j < 10);
        match (self.nt, unit) {
            (Notation::Text(_), true) => {
                out.push(f);
                k.pairs().iter().for_each(|p| push_u(out, ' ', p.0 as u32));
            }
            (Notation::Latex, true) => {
                out.push(f);
                out.push_str("_{");
                k.pairs().iter().for_each(|p| push_u(out, ' ', p.0 as u32));
                out.push('}');
            }
            (Notation::Text(_), false) => {
                out.push_str(if f == 'c' { "cos(" } else { "sin(" });
                push_angle(out, k, " ", "q", "");
                out.push(')');
            }
            (Notation::Latex, false) => {
                out.push_str(if f == 'c' { "\\cos(" } else { "\\sin(" });
                push_angle(out, k, " ", "q_{", "}");
                out.push(')');
            }
        }
        self.power(p);
    }
}

/// `m / g` for `g` dividing `m` (both in display order).
fn div_disp(m: &[(u32, u32)], g: &[(u32, u32)]) -> Disp {
    let mut out = Vec::with_capacity(m.len());
    let mut j = 0;
    for &(r, p) in m {
        let e = if j < g.len() && g[j].0 == r {
            j += 1;
            p - g[j - 1].1
        } else {
            p
        };
        if e > 0 {
            out.push((r, e));
        }
    }
    out
}

/// `-` / ` + ` / ` - ` before the i-th term of a sum.
fn push_sign(out: &mut String, i: usize, neg: bool) {
    out.push_str(match (i, neg) {
        (0, false) => "",
        (0, true) => "-",
        (_, false) => " + ",
        (_, true) => " - ",
    });
}

/// A small unsigned integer, after `prefix` (a space means none).
fn push_u(out: &mut String, prefix: char, n: u32) {
    use std::fmt::Write;
    if prefix != ' ' {
        out.push(prefix);
    }
    if n < 10 {
        out.push(char::from(b'0' + n as u8));
    } else {
        let _ = write!(out, "{n}");
    }
}

/// An integer; machine-sized values skip the big-integer formatter.
fn push_int(out: &mut String, n: &BigInt) {
    use std::fmt::Write;
    let _ = match n.to_i64() {
        Some(v) => write!(out, "{v}"),
        None => write!(out, "{n}"),
    };
}

/// |n|.
fn push_abs_int(out: &mut String, n: &BigInt) {
    use std::fmt::Write;
    let _ = match n.to_i64() {
        Some(v) if v.unsigned_abs() < 10 => {
            out.push(char::from(b'0' + v.unsigned_abs() as u8));
            Ok(())
        }
        Some(v) => write!(out, "{}", v.unsigned_abs()),
        None => write!(out, "{}", n.magnitude()),
    };
}

fn is_plus_minus_one(c: &Number) -> bool {
    c.as_rational()
        .is_some_and(|q| q.denom().is_one() && q.numer().magnitude().is_one())
}

/// |c| in plain infix (as `Number`'s `Display`).
fn push_abs_infix(out: &mut String, c: &Number) {
    use std::fmt::Write;
    match c.as_rational() {
        Some(q) => {
            push_abs_int(out, q.numer());
            if !q.denom().is_one() {
                out.push('/');
                push_int(out, q.denom());
            }
        }
        None => {
            let _ = write!(out, "{}", split_sign(c).1);
        }
    }
}

enum Trail<'c> {
    None,
    Den(&'c BigInt),
    Text(String),
}

/// The lead of |c| before a product's factors (omitted for 1 with factors); returns
/// whether anything was written and what follows the factors.
fn push_coef_lead<'c>(
    out: &mut String,
    nt: Notation,
    c: &'c Number,
    has_factors: bool,
) -> (bool, Trail<'c>) {
    if c.is_float() {
        return (
            push_float_lead(out, nt, c.to_f64().abs(), has_factors),
            Trail::None,
        );
    }
    if let Some(q) = c.as_rational() {
        return push_rational_lead(out, nt, q, has_factors);
    }
    let (lead, trail) = radical_lead(nt, c, has_factors);
    out.push_str(&lead);
    (!lead.is_empty(), Trail::Text(trail))
}

/// A float |c| = x (omitted for 1 with factors): 12 significant digits.
fn push_float_lead(out: &mut String, nt: Notation, x: f64, has_factors: bool) -> bool {
    let written = !(x == 1.0 && has_factors);
    if written {
        match nt {
            Notation::Latex => out.push_str(&float_latex(x)),
            Notation::Text(_) => out.push_str(&float_short(x)),
        }
    }
    written
}

/// A rational |q|: `\frac{n}{d}` in LaTeX, else the numerator now and `/d` after the
/// factors.
fn push_rational_lead<'c>(
    out: &mut String,
    nt: Notation,
    q: &'c BigRational,
    has_factors: bool,
) -> (bool, Trail<'c>) {
    let (n, d) = (q.numer(), q.denom());
    if matches!(nt, Notation::Latex) && !d.is_one() {
        out.push_str("\\frac{");
        push_abs_int(out, n);
        out.push_str("}{");
        push_int(out, d);
        out.push('}');
        return (true, Trail::None);
    }
    let written = !(n.magnitude().is_one() && has_factors);
    if written {
        push_abs_int(out, n);
    }
    let trail = if d.is_one() {
        Trail::None
    } else {
        Trail::Den(d)
    };
    (written, trail)
}

/// An irrational |c| over its common denominator: `(lead, trail)`, `sqrt(2)` and `/4`
/// in text, `\frac{\sqrt{2}}{4}` in LaTeX (a lead of 1 with factors is omitted).
fn radical_lead(nt: Notation, c: &Number, has_factors: bool) -> (String, String) {
    let (num, den) = common_denominator(&split_sign(c).1);
    let drop_one = |lead: String| {
        if lead == "1" && has_factors {
            String::new()
        } else {
            lead
        }
    };
    match nt {
        Notation::Text(_) => {
            let lead = drop_one(numerator_text(&num, "sqrt(", ")", "(", ")"));
            let trail = if den.is_one() {
                String::new()
            } else {
                format!("/{den}")
            };
            (lead, trail)
        }
        Notation::Latex => {
            let lead = numerator_text(&num, "\\sqrt{", "}", "\\left(", "\\right)");
            if den.is_one() {
                (drop_one(lead), String::new())
            } else {
                (format!("\\frac{{{lead}}}{{{den}}}"), String::new())
            }
        }
    }
}

/// `q1`, `qd1`, `qdd1` or the symbol's name.
fn push_plain_name(out: &mut String, k: VarKind) {
    match k {
        VarKind::Q(i) => push_u(out, 'q', i as u32),
        VarKind::Qd(i) => {
            out.push_str("qd");
            push_u(out, ' ', i as u32);
        }
        VarKind::Qdd(i) => {
            out.push_str("qdd");
            push_u(out, ' ', i as u32);
        }
        VarKind::Param(s) | VarKind::Free(s) => out.push_str(s),
    }
}

fn push_text_name(out: &mut String, k: VarKind, dots: bool) {
    match (k, dots) {
        (VarKind::Qd(i), true) => {
            out.push_str("q\u{307}");
            push_u(out, ' ', i as u32);
        }
        (VarKind::Qdd(i), true) => {
            out.push_str("q\u{308}");
            push_u(out, ' ', i as u32);
        }
        _ => push_plain_name(out, k),
    }
}

fn push_latex_var(out: &mut String, k: VarKind) {
    let (pre, i) = match k {
        VarKind::Q(i) => ("q_{", i),
        VarKind::Qd(i) => ("\\dot q_{", i),
        VarKind::Qdd(i) => ("\\ddot q_{", i),
        VarKind::Param(s) | VarKind::Free(s) => return out.push_str(&latex_name(s)),
    };
    out.push_str(pre);
    push_u(out, ' ', i as u32);
    out.push('}');
}

/// `q2 - q4`, `2 q1 + q3` (sep between coefficient and name; names `{pre}{j}{post}`).
fn push_angle(out: &mut String, k: &Freq, sep: &str, pre: &str, post: &str) {
    for (i, &(j, c)) in k.pairs().iter().enumerate() {
        push_sign(out, i, c < 0);
        if c.abs() != 1 {
            push_u(out, ' ', c.unsigned_abs());
            out.push_str(sep);
        }
        push_angle_name(out, j, pre, post);
    }
}

/// The angle of index j: `{pre}{j}{post}` for the joint q_j, the symbol's name for an
/// angle symbol (its LaTeX name when `post` closes a LaTeX group).
fn push_angle_name(out: &mut String, j: u16, pre: &str, post: &str) {
    if !super::expr::is_symbol_angle(j) {
        out.push_str(pre);
        push_u(out, ' ', j as u32);
        out.push_str(post);
        return;
    }
    let name = Var::of_angle(j).name();
    if post == "}" {
        out.push_str(&latex_name(&name));
    } else {
        out.push_str(&name);
    }
}

/// A float for a reader: 12 significant digits (`0.05797333375`, not the
/// `0.057973333749999995` of its last rounding); the infix keeps every digit.
fn float_short(x: f64) -> String {
    let rounded: f64 = format!("{x:.11e}").parse().unwrap_or(x);
    float_text(rounded)
}

/// A float in LaTeX: `0.4318`, `1.5 \\cdot 10^{-7}` (12 significant digits).
fn float_latex(x: f64) -> String {
    let t = float_short(x);
    match t.split_once('e') {
        Some((m, e)) => format!("{m} \\cdot 10^{{{e}}}"),
        None => t,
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

/// The positive rational content of a polynomial with rational coefficients
/// (gcd of numerators / lcm of denominators), else 1.
fn rational_content<'c>(cs: impl Iterator<Item = &'c Number>) -> BigRational {
    let mut num = BigInt::zero();
    let mut den = BigInt::one();
    for c in cs {
        let Some(q) = c.as_rational() else {
            return BigRational::one();
        };
        if !num.is_one() {
            num = num.gcd(q.numer());
        }
        if !q.denom().is_one() {
            den = den.lcm(q.denom());
        }
    }
    if num.is_zero() {
        BigRational::one()
    } else {
        BigRational::new(num, den)
    }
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
    fn grouped_content_and_all_notations_at_once() {
        let e = ex("(2*m1 + 4*m2)*cos(q1)/3 - (m1 - sqrt(2)*m2)*qd1^2*sin(q1 - 2*q2) + 5/7");
        assert_eq!(
            to_text(&e),
            "5/7 + 2 (m1 + 2 m2) c1/3 - (m1 - sqrt(2) m2) qd1^2 sin(q1 - 2 q2)"
        );
        assert_eq!(
            to_latex(&e),
            "\\frac{5}{7} + \\frac{2}{3} \\left(m_{1} + 2 m_{2}\\right) c_{1} \
             - \\left(m_{1} - \\sqrt{2} m_{2}\\right) \\dot q_{1}^{2} \\sin(q_{1} - 2 q_{2})"
        );
        for e in [e, Expr::zero(), ex("-sqrt(3)/2*a1*qd2"), ex("cos(pi/12)*x")] {
            let n = to_notations(&e);
            assert_eq!(n.text, to_text(&e));
            assert_eq!(n.infix, to_infix(&e));
            assert_eq!(n.latex, to_latex(&e));
        }
    }

    #[test]
    fn product_form_in_three_notations() {
        let e = ex("a*cos(q2)*cos(q2 + q3) + b*sin(q2 + q3)^2 - 2*cos(q2)^2*qd1");
        let h = to_notations_in(&e, &TextOptions::default(), TrigForm::Harmonic);
        assert_eq!(h.text, to_text(&e));
        assert_eq!(h.terms, e.len());
        let p = to_notations_in(&e, &TextOptions::default(), TrigForm::Product);
        assert_eq!(p.text, "b + a c2 c23 - 2 qd1 c2^2 - b c23^2");
        assert_eq!(
            p.infix,
            "b + a*cos(q2)*cos(q2 + q3) - 2*qd1*cos(q2)^2 - b*cos(q2 + q3)^2"
        );
        assert_eq!(
            p.latex,
            "b + a c_{2} c_{23} - 2 \\dot q_{1} c_{2}^{2} - b c_{23}^{2}"
        );
        assert_eq!(p.terms, 4);
        assert_eq!(parse_expr(&p.infix, &Symbols::default()).unwrap(), e);
        let auto = to_notations_in(&e, &TextOptions::default(), TrigForm::Auto);
        assert_eq!(auto, if p.terms < h.terms { p } else { h });
        // A planar chain's harmonics are the course's form already: auto keeps them.
        let m = ex("a + b*cos(q2) + c*cos(q3) + d*cos(q2 + q3)");
        let auto = to_notations_in(&m, &TextOptions::default(), TrigForm::Auto);
        assert_eq!(auto.text, to_text(&m));
    }

    #[test]
    fn ratfun_printing() {
        let r = RatFun::new(ex("m3*dc3"), ex("m3 + m4")).unwrap();
        assert_eq!(r.to_text(), "(dc3 m3)/(m3 + m4)");
        assert_eq!(r.to_latex(), "\\frac{d_{c3} m_{3}}{m_{3} + m_{4}}");
        assert_eq!(r.to_infix(), "(dc3*m3)/(m3 + m4)");
    }

    /// The infix of `r` parses back to the same rational function.
    fn reads_back(r: &RatFun) {
        let back = crate::symbolic::convert::to_ratfun(
            &crate::symbolic::grammar::parse(&r.to_infix()).unwrap(),
            &crate::symbolic::convert::Symbols::default(),
        )
        .unwrap();
        assert!(back.equals(r), "{} reads back as {}", r.to_infix(), back);
    }

    /// A fraction prints both parts in one trig form, the product form where the two
    /// parts are shorter in it, divided by the denominator's rational content; its
    /// infix reads back as the same function.
    #[test]
    fn a_fraction_prints_in_one_form_without_a_common_constant() {
        // (v cos²q1)/q2: 2 + 1 harmonic terms, 1 + 1 in the product form.
        let r = RatFun::new(ex("v/2 + v*cos(2*q1)/2"), ex("q2")).unwrap();
        assert_eq!(r.to_text(), "(v c1^2)/(q2)");
        // 2 q2 c1 / (2 − 2 c1² + 2 q2² c1²): the content 2 divides out.
        let r = RatFun::new(
            ex("2*q2*cos(q1)"),
            ex("1 + q2^2 - cos(2*q1) + q2^2*cos(2*q1)"),
        )
        .unwrap();
        assert_eq!(r.to_text(), "(q2 c1)/(1 - c1^2 + q2^2 c1^2)");
        reads_back(&r);
        // A one-term denominator gets coefficient 1.
        let r = RatFun::new(ex("cos(q2)^2"), ex("16/3*l*cos(q1)^2*cos(q2)^4")).unwrap();
        assert_eq!(r.to_text(), "(3 c2^2/16)/(l c1^2 c2^4)");
        reads_back(&r);
        // A polynomial numerator over a product-form denominator is rescaled with it.
        let r = RatFun::new(ex("6*x + 3"), ex("3*cos(q1)^2*sin(q2)")).unwrap();
        assert_eq!(r.to_text(), "(1 + 2 x)/(c1^2 s2)");
        reads_back(&r);
        // In the harmonic form (--trig harmonic) nothing is rescaled.
        let r = RatFun::new(ex("v/2 + v*cos(2*q1)/2"), ex("q2")).unwrap();
        let h = r.notations_in(TrigForm::Harmonic).text;
        assert_eq!(h, "(v/2 + v cos(2 q1)/2)/(q2)");
        assert_eq!(r.notations_in(TrigForm::Product).text, "(v c1^2)/(q2)");
    }
}
