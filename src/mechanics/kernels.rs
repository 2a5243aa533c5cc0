//! The element loops' kernels: energy, residual, point tangents and the matrix-free
//! tangent product of one block of [`LANES`] elements at a time (the element's algebra
//! is [`super::element`]), compiled per SIMD target with runtime dispatch.

use crate::constitutive::batch::{determinant, lanes, Lanes};
use crate::constitutive::{StrainEnergy, LANES};
use crate::host::{Cpu, Vendor};

use super::element::{
    gather, store_upper_triangle, symmetric_product, DofLanes, PointSums, Q1Square, SymmetricLanes,
    SYMMETRIC_ENTRIES,
};
use super::lattice::{ELEMENT_DOFS, GAUSS_POINTS};
use super::problem::MechanicsProblem;

/// Shape gradients `dN_a/dX_j` at the quadrature points, `[g][a][j]` (the same for every
/// element of the uniform lattice).
pub(super) type ShapeGradients = [[[f64; 2]; 4]; GAUSS_POINTS];

/// What is fixed about the element loops: shape gradients (of the matrix assembly),
/// weight, the corner nodes of every block and the element in corner-sum form.
#[derive(Clone, Debug)]
pub(super) struct Geometry {
    pub(super) grad: ShapeGradients,
    pub(super) weight: f64,
    /// Corner `a` of the element in lane `k` of block `b`: `block_nodes[b][a][k]`.
    pub(super) block_nodes: Vec<[Lanes<usize>; 4]>,
    pub(super) q1: Q1Square,
}

/// What the elements of a block contribute to the energy, and their smallest `J`.
#[derive(Clone, Copy, Debug)]
pub(super) struct BlockSummary {
    /// Energy per element (lane).
    pub(super) energy: Lanes,
    /// Smallest `J` over the Gauss points of each element...
    pub(super) min_jacobian: Lanes,
    /// ... and the Gauss point where it occurs.
    pub(super) min_point: Lanes<usize>,
}

impl Default for BlockSummary {
    fn default() -> Self {
        Self {
            energy: [0.0; LANES],
            min_jacobian: [f64::INFINITY; LANES],
            min_point: [0; LANES],
        }
    }
}

/// The linearisation of a block: `A = dP/dF` (upper triangle) at each Gauss point, and
/// its sum over the Gauss points (for the mean tangent).
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct BlockTangents {
    pub(super) points: [SymmetricLanes; GAUSS_POINTS],
    pub(super) sum: SymmetricLanes,
}

/// [`block_forces`] of the blocks `first..first + out.len()`. Compiled for AVX-512,
/// AVX2 and NEON with runtime dispatch, the energy's evaluation inlined (no fused
/// multiply–adds: every version gives the same bits).
#[cardiomech_simd::dispatch(no_fma)]
pub(super) fn residual_chunk<E: StrainEnergy>(
    problem: &MechanicsProblem<E>,
    u: &[f64],
    geometry: &Geometry,
    first: usize,
    summaries: &mut [BlockSummary],
    residuals: &mut [DofLanes],
) {
    for ((b, s), r) in (first..).zip(summaries).zip(residuals) {
        block_forces(problem, u, geometry, b, s, r, None);
    }
}

/// [`block_forces`] with the point tangents, for the blocks `first..first + out.len()`
/// (compiled as [`residual_chunk`]).
#[cardiomech_simd::dispatch(no_fma)]
pub(super) fn linearisation_chunk<E: StrainEnergy>(
    problem: &MechanicsProblem<E>,
    u: &[f64],
    geometry: &Geometry,
    first: usize,
    summaries: &mut [BlockSummary],
    residuals: &mut [DofLanes],
    tangents: &mut [BlockTangents],
) {
    for (((b, s), r), t) in (first..).zip(summaries).zip(residuals).zip(tangents) {
        block_forces(problem, u, geometry, b, s, r, Some(t));
    }
}

/// Energy, residual and smallest `J` of the elements of block `b` (one per lane) at
/// displacement `u` into `summary` and `residual`; with `tangents`, also `A = dP/dF` at
/// their quadrature points. The energy is evaluated for all lanes at one Gauss point
/// at a time.
#[inline(always)]
pub(super) fn block_forces<E: StrainEnergy>(
    problem: &MechanicsProblem<E>,
    u: &[f64],
    geometry: &Geometry,
    b: usize,
    summary: &mut BlockSummary,
    residual: &mut DofLanes,
    mut tangents: Option<&mut BlockTangents>,
) {
    let ue = gather(u, &geometry.block_nodes[b]);
    let modes = geometry.q1.modes(&ue);
    let (points, energy) = (problem.point_block(b), problem.energy());
    *summary = BlockSummary::default();
    let mut stresses = PointSums::ZERO;
    if let Some(t) = tangents.as_deref_mut() {
        t.sum = [[0.0; LANES]; SYMMETRIC_ENTRIES];
    }
    for (g, at) in points.iter().enumerate() {
        let mut f = Q1Square::gradient(&modes, g);
        for diagonal in [0, 3] {
            f[diagonal] = lanes(|k| f[diagonal][k] + 1.0);
        }
        for (k, &j) in determinant(&f).iter().enumerate() {
            if !(j > summary.min_jacobian[k]) {
                summary.min_jacobian[k] = j;
                summary.min_point[k] = g;
            }
        }
        let (psi, stress) = match tangents.as_deref_mut() {
            Some(t) => {
                let r = energy.evaluate_batch(&f, at);
                store_upper_triangle(&r.tangent, &mut t.points[g], &mut t.sum);
                (r.energy, r.stress)
            }
            None => {
                let r = energy.energy_and_stress_batch(&f, at);
                (r.energy, r.stress)
            }
        };
        let w = geometry.weight;
        summary.energy = lanes(|k| summary.energy[k] + w * psi[k]);
        stresses.add(&stress, g);
    }
    *residual = [[0.0; LANES]; ELEMENT_DOFS];
    geometry.q1.add_nodal_forces(&stresses, residual);
    add_body_force(problem, b, &ue, geometry.weight, summary, residual);
}

