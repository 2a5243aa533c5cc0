//! The tissue stepper, spiral-initiation protocols and electrical observables.

pub mod observables;
pub mod protocol;
pub mod tissue;

pub use tissue::{NoSource, Source, TissueState, TissueStepper};
