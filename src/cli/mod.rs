//! Subcommands of the `cardiomech` program, one module each.

pub mod cell;
pub mod rigid;
pub mod mech;
pub mod analyze;
