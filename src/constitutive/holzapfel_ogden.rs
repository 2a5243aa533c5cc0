//! The reduced Holzapfel–Ogden law: an exponential, transversely isotropic passive
//! energy (Holzapfel & Ogden 2009: their fitted myocardium model without the sheet and
//! fibre–sheet terms, i.e. one fibre family, as in the 2D tissue of the paper).
//!
//! In the plane, with `I1 = Fe : Fe` and the fibre invariant `I4 = |Fe n|^2`,
//!
//! ```text
//! W(Fe; n) = a / (2 b) (exp(b (I1 - 2)) - 1)
//!          + a_f / (2 b_f) (exp(b_f (I4 - 1)^2) - 1)   if I4 > 1   (fibres in tension)
//!          + 0                                          if I4 <= 1  (fibres buckle)
//! ```
//!
//! `I1 - 2` is the 2D form of the 3D `I1 - 3`, as in the paper's neo-Hookean law: this is
//! the planar analogue, not a plane-strain or plane-stress reduction of the 3D law. Area
//! change is penalised separately by a [`super::VolumetricEnergy`], as in the paper.
//!
//! # Stress and tangent
//!
//! With `W1(I1)`, `W4(I4)` the two terms, `m = Fe n`, `dI1/dFe = 2 Fe`,
//! `dI4/dFe = 2 m ⊗ n`:
//!
//! ```text
//! P = 2 W1' Fe + 2 W4' m ⊗ n
//! A_ijkl = 2 W1' δ_ik δ_jl + 4 W1'' Fe_ij Fe_kl + 2 W4' δ_ik n_j n_l + 4 W4'' m_i n_j m_k n_l
//! W1' = a/2 e^{b (I1-2)},                W1'' = a b / 2 e^{b (I1-2)}
//! W4' = a_f (I4-1) e^{b_f (I4-1)^2},     W4'' = a_f (1 + 2 b_f (I4-1)^2) e^{b_f (I4-1)^2}
//! ```
//!
//! (`W4' = W4'' = 0` for `I4 <= 1`). The fibre switch keeps `W` and `P` continuous
//! (C1: `W4(1) = W4'(1) = 0`) but the tangent jumps by `4 a_f (m ⊗ n) ⊗ (m ⊗ n)` across
//! `I4 = 1`; Newton still converges, but not quadratically on the switching set.
//!
//! At `Fe = I` the stress is the spherical `P = a I`, exactly like the paper's neo-Hookean
//! `mu I`: the reference state is stress-free up to a pressure, which the incompressibility
//! constraint absorbs (and which is divergence-free on a periodic tissue).
//!
//! The limits `b -> 0` and `b_f -> 0` are allowed and exact: `b = 0` gives the
//! neo-Hookean `a/2 (I1 - 2)`, `b_f = 0` the standard quadratic fibre `a_f/2 (I4 - 1)^2`.

use super::{Mat2, PassiveEnergy, Response, Tangent, Vec2};
use crate::error::{ensure_non_negative, ensure_positive, Result};

/// The reduced (isotropic + one fibre family) Holzapfel–Ogden law; see the
/// [module docs](self) for the formulas.
///
/// Moduli `a`, `a_f` are in stress units (per unit reference area in 2D); exponents
/// `b`, `b_f` are dimensionless.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "HolzapfelOgdenParams")]
pub struct HolzapfelOgden {
    a: f64,
    b: f64,
    a_f: f64,
    b_f: f64,
}

/// Unchecked parameters of [`HolzapfelOgden`], as read from a configuration.
#[derive(serde::Deserialize)]
struct HolzapfelOgdenParams {
    a: f64,
    b: f64,
    a_f: f64,
    b_f: f64,
}

impl TryFrom<HolzapfelOgdenParams> for HolzapfelOgden {
    type Error = crate::Error;

    fn try_from(p: HolzapfelOgdenParams) -> Result<Self> {
        Self::try_new(p.a, p.b, p.a_f, p.b_f)
    }
}

