//! `cardiomech rigid`: a rigid-tissue Aliev–Panfilov run from given NPY fields, timed,
//! in `f64` or `f32` (`--precision`; the files stay float64 either way).

use std::path::PathBuf;
use std::time::Instant;

use cardiomech::electrics::{NoSource, TissueState, TissueStepper};
use cardiomech::fd::ConstantDiagonal;
use cardiomech::host::{self, Cpu};
use cardiomech::io::npy;
use cardiomech::ionic::{AlievPanfilov, Kernel};
use cardiomech::real::Precision;
use cardiomech::{Error, Grid, Real, Result};

use super::cell::SchemeArg;

/// Steps the rigid tissue (paper parameters, h = 1, D = diag(dxx, dyy)) from `v0`, `w0`
/// and writes the final `v.npy`, `w.npy`; prints one JSON line with the throughput and
/// the field sums (the checksums of the peer scripts).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Initial potential, NPY float64 of shape (ny, nx) (`V[j, i]`), or (nx, ny) with
    /// `--peer-layout`.
    #[arg(long)]
    pub v0: PathBuf,
    /// Initial recovery variable, same shape and layout as `--v0`.
    #[arg(long)]
    pub w0: PathBuf,
    /// Number of steps.
    #[arg(long)]
    pub steps: usize,
    /// Time step.
    #[arg(long, default_value_t = 0.02)]
    pub dt: f64,
    /// Conductivity along X.
    #[arg(long, default_value_t = 2.0)]
    pub dxx: f64,
    /// Conductivity along Y.
    #[arg(long, default_value_t = 1.0)]
    pub dyy: f64,
    /// Node spacing.
    #[arg(long, default_value_t = 1.0)]
    pub h: f64,
    /// Reaction scheme.
    #[arg(long, value_enum, default_value_t = SchemeArg::SemiImplicit)]
    pub scheme: SchemeArg,
    /// Worker threads (default: rayon's choice, all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Inputs (and outputs) use the peers' layout `field[i, j]`, i along X (axis 0).
    #[arg(long)]
    pub peer_layout: bool,
    /// Untimed warm-up steps on a copy of the start (as the peers do).
    #[arg(long, default_value_t = 20)]
    pub warmup: usize,
    /// Output directory for `v.npy` and `w.npy`.
    #[arg(long)]
    pub out: PathBuf,
    /// Float type of the computation, f64 or f32: the inputs are rounded to it once,
    /// the outputs written back as float64.
    #[arg(long, default_value_t = Precision::F64)]
    pub precision: Precision,
    /// Aliev–Panfilov kernel variant: auto (the CPU's, see `docs/electrics.md`),
    /// division-free or divide.
    #[arg(long, default_value_t = Kernel::Auto)]
    pub kernel: Kernel,
}

/// A 2D field read from NPY, in the crate's layout.
struct Field {
    nx: usize,
    ny: usize,
    data: Vec<f64>,
}

fn read_field(path: &PathBuf, peer_layout: bool) -> Result<Field> {
    let a = npy::read(path)?;
    let &[rows, cols] = a.shape.as_slice() else {
        return Err(Error::format(
            path,
            format!("expected a 2D array, found shape {:?}", a.shape),
        ));
    };
    Ok(if peer_layout {
        Field {
            nx: rows,
            ny: cols,
            data: transpose(&a.data, rows, cols),
        }
    } else {
        Field {
            nx: cols,
            ny: rows,
            data: a.data,
        }
    })
}

/// The `(cols, rows)` C-ordered transpose of a `(rows, cols)` C-ordered array.
fn transpose(data: &[f64], rows: usize, cols: usize) -> Vec<f64> {
    (0..cols)
        .flat_map(|c| (0..rows).map(move |r| data[r * cols + c]))
        .collect()
}

