//! `cardiomech config`: the complete configuration with every default.

use cardiomech::study::Config;

/// Arguments of `cardiomech config`.
#[derive(clap::Args)]
pub struct Args {
    /// Print the complete default configuration as TOML.
    #[arg(long)]
    print_default: bool,
}

/// Prints the default configuration.
pub fn run(args: Args) -> cardiomech::Result<()> {
    if !args.print_default {
        return Err(cardiomech::Error::Config(
            "nothing to do: use `cardiomech config --print-default`".into(),
        ));
    }
    super::write_stdout(format_args!("{}", Config::default().to_toml_complete()))?;
    Ok(())
}
