//! The pseudo-ECG: the unipolar extracellular potential an electrode above the sheet
//! records, on the rigid or the deformed tissue.
//!
//! At an electrode `e = (ex, ey, ez)` (`ez`: its height above the sheet),
//!
//! `phi(e) = - ∫ (D grad_x V) · grad_x (1 / r) da`,  `r = |x - e|`,
//!
//! over the tissue in its current configuration (Gima & Rudy, Circ. Res. 90 (2002) 889,
//! eq. 1, with the conductivity `D` for the intracellular one and the constant
//! `a^2 / (4 sigma_e)` set to 1: potential units of `V` times length). With `x = X + u(X)`,
//! `grad_x V = F^-T Grad V` and `da = J dA`, on the reference grid
//!
//! `phi(e) = sum over nodes h^2 J (D F^-T Grad V) · (x - e) / r^3`,
//!
//! with `Grad V` by centred differences ([`crate::fd::gradient`]) and `grad_x(1/r) =
//! -(x - e) / r^3` exact. In the reference configuration `F = I`, `x = X`. The sheet is
//! the grid's one period `[x0, x0 + Lx) x [y0, y0 + Ly)`: the electrode sees no
//! periodic images.

use std::path::Path;

use rayon::prelude::*;

use crate::conduction::{Conductivity, FibreField};
use crate::constitutive::Mat2;
use crate::error::{ensure_finite, Error, Result};
use crate::grid::Grid;
use crate::io::Checkpoint;
use crate::transfer::Deformation;

/// Which configuration of the tissue a run's ECG sees (`[output] ecg_configuration`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EcgConfiguration {
    /// The deformed tissue: it moves under the electrodes.
    #[default]
    Deformed,
    /// The reference configuration, as if the tissue were rigid.
    Reference,
}

/// Where the tissue is when the ECG is taken.
#[derive(Clone, Copy, Debug)]
pub enum Placement<'a> {
    /// The reference (undeformed) configuration.
    Reference,
    /// The deformed configuration: the deformation at the electrical nodes and the
    /// displacement there, interleaved `[u_X, u_Y]` per node.
    Deformed {
        /// `F`, `J` at the nodes.
        deformation: &'a Deformation,
        /// `u` at the nodes, interleaved.
        displacement: &'a [f64],
    },
}

/// The pseudo-ECG at a set of electrodes (plan once: owns the gradient buffers),
/// recorded sample by sample.
#[derive(Clone, Debug)]
pub struct PseudoEcg {
    grid: Grid,
    electrodes: Vec<[f64; 3]>,
    conductivity: Conductivity,
    fibres: FibreField,
    gx: Vec<f64>,
    gy: Vec<f64>,
    /// `[t, phi_0, phi_1, ...]` per sample.
    rows: Vec<Vec<f64>>,
}

impl PseudoEcg {
    /// The ECG on `grid` at `electrodes` (`[x, y, z]`, `z > 0` the height above the
    /// sheet), with the spatial conductivity `conductivity` along `fibres`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a non-finite coordinate or a height `<= 0` (named
    /// `electrodes`), invalid conductivities; fibres of another grid.
    pub fn try_new(
        grid: Grid,
        electrodes: Vec<[f64; 3]>,
        conductivity: Conductivity,
        fibres: FibreField,
    ) -> Result<Self> {
        for e in &electrodes {
            e.iter()
                .try_for_each(|&c| ensure_finite("electrodes", c).map(drop))?;
            if e[2] <= 0.0 {
                return Err(Error::InvalidParameter {
                    name: "electrodes",
                    value: e[2],
                    reason: "an electrode's height z above the sheet must be > 0",
                });
            }
        }
        conductivity.validate()?;
        fibres.check_grid(&grid)?;
        Ok(Self {
            grid,
            electrodes,
            conductivity,
            fibres,
            gx: grid.zeros(),
            gy: grid.zeros(),
            rows: Vec::new(),
        })
    }

    /// The electrodes.
    pub fn electrodes(&self) -> &[[f64; 3]] {
        &self.electrodes
    }

