//! The input pass of `cooperative`: `[team]` read once into a [`Team`], every range,
//! length, name and cross-field rule checked here with the file, key and span of the
//! message.

use crate::problem::read::positive_per_joint;
use crate::problem::team::{TeamRobot, TeamSection};
use crate::problem::{Env, Name, Num};
use toml::Spanned;

/// The longest robot name: it becomes part of plot file names.
pub const NAME_MAX: usize = 32;

/// A joint's world direction, `team.robots[].axes[k]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SignedAxis {
    PosX,
    NegX,
    PosY,
    NegY,
}

impl SignedAxis {
    /// The keywords and what they name (`x` and `+x` are the same direction).
    pub const ALL: &'static [(&'static str, SignedAxis)] = &[
        ("x", SignedAxis::PosX),
        ("+x", SignedAxis::PosX),
        ("-x", SignedAxis::NegX),
        ("y", SignedAxis::PosY),
        ("+y", SignedAxis::PosY),
        ("-y", SignedAxis::NegY),
    ];

    fn parse(text: &str) -> Option<Self> {
        Self::ALL.iter().find(|(k, _)| *k == text).map(|(_, a)| *a)
    }

    /// The world axis: 0 = x, 1 = y.
    pub fn axis(self) -> usize {
        match self {
            SignedAxis::PosX | SignedAxis::NegX => 0,
            SignedAxis::PosY | SignedAxis::NegY => 1,
        }
    }

    /// +1 or −1: the direction along the world axis.
    pub fn sign(self) -> f64 {
        match self {
            SignedAxis::PosX | SignedAxis::PosY => 1.0,
            SignedAxis::NegX | SignedAxis::NegY => -1.0,
        }
    }
}

/// One joint of the team.
#[derive(Debug, Clone)]
pub struct TeamJoint {
    /// `A1`, `B2`, ...
    pub name: String,
    pub robot: usize,
    /// World axis: 0 = x, 1 = y.
    pub axis: usize,
    /// +1 or −1: the joint's direction along the world axis.
    pub sign: f64,
    /// Mass the joint moves along its axis [kg].
    pub mass: f64,
    /// |τ| ≤ bound [N].
    pub bound: f64,
    /// w in H = Σ w τ².
    pub weight: f64,
}

/// The team as read from `[team]`: gravity, the payload's path and every joint.
pub struct Team {
    /// Gravity in the plane [m/s²].
    pub g: Vec<f64>,
    /// Payload mass [kg].
    pub mp: f64,
    /// ‖p_fin − p_in‖ [m] (> 0, finite) and the unit direction u of the path.
    pub length: f64,
    pub u: [f64; 2],
    /// Speed bound along the path [m/s].
    pub v_max: Option<f64>,
    pub joints: Vec<TeamJoint>,
    /// m_p + every link mass [kg].
    pub mass_total: f64,
    pub names: Vec<String>,
}

impl Team {
    /// The joints along world axis d.
    pub fn on(&self, d: usize) -> impl Iterator<Item = &TeamJoint> {
        self.joints.iter().filter(move |jt| jt.axis == d)
    }

    /// Indices of the joints along world axis d.
    pub fn indices(&self, d: usize) -> Vec<usize> {
        (0..self.joints.len())
            .filter(|&k| self.joints[k].axis == d)
            .collect()
    }
}

/// The input of the solver: `[team]` (the only section it reads).
pub fn read(env: &Env) -> anyhow::Result<Team> {
    let p = env.problem;
    p.reject_unused(&["team"])?;
    read_team(env, p.require(&p.doc.team, "team")?)
}

/// `[team]`: gravity, the payload and its straight path, and each robot's joints.
fn read_team(env: &Env, team: &TeamSection) -> anyhow::Result<Team> {
    let p = env.problem;
    let g = env.vec(&team.gravity, "team.gravity", Some(2))?;
    let mp = nonnegative_mass(env, &team.payload_mass, "team.payload_mass")?;
    let p0 = env.vec(&team.start, "team.start", Some(2))?;
    let p1 = env.vec(&team.goal, "team.goal", Some(2))?;
    let d = [p1[0] - p0[0], p1[1] - p0[1]];
    let length = d[0].hypot(d[1]);
    if length == 0.0 {
        return Err(p
            .error(
                "team.goal",
                team.goal.span(),
                "the goal equals the start: there is no motion to time",
                Some("give a goal different from the start".into()),
            )
            .into());
    }
    if !length.is_finite() {
        return Err(p
            .error(
                "team.goal",
                team.goal.span(),
                "the path length ‖goal − start‖ is beyond the range of f64 numbers",
                Some("give the start and goal in metres, at physical magnitudes".into()),
            )
            .into());
    }
    let v_max = match &team.speed_max {
        Some(v) => Some(positive(env, v, "team.speed_max", "a speed bound")?),
        None => None,
    };
    let robots = team.robots.get_ref();
    if robots.is_empty() {
        return Err(p
            .error(
                "team.robots",
                team.robots.span(),
                "the team has no robots",
                Some("list one inline table per robot, e.g. { name = \"A\", axes = [\"x\", \"y\"], masses = [5, 3], force_max = 100 }".into()),
            )
            .into());
    }
    let mut out = Team {
        g,
        mp,
        length,
        u: [d[0] / length, d[1] / length],
        v_max,
        joints: Vec::new(),
        mass_total: mp,
        names: Vec::new(),
    };
    for (j, r) in robots.iter().enumerate() {
        read_robot(env, j, r.get_ref(), &mut out)?;
    }
    Ok(out)
}

