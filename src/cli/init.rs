//! `cardiomech init`: the rigid pre-run that makes the shared initial condition.

use std::path::PathBuf;

use cardiomech::study::run_init;

/// Arguments of `cardiomech init`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    kernel: super::KernelFlag,
    /// TOML configuration (defaults: `cardiomech config --print-default`).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Output directory (state.chk, summary.json, v.png, w.png).
    #[arg(long, default_value = "out/init")]
    out: PathBuf,
}

/// Runs the pre-run and reports the spiral's period, wavelengths and tips.
pub fn run(args: Args) -> cardiomech::Result<()> {
    let mut config = super::load_config(args.config.as_deref())?;
    args.kernel.apply(&mut config);
    let (_, summary) = run_init(&config, &args.out)?;
    say!(
        "init: t = {}, period = {}, wavelength x = {}, y = {}, {} tips {:?} ({:.2} s) -> {}",
        summary.t,
        fmt_opt(summary.period),
        fmt_opt(summary.wavelength_x),
        fmt_opt(summary.wavelength_y),
        summary.tips.len(),
        summary.tips,
        summary.seconds,
        args.out.display()
    )?;
    Ok(())
}

fn fmt_opt(x: Option<f64>) -> String {
    x.map_or("none".into(), |x| format!("{x:.2}"))
}
