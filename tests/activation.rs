//! Activation times and conduction velocity of plane waves: the anisotropy ratio
//! `sqrt(Dxx / Dyy)`, convergence in `h`, and the speed on a stretched tissue.

mod common;

use cardiomech::conduction::{Conductivity, DeformedConduction, FibreField};
use cardiomech::electrics::protocol::{Direction, PlaneWave, Protocol};
use cardiomech::electrics::Tissue;
use cardiomech::electrics::{NoSource, TissueStepper};
use cardiomech::fd::DiffusionOperator;
use cardiomech::grid::Grid;
use cardiomech::ionic::IonicModel;
use cardiomech::measure::activation::{conduction_velocity, mean_velocity_along};
use cardiomech::measure::ActivationTimes;
use cardiomech::transfer::Deformation;

/// Length of the strip along the wave.
const LENGTH: f64 = 64.0;

/// A strip 4 nodes across, `LENGTH` along `along`, spacing `h`, with the paper's
/// Aliev–Panfilov model and `D = diag(2, 1)`, and a stable time step `dt = 0.02 h^2`.
fn strip(along: Direction, h: f64) -> Strip {
    let n = (LENGTH / h).round() as usize;
    let (nx, ny) = match along {
        Direction::X => (n, 4),
        Direction::Y => (4, n),
    };
    Strip {
        tissue: Tissue {
            grid: Grid::try_new(nx, ny, h, [0.0, 0.0]).unwrap(),
            dt: 0.02 * h * h,
            ..Tissue::default()
        },
        protocol: Protocol::PlaneWave(PlaneWave {
            along,
            ..PlaneWave::default()
        }),
    }
}

/// A strip's tissue and the plane wave started on it.
struct Strip {
    tissue: Tissue,
    protocol: Protocol,
}

/// The first beat's activation times of the plane wave of `prerun` on `stepper`,
/// sampled every step until `t_end`.
fn first_beat<M: IonicModel<f64>, D: DiffusionOperator<f64>>(
    prerun: &Strip,
    stepper: &mut TissueStepper<M, D>,
    t_end: f64,
) -> Vec<f64> {
    activations(prerun, stepper, t_end, None).beats()[0].clone()
}

/// The activation times of [`first_beat`]'s run, each sample fed with `deformation`
/// (the gradients kept).
fn activations<M: IonicModel<f64>, D: DiffusionOperator<f64>>(
    prerun: &Strip,
    stepper: &mut TissueStepper<M, D>,
    t_end: f64,
    deformation: Option<&Deformation>,
) -> ActivationTimes {
    let mut state = prerun
        .protocol
        .initial_state(&prerun.tissue.grid, stepper.model())
        .unwrap();
    let mut times = ActivationTimes::try_new(prerun.tissue.grid, 0.5)
        .unwrap()
        .with_gradients();
    times.record(0.0, state.v()).unwrap();
    for _ in 0..(t_end / prerun.tissue.dt).round() as usize {
        stepper.run(&mut state, 1, &NoSource).unwrap();
        times
            .record_deformed(state.t(), state.v(), deformation)
            .unwrap();
    }
    times
}

/// The mean reference speed of the first beat over the middle half of the strip, from
/// the library's velocity field, and from a least-squares fit of `T` against the
/// position along the wave written here.
fn speeds(
    prerun: &Strip,
    along: Direction,
    times: &[f64],
    deformation: Option<&Deformation>,
) -> (f64, f64) {
    let grid = prerun.tissue.grid;
    let (speed, direction) = conduction_velocity(&grid, times, deformation, 5.0).unwrap();
    let position = |k: usize| {
        let (i, j) = grid.ij(k);
        let [x, y] = grid.coords(i, j);
        match along {
            Direction::X => x,
            Direction::Y => y,
        }
    };
    let middle: Vec<usize> = (0..grid.len())
        .filter(|&k| (0.25 * LENGTH..0.75 * LENGTH).contains(&position(k)))
        .collect();
    let axis = match along {
        Direction::X => [1.0, 0.0],
        Direction::Y => [0.0, 1.0],
    };
    let sub = |f: &[f64]| middle.iter().map(|&k| f[k]).collect::<Vec<_>>();
    let dirs: Vec<[f64; 2]> = middle.iter().map(|&k| direction[k]).collect();
    let field = mean_velocity_along(&sub(&speed), &dirs, |_| axis, 0.1).unwrap();
    // T = a + s / c: the slope of T against s
    let (s, t): (Vec<f64>, Vec<f64>) = middle.iter().map(|&k| (position(k), times[k])).unzip();
    let n = s.len() as f64;
    let (sm, tm) = (s.iter().sum::<f64>() / n, t.iter().sum::<f64>() / n);
    let cov: f64 = s.iter().zip(&t).map(|(a, b)| (a - sm) * (b - tm)).sum();
    let var: f64 = s.iter().map(|a| (a - sm).powi(2)).sum();
    (field, var / cov)
}

