//! The course notation of labels (`q̈_D`, `τ_A`, `J#`, `M⁻¹(q)`, `‖q̇‖`, `task error b −
//! J q̇`) read into [`Atom`]s, so that the LaTeX renderer prints them as mathematics
//! (`\ddot{q}_{D}`, `\tau_{A}`, `J^{\#}`) and the HTML renderer as MathML, from one
//! reading. English words stay words (`\text{task error}`); single letters are
//! variables; a letter followed by digits is subscripted (`J12` is J₁₂).
//!
//! Reading never fails: a character without a meaning here is an [`Atom::Op`] of its
//! own, which each renderer prints as best it can.

/// An accent over a letter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Accent {
    Dot,
    Ddot,
    Dddot,
    Bar,
    Tilde,
    Hat,
}

/// One piece of a label.
#[derive(Debug, Clone, PartialEq)]
pub enum Atom {
    /// English words with the spaces between them: `task error`.
    Words(String),
    /// A variable: one letter (`q`, `τ`) or an upright name (`Sprime`), with accents.
    Ident { name: String, accents: Vec<Accent> },
    /// A number as written: `2`, `1e-3`, `11.1111`.
    Number(String),
    /// An operator name printed upright: `det`, `max`, `rank`.
    Function(String),
    /// Anything else, one character: `+`, `(`, `‖`, `≤`.
    Op(char),
    /// A space between two atoms.
    Space,
    /// A subscript of the atom before.
    Sub(Vec<Atom>),
    /// A superscript of the atom before (`#`, `T`, `-1`, `*`, `′`).
    Sup(Vec<Atom>),
}

/// Short English words (two letters) that are words, not products of two variables.
const SHORT_WORDS: &[&str] = &[
    "of", "on", "in", "is", "at", "by", "to", "or", "as", "if", "be", "no", "we", "an",
];

/// Names printed as upright operators when no English word follows.
pub const FUNCTIONS: &[&str] = &[
    "det", "max", "min", "lim", "rank", "sign", "Re", "Im", "sin", "cos", "tan", "exp", "ln",
    "log", "diag", "tr",
];

/// Reads a label.
pub fn parse(label: &str) -> Vec<Atom> {
    let chars: Vec<char> = label.chars().collect();
    let mut out: Vec<Atom> = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        i = step(&chars, i, &mut out);
    }
    merge_words(out)
}

/// Reads one atom (or attaches a mark to the last one) from `chars[i..]`; returns the
/// index after it.
fn step(chars: &[char], i: usize, out: &mut Vec<Atom>) -> usize {
    let c = chars[i];
    if let Some(a) = combining(c) {
        if let Some(Atom::Ident { accents, .. }) = out.last_mut() {
            accents.push(a);
        }
        return i + 1;
    }
    if c.is_ascii_alphabetic() {
        return letters(chars, i, out);
    }
    if c.is_ascii_digit() || (c == '.' && chars.get(i + 1).is_some_and(char::is_ascii_digit)) {
        let end = number_end(chars, i);
        out.push(Atom::Number(chars[i..end].iter().collect()));
        return end;
    }
    if let Some(s) = superscript(c) {
        let mut text = String::from(s);
        let mut j = i + 1;
        while let Some(s) = chars.get(j).and_then(|c| superscript(*c)) {
            text.push(s);
            j += 1;
        }
        out.push(Atom::Sup(parse(&text)));
        return j;
    }
    if let Some(d) = subscript(c) {
        let mut text = String::from(d);
        let mut j = i + 1;
        while let Some(d) = chars.get(j).and_then(|c| subscript(*c)) {
            text.push(d);
            j += 1;
        }
        out.push(Atom::Sub(vec![Atom::Number(text)]));
        return j;
    }
    symbol(chars, i, out)
}

/// Characters that are neither letters, digits nor scripts.
fn symbol(chars: &[char], i: usize, out: &mut Vec<Atom>) -> usize {
    let c = chars[i];
    let after_base = matches!(
        out.last(),
        Some(Atom::Ident { .. } | Atom::Op(')' | ']' | '|' | '‖') | Atom::Sub(_) | Atom::Sup(_))
    );
    match c {
        '_' => return subscript_run(chars, i + 1, out),
        '#' => out.push(Atom::Sup(vec![Atom::Op('#')])),
        '*' | '\'' | '′' | '″' if after_base => {
            let primes = match c {
                '*' => vec![Atom::Op('*')],
                '″' => vec![Atom::Op('′'), Atom::Op('′')],
                _ => vec![Atom::Op('′')],
            };
            out.push(Atom::Sup(primes))
        }
        ' ' | '\t' | '\n' => {
            if !matches!(out.last(), None | Some(Atom::Space)) {
                out.push(Atom::Space);
            }
        }
        _ => match precomposed(c) {
            Some((base, accent)) => out.push(Atom::Ident {
                name: base.to_string(),
                accents: vec![accent],
            }),
            None if c.is_alphabetic() => out.push(Atom::Ident {
                name: c.to_string(),
                accents: Vec::new(),
            }),
            None => out.push(Atom::Op(c)),
        },
    }
    i + 1
}

