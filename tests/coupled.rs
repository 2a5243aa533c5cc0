//! The coupled stepper with a nodal fibre field: a field equal to the uniform one at
//! every electrical node gives the same run; a field on another grid is refused.

mod common;

use cardiomech::constitutive::Vec2;
use cardiomech::coupled::{
    CoupledSetup, CoupledStepper, SacForm, Stepping, StretchActivatedCurrent,
};
use cardiomech::fibres::FibreField;
use cardiomech::kinematics::LinearActivation;
use cardiomech::{Error, Grid};

fn run(fibres: FibreField) -> cardiomech::Result<(Vec<f64>, Vec<f64>)> {
    let config = common::small_config();
    let grid = config.tissue.grid;
    let setup = CoupledSetup {
        grid,
        spacing: config.mechanics.spacing,
        conductivity: config.coupling.conductivity,
        fibres,
        stepping: Stepping {
            dt: config.tissue.dt,
            mechanics_interval: config.coupling.mechanics_interval,
            scheme: config.tissue.scheme,
        },
        newton: config.mechanics.newton_options(),
    };
    let mut stepper = CoupledStepper::try_new(
        &setup,
        cardiomech::ionic::AlievPanfilov::default(),
        cardiomech::constitutive::PaperMaterial::paper(),
        LinearActivation { beta: 0.25 },
        StretchActivatedCurrent::try_new(0.3, SacForm::Invariant)?,
    )?;
    let mut state = stepper.state_from(cardiomech::study::prerun_state(&config)?);
    stepper.run(&mut state, 4, &mut [])?;
    Ok((state.tissue.v().to_vec(), state.displacement))
}

#[test]
fn nodal_fibres_equal_to_the_uniform_field_give_the_same_run() {
    let n = Vec2::new(0.8, 0.6);
    let grid = common::small_config().tissue.grid;
    let (v_uniform, u_uniform) = run(FibreField::uniform(n).unwrap()).unwrap();
    let (v_nodal, u_nodal) =
        run(FibreField::from_nodal(&grid, &vec![n; grid.len()]).unwrap()).unwrap();
    let max_diff = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()))
    };
    let u_scale = u_uniform.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    assert!(
        u_scale > 1e-3,
        "the run must deform the tissue: {u_scale:e}"
    );
    assert!(max_diff(&v_uniform, &v_nodal) <= 1e-9);
    assert!(max_diff(&u_uniform, &u_nodal) <= 1e-9 * u_scale);
}

#[test]
fn a_fibre_field_on_another_grid_is_refused() {
    let other = Grid::try_new(20, 20, 4.0, [-40.0, -40.0]).unwrap();
    let wrong = FibreField::from_nodal(&other, &vec![Vec2::new(1.0, 0.0); other.len()]).unwrap();
    assert!(matches!(run(wrong), Err(Error::ShapeMismatch { .. })));
}
