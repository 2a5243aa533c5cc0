//! `cardiomech mech`: quasi-static deformation for one potential map.

use std::path::{Path, PathBuf};

use cardiomech::constitutive::{StrainEnergy, Vec2};
use cardiomech::error::{ensure_non_negative, Error, Result};
use cardiomech::grid::check_finite;
use cardiomech::io::npy;
use cardiomech::kinematics::ActivationLaw;
use cardiomech::mechanics::{FibreField, QuasiStatic};
use cardiomech::study::{with_mechanics, Config, MechanicsVisitor};
use cardiomech::transfer::Transfer;
use cardiomech::Grid;

/// Solve the quasi-static active-strain problem for a potential map: `v` is restricted
/// to the mechanics grid by the same full weighting as in `run` (not sampled at the
/// nodes), `gamma = law(v)` with the configuration's `[activation]` law and `--beta`,
/// and the `[material]` and `[mechanics]` of the configuration.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Potential map on the electrical grid, NPY float64/float32 of shape (ny, nx),
    /// `V[j, i] = v(X_i, Y_j)`, `X_i = -100 + i h` with `h = 200 / nx`.
    #[arg(long)]
    potential: PathBuf,
    /// Contraction ratio beta of the activation law (`[activation]`, default linear:
    /// gamma = -beta v).
    #[arg(long)]
    beta: f64,
    /// TOML configuration: its `[material]`, `[activation]` (kind), `[mechanics]`
    /// (spacing, tolerances) and `[coupling] fibre` are used.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Output directory.
    #[arg(long, default_value = "out/mech")]
    out: PathBuf,
    /// Displacement amplification of the deformed-grid picture.
    #[arg(long, default_value_t = 5.0)]
    amplify: f64,
}

/// Reads the potential map and the electrical grid its shape implies.
fn read_potential(path: &Path) -> Result<(Grid, Vec<f64>)> {
    let array = npy::read(path)?;
    let &[ny, nx] = array.shape.as_slice() else {
        return Err(Error::format(
            path,
            format!(
                "expected a 2D array (ny, nx), found shape {:?}",
                array.shape
            ),
        ));
    };
    let grid = Grid::try_new(nx, ny, 200.0 / nx as f64, [-100.0, -100.0])?;
    check_finite("potential map", &array.data)?;
    Ok((grid, array.data))
}

/// The solved problem: what `mech` writes.
struct Solved {
    grid: Grid,
    displacement: Vec<f64>,
    report: cardiomech::mechanics::NewtonReport,
    stats: cardiomech::mechanics::JacobianStats,
}

/// Solves the mechanics of the restricted potential with the configured material and
/// activation law.
struct Solve<'a> {
    config: &'a Config,
    grid: Grid,
    v_coarse: Vec<f64>,
}

impl MechanicsVisitor for Solve<'_> {
    type Output = Solved;

    fn visit<E, A>(self, energy: E, law: A) -> Result<Solved>
    where
        E: StrainEnergy + Clone,
        A: ActivationLaw + Clone,
    {
        let mut gamma = vec![0.0; self.v_coarse.len()];
        law.gamma_field(&self.v_coarse, &mut gamma);
        let [fx, fy] = self.config.coupling.fibre;
        let fibres = FibreField::uniform(Vec2::new(fx, fy))?;
        let options = self.config.mechanics.newton_options();
        let mut mech = QuasiStatic::try_new(self.grid, energy, fibres, options)?;
        mech.set_activation(&gamma)?;
        let report = mech.solve()?.clone();
        Ok(Solved {
            grid: self.grid,
            displacement: mech.displacement().to_vec(),
            stats: mech.jacobian_stats(),
            report,
        })
    }
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    ensure_non_negative("beta", args.beta)?;
    ensure_non_negative("amplify", args.amplify)?;
    let mut config = super::load_config(args.config.as_deref())?;
    config.set_beta(args.beta)?;
    let (electrical, v) = read_potential(&args.potential)?;
    let spacing = config.mechanics.spacing;
    let grid = config.mechanics.mechanics_grid(&electrical)?;
    let mut v_coarse = grid.zeros();
    Transfer::with_defaults(electrical, spacing)?.restrict(&v, &mut v_coarse)?;
    let solved = with_mechanics(
        &config,
        Solve {
            config: &config,
            grid,
            v_coarse,
        },
    )?;
    write(&args, &config, &solved)
}

/// Writes `displacement.npy`, `deformed_grid.png` and `summary.json`, and says so.
fn write(args: &Args, config: &Config, solved: &Solved) -> Result<()> {
    let Solved {
        grid,
        displacement,
        report,
        stats,
    } = solved;
    std::fs::create_dir_all(&args.out).map_err(|e| Error::io(&args.out, e))?;
    npy::write(
        args.out.join("displacement.npy"),
        &[grid.ny(), grid.nx(), 2],
        displacement,
    )?;
    cardiomech::io::plot::deformed_grid(
        args.out.join("deformed_grid.png"),
        grid,
        displacement,
        &cardiomech::io::plot::DeformedGridStyle {
            labels: cardiomech::io::Labels::titled(format!(
                "deformed (x{}) over relaxed, beta = {}",
                args.amplify, args.beta
            )),
            amplification: args.amplify,
            ..Default::default()
        },
    )?;
    let summary = serde_json::json!({
        "max_abs_j_minus_1": stats.max_abs_j_minus_1,
        "mean_abs_j_minus_1": stats.mean_abs_j_minus_1,
        "min_j": stats.min_j,
        "newton_iterations": report.iterations,
        "residual": report.residual(),
        "residual_norms": report.residual_norms,
        "linear_iterations": report.linear_iterations,
        "factorisations": report.factorisations,
        "assembly_ms": report.assembly_time.as_secs_f64() * 1e3,
        "solve_ms": report.solve_time.as_secs_f64() * 1e3,
        "total_ms": report.total_time.as_secs_f64() * 1e3,
        "beta": args.beta,
        "amplify": args.amplify,
        "mechanics_grid": [grid.ny(), grid.nx()],
        "spacing": grid.h(),
        "restriction": "full weighting",
        "config": {
            "mechanics": config.mechanics,
            "material": config.material,
            "activation": config.activation,
        },
    });
    let path = args.out.join("summary.json");
    let text = serde_json::to_string_pretty(&summary).map_err(|e| Error::Config(e.to_string()))?;
    std::fs::write(&path, text + "\n").map_err(|e| Error::io(&path, e))?;
    say!(
        "mech: {} x {} nodes, {} Newton iterations, max |J-1| = {:.4}, mean |J-1| = {:.4} -> {}",
        grid.nx(),
        grid.ny(),
        report.iterations,
        stats.max_abs_j_minus_1,
        stats.mean_abs_j_minus_1,
        args.out.display()
    )?;
    Ok(())
}