/// A run of ASCII letters: words, a function name, an upright name or a variable (and
/// the digits that subscript it).
fn letters(chars: &[char], i: usize, out: &mut Vec<Atom>) -> usize {
    let mut end = i;
    while end < chars.len() && chars[end].is_ascii_alphabetic() {
        end += 1;
    }
    let run: String = chars[i..end].iter().collect();
    let next = chars.get(end).copied();
    let bound = next.is_some_and(|c| {
        c.is_ascii_digit()
            || "_(#'′*".contains(c)
            || superscript(c).is_some()
            || combining(c).is_some()
    });
    let word = !bound && (run.len() >= 3 || SHORT_WORDS.contains(&run.as_str()));
    if FUNCTIONS.contains(&run.as_str()) && !next_is_word(chars, end) {
        out.push(Atom::Function(run));
    } else if word {
        out.push(Atom::Words(run));
    } else {
        out.push(Atom::Ident {
            name: run,
            accents: Vec::new(),
        });
    }
    if next.is_some_and(|c| c.is_ascii_digit()) && !matches!(out.last(), Some(Atom::Words(_))) {
        let mut d = end;
        while d < chars.len() && chars[d].is_ascii_digit() {
            d += 1;
        }
        out.push(Atom::Sub(vec![Atom::Number(
            chars[end..d].iter().collect(),
        )]));
        return d;
    }
    end
}

/// Whether an English word (three letters or more) follows `chars[i..]` after spaces.
fn next_is_word(chars: &[char], mut i: usize) -> bool {
    while chars.get(i) == Some(&' ') {
        i += 1;
    }
    let start = i;
    while chars.get(i).is_some_and(char::is_ascii_alphabetic) {
        i += 1;
    }
    i - start >= 3 && !chars.get(i).is_some_and(|c| "_(".contains(*c))
}

/// `_min`, `_1`, `_c1`, `_τ`, `_∞`: the subscript after `_`.
fn subscript_run(chars: &[char], i: usize, out: &mut Vec<Atom>) -> usize {
    let mut end = i;
    while end < chars.len() && chars[end].is_ascii_alphanumeric() {
        end += 1;
    }
    if end == i {
        // One character that is not ASCII (`_∞`, `_τ`), or nothing.
        return match chars.get(i) {
            Some(c) if !c.is_whitespace() => {
                out.push(Atom::Sub(parse(&c.to_string())));
                i + 1
            }
            _ => {
                out.push(Atom::Op('_'));
                i
            }
        };
    }
    let text: String = chars[i..end].iter().collect();
    let inner = if text.chars().all(|c| c.is_ascii_alphabetic()) && text.len() >= 2 {
        vec![Atom::Function(text)]
    } else {
        parse(&text)
    };
    out.push(Atom::Sub(inner));
    end
}

fn number_end(chars: &[char], i: usize) -> usize {
    let digits = |mut j: usize| {
        while j < chars.len() && chars[j].is_ascii_digit() {
            j += 1;
        }
        j
    };
    let mut j = digits(i);
    if chars.get(j) == Some(&'.') && chars.get(j + 1).is_some_and(char::is_ascii_digit) {
        j = digits(j + 1);
    }
    // An exponent: `1e-3`, `2e5`.
    if chars.get(j) == Some(&'e') {
        let k = j + 1 + usize::from(chars.get(j + 1).is_some_and(|c| "+-".contains(*c)));
        if chars.get(k).is_some_and(char::is_ascii_digit) {
            j = digits(k);
        }
    }
    j
}

/// Words separated by single spaces, a hyphen or an apostrophe (`left-hand`, `joint's`,
/// `conditions'`) become one [`Atom::Words`].
fn merge_words(atoms: Vec<Atom>) -> Vec<Atom> {
    let mut out: Vec<Atom> = Vec::new();
    let mut it = atoms.into_iter().peekable();
    while let Some(a) = it.next() {
        let next = it.peek();
        let next_word = matches!(next, Some(Atom::Words(_)));
        let joins = |c: char| match c {
            ' ' | '-' => next_word,
            '\'' => next_word || next.is_none() || matches!(next, Some(Atom::Space)),
            _ => false,
        };
        match (a, out.last_mut()) {
            (Atom::Words(w), Some(Atom::Words(prev))) => prev.push_str(&w),
            (Atom::Space, Some(Atom::Words(prev))) if joins(' ') => prev.push(' '),
            (Atom::Op(c), Some(Atom::Words(prev))) if joins(c) => prev.push(c),
            (Atom::Op('\''), Some(Atom::Words(prev))) if matches!(next, Some(Atom::Ident { name, .. }) if name == "s") =>
            {
                prev.push_str("'s");
                it.next();
            }
            (a, _) => out.push(a),
        }
    }
    out
}

