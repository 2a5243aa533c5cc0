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
//!
//! The element loops run over blocks of [`LANES`] consecutive elements, one element per
//! SIMD lane (the energy is evaluated for one Gauss point of the four elements at a
//! time), and write `grad u` and the nodal forces in the corner-sum (mean + hourglass)
//! form of the square Q1 element; the point tangents are kept as their upper
//! triangles. See `docs/mechanics.md` (Measurements) for what each step saved.

use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use rayon::prelude::*;

use crate::constitutive::{StrainEnergy, Tangent, LANES};
use crate::error::{Error, Result};

use super::element::{
    add_stiffness, full_tangent, upper_index, DofLanes, Q1Square, SYMMETRIC_ENTRIES,
};
use super::kernels::{
    block_products, linearisation_chunk, residual_chunk, BlockSummary, BlockTangents, Geometry,
    ShapeGradients,
};
use super::lattice::{Lattice, ELEMENT_DOFS, GAUSS_POINTS};
use super::problem::MechanicsProblem;

const ELEMENT_ENTRIES: usize = ELEMENT_DOFS * ELEMENT_DOFS;

/// Element blocks (of [`LANES`] elements) per parallel task of the element loops.
const BLOCK_CHUNK: usize = 16;

/// The residual/tangent assembler of a lattice: pattern, slot map and buffers, built once.
///
/// The element loops run over *blocks* of [`LANES`] consecutive elements, one element
/// per lane (see [`Lattice::block_elements`]): every operation of an element is then a
/// vertical one on lanes, which the compiler vectorises, and the energy is evaluated
/// for the blocks' elements at one Gauss point at a time. The tangents are stored as
/// their upper triangles (`A` is the Hessian of `Psi`, symmetric).
#[derive(Clone, Debug)]
pub struct Assembler {
    pattern: SymbolicSparseColMat<usize>,
    /// For every matrix slot, the range of `slot_sources` holding the flat indices
    /// (`64 e + entry`) of the element-matrix entries that add into it.
    slot_ptr: Vec<usize>,
    slot_sources: Vec<usize>,
    geometry: Geometry,
    /// For every node, where the blocks' per-dof buffers ([`DofLanes`], flattened) hold
    /// component 0 of the `(element, corner)` contributions touching it, in element
    /// order (component 1 is [`LANES`] further).
    node_sources: Vec<[usize; 4]>,
    n_elements: usize,
    values: Vec<f64>,
    residual: Vec<f64>,
    energy: f64,
    summaries: Vec<BlockSummary>,
    block_residuals: Vec<DofLanes>,
    /// The point tangents of the last linearisation, per block.
    tangents: Vec<BlockTangents>,
    /// Block results of the matrix-free product.
    products: Vec<DofLanes>,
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
        let (n_elements, n_blocks) = (lattice.n_elements(), lattice.n_blocks());
        let mut node_sources = vec![[0; 4]; grid.len()];
        let mut filled = vec![0; grid.len()];
        for e in 0..n_elements {
            let (b, k) = (e / LANES, e % LANES);
            for (a, p) in lattice.element_nodes(e).into_iter().enumerate() {
                node_sources[p][filled[p]] = (ELEMENT_DOFS * b + 2 * a) * LANES + k;
                filled[p] += 1;
            }
        }
        let grad: ShapeGradients =
            std::array::from_fn(|g| lattice.shape_gradients(g).map(|dn| [dn.x, dn.y]));
        let weight = lattice.weight();
        let geometry = Geometry {
            grad,
            weight,
            block_nodes: (0..n_blocks)
                .map(|b| {
                    let elements = lattice.block_elements(b).map(|e| lattice.element_nodes(e));
                    std::array::from_fn(|a| elements.map(|nodes| nodes[a]))
                })
                .collect(),
            q1: Q1Square::of(lattice),
        };
        Ok(Self {
            pattern,
            slot_ptr,
            slot_sources,
            geometry,
            node_sources,
            n_elements,
            values: vec![0.0; nnz],
            residual: vec![0.0; n],
            energy: 0.0,
            summaries: vec![BlockSummary::default(); n_blocks],
            block_residuals: vec![[[0.0; LANES]; ELEMENT_DOFS]; n_blocks],
            tangents: vec![BlockTangents::default(); n_blocks],
            products: vec![[[0.0; LANES]; ELEMENT_DOFS]; n_blocks],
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
    ///
    /// # Panics
    /// If `u` has fewer than two values per node of the lattice, or `problem` is on a
    /// smaller lattice than the assembler's.
    pub fn assemble_residual<E: StrainEnergy>(
        &mut self,
        problem: &MechanicsProblem<E>,
        u: &[f64],
    ) -> Result<()> {
        let geometry = &self.geometry;
        self.summaries
            .par_chunks_mut(BLOCK_CHUNK)
            .zip(self.block_residuals.par_chunks_mut(BLOCK_CHUNK))
            .enumerate()
            .for_each(|(chunk, (summaries, residuals))| {
                let first = chunk * BLOCK_CHUNK;
                residual_chunk(problem, u, geometry, first, summaries, residuals);
            });
        self.finish_residual(problem.lattice())
    }

    /// Evaluates energy, residual and the tangent `A` at every quadrature point (the
    /// linearisation used by [`Assembler::apply_tangent`]) at displacement `u`.
    ///
    /// # Errors
    /// As [`Assembler::assemble_residual`].
    ///
    /// # Panics
    /// As [`Assembler::assemble_residual`].
    pub fn assemble_linearisation<E: StrainEnergy>(
        &mut self,
        problem: &MechanicsProblem<E>,
        u: &[f64],
    ) -> Result<()> {
        self.matrix_current = false;
        let geometry = &self.geometry;
        self.summaries
            .par_chunks_mut(BLOCK_CHUNK)
            .zip(self.block_residuals.par_chunks_mut(BLOCK_CHUNK))
            .zip(self.tangents.par_chunks_mut(BLOCK_CHUNK))
            .enumerate()
            .for_each(|(chunk, ((summaries, residuals), tangents))| {
                let first = chunk * BLOCK_CHUNK;
                linearisation_chunk(problem, u, geometry, first, summaries, residuals, tangents);
            });
        self.finish_residual(problem.lattice())
    }

    /// Evaluates energy, residual, point tangents and the sparse tangent matrix at `u`.
    ///
    /// # Errors
    /// As [`Assembler::assemble_residual`].
    ///
    /// # Panics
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
        sum_per_node(
            &self.node_sources,
            &self.block_residuals,
            &mut self.residual,
        );
        self.energy = self
            .element_lanes()
            .map(|(b, k)| self.summaries[b].energy[k])
            .sum();
        Ok(())
    }

    /// `(block, lane)` of every element, in element order.
    fn element_lanes(&self) -> impl Iterator<Item = (usize, usize)> {
        (0..self.n_elements).map(|e| (e / LANES, e % LANES))
    }

    fn check_inversion(&self, lattice: &Lattice) -> Result<()> {
        let bad = self
            .element_lanes()
            .find(|&(b, k)| !(self.summaries[b].min_jacobian[k] > 0.0));
        match bad {
            None => Ok(()),
            Some((b, k)) => {
                let summary = &self.summaries[b];
                let e = LANES * b + k;
                let (i, j) = lattice
                    .grid()
                    .ij(lattice.nearest_corner(e, summary.min_point[k]));
                Err(Error::InvertedElement {
                    jacobian: summary.min_jacobian[k],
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
            self.stiffness = vec![0.0; self.n_elements * ELEMENT_ENTRIES];
        }
        let (geometry, tangents) = (&self.geometry, &self.tangents);
        self.stiffness
            .par_chunks_exact_mut(ELEMENT_ENTRIES)
            .enumerate()
            .with_min_len(64)
            .for_each(|(e, k)| {
                k.fill(0.0);
                let points = &tangents[e / LANES].points;
                for (a, dn) in points.iter().zip(&geometry.grad) {
                    add_stiffness(k, &full_tangent(a, e % LANES), dn, geometry.weight);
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
    /// linearisation (the reference operator of the FFT preconditioner), summed per
    /// lane in element order, then over the lanes.
    pub fn mean_tangent(&self) -> Tangent {
        let mut sum = [[0.0; LANES]; SYMMETRIC_ENTRIES];
        for (b, k) in self.element_lanes() {
            for (s, a) in sum.iter_mut().zip(&self.tangents[b].sum) {
                s[k] += a[k];
            }
        }
        let total = Tangent::from_fn(|r, c| sum[upper_index(r, c)].iter().sum::<f64>());
        total / (self.n_elements * GAUSS_POINTS) as f64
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
    /// `K x = sum_e sum_g w B_g^T A_g B_g x_e` with `B_g x_e = dF` (element blocks in
    /// parallel, each node summed in a fixed order).
    ///
    /// # Panics
    /// If `x` has fewer than two values per node of the lattice.
    pub fn apply_tangent(&mut self, x: &[f64], y: &mut [f64]) {
        let geometry = &self.geometry;
        self.products
            .par_chunks_mut(BLOCK_CHUNK)
            .zip(self.tangents.par_chunks(BLOCK_CHUNK))
            .zip(geometry.block_nodes.par_chunks(BLOCK_CHUNK))
            .for_each(|((out, tangents), nodes)| block_products(x, nodes, tangents, geometry, out));
        sum_per_node(&self.node_sources, &self.products, y);
    }
}

/// `out[2 p + c] = sum of the block values at node_sources[p] + c LANES`: the
/// contributions of the elements touching node `p`, summed in element order (nodes in
/// parallel).
fn sum_per_node(node_sources: &[[usize; 4]], blocks: &[DofLanes], out: &mut [f64]) {
    let flat = blocks.as_flattened().as_flattened();
    out.par_chunks_exact_mut(2)
        .zip(node_sources.par_iter())
        .with_min_len(256)
        .for_each(|(pair, sources)| {
            let mut sum = [0.0; 2];
            for &s in sources {
                let values = &flat[s..=s + LANES];
                sum = [sum[0] + values[0], sum[1] + values[LANES]];
            }
            pair.copy_from_slice(&sum);
        });
}

#[cfg(test)]
mod tests {
    use super::super::kernels::{block_products_narrow, block_products_wide};
    use super::*;
    use crate::constitutive::PaperMaterial;
    use crate::fibres::FibreField;
    use crate::mechanics::synthetic::spiral_potential;
    use crate::mechanics::MechanicsProblem;
    use crate::Grid;

    /// The matrix-free product's AVX-512 and AVX2 versions (the per-CPU choice of
    /// `kernels::block_products`) give the same bits, on a lattice whose last block is
    /// padded.
    #[test]
    fn both_widths_of_the_tangent_product_give_the_same_bits() {
        let g = Grid::try_new(11, 9, 1.0, [0.0; 2]).unwrap();
        let gamma: Vec<f64> = spiral_potential(&g, 80.0, 0.3)
            .iter()
            .map(|v| -0.2 * v)
            .collect();
        let mut problem =
            MechanicsProblem::try_new(g, PaperMaterial::paper(), FibreField::paper()).unwrap();
        problem.set_activation(&gamma).unwrap();
        let n = 2 * g.len();
        let u: Vec<f64> = (0..n).map(|k| 0.3 * ((k as f64) * 0.7).sin()).collect();
        let x: Vec<f64> = (0..n).map(|k| ((k as f64) * 1.3).cos()).collect();
        let mut asm = Assembler::try_new(problem.lattice()).unwrap();
        asm.assemble_linearisation(&problem, &u).unwrap();
        let (nodes, tangents) = (&asm.geometry.block_nodes, &asm.tangents);
        let mut wide = asm.products.clone();
        let mut narrow = asm.products.clone();
        block_products_wide(&x, nodes, tangents, &asm.geometry, &mut wide);
        block_products_narrow(&x, nodes, tangents, &asm.geometry, &mut narrow);
        let bits = |p: &[DofLanes]| -> Vec<u64> {
            p.iter().flatten().flatten().map(|v| v.to_bits()).collect()
        };
        assert!(bits(&wide).iter().any(|&b| b != 0));
        assert_eq!(bits(&wide), bits(&narrow));
    }
}