/// One robot of `team.robots`: its name, axes, masses, bounds and weight.
fn read_robot(env: &Env, j: usize, r: &TeamRobot, team: &mut Team) -> anyhow::Result<()> {
    let key = |k: &str| format!("team.robots[{j}].{k}");
    let name = robot_name(env, &r.name, &key("name"), &team.names)?;
    let [a1, a2] = robot_axes(env, &r.axes, &key("axes"))?;
    let m = env.vec(&r.masses, &key("masses"), Some(2))?;
    if let Some(k) = (0..2).find(|&k| m[k] < 0.0) {
        return Err(env
            .problem
            .error(
                &format!("{}[{k}]", key("masses")),
                r.masses.span(),
                format!("mass must be ≥ 0, got {}", m[k]),
                None,
            )
            .into());
    }
    let ub = positive_per_joint(env, &r.force_max, &key("force_max"), 2)?;
    let w = match &r.weight {
        Some(w) => positive(env, w, &key("weight"), "a weight")?,
        None => 1.0,
    };
    team.mass_total += m[0] + m[1];
    for (k, a) in [a1, a2].into_iter().enumerate() {
        team.joints.push(TeamJoint {
            name: format!("{name}{}", k + 1),
            robot: j,
            axis: a.axis(),
            sign: a.sign(),
            mass: if k == 0 { m[0] + m[1] } else { m[1] },
            bound: ub[k],
            weight: w,
        });
    }
    team.names.push(name);
    Ok(())
}

/// Whether `name` may name a robot: 1 to [`NAME_MAX`] ASCII letters, digits, `_`, `-`
/// and `.`, not starting with `.`. Such a name cannot leave the plot folder when it
/// becomes part of a file name (`<problem>_forces_<name>.svg`).
pub fn valid_robot_name(name: &str) -> bool {
    (1..=NAME_MAX).contains(&name.len())
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
}

/// A robot's name, checked by [`valid_robot_name`] and unique among `seen` (ignoring
/// case, as some file systems do).
fn robot_name(env: &Env, name: &Name, key: &str, seen: &[String]) -> anyhow::Result<String> {
    let p = env.problem;
    let text = name.get_ref();
    if !valid_robot_name(text) {
        return Err(p
            .error(
                key,
                name.span(),
                format!(
                    "{:?} is not a robot name: use 1 to {NAME_MAX} letters, digits, `_`, `-` \
                     or `.`, not starting with `.`",
                    truncated(text)
                ),
                Some("e.g. name = \"A\" (the name is part of the plot file names)".into()),
            )
            .into());
    }
    if let Some(other) = seen.iter().find(|s| s.eq_ignore_ascii_case(text)) {
        return Err(p
            .error(
                key,
                name.span(),
                format!(
                    "another robot is already named \"{other}\" (names are compared ignoring case)"
                ),
                Some(
                    "give every robot its own name: the names label the joints and the plot files"
                        .into(),
                ),
            )
            .into());
    }
    Ok(text.clone())
}

/// At most [`NAME_MAX`] characters of a refused name, for the message.
fn truncated(text: &str) -> String {
    let mut t: String = text.chars().take(NAME_MAX).collect();
    if t.len() < text.len() {
        t.push('…');
    }
    t
}

/// The two joints' world axes: one along x, one along y.
fn robot_axes(env: &Env, axes: &Spanned<Vec<Name>>, key: &str) -> anyhow::Result<[SignedAxis; 2]> {
    let p = env.problem;
    let list = axes.get_ref();
    if list.len() != 2 {
        return Err(p
            .error(
                key,
                axes.span(),
                format!("has {} entries: a Cartesian robot has 2 joints", list.len()),
                Some("write e.g. axes = [\"x\", \"y\"]".into()),
            )
            .into());
    }
    let mut out = [SignedAxis::PosX; 2];
    for (k, a) in list.iter().enumerate() {
        out[k] = SignedAxis::parse(a.get_ref()).ok_or_else(|| {
            p.error(
                &format!("{key}[{k}]"),
                a.span(),
                format!("unknown axis `{}`", a.get_ref()),
                Some("use \"x\", \"-x\", \"y\" or \"-y\" (world directions)".into()),
            )
        })?;
    }
    if out[0].axis() == out[1].axis() {
        return Err(p
            .error(
                key,
                axes.span(),
                "both joints move along the same world axis",
                Some("a Cartesian robot has one joint along x and one along y".into()),
            )
            .into());
    }
    Ok(out)
}

/// A mass [kg], ≥ 0.
fn nonnegative_mass(env: &Env, v: &Num, key: &str) -> anyhow::Result<f64> {
    let x = env.num(v, key)?;
    if x < 0.0 {
        return Err(env
            .problem
            .error(
                key,
                v.span.clone(),
                format!("mass must be ≥ 0, got {x}"),
                None,
            )
            .into());
    }
    Ok(x)
}

/// A value that must be > 0 (`what` names it in the message).
fn positive(env: &Env, v: &Num, key: &str, what: &str) -> anyhow::Result<f64> {
    let x = env.num(v, key)?;
    if x <= 0.0 {
        return Err(env
            .problem
            .error(
                key,
                v.span.clone(),
                format!("{what} must be > 0, got {x}"),
                None,
            )
            .into());
    }
    Ok(x)
}
