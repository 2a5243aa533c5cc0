//! The quasi-static deformation of one potential map (`cardiomech mech`): the
//! configured material and activation law, without electrics.

use crate::constitutive::{StrainEnergy, Vec2};
use crate::error::Result;
use crate::grid::{check_finite, Grid};
use crate::kinematics::ActivationLaw;
use crate::mechanics::{FibreField, JacobianStats, NewtonReport, QuasiStatic};
use crate::transfer::Transfer;

use super::models::{with_mechanics, MechanicsVisitor};
use super::Config;

/// The solved deformation of a potential map ([`solve_potential`]).
#[derive(Clone, Debug)]
pub struct MechanicsSolution {
    /// The mechanics grid (every `[mechanics] spacing` electrical nodes).
    pub grid: Grid,
    /// The displacement at its nodes, interleaved `[u_X, u_Y]` (length units).
    pub displacement: Vec<f64>,
    /// The Newton solve.
    pub report: NewtonReport,
    /// `J = det F` over the mechanics grid.
    pub stats: JacobianStats,
}

/// Solves the quasi-static active-strain problem of `config` for the potential map
/// `v` on the electrical grid `electrical`: `v` is restricted to the mechanics grid by
/// the full weighting of a coupled run, `gamma = law(v)` with the `[activation]` law
/// (and its `beta`), then the `[material]` tissue with fibres `[coupling] fibre` is
/// solved from rest with the `[mechanics]` Newton options.
///
/// # Errors
/// [`crate::Error::ShapeMismatch`] or [`crate::Error::NonFinite`] for a `v` that does
/// not fit `electrical` or holds a NaN or infinity; a spacing that does not divide the
/// grid; the mechanics' errors (no convergence, inverted elements).
pub fn solve_potential(config: &Config, electrical: &Grid, v: &[f64]) -> Result<MechanicsSolution> {
    electrical.check_len("potential map", v)?;
    check_finite("potential map", v)?;
    let spacing = config.mechanics.spacing;
    let grid = config.mechanics.mechanics_grid(electrical)?;
    let mut v_coarse = grid.zeros();
    Transfer::with_defaults(*electrical, spacing)?.restrict(v, &mut v_coarse)?;
    with_mechanics(
        config,
        Solve {
            config,
            grid,
            v_coarse,
        },
    )
}

/// Solves the mechanics of the restricted potential with the configured material and
/// activation law.
struct Solve<'a> {
    config: &'a Config,
    grid: Grid,
    v_coarse: Vec<f64>,
}

impl MechanicsVisitor for Solve<'_> {
    type Output = MechanicsSolution;

    fn visit<E, A>(self, energy: E, law: A) -> Result<MechanicsSolution>
    where
        E: StrainEnergy + Clone,
        A: ActivationLaw + Clone,
    {
        let mut gamma = vec![0.0; self.v_coarse.len()];
        law.gamma_field(&self.v_coarse, &mut gamma);
        let [fx, fy] = self.config.coupling.fibre;
        let fibres = FibreField::uniform(Vec2::new(fx, fy))?;
        let options = self.config.mechanics.newton_options();
        let mut mech = QuasiStatic::try_new(self.grid, energy, fibres, options)?;
        mech.set_activation(&gamma)?;
        let report = mech.solve()?.clone();
        Ok(MechanicsSolution {
            grid: self.grid,
            displacement: mech.displacement().to_vec(),
            stats: mech.jacobian_stats(),
            report,
        })
    }
}
