//! Assembly of the discrete energy, residual and consistent tangent.
//!
//! The discrete energy is `E(u) = sum_e sum_g w Psi(F_g(u); point_g) - sum_e sum_g w b_g · u_g`
//! (2x2 Gauss, `w = h^2/4`), its gradient is the residual
//! `R_{a c} = sum_g w (P_{c j} dN_a/dX_j - b_c N_a)` and its Hessian the tangent
//! `K_{(a c), (b d)} = sum_g w dN_a/dX_j A_{c j d l} dN_b/dX_l` — symmetric because `A` is.
//!
//! Three levels of evaluation share one pass over the elements:
//! - [`Assembler::assemble_residual`]: energy and residual (a line-search trial);
//! - [`Assembler::assemble_linearisation`]: also the tangent `A_g` at every quadrature
//!   point, which is all the *matrix-free* product [`Assembler::apply_tangent`] needs
//!   (`K x = sum_e sum_g w B_g^T A_g B_g x_e`, about 50 flops per point, far cheaper
//!   than building the element matrices);
//! - [`Assembler::assemble`]: also the sparse matrix `K` (for the direct solver), built by
//!   [`Assembler::ensure_matrix`] from the stored point tangents.
//!
//! The sparsity pattern (each node couples with the 3 x 3 block of nodes around it, in
//! both components: 18 entries per column) is built once as a
//! [`SymbolicSparseColMat`], together with the list of element-matrix entries adding
//! into every slot. Element contributions are computed in parallel (rayon) into
//! per-element buffers and then summed per node (or per matrix slot) in a fixed order:
//! results do not depend on the thread count.

use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use rayon::prelude::*;

use crate::constitutive::batch::{
    array, determinant, lanes, tangent_at, MatLanes, TangentLanes, VecLanes,
};
use crate::constitutive::{StrainEnergy, Tangent, LANES};
use crate::error::{Error, Result};

use super::lattice::{Lattice, ELEMENT_DOFS, GAUSS_POINTS};
use super::problem::MechanicsProblem;

const ELEMENT_ENTRIES: usize = ELEMENT_DOFS * ELEMENT_DOFS;

/// Elements per parallel task of the element loops.
const ELEMENT_CHUNK: usize = 64;

/// Shape gradients `dN_a/dX_j` at the quadrature points, `[g][a][j]` (the same for every
/// element of the uniform lattice).
type ShapeGradients = [[[f64; 2]; 4]; GAUSS_POINTS];

/// The shape gradients as batch lanes over the quadrature points, `[a][j][g]`.
type GradientLanes = [VecLanes; 4];

const _: () = assert!(GAUSS_POINTS == LANES, "one batch lane per quadrature point");

/// What one element contributes to the energy and the residual.
#[derive(Clone, Copy, Debug)]
struct ElementForces {
    energy: f64,
    residual: [f64; ELEMENT_DOFS],
    /// Smallest `J` over the Gauss points and the Gauss point where it occurs.
    min_jacobian: (f64, usize),
}

impl Default for ElementForces {
    fn default() -> Self {
        Self {
            energy: 0.0,
            residual: [0.0; ELEMENT_DOFS],
            min_jacobian: (f64::INFINITY, 0),
        }
    }
}

