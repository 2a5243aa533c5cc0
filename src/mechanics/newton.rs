//! Newton's method with a backtracking line search for the discrete equilibrium
//! `R(u) = dE/du = 0`.
//!
//! Convergence is measured by the *strain-equivalent residual*
//! `rho = ||R||_inf / (C h)`, where `C` is the largest entry of the passive tangent
//! `dP/dF` at `F = I` (an elastic modulus) and `h` the spacing: a nodal force `R` is a
//! stress times a length, so `rho` is the strain error that would produce it. The
//! iteration stops when `rho <= residual_tolerance`.
//!
//! Each iteration solves `K du = -R` (see [`super::linear`]; with CG the relative
//! linear tolerance follows the inexact-Newton forcing term
//! `eta = min(0.1, max(rho, 0.1 tol / rho))`, which keeps the quadratic rate without
//! over-solving the last step), then tries `u + s du` for `s = 1, 1/2, 1/4, ...` until
//! `||R||_2` decreases by the Armijo factor `1 - 1e-4 s`; trial points where an element
//! inverts or the residual is not finite are rejected the same way.

use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use crate::constitutive::{MaterialPoint, StrainEnergy};
use crate::error::{Error, Result};

use super::assembly::Assembler;
use super::linear::{remove_mean, LinearSolver, LinearSolverKind};
use super::problem::MechanicsProblem;

/// What an assembly computes (see [`Assembler`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Evaluation {
    /// Energy and residual.
    Residual,
    /// Also the point tangents of the matrix-free product.
    Linearisation,
}

/// Options of the Newton iteration.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NewtonOptions {
    /// Stop when the strain-equivalent residual `||R||_inf / (C h)` is below this.
    pub residual_tolerance: f64,
    /// Most Newton iterations before [`Error::NoConvergence`].
    pub max_iterations: usize,
    /// Most step halvings of one line search.
    pub max_halvings: usize,
    /// Linear solver of the corrections.
    pub linear_solver: LinearSolverKind,
}

impl Default for NewtonOptions {
    fn default() -> Self {
        Self {
            residual_tolerance: 1e-9,
            max_iterations: 30,
            max_halvings: 12,
            linear_solver: LinearSolverKind::default(),
        }
    }
}

impl NewtonOptions {
    fn validate(&self) -> Result<()> {
        crate::error::ensure_positive("residual_tolerance", self.residual_tolerance)?;
        if self.max_iterations == 0 {
            return Err(Error::InvalidParameter {
                name: "max_iterations",
                value: 0.0,
                reason: "must be >= 1",
            });
        }
        Ok(())
    }
}

/// What a Newton solve did.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct NewtonReport {
    /// Newton iterations performed (0 when the initial guess already converged).
    pub iterations: usize,
    /// Strain-equivalent residual at the initial guess and after every iteration.
    pub residual_norms: Vec<f64>,
    /// Whether the tolerance was reached.
    pub converged: bool,
    /// Step halvings over all line searches.
    pub halvings: usize,
    /// CG iterations over all linear solves.
    pub linear_iterations: usize,
    /// Assemblies with the point tangents (linearisations), line-search trials included.
    pub linearisations: usize,
    /// Assemblies of the energy and residual only.
    pub residual_evaluations: usize,
    /// Cholesky factorisations computed.
    pub factorisations: usize,
    /// Time spent assembling residuals and tangents.
    pub assembly_time: Duration,
    /// Time spent in linear solves (factorisation included).
    pub solve_time: Duration,
    /// Of which in Cholesky factorisations and their solves.
    pub factorisation_time: Duration,
    /// Wall time of the whole solve.
    pub total_time: Duration,
}

impl NewtonReport {
    /// The final strain-equivalent residual.
    pub fn residual(&self) -> f64 {
        self.residual_norms.last().copied().unwrap_or(f64::NAN)
    }
}

/// A Newton solver bound to one lattice: assembler and linear solver are planned once
/// and reused by every [`NewtonSolver::solve`].
#[derive(Debug)]
pub struct NewtonSolver {
    options: NewtonOptions,
    /// The grid of the lattice it was planned for.
    grid: crate::grid::Grid,
    assembler: Assembler,
    linear: LinearSolver,
    /// `C h` of the strain-equivalent residual.
    force_scale: f64,
    step: Vec<f64>,
    trial: Vec<f64>,
    report: NewtonReport,
}

