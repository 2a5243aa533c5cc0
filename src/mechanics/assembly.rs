//! Assembly of the discrete energy, residual and consistent tangent.
//!
//! The discrete energy is `E(u) = sum_e sum_g w Psi(F_g(u); point_g) - sum_e sum_g w b_g · u_g`
//! (2x2 Gauss, `w = h^2/4`), its gradient is the residual
//! `R_{a c} = sum_g w (P_{c j} dN_a/dX_j - b_c N_a)` and its Hessian the tangent
//! `K_{(a c), (b d)} = sum_g w dN_a/dX_j A_{c j d l} dN_b/dX_l` — symmetric because `A` is.
//!
//! The sparsity pattern (each node couples with the 3 x 3 block of nodes around it, in
//! both components: 18 entries per column) is built once as a
//! [`SymbolicSparseColMat`], together with a slot map sending every entry of every
//! element matrix to its position in the value array. Each evaluation computes the
//! element contributions in parallel (rayon) into a per-element buffer, then scatters
//! them serially in element order: the result does not depend on the thread count.

use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use rayon::prelude::*;

use crate::constitutive::{StrainEnergy, Tangent};
use crate::error::{Error, Result};

use super::lattice::{Lattice, ELEMENT_DOFS, GAUSS_POINTS};
use super::problem::MechanicsProblem;

const ELEMENT_ENTRIES: usize = ELEMENT_DOFS * ELEMENT_DOFS;

/// What one element contributes.
#[derive(Clone, Copy, Debug)]
struct ElementContribution {
    energy: f64,
    residual: [f64; ELEMENT_DOFS],
    stiffness: [f64; ELEMENT_ENTRIES],
    tangent_sum: Tangent,
    /// Smallest `J` over the Gauss points and the Gauss point where it occurs.
    min_jacobian: (f64, usize),
}

impl Default for ElementContribution {
    fn default() -> Self {
        Self {
            energy: 0.0,
            residual: [0.0; ELEMENT_DOFS],
            stiffness: [0.0; ELEMENT_ENTRIES],
            tangent_sum: Tangent::zeros(),
            min_jacobian: (f64::INFINITY, 0),
        }
    }
}

/// The residual/tangent assembler of a lattice: pattern, slot map and buffers, built once.
#[derive(Clone, Debug)]
pub struct Assembler {
    pattern: SymbolicSparseColMat<usize>,
    slots: Vec<usize>,
    dofs: Vec<[usize; ELEMENT_DOFS]>,
    values: Vec<f64>,
    residual: Vec<f64>,
    energy: f64,
    mean_tangent: Tangent,
    elements: Vec<ElementContribution>,
}

impl Assembler {
    /// Builds the pattern and the slot map of `lattice`.
    ///
    /// # Errors
    /// [`Error::LinearSolver`] if faer rejects the pattern (cannot happen for a valid
    /// grid).
    pub fn try_new(lattice: &Lattice) -> Result<Self> {
        let grid = lattice.grid();
        let n = lattice.n_dofs();
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::with_capacity(18 * n);
        col_ptr.push(0);
        for col in 0..n {
            let (i, j) = grid.ij(col / 2);
            let mut rows: Vec<usize> = (-1..=1)
                .flat_map(|dj| (-1..=1).map(move |di| (di, dj)))
                .flat_map(|(di, dj)| {
                    let p = grid.wrap(i as isize + di, j as isize + dj);
                    [2 * p, 2 * p + 1]
                })
                .collect();
            rows.sort_unstable();
            row_idx.extend_from_slice(&rows);
            col_ptr.push(row_idx.len());
        }
        let pattern = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
        let slots = Self::slot_map(lattice, &pattern)?;
        let nnz = pattern.row_idx().len();
        let dofs = (0..lattice.n_elements())
            .map(|e| {
                let nodes = lattice.element_nodes(e);
                std::array::from_fn(|l| 2 * nodes[l / 2] + l % 2)
            })
            .collect();
        Ok(Self {
            pattern,
            slots,
            dofs,
            values: vec![0.0; nnz],
            residual: vec![0.0; n],
            energy: 0.0,
            mean_tangent: Tangent::zeros(),
            elements: vec![ElementContribution::default(); lattice.n_elements()],
        })
    }

    fn slot_map(lattice: &Lattice, pattern: &SymbolicSparseColMat<usize>) -> Result<Vec<usize>> {
        let (col_ptr, row_idx) = (pattern.col_ptr(), pattern.row_idx());
        let mut slots = Vec::with_capacity(lattice.n_elements() * ELEMENT_ENTRIES);
        for e in 0..lattice.n_elements() {
            let nodes = lattice.element_nodes(e);
            let dof = |l: usize| 2 * nodes[l / 2] + l % 2;
            for r in 0..ELEMENT_DOFS {
                for c in 0..ELEMENT_DOFS {
                    let (row, col) = (dof(r), dof(c));
                    let column = &row_idx[col_ptr[col]..col_ptr[col + 1]];
                    let k = column
                        .binary_search(&row)
                        .map_err(|_| Error::LinearSolver("entry outside the pattern".into()))?;
                    slots.push(col_ptr[col] + k);
                }
            }
        }
        Ok(slots)
    }

    /// Evaluates energy, residual and tangent at displacement `u` (interleaved, 2 per
    /// node).
    ///
    /// # Errors
    /// [`Error::InvertedElement`] naming the node nearest to the first (in element order)
    /// quadrature point with `J <= 0`.
    pub fn assemble<E: StrainEnergy>(
        &mut self,
        problem: &MechanicsProblem<E>,
        u: &[f64],
    ) -> Result<()> {
        let lattice = problem.lattice();
        self.elements
            .par_iter_mut()
            .with_min_len(64)
            .enumerate()
            .for_each(|(e, out)| element_contribution(problem, u, e, out));
        self.check_inversion(lattice)?;
        self.scatter();
        Ok(())
    }