/// The residual/tangent assembler of a lattice: pattern, slot map and buffers, built once.
#[derive(Clone, Debug)]
pub struct Assembler {
    pattern: SymbolicSparseColMat<usize>,
    /// For every matrix slot, the range of `slot_sources` holding the flat indices
    /// (`64 e + entry`) of the element-matrix entries that add into it.
    slot_ptr: Vec<usize>,
    slot_sources: Vec<usize>,
    /// Corner nodes of every element.
    nodes: Vec<[usize; 4]>,
    /// For every node, the `(element, corner)` pairs touching it as `4 e + a`, in
    /// element order.
    incidence: Vec<[usize; 4]>,
    grad: ShapeGradients,
    grad_lanes: GradientLanes,
    weight: f64,
    values: Vec<f64>,
    residual: Vec<f64>,
    energy: f64,
    forces: Vec<ElementForces>,
    /// `A = dP/dF` at the quadrature points of every element (lanes) of the last
    /// linearisation.
    point_tangents: Vec<TangentLanes>,
    /// The sum of `point_tangents` over each element.
    element_tangents: Vec<Tangent>,
    /// Element results of the matrix-free product.
    products: Vec<[f64; ELEMENT_DOFS]>,
    /// Element matrices (allocated on the first [`Assembler::ensure_matrix`]).
    stiffness: Vec<f64>,
    /// Whether `values` holds the matrix of the last linearisation.
    matrix_current: bool,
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
        let (slot_ptr, slot_sources) = Self::slot_sources(lattice, &pattern)?;
        let nnz = pattern.row_idx().len();
        let n_elements = lattice.n_elements();
        let nodes: Vec<[usize; 4]> = (0..n_elements).map(|e| lattice.element_nodes(e)).collect();
        let mut incidence = vec![[0; 4]; grid.len()];
        let mut filled = vec![0; grid.len()];
        for (e, corners) in nodes.iter().enumerate() {
            for (a, &p) in corners.iter().enumerate() {
                incidence[p][filled[p]] = 4 * e + a;
                filled[p] += 1;
            }
        }
        let grad: ShapeGradients =
            std::array::from_fn(|g| lattice.shape_gradients(g).map(|dn| [dn.x, dn.y]));
        let grad_lanes = std::array::from_fn(|a| std::array::from_fn(|j| lanes(|g| grad[g][a][j])));
        Ok(Self {
            pattern,
            slot_ptr,
            slot_sources,
            nodes,
            incidence,
            grad,
            grad_lanes,
            weight: lattice.weight(),
            values: vec![0.0; nnz],
            residual: vec![0.0; n],
            energy: 0.0,
            forces: vec![ElementForces::default(); n_elements],
            point_tangents: vec![[[0.0; LANES]; 16]; n_elements],
            element_tangents: vec![Tangent::zeros(); n_elements],
            products: vec![[0.0; ELEMENT_DOFS]; n_elements],
            stiffness: Vec::new(),
            matrix_current: false,
        })
    }

    /// The inverse of the slot map (element-matrix entry -> matrix slot), as a CSR-like
    /// list of sources per slot, in increasing source order.
    fn slot_sources(
        lattice: &Lattice,
        pattern: &SymbolicSparseColMat<usize>,
    ) -> Result<(Vec<usize>, Vec<usize>)> {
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
        let mut ptr = vec![0; row_idx.len() + 1];
        for &s in &slots {
            ptr[s + 1] += 1;
        }
        for s in 0..row_idx.len() {
            ptr[s + 1] += ptr[s];
        }
        let mut next = ptr.clone();
        let mut sources = vec![0; slots.len()];
        for (k, &s) in slots.iter().enumerate() {
            sources[next[s]] = k;
            next[s] += 1;
        }
        Ok((ptr, sources))
    }

    /// Evaluates energy and residual at displacement `u` (interleaved, 2 per node); the
    /// stored linearisation is kept.
    ///
    /// # Errors
    /// [`Error::InvertedElement`] naming the node nearest to the first (in element order)
    /// quadrature point with `J <= 0`.
    pub fn assemble_residual<E: StrainEnergy>(
        &mut self,
        problem: &MechanicsProblem<E>,
        u: &[f64],
    ) -> Result<()> {
        let grad = &self.grad_lanes;
        self.forces
            .par_chunks_mut(ELEMENT_CHUNK)
            .enumerate()
            .for_each(|(chunk, out)| residual_chunk(problem, u, grad, chunk * ELEMENT_CHUNK, out));
        self.finish_residual(problem.lattice())
    }

    /// Evaluates energy, residual and the tangent `A` at every quadrature point (the
    /// linearisation used by [`Assembler::apply_tangent`]) at displacement `u`.
    ///
    /// # Errors
    /// As [`Assembler::assemble_residual`].
    pub fn assemble_linearisation<E: StrainEnergy>(
        &mut self,
        problem: &MechanicsProblem<E>,
        u: &[f64],
    ) -> Result<()> {
        self.matrix_current = false;
        let grad = &self.grad_lanes;
        self.forces
            .par_chunks_mut(ELEMENT_CHUNK)
            .zip(self.point_tangents.par_chunks_mut(ELEMENT_CHUNK))
            .zip(self.element_tangents.par_chunks_mut(ELEMENT_CHUNK))
            .enumerate()
            .for_each(|(chunk, ((out, tangents), sums))| {
                let first = chunk * ELEMENT_CHUNK;
                linearisation_chunk(problem, u, grad, first, out, tangents, sums);
            });
        self.finish_residual(problem.lattice())
    }

    /// Evaluates energy, residual, point tangents and the sparse tangent matrix at `u`.
    ///
    /// # Errors
    /// As [`Assembler::assemble_residual`].
    pub fn assemble<E: StrainEnergy>(
        &mut self,
        problem: &MechanicsProblem<E>,
        u: &[f64],
    ) -> Result<()> {
        self.assemble_linearisation(problem, u)?;
        self.ensure_matrix();
        Ok(())
    }

    fn finish_residual(&mut self, lattice: &Lattice) -> Result<()> {
        self.check_inversion(lattice)?;
        let forces = &self.forces;
        sum_per_node(&self.incidence, &mut self.residual, |e, l| {
            forces[e].residual[l]
        });
        self.energy = forces.iter().map(|f| f.energy).sum();
        Ok(())
    }

    fn check_inversion(&self, lattice: &Lattice) -> Result<()> {
        let bad = self
            .forces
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

    /// Builds the sparse tangent matrix of the last linearisation (once per
    /// linearisation; element matrices in parallel, each slot summed in a fixed order).
    pub fn ensure_matrix(&mut self) {
        if self.matrix_current {
            return;
        }
        if self.stiffness.is_empty() {
            self.stiffness = vec![0.0; self.nodes.len() * ELEMENT_ENTRIES];
        }
        let (grad, w) = (&self.grad, self.weight);
        self.stiffness
            .par_chunks_exact_mut(ELEMENT_ENTRIES)
            .zip(self.point_tangents.par_iter())
            .with_min_len(64)
            .for_each(|(k, tangents)| {
                k.fill(0.0);
                for (g, dn) in grad.iter().enumerate() {
                    add_stiffness(k, &tangent_at(tangents, g), dn, w);
                }
            });
        let (ptr, sources, stiffness) = (&self.slot_ptr, &self.slot_sources, &self.stiffness);
        self.values
            .par_iter_mut()
            .with_min_len(1024)
            .enumerate()
            .for_each(|(s, v)| {
                *v = sources[ptr[s]..ptr[s + 1]]
                    .iter()
                    .map(|&k| stiffness[k])
                    .sum();
            });
        self.matrix_current = true;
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
    /// linearisation (the reference operator of the FFT preconditioner), summed in
    /// element order.
    pub fn mean_tangent(&self) -> Tangent {
        let sum = self
            .element_tangents
            .iter()
            .fold(Tangent::zeros(), |s, a| s + a);
        sum / (self.element_tangents.len() * GAUSS_POINTS) as f64
    }

    /// The tangent `d^2E/du^2` of the last linearisation (full symmetric storage),
    /// built first if needed.
    pub fn tangent(&mut self) -> SparseColMatRef<'_, usize, f64> {
        self.ensure_matrix();
        SparseColMatRef::new(self.pattern.as_ref(), &self.values)
    }

    /// The sparsity pattern, fixed for the lattice.
    #[inline]
    pub fn pattern(&self) -> &SymbolicSparseColMat<usize> {
        &self.pattern
    }

    /// `y = K x` with the tangent of the last linearisation, matrix-free:
    /// `K x = sum_e sum_g w B_g^T A_g B_g x_e` with `B_g x_e = dF` (elements in parallel,
    /// each node summed in a fixed order).
    pub fn apply_tangent(&mut self, x: &[f64], y: &mut [f64]) {
        let (grad, w) = (&self.grad_lanes, self.weight);
        self.products
            .par_chunks_mut(ELEMENT_CHUNK)
            .zip(self.point_tangents.par_chunks(ELEMENT_CHUNK))
            .zip(self.nodes.par_chunks(ELEMENT_CHUNK))
            .for_each(|((out, tangents), nodes)| {
                element_products(x, nodes, tangents, grad, w, out);
            });
        let products = &self.products;
        sum_per_node(&self.incidence, y, |e, l| products[e][l]);
    }
}

