//! `cardiomech rigid`: a rigid-tissue run of any shipped ionic model (Aliev–Panfilov by
//! default) from given NPY fields, timed, in `f64` or `f32` (`--precision`; the files
//! stay float64 either way).

use std::path::PathBuf;
use std::time::Instant;

use cardiomech::electrics::{NoSource, TissueState, TissueStepper};
use cardiomech::fd::ConstantDiagonal;
use cardiomech::host::{self, Cpu};
use cardiomech::io::npy;
use cardiomech::ionic::{IonicModel, Kernel};
use cardiomech::real::Precision;
use cardiomech::study::{with_ionic_model, Config, IonicChoice, IonicVisitor};
use cardiomech::{Error, Grid, Real, Result};

use super::cell::{ionic_choice, ModelArg, SchemeArg};

/// Steps the rigid tissue (paper parameters, h = 1, D = diag(dxx, dyy)) from `v0`, `w0`
/// and writes the final `v.npy`, `w.npy`; prints one JSON line with the throughput and
/// the field sums (the checksums of the peer scripts). With another `--model`, the
/// states come from `--state NAME=FILE` (rest where not given) and every state is
/// written as `NAME.npy`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Initial potential, NPY float64 of shape (ny, nx) (`V[j, i]`), or (nx, ny) with
    /// `--peer-layout`.
    #[arg(long)]
    pub v0: PathBuf,
    /// Initial recovery variable, same shape and layout as `--v0` (aliev-panfilov only,
    /// and required there).
    #[arg(long)]
    pub w0: Option<PathBuf>,
    /// Ionic model (its default parameters).
    #[arg(long, value_enum, default_value_t = ModelArg::AlievPanfilov)]
    pub model: ModelArg,
    /// Published parameter set of the model (fenton-karma: br (default), mbr, mlr-i, gp;
    /// bueno-orovio: epi (default), endo, m, pb, tnnp).
    #[arg(long)]
    pub preset: Option<String>,
    /// Initial field of one state of a model other than aliev-panfilov, `NAME=FILE`
    /// (NPY, same shape and layout as `--v0`; repeatable; states not given start at
    /// the model's rest).
    #[arg(long = "state", value_name = "NAME=FILE")]
    pub states: Vec<String>,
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
    /// Bands of rows per thread of the parallel region (default 1,
    /// `electrics::BANDS_PER_THREAD`; bands keep at least 4096 cells): a speed setting
    /// only, it changes no bit of the result.
    #[arg(long)]
    pub bands_per_thread: Option<usize>,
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
    /// division-free or divide (the other models have one).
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

/// The final state (fields in `f64`: `v`, then every state), the timed seconds and
/// the thread count.
struct Timed {
    v: Vec<f64>,
    states: Vec<(&'static str, Vec<f64>)>,
    seconds: f64,
    threads: usize,
    /// Bands of the parallel region.
    bands: usize,
}

/// Runs `args.steps` steps of the visited model in its precision from `v0` and the
/// cell-major `states0` after `args.warmup` untimed ones.
struct TimedRun<'a> {
    args: &'a Args,
    grid: Grid,
    v0: Vec<f64>,
    states0: Vec<f64>,
}

impl IonicVisitor for TimedRun<'_> {
    type Output = Timed;

    fn visit<T: Real, M: IonicModel<T> + Clone + 'static>(self, model: M) -> Result<Timed> {
        let Self {
            args,
            grid,
            v0,
            states0,
        } = self;
        let narrow = |x: Vec<f64>| x.into_iter().map(T::narrow).collect();
        let start = TissueState::from_fields(&grid, &model, 0.0, narrow(v0), narrow(states0))?;
        let diffusion = ConstantDiagonal::try_new(grid, args.dxx, args.dyy)?.to_precision::<T>();
        let names = model.state_names().to_vec();
        let mut stepper = TissueStepper::try_new(model, diffusion, args.scheme.into(), args.dt)?;
        if let Some(threads) = args.threads {
            host::ensure_threads("--threads", threads)?;
        }
        if let Some(bands) = args.bands_per_thread {
            stepper =
                stepper
                    .with_bands_per_thread(bands)
                    .map_err(|_| Error::InvalidParameter {
                        name: "--bands-per-thread",
                        value: bands as f64,
                        reason: "must be at least 1",
                    })?;
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(args.threads.unwrap_or(0))
            .build()
            .map_err(|e| Error::Config(format!("thread pool: {e}")))?;
        let bands = pool.install(|| stepper.band_layout().1);
        let (state, seconds) = pool.install(|| -> Result<_> {
            let mut warm = start.clone();
            stepper.run(&mut warm, args.warmup, &NoSource)?;
            let mut state = start;
            let t0 = Instant::now();
            stepper.run(&mut state, args.steps, &NoSource)?;
            Ok((state, t0.elapsed().as_secs_f64()))
        })?;
        let state = state.to_precision::<f64>()?;
        let states = names
            .iter()
            .enumerate()
            .map(|(s, &name)| (name, state.state_field(s)))
            .collect();
        Ok(Timed {
            v: state.into_parts().1,
            states,
            seconds,
            threads: pool.current_num_threads(),
            bands,
        })
    }
}

