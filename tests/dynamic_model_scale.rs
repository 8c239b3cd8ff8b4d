//! The dynamic model at spatial scale (issue 14): 6R and 7R arms with data-sheet
//! parameters, their equilibria, and the messages of models too large to derive.

use solve::problem::parse_str;
use solve::report::{Cell, Report, Value};

/// The report of a problem file (solved by the library, as the binary does).
fn report_of(path: &str) -> Report {
    let text = std::fs::read_to_string(path).unwrap();
    let problem = parse_str(path, &text).unwrap_or_else(|e| panic!("{e}"));
    solve::solvers::solve(&problem).unwrap_or_else(|e| panic!("{e:#}"))
}

fn item<'a>(r: &'a Report, section: &str, key: &str) -> &'a Value {
    r.sections
        .iter()
        .find(|s| s.id == section)
        .and_then(|s| s.items.iter().find(|i| i.key == key))
        .map(|i| &i.value)
        .unwrap_or_else(|| panic!("no {section}.{key}"))
}

/// Regression: g of the Puma 560 does not depend on q1 and q6, and the multistart
/// sampled those two free angles with 14 880 "equilibria" (1.7 s, 15 000 lines). The
/// joints absent from g are now free in every equilibrium, reported once.
#[test]
fn joints_absent_from_g_are_free_not_sampled() {
    let r = report_of("tests/fixtures/dynamic_model/puma560_data_sheet.toml");
    let Value::Int(count) = *item(&r, "equilibria", "count") else {
        panic!("count is not an integer");
    };
    assert!((1..=64).contains(&count), "{count} equilibria");
    assert_eq!(item(&r, "equilibria", "continuum"), &Value::Bool(true));
    let table = r
        .sections
        .iter()
        .find(|s| s.id == "equilibria")
        .and_then(|s| s.tables.iter().find(|t| t.id == "solutions"))
        .expect("a table of solutions");
    for row in &table.rows {
        assert_eq!(row[1], Cell::Text("any".into()), "q1 is free: {row:?}");
        assert_eq!(row[6], Cell::Text("any".into()), "q6 is free: {row:?}");
        for cell in &row[2..6] {
            assert!(matches!(cell, Cell::Num(x) if x.is_finite()), "{row:?}");
        }
    }
    let Value::Scalar(res) = *item(&r, "equilibria", "residual") else {
        panic!("no residual");
    };
    assert!(res < 1e-12, "residual {res}");
}
