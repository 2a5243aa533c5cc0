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
            .map(|j| self.row_sums(j, placement))
            .collect();
        let mut phi = vec![0.0; ne];
        for row in rows {
            phi.iter_mut().zip(row).for_each(|(p, r)| *p += r);
        }
        Ok(phi)
    }

    /// The sums over row `j` of `h^2 J (D F^-T Grad V) · (x - e) / r^3`, per electrode.
    fn row_sums(&self, j: usize, placement: Placement<'_>) -> Vec<f64> {
        let (g, nx) = (self.grid, self.grid.nx());
        let mut x = vec![0.0; nx];
        let mut y = vec![0.0; nx];
        let mut fx = vec![0.0; nx];
        let mut fy = vec![0.0; nx];
        for i in 0..nx {
            let k = g.idx(i, j);
            let (at, flux) = self.node(k, g.coords(i, j), placement);
            (x[i], y[i], fx[i], fy[i]) = (at[0], at[1], flux[0], flux[1]);
        }
        self.electrodes
            .iter()
            .map(|e| {
                let z2 = e[2] * e[2];
                let mut sum = 0.0;
                for i in 0..nx {
                    let (dx, dy) = (x[i] - e[0], y[i] - e[1]);
                    let r2 = dx * dx + dy * dy + z2;
                    sum += (fx[i] * dx + fy[i] * dy) / (r2 * r2.sqrt());
                }
                sum * g.cell_area()
            })
            .collect()
    }

    /// The position `x` of node `k` (reference position `at`) and `J D F^-T Grad V` there.
    #[inline]
    fn node(&self, k: usize, at: [f64; 2], placement: Placement<'_>) -> ([f64; 2], [f64; 2]) {
        let grad = [self.gx[k], self.gy[k]];
        let (f, x) = match placement {
            Placement::Reference => (Mat2::identity(), at),
            Placement::Deformed {
                deformation,
                displacement,
            } => (
                deformation.at(k),
                [at[0] + displacement[2 * k], at[1] + displacement[2 * k + 1]],
            ),
        };
        let d = self.conductivity.spatial(&f, &self.fibres.at(k));
        // J F^-T = adj(F)^T = [[F22, -F21], [-F12, F11]]
        let q = [
            f[(1, 1)] * grad[0] - f[(1, 0)] * grad[1],
            -f[(0, 1)] * grad[0] + f[(0, 0)] * grad[1],
        ];
        (x, [d.xx * q[0] + d.xy * q[1], d.xy * q[0] + d.yy * q[1]])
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

/// Name of the ECG's array in a checkpoint.
pub const ROWS: &str = "ecg_rows";
