//! The configured electrical tissue (`[tissue]`) and the rigid pre-run on it
//! (`[prerun]`), the two halves of the `[electrics]` table of older configurations.
//!
//! A [`Tissue`] is what the pre-run and the coupled run share: the grid, the rigid
//! conductivity `D = diag(Dxx, Dyy)` of the monodomain equation (SPEC §1), the time
//! step, the reaction scheme and the Aliev–Panfilov kernel variant. A [`Prerun`] is what
//! only the initial condition depends on: the spiral-initiation protocol
//! ([`Protocol`]), its length and its float type.

use serde::{Deserialize, Serialize};

use super::protocol::Protocol;
use super::tissue::{TissueState, TissueStepper};
use crate::error::Result;
use crate::fd::ConstantDiagonal;
use crate::grid::Grid;
use crate::ionic::{AlievPanfilov, IonicModel, Kernel, Scheme};
use crate::real::{Precision, Real};

/// The electrical tissue (the `[tissue]` table): an ionic model's medium on a rigid,
/// periodic grid. Defaults are the paper's (SPEC §2).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Tissue {
    /// The electrical grid.
    pub grid: Grid,
    /// Conductivities `[Dxx, Dyy]` (length^2 / time) of the rigid tissue (the coupled
    /// run's are `[coupling.conductivity]`).
    pub conductivity: [f64; 2],
    /// Electrical time step.
    pub dt: f64,
    /// Reaction scheme.
    pub scheme: Scheme,
    /// Kernel variant of the Aliev–Panfilov reaction, in the pre-run and the coupled
    /// run (`"auto"` default: the host CPU's, see [`crate::ionic::kernel`]). Left out of
    /// a serialised configuration when `"auto"`.
    #[serde(skip_serializing_if = "Kernel::is_auto")]
    pub kernel: Kernel,
}

impl Default for Tissue {
    fn default() -> Self {
        Self {
            grid: Grid::paper_electrical(),
            conductivity: [2.0, 1.0],
            dt: 0.02,
            scheme: Scheme::SemiImplicit,
            kernel: Kernel::Auto,
        }
    }
}

impl Tissue {
    /// The rigid stepper of `model` on this tissue, in the model's precision `T`.
    ///
    /// # Errors
    /// Those of [`ConstantDiagonal::try_new`] and [`TissueStepper::try_new`] (and a
    /// grid check, since a deserialized grid is not validated by serde).
    pub fn stepper_with<T: Real, M: IonicModel<T>>(
        &self,
        model: M,
    ) -> Result<TissueStepper<M, ConstantDiagonal<T>, T>> {
        let g = &self.grid;
        let grid = Grid::try_new(g.nx(), g.ny(), g.h(), g.origin())?;
        let [dxx, dyy] = self.conductivity;
        let diffusion = ConstantDiagonal::try_new(grid, dxx, dyy)?.to_precision();
        TissueStepper::try_new(model, diffusion, self.scheme, self.dt)
    }

    /// The stepper of the paper's model: [`Tissue::stepper_with`] the default
    /// Aliev–Panfilov parameters in precision `T` with [`Tissue::kernel`] (a study's
    /// configured model is [`crate::study::Config::ionic`]).
    ///
    /// # Errors
    /// As [`Tissue::stepper_with`].
    pub fn paper_stepper_in<T: Real>(
        &self,
    ) -> Result<TissueStepper<AlievPanfilov<T>, ConstantDiagonal<T>, T>> {
        self.stepper_with(AlievPanfilov::default().configured_in::<T>(self.kernel))
    }
}

/// The rigid pre-run of SPEC §4 (the `[prerun]` table): a protocol on a [`Tissue`], run
/// to `t_end`. Defaults are the paper's (SPEC §2).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Prerun {
    /// Spiral-initiation protocol.
    pub protocol: Protocol,
    /// End of the pre-run.
    pub t_end: f64,
    /// Float type of the fields during the pre-run (`"f64"` default, or `"f32"`); the
    /// state is returned in `f64` either way. Left out of a serialised configuration
    /// when `f64`.
    #[serde(skip_serializing_if = "Precision::is_f64")]
    pub precision: Precision,
}

impl Default for Prerun {
    fn default() -> Self {
        Self {
            protocol: Protocol::default(),
            t_end: 600.0,
            precision: Precision::F64,
        }
    }
}

impl Prerun {
    /// Runs the pre-run of `model` on `tissue` in the model's precision `T` and returns
    /// the state at `t_end` ([`Prerun::precision`] is the caller's to dispatch on, e.g.
    /// [`crate::study::with_ionic_model`]).
    ///
    /// # Errors
    /// Those of [`Tissue::stepper_with`] and [`Protocol::run`].
    pub fn run_with<T: Real, M: IonicModel<T>>(
        &self,
        tissue: &Tissue,
        model: M,
    ) -> Result<TissueState<T>> {
        self.protocol
            .run(&mut tissue.stepper_with(model)?, self.t_end)
    }

    /// The paper's pre-run in precision `T`, on the stepper of
    /// [`Tissue::paper_stepper_in`].
    ///
    /// # Errors
    /// Those of [`Tissue::paper_stepper_in`] and [`Protocol::run`].
    pub fn run_paper_in<T: Real>(&self, tissue: &Tissue) -> Result<TissueState<T>> {
        self.protocol
            .run(&mut tissue.paper_stepper_in()?, self.t_end)
    }
}