impl NewtonSolver {
    /// Plans a solver for the lattice and energy of `problem`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for bad options or an energy without stiffness at
    /// `F = I`; [`Error::LinearSolver`] if the symbolic analysis fails.
    pub fn try_new<E: StrainEnergy>(
        problem: &MechanicsProblem<E>,
        options: NewtonOptions,
    ) -> Result<Self> {
        options.validate()?;
        let lattice = problem.lattice();
        let assembler = Assembler::try_new(lattice)?;
        let linear = LinearSolver::try_new(options.linear_solver, lattice, &assembler)?;
        let reference = MaterialPoint::passive(problem.points(0)[0].fibre);
        let modulus = problem
            .energy()
            .tangent(&crate::constitutive::Mat2::identity(), &reference)
            .amax();
        let modulus = crate::error::ensure_positive("reference modulus max|dP/dF(I)|", modulus)?;
        Ok(Self {
            options,
            grid: *lattice.grid(),
            force_scale: modulus * lattice.grid().h(),
            step: vec![0.0; lattice.n_dofs()],
            trial: vec![0.0; lattice.n_dofs()],
            assembler,
            linear,
            report: NewtonReport::default(),
        })
    }

    /// The options.
    pub fn options(&self) -> &NewtonOptions {
        &self.options
    }

    /// The assembler, holding the residual and tangent of the last evaluated state.
    pub fn assembler(&self) -> &Assembler {
        &self.assembler
    }

    /// The report of the last solve (also after a failed one).
    pub fn report(&self) -> &NewtonReport {
        &self.report
    }

    /// Strain-equivalent residual `||R||_inf / (C h)` of a residual vector.
    pub fn strain_residual(&self, residual: &[f64]) -> f64 {
        residual.iter().fold(0.0, |m: f64, r| m.max(r.abs())) / self.force_scale
    }

    /// Solves `R(u) = 0` starting from `u` (warm start; interleaved `2 p + c`), leaving
    /// the zero-mean solution in `u`.
    ///
    /// # Errors
    /// [`Error::ShapeMismatch`] if `u` has the wrong length; [`Error::InvertedElement`]
    /// if `J <= 0` at the initial guess or at every trial of a line search;
    /// [`Error::NonFiniteResidual`] likewise for a NaN/inf residual;
    /// [`Error::NoConvergence`] after `max_iterations` (the report stays available in
    /// [`NewtonSolver::report`]); [`Error::LinearSolver`] if the tangent is singular;
    /// [`Error::ShapeMismatch`] if `problem` is on another lattice than the one the
    /// solver was planned for ([`NewtonSolver::try_new`]).
    pub fn solve<E: StrainEnergy>(
        &mut self,
        problem: &MechanicsProblem<E>,
        u: &mut [f64],
    ) -> Result<&NewtonReport> {
        let grid = problem.lattice().grid();
        if *grid != self.grid {
            return Err(Error::ShapeMismatch {
                what: "mechanics problem",
                expected: format!("the lattice the solver was planned for, {:?}", self.grid),
                found: format!("{grid:?}"),
            });
        }
        if u.len() != self.step.len() {
            return Err(Error::ShapeMismatch {
                what: "displacement",
                expected: format!("{} values (2 per mechanics node)", self.step.len()),
                found: format!("{} values", u.len()),
            });
        }
        let start = Instant::now();
        self.report = NewtonReport::default();
        remove_mean(u);
        let result = self.iterate(problem, u);
        self.report.total_time = start.elapsed();
        result.map(|()| &self.report)
    }

    fn iterate<E: StrainEnergy>(
        &mut self,
        problem: &MechanicsProblem<E>,
        u: &mut [f64],
    ) -> Result<()> {
        self.timed_assembly(problem, u, Evaluation::Linearisation)?;
        let mut rho = self.strain_residual(self.assembler.residual());
        if !rho.is_finite() {
            return Err(Error::NonFiniteResidual { iteration: 0 });
        }
        self.report.residual_norms.push(rho);
        let tol = self.options.residual_tolerance;
        while rho > tol {
            if self.report.iterations == self.options.max_iterations {
                return Err(Error::NoConvergence {
                    iterations: self.report.iterations,
                    residual: rho,
                    tolerance: tol,
                });
            }
            self.report.iterations += 1;
            self.newton_step(rho)?;
            let trial = self.trial_evaluation();
            rho = self.line_search(problem, u, trial)?;
            if rho > tol && trial == Evaluation::Residual {
                // the quadratic model promised convergence but the step fell short
                self.timed_assembly(problem, u, Evaluation::Linearisation)?;
            }
            self.report.residual_norms.push(rho);
        }
        self.report.converged = true;
        Ok(())
    }

