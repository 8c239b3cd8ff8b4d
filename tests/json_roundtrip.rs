//! Every shipped problem file, solved in-process: its JSON report is valid JSON that
//! reads back, and every expression's `infix` parses with the project's grammar
//! (src/symbolic/grammar.rs) — what `--check` and SymPy consumers rely on.

use solve::report::{json, Value};
use solve::symbolic::grammar;
use solve::symbolic::{to_ratfun, Symbols};

#[test]
fn json_is_valid_and_every_infix_parses_back() {
    let mut files: Vec<_> = std::fs::read_dir("problems")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(!files.is_empty());
    let (mut expressions, mut json_infixes, mut failures) = (0, 0, Vec::new());
    for path in &files {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).unwrap();
        let problem = solve::problem::parse_str(&name, &text).unwrap();
        let report = solve::solvers::solve(&problem).unwrap_or_else(|e| panic!("{name}: {e:#}"));
        let doc = serde_json::to_string(&json::to_json(&report)).unwrap();
        let back: serde_json::Value = serde_json::from_str(&doc)
            .unwrap_or_else(|e| panic!("{name}: the JSON does not read back: {e}"));
        assert_eq!(back["schema"], "solve-report/1", "{name}");
        // Every `infix` anywhere in the document (items, tables, nested values).
        let mut stack = vec![&back];
        while let Some(v) = stack.pop() {
            match v {
                serde_json::Value::Object(m) => {
                    if let Some(serde_json::Value::String(infix)) = m.get("infix") {
                        json_infixes += 1;
                        if let Err(e) = grammar::parse(infix) {
                            failures.push(format!("{name}: JSON `{infix}`: {e}"));
                        }
                    }
                    stack.extend(m.values());
                }
                serde_json::Value::Array(a) => stack.extend(a),
                _ => {}
            }
        }
        for (item_path, item) in report.items() {
            let infixes: Vec<&str> = match &item.value {
                Value::Expr(x) => vec![&x.infix],
                Value::ExprVector(v) => v.iter().map(|x| x.infix.as_str()).collect(),
                Value::ExprMatrix(m) => m.iter().flatten().map(|x| x.infix.as_str()).collect(),
                _ => continue,
            };
            for infix in infixes {
                expressions += 1;
                match grammar::parse(infix) {
                    Err(e) => failures.push(format!("{name}: {item_path}: `{infix}`: {e}")),
                    // …and converts back into the exact symbolic core.
                    Ok(ast) => {
                        // Declared symbols may be angles (`cos(alpha)`) in [define] results.
                        let sy = Symbols {
                            angle_symbols: true,
                            ..Default::default()
                        };
                        if let Err(e) = to_ratfun(&ast, &sy) {
                            failures.push(format!(
                                "{name}: {item_path}: `{infix}` is not exact: {}",
                                e.message
                            ));
                        }
                    }
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert!(expressions > 1000, "only {expressions} expressions checked");
    assert!(
        json_infixes >= expressions,
        "{json_infixes} JSON infixes, {expressions} items"
    );
}
