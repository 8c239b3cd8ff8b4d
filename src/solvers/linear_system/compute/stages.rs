//! The symbolic stages of the analysis, in the order of the report, each from the model
//! and the closed loop to a typed result: the rest state (unique equilibrium or the
//! open-loop rest states), definiteness and Lyapunov, det P(s) and Routh, transfer
//! functions. A failure is a [`LinearSystemError`].

use super::analysis::{self, Definiteness, Equilibrium, Lyapunov, Rest, RouthResult, Transfer};
use super::closed_loop::{close, ActuatorLaw, Loop, MechanicalSystem};
use crate::symbolic::expr::Expr;
use crate::symbolic::linalg::{linear_form_within, StageBudget};
use crate::symbolic::sign::{Assumptions, Inequality, Sign};
use crate::symbolic::{RatFun, SymbolicError};

/// What stops the analysis.
#[derive(Debug, Clone)]
pub enum LinearSystemError {
    /// An essential stage exceeded its budget.
    Stage(SymbolicError),
    /// det P(0) = 0 under laws: no unique equilibrium; `integral` when the loop has
    /// integrators (P(0) = [K̄ −B K_I; C 0], else K̄).
    SingularEquilibrium { integral: bool },
    /// A number of the loop at the instance leaves the floating-point range (the
    /// message names it).
    Instance(String),
}

impl From<SymbolicError> for LinearSystemError {
    fn from(e: SymbolicError) -> Self {
        LinearSystemError::Stage(e)
    }
}

/// The equilibrium the rest of the report uses.
pub enum RestState {
    /// det P(0) ≠ 0; `on_target` when every law's output equals its reference.
    Unique {
        eq: Equilibrium,
        on_target: bool,
        steady: Steady,
    },
    /// No law and det K̄ = 0: the model-only question.
    Open(Rest),
}

impl RestState {
    pub fn unique(&self) -> Option<&Equilibrium> {
        match self {
            RestState::Unique { eq, .. } => Some(eq),
            RestState::Open(_) => None,
        }
    }
}

/// The sign of det P(0) under the declared signs, and the laws at the equilibrium:
/// outputs ȳ, errors r − ȳ, forces ū.
pub struct Steady {
    pub det_sign: Sign,
    pub outputs: Vec<RatFun>,
    pub errors: Vec<RatFun>,
    pub forces: Vec<RatFun>,
}

/// The unique equilibrium of a loop (an error when det P(0) = 0 or a budget runs out).
pub fn unique_equilibrium(lp: &Loop) -> Result<Equilibrium, LinearSystemError> {
    if analysis::equilibrium_det(lp)?.is_zero() {
        return Err(LinearSystemError::SingularEquilibrium {
            integral: !lp.integrators.is_empty(),
        });
    }
    Ok(analysis::equilibrium(lp)?)
}

/// q̄ with the laws' outputs, errors and forces; without a law and with det K̄ = 0, the
/// continuum of equilibria or the steady drift.
pub fn rest_state(
    plant: &MechanicalSystem,
    laws: &[ActuatorLaw],
    lp: &Loop,
    asm: &Assumptions,
) -> Result<RestState, LinearSystemError> {
    if laws.is_empty() && analysis::equilibrium_det(lp)?.is_zero() {
        return Ok(RestState::Open(analysis::rest(lp)?));
    }
    let eq = unique_equilibrium(lp)?;
    let outputs: Vec<RatFun> = laws
        .iter()
        .map(|l| analysis::output(&plant.sensors[l.sensor].c, &eq.q))
        .collect();
    let errors: Vec<RatFun> = laws.iter().zip(&outputs).map(|(l, y)| &l.r - y).collect();
    let on_target = errors.iter().all(RatFun::is_zero);
    let forces = if laws.is_empty() {
        Vec::new()
    } else {
        analysis::forces(plant, laws, &eq)
    };
    let steady = Steady {
        det_sign: asm.sign(&eq.det),
        outputs,
        errors,
        forces,
    };
    Ok(RestState::Unique {
        eq,
        on_target,
        steady,
    })
}