impl HolzapfelOgden {
    /// Passive myocardium, Holzapfel & Ogden (2009), *Phil. Trans. R. Soc. A* 367,
    /// 3445–3475, Table 1 (fit to the shear tests of Dokos et al. 2002), in **kPa**:
    /// `a = 0.059 kPa, b = 8.023, a_f = 18.472 kPa, b_f = 16.026`.
    ///
    /// To use it with the paper's dimensionless moduli (`mu = 2000`), rescale the stress
    /// unit with [`HolzapfelOgden::scaled`], e.g. by `2000 / 0.059` so that the
    /// small-strain shear modulus `a` equals the paper's `mu`.
    pub const MYOCARDIUM_2009: Self = Self {
        a: 0.059,
        b: 8.023,
        a_f: 18.472,
        b_f: 16.026,
    };

    /// The law with matrix modulus `a`, exponent `b`, fibre modulus `a_f` and fibre
    /// exponent `b_f`.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] unless `a > 0`, `b >= 0`, `a_f >= 0`,
    /// `b_f >= 0`, all finite.
    pub fn try_new(a: f64, b: f64, a_f: f64, b_f: f64) -> Result<Self> {
        Ok(Self {
            a: ensure_positive("a", a)?,
            b: ensure_non_negative("b", b)?,
            a_f: ensure_non_negative("a_f", a_f)?,
            b_f: ensure_non_negative("b_f", b_f)?,
        })
    }

    /// The same law in another stress unit: `a` and `a_f` multiplied by `factor`.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] unless `factor` is finite and `> 0`.
    pub fn scaled(self, factor: f64) -> Result<Self> {
        ensure_positive("factor", factor)?;
        Self::try_new(self.a * factor, self.b, self.a_f * factor, self.b_f)
    }

    /// Matrix modulus `a` (small-strain shear modulus of the matrix).
    pub fn a(&self) -> f64 {
        self.a
    }

    /// Matrix exponent `b`.
    pub fn b(&self) -> f64 {
        self.b
    }

    /// Fibre modulus `a_f`.
    pub fn a_f(&self) -> f64 {
        self.a_f
    }

    /// Fibre exponent `b_f`.
    pub fn b_f(&self) -> f64 {
        self.b_f
    }

    /// `(W1, W1', W1'')` of the matrix term at `I1`.
    fn matrix_term(&self, i1: f64) -> [f64; 3] {
        let x = i1 - 2.0;
        let e = (self.b * x).exp();
        let half_a = 0.5 * self.a;
        [
            half_a * x * exprel(self.b * x),
            half_a * e,
            half_a * self.b * e,
        ]
    }

    /// `(W4, W4', W4'')` of the fibre term at `I4`, zero in compression (`I4 <= 1`).
    fn fibre_term(&self, i4: f64) -> [f64; 3] {
        if i4 <= 1.0 {
            return [0.0; 3];
        }
        let x = i4 - 1.0;
        let y = self.b_f * x * x;
        let e = y.exp();
        [
            0.5 * self.a_f * x * x * exprel(y),
            self.a_f * x * e,
            self.a_f * (1.0 + 2.0 * y) * e,
        ]
    }
}

impl PassiveEnergy for HolzapfelOgden {
    fn evaluate(&self, fe: &Mat2, fibre: &Vec2) -> Response {
        let m = fe * fibre;
        let [w1, d1, dd1] = self.matrix_term(fe.norm_squared());
        let [w4, d4, dd4] = self.fibre_term(m.norm_squared());
        let fibre_dir = m * fibre.transpose();
        let stress = 2.0 * d1 * fe + 2.0 * d4 * fibre_dir;
        let tangent = Tangent::from_fn(|r, c| {
            let ((i, j), (k, l)) = ((r / 2, r % 2), (c / 2, c % 2));
            let delta_ik = if i == k { 1.0 } else { 0.0 };
            let delta_jl = if j == l { 1.0 } else { 0.0 };
            2.0 * d1 * delta_ik * delta_jl
                + 4.0 * dd1 * fe[(i, j)] * fe[(k, l)]
                + 2.0 * d4 * delta_ik * fibre[j] * fibre[l]
                + 4.0 * dd4 * fibre_dir[(i, j)] * fibre_dir[(k, l)]
        });
        Response {
            energy: w1 + w4,
            stress,
            tangent,
        }
    }
}