    /// `phi` at every electrode for the potential `v` with the tissue at `placement`.
    /// Rows are summed in parallel and their sums added in row order, so the result
    /// does not depend on the thread count.
    ///
    /// # Errors
    /// [`Error::ShapeMismatch`] for fields that do not fit the grid.
    pub fn potentials(&mut self, v: &[f64], placement: Placement<'_>) -> Result<Vec<f64>> {
        crate::fd::gradient(&self.grid, v, &mut self.gx, &mut self.gy)?;
        if let Placement::Deformed {
            deformation,
            displacement,
        } = placement
        {
            if deformation.grid() != &self.grid {
                return Err(Error::ShapeMismatch {
                    what: "ECG deformation",
                    expected: format!("{:?}", self.grid),
                    found: format!("{:?}", deformation.grid()),
                });
            }
            crate::error::ensure_counts([(
                "ECG displacement",
                2 * self.grid.len(),
                displacement.len(),
            )])?;
        }
        let (g, ne) = (self.grid, self.electrodes.len());
        let rows: Vec<Vec<f64>> = (0..g.ny())
            .into_par_iter()
            .map_init(
                || RowScratch::new(g.nx()),
                |scratch, j| self.row_sums(j, placement, scratch),
            )
            .collect();
        let mut phi = vec![0.0; ne];
        for row in rows {
            phi.iter_mut().zip(row).for_each(|(p, r)| *p += r);
        }
        Ok(phi)
    }

    /// The sums over row `j` of `h^2 J (D F^-T Grad V) · (x - e) / r^3`, per electrode,
    /// with the row's positions and fluxes in `scratch`.
    fn row_sums(&self, j: usize, placement: Placement<'_>, scratch: &mut RowScratch) -> Vec<f64> {
        let g = self.grid;
        let row = j * g.nx()..(j + 1) * g.nx();
        let (gx, gy) = (&self.gx[row.clone()], &self.gy[row.clone()]);
        let RowScratch { x, y, qx, qy } = scratch;
        match placement {
            Placement::Reference => {
                node_positions(g.coords(0, j), g.h(), None, x, y);
                qx.copy_from_slice(gx);
                qy.copy_from_slice(gy);
            }
            Placement::Deformed {
                deformation,
                displacement,
            } => {
                let u = &displacement[2 * row.start..2 * row.end];
                node_positions(g.coords(0, j), g.h(), Some(u), x, y);
                let f = |r, c| &deformation.component(r, c)[row.clone()];
                adjugate_fluxes([f(0, 0), f(0, 1), f(1, 0), f(1, 1)], gx, gy, qx, qy);
            }
        }
        self.apply_conductivity(row.start, placement, qx, qy);
        let area = g.cell_area();
        self.electrodes
            .iter()
            .map(|&e| area * electrode_sum(x, y, qx, qy, e))
            .collect()
    }

    /// `q <- D q` along the row starting at node `start`: a constant `D` for a fixed
    /// conductivity, `D(F)` node by node for one that follows the fibres.
    fn apply_conductivity(
        &self,
        start: usize,
        placement: Placement<'_>,
        qx: &mut [f64],
        qy: &mut [f64],
    ) {
        let tensor = |k: usize| {
            let f = match placement {
                Placement::Reference => Mat2::identity(),
                Placement::Deformed { deformation, .. } => deformation.at(k),
            };
            self.conductivity.spatial(&f, &self.fibres.at(k))
        };
        if let Conductivity::Fixed { dxx, dyy } = self.conductivity {
            qx.iter_mut().for_each(|q| *q *= dxx);
            qy.iter_mut().for_each(|q| *q *= dyy);
            return;
        }
        for (i, (a, b)) in qx.iter_mut().zip(qy.iter_mut()).enumerate() {
            let d = tensor(start + i);
            (*a, *b) = (d.xx * *a + d.xy * *b, d.xy * *a + d.yy * *b);
        }
    }

    /// Records `phi` at time `t` (see [`PseudoEcg::potentials`]).
    ///
    /// # Errors
    /// As [`PseudoEcg::potentials`].
    pub fn record(&mut self, t: f64, v: &[f64], placement: Placement<'_>) -> Result<()> {
        let mut row = vec![t];
        row.extend(self.potentials(v, placement)?);
        self.rows.push(row);
        Ok(())
    }

    /// `[t, phi_0, phi_1, ...]` per recorded sample (the rows of `ecg.csv`).
    pub fn rows(&self) -> &[Vec<f64>] {
        &self.rows
    }

    /// Adds the recorded rows to `chk` (array `ecg_rows`).
    pub fn save(&self, chk: Checkpoint) -> Checkpoint {
        chk.with_array(ROWS, self.rows.concat())
    }

