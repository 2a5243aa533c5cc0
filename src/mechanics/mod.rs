//! Quasi-static mechanics of the periodic tissue: assembly and Newton solver.
//!
//! Solves `Div P + b = 0`, `P = dPsi/dF(F; Fo)`, for a periodic displacement `u` on the
//! mechanics grid (paper eq. (26); SPEC §1, §3), written only against
//! [`StrainEnergy`]: a new energy needs no change
//! here.
//!
//! - [`lattice`]: bilinear (Q1) elements on the periodic lattice of mechanics nodes,
//!   2x2 Gauss quadrature (full integration: no hourglass mode; second order);
//! - [`problem`]: energy, fibres, nodal activation `gamma` and optional body force;
//! - [`assembly`]: discrete energy, residual and symmetric consistent tangent, pattern
//!   built once, parallel and deterministic;
//! - [`linear`] and [`spectral`]: sparse Cholesky (node 0 pinned) or CG preconditioned
//!   by the FFT-diagonalised reference operator;
//! - [`newton`]: Newton with backtracking line search and a convergence report;
//! - [`output`]: nodal `F`, `J` statistics;
//! - [`QuasiStatic`]: all of it bundled with the warm-start displacement;
//! - [`synthetic`]: spiral-like potential maps for tests, benchmarks and examples.
//!
//! The rigid translations are removed by keeping `u` at zero mean (each component):
//! the Cholesky path pins node 0 and shifts the correction to zero mean afterwards, the
//! CG path works in the zero-mean subspace directly. See `docs/mechanics.md`.

pub mod assembly;
mod element;
mod kernels;
pub mod lattice;
pub mod linear;
pub mod newton;
pub mod output;
pub mod problem;
pub mod spectral;
pub mod synthetic;

use serde::{Deserialize, Serialize};

pub use crate::fibres::FibreField;
pub use linear::LinearSolverKind;
pub use newton::{NewtonOptions, NewtonReport, NewtonSolver};
pub use output::{nodal_deformation_gradients, JacobianStats};
pub use problem::MechanicsProblem;

use crate::constitutive::{Mat2, StrainEnergy};
use crate::error::{Error, Result};
use crate::grid::Grid;

/// Configuration of the mechanics: the `[mechanics]` table of a TOML file, e.g.
///
/// ```toml
/// [mechanics]
/// spacing = 4
/// residual_tolerance = 1e-9
/// max_iterations = 30
/// linear_solver = "fft_cg"   # or "cholesky"
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MechanicsConfig {
    /// Mechanics node spacing in electrical nodes (paper: 4).
    pub spacing: usize,
    /// See [`NewtonOptions::residual_tolerance`].
    pub residual_tolerance: f64,
    /// See [`NewtonOptions::max_iterations`].
    pub max_iterations: usize,
    /// See [`NewtonOptions::max_halvings`].
    pub max_halvings: usize,
    /// See [`NewtonOptions::linear_solver`].
    pub linear_solver: LinearSolverKind,
}

impl Default for MechanicsConfig {
    fn default() -> Self {
        let newton = NewtonOptions::default();
        Self {
            spacing: 4,
            residual_tolerance: newton.residual_tolerance,
            max_iterations: newton.max_iterations,
            max_halvings: newton.max_halvings,
            linear_solver: newton.linear_solver,
        }
    }
}

impl MechanicsConfig {
    /// The Newton options of this configuration.
    pub fn newton_options(&self) -> NewtonOptions {
        NewtonOptions {
            residual_tolerance: self.residual_tolerance,
            max_iterations: self.max_iterations,
            max_halvings: self.max_halvings,
            linear_solver: self.linear_solver,
        }
    }

    /// The mechanics grid of an electrical grid (every `spacing`-th node).
    ///
    /// # Errors
    /// [`Error::ShapeMismatch`] if `spacing` does not divide the electrical grid.
    pub fn mechanics_grid(&self, electrical: &Grid) -> Result<Grid> {
        electrical.coarsen(self.spacing)
    }
}

/// A quasi-static solver with its state: the problem, a planned Newton solver and the
/// displacement that warm-starts the next solve.
///
/// ```
/// use cardiomech::{Grid, constitutive::PaperMaterial};
/// use cardiomech::mechanics::{FibreField, NewtonOptions, QuasiStatic};
/// let grid = Grid::try_new(16, 16, 4.0, [-32.0, -32.0])?;
/// let mut mech = QuasiStatic::try_new(grid, PaperMaterial::paper(), FibreField::paper(),
///                                     NewtonOptions::default())?;
/// let gamma = grid.sample(|x, _| -0.1 * (1.0 + (std::f64::consts::TAU * x / 64.0).cos()));
/// mech.set_activation(&gamma)?;
/// let report = mech.solve()?;
/// assert!(report.converged);
/// let stats = mech.jacobian_stats();
/// assert!(stats.max_abs_j_minus_1 > 0.0);
/// # Ok::<(), cardiomech::Error>(())
/// ```
#[derive(Debug)]
pub struct QuasiStatic<E> {
    problem: MechanicsProblem<E>,
    newton: NewtonSolver,
    displacement: Vec<f64>,
    work: Vec<f64>,
}

