//! The active-strain composition `Psi(F; Fo) = Jo W(F Fo^-1) + U(J)` (SPEC §1, paper
//! eq. (26)–(27)) of any passive law `W` and any volumetric energy `U`.
//!
//! # Derivation of stress and tangent
//!
//! Write `G = Fo^-1`, `Jo = det Fo`, `Fe = F G`, `J = det F`, `S = dW/dFe`,
//! `C = d^2W/dFe^2` (4x4, row-major flattening `vec(F) = [F11, F12, F21, F22]`, see
//! [`crate::constitutive`]).
//!
//! - `Fe` is linear in `F`: `vec(dF G) = M vec(dF)` with `M[(2c+d), (2k+l)] = δ_ck G_ld`.
//! - `dJ/dF = cof F = J F^-T` and in 2D `cof F = [[F22, -F21], [-F12, F11]]` is linear in
//!   `F`: `vec(d cof F) = D vec(dF)` with the constant matrix `D` whose only non-zeros are
//!   `D[0,3] = D[3,0] = 1`, `D[1,2] = D[2,1] = -1`.
//!
//! Hence, by the chain rule,
//!
//! ```text
//! P = dPsi/dF = Jo M^T vec(S) + U'(J) cof F        = Jo S Fo^-T + U'(J) J F^-T
//! A = dP/dF   = Jo M^T C M + U''(J) vec(cof F) vec(cof F)^T + U'(J) D
//! ```
//!
//! `A` is symmetric whenever `C` is (hyperelasticity). The fibre direction handed to `W`
//! is the image of the reference fibre in the intermediate configuration,
//! `Fo n / |Fo n|` (equal to `n` for the paper's `Fo = I + gamma n ⊗ n`).

use super::batch::{
    array, determinant, lanes, EnergyStressBatch, Lanes, MatLanes, PointBatch, ResponseBatch,
    TangentLanes, LANES,
};
use super::{
    Mat2, MaterialPoint, PassiveEnergy, Response, StrainEnergy, Tangent, Vec2, VolumetricEnergy,
};
use crate::constitutive::neo_hookean::{NeoHookean, QuadraticPenalty};
use crate::error::Result;

/// `Psi(F; Fo) = Jo W(F Fo^-1) + U(det F)` for a passive law `W` and a volumetric
/// energy `U` (paper eq. (26)–(27); `Jo` multiplies `W` only, as in (27)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActiveStrain<W: PassiveEnergy, U: VolumetricEnergy> {
    /// Passive energy of the elastic part `Fe = F Fo^-1`.
    pub passive: W,
    /// Volumetric energy of the total `J = det F`.
    pub volumetric: U,
}

/// The paper's material: active-strain neo-Hookean with a quadratic penalty.
pub type PaperMaterial = ActiveStrain<NeoHookean, QuadraticPenalty>;

impl<W: PassiveEnergy, U: VolumetricEnergy> ActiveStrain<W, U> {
    /// Composes `passive` and `volumetric`.
    pub fn new(passive: W, volumetric: U) -> Self {
        Self {
            passive,
            volumetric,
        }
    }
}

impl PaperMaterial {
    /// Shear modulus of the paper (SPEC §2).
    pub const PAPER_MU: f64 = 2000.0;
    /// Penalty modulus of the paper (SPEC §2).
    pub const PAPER_ALPHA: f64 = 1200.0;

    /// Neo-Hookean (`mu`) plus quadratic penalty (`alpha`), both in stress units.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] unless both are finite and positive.
    pub fn neo_hookean(mu: f64, alpha: f64) -> Result<Self> {
        Ok(Self::new(
            NeoHookean::try_new(mu)?,
            QuadraticPenalty::try_new(alpha)?,
        ))
    }

    /// The paper's material, `mu = 2000`, `alpha = 1200`.
    pub fn paper() -> Self {
        Self::new(
            NeoHookean { mu: Self::PAPER_MU },
            QuadraticPenalty {
                alpha: Self::PAPER_ALPHA,
            },
        )
    }
}

