//! The quasi-static problem: lattice, strain energy, fibres, activation, body force.

use crate::constitutive::batch::{mat_lanes, vec_lanes, ActiveBatch};
use crate::constitutive::{MaterialPoint, PointBatch, StrainEnergy, Vec2, LANES};
use crate::error::{Error, Result};
use crate::fibres::FibreField;
use crate::grid::{check_finite, Grid};
use crate::kinematics::{active_deformation, ActivationLaw};

use super::lattice::{Lattice, GAUSS_POINTS};

/// Fibre direction at Gauss point `g` of element `e`: the uniform direction, or the
/// nodal directions interpolated bilinearly and renormalised.
fn fibre_at(fibres: &FibreField, lattice: &Lattice, e: usize, g: usize) -> Vec2 {
    match fibres.nodal() {
        None => fibres.at(0),
        Some(nodal) => {
            let nodes = lattice.element_nodes(e);
            let n: Vec2 = (0..4).map(|a| lattice.shape(g)[a] * nodal[nodes[a]]).sum();
            n / n.norm()
        }
    }
}

/// Fills the point batches of every element block from the material points: the
/// transposition to lanes in plain (baseline) code, where vectorised it became gathers
/// and took half of an activation update's time, then the active parts of `Fo`.
fn refresh_batches(
    lattice: &Lattice,
    points: &[[MaterialPoint; GAUSS_POINTS]],
    batches: &mut [[PointBatch; GAUSS_POINTS]],
) {
    for (b, block) in batches.iter_mut().enumerate() {
        let elements = lattice.block_elements(b);
        for (g, batch) in block.iter_mut().enumerate() {
            batch.fo = mat_lanes(|k| points[elements[k]][g].fo);
            batch.fibre = vec_lanes(|k| points[elements[k]][g].fibre);
        }
    }
    refresh_active(batches);
}

/// The active parts of `Fo` of every batch ([`ActiveBatch::of`]; vectorised: compiled
/// for AVX-512, AVX2 and NEON with runtime dispatch).
#[cardiomech_simd::dispatch(no_fma)]
fn refresh_active(batches: &mut [[PointBatch; GAUSS_POINTS]]) {
    for batch in batches.iter_mut().flatten() {
        batch.active = ActiveBatch::of(&batch.fo, &batch.fibre);
    }
}

/// A periodic quasi-static active-strain problem `Div P = b`, `P = dPsi/dF`, on the
/// mechanics grid (paper eq. (26)), with the activation `gamma` given per mechanics node.
///
/// The activation is interpolated bilinearly to the quadrature points:
/// `gamma_g = sum_a N_a(X_g) gamma_a`, `Fo_g = I + gamma_g n_g ⊗ n_g` (eq. (4)).
#[derive(Clone, Debug)]
pub struct MechanicsProblem<E> {
    lattice: Lattice,
    energy: E,
    fibres: FibreField,
    gamma: Vec<f64>,
    points: Vec<[MaterialPoint; GAUSS_POINTS]>,
    /// `points` as batches (structure of arrays) per element block and Gauss point,
    /// one element per lane: what the element loops read.
    batches: Vec<[PointBatch; GAUSS_POINTS]>,
    body_force: Option<Vec<[Vec2; GAUSS_POINTS]>>,
}

impl<E: StrainEnergy> MechanicsProblem<E> {
    /// A passive problem (`gamma = 0`) for `energy` with fibres `fibres` on `grid`.
    ///
    /// # Errors
    /// [`Error::ShapeMismatch`] if a nodal fibre field is not on `grid`.
    pub fn try_new(grid: Grid, energy: E, fibres: FibreField) -> Result<Self> {
        fibres.check_grid(&grid)?;
        let lattice = Lattice::new(grid);
        let mut problem = Self {
            points: Vec::with_capacity(lattice.n_elements()),
            batches: Vec::with_capacity(lattice.n_blocks()),
            gamma: grid.zeros(),
            lattice,
            energy,
            fibres,
            body_force: None,
        };
        problem.refresh_points();
        Ok(problem)
    }

    /// Sets the activation `gamma` at every mechanics node (layout of [`crate::grid`]).
    ///
    /// # Errors
    /// [`Error::ShapeMismatch`] for a wrong length, [`Error::NonFinite`] for NaN/inf,
    /// [`Error::InvalidParameter`] if some `gamma <= -1` (then `Jo = 1 + gamma <= 0`).
    pub fn set_activation(&mut self, gamma: &[f64]) -> Result<()> {
        let grid = *self.lattice.grid();
        grid.check_len("activation gamma", gamma)?;
        check_finite("activation gamma", gamma)?;
        if let Some(&g) = gamma.iter().find(|&&g| g <= -1.0) {
            return Err(Error::InvalidParameter {
                name: "gamma",
                value: g,
                reason: "must be > -1 (Jo = 1 + gamma > 0)",
            });
        }
        self.gamma.copy_from_slice(gamma);
        self.refresh_points();
        Ok(())
    }