fn write_field(path: PathBuf, grid: &Grid, data: &[f64], peer_layout: bool) -> Result<()> {
    let (nx, ny) = (grid.nx(), grid.ny());
    if peer_layout {
        npy::write(path, &[nx, ny], &transpose(data, ny, nx))
    } else {
        npy::write(path, &[ny, nx], data)
    }
}

/// The final state (fields in `f64`), the timed seconds and the thread count.
struct Timed {
    v: Vec<f64>,
    w: Vec<f64>,
    seconds: f64,
    threads: usize,
}

/// Runs `args.steps` steps in precision `T` from `v0`, `w0` after `args.warmup`
/// untimed ones.
fn timed_run<T: Real>(args: &Args, grid: Grid, v0: Vec<f64>, w0: Vec<f64>) -> Result<Timed> {
    let model = AlievPanfilov::default()
        .to_precision::<T>()
        .with_kernel(args.kernel);
    let diffusion = ConstantDiagonal::try_new(grid, args.dxx, args.dyy)?.to_precision::<T>();
    let mut stepper = TissueStepper::try_new(model, diffusion, args.scheme.into(), args.dt)?;
    let start = TissueState::from_fields(&grid, &AlievPanfilov::default(), 0.0, v0, w0)?
        .to_precision::<T>()?;
    if let Some(threads) = args.threads {
        host::ensure_threads("--threads", threads)?;
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()
        .map_err(|e| Error::Config(format!("thread pool: {e}")))?;
    let (state, seconds) = pool.install(|| -> Result<_> {
        let mut warm = start.clone();
        stepper.run(&mut warm, args.warmup, &NoSource)?;
        let mut state = start;
        let t0 = Instant::now();
        stepper.run(&mut state, args.steps, &NoSource)?;
        Ok((state, t0.elapsed().as_secs_f64()))
    })?;
    let state = state.to_precision::<f64>()?;
    let w = state.state_field(0);
    Ok(Timed {
        v: state.into_parts().1,
        w,
        seconds,
        threads: pool.current_num_threads(),
    })
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    let v = read_field(&args.v0, args.peer_layout)?;
    let w = read_field(&args.w0, args.peer_layout)?;
    if (w.nx, w.ny) != (v.nx, v.ny) {
        return Err(Error::ShapeMismatch {
            what: "w0",
            expected: format!("the shape of v0 ({} x {})", v.ny, v.nx),
            found: format!("{} x {}", w.ny, w.nx),
        });
    }
    let grid = Grid::try_new(v.nx, v.ny, args.h, [0.0, 0.0])?;
    let run = match args.precision {
        Precision::F64 => timed_run::<f64>(&args, grid, v.data, w.data)?,
        Precision::F32 => timed_run::<f32>(&args, grid, v.data, w.data)?,
    };
    std::fs::create_dir_all(&args.out).map_err(|e| Error::io(&args.out, e))?;
    write_field(args.out.join("v.npy"), &grid, &run.v, args.peer_layout)?;
    write_field(args.out.join("w.npy"), &grid, &run.w, args.peer_layout)?;
    let updates = (grid.len() * args.steps) as f64;
    say!(
        "{{\"impl\": \"cardiomech\", \"nx\": {}, \"ny\": {}, \"steps\": {}, \"scheme\": \"{}\", \"precision\": \"{}\", \"kernel\": \"{}\", \"cpu\": \"{}\", \"threads\": {}, \"seconds\": {:.6}, \"cell_updates_per_s\": {:.6e}, \"checksum_sum_v\": {:e}, \"checksum_sum_w\": {:e}}}",
        grid.nx(),
        grid.ny(),
        args.steps,
        cardiomech::ionic::Scheme::from(args.scheme),
        args.precision,
        args.kernel.resolve(),
        Cpu::host().model_name,
        run.threads,
        run.seconds,
        updates / run.seconds,
        run.v.iter().sum::<f64>(),
        run.w.iter().sum::<f64>(),
    )?;
    Ok(())
}
