//! `--plot DIR` and `--csv FILE`: SVG line plots and CSV tables of a report's
//! [`Series`]. Plain SVG written by hand (axes, ticks, polylines, legend): a few dozen
//! lines that need no plotting crate and give byte-stable files.

use super::{Line, Series};
use std::fmt::Write as _;

const W: f64 = 720.0;
const H: f64 = 420.0;
const LEFT: f64 = 70.0;
const RIGHT: f64 = 170.0;
const TOP: f64 = 40.0;
const BOTTOM: f64 = 50.0;
const COLORS: &[&str] = &[
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf",
];

/// "Nice" tick positions covering [lo, hi].
fn ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = (hi - lo).max(1e-12);
    if !span.is_finite() {
        return Vec::new();
    }
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let mut t = (lo / step).ceil() * step;
    let mut out = Vec::new();
    // At most a few dozen ticks, and none once the step no longer moves t (|t| ≫ span).
    while t <= hi + 1e-9 * span && out.len() < 50 {
        out.push(if t.abs() < 1e-12 * span { 0.0 } else { t });
        if t + step <= t {
            break;
        }
        t += step;
    }
    out
}

fn tick_label(v: f64) -> String {
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}

fn escape(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Renders one series as an SVG document.
pub fn svg(s: &Series) -> String {
    let f = Frame::of(s);
    let mut o = String::new();
    let _ = writeln!(
        o,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(o, r#"<rect width="{W}" height="{H}" fill="white"/>"#);
    let _ = writeln!(
        o,
        r#"<text x="{}" y="22" text-anchor="middle" font-size="15">{}</text>"#,
        (LEFT + W - RIGHT) / 2.0,
        escape(&s.title)
    );
    grid(&mut o, &f);
    axes(&mut o, s);
    for b in &s.bounds {
        let y = f.py(*b);
        let _ = writeln!(
            o,
            r#"<line x1="{LEFT}" y1="{y:.2}" x2="{}" y2="{y:.2}" stroke="black" stroke-dasharray="6 4"/>"#,
            W - RIGHT
        );
    }
    for (k, l) in s.lines.iter().enumerate() {
        polyline(&mut o, &f, &s.x, l, k);
    }
    o.push_str("</svg>\n");
    o
}

/// The data ranges of a plot (y padded by 10 %) and the map from data to pixels.
struct Frame {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

/// Half of b − a, so that a range wider than f64::MAX (data near ±1e308) does not overflow.
fn half(a: f64, b: f64) -> f64 {
    (b / 2.0 - a / 2.0).max(1e-300)
}

impl Frame {
    fn of(s: &Series) -> Frame {
        let finite = |v: &f64| v.is_finite();
        let xs: Vec<f64> = s.x.iter().copied().filter(finite).collect();
        let mut ys: Vec<f64> = s
            .lines
            .iter()
            .flat_map(|l| l.y.iter().copied())
            .filter(finite)
            .collect();
        ys.extend(&s.bounds);
        let (x0, x1) = bounds(&xs);
        let (y0, y1) = bounds(&ys);
        let pad = 0.1 * half(y0, y1).max(1e-9);
        Frame {
            x0,
            x1,
            y0: (y0 - pad).max(-f64::MAX),
            y1: (y1 + pad).min(f64::MAX),
        }
    }

    fn px(&self, x: f64) -> f64 {
        LEFT + (x / 2.0 - self.x0 / 2.0) / half(self.x0, self.x1) * (W - LEFT - RIGHT)
    }

    fn py(&self, y: f64) -> f64 {
        H - BOTTOM - (y / 2.0 - self.y0 / 2.0) / half(self.y0, self.y1) * (H - TOP - BOTTOM)
    }
}

/// The tick lines and labels of both axes.
fn grid(o: &mut String, f: &Frame) {
    for t in ticks(f.x0, f.x1) {
        let x = f.px(t);
        let _ = writeln!(
            o,
            r##"<line x1="{x:.2}" y1="{}" x2="{x:.2}" y2="{}" stroke="#ddd"/><text x="{x:.2}" y="{}" text-anchor="middle">{}</text>"##,
            TOP,
            H - BOTTOM,
            H - BOTTOM + 16.0,
            tick_label(t)
        );
    }
    for t in ticks(f.y0, f.y1) {
        let y = f.py(t);
        let _ = writeln!(
            o,
            r##"<line x1="{LEFT}" y1="{y:.2}" x2="{}" y2="{y:.2}" stroke="#ddd"/><text x="{}" y="{:.2}" text-anchor="end">{}</text>"##,
            W - RIGHT,
            LEFT - 6.0,
            y + 4.0,
            tick_label(t)
        );
    }
}

/// The plot's box and the two axis labels.
fn axes(o: &mut String, s: &Series) {
    let _ = writeln!(
        o,
        r#"<rect x="{LEFT}" y="{TOP}" width="{}" height="{}" fill="none" stroke="black"/>"#,
        W - LEFT - RIGHT,
        H - TOP - BOTTOM
    );
    let _ = writeln!(
        o,
        r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
        (LEFT + W - RIGHT) / 2.0,
        H - 12.0,
        escape(&s.x_label)
    );
    let _ = writeln!(
        o,
        r#"<text x="16" y="{}" text-anchor="middle" transform="rotate(-90 16 {})">{}</text>"#,
        (TOP + H - BOTTOM) / 2.0,
        (TOP + H - BOTTOM) / 2.0,
        escape(&s.y_label)
    );
}

/// Line `k` of the plot (its finite points) and its legend entry.
fn polyline(o: &mut String, f: &Frame, xs: &[f64], l: &Line, k: usize) {
    let c = COLORS[k % COLORS.len()];
    let pts: Vec<String> = xs
        .iter()
        .zip(&l.y)
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .map(|(x, y)| format!("{:.2},{:.2}", f.px(*x), f.py(*y)))
        .collect();
    let _ = writeln!(
        o,
        r#"<polyline fill="none" stroke="{c}" stroke-width="1.8" points="{}"/>"#,
        pts.join(" ")
    );
    let ly = TOP + 14.0 + 18.0 * k as f64;
    let _ = writeln!(
        o,
        r#"<line x1="{}" y1="{ly}" x2="{}" y2="{ly}" stroke="{c}" stroke-width="2"/><text x="{}" y="{}">{}</text>"#,
        W - RIGHT + 10.0,
        W - RIGHT + 30.0,
        W - RIGHT + 36.0,
        ly + 4.0,
        escape(&l.label)
    );
}

fn bounds(v: &[f64]) -> (f64, f64) {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !lo.is_finite() || !hi.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-12 * (1.0 + hi.abs()) {
        (lo - 0.5, hi + 0.5)
    } else {
        (lo, hi)
    }
}

/// The series grouped by abscissa, in order of first appearance: series whose `x` are
/// equal share a group (and so a CSV table).
pub fn by_abscissa(series: &[Series]) -> Vec<Vec<&Series>> {
    let mut groups: Vec<Vec<&Series>> = Vec::new();
    for s in series {
        match groups.iter_mut().find(|g| g[0].x == s.x) {
            Some(g) => g.push(s),
            None => groups.push(vec![s]),
        }
    }
    groups
}

/// A CSV field, quoted when it holds a comma, a quote or a line break (RFC 4180).
fn csv_field(h: &str) -> String {
    if h.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", h.replace('"', "\"\""))
    } else {
        h.to_string()
    }
}

/// One CSV table of series that share an abscissa: `x, <id>.<label>, ...`, one row per
/// sample, full-precision numbers.
pub fn csv(group: &[&Series]) -> String {
    let Some(first) = group.first() else {
        return String::new();
    };
    let mut header = vec![csv_field(&first.x_label)];
    for s in group {
        for l in &s.lines {
            header.push(csv_field(&format!("{}.{}", s.id, l.label)));
        }
    }
    let mut out = header.join(",");
    out.push('\n');
    for (i, x) in first.x.iter().enumerate() {
        let mut row = vec![format!("{x:?}")];
        for s in group {
            for l in &s.lines {
                row.push(l.y.get(i).map_or(String::new(), |v| format!("{v:?}")));
            }
        }
        out.push_str(&row.join(","));
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::Line;

    fn series() -> Series {
        Series {
            id: "tau".into(),
            title: "torque".into(),
            x_label: "t [s]".into(),
            y_label: "τ [N·m]".into(),
            x: vec![0.0, 0.5, 1.0],
            lines: vec![Line {
                label: "u".into(),
                y: vec![1.0, -2.0, 3.0],
            }],
            bounds: vec![4.0, -4.0],
        }
    }

    #[test]
    fn svg_has_a_polyline_per_line_and_dashed_bounds() {
        let s = svg(&series());
        assert!(s.starts_with("<svg"));
        assert_eq!(s.matches("<polyline").count(), 1);
        assert_eq!(s.matches("stroke-dasharray").count(), 2);
        assert!(s.trim_end().ends_with("</svg>"));
    }

    #[test]
    fn csv_has_a_header_and_a_row_per_sample() {
        let c = csv(&[&series()]);
        let lines: Vec<&str> = c.lines().collect();
        assert_eq!(lines[0], "t [s],tau.u");
        assert_eq!(lines[2], "0.5,-2.0");
        assert_eq!(lines.len(), 4);
    }

    #[test]
    fn series_on_other_abscissas_get_their_own_group() {
        let a = series();
        let mut b = series();
        b.id = "tau_T".into();
        b.x = vec![0.0, 1.0, 2.0];
        let mut c = series();
        c.id = "q".into();
        let all = [a, b, c];
        let groups = by_abscissa(&all);
        let ids: Vec<Vec<&str>> = groups
            .iter()
            .map(|g| g.iter().map(|s| s.id.as_str()).collect())
            .collect();
        assert_eq!(ids, vec![vec!["tau", "q"], vec!["tau_T"]]);
        assert_eq!(csv(&groups[0]).lines().next(), Some("t [s],tau.u,q.u"));
        let mut d = series();
        d.lines[0].label = "a,\"b\"".into();
        assert_eq!(csv(&[&d]).lines().next(), Some("t [s],\"tau.a,\"\"b\"\"\""));
    }

    #[test]
    fn ticks_are_round() {
        let labels: Vec<String> = ticks(0.0, 1.0).into_iter().map(tick_label).collect();
        assert_eq!(labels, vec!["0", "0.2", "0.4", "0.6", "0.8", "1"]);
    }
}
