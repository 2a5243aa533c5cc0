//! A coupled electromechanical stepper composed from the library with two pieces the
//! library does not ship, each written here against its public trait:
//!
//! - an ionic model (`IonicModel`): FitzHugh–Nagumo in the excitable scaling of Rogers
//!   and McCulloch (IEEE Trans. Biomed. Eng. 41, 1994), `v` dimensionless in `[0, 1]`
//!   like Aliev–Panfilov's, so the paper's activation `gamma = -beta v` and SAC apply:
//!
//!   ```text
//!   dv/dt = c1 v (v - a)(1 - v) - c2 v w,     dw/dt = b (v - d w)
//!   ```
//!
//!   Only `rates` is implemented: the stepper uses the trait's forward Euler.
//! - an observer (`Observer`): the mean potential, the excited fraction (`v > 0.5`) and
//!   the area change `|J - 1|` after every mechanics interval, with the time and value
//!   of the largest excited fraction.
//!
//! The tissue (paper's neo-Hookean active-strain material, `D = diag(2, 1)`, fibres
//! along X, periodic 96 x 96 with `h = 2`, mechanics every 4 nodes) starts from a broken
//! wave, which curls into re-entry that lasts the whole run (t = 1000). The run goes
//! through the library's `study::Case`, so it gets everything `cardiomech run` writes
//! (`cmax.csv`, `probes.csv`, `summary.json`, pictures, `fields_end.vts` in
//! `out/coupled_custom/`) and resumes from its checkpoint if interrupted. Run with
//! `cargo run --release --example coupled_custom` (about 3 s).

use cardiomech::conduction::Conductivity;
use cardiomech::constitutive::{PaperMaterial, Vec2};
use cardiomech::coupled::{
    CoupledSetup, CoupledStepper, Observer, SacForm, Sample, Stepping, StretchActivatedCurrent,
};
use cardiomech::electrics::TissueState;
use cardiomech::fibres::FibreField;
use cardiomech::ionic::{IonicModel, Scheme};
use cardiomech::kinematics::LinearActivation;
use cardiomech::mechanics::NewtonOptions;
use cardiomech::study::{Case, CaseSettings, Config, RUN_CHECKPOINT};
use cardiomech::{Error, Grid, Result};

use std::path::Path;

/// FitzHugh–Nagumo, Rogers–McCulloch variant (dimensionless).
struct FitzHughNagumo {
    a: f64,
    b: f64,
    c1: f64,
    c2: f64,
    d: f64,
}

impl Default for FitzHughNagumo {
    fn default() -> Self {
        Self {
            a: 0.13,
            b: 0.013,
            c1: 0.26,
            c2: 0.1,
            d: 1.0,
        }
    }
}

impl IonicModel for FitzHughNagumo {
    fn name(&self) -> &str {
        "fitzhugh-nagumo (rogers-mcculloch)"
    }

    fn state_names(&self) -> &[&'static str] {
        &["w"]
    }

    fn resting_state(&self) -> (f64, Vec<f64>) {
        (0.0, vec![0.0])
    }

    fn rates(&self, v: f64, states: &[f64], dstates: &mut [f64]) -> f64 {
        let w = states[0];
        dstates[0] = self.b * (v - self.d * w);
        self.c1 * v * (v - self.a) * (1.0 - v) - self.c2 * v * w
    }
}

/// What the example watches: one row per mechanics interval.
#[derive(Default)]
struct ExcitationMonitor {
    rows: Vec<Row>,
}

struct Row {
    t: f64,
    mean_v: f64,
    excited: f64,
    max_abs_j_minus_1: f64,
    newton_iterations: usize,
}

impl Observer for ExcitationMonitor {
    fn observe(&mut self, sample: &Sample<'_>) -> Result<()> {
        let v = sample.state.tissue.v();
        let n = v.len() as f64;
        self.rows.push(Row {
            t: sample.state.tissue.t(),
            mean_v: v.iter().sum::<f64>() / n,
            excited: v.iter().filter(|&&x| x > 0.5).count() as f64 / n,
            max_abs_j_minus_1: sample.report.max_abs_j_minus_1,
            newton_iterations: sample.report.newton.iterations,
        });
        Ok(())
    }
}

