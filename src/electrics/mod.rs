//! The tissue stepper, the configured tissue and its pre-run, spiral-initiation
//! protocols and electrical observables.

mod bands;
pub mod observables;
pub mod protocol;
pub mod setup;
pub mod tissue;

pub use setup::{Prerun, Tissue};
pub use tissue::{NoSource, NodeTrace, Source, TissueState, TissueStepper};
