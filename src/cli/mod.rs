//! Subcommands of the `cardiomech` program, one module each.

pub mod analyze;
pub mod cell;
pub mod config;
pub mod init;
pub mod mech;
pub mod rigid;
pub mod run;
pub mod sweep;

use std::io::IsTerminal;
use std::path::Path;

use cardiomech::study::Config;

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
