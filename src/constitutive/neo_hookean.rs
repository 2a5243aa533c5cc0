//! The paper's passive law and volumetric penalty (SPEC §1, paper eq. (26)–(27)).
//!
//! - [`NeoHookean`]: `W(Fe) = mu/2 (Fe : Fe - 2)`, the 2D compressible neo-Hookean energy
//!   of the elastic part (the `- 2` is the 2D form of the usual `- 3`);
//! - [`QuadraticPenalty`]: `U(J) = alpha/2 (J - 1)^2`, a penalty on area change.
//!
//! Units: `mu` and `alpha` are energies per unit reference area (stress units); the
//! paper uses `mu = 2000`, `alpha = 1200`.

use serde::{Deserialize, Serialize};

use super::batch::{
    array, lanes, mat_mul_transposed, ActiveBatch, EnergyStressBatch, Lanes, MatLanes,
    ResponseBatch, VecLanes, LANES,
};
use super::{Mat2, PassiveEnergy, Response, Tangent, Vec2, VolumetricEnergy};
use crate::error::{ensure_positive, Result};

/// 2D neo-Hookean energy `W(Fe) = mu/2 (Fe : Fe - 2)`; `dW/dFe = mu Fe`,
/// `d^2W/dFe^2 = mu I` (isotropic: the fibre direction is ignored).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "NeoHookeanParams")]
pub struct NeoHookean {
    /// Shear modulus `mu` (stress units; paper: 2000).
    pub mu: f64,
}

impl NeoHookean {
    /// A neo-Hookean law with shear modulus `mu`.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] unless `mu` is finite and positive.
    pub fn try_new(mu: f64) -> Result<Self> {
        Ok(Self {
            mu: ensure_positive("mu", mu)?,
        })
    }
}

impl PassiveEnergy for NeoHookean {
    #[inline]
    fn evaluate(&self, fe: &Mat2, _fibre: &Vec2) -> Response {
        Response {
            energy: 0.5 * self.mu * (fe.norm_squared() - 2.0),
            stress: self.mu * fe,
            tangent: self.mu * Tangent::identity(),
        }
    }

    #[inline]
    fn energy_and_stress(&self, fe: &Mat2, _fibre: &Vec2) -> (f64, Mat2) {
        (0.5 * self.mu * (fe.norm_squared() - 2.0), self.mu * fe)
    }

    #[inline(always)]
    fn evaluate_batch(&self, fe: &MatLanes, fibre: &VecLanes) -> ResponseBatch {
        let EnergyStressBatch { energy, stress } = self.energy_and_stress_batch(fe, fibre);
        let mut tangent = [[0.0; LANES]; 16];
        for r in 0..4 {
            tangent[5 * r] = [self.mu; LANES];
        }
        ResponseBatch {
            energy,
            stress,
            tangent,
        }
    }

    #[inline(always)]
    fn energy_and_stress_batch(&self, fe: &MatLanes, _fibre: &VecLanes) -> EnergyStressBatch {
        // Fe : Fe summed in nalgebra's (column-major) order, as `norm_squared`
        let i1: Lanes = lanes(|k| {
            fe[0][k] * fe[0][k] + fe[2][k] * fe[2][k] + fe[1][k] * fe[1][k] + fe[3][k] * fe[3][k]
        });
        EnergyStressBatch {
            energy: lanes(|k| 0.5 * self.mu * (i1[k] - 2.0)),
            stress: array(|e| lanes(|k| self.mu * fe[e][k])),
        }
    }

    /// The closed form `Jo W(F G)`, `mu Jo F G G^T`, `mu Jo (I ⊗ G G^T)`: the tangent's
    /// blocks `(r, k)` are `mu Jo δ_rk G G^T` (`C = mu I` pulled back).
    #[inline(always)]
    fn pulled_back_batch(&self, f: &MatLanes, active: &ActiveBatch) -> ResponseBatch {
        let EnergyStressBatch { energy, stress } =
            self.pulled_back_energy_and_stress_batch(f, active);
        let g = &active.fo_inverse;
        let ggt = mat_mul_transposed(g, g);
        let mut tangent = [[0.0; LANES]; 16];
        for r in 0..2 {
            for (e, block) in ggt.iter().enumerate() {
                tangent[4 * (2 * r + e / 2) + 2 * r + e % 2] =
                    lanes(|k| self.mu * active.jo[k] * block[k]);
            }
        }
        ResponseBatch {
            energy,
            stress,
            tangent,
        }
    }
}

/// Quadratic volumetric penalty `U(J) = alpha/2 (J - 1)^2`, `U' = alpha (J - 1)`,
/// `U'' = alpha`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "QuadraticPenaltyParams")]
pub struct QuadraticPenalty {
    /// Penalty modulus `alpha` (stress units; paper: 1200).
    pub alpha: f64,
}

impl QuadraticPenalty {
    /// A penalty with modulus `alpha`.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] unless `alpha` is finite and positive.
    pub fn try_new(alpha: f64) -> Result<Self> {
        Ok(Self {
            alpha: ensure_positive("alpha", alpha)?,
        })
    }
}

impl VolumetricEnergy for QuadraticPenalty {
    #[inline]
    fn evaluate(&self, j: f64) -> (f64, f64, f64) {
        let d = j - 1.0;
        (0.5 * self.alpha * d * d, self.alpha * d, self.alpha)
    }
}

/// Unchecked [`NeoHookean`] parameters, as read from a configuration.
#[derive(Deserialize)]
struct NeoHookeanParams {
    mu: f64,
}

impl TryFrom<NeoHookeanParams> for NeoHookean {
    type Error = crate::Error;

    fn try_from(p: NeoHookeanParams) -> Result<Self> {
        Self::try_new(p.mu)
    }
}

/// Unchecked [`QuadraticPenalty`] parameters, as read from a configuration.
#[derive(Deserialize)]
struct QuadraticPenaltyParams {
    alpha: f64,
}

impl TryFrom<QuadraticPenaltyParams> for QuadraticPenalty {
    type Error = crate::Error;

    fn try_from(p: QuadraticPenaltyParams) -> Result<Self> {
        Self::try_new(p.alpha)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deserialising_validates_the_moduli() {
        let ok: NeoHookean = serde_json::from_str(r#"{"mu": 2000.0}"#).unwrap();
        assert_eq!(ok.mu, 2000.0);
        assert!(serde_json::from_str::<NeoHookean>(r#"{"mu": -1.0}"#).is_err());
        assert!(serde_json::from_str::<QuadraticPenalty>(r#"{"alpha": 0.0}"#).is_err());
    }
}
