//! The structure-of-arrays batch evaluation of the strain energies
//! (`StrainEnergy::evaluate_batch`, `energy_and_stress_batch`) against the per-point
//! `evaluate` / `energy_and_stress`, lane by lane, on random admissible `F` and
//! activations: equal to round-off (a few ulps of each quantity's scale).
//!
//! The laws: the paper's material (neo-Hookean batch override inside the active-strain
//! batch), the active-strain Holzapfel–Ogden law (the passive law's default batch inside
//! the active-strain override) and an active-stress law (the trait's default batch).

use cardiomech::constitutive::batch::{mat_lanes, tangent_at};
use cardiomech::constitutive::strategies::{material_point, safe_deformation_gradient};
use cardiomech::constitutive::{
    ActiveStrain, ActiveStress, HolzapfelOgden, Mat2, MaterialPoint, PaperMaterial, PointBatch,
    QuadraticPenalty, StrainEnergy, LANES,
};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

/// Relative tolerance: a few ulps of the scale of each quantity.
const ULPS: f64 = 8.0 * f64::EPSILON;

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: 256,
        rng_seed: RngSeed::Fixed(0x0ba7_c4ed),
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

/// Four points `F = Fe Fo` with `Fe` in the safe range and `gamma` in `(-0.5, 0)`.
fn batches() -> impl Strategy<Value = [(Mat2, MaterialPoint); LANES]> {
    let case =
        || (safe_deformation_gradient(), material_point()).prop_map(|(fe, at)| (fe * at.fo, at));
    [case(), case(), case(), case()]
}

fn close(a: f64, b: f64, scale: f64) -> bool {
    (a - b).abs() <= ULPS * scale
}

/// Every lane of both batch methods of `law` against the per-point methods.
fn check(
    law: &impl StrainEnergy,
    cases: &[(Mat2, MaterialPoint); LANES],
) -> Result<(), TestCaseError> {
    let f = mat_lanes(|k| cases[k].0);
    let at = PointBatch::of(&std::array::from_fn(|k| cases[k].1));
    let batch = law.evaluate_batch(&f, &at);
    let partial = law.energy_and_stress_batch(&f, &at);
    for (k, (fk, atk)) in cases.iter().enumerate() {
        let point = law.evaluate(fk, atk);
        let (stress_scale, tangent_scale) = (point.stress.amax(), point.tangent.amax());
        // the energies are sums of terms of the size of the stress (`mu I1 / 2`, ...)
        let energy_scale = point.energy.abs() + stress_scale;
        prop_assert!(
            close(batch.energy[k], point.energy, energy_scale),
            "energy lane {k}: {} vs {}",
            batch.energy[k],
            point.energy
        );
        prop_assert!(
            close(partial.energy[k], point.energy, energy_scale),
            "energy lane {k}"
        );
        let tangent = tangent_at(&batch.tangent, k);
        for e in 0..4 {
            let exact = point.stress[(e / 2, e % 2)];
            prop_assert!(
                close(batch.stress[e][k], exact, stress_scale),
                "stress {e} lane {k}"
            );
            prop_assert!(
                close(partial.stress[e][k], exact, stress_scale),
                "stress {e} lane {k}"
            );
        }
        for (b, p) in tangent.iter().zip(point.tangent.iter()) {
            prop_assert!(close(*b, *p, tangent_scale), "tangent lane {k}: {b} vs {p}");
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn paper_material_batch_is_the_per_point_evaluation(cases in batches()) {
        check(&PaperMaterial::paper(), &cases)?;
    }

    #[test]
    fn active_strain_holzapfel_ogden_batch_is_the_per_point_evaluation(cases in batches()) {
        let ho = HolzapfelOgden::MYOCARDIUM_2009.scaled(2000.0 / 0.059).unwrap();
        let law = ActiveStrain::new(ho, QuadraticPenalty::try_new(1200.0).unwrap());
        check(&law, &cases)?;
    }

    #[test]
    fn default_batch_is_the_per_point_evaluation(cases in batches()) {
        check(&ActiveStress::try_new(PaperMaterial::paper(), 300.0).unwrap(), &cases)?;
    }
}
