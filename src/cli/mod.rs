//! Subcommands of the `cardiomech` program, one module each.

pub mod mech;