/// A combining accent.
pub fn combining(c: char) -> Option<Accent> {
    Some(match c {
        '\u{0307}' => Accent::Dot,
        '\u{0308}' => Accent::Ddot,
        '\u{20DB}' => Accent::Dddot,
        '\u{0304}' | '\u{0305}' => Accent::Bar,
        '\u{0303}' => Accent::Tilde,
        '\u{0302}' => Accent::Hat,
        _ => return None,
    })
}

/// A letter with its accent composed into one character: `Ṁ` is M with a dot.
pub fn precomposed(c: char) -> Option<(char, Accent)> {
    const TABLE: &[(char, char, Accent)] = &[
        ('Ṁ', 'M', Accent::Dot),
        ('ṁ', 'm', Accent::Dot),
        ('ė', 'e', Accent::Dot),
        ('ż', 'z', Accent::Dot),
        ('ṙ', 'r', Accent::Dot),
        ('ṡ', 's', Accent::Dot),
        ('ẋ', 'x', Accent::Dot),
        ('ẏ', 'y', Accent::Dot),
        ('ṗ', 'p', Accent::Dot),
        ('ḟ', 'f', Accent::Dot),
        ('ȧ', 'a', Accent::Dot),
        ('ḃ', 'b', Accent::Dot),
        ('ċ', 'c', Accent::Dot),
        ('ḋ', 'd', Accent::Dot),
        ('ẇ', 'w', Accent::Dot),
        ('ë', 'e', Accent::Ddot),
        ('ẍ', 'x', Accent::Ddot),
        ('ÿ', 'y', Accent::Ddot),
        ('ä', 'a', Accent::Ddot),
        ('ü', 'u', Accent::Ddot),
        ('ö', 'o', Accent::Ddot),
        ('ï', 'i', Accent::Ddot),
        ('ū', 'u', Accent::Bar),
        ('ȳ', 'y', Accent::Bar),
        ('ā', 'a', Accent::Bar),
        ('ē', 'e', Accent::Bar),
        ('ī', 'i', Accent::Bar),
        ('ō', 'o', Accent::Bar),
        ('ñ', 'n', Accent::Tilde),
        ('õ', 'o', Accent::Tilde),
        ('ã', 'a', Accent::Tilde),
        ('â', 'a', Accent::Hat),
        ('ê', 'e', Accent::Hat),
        ('ô', 'o', Accent::Hat),
    ];
    TABLE
        .iter()
        .find(|(p, _, _)| *p == c)
        .map(|(_, b, a)| (*b, *a))
}

/// A superscript character as the ASCII it stands for: `⁻` is `-`, `ᵀ` is `T`.
pub fn superscript(c: char) -> Option<char> {
    Some(match c {
        '⁰' => '0',
        '¹' => '1',
        '²' => '2',
        '³' => '3',
        '⁴' => '4',
        '⁵' => '5',
        '⁶' => '6',
        '⁷' => '7',
        '⁸' => '8',
        '⁹' => '9',
        '⁺' => '+',
        '⁻' => '-',
        'ᵀ' => 'T',
        'ⁿ' => 'n',
        'ⁱ' => 'i',
        _ => return None,
    })
}

/// A subscript digit as its digit: `₀` is `0`.
pub fn subscript(c: char) -> Option<char> {
    let d = (c as u32).checked_sub('₀' as u32)?;
    (d < 10).then(|| char::from_digit(d, 10)).flatten()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ident(n: &str) -> Atom {
        Atom::Ident {
            name: n.into(),
            accents: vec![],
        }
    }

    #[test]
    fn accents_scripts_and_words() {
        assert_eq!(
            parse("q̈_D"),
            vec![
                Atom::Ident {
                    name: "q".into(),
                    accents: vec![Accent::Ddot]
                },
                Atom::Sub(vec![ident("D")])
            ]
        );
        assert_eq!(
            parse("J#"),
            vec![ident("J"), Atom::Sup(vec![Atom::Op('#')])]
        );
        assert_eq!(
            parse("M⁻¹"),
            vec![
                ident("M"),
                Atom::Sup(vec![Atom::Op('-'), Atom::Number("1".into())])
            ]
        );
        assert_eq!(
            parse("J12"),
            vec![ident("J"), Atom::Sub(vec![Atom::Number("12".into())])]
        );
        assert_eq!(
            parse("T_min"),
            vec![ident("T"), Atom::Sub(vec![Atom::Function("min".into())])]
        );
        let a = parse("task error b − J q̇");
        assert_eq!(a[0], Atom::Words("task error".into()));
        assert_eq!(a[2], ident("b"));
        assert_eq!(parse("det K̄")[0], Atom::Function("det".into()));
        assert_eq!(parse("sign changes")[0], Atom::Words("sign changes".into()));
        assert_eq!(parse("Sprime(q)")[0], ident("Sprime"));
        assert_eq!(
            parse("Ṁ")[0],
            Atom::Ident {
                name: "M".into(),
                accents: vec![Accent::Dot]
            }
        );
        assert_eq!(parse("1e-3")[0], Atom::Number("1e-3".into()));
        assert_eq!(parse("q̇₀")[1], Atom::Sub(vec![Atom::Number("0".into())]));
    }
}
