//! `cardiomech cell`: one Aliev–Panfilov cell, optionally held at a fixed stretch.

use std::io::Write;
use std::path::PathBuf;

use cardiomech::ionic::cell::{CellRun, HeldStretch};
use cardiomech::ionic::{AlievPanfilov, Scheme};
use cardiomech::{Error, Result};

/// Integrate a single Aliev–Panfilov cell and write its trace as CSV (`t,v,w`).
#[derive(clap::Args, Debug)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    /// Initial potential.
    #[arg(long, default_value_t = 0.3)]
    pub v0: f64,
    /// Initial recovery variable.
    #[arg(long, default_value_t = 0.0)]
    pub w0: f64,
    /// Held squared fibre stretch Ic = |F n|^2 (SAC active when Ic > 1).
    #[arg(long, default_value_t = 1.0)]
    pub ic: f64,
    /// SAC conductance Gs (source -Gs (Ic - 1)(v - 1)).
    #[arg(long, default_value_t = 0.0)]
    pub gs: f64,
    /// Time step.
    #[arg(long, default_value_t = 0.02)]
    pub dt: f64,
    /// End time.
    #[arg(long, default_value_t = 100.0)]
    pub t_end: f64,
    /// Reaction scheme.
    #[arg(long, value_enum, default_value_t = SchemeArg::SemiImplicit)]
    pub scheme: SchemeArg,
    /// Output CSV file.
    #[arg(long)]
    pub out: PathBuf,
    /// Excitability k.
    #[arg(long, default_value_t = 8.0)]
    pub k: f64,
    /// Excitation threshold a1.
    #[arg(long, default_value_t = 0.15)]
    pub a1: f64,
    /// Recovery offset a2.
    #[arg(long, default_value_t = 0.15)]
    pub a2: f64,
    /// Recovery rate eps.
    #[arg(long, default_value_t = 0.002)]
    pub eps: f64,
    /// Recovery coefficient mu1.
    #[arg(long, default_value_t = 0.2)]
    pub mu1: f64,
    /// Recovery coefficient mu2.
    #[arg(long, default_value_t = 0.3)]
    pub mu2: f64,
}

/// Command-line names of [`Scheme`].
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum SchemeArg {
    /// The paper's semi-implicit step (eqs. (29)-(30)).
    SemiImplicit,
    /// Forward Euler.
    ExplicitEuler,
}

impl From<SchemeArg> for Scheme {
    fn from(s: SchemeArg) -> Self {
        match s {
            SchemeArg::SemiImplicit => Scheme::SemiImplicit,
            SchemeArg::ExplicitEuler => Scheme::ExplicitEuler,
        }
    }
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    let model = AlievPanfilov::try_new(args.k, args.a1, args.a2, args.eps, args.mu1, args.mu2)?;
    let run = CellRun {
        dt: args.dt,
        t_end: args.t_end,
        scheme: args.scheme.into(),
        stretch: HeldStretch {
            gs: args.gs,
            ic: args.ic,
        },
    };
    let trace = run.run(&model, args.v0, &[args.w0])?;
    let io = |e| Error::io(&args.out, e);
    let mut out = std::io::BufWriter::new(std::fs::File::create(&args.out).map_err(io)?);
    writeln!(out, "t,v,w").map_err(io)?;
    for ((t, v), w) in trace.t.iter().zip(&trace.v).zip(trace.state(0)) {
        writeln!(out, "{t},{v},{w}").map_err(io)?;
    }
    out.flush().map_err(io)?;
    let ap = trace.action_potential(0.0);
    say!("peak {:.6} at t = {:.4}", ap.peak, ap.t_peak)?;
    match ap.apd90 {
        Some(apd) => say!("APD90 {apd:.4}")?,
        None => say!("APD90 none (no action potential, or no repolarisation by t_end)")?,
    }
    Ok(())
}
