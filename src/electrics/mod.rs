//! The tissue stepper, spiral-initiation protocols and electrical observables.

pub mod observables;
