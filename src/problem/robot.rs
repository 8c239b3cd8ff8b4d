//! `[robot]`: a planar chain or a DH table, validated and compiled into a
//! [`RobotModel`](crate::model::RobotModel); [`exact`] reads the same section into the
//! exact chain of [`crate::model::exact`].

pub mod exact;

use super::sign::Signs;
use super::value::{MatOrDiag, Name, Num, NumOrVec, NumVec};
use super::{Bound, Env};
use crate::error::InputError;
use crate::model::build::{self, DhConvention, DhLink, PlanarLink};
use crate::model::{Body, JointKind, RobotModel};
use nalgebra::{Matrix3, SymmetricEigen, Vector2, Vector3};
use serde::Deserialize;
use toml::Spanned;

/// `[robot]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSection {
    /// `planar` or `dh`.
    #[serde(rename = "type")]
    pub kind: Name,
    /// Gravitational acceleration in the base frame [m/s²]: 2 entries (planar), 3 (dh).
    pub gravity: NumVec,
    /// DH convention: `standard` (default) or `modified`.
    pub convention: Option<Name>,
    /// End-effector point in the last DH frame [m] (default: its origin).
    pub tool: Option<NumVec>,
    pub links: Spanned<Vec<Spanned<LinkSpec>>>,
}

/// One link. Planar keys: `length`, `angle`; DH keys: `a`, `alpha`, `d`, `theta`.
/// Both: `joint`, `mass`, `com`, `inertia`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkSpec {
    /// `R` (revolute) or `P` (prismatic).
    pub joint: Name,
    pub length: Option<Num>,
    pub angle: Option<Num>,
    pub a: Option<Num>,
    pub alpha: Option<Num>,
    pub d: Option<Num>,
    pub theta: Option<Num>,
    /// Mass [kg]; 0 when omitted.
    pub mass: Option<Num>,
    /// Centre of mass: planar: distance along the link or a 2-vector in the link frame;
    /// DH: a 3-vector in frame i [m].
    pub com: Option<NumOrVec>,
    /// Barycentric inertia: planar: the scalar I_zz; DH: 3×3, its diagonal, or a scalar
    /// times I [kg·m²].
    pub inertia: Option<MatOrDiag>,
    /// A body rigidly attached to the link (a load, a motor), lumped exactly.
    pub payload: Option<PayloadSpec>,
}

/// `payload = { mass, at, inertia }` on a link.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PayloadSpec {
    /// Mass [kg].
    pub mass: Num,
    /// Its centre of mass in the link frame, like the link's `com` [m].
    pub at: NumOrVec,
    /// Its barycentric inertia, like the link's `inertia` [kg·m²]; a point mass when
    /// omitted.
    pub inertia: Option<MatOrDiag>,
}

/// Compiles the section into a model, checking every value.
pub fn build(env: &Env, r: &RobotSection) -> Result<RobotModel, InputError> {
    let p = env.problem;
    let links = r.links.get_ref();
    if links.is_empty() {
        return Err(p.error(
            "robot.links",
            r.links.span(),
            "the robot has no links",
            Some("list one inline table per link, e.g. { joint = \"R\", length = 1 }".into()),
        ));
    }
    let kinds = links
        .iter()
        .enumerate()
        .map(|(i, l)| joint_kind(env, &l.get_ref().joint, i))
        .collect::<Result<Vec<_>, _>>()?;
    match r.kind.get_ref().as_str() {
        "planar" => build_planar(env, r, &kinds),
        "dh" => build_dh(env, r, &kinds),
        other => Err(p.error(
            "robot.type",
            r.kind.span(),
            format!("unknown robot type `{other}`"),
            Some("use \"planar\" (a chain in the x–y plane) or \"dh\" (a DH table)".into()),
        )),
    }
}

/// A planar chain: gravity in the plane, no DH convention and no tool.
fn build_planar(
    env: &Env,
    r: &RobotSection,
    kinds: &[JointKind],
) -> Result<RobotModel, InputError> {
    let p = env.problem;
    let g = env.vec(&r.gravity, "robot.gravity", Some(2))?;
    if let Some(c) = &r.convention {
        return Err(p.error(
            "robot.convention",
            c.span(),
            "a planar chain has no DH convention",
            Some("remove `convention`, or use type = \"dh\"".into()),
        ));
    }
    if let Some(t) = &r.tool {
        return Err(p.error(
            "robot.tool",
            t.span(),
            "a planar chain ends at the tip of its last link",
            Some("set the last link's `length` instead".into()),
        ));
    }
    let mut out = Vec::new();
    for (i, (l, kind)) in r.links.get_ref().iter().zip(kinds).enumerate() {
        out.push(planar_link(env, l, *kind, i)?);
    }
    Ok(build::planar(&out, Vector2::new(g[0], g[1])))
}

