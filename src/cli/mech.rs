//! `cardiomech mech`: quasi-static deformation for one potential map.

use std::path::{Path, PathBuf};

use cardiomech::error::{ensure_non_negative, Error, Result};
use cardiomech::io::npy;
use cardiomech::study::{solve_potential, Config, MechanicsSolution};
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
    Ok((grid, array.data))
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    ensure_non_negative("beta", args.beta)?;
    ensure_non_negative("amplify", args.amplify)?;
    let mut config = super::load_config(args.config.as_deref())?;
    config.set_beta(args.beta)?;
    let (electrical, v) = read_potential(&args.potential)?;
    let solved = solve_potential(&config, &electrical, &v)?;
    write(&args, &config, &solved)
}

/// Writes `displacement.npy`, `deformed_grid.png` and `summary.json`, and says so.
fn write(args: &Args, config: &Config, solved: &MechanicsSolution) -> Result<()> {
    let MechanicsSolution {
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
