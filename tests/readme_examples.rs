//! Every problem file shown in README.md and docs/problem-files.md (a ```toml block with a
//! `solver` key) is a valid problem that solves: the documentation cannot drift from the
//! program.

#[test]
fn readme_problem_examples_solve() {
    let mut count = 0;
    for (page, text) in [
        ("README", include_str!("../README.md")),
        (
            "docs/problem-files.md",
            include_str!("../docs/problem-files.md"),
        ),
    ] {
        for (i, block) in text.split("```toml\n").skip(1).enumerate() {
            let text = block.split("```").next().expect("a closed code block");
            if !text.lines().any(|l| l.trim_start().starts_with("solver =")) {
                continue;
            }
            let name = format!("{page} block {i}");
            let p = solve::problem::parse_str(&name, text)
                .unwrap_or_else(|e| panic!("{name} does not parse: {e}\n{text}"));
            solve::solvers::solve(&p)
                .unwrap_or_else(|e| panic!("{name} does not solve: {e:#}\n{text}"));
            count += 1;
        }
    }
    assert!(count >= 8, "only {count} examples found");
}
