//! The tissue stepper, spiral-initiation protocols and electrical observables.

mod bands;
pub mod observables;
pub mod protocol;
pub mod tissue;

pub use tissue::{NoSource, Source, TissueState, TissueStepper};
