//! Every problem file shown in README.md (a ```toml block with a `solver` key) is a
//! valid problem that solves: the documentation cannot drift from the program.

#[test]
fn readme_problem_examples_solve() {
    let readme = include_str!("../README.md");
    let mut count = 0;
    for (i, block) in readme.split("```toml\n").skip(1).enumerate() {
        let text = block.split("```").next().expect("a closed code block");
        if !text.lines().any(|l| l.trim_start().starts_with("solver =")) {
            continue;
        }
        let p = solve::problem::parse_str(&format!("README block {i}"), text)
            .unwrap_or_else(|e| panic!("README block {i} does not parse: {e}\n{text}"));
        solve::solvers::solve(&p)
            .unwrap_or_else(|e| panic!("README block {i} does not solve: {e:#}\n{text}"));
        count += 1;
    }
    assert!(count >= 7, "only {count} README examples found");
}
