//! The library's second ionic model, Mitchell–Schaeffer (Bull. Math. Biol. 65, 2003;
//! `cardiomech::ionic::MitchellSchaeffer`, dimensionless `v`, gate `h`), run through the
//! same tissue stepper as Aliev–Panfilov: a planar wave on a periodic strip, with its
//! conduction velocity and action-potential duration measured. The model implements
//! only `rates`, so the stepper uses the trait's default forward-Euler `step`. Run with
//! `cargo run --release --example mitchell_schaeffer`.

use cardiomech::electrics::{NoSource, TissueState, TissueStepper};
use cardiomech::fd::ConstantDiagonal;
use cardiomech::ionic::{MitchellSchaeffer, Scheme};
use cardiomech::{Grid, Result};

fn main() -> Result<()> {
    // strip of 400 x 4 nodes, h = 0.1 mm, D = 0.1 mm^2/ms
    let (nx, ny, h, d) = (400, 4, 0.1, 0.1);
    let grid = Grid::try_new(nx, ny, h, [0.0, 0.0])?;
    let model = MitchellSchaeffer::default();
    let diffusion = ConstantDiagonal::try_new(grid, d, d)?;
    let dt = 0.01;
    let mut stepper = TissueStepper::try_new(model, diffusion, Scheme::ExplicitEuler, dt)?;

    // stimulate the first 10 columns
    let mut v = grid.zeros();
    for j in 0..ny {
        for i in 0..10 {
            v[grid.idx(i, j)] = 1.0;
        }
    }
    let mut state =
        TissueState::from_fields(&grid, stepper.model(), 0.0, v, vec![1.0; grid.len()])?;

    // activation time (v crossing 0.5 upwards) at two probes, and the APD90 at the first
    let probes = [100, 200];
    let mut activation = [None; 2];
    let mut repolarised = None;
    while state.t() < 500.0 {
        stepper.run(&mut state, 1, &NoSource)?;
        for (k, &i) in probes.iter().enumerate() {
            let vi = state.v()[grid.idx(i, 1)];
            if activation[k].is_none() && vi >= 0.5 {
                activation[k] = Some(state.t());
            }
        }
        let v0 = state.v()[grid.idx(probes[0], 1)];
        if activation[0].is_some() && repolarised.is_none() && v0 < 0.1 {
            repolarised = Some(state.t());
        }
    }
    match activation {
        [Some(t1), Some(t2)] => {
            let distance = (probes[1] - probes[0]) as f64 * h;
            println!("Mitchell-Schaeffer planar wave through the cardiomech tissue stepper");
            println!(
                "activation at x = {:.1} mm: {t1:.2} ms, at x = {:.1} mm: {t2:.2} ms",
                probes[0] as f64 * h,
                probes[1] as f64 * h
            );
            println!("conduction velocity {:.4} mm/ms", distance / (t2 - t1));
            if let Some(tr) = repolarised {
                println!(
                    "APD90 (v back below 0.1) at the first probe: {:.1} ms",
                    tr - t1
                );
            }
        }
        _ => println!("the wave did not propagate: {activation:?}"),
    }
    Ok(())
}