/// One matrix's definiteness under the declared signs (undecided, with the reason, when
/// the budget runs out), and whether the matrix is symmetric.
pub struct MatrixDefiniteness {
    pub definiteness: Definiteness,
    pub skipped: Option<SymbolicError>,
    pub symmetric: bool,
}

/// The energy argument (loops without integrators): the definiteness of M̄, D̄, K̄ and the
/// Lyapunov function.
pub struct Energy {
    /// M̄, D̄, K̄.
    pub matrices: [MatrixDefiniteness; 3],
    pub lyapunov: Option<Lyapunov>,
    /// M̄, D̄, K̄ > 0 and V verified: global asymptotic stability.
    pub decides: bool,
    /// M̄, K̄ > 0, D̄ ≥ 0 and V verified: stable, LaSalle needs more.
    pub semi: bool,
}

/// The energy argument, `None` for a loop with integrators.
pub fn energy(
    plant: &MechanicalSystem,
    laws: &[ActuatorLaw],
    lp: &Loop,
    asm: &Assumptions,
) -> Option<Energy> {
    if !lp.integrators.is_empty() {
        return None;
    }
    let def = |a: &[Vec<Expr>]| {
        let (definiteness, skipped) = match analysis::definiteness(a, asm) {
            Ok(d) => (d, None),
            Err(e) => (Definiteness::Undecided, Some(e)),
        };
        MatrixDefiniteness {
            definiteness,
            skipped,
            symmetric: analysis::symmetric(a),
        }
    };
    let matrices = [def(&lp.m), def(&lp.d), def(&lp.k)];
    let [dm, dd, dk] = matrices.each_ref().map(|m| m.definiteness);
    let lyapunov = analysis::lyapunov(plant, laws, lp);
    let (mut decides, mut semi) = (false, false);
    if let Some(ly) = &lyapunov {
        let ok = ly.verified && ly.gradient_ok;
        let pd = dm == Definiteness::PositiveDefinite && dk == Definiteness::PositiveDefinite;
        decides = ok && pd && dd == Definiteness::PositiveDefinite;
        semi = ok && pd && dd == Definiteness::PositiveSemidefinite;
    }
    Some(Energy {
        matrices,
        lyapunov,
        decides,
        semi,
    })
}

/// det P(s) and, when asked, its Routh analysis (the reason when it was skipped).
pub struct Characteristic {
    pub polynomial: Expr,
    pub coeffs: Vec<Expr>,
    pub routh: Option<Result<RouthResult, SymbolicError>>,
}

/// det P(s), and its Routh analysis when `routh`.
pub fn characteristic(
    lp: &Loop,
    asm: &Assumptions,
    routh: bool,
) -> Result<Characteristic, LinearSystemError> {
    let (polynomial, coeffs) = analysis::characteristic(lp)?;
    let routh = routh.then(|| analysis::routh_analysis(&coeffs, asm));
    Ok(Characteristic {
        polynomial,
        coeffs,
        routh,
    })
}

/// The transfer functions of a single loop (or why they were skipped).
pub fn single_loop(
    plant: &MechanicalSystem,
    law: &ActuatorLaw,
    lp: &Loop,
) -> Result<Transfer, SymbolicError> {
    analysis::transfer(plant, law, lp)
}

/// P(s) = y(s)/u(s) of the free system from a force u on body `a` to each sensor.
pub fn open_transfer(plant: &MechanicalSystem, a: usize) -> Result<Vec<RatFun>, LinearSystemError> {
    let s = Expr::var(analysis::s_var());
    let open = close(plant, &[]).matrix(&s);
    let mut ea = vec![RatFun::from(Expr::zero()); plant.names.len()];
    ea[a] = RatFun::from(Expr::one());
    let mut out = Vec::new();
    for sn in &plant.sensors {
        let ys: Vec<Expr> =
            sn.c.iter()
                .zip(&sn.cv)
                .map(|(c, v)| c + &(v * &s))
                .collect();
        let mut budget = StageBudget::stage("transfer function P(s)");
        out.push(linear_form_within(&open, &ea, &ys, &mut budget)?);
    }
    Ok(out)
}

/// The constant feedforward that puts every output on its reference.
pub enum Feedforward {
    /// The symbolic solve exceeded its budget.
    Skipped(SymbolicError),
    /// No constant u_ffw does it (singular conditions).
    Singular,
    Found(Box<Corrected>),
}

