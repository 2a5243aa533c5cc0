//! The paper's passive law and volumetric penalty (SPEC §1, paper eq. (26)–(27)).
//!
//! - [`NeoHookean`]: `W(Fe) = mu/2 (Fe : Fe - 2)`, the 2D compressible neo-Hookean energy
//!   of the elastic part (the `- 2` is the 2D form of the usual `- 3`);
//! - [`QuadraticPenalty`]: `U(J) = alpha/2 (J - 1)^2`, a penalty on area change.
//!
//! Units: `mu` and `alpha` are energies per unit reference area (stress units); the
//! paper uses `mu = 2000`, `alpha = 1200`.

use serde::{Deserialize, Serialize};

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
