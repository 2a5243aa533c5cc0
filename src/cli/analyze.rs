//! `cardiomech analyze FRAMES.npy`: the paper's correlation analysis on a user's own
//! stack of potential maps (any simulator), frame 0 the reference.

use std::path::{Path, PathBuf};

use cardiomech::analysis::{analyze_stack, AnalysisConfig, Correlation};
use cardiomech::error::{ensure_positive, Error, Result};
use cardiomech::io::{self, npy};
use cardiomech::study::plot_cmax;

/// Correlate every frame of a stack with the first and classify the spiral.
#[derive(clap::Args)]
pub struct Args {
    /// NPY stack of maps, shape (T, ny, nx), float64 or float32, C order; frame 0 is the
    /// reference.
    frames: PathBuf,
    /// Output folder for cmax.csv, summary.json and cmax.png (created if missing).
    #[arg(long, default_value = "out/analyze")]
    out: PathBuf,
    /// Time between consecutive frames.
    #[arg(long, default_value_t = 1.0)]
    dt: f64,
    /// Use the mean-removed (Pearson) correlation instead of the paper's eq. (32).
    #[arg(long)]
    mean_removed: bool,
}

/// Runs the analysis and writes `cmax.csv`, `summary.json` and the plot `cmax.png` into
/// `--out`.
pub fn run(args: Args) -> Result<()> {
    let dt = ensure_positive("dt", args.dt)?;
    let stack = npy::read(&args.frames)?;
    let (count, ny, nx) = stack_shape(&args.frames, &stack.shape)?;
    check_frames_finite(&args.frames, &stack.data, nx, nx * ny)?;
    let config = AnalysisConfig {
        correlation: if args.mean_removed {
            Correlation::MeanRemoved
        } else {
            Correlation::Paper
        },
        ..AnalysisConfig::default()
    };
    let trace = analyze_stack(&stack.data, (count, ny, nx), dt, &config)?;
    std::fs::create_dir_all(&args.out).map_err(|e| Error::io(&args.out, e))?;
    trace.write_csv(args.out.join("cmax.csv"))?;
    let summary = trace.summary()?;
    let json = serde_json::to_string_pretty(&summary).expect("the summary serialises");
    io::write_atomic(args.out.join("summary.json"), (json + "\n").as_bytes())?;
    let name = args.frames.file_name().map_or_else(
        || args.frames.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let title = format!(
        "Cmax(t) of {name}: {}",
        summary.indicators.classification.label()
    );
    plot_cmax(&args.out.join("cmax.png"), &trace, &summary, &title)?;
    say!(
        "{count} frames ({ny} x {nx}), {} correlation: {} ({} cycles); wrote {}/cmax.csv, summary.json and cmax.png",
        config.correlation.label(),
        summary.indicators.classification,
        summary.indicators.cycles,
        args.out.display()
    )?;
    Ok(())
}

/// `(T, ny, nx)` of a non-empty rank-3 stack.
fn stack_shape(path: &Path, shape: &[usize]) -> Result<(usize, usize, usize)> {
    match *shape {
        [count, ny, nx] if count > 0 && ny > 0 && nx > 0 => Ok((count, ny, nx)),
        _ => Err(Error::format(
            path,
            format!(
                "expected a non-empty stack of maps of shape (T, ny, nx), found shape {shape:?}"
            ),
        )),
    }
}

/// Names the frame and node of the first NaN or infinity.
fn check_frames_finite(path: &Path, data: &[f64], nx: usize, frame_len: usize) -> Result<()> {
    match data.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(index) => {
            let (frame, node) = (index / frame_len, index % frame_len);
            Err(Error::format(
                path,
                format!(
                    "frame {frame} holds a non-finite value {} at node (j = {}, i = {})",
                    data[index],
                    node / nx,
                    node % nx
                ),
            ))
        }
    }
}