    /// Sets `gamma = law(v)` from a potential `v` given on the mechanics nodes.
    ///
    /// # Errors
    /// As [`MechanicsProblem::set_activation`].
    pub fn set_activation_from_potential(
        &mut self,
        law: &impl ActivationLaw,
        v: &[f64],
    ) -> Result<()> {
        self.lattice.grid().check_len("potential", v)?;
        check_finite("potential", v)?;
        let mut gamma = vec![0.0; v.len()];
        law.gamma_field(v, &mut gamma);
        self.set_activation(&gamma)
    }

    /// Adds a body force `b(X)` per unit reference area, so the equations become
    /// `Div P + b = 0` (used by manufactured solutions). Its mean over the quadrature
    /// points is removed: on the torus only a load with zero resultant is compatible
    /// with periodic equilibrium.
    pub fn set_body_force(&mut self, b: impl Fn(f64, f64) -> Vec2) {
        let lattice = &self.lattice;
        let mut values: Vec<[Vec2; GAUSS_POINTS]> = (0..lattice.n_elements())
            .map(|e| {
                std::array::from_fn(|g| {
                    let [x, y] = lattice.gauss_position(e, g);
                    b(x, y)
                })
            })
            .collect();
        let count = (values.len() * GAUSS_POINTS) as f64;
        let mean: Vec2 = values.iter().flatten().sum::<Vec2>() / count;
        values.iter_mut().flatten().for_each(|v| *v -= mean);
        self.body_force = Some(values);
    }

    /// Removes the body force.
    pub fn clear_body_force(&mut self) {
        self.body_force = None;
    }

    /// Recomputes the material points and their batches from `gamma`, in place.
    fn refresh_points(&mut self) {
        let lattice = &self.lattice;
        let (gamma, fibres) = (&self.gamma, &self.fibres);
        self.points.resize(
            lattice.n_elements(),
            [MaterialPoint::passive(Vec2::x()); GAUSS_POINTS],
        );
        for (e, points) in self.points.iter_mut().enumerate() {
            for (g, point) in points.iter_mut().enumerate() {
                let n = fibre_at(fibres, lattice, e, g);
                point.fo = active_deformation(lattice.interpolate(gamma, e, g), &n);
                point.fibre = n;
            }
        }
        let rest = PointBatch::of(&[MaterialPoint::passive(Vec2::x()); LANES]);
        self.batches
            .resize(lattice.n_blocks(), [rest; GAUSS_POINTS]);
        refresh_batches(lattice, &self.points, &mut self.batches);
    }

    /// The Q1 lattice.
    #[inline]
    pub fn lattice(&self) -> &Lattice {
        &self.lattice
    }

    /// The mechanics grid.
    #[inline]
    pub fn grid(&self) -> &Grid {
        self.lattice.grid()
    }

    /// The strain energy.
    #[inline]
    pub fn energy(&self) -> &E {
        &self.energy
    }

    /// The fibre field.
    #[inline]
    pub fn fibres(&self) -> &FibreField {
        &self.fibres
    }

    /// The nodal activation `gamma`.
    #[inline]
    pub fn activation(&self) -> &[f64] {
        &self.gamma
    }

    /// Material points (`Fo`, fibre) at the Gauss points of element `e`.
    ///
    /// # Panics
    /// If `e >= lattice().n_elements()`.
    #[inline]
    pub fn points(&self, e: usize) -> &[MaterialPoint; GAUSS_POINTS] {
        &self.points[e]
    }

    /// The material points of element block `b` (see [`Lattice::block_elements`]) as
    /// one batch per Gauss point, one element per lane (see
    /// [`crate::constitutive::batch`]).
    ///
    /// # Panics
    /// If `b >= lattice().n_blocks()`.
    #[inline]
    pub fn point_block(&self, b: usize) -> &[PointBatch; GAUSS_POINTS] {
        &self.batches[b]
    }

    /// Body force at the Gauss points of element `e`, if any.
    ///
    /// # Panics
    /// If a body force is set and `e >= lattice().n_elements()`.
    #[inline]
    pub fn body_force(&self, e: usize) -> Option<&[Vec2; GAUSS_POINTS]> {
        self.body_force.as_ref().map(|b| &b[e])
    }
}
