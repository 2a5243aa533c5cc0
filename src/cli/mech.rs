//! `cardiomech mech`: quasi-static deformation for one potential map.

use std::path::{Path, PathBuf};

use cardiomech::constitutive::PaperMaterial;
use cardiomech::error::{ensure_non_negative, Error, Result};
use cardiomech::grid::check_finite;
use cardiomech::io::npy;
use cardiomech::kinematics::{ActivationLaw, LinearActivation};
use cardiomech::mechanics::{FibreField, MechanicsConfig, QuasiStatic};
use cardiomech::Grid;

/// Solve the quasi-static active-strain problem for a potential map.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Potential map on the electrical grid, NPY float64/float32 of shape (ny, nx),
    /// `V[j, i] = v(X_i, Y_j)`, `X_i = -100 + i h` with `h = 200 / nx`.
    #[arg(long)]
    potential: PathBuf,
    /// Contraction ratio beta of the activation law gamma = -beta v.
    #[arg(long)]
    beta: f64,
    /// TOML file with a `[mechanics]` table (mu, alpha, spacing, tolerances, ...).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Output directory.
    #[arg(long, default_value = "out/mech")]
    out: PathBuf,
    /// Displacement amplification of the deformed-grid picture.
    #[arg(long, default_value_t = 5.0)]
    amplify: f64,
}

/// The `[mechanics]` table of a configuration file (other tables are ignored).
#[derive(serde::Deserialize, Default)]
struct ConfigFile {
    #[serde(default)]
    mechanics: MechanicsConfig,
}

fn read_config(path: Option<&Path>) -> Result<MechanicsConfig> {
    let Some(path) = path else {
        return Ok(MechanicsConfig::default());
    };
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let file: ConfigFile = toml::from_str(&text)
        .map_err(|e| Error::Config(format!("{}: {}", path.display(), e.message())))?;
    Ok(file.mechanics)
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

/// The potential at the mechanics nodes by injection, `v[s J, s I]` (temporary: the
/// transfer module of the coupling will provide a restriction operator).
fn restrict_by_injection(
    electrical: &Grid,
    v: &[f64],
    mechanics: &Grid,
    spacing: usize,
) -> Vec<f64> {
    let mut out = Vec::with_capacity(mechanics.len());
    for j in 0..mechanics.ny() {
        for i in 0..mechanics.nx() {
            out.push(v[electrical.idx(spacing * i, spacing * j)]);
        }
    }
    out
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    ensure_non_negative("beta", args.beta)?;
    ensure_non_negative("amplify", args.amplify)?;
    let config = read_config(args.config.as_deref())?;
    let (electrical, v) = read_potential(&args.potential)?;
    let grid = config.mechanics_grid(&electrical)?;
    let law = LinearActivation { beta: args.beta };
    let gamma: Vec<f64> = restrict_by_injection(&electrical, &v, &grid, config.spacing)
        .into_iter()
        .map(|v| law.gamma(v))
        .collect();
    let material: PaperMaterial = config.material()?;
    let mut mech =
        QuasiStatic::try_new(grid, material, FibreField::paper(), config.newton_options())?;
    mech.set_activation(&gamma)?;
    let report = mech.solve()?.clone();
    let stats = mech.jacobian_stats();

    std::fs::create_dir_all(&args.out).map_err(|e| Error::io(&args.out, e))?;
    npy::write(
        args.out.join("displacement.npy"),
        &[grid.ny(), grid.nx(), 2],
        mech.displacement(),
    )?;
    cardiomech::io::plot::deformed_grid(
        args.out.join("deformed_grid.png"),
        &grid,
        mech.displacement(),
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
        "config": config,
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