/// `out[2 p + c] = sum_{(e, a) touching p} value(e, 2 a + c)` in the fixed order of
/// `incidence` (nodes in parallel).
fn sum_per_node(
    incidence: &[[usize; 4]],
    out: &mut [f64],
    value: impl Fn(usize, usize) -> f64 + Sync,
) {
    out.par_chunks_exact_mut(2)
        .zip(incidence.par_iter())
        .with_min_len(256)
        .for_each(|(pair, touching)| {
            for (c, x) in pair.iter_mut().enumerate() {
                *x = touching
                    .iter()
                    .map(|&k| value(k / 4, 2 * (k % 4) + c))
                    .sum();
            }
        });
}

/// [`element_forces`] of the elements `first..first + out.len()`. Compiled for
/// AVX-512, AVX2 and NEON with runtime dispatch, the energy's evaluation inlined (no
/// fused multiply–adds: every version gives the same bits).
#[multiversion::multiversion(targets(
    "x86_64+avx512f+avx512vl+avx512dq+avx512bw+avx2",
    "x86_64+avx2",
    "aarch64+neon"
))]
fn residual_chunk<E: StrainEnergy>(
    problem: &MechanicsProblem<E>,
    u: &[f64],
    grad: &GradientLanes,
    first: usize,
    out: &mut [ElementForces],
) {
    for (e, o) in (first..).zip(out) {
        *o = element_forces(problem, u, grad, e, None);
    }
}