    fn check_inversion(&self, lattice: &Lattice) -> Result<()> {
        let bad = self
            .elements
            .iter()
            .enumerate()
            .find(|(_, c)| !(c.min_jacobian.0 > 0.0));
        match bad {
            None => Ok(()),
            Some((e, c)) => {
                let (i, j) = lattice
                    .grid()
                    .ij(lattice.nearest_corner(e, c.min_jacobian.1));
                Err(Error::InvertedElement {
                    jacobian: c.min_jacobian.0,
                    i,
                    j,
                })
            }
        }
    }

    fn scatter(&mut self) {
        self.values.fill(0.0);
        self.residual.fill(0.0);
        self.energy = 0.0;
        self.mean_tangent = Tangent::zeros();
        let per_element = self.slots.chunks_exact(ELEMENT_ENTRIES);
        for (e, (c, slots)) in self.elements.iter().zip(per_element).enumerate() {
            for (&s, &k) in slots.iter().zip(c.stiffness.iter()) {
                self.values[s] += k;
            }
            for (&dof, &r) in self.dofs[e].iter().zip(c.residual.iter()) {
                self.residual[dof] += r;
            }
            self.energy += c.energy;
            self.mean_tangent += c.tangent_sum;
        }
        self.mean_tangent /= (self.elements.len() * GAUSS_POINTS) as f64;
    }

    /// The residual `dE/du` of the last assembly.
    #[inline]
    pub fn residual(&self) -> &[f64] {
        &self.residual
    }

    /// The discrete energy `E(u)` of the last assembly.
    #[inline]
    pub fn energy(&self) -> f64 {
        self.energy
    }

    /// The mean of the tangent `A = dP/dF` over all quadrature points of the last
    /// assembly (the reference operator of the FFT preconditioner).
    #[inline]
    pub fn mean_tangent(&self) -> &Tangent {
        &self.mean_tangent
    }

    /// The tangent `d^2E/du^2` of the last assembly (full symmetric storage).
    #[inline]
    pub fn tangent(&self) -> SparseColMatRef<'_, usize, f64> {
        SparseColMatRef::new(self.pattern.as_ref(), &self.values)
    }

    /// The sparsity pattern, fixed for the lattice.
    #[inline]
    pub fn pattern(&self) -> &SymbolicSparseColMat<usize> {
        &self.pattern
    }

    /// `y = K x` with the last tangent (rows in parallel, each a fixed-order sum).
    pub fn apply_tangent(&self, x: &[f64], y: &mut [f64]) {
        let (col_ptr, row_idx) = (self.pattern.col_ptr(), self.pattern.row_idx());
        let values = &self.values;
        // K is symmetric, so column `r` of the CSC storage is row `r`.
        y.par_iter_mut()
            .with_min_len(256)
            .enumerate()
            .for_each(|(r, yr)| {
                let range = col_ptr[r]..col_ptr[r + 1];
                *yr = row_idx[range.clone()]
                    .iter()
                    .zip(&values[range])
                    .map(|(&c, &k)| k * x[c])
                    .sum();
            });
    }
}

/// Energy, residual, stiffness and smallest `J` of element `e` at displacement `u`.
fn element_contribution<E: StrainEnergy>(
    problem: &MechanicsProblem<E>,
    u: &[f64],
    e: usize,
    out: &mut ElementContribution,
) {
    let lattice = problem.lattice();
    let w = lattice.weight();
    let ue = lattice.gather(u, &lattice.element_nodes(e));
    let points = problem.points(e);
    let body = problem.body_force(e);
    *out = ElementContribution::default();
    for g in 0..GAUSS_POINTS {
        let f = lattice.deformation_gradient(&ue, g);
        let j = f.determinant();
        if !(j > out.min_jacobian.0) {
            out.min_jacobian = (j, g);
        }
        let resp = problem.energy().evaluate(&f, &points[g]);
        out.energy += w * resp.energy;
        out.tangent_sum += resp.tangent;
        let dn = lattice.shape_gradients(g);
        for (a, dna) in dn.iter().enumerate() {
            for c in 0..2 {
                out.residual[2 * a + c] +=
                    w * (resp.stress[(c, 0)] * dna.x + resp.stress[(c, 1)] * dna.y);
            }
        }
        if let Some(b) = body {
            let n = lattice.shape(g);
            for a in 0..4 {
                for c in 0..2 {
                    out.residual[2 * a + c] -= w * n[a] * b[g][c];
                    out.energy -= w * n[a] * b[g][c] * ue[2 * a + c];
                }
            }
        }
        add_stiffness(&mut out.stiffness, &resp.tangent, dn, w);
    }
}

/// `K_{(a c), (b d)} += w sum_{j l} dN_a/dX_j A[(2c + j), (2d + l)] dN_b/dX_l`.
#[inline]
fn add_stiffness(
    k: &mut [f64; ELEMENT_ENTRIES],
    a: &Tangent,
    dn: &[crate::constitutive::Vec2; 4],
    w: f64,
) {
    for c in 0..2 {
        for d in 0..2 {
            let block = a.fixed_view::<2, 2>(2 * c, 2 * d);
            let t: [crate::constitutive::Vec2; 4] = std::array::from_fn(|b| w * block * dn[b]);
            for (ia, dna) in dn.iter().enumerate() {
                let row = (2 * ia + c) * ELEMENT_DOFS;
                for (ib, tb) in t.iter().enumerate() {
                    k[row + 2 * ib + d] += dna.dot(tb);
                }
            }
        }
    }
}