/// A DH table: gravity in space, the convention (standard by default) and a tool offset.
fn build_dh(env: &Env, r: &RobotSection, kinds: &[JointKind]) -> Result<RobotModel, InputError> {
    let p = env.problem;
    let g = env.vec(&r.gravity, "robot.gravity", Some(3))?;
    let convention = match r.convention.as_ref().map(|c| c.get_ref().as_str()) {
        None | Some("standard") => DhConvention::Standard,
        Some("modified") => DhConvention::Modified,
        Some(other) => {
            let c = r.convention.as_ref().expect("matched Some");
            return Err(p.error(
                "robot.convention",
                c.span(),
                format!("unknown DH convention `{other}`"),
                Some("use \"standard\" or \"modified\"".into()),
            ));
        }
    };
    let tool = match &r.tool {
        Some(t) => env.vec(t, "robot.tool", Some(3))?,
        None => vec![0.0; 3],
    };
    let mut out = Vec::new();
    for (i, (l, kind)) in r.links.get_ref().iter().zip(kinds).enumerate() {
        out.push(dh_link(env, l, *kind, i)?);
    }
    Ok(build::dh(
        &out,
        convention,
        Vector3::new(g[0], g[1], g[2]),
        Vector3::new(tool[0], tool[1], tool[2]),
    ))
}

fn joint_kind(env: &Env, j: &Name, i: usize) -> Result<JointKind, InputError> {
    match j.get_ref().as_str() {
        "R" | "r" | "revolute" => Ok(JointKind::Revolute),
        "P" | "p" | "prismatic" => Ok(JointKind::Prismatic),
        other => Err(env.problem.error(
            &format!("robot.links[{i}].joint"),
            j.span(),
            format!("unknown joint type `{other}`"),
            Some("use \"R\" (revolute) or \"P\" (prismatic)".into()),
        )),
    }
}

fn opt(env: &Env, n: &Option<Num>, key: impl Fn() -> String) -> Result<f64, InputError> {
    n.as_ref().map_or(Ok(0.0), |n| env.num_at(n, key))
}

/// An optional value that must be ≥ 0 (0 when omitted), checked symbolically when it
/// uses free symbols ([`Env::bounded`]).
fn non_negative(
    env: &Env,
    n: &Option<Num>,
    key: impl Fn() -> String,
    what: &str,
) -> Result<f64, InputError> {
    n.as_ref().map_or(Ok(0.0), |n| {
        env.bounded_at(n, key, what, Bound::NonNegative)
    })
}

fn misplaced(
    env: &Env,
    n: &Option<Num>,
    key: impl Fn() -> String,
    robot: &str,
    use_: &str,
) -> Result<(), InputError> {
    let Some(n) = n else {
        return Ok(());
    };
    let key = &key();
    Err(env.problem.error(
        key,
        n.span.clone(),
        format!(
            "a {robot} link has no `{}`",
            key.rsplit('.').next().unwrap_or(key)
        ),
        Some(use_.into()),
    ))
}

fn planar_link(
    env: &Env,
    l: &Spanned<LinkSpec>,
    kind: JointKind,
    i: usize,
) -> Result<PlanarLink, InputError> {
    let k = |name: &str| format!("robot.links[{i}].{name}");
    let s = l.get_ref();
    let dh_hint = "planar links take `length` and `angle`; use type = \"dh\" for a DH table";
    misplaced(env, &s.a, || k("a"), "planar", dh_hint)?;
    misplaced(env, &s.alpha, || k("alpha"), "planar", dh_hint)?;
    misplaced(env, &s.d, || k("d"), "planar", dh_hint)?;
    misplaced(env, &s.theta, || k("theta"), "planar", dh_hint)?;
    let length = non_negative(env, &s.length, || k("length"), "length")?;
    let mass = non_negative(env, &s.mass, || k("mass"), "mass")?;
    let com = match &s.com {
        None => Vector2::zeros(),
        Some(NumOrVec::One(n)) => Vector2::new(env.num_at(n, || k("com"))?, 0.0),
        Some(NumOrVec::Many(v, span)) => {
            if v.len() != 2 {
                return Err(env.problem.error(
                    &k("com"),
                    span.clone(),
                    format!("has {} entries, expected 2", v.len()),
                    Some("give the distance along the link, or [along, across]".into()),
                ));
            }
            Vector2::new(
                env.num_at(&v[0], || k("com[0]"))?,
                env.num_at(&v[1], || k("com[1]"))?,
            )
        }
    };
    let inertia = match &s.inertia {
        None => 0.0,
        Some(MatOrDiag::Scalar(n)) => env
            .bounded_at(n, || k("inertia"), "inertia", Bound::NonNegative)
            .map_err(|mut e| {
                e.hint = Some("give the barycentric moment of inertia about z (≥ 0)".into());
                e
            })?,
        Some(m) => {
            return Err(env.problem.error(
                &k("inertia"),
                m.span(),
                "a planar link takes one inertia value (about the z axis)",
                Some("write e.g. inertia = \"m*l^2/12\"".into()),
            ))
        }
    };
    let (mass, com, inertia) = planar_payload(env, s.payload.as_ref(), i, (mass, com, inertia))?;
    Ok(PlanarLink {
        kind,
        length,
        angle: opt(env, &s.angle, || k("angle"))?,
        mass,
        com,
        inertia,
    })
}