    /// What a line-search trial evaluates: the residual only when the quadratic model
    /// `rho_next = C rho^2` (with `C` from the last two residuals) predicts convergence
    /// with a margin of 100, since the tangent there is then never used; otherwise the
    /// linearisation too.
    fn trial_evaluation(&self) -> Evaluation {
        let norms = &self.report.residual_norms;
        match norms[..] {
            [.., previous, current] if previous > 0.0 => {
                let c = current / (previous * previous);
                if 100.0 * c * current * current <= self.options.residual_tolerance {
                    Evaluation::Residual
                } else {
                    Evaluation::Linearisation
                }
            }
            _ => Evaluation::Linearisation,
        }
    }

    /// `step = K^-1 (-R)` at the current state.
    fn newton_step(&mut self, rho: f64) -> Result<()> {
        for (s, r) in self.step.iter_mut().zip(self.assembler.residual()) {
            *s = -r;
        }
        let tol = self.options.residual_tolerance;
        let eta = rho.max(0.1 * tol / rho).min(0.1);
        let t = Instant::now();
        let stats = self
            .linear
            .solve(&mut self.assembler, &mut self.step, eta)?;
        let elapsed = t.elapsed();
        self.report.solve_time += elapsed;
        self.report.linear_iterations += stats.iterations;
        if stats.factorised {
            self.report.factorisations += 1;
            self.report.factorisation_time += elapsed;
        }
        Ok(())
    }

    /// Backtracks along `step` from `u`; on success `u` and the assembler hold the
    /// accepted state and its strain-equivalent residual is returned.
    fn line_search<E: StrainEnergy>(
        &mut self,
        problem: &MechanicsProblem<E>,
        u: &mut [f64],
        evaluation: Evaluation,
    ) -> Result<f64> {
        let norm2 = |r: &[f64]| r.iter().map(|x| x * x).sum::<f64>().sqrt();
        let current = norm2(self.assembler.residual());
        let mut s = 1.0;
        let mut last_error = None;
        for _ in 0..=self.options.max_halvings {
            for ((t, &ui), &di) in self.trial.iter_mut().zip(u.iter()).zip(&self.step) {
                *t = ui + s * di;
            }
            let trial = std::mem::take(&mut self.trial);
            let evaluated = self.timed_assembly(problem, &trial, evaluation);
            self.trial = trial;
            match evaluated {
                Ok(()) => {
                    let r = norm2(self.assembler.residual());
                    if r.is_finite() && r <= (1.0 - 1e-4 * s) * current {
                        u.copy_from_slice(&self.trial);
                        return Ok(self.strain_residual(self.assembler.residual()));
                    }
                    if !r.is_finite() {
                        last_error = Some(Error::NonFiniteResidual {
                            iteration: self.report.iterations,
                        });
                    }
                }
                Err(e @ Error::InvertedElement { .. }) => last_error = Some(e),
                Err(e) => return Err(e),
            }
            s *= 0.5;
            self.report.halvings += 1;
        }
        Err(last_error.unwrap_or(Error::NoConvergence {
            iterations: self.report.iterations,
            residual: self.report.residual(),
            tolerance: self.options.residual_tolerance,
        }))
    }

    fn timed_assembly<E: StrainEnergy>(
        &mut self,
        problem: &MechanicsProblem<E>,
        u: &[f64],
        evaluation: Evaluation,
    ) -> Result<()> {
        let t = Instant::now();
        let result = match evaluation {
            Evaluation::Residual => {
                self.report.residual_evaluations += 1;
                self.assembler.assemble_residual(problem, u)
            }
            Evaluation::Linearisation => {
                self.report.linearisations += 1;
                self.assembler.assemble_linearisation(problem, u)
            }
        };
        self.report.assembly_time += t.elapsed();
        result
    }
}
