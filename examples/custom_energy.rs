//! Plugging a user-written strain energy into the mechanics solver.
//!
//! The passive law here is an exponential (Demiray-type) isotropic energy written in
//! this file,
//!
//! `W(Fe) = a / (2 b) (exp(b (I1 - 2)) - 1)`,  `I1 = Fe : Fe`,
//!
//! with `dW/dFe = a e Fe` and `d^2W/dFe^2 = a e (I + 2 b vec(Fe) vec(Fe)^T)`,
//! `e = exp(b (I1 - 2))`. It reduces to the paper's neo-Hookean law (`mu = a`) as
//! `b -> 0`. Implementing [`PassiveEnergy`] is all it takes: [`ActiveStrain`] adds the
//! active strain `Jo W(F Fo^-1)` and the volumetric penalty, and the assembler only
//! sees the resulting [`StrainEnergy`].
//!
//! The energy is then used in a coupled run of a 64 x 64 tissue through the library's
//! `study::Case` (`run_case_with`), which writes what `cardiomech run` writes into
//! `out/custom_energy/` and resumes from its checkpoint.
//!
//! Run: `cargo run --release --example custom_energy`

use cardiomech::constitutive::{
    ActiveStrain, Mat2, MaterialPoint, PaperMaterial, PassiveEnergy, QuadraticPenalty, Response,
    StrainEnergy, Tangent, Vec2,
};
use cardiomech::ionic::AlievPanfilov;
use cardiomech::kinematics::LinearActivation;
use cardiomech::mechanics::synthetic::spiral_potential;
use cardiomech::mechanics::{FibreField, NewtonOptions, QuasiStatic};
use cardiomech::study::{self, CaseSettings, Config, Restart};
use cardiomech::{Grid, Result};
use std::path::Path;

/// `W = a / (2 b) (exp(b (I1 - 2)) - 1)`.
#[derive(Clone, Copy)]
struct Demiray {
    a: f64,
    b: f64,
}

impl PassiveEnergy for Demiray {
    fn evaluate(&self, fe: &Mat2, _fibre: &Vec2) -> Response {
        let e = (self.b * (fe.norm_squared() - 2.0)).exp();
        let v = nalgebra::Vector4::new(fe[(0, 0)], fe[(0, 1)], fe[(1, 0)], fe[(1, 1)]);
        Response {
            energy: self.a / (2.0 * self.b) * (e - 1.0),
            stress: self.a * e * fe,
            tangent: self.a * e * (Tangent::identity() + 2.0 * self.b * v * v.transpose()),
        }
    }
}

/// Largest relative mismatch between `P` and central differences of `Psi`.
fn stress_consistency(psi: &impl StrainEnergy, f: &Mat2, at: &MaterialPoint) -> f64 {
    let (p, eps) = (psi.stress(f, at), 1e-6);
    (0..4)
        .map(|k| {
            let mut df = Mat2::zeros();
            df[(k / 2, k % 2)] = eps;
            let fd = (psi.energy(&(f + df), at) - psi.energy(&(f - df), at)) / (2.0 * eps);
            (fd - p[(k / 2, k % 2)]).abs() / p.norm()
        })
        .fold(0.0, f64::max)
}

fn solve(name: &str, energy: impl StrainEnergy, grid: Grid, gamma: &[f64]) -> Result<()> {
    let mut mech =
        QuasiStatic::try_new(grid, energy, FibreField::paper(), NewtonOptions::default())?;
    mech.set_activation(gamma)?;
    let report = mech.solve()?.clone();
    let stats = mech.jacobian_stats();
    println!(
        "{name:>12}: {} Newton iterations, residual {:.1e}, max |J-1| = {:.4}, mean |J-1| = {:.4}, {:.1} ms",
        report.iterations,
        report.residual(),
        stats.max_abs_j_minus_1,
        stats.mean_abs_j_minus_1,
        report.total_time.as_secs_f64() * 1e3
    );
    Ok(())
}

fn main() -> Result<()> {
    let demiray = ActiveStrain::new(
        Demiray {
            a: PaperMaterial::PAPER_MU,
            b: 2.0,
        },
        QuadraticPenalty {
            alpha: PaperMaterial::PAPER_ALPHA,
        },
    );
    let at = MaterialPoint {
        fo: cardiomech::kinematics::active_deformation(-0.2, &Vec2::new(1.0, 0.0)),
        fibre: Vec2::new(1.0, 0.0),
    };
    let f = Mat2::new(1.05, 0.1, -0.05, 0.93);
    println!(
        "user energy: |P - FD(Psi)| / |P| = {:.1e}",
        stress_consistency(&demiray, &f, &at)
    );

    let grid = Grid::paper_electrical().coarsen(4)?;
    let gamma: Vec<f64> = spiral_potential(&grid, 80.0, 0.0)
        .iter()
        .map(|v| -0.2 * v)
        .collect();
    solve("neo-Hookean", PaperMaterial::paper(), grid, &gamma)?;
    solve("Demiray b=2", demiray, grid, &gamma)?;

    // the same energy in a coupled run of the configuration's tissue, through the
    // library's case: recording, checkpoint and resume, pictures, VTK, summary
    let mut config = Config::default();
    config.tissue.grid = Grid::try_new(64, 64, 2.0, [-64.0, -64.0])?;
    config.coupling.t_end = 100.0;
    let init = study::prerun_state(&config)?;
    let model = AlievPanfilov::default().configured_in::<f64>(config.tissue.kernel);
    let law = LinearActivation {
        beta: config.beta(),
    };
    let settings = CaseSettings {
        identity: "custom_energy example: Demiray b = 2".into(),
        ..CaseSettings::from_config(&config)
    };
    let out = Path::new("out/custom_energy");
    let summary = study::run_case_with(
        &mut || study::coupled_stepper(&config, model, demiray, law),
        &settings,
        init,
        out,
        Restart::Resume,
        &mut |_| {},
    )?;
    println!(
        "coupled run with the Demiray material: {}, max |J-1| = {:.4}; outputs in {}",
        summary.analysis.indicators.classification.label(),
        summary.max_abs_j_minus_1,
        out.display()
    );
    Ok(())
}