/// The 2x2 block `(r, c)` of a tangent: entries `(2r + i, 2c + j)`.
#[inline]
fn block(t: &Tangent, r: usize, c: usize) -> Mat2 {
    Mat2::new(
        t[(2 * r, 2 * c)],
        t[(2 * r, 2 * c + 1)],
        t[(2 * r + 1, 2 * c)],
        t[(2 * r + 1, 2 * c + 1)],
    )
}

/// `Jo M^T C M` in blocks: with `M = blockdiag(G^T, G^T)` (`vec(X G) = M vec(X)` for the
/// row-major flattening), block `(c, k)` is `Jo G C_ck G^T`.
#[inline]
fn pulled_back_tangent(c: &Tangent, g: &Mat2, jo: f64) -> Tangent {
    let (jg, gt) = (jo * g, g.transpose());
    let mut out = Tangent::zeros();
    for r in 0..2 {
        for k in 0..2 {
            let b = jg * block(c, r, k) * gt;
            out[(2 * r, 2 * k)] = b[(0, 0)];
            out[(2 * r, 2 * k + 1)] = b[(0, 1)];
            out[(2 * r + 1, 2 * k)] = b[(1, 0)];
            out[(2 * r + 1, 2 * k + 1)] = b[(1, 1)];
        }
    }
    out
}

/// `cof F = [[F22, -F21], [-F12, F11]] = J F^-T`.
#[inline]
fn cofactor(f: &Mat2) -> Mat2 {
    Mat2::new(f[(1, 1)], -f[(1, 0)], -f[(0, 1)], f[(0, 0)])
}

/// Adds the volumetric tangent `U'' vec(cof F) vec(cof F)^T + U' D` to `a`, where
/// `D = d vec(cof F) / d vec(F)` has the non-zeros `D[0,3] = D[3,0] = 1`,
/// `D[1,2] = D[2,1] = -1`.
#[inline]
fn add_volumetric_tangent(a: &mut Tangent, cof: &Mat2, du: f64, d2u: f64) {
    let v = [cof[(0, 0)], cof[(0, 1)], cof[(1, 0)], cof[(1, 1)]];
    for r in 0..4 {
        for c in 0..4 {
            a[(r, c)] += d2u * v[r] * v[c];
        }
    }
    a[(0, 3)] += du;
    a[(3, 0)] += du;
    a[(1, 2)] -= du;
    a[(2, 1)] -= du;
}

/// The parts of the active deformation a material point needs: `G = Fo^-1`, `Jo` and
/// the fibre direction `Fo n / |Fo n|` in the intermediate configuration.
struct ActivePart {
    g: Mat2,
    jo: f64,
    fibre: Vec2,
}

impl ActivePart {
    #[inline]
    fn of(at: &MaterialPoint) -> Self {
        // Fo is invertible for admissible activations (Jo > 0); a singular Fo yields
        // non-finite values that the solver reports as a non-finite residual.
        let jo = at.fo.determinant();
        let g = Mat2::new(at.fo[(1, 1)], -at.fo[(0, 1)], -at.fo[(1, 0)], at.fo[(0, 0)]) / jo;
        let fibre = at.fo * at.fibre;
        Self {
            g,
            jo,
            fibre: fibre / fibre.norm(),
        }
    }
}

/// [`cofactor`] per lane.
#[inline(always)]
fn cofactor_lanes(f: &MatLanes) -> MatLanes {
    [f[3], lanes(|k| -f[2][k]), lanes(|k| -f[1][k]), f[0]]
}

/// [`add_volumetric_tangent`] per lane.
#[inline(always)]
fn add_volumetric_tangent_lanes(a: &mut TangentLanes, cof: &MatLanes, du: &Lanes, d2u: &Lanes) {
    for r in 0..4 {
        for c in 0..4 {
            let (ar, vr, vc) = (&mut a[4 * r + c], &cof[r], &cof[c]);
            *ar = lanes(|k| ar[k] + d2u[k] * vr[k] * vc[k]);
        }
    }
    // D: +1 at (0, 3) and (3, 0), -1 at (1, 2) and (2, 1)
    for entry in [3, 12] {
        a[entry] = lanes(|k| a[entry][k] + du[k]);
    }
    for entry in [6, 9] {
        a[entry] = lanes(|k| a[entry][k] - du[k]);
    }
}