    /// Restores the rows [`PseudoEcg::save`] stored in `chk` (read from `path`).
    ///
    /// # Errors
    /// [`Error::Format`] if the array is missing or not whole rows.
    pub fn restore(&mut self, chk: &Checkpoint, path: &Path) -> Result<()> {
        let data = chk.array(ROWS)?;
        let width = 1 + self.electrodes.len();
        if !data.len().is_multiple_of(width) {
            return Err(Error::format(
                path,
                format!("{ROWS} is not whole rows of {width}"),
            ));
        }
        self.rows = data.chunks(width).map(<[f64]>::to_vec).collect();
        Ok(())
    }
}

/// The positions of a row's nodes, `x = X + u_X`, `y = Y + u_Y`, from the first node's
/// reference position `origin`, the spacing `h` and the row's interleaved displacement
/// `u` (`None`: the reference configuration).
#[cardiomech_simd::dispatch(no_fma)]
fn node_positions(origin: [f64; 2], h: f64, u: Option<&[f64]>, x: &mut [f64], y: &mut [f64]) {
    let [x0, y0] = origin;
    x.iter_mut()
        .enumerate()
        .for_each(|(i, x)| *x = x0 + i as f64 * h);
    y.fill(y0);
    if let Some(u) = u {
        for ((x, y), u) in x.iter_mut().zip(y.iter_mut()).zip(u.chunks_exact(2)) {
            *x += u[0];
            *y += u[1];
        }
    }
}

/// `q = J F^-T Grad V = adj(F)^T Grad V` along a row, `adj(F)^T = [[F22, -F21], [-F12,
/// F11]]`, from the row's `f = [F11, F12, F21, F22]` and `Grad V = (gx, gy)`.
#[cardiomech_simd::dispatch(no_fma)]
fn adjugate_fluxes(f: [&[f64]; 4], gx: &[f64], gy: &[f64], qx: &mut [f64], qy: &mut [f64]) {
    let [f11, f12, f21, f22] = f;
    for i in 0..qx.len() {
        qx[i] = f22[i] * gx[i] - f21[i] * gy[i];
        qy[i] = -f12[i] * gx[i] + f11[i] * gy[i];
    }
}

/// One row's node positions `x`, `y` and fluxes `qx`, `qy` (the summands of
/// [`PseudoEcg::row_sums`]), kept per parallel task so that no row allocates them.
struct RowScratch {
    x: Vec<f64>,
    y: Vec<f64>,
    qx: Vec<f64>,
    qy: Vec<f64>,
}

impl RowScratch {
    fn new(nx: usize) -> Self {
        let row = || vec![0.0; nx];
        Self {
            x: row(),
            y: row(),
            qx: row(),
            qy: row(),
        }
    }
}

/// Name of the ECG's array in a checkpoint.
pub const ROWS: &str = "ecg_rows";

/// `sum_i (qx_i dx_i + qy_i dy_i) / r_i^3` with `d = x_i - e`, `r^2 = dx^2 + dy^2 + ez^2`,
/// in eight lanes summed in a fixed order: the same bits on every CPU and variant (no
/// fused multiply-add), vectorised where the CPU allows.
#[cardiomech_simd::dispatch]
fn electrode_sum(x: &[f64], y: &[f64], qx: &[f64], qy: &[f64], e: [f64; 3]) -> f64 {
    const LANES: usize = 8;
    let z2 = e[2] * e[2];
    let term = |x: f64, y: f64, qx: f64, qy: f64| {
        let (dx, dy) = (x - e[0], y - e[1]);
        let r2 = dx * dx + dy * dy + z2;
        (qx * dx + qy * dy) / (r2 * r2.sqrt())
    };
    fn chunks(f: &[f64]) -> std::slice::ChunksExact<'_, f64> {
        f.chunks_exact(LANES)
    }
    let mut lanes = [0.0; LANES];
    for (((x, y), qx), qy) in chunks(x).zip(chunks(y)).zip(chunks(qx)).zip(chunks(qy)) {
        for l in 0..LANES {
            lanes[l] += term(x[l], y[l], qx[l], qy[l]);
        }
    }
    let tail: f64 = chunks(x)
        .remainder()
        .iter()
        .zip(chunks(y).remainder())
        .zip(chunks(qx).remainder())
        .zip(chunks(qy).remainder())
        .map(|(((&x, &y), &qx), &qy)| (x, y, qx, qy))
        .map(|(x, y, qx, qy)| term(x, y, qx, qy))
        .sum();
    lanes.iter().sum::<f64>() + tail
}