/// [`element_forces`] with the point tangents and their sum per element, for the
/// elements `first..first + out.len()` (compiled as [`residual_chunk`]).
#[multiversion::multiversion(targets(
    "x86_64+avx512f+avx512vl+avx512dq+avx512bw+avx2",
    "x86_64+avx2",
    "aarch64+neon"
))]
fn linearisation_chunk<E: StrainEnergy>(
    problem: &MechanicsProblem<E>,
    u: &[f64],
    grad: &GradientLanes,
    first: usize,
    out: &mut [ElementForces],
    tangents: &mut [TangentLanes],
    sums: &mut [Tangent],
) {
    for (((e, o), a), sum) in (first..).zip(out).zip(tangents).zip(sums) {
        *o = element_forces(problem, u, grad, e, Some(a));
        for (entry, point_values) in sum.iter_mut().zip(a) {
            // the tangent is symmetric: its row-major entries are its column-major ones
            *entry = point_values.iter().sum();
        }
    }
}

/// Energy, residual and smallest `J` of element `e` at displacement `u`; with
/// `tangents`, also `A = dP/dF` at its quadrature points. The quadrature points are
/// the lanes of one batch evaluation of the energy.
#[inline(always)]
fn element_forces<E: StrainEnergy>(
    problem: &MechanicsProblem<E>,
    u: &[f64],
    grad: &GradientLanes,
    e: usize,
    tangents: Option<&mut TangentLanes>,
) -> ElementForces {
    let lattice = problem.lattice();
    let w = lattice.weight();
    let ue = lattice.gather(u, &lattice.element_nodes(e));
    let mut f = displacement_gradients(&ue, grad);
    for diagonal in [0, 3] {
        f[diagonal] = f[diagonal].map(|x| x + 1.0);
    }
    let mut out = ElementForces::default();
    for (g, &j) in determinant(&f).iter().enumerate() {
        if !(j > out.min_jacobian.0) {
            out.min_jacobian = (j, g);
        }
    }
    let (at, energy) = (problem.point_batch(e), problem.energy());
    let (psi, stress) = match tangents {
        Some(a) => {
            let r = energy.evaluate_batch(&f, at);
            *a = r.tangent;
            (r.energy, r.stress)
        }
        None => {
            let r = energy.energy_and_stress_batch(&f, at);
            (r.energy, r.stress)
        }
    };
    out.energy = psi.iter().map(|&p| w * p).sum();
    out.residual = nodal_forces(&stress, grad, w);
    if let Some(b) = problem.body_force(e) {
        for (g, bg) in b.iter().enumerate() {
            let n = lattice.shape(g);
            for a in 0..4 {
                for c in 0..2 {
                    out.residual[2 * a + c] -= w * n[a] * bg[c];
                    out.energy -= w * n[a] * bg[c] * ue[2 * a + c];
                }
            }
        }
    }
    out
}