/// The initial states of `config`'s model, cell-major: `--w0` for aliev-panfilov,
/// `--state NAME=FILE` (rest elsewhere) for the others.
fn initial_states(args: &Args, config: &Config, grid: &Grid) -> Result<Vec<f64>> {
    struct Rest;
    impl IonicVisitor for Rest {
        type Output = (Vec<&'static str>, Vec<f64>);
        fn visit<T: Real, M: IonicModel<T> + Clone + 'static>(self, m: M) -> Result<Self::Output> {
            let rest = m.resting_state().1.iter().map(|x| x.widen()).collect();
            Ok((m.state_names().to_vec(), rest))
        }
    }
    let (names, rest) = with_ionic_model(config, Precision::F64, Rest)?;
    let mut fields: Vec<Option<Field>> = names.iter().map(|_| None).collect();
    match (args.model, &args.w0) {
        (ModelArg::AlievPanfilov, None) => {
            return Err(Error::Config(
                "--w0 is required with --model aliev-panfilov".into(),
            ))
        }
        (ModelArg::AlievPanfilov, Some(w0)) => fields[0] = Some(read_field(w0, args.peer_layout)?),
        (_, Some(_)) => {
            return Err(Error::Config(format!(
            "--w0 is a flag of model aliev-panfilov: give the states of {} as --state NAME=FILE",
            names.join(", ")
        )))
        }
        (_, None) => {}
    }
    if args.model == ModelArg::AlievPanfilov && !args.states.is_empty() {
        return Err(Error::Config(
            "--state: aliev-panfilov takes its state w from --w0".into(),
        ));
    }
    for given in &args.states {
        let (name, file) = given
            .split_once('=')
            .ok_or_else(|| Error::Config(format!("--state {given}: expected NAME=FILE")))?;
        let s = names.iter().position(|&n| n == name).ok_or_else(|| {
            Error::Config(format!(
                "--state {given}: model {} has no state `{name}` (its states: {})",
                config.ionic.name(),
                names.join(", ")
            ))
        })?;
        fields[s] = Some(read_field(&PathBuf::from(file), args.peer_layout)?);
    }
    let ns = names.len();
    let mut states = vec![0.0; grid.len() * ns];
    for (s, field) in fields.into_iter().enumerate() {
        match field {
            Some(f) if (f.nx, f.ny) != (grid.nx(), grid.ny()) => {
                return Err(Error::ShapeMismatch {
                    what: names[s],
                    expected: format!("the shape of v0 ({} x {})", grid.ny(), grid.nx()),
                    found: format!("{} x {}", f.ny, f.nx),
                })
            }
            Some(f) => states
                .iter_mut()
                .skip(s)
                .step_by(ns)
                .zip(f.data)
                .for_each(|(x, y)| *x = y),
            None => states
                .iter_mut()
                .skip(s)
                .step_by(ns)
                .for_each(|x| *x = rest[s]),
        }
    }
    Ok(states)
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    let v = read_field(&args.v0, args.peer_layout)?;
    let grid = Grid::try_new(v.nx, v.ny, args.h, [0.0, 0.0])?;
    let mut config = Config {
        ionic: ionic_choice(args.model, args.preset.as_deref())?,
        ..Config::default()
    };
    config.tissue.kernel = args.kernel;
    let states0 = initial_states(&args, &config, &grid)?;
    let timed = TimedRun {
        args: &args,
        grid,
        v0: v.data,
        states0,
    };
    let run = with_ionic_model(&config, args.precision, timed)?;
    std::fs::create_dir_all(&args.out).map_err(|e| Error::io(&args.out, e))?;
    write_field(args.out.join("v.npy"), &grid, &run.v, args.peer_layout)?;
    for (name, field) in &run.states {
        write_field(
            args.out.join(format!("{name}.npy")),
            &grid,
            field,
            args.peer_layout,
        )?;
    }
    let updates = (grid.len() * args.steps) as f64;
    let sums: String = run
        .states
        .iter()
        .map(|(name, field)| format!(", \"checksum_sum_{name}\": {:e}", field.iter().sum::<f64>()))
        .collect();
    // the Aliev–Panfilov kernel variant, for that model only (as in `summary.json`)
    let kernel = match config.ionic {
        IonicChoice::AlievPanfilov(_) => format!(", \"kernel\": \"{}\"", args.kernel.resolve()),
        _ => String::new(),
    };
    say!(
        "{{\"impl\": \"cardiomech\", \"model\": \"{}\", \"nx\": {}, \"ny\": {}, \"steps\": {}, \"scheme\": \"{}\", \"precision\": \"{}\"{kernel}, \"cpu\": \"{}\", \"threads\": {}, \"bands\": {}, \"seconds\": {:.6}, \"cell_updates_per_s\": {:.6e}, \"checksum_sum_v\": {:e}{sums}}}",
        config.ionic.name(),
        grid.nx(),
        grid.ny(),
        args.steps,
        cardiomech::ionic::Scheme::from(args.scheme),
        args.precision,
        Cpu::host().model_name,
        run.threads,
        run.bands,
        run.seconds,
        updates / run.seconds,
        run.v.iter().sum::<f64>(),
    )?;
    Ok(())
}
