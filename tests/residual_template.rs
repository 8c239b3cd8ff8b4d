//! `solve new residual` prints a commented template that solves as printed (also through
//! standard input), and `solve keys residual` lists the report paths of that template,
//! among them the contact's verdict and the energy residual's law.

use std::time::Duration;

mod common;

fn run(args: &[&str], stdin: Option<&str>) -> (i32, String, String) {
    let mut c = common::solve();
    c.current_dir(env!("CARGO_MANIFEST_DIR"))
        .timeout(Duration::from_secs(120))
        .args(args);
    if let Some(s) = stdin {
        c.write_stdin(s);
    }
    let out = c.output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

#[test]
fn new_residual_prints_a_commented_template_that_solves() {
    let (code, template, err) = run(&["new", "residual"], None);
    assert_eq!(code, 0, "{err}");
    assert!(template.contains("solver = \"residual\""));
    let commented = template
        .lines()
        .filter(|l| l.trim_start().starts_with('#'))
        .count();
    assert!(commented >= 10, "{commented} comment lines");
    let (code, out, err) = run(&["-"], Some(&template));
    assert_eq!(code, 0, "{err}");
    // The contact at the middle of link 2 pushes down: both joints feel it, so the
    // momentum residual isolates it on link 2.
    assert!(out.contains("isolated correctly on link 2"), "{out}");
}

#[test]
fn keys_residual_lists_the_paths_of_the_template() {
    let (code, out, err) = run(&["keys", "residual"], None);
    assert_eq!(code, 0, "{err}");
    for path in [
        "hit.tau_ext",
        "hit.verdict",
        "residual.energy_law",
        "residual.p",
    ] {
        assert!(
            out.lines().any(|l| l.starts_with(path)),
            "{path} missing:\n{out}"
        );
    }
}
