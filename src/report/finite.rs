//! The last-resort guard before rendering: every number of a report (items, table
//! cells, plot series and bounds, factor exponents) must be finite. Solvers are meant
//! never to produce NaN or ±∞; if one slips through, the run refuses to print that
//! report rather than show `NaN`, `inf` or a JSON `null` where a number belongs.

use super::{Cell, Factor, Report, Value};

/// Where a non-finite number sits in a report, and what it is.
#[derive(Debug, Clone, PartialEq)]
pub struct NonFinite {
    /// A report path: `section.key`, `section.table[row, column]`, `plot id, line`.
    pub place: String,
    pub value: f64,
}

impl std::fmt::Display for NonFinite {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let what = if self.value.is_nan() {
            "an undefined value (not a number)"
        } else {
            "an infinite value"
        };
        write!(f, "{what} for {}", self.place)
    }
}

/// The first non-finite number (displayed in words, so that the message itself holds
/// no `NaN` or `inf`) of the report, in report order, or `None`.
pub fn first_non_finite(r: &Report) -> Option<NonFinite> {
    items(r)
        .or_else(|| tables(r))
        .or_else(|| series(r))
        .or_else(|| texts(r))
}

/// Whether a text holds a non-finite number as Rust prints it (`NaN`, `inf`, `-inf`).
fn prints_non_finite(t: &str) -> bool {
    // Most texts hold neither word: only those are split into words.
    (t.contains("NaN") || t.contains("inf"))
        && t.split(|c: char| !c.is_alphanumeric())
            .any(|w| w == "NaN" || w == "inf")
}

/// Numbers that reached a text: labels, notes, text items and text cells. The value
/// reported is NaN (which of the two it was is lost in the text).
fn texts(r: &Report) -> Option<NonFinite> {
    // The place is written only for the text that holds one (a report has many).
    let hit = |place: &dyn Fn() -> String, t: &str| {
        prints_non_finite(t).then(|| NonFinite {
            place: place(),
            value: f64::NAN,
        })
    };
    let item_texts = r.sections.iter().find_map(|s| {
        s.items.iter().find_map(|item| {
            let text = match &item.value {
                Value::Text(t) => t.as_str(),
                _ => "",
            };
            // The label and the text are words apart: each is scanned on its own.
            let place = || format!("the text of `{}.{}`", s.id, item.key);
            hit(&place, &item.label).or_else(|| hit(&place, text))
        })
    });
    item_texts
        .or_else(|| {
            r.sections.iter().find_map(|s| {
                let cells = s.tables.iter().flat_map(|t| t.rows.iter().flatten());
                let mut texts = s
                    .notes
                    .iter()
                    .map(String::as_str)
                    .chain(cells.filter_map(|c| match c {
                        Cell::Text(t) => Some(t.as_str()),
                        Cell::Num(_) => None,
                    }));
                texts.find_map(|t| hit(&|| format!("a text of section `{}`", s.id), t))
            })
        })
        .or_else(|| {
            r.notes
                .iter()
                .find_map(|n| hit(&|| "a note of the report".into(), n))
        })
}

/// The first non-finite of `xs`, at the place `place()` names (written only then).
fn bad(place: impl FnOnce() -> String, xs: impl IntoIterator<Item = f64>) -> Option<NonFinite> {
    xs.into_iter()
        .find(|x| !x.is_finite())
        .map(|value| NonFinite {
            place: place(),
            value,
        })
}

/// Item values (numbers of scalars, vectors, matrices) and factor exponents, scanned in
/// place (nothing is copied or written unless a number is not finite).
fn items(r: &Report) -> Option<NonFinite> {
    r.sections.iter().find_map(|s| {
        s.items.iter().find_map(|item| {
            let path = || format!("{}.{}", s.id, item.key);
            let numbers: &mut dyn Iterator<Item = f64> = match &item.value {
                Value::Scalar(x) => &mut std::iter::once(*x),
                Value::Vector(v) => &mut v.iter().copied(),
                Value::Matrix(m) => &mut m.iter().flatten().copied(),
                _ => &mut std::iter::empty(),
            };
            let exponents: &mut dyn Iterator<Item = f64> = match &item.factor {
                Factor::Monomial(m) => &mut m.values().map(|e| f64::from(*e) / 2.0),
                Factor::NotMonomial => &mut std::iter::empty(),
            };
            bad(|| format!("`{}`", path()), numbers)
                .or_else(|| bad(|| format!("the factor of `{}`", path()), exponents))
        })
    })
}