/// A broken wave: an excited strip above a refractory one, over 5/8 of the width.
fn broken_wave(grid: &Grid, model: &FitzHughNagumo) -> Result<TissueState> {
    let (nx, ny) = (grid.nx(), grid.ny());
    let (mut v, mut w) = (grid.zeros(), grid.zeros());
    for j in 0..ny {
        for i in 0..5 * nx / 8 {
            let k = grid.idx(i, j);
            if (ny / 2..ny / 2 + 5).contains(&j) {
                v[k] = 1.0;
            } else if (ny / 2 - 8..ny / 2).contains(&j) {
                w[k] = 0.6;
            }
        }
    }
    TissueState::from_fields(grid, model, 0.0, v, w)
}

fn main() -> Result<()> {
    let grid = Grid::try_new(96, 96, 2.0, [-96.0, -96.0])?;
    let setup = CoupledSetup {
        grid,
        spacing: 4,
        conductivity: Conductivity::default(),
        fibres: FibreField::uniform(Vec2::new(1.0, 0.0))?,
        stepping: Stepping {
            dt: 0.05,
            mechanics_interval: 20,
            scheme: Scheme::ExplicitEuler,
        },
        newton: NewtonOptions::default(),
    };
    let stepper = || {
        CoupledStepper::try_new(
            &setup,
            FitzHughNagumo::default(),
            PaperMaterial::paper(),
            LinearActivation { beta: 0.1 },
            StretchActivatedCurrent::try_new(0.05, SacForm::Invariant)?,
        )
    };
    let init = broken_wave(&grid, &FitzHughNagumo::default())?;

    // the library's case: Cmax recording, probes, checkpoint and resume, pictures, VTK
    let mut settings = CaseSettings {
        t_end: 1000.0, // 1000 intervals of one time unit
        beta: 0.1,
        gs: 0.05,
        identity: "coupled_custom example: FitzHugh-Nagumo, beta 0.1, Gs 0.05".into(),
        kernel: None,
        ..CaseSettings::from_config(&Config::default())
    };
    settings.output.probes = vec![[0.0, 0.0]];
    let out = Path::new("out/coupled_custom");
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    let checkpoint = out.join(RUN_CHECKPOINT);
    let mut case = Case::new(stepper()?, init.clone(), settings.clone(), true)?;
    if checkpoint.exists() && case.resume(&checkpoint).is_err() {
        case = Case::new(stepper()?, init, settings, true)?; // not this case's: start over
    }
    let resumed_at = case.state().tissue.t();
    let mut monitor = ExcitationMonitor::default();
    let mut simulation =
        case.run_observed(Some(&checkpoint), &mut |_, _| {}, &mut [&mut monitor])?;
    simulation.write_all(out)?;

    println!(
        "{} on a contracting 96 x 96 tissue (h = 2, beta = 0.1, Gs = 0.05), dt = {}, mechanics every {} steps{}",
        FitzHughNagumo::default().name(),
        setup.stepping.dt,
        setup.stepping.mechanics_interval,
        if resumed_at > 0.0 {
            format!(", resumed at t = {resumed_at}")
        } else {
            String::new()
        }
    );
    println!("     t   mean v   excited   max|J-1|   Newton");
    for row in monitor.rows.iter().step_by(50) {
        println!(
            "{:6.0} {:8.4} {:8.1} % {:10.5} {:8}",
            row.t,
            row.mean_v,
            100.0 * row.excited,
            row.max_abs_j_minus_1,
            row.newton_iterations
        );
    }
    if let Some(peak) = monitor
        .rows
        .iter()
        .max_by(|a, b| a.excited.total_cmp(&b.excited))
    {
        println!(
            "largest excited fraction {:.1} % at t = {:.0}",
            100.0 * peak.excited,
            peak.t
        );
    }
    let summary = simulation.summary();
    let t = &summary.timings;
    println!(
        "Cmax analysis: {}; outputs in {}",
        summary.analysis.indicators.classification.label(),
        out.display()
    );
    println!(
        "time: electrics {:.2} s, mechanics {:.2} s, transfer {:.2} s, observers {:.3} s",
        t.electrics.as_secs_f64(),
        t.mechanics.as_secs_f64(),
        t.transfer.as_secs_f64(),
        t.analysis.as_secs_f64()
    );
    Ok(())
}
