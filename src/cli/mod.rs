//! Subcommands of the `cardiomech` program, one module each.