fn tables(r: &Report) -> Option<NonFinite> {
    r.sections.iter().find_map(|s| {
        s.tables.iter().find_map(|t| {
            t.rows.iter().enumerate().find_map(|(i, row)| {
                row.iter().enumerate().find_map(|(j, c)| match c {
                    Cell::Num(x) => bad(
                        || {
                            format!(
                                "table `{}.{}`, row {}, column `{}`",
                                s.id,
                                t.id,
                                i + 1,
                                t.columns.get(j).map_or("?", String::as_str)
                            )
                        },
                        [*x],
                    ),
                    Cell::Text(_) => None,
                })
            })
        })
    })
}

fn series(r: &Report) -> Option<NonFinite> {
    r.series.iter().find_map(|s| {
        bad(
            || format!("the abscissa of plot `{}`", s.id),
            s.x.iter().copied(),
        )
        .or_else(|| {
            bad(
                || format!("a bound of plot `{}`", s.id),
                s.bounds.iter().copied(),
            )
        })
        .or_else(|| {
            s.lines.iter().find_map(|l| {
                bad(
                    || format!("line `{}` of plot `{}`", l.label, s.id),
                    l.y.iter().copied(),
                )
            })
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::{Line, Section, Series, Table};

    fn report() -> Report {
        let mut s = Section::new("kin", "Kinematics");
        s.push(
            "J",
            "J",
            Value::Matrix(vec![vec![1.0, 2.0], vec![3.0, 4.0]]),
        );
        s.tables.push(Table {
            id: "steps".into(),
            title: String::new(),
            columns: vec!["t".into(), "x".into()],
            rows: vec![vec![Cell::Num(0.0), Cell::Text("a".into())]],
        });
        Report {
            sections: vec![s],
            series: vec![Series {
                id: "q".into(),
                x: vec![0.0, 1.0],
                lines: vec![Line {
                    label: "q1".into(),
                    y: vec![0.0, 1.0],
                }],
                ..Default::default()
            }],
            ..Default::default()
        }
    }

    #[test]
    fn a_finite_report_passes() {
        assert_eq!(first_non_finite(&report()), None);
        let mut r = report();
        r.sections[0].notes.push("σ_min = NaN".into());
        assert_eq!(
            first_non_finite(&r).unwrap().place,
            "a text of section `kin`"
        );
        let mut r = report();
        r.sections[0]
            .notes
            .push("the infimum is reached (inference)".into());
        assert_eq!(first_non_finite(&r), None);
    }

    #[test]
    fn every_place_of_a_number_is_scanned() {
        let mut r = report();
        r.sections[0].items[0].value = Value::Matrix(vec![vec![1.0, f64::NAN]]);
        assert_eq!(first_non_finite(&r).unwrap().place, "`kin.J`");
        let mut r = report();
        r.sections[0].tables[0].rows[0][0] = Cell::Num(f64::INFINITY);
        let e = first_non_finite(&r).unwrap();
        assert_eq!(e.place, "table `kin.steps`, row 1, column `t`");
        assert_eq!(e.value, f64::INFINITY);
        let mut r = report();
        r.series[0].lines[0].y[1] = f64::NEG_INFINITY;
        assert_eq!(first_non_finite(&r).unwrap().place, "line `q1` of plot `q`");
        let mut r = report();
        r.series[0].x[0] = f64::NAN;
        assert_eq!(
            first_non_finite(&r).unwrap().place,
            "the abscissa of plot `q`"
        );
        let mut r = report();
        r.series[0].bounds.push(f64::NAN);
        assert_eq!(first_non_finite(&r).unwrap().place, "a bound of plot `q`");
    }
}