/// The laws with u_ffw added, their loop, its recomputed equilibrium and energy.
pub struct Corrected {
    pub u: Vec<RatFun>,
    pub laws: Vec<ActuatorLaw>,
    pub lp: Loop,
    pub q_bar: Vec<RatFun>,
    /// ȳ = r at the new equilibrium.
    pub hit: bool,
    pub lyapunov: Option<Lyapunov>,
}

/// Whether every law's output equals its reference at q̄.
fn on_target(plant: &MechanicalSystem, laws: &[ActuatorLaw], q: &[RatFun]) -> bool {
    laws.iter()
        .all(|l| (&l.r - &analysis::output(&plant.sensors[l.sensor].c, q)).is_zero())
}

/// The feedforward and the corrected loop.
pub fn feedforward(
    plant: &MechanicalSystem,
    laws: &[ActuatorLaw],
    lp: &Loop,
) -> Result<Feedforward, LinearSystemError> {
    let u = match analysis::feedforward(plant, laws, lp) {
        Err(e) => return Ok(Feedforward::Skipped(e)),
        Ok(None) => return Ok(Feedforward::Singular),
        Ok(Some((_, u))) => u,
    };
    let corrected: Vec<ActuatorLaw> = laws
        .iter()
        .zip(&u)
        .map(|(l, ui)| ActuatorLaw {
            ff: &l.ff + ui,
            ..l.clone()
        })
        .collect();
    let lp2 = close(plant, &corrected);
    let eq2 = unique_equilibrium(&lp2)?;
    Ok(Feedforward::Found(Box::new(Corrected {
        hit: on_target(plant, &corrected, &eq2.q),
        lyapunov: analysis::lyapunov(plant, &corrected, &lp2),
        u,
        laws: corrected,
        lp: lp2,
        q_bar: eq2.q,
    })))
}

/// The integral alternative: the laws with `[analysis] integral_gains`.
pub struct Integral {
    pub laws: Vec<ActuatorLaw>,
    /// `None` when the integral loop has no unique equilibrium.
    pub found: Option<IntegralLoop>,
}

/// The integral loop, kept for the numeric instance.
pub struct IntegralLoop {
    pub lp: Loop,
    pub polynomial: Expr,
    pub coeffs: Vec<Expr>,
    pub q_bar: Vec<RatFun>,
    /// ȳ = r at q̄.
    pub hit: bool,
    /// Its Routh analysis (or why it was skipped).
    pub routh: Result<RouthResult, SymbolicError>,
    pub conditions: Vec<Inequality>,
    /// No zero row in its Routh table (the conditions are sufficient).
    pub sufficient: bool,
}

/// The laws with integral gains `gains`, their equilibrium, det P(s) and Routh analysis.
pub fn integral(
    plant: &MechanicalSystem,
    laws: &[ActuatorLaw],
    gains: &[Expr],
    asm: &Assumptions,
) -> Result<Integral, LinearSystemError> {
    let with_i: Vec<ActuatorLaw> = laws
        .iter()
        .zip(gains)
        .map(|(l, ki)| ActuatorLaw {
            ki: Some(ki.clone()),
            ..l.clone()
        })
        .collect();
    let lp3 = close(plant, &with_i);
    if analysis::equilibrium_det(&lp3)?.is_zero() {
        return Ok(Integral {
            laws: with_i,
            found: None,
        });
    }
    let eq3 = analysis::equilibrium(&lp3)?;
    let hit = on_target(plant, &with_i, &eq3.q);
    let (polynomial, coeffs) = analysis::characteristic(&lp3)?;
    let routh = analysis::routh_analysis(&coeffs, asm);
    let (conditions, sufficient) = match &routh {
        Ok(r) => (r.conditions.clone(), !r.zero_row()),
        Err(_) => (Vec::new(), true),
    };
    let found = IntegralLoop {
        lp: lp3,
        polynomial,
        coeffs,
        q_bar: eq3.q,
        hit,
        routh,
        conditions,
        sufficient,
    };
    Ok(Integral {
        laws: with_i,
        found: Some(found),
    })
}