/// `P_passive + U' cof F` per lane: the stress of the composition.
#[inline(always)]
fn add_volumetric_stress(pulled: &MatLanes, du: &Lanes, cof: &MatLanes) -> MatLanes {
    array(|e| lanes(|k| pulled[e][k] + du[k] * cof[e][k]))
}

impl<W: PassiveEnergy, U: VolumetricEnergy> ActiveStrain<W, U> {
    /// `(U, U', U'')` at `J = det F`, per lane.
    #[inline(always)]
    fn volumetric_lanes(&self, f: &MatLanes) -> [Lanes; 3] {
        let j = determinant(f);
        let mut out = [[0.0; LANES]; 3];
        for k in 0..LANES {
            let (u, du, d2u) = self.volumetric.evaluate(j[k]);
            (out[0][k], out[1][k], out[2][k]) = (u, du, d2u);
        }
        out
    }
}

impl<W: PassiveEnergy, U: VolumetricEnergy> StrainEnergy for ActiveStrain<W, U> {
    // inlined into the mechanics' per-target element loops
    #[inline(always)]
    fn evaluate(&self, f: &Mat2, at: &MaterialPoint) -> Response {
        let ActivePart { g, jo, fibre } = ActivePart::of(at);
        let passive = self.passive.evaluate(&(f * g), &fibre);
        let (u, du, d2u) = self.volumetric.evaluate(f.determinant());
        let cof = cofactor(f);
        let mut tangent = pulled_back_tangent(&passive.tangent, &g, jo);
        add_volumetric_tangent(&mut tangent, &cof, du, d2u);
        Response {
            energy: jo * passive.energy + u,
            stress: jo * passive.stress * g.transpose() + du * cof,
            tangent,
        }
    }

    #[inline(always)]
    fn energy_and_stress(&self, f: &Mat2, at: &MaterialPoint) -> (f64, Mat2) {
        let ActivePart { g, jo, fibre } = ActivePart::of(at);
        let (w, s) = self.passive.energy_and_stress(&(f * g), &fibre);
        let (u, du, _) = self.volumetric.evaluate(f.determinant());
        (jo * w + u, jo * s * g.transpose() + du * cofactor(f))
    }

    /// The composition lane by lane: the passive law's pulled-back batch at the
    /// precomputed active parts, and the volumetric terms (the formulas of `evaluate`).
    #[inline(always)]
    fn evaluate_batch(&self, f: &MatLanes, at: &PointBatch) -> ResponseBatch {
        let passive = self.passive.pulled_back_batch(f, &at.active);
        let [u, du, d2u] = self.volumetric_lanes(f);
        let cof = cofactor_lanes(f);
        let mut tangent = passive.tangent;
        add_volumetric_tangent_lanes(&mut tangent, &cof, &du, &d2u);
        ResponseBatch {
            energy: lanes(|k| passive.energy[k] + u[k]),
            stress: add_volumetric_stress(&passive.stress, &du, &cof),
            tangent,
        }
    }