/// `(e^y - 1) / y`, continuous at `y = 0` (so `b = 0` and `b_f = 0` are exact limits).
fn exprel(y: f64) -> f64 {
    if y.abs() < 1e-8 {
        1.0 + 0.5 * y
    } else {
        y.exp_m1() / y
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector4;

    fn law() -> HolzapfelOgden {
        HolzapfelOgden::try_new(1.5, 2.0, 4.0, 3.0).unwrap()
    }

    #[test]
    fn zero_exponents_give_neo_hookean_plus_quadratic_fibre() {
        let ho = HolzapfelOgden::try_new(2.0, 0.0, 3.0, 0.0).unwrap();
        let fe = Mat2::new(1.2, 0.1, -0.05, 0.95);
        let n = Vec2::new(0.8, 0.6);
        let (i1, i4) = (fe.norm_squared(), (fe * n).norm_squared());
        let expected = 2.0 / 2.0 * (i1 - 2.0) + 3.0 / 2.0 * (i4 - 1.0).powi(2);
        assert!(i4 > 1.0);
        assert!((ho.evaluate(&fe, &n).energy - expected).abs() < 1e-14);
    }

    #[test]
    fn fibre_term_is_off_in_compression() {
        let ho = law();
        let isotropic = HolzapfelOgden::try_new(1.5, 2.0, 0.0, 3.0).unwrap();
        let fe = Mat2::new(0.9, 0.05, 0.02, 1.1);
        let n = Vec2::x();
        assert!((fe * n).norm_squared() < 1.0);
        assert_eq!(ho.evaluate(&fe, &n), isotropic.evaluate(&fe, &n));
    }

    #[test]
    fn fibre_switch_is_c1_and_the_tangent_jump_is_the_documented_one() {
        let ho = law();
        let n = Vec2::new(0.6, 0.8);
        // Fe n = lambda R n: fibre stretch lambda, straddling lambda = 1.
        let rot = Mat2::new(0.8, -0.6, 0.6, 0.8);
        let at = |lambda: f64| {
            let fe = rot * (Mat2::identity() + (lambda - 1.0) * n * n.transpose());
            (fe, ho.evaluate(&fe, &n))
        };
        let eps = 1e-9;
        let ((fe, below), (_, above)) = (at(1.0 - eps), at(1.0 + eps));
        assert!((above.energy - below.energy).abs() < 1e-8);
        assert!((above.stress - below.stress).norm() < 1e-7);
        let m = fe * n;
        let h = m * n.transpose();
        let h_flat = Vector4::new(h[(0, 0)], h[(0, 1)], h[(1, 0)], h[(1, 1)]);
        let jump = 4.0 * ho.a_f() * h_flat * h_flat.transpose();
        assert!((above.tangent - below.tangent - jump).norm() < 1e-6);
    }

    #[test]
    fn rejects_bad_parameters() {
        assert!(HolzapfelOgden::try_new(0.0, 1.0, 1.0, 1.0).is_err());
        assert!(HolzapfelOgden::try_new(1.0, -1.0, 1.0, 1.0).is_err());
        assert!(HolzapfelOgden::try_new(1.0, 1.0, f64::NAN, 1.0).is_err());
        assert!(HolzapfelOgden::try_new(1.0, 1.0, 1.0, f64::INFINITY).is_err());
        assert!(HolzapfelOgden::MYOCARDIUM_2009.scaled(-2.0).is_err());
    }

    #[test]
    fn deserialisation_is_validated() {
        let ok = r#"{"a": 0.059, "b": 8.023, "a_f": 18.472, "b_f": 16.026}"#;
        let law: HolzapfelOgden = serde_json::from_str(ok).unwrap();
        assert_eq!(law, HolzapfelOgden::MYOCARDIUM_2009);
        let bad = r#"{"a": -1.0, "b": 8.023, "a_f": 18.472, "b_f": 16.026}"#;
        assert!(serde_json::from_str::<HolzapfelOgden>(bad).is_err());
    }

    #[test]
    fn scaling_multiplies_the_stress() {
        let base = HolzapfelOgden::MYOCARDIUM_2009;
        let scaled = base.scaled(2000.0 / 0.059).unwrap();
        assert!((scaled.a() - 2000.0).abs() < 1e-9);
        let fe = Mat2::new(1.1, 0.0, 0.0, 0.95);
        let ratio = scaled.evaluate(&fe, &Vec2::x()).stress[(0, 0)]
            / base.evaluate(&fe, &Vec2::x()).stress[(0, 0)];
        assert!((ratio - 2000.0 / 0.059).abs() < 1e-6 * ratio);
    }
}