/// The body-force terms `- w N_a b_c` of the residual and `- w N_a b_c u_ac` of the
/// energy of block `b` (nothing without a body force).
pub(super) fn add_body_force<E: StrainEnergy>(
    problem: &MechanicsProblem<E>,
    b: usize,
    ue: &DofLanes,
    w: f64,
    summary: &mut BlockSummary,
    residual: &mut DofLanes,
) {
    let lattice = problem.lattice();
    for (k, e) in lattice.block_elements(b).into_iter().enumerate() {
        let Some(force) = problem.body_force(e) else {
            return;
        };
        for (g, bg) in force.iter().enumerate() {
            let n = lattice.shape(g);
            for a in 0..4 {
                for c in 0..2 {
                    residual[2 * a + c][k] -= w * n[a] * bg[c];
                    summary.energy[k] -= w * n[a] * bg[c] * ue[2 * a + c][k];
                }
            }
        }
    }
}

/// [`block_product`] over a chunk of blocks, in the SIMD width that is faster on the
/// host CPU ([`wide_products`]); every width gives the same bits (no fused
/// multiply–adds, the same lane-wise operations).
pub(super) fn block_products(
    x: &[f64],
    nodes: &[[Lanes<usize>; 4]],
    tangents: &[BlockTangents],
    geometry: &Geometry,
    out: &mut [DofLanes],
) {
    if wide_products(Cpu::host()) {
        block_products_wide(x, nodes, tangents, geometry, out);
    } else {
        block_products_narrow(x, nodes, tangents, geometry, out);
    }
}

/// Whether the matrix-free product runs its AVX-512 version (where the CPU has it) or
/// its AVX2 one, by the CPU's identity:
///
/// | CPU | width | why |
/// |---|---|---|
/// | AMD family 26 (0x1A), Zen 5 | AVX-512 | measured on EPYC family 26 model 2 (full 512-bit datapaths): `matrix_free_product/50` 10–25 % faster than AVX2 in two sittings of five interleaved rounds; a whole solve within the VM's noise (`docs/mechanics.md`, "SIMD width per CPU") |
/// | anything else | AVX2 | measured on the project's Intel Xeon: LLVM packs two 4-lane arrays per AVX-512 register with shuffles, slower than the AVX2 code; Zen 4 not measured (it executes 512-bit operations as two 256-bit halves, Agner Fog's tables, so the shuffles would not pay there either) |
fn wide_products(cpu: &Cpu) -> bool {
    cpu.vendor == Vendor::Amd && cpu.family == 0x1A
}

/// [`block_product`] over a chunk of blocks, compiled for AVX-512, AVX2 and NEON with
/// runtime dispatch.
#[cardiomech_simd::dispatch(no_fma)]
pub(super) fn block_products_wide(
    x: &[f64],
    nodes: &[[Lanes<usize>; 4]],
    tangents: &[BlockTangents],
    geometry: &Geometry,
    out: &mut [DofLanes],
) {
    block_products_loop(x, nodes, tangents, geometry, out);
}

/// [`block_product`] over a chunk of blocks, compiled for AVX2 and NEON with runtime
/// dispatch.
#[cardiomech_simd::dispatch(avx2)]
pub(super) fn block_products_narrow(
    x: &[f64],
    nodes: &[[Lanes<usize>; 4]],
    tangents: &[BlockTangents],
    geometry: &Geometry,
    out: &mut [DofLanes],
) {
    block_products_loop(x, nodes, tangents, geometry, out);
}

/// The loop of [`block_products`], inlined into each compiled version.
#[inline(always)]
fn block_products_loop(
    x: &[f64],
    nodes: &[[Lanes<usize>; 4]],
    tangents: &[BlockTangents],
    geometry: &Geometry,
    out: &mut [DofLanes],
) {
    for ((o, t), n) in out.iter_mut().zip(tangents).zip(nodes) {
        block_product(x, n, t, geometry, o);
    }
}

/// `(K_e x_e)_{a c} = sum_g w dN_a/dX_j A_g[(2c + j), (2d + l)] dF_{d l}` with
/// `dF = sum_b x_{b d} dN_b/dX_l`: the elements' part of the matrix-free product, the
/// nodal forces of the stress increments `dP = A dF`, for the elements (lanes) of a
/// block, into `out`.
#[inline(always)]
pub(super) fn block_product(
    x: &[f64],
    nodes: &[Lanes<usize>; 4],
    tangents: &BlockTangents,
    geometry: &Geometry,
    out: &mut DofLanes,
) {
    let modes = geometry.q1.modes(&gather(x, nodes));
    let mut sums = PointSums::ZERO;
    for (g, a) in tangents.points.iter().enumerate() {
        let df = Q1Square::gradient(&modes, g);
        sums.add(&symmetric_product(a, &df), g);
    }
    *out = [[0.0; LANES]; ELEMENT_DOFS];
    geometry.q1.add_nodal_forces(&sums, out);
}