    #[inline(always)]
    fn energy_and_stress_batch(&self, f: &MatLanes, at: &PointBatch) -> EnergyStressBatch {
        let passive = self
            .passive
            .pulled_back_energy_and_stress_batch(f, &at.active);
        let [u, du, _] = self.volumetric_lanes(f);
        EnergyStressBatch {
            energy: lanes(|k| passive.energy[k] + u[k]),
            stress: add_volumetric_stress(&passive.stress, &du, &cofactor_lanes(f)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::active_deformation;

    fn points() -> Vec<(Mat2, MaterialPoint)> {
        let n = Vec2::new(0.6, 0.8);
        let f = |a, b, c, d| Mat2::new(a, b, c, d);
        vec![
            (f(1.0, 0.0, 0.0, 1.0), MaterialPoint::passive(n)),
            (
                f(1.1, 0.2, -0.1, 0.9),
                MaterialPoint {
                    fo: active_deformation(-0.2, &Vec2::new(1.0, 0.0)),
                    fibre: Vec2::new(1.0, 0.0),
                },
            ),
            (
                f(0.8, -0.3, 0.25, 1.2),
                MaterialPoint {
                    fo: active_deformation(-0.35, &n),
                    fibre: n,
                },
            ),
        ]
    }

    fn unit(k: usize) -> Mat2 {
        let mut e = Mat2::zeros();
        e[(k / 2, k % 2)] = 1.0;
        e
    }

    #[test]
    fn stress_is_the_derivative_of_the_energy() {
        let psi = PaperMaterial::paper();
        let eps = 1e-6;
        for (f, at) in points() {
            let p = psi.stress(&f, &at);
            for k in 0..4 {
                let fd = (psi.energy(&(f + eps * unit(k)), &at)
                    - psi.energy(&(f - eps * unit(k)), &at))
                    / (2.0 * eps);
                let exact = p[(k / 2, k % 2)];
                assert!(
                    (fd - exact).abs() <= 1e-6 * (1.0 + exact.abs()),
                    "{fd} {exact}"
                );
            }
        }
    }

    #[test]
    fn tangent_is_the_derivative_of_the_stress() {
        let psi = PaperMaterial::paper();
        let eps = 1e-6;
        for (f, at) in points() {
            let a = psi.tangent(&f, &at);
            assert!((a - a.transpose()).norm() <= 1e-9 * a.norm());
            for l in 0..4 {
                let dp = (psi.stress(&(f + eps * unit(l)), &at)
                    - psi.stress(&(f - eps * unit(l)), &at))
                    / (2.0 * eps);
                for k in 0..4 {
                    let fd = dp[(k / 2, k % 2)];
                    let exact = a[(k, l)];
                    assert!(
                        (fd - exact).abs() <= 1e-5 * (1.0 + exact.abs()),
                        "{fd} {exact}"
                    );
                }
            }
        }
    }

    #[test]
    fn matches_the_closed_form_of_the_paper() {
        // SPEC §1: P = mu Jo F Fo^-1 Fo^-T + alpha J (J - 1) F^-T
        let (mu, alpha) = (PaperMaterial::PAPER_MU, PaperMaterial::PAPER_ALPHA);
        let psi = PaperMaterial::paper();
        for (f, at) in points() {
            let jo = at.fo.determinant();
            let g = at.fo.try_inverse().unwrap();
            let j = f.determinant();
            let expected = mu * jo * f * g * g.transpose()
                + alpha * j * (j - 1.0) * f.try_inverse().unwrap().transpose();
            assert!((psi.stress(&f, &at) - expected).norm() <= 1e-10 * expected.norm());
        }
    }

    #[test]
    fn the_active_deformation_costs_no_passive_energy() {
        // at F = Fo the elastic part is the identity: W(I) = 0, so Psi = U(Jo), and the
        // stress is the uniform Jo (mu + U'(Jo)) Fo^-T (divergence free under uniform
        // activation, hence u = 0 is an equilibrium).
        let psi = PaperMaterial::paper();
        let n = Vec2::new(1.0, 0.0);
        for gamma in [-0.4, -0.1, 0.0, 0.2] {
            let at = MaterialPoint {
                fo: active_deformation(gamma, &n),
                fibre: n,
            };
            let jo = 1.0 + gamma;
            let r = psi.evaluate(&at.fo, &at);
            let alpha = PaperMaterial::PAPER_ALPHA;
            assert!((r.energy - 0.5 * alpha * gamma * gamma).abs() < 1e-9);
            let expected = jo
                * (PaperMaterial::PAPER_MU + alpha * gamma)
                * at.fo.try_inverse().unwrap().transpose();
            assert!((r.stress - expected).norm() < 1e-9);
        }
    }
}