fn dh_link(
    env: &Env,
    l: &Spanned<LinkSpec>,
    kind: JointKind,
    i: usize,
) -> Result<DhLink, InputError> {
    let k = |name: &str| format!("robot.links[{i}].{name}");
    let s = l.get_ref();
    let hint = "DH links take `a`, `alpha`, `d`, `theta`; use type = \"planar\" for a planar chain";
    misplaced(env, &s.length, || k("length"), "DH", hint)?;
    misplaced(env, &s.angle, || k("angle"), "DH", hint)?;
    let mass = non_negative(env, &s.mass, || k("mass"), "mass")?;
    let com = match &s.com {
        None => Vector3::zeros(),
        Some(NumOrVec::Many(v, _)) if v.len() == 3 => Vector3::new(
            env.num_at(&v[0], || k("com[0]"))?,
            env.num_at(&v[1], || k("com[1]"))?,
            env.num_at(&v[2], || k("com[2]"))?,
        ),
        Some(c) => {
            return Err(env.problem.error(
                &k("com"),
                c.span(),
                "a DH link's centre of mass is a 3-vector in frame i",
                Some("write e.g. com = [-0.25, 0, 0]".into()),
            ))
        }
    };
    let inertia = match &s.inertia {
        None => Matrix3::zeros(),
        Some(m) => dh_inertia(env, m, &k("inertia"))?,
    };
    let (mass, com, inertia) = dh_payload(env, s.payload.as_ref(), i, (mass, com, inertia))?;
    Ok(DhLink {
        kind,
        a: opt(env, &s.a, || k("a"))?,
        alpha: opt(env, &s.alpha, || k("alpha"))?,
        d: opt(env, &s.d, || k("d"))?,
        theta: opt(env, &s.theta, || k("theta"))?,
        mass,
        com,
        inertia,
    })
}

/// A DH link's barycentric inertia: symmetric (a difference at any point, probe or not,
/// shows that two entries differ) and positive semi-definite, decided by
/// [`inertia_definite`].
fn dh_inertia(env: &Env, m: &MatOrDiag, key: &str) -> Result<Matrix3<f64>, InputError> {
    let rows = env.square(m, key, 3)?;
    let i3 = Matrix3::from_fn(|r, c| rows[r][c]);
    let asym = (i3 - i3.transpose()).abs().max();
    let scale = i3.abs().max().max(1e-300);
    if asym > 1e-9 * scale {
        return Err(env.problem.error(
            key,
            m.span(),
            "the inertia matrix is not symmetric",
            Some("give I_xy = I_yx, I_xz = I_zx, I_yz = I_zy".into()),
        ));
    }
    if !inertia_definite(env, m, key)? {
        return Ok(i3);
    }
    let min = SymmetricEigen::new(i3).eigenvalues.min();
    if min < -1e-12 * scale {
        return Err(env.problem.error(
            key,
            m.span(),
            format!("the inertia matrix is not positive semi-definite (eigenvalue {min:.6})"),
            Some("check the signs of the products of inertia".into()),
        ));
    }
    Ok(i3)
}

/// Whether the numeric eigenvalue test applies to a DH inertia. Numbers only: yes. With
/// free symbols, the signs decide what they can: a diagonal entry negative for every
/// admissible value is refused (a semi-definite matrix has a non-negative diagonal); a
/// diagonal matrix whose entries are ≥ 0 for all of them passes; anything else is tested
/// at the probe numbers only in a numeric run.
fn inertia_definite(env: &Env, m: &MatOrDiag, key: &str) -> Result<bool, InputError> {
    let entries: Vec<(usize, usize, &Num)> = match m {
        MatOrDiag::Scalar(x) => (0..3).map(|i| (i, i, x)).collect(),
        MatOrDiag::Diagonal(d, _) => d.iter().enumerate().map(|(i, x)| (i, i, x)).collect(),
        MatOrDiag::Full(rows, _) => rows
            .iter()
            .enumerate()
            .flat_map(|(i, r)| r.iter().enumerate().map(move |(j, x)| (i, j, x)))
            .collect(),
    };
    if !entries.iter().any(|(_, _, x)| env.uses_probes(x)) {
        return Ok(true);
    }
    let mut diagonal_proven = true;
    for (i, j, x) in &entries {
        let signs = env.signs(x);
        if i != j {
            diagonal_proven &= signs == Signs::ZERO;
        } else if signs.negative() {
            return Err(env.problem.error(
                key,
                x.span.clone(),
                format!(
                    "the inertia matrix is not positive semi-definite: its diagonal entry \
                     [{i}][{j}] `{}` is negative for every value of its symbols",
                    x.echo()
                ),
                Some("correct the entry, or declare the signs of its symbols".into()),
            ));
        } else {
            diagonal_proven &= signs.non_negative();
        }
    }
    Ok(!diagonal_proven && env.is_numeric())
}