/// `grad x = sum_b x_b ⊗ grad N_b` at the quadrature points (lanes) of an element with
/// corner values `xe` (flattened `2 b + d`).
#[inline(always)]
fn displacement_gradients(xe: &[f64; ELEMENT_DOFS], grad: &GradientLanes) -> MatLanes {
    let mut df = [[0.0; LANES]; 4];
    for (xb, gb) in xe.chunks_exact(2).zip(grad) {
        for (d, &x) in xb.iter().enumerate() {
            for (l, gl) in gb.iter().enumerate() {
                let entry = &mut df[2 * d + l];
                for (e, &dn) in entry.iter_mut().zip(gl) {
                    *e += x * dn;
                }
            }
        }
    }
    df
}

/// `r_{a c} = w sum_g P_g[c j] dN_a/dX_j(X_g)`: the nodal forces of a stress given at
/// the quadrature points (lanes) of an element.
#[inline(always)]
fn nodal_forces(stress: &MatLanes, grad: &GradientLanes, w: f64) -> [f64; ELEMENT_DOFS] {
    array(|dof| {
        let (a, c) = (dof / 2, dof % 2);
        let at_points =
            lanes(|g| stress[2 * c][g] * grad[a][0][g] + stress[2 * c + 1][g] * grad[a][1][g]);
        w * at_points.iter().sum::<f64>()
    })
}

/// [`element_product`] over a chunk of elements. Compiled for AVX-512, AVX2 and NEON
/// with runtime dispatch (wider registers for the 4x4 products; no fused multiply–adds,
/// so every version gives the same bits).
#[multiversion::multiversion(targets(
    "x86_64+avx512f+avx512vl+avx512dq+avx512bw+avx2",
    "x86_64+avx2",
    "aarch64+neon"
))]
fn element_products(
    x: &[f64],
    nodes: &[[usize; 4]],
    tangents: &[TangentLanes],
    grad: &GradientLanes,
    w: f64,
    out: &mut [[f64; ELEMENT_DOFS]],
) {
    for ((o, a), n) in out.iter_mut().zip(tangents).zip(nodes) {
        *o = element_product(x, n, a, grad, w);
    }
}

/// `(K_e x_e)_{a c} = sum_g w dN_a/dX_j A_g[(2c + j), (2d + l)] dF_{d l}` with
/// `dF = sum_b x_{b d} dN_b/dX_l`: the element's part of the matrix-free product, the
/// nodal forces of the stress increment `dP = A dF` (quadrature points as lanes).
#[inline(always)]
fn element_product(
    x: &[f64],
    nodes: &[usize; 4],
    a: &TangentLanes,
    grad: &GradientLanes,
    w: f64,
) -> [f64; ELEMENT_DOFS] {
    let mut xe = [0.0; ELEMENT_DOFS];
    for (pair, &p) in xe.chunks_exact_mut(2).zip(nodes) {
        pair.copy_from_slice(&x[2 * p..2 * p + 2]);
    }
    let df = displacement_gradients(&xe, grad);
    let dp: MatLanes = array(|r| {
        lanes(|g| {
            a[4 * r][g] * df[0][g]
                + a[4 * r + 1][g] * df[1][g]
                + a[4 * r + 2][g] * df[2][g]
                + a[4 * r + 3][g] * df[3][g]
        })
    });
    nodal_forces(&dp, grad, w)
}

/// `K_{(a c), (b d)} += w sum_{j l} dN_a/dX_j A[(2c + j), (2d + l)] dN_b/dX_l` into the
/// row-major element matrix `k`.
#[inline]
fn add_stiffness(k: &mut [f64], a: &Tangent, dn: &[[f64; 2]; 4], w: f64) {
    for (ia, dna) in dn.iter().enumerate() {
        let dna = [w * dna[0], w * dna[1]];
        for c in 0..2 {
            // t[d][l] = w sum_j dN_a/dX_j A[(2c + j), (2d + l)]
            let t: [[f64; 2]; 2] = std::array::from_fn(|d| {
                std::array::from_fn(|l| {
                    dna[0] * a[(2 * c, 2 * d + l)] + dna[1] * a[(2 * c + 1, 2 * d + l)]
                })
            });
            let row = &mut k[(2 * ia + c) * ELEMENT_DOFS..(2 * ia + c + 1) * ELEMENT_DOFS];
            for (ib, dnb) in dn.iter().enumerate() {
                for d in 0..2 {
                    row[2 * ib + d] += t[d][0] * dnb[0] + t[d][1] * dnb[1];
                }
            }
        }
    }
}