impl<E: StrainEnergy> QuasiStatic<E> {
    /// Plans the solver for `energy` with `fibres` on the mechanics `grid`, at rest.
    ///
    /// # Errors
    /// As [`MechanicsProblem::try_new`] and [`NewtonSolver::try_new`].
    pub fn try_new(
        grid: Grid,
        energy: E,
        fibres: FibreField,
        options: NewtonOptions,
    ) -> Result<Self> {
        let problem = MechanicsProblem::try_new(grid, energy, fibres)?;
        let newton = NewtonSolver::try_new(&problem, options)?;
        Ok(Self {
            displacement: vec![0.0; 2 * grid.len()],
            work: vec![0.0; 2 * grid.len()],
            problem,
            newton,
        })
    }

    /// Sets the nodal activation `gamma` (see [`MechanicsProblem::set_activation`]).
    ///
    /// # Errors
    /// As [`MechanicsProblem::set_activation`].
    pub fn set_activation(&mut self, gamma: &[f64]) -> Result<()> {
        self.problem.set_activation(gamma)
    }

    /// Solves for the current activation, warm-started from the last displacement.
    /// On error the displacement is reset to the last converged one.
    ///
    /// # Errors
    /// As [`NewtonSolver::solve`].
    pub fn solve(&mut self) -> Result<&NewtonReport> {
        self.work.copy_from_slice(&self.displacement);
        self.newton.solve(&self.problem, &mut self.work)?;
        std::mem::swap(&mut self.work, &mut self.displacement);
        Ok(self.newton.report())
    }

    /// Solves for the current activation from the linear extrapolation `2 u - u_prev`
    /// of the last displacement `u` and the one before it, `previous` — the predictor of
    /// a sequence of solves at equal time steps whose activation moves smoothly (the
    /// rotating spiral of a coupled run: it starts Newton closer than `u` alone, and
    /// most solves need one iteration fewer). If Newton fails from the extrapolation
    /// (an inverted element, no convergence), the solve is repeated from `u`, as
    /// [`QuasiStatic::solve`]; the report is then the repeated solve's. On error the
    /// displacement is reset to the last converged one.
    ///
    /// # Errors
    /// [`Error::ShapeMismatch`] if `previous` has the wrong length, [`Error::NonFinite`]
    /// for NaN/inf in it; otherwise as [`NewtonSolver::solve`].
    pub fn solve_extrapolated(&mut self, previous: &[f64]) -> Result<&NewtonReport> {
        self.check_displacement("previous displacement", previous)?;
        for ((w, &u), &p) in self.work.iter_mut().zip(&self.displacement).zip(previous) {
            *w = 2.0 * u - p;
        }
        if self.newton.solve(&self.problem, &mut self.work).is_err() {
            return self.solve();
        }
        std::mem::swap(&mut self.work, &mut self.displacement);
        Ok(self.newton.report())
    }

    /// The problem (energy, fibres, activation).
    pub fn problem(&self) -> &MechanicsProblem<E> {
        &self.problem
    }

    /// Mutable access to the problem (e.g. to set a body force).
    pub fn problem_mut(&mut self) -> &mut MechanicsProblem<E> {
        &mut self.problem
    }

    /// The Newton solver (report, assembler).
    pub fn newton(&self) -> &NewtonSolver {
        &self.newton
    }

    /// The displacement, interleaved `u[2 p] = u_X`, `u[2 p + 1] = u_Y` at node `p`
    /// (layout of [`crate::grid`]), zero mean.
    pub fn displacement(&self) -> &[f64] {
        &self.displacement
    }

    /// Replaces the displacement (the next warm start).
    ///
    /// # Errors
    /// [`Error::ShapeMismatch`] for a wrong length; [`Error::NonFinite`] for NaN/inf.
    pub fn set_displacement(&mut self, u: &[f64]) -> Result<()> {
        self.check_displacement("displacement", u)?;
        self.displacement.copy_from_slice(u);
        Ok(())
    }

    fn check_displacement(&self, what: &'static str, u: &[f64]) -> Result<()> {
        if u.len() != self.displacement.len() {
            return Err(Error::ShapeMismatch {
                what,
                expected: format!("{} values", self.displacement.len()),
                found: format!("{} values", u.len()),
            });
        }
        crate::grid::check_finite(what, u)
    }

    /// Nodal deformation gradients (see [`nodal_deformation_gradients`]).
    pub fn deformation_gradients(&self) -> Vec<Mat2> {
        nodal_deformation_gradients(self.problem.grid(), &self.displacement)
    }

    /// `|J - 1|` statistics over the nodes.
    pub fn jacobian_stats(&self) -> JacobianStats {
        JacobianStats::of(&self.deformation_gradients())
    }
}