#[test]
fn plane_waves_along_and_across_the_fibres_conduct_in_the_ratio_sqrt_dxx_over_dyy() {
    let mut ratios = Vec::new();
    for h in [1.0, 0.5, 0.25] {
        let mut c = [0.0; 2];
        for (k, along) in [Direction::X, Direction::Y].into_iter().enumerate() {
            let prerun = strip(along, h);
            let mut stepper = prerun.tissue.paper_stepper_in::<f64>().unwrap();
            let times = first_beat(&prerun, &mut stepper, 50.0);
            let (field, fit) = speeds(&prerun, along, &times, None);
            assert!(
                (field / fit - 1.0).abs() < 0.01,
                "h = {h}: field {field} vs fit {fit}"
            );
            c[k] = field;
        }
        eprintln!(
            "h = {h}: along {} across {} ratio {}",
            c[0],
            c[1],
            c[0] / c[1]
        );
        ratios.push(c[0] / c[1]);
    }
    let errors: Vec<f64> = ratios
        .iter()
        .map(|r| (r / 2f64.sqrt() - 1.0).abs())
        .collect();
    assert!(errors[2] < 0.02, "{ratios:?}");
    assert!(
        errors[2] < errors[1] && errors[1] < errors[0],
        "not converging: {ratios:?}"
    );
}

#[test]
fn on_a_stretched_tissue_the_spatial_speed_follows_the_conduction_in_the_deformed_configuration() {
    // F = diag(lambda, 1): the model v_t = Div(J F^-1 D F^-T Grad v) + f is
    // v_t = J div_x(D grad_x v) + f in the spatial frame, so the wave along X runs
    // at the speed of the effective conductivity J Dxx = lambda Dxx: sqrt(lambda)
    // times the rigid speed (speed ~ sqrt(D) for a reaction-diffusion front)
    let (h, lambda) = (0.5, 1.2);
    let prerun = strip(Direction::X, h);
    let mut rigid = prerun.tissue.paper_stepper_in::<f64>().unwrap();
    let (c_rigid, _) = speeds(
        &prerun,
        Direction::X,
        &first_beat(&prerun, &mut rigid, 50.0),
        None,
    );
    let stretch = common::uniform_deformation(prerun.tissue.grid, [lambda, 0.0, 0.0, 1.0]);
    let conduction = DeformedConduction::try_new(
        prerun.tissue.grid,
        Conductivity::default(),
        FibreField::paper(),
    )
    .unwrap();
    let model = *rigid.model();
    let mut stretched = TissueStepper::try_new(
        model,
        conduction.operator(&stretch).unwrap(),
        prerun.tissue.scheme,
        prerun.tissue.dt,
    )
    .unwrap();
    let recorded = activations(&prerun, &mut stretched, 50.0, Some(&stretch));
    let times = recorded.beats()[0].clone();
    let (c_spatial, _) = speeds(&prerun, Direction::X, &times, Some(&stretch));
    // the gradients kept with the activations give the same deformed field, bit for bit
    let (from_activations, _) = recorded.deformed_velocity(0, 5.0).unwrap().unwrap();
    let (from_stretch, _) =
        conduction_velocity(&prerun.tissue.grid, &times, Some(&stretch), 5.0).unwrap();
    let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&from_activations), bits(&from_stretch));
    let (c_reference, _) = speeds(&prerun, Direction::X, &times, None);
    // the spatial speed is lambda times the reference one, exactly (the same times)
    assert!((c_spatial / c_reference / lambda - 1.0).abs() < 1e-9);
    // and sqrt(lambda) times the rigid one, to the grid's accuracy
    let predicted = lambda.sqrt() * c_rigid;
    assert!(
        (c_spatial / predicted - 1.0).abs() < 0.02,
        "{c_spatial} vs {predicted}"
    );
}

#[test]
fn the_plane_wave_protocol_lays_its_bands_on_the_edges_and_refuses_a_bad_width() {
    let prerun = strip(Direction::Y, 1.0);
    let segments = prerun.protocol.segments(&prerun.tissue.grid).unwrap();
    // excited at the low edge, refractory across the seam behind it
    assert_eq!(segments.excited.y, [0.0, 4.0]);
    assert_eq!(segments.refractory.y, [LENGTH - 4.0, LENGTH]);
    assert!(segments.excited.contains([0.0, 0.0]) && segments.excited.contains([3.0, 3.5]));
    for width in [0.0, -1.0, f64::NAN, 0.3 * LENGTH] {
        let p = Protocol::PlaneWave(PlaneWave {
            along: Direction::Y,
            width,
            w_r: 1.0,
        });
        let err = p.segments(&prerun.tissue.grid).unwrap_err().to_string();
        assert!(err.contains("plane-wave width"), "{err}");
    }
}
