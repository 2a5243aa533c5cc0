//! Subcommands of the `cardiomech` program, one module each, and the program's one way
//! of writing to stdout and stderr ([`say!`], [`note!`]).

/// `println!` that cannot panic: writes a line to stdout through [`write_stdout`] and
/// returns its `Result`.
macro_rules! say {
    ($($arg:tt)*) => {
        $crate::cli::write_stdout(format_args!("{}\n", format_args!($($arg)*)))
    };
}

/// `eprintln!` that cannot panic: writes a line to stderr through [`write_stderr`].
macro_rules! note {
    ($($arg:tt)*) => {
        $crate::cli::write_stderr(format_args!("{}\n", format_args!($($arg)*)))
    };
}

pub mod analyze;
pub mod cell;
pub mod config;
pub mod init;
pub mod mech;
pub mod rigid;
pub mod run;
pub mod sweep;

use std::io::{IsTerminal, Write};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use cardiomech::study::Config;

/// The `--kernel` flag of the commands that read a configuration (`init`, `run`,
/// `sweep`).
#[derive(clap::Args)]
pub struct KernelFlag {
    /// Aliev–Panfilov kernel variant: auto (the CPU's, see `docs/electrics.md`),
    /// division-free or divide (default: the configuration's `[tissue] kernel`, auto).
    #[arg(long)]
    kernel: Option<cardiomech::ionic::Kernel>,
}

impl KernelFlag {
    /// Sets `[tissue] kernel` of `config` if the flag was given.
    pub fn apply(&self, config: &mut Config) {
        if let Some(kernel) = self.kernel {
            config.tissue.kernel = kernel;
        }
    }
}

/// The configuration in `path`, or the defaults.
pub fn load_config(path: Option<&Path>) -> cardiomech::Result<Config> {
    path.map_or_else(|| Ok(Config::default()), Config::from_toml_file)
}

/// A progress bar on a terminal, hidden otherwise.
pub fn progress_bar(what: &str) -> indicatif::ProgressBar {
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(0);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg} [{bar:40}] {pos}/{len} intervals, {elapsed} elapsed, ETA {eta}",
        )
        .expect("valid progress template"),
    );
    bar.set_message(what.to_string());
    bar
}

/// Set once stdout turned out to be a closed pipe.
static STDOUT_CLOSED: AtomicBool = AtomicBool::new(false);

/// Writes `text` to stdout and flushes it. A closed pipe (`cardiomech ... | head -1`)
/// silences stdout for the rest of the process, as it would end a Unix tool, while the
/// command goes on with its files and exits as it would have; any other failure (a full
/// device, `> /dev/full`) is an error that names stdout.
///
/// # Errors
/// [`cardiomech::Error::Io`] for `<stdout>` unless the failure is a closed pipe.
pub fn write_stdout(text: std::fmt::Arguments<'_>) -> cardiomech::Result<()> {
    if STDOUT_CLOSED.load(Ordering::Relaxed) {
        return Ok(());
    }
    let mut out = std::io::stdout().lock();
    match out.write_fmt(text).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {
            STDOUT_CLOSED.store(true, Ordering::Relaxed);
            Ok(())
        }
        Err(e) => Err(cardiomech::Error::io("<stdout>", e)),
    }
}

/// Writes `text` to stderr; a failure is dropped (there is nowhere left to report it;
/// the exit code still says whether the command failed).
pub fn write_stderr(text: std::fmt::Arguments<'_>) {
    let mut err = std::io::stderr().lock();
    let _ = err.write_fmt(text).and_then(|()| err.flush());
}