/// A link's mass, COM and barycentric inertia with its planar payload lumped in.
fn planar_payload(
    env: &Env,
    p: Option<&PayloadSpec>,
    i: usize,
    (mass, com, inertia): (f64, Vector2<f64>, f64),
) -> Result<(f64, Vector2<f64>, f64), InputError> {
    let Some(p) = p else {
        return Ok((mass, com, inertia));
    };
    let k = |name: &str| format!("robot.links[{i}].payload.{name}");
    let pm = non_negative(env, &Some(p.mass.clone()), || k("mass"), "mass")?;
    let at = match &p.at {
        NumOrVec::One(n) => Vector2::new(env.num_at(n, || k("at"))?, 0.0),
        NumOrVec::Many(v, _) if v.len() == 2 => Vector2::new(
            env.num_at(&v[0], || k("at[0]"))?,
            env.num_at(&v[1], || k("at[1]"))?,
        ),
        NumOrVec::Many(v, span) => {
            return Err(env.problem.error(
                &k("at"),
                span.clone(),
                format!("has {} entries, expected 2", v.len()),
                Some("give the distance along the link, or [along, across]".into()),
            ))
        }
    };
    let pi = match &p.inertia {
        None => 0.0,
        Some(MatOrDiag::Scalar(n)) => {
            non_negative(env, &Some(n.clone()), || k("inertia"), "inertia")?
        }
        Some(m) => {
            return Err(env.problem.error(
                &k("inertia"),
                m.span(),
                "a planar payload takes one inertia value (about the z axis)",
                Some("write e.g. inertia = \"mp*r^2/2\", or omit it for a point mass".into()),
            ))
        }
    };
    let planar = |m: f64, c: Vector2<f64>, izz: f64| Body {
        mass: m,
        com: Vector3::new(c.x, c.y, 0.0),
        inertia: Matrix3::from_diagonal(&Vector3::new(0.0, 0.0, izz)),
    };
    let b = build::lump(&planar(mass, com, inertia), &planar(pm, at, pi));
    Ok((b.mass, Vector2::new(b.com.x, b.com.y), b.inertia[(2, 2)]))
}

/// A DH link's mass, COM and barycentric inertia with its payload lumped in.
fn dh_payload(
    env: &Env,
    p: Option<&PayloadSpec>,
    i: usize,
    (mass, com, inertia): (f64, Vector3<f64>, Matrix3<f64>),
) -> Result<(f64, Vector3<f64>, Matrix3<f64>), InputError> {
    let Some(p) = p else {
        return Ok((mass, com, inertia));
    };
    let k = |name: &str| format!("robot.links[{i}].payload.{name}");
    let pm = non_negative(env, &Some(p.mass.clone()), || k("mass"), "mass")?;
    let at = match &p.at {
        NumOrVec::Many(v, _) if v.len() == 3 => Vector3::new(
            env.num_at(&v[0], || k("at[0]"))?,
            env.num_at(&v[1], || k("at[1]"))?,
            env.num_at(&v[2], || k("at[2]"))?,
        ),
        other => {
            return Err(env.problem.error(
                &k("at"),
                other.span(),
                "a DH payload's centre of mass is a 3-vector in frame i",
                Some("write e.g. at = [0.1, 0, 0]".into()),
            ))
        }
    };
    let pi = match &p.inertia {
        None => Matrix3::zeros(),
        Some(m) => {
            let rows = env.square(m, &k("inertia"), 3)?;
            let pi = Matrix3::from_fn(|r, c| rows[r][c]);
            let scale = pi.abs().max().max(1e-300);
            let symmetric = (pi - pi.transpose()).abs().max() <= 1e-9 * scale;
            if !symmetric || SymmetricEigen::new(pi).eigenvalues.min() < -1e-12 * scale {
                return Err(env.problem.error(
                    &k("inertia"),
                    m.span(),
                    "the payload's inertia matrix is not symmetric positive semi-definite",
                    Some("check the products of inertia (I_xy = I_yx, ...) and their signs".into()),
                ));
            }
            pi
        }
    };
    let link = Body { mass, com, inertia };
    let payload = Body {
        mass: pm,
        com: at,
        inertia: pi,
    };
    let b = build::lump(&link, &payload);
    Ok((b.mass, b.com, b.inertia))
}
