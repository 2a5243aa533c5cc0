//! What spiral-wave researchers measure on a run, sample by sample, on a rigid or a
//! moving tissue.
//!
//! | module | measurement |
//! |---|---|
//! | [`tips`] | spiral tips tracked over time: trajectories, births, deaths, collisions, rotation period, meander, drift |
//! | [`activation`] | local activation times of every beat, conduction velocity in the reference and deformed configurations |
//! | [`ecg`] | the pseudo-ECG at electrodes above the sheet, on the rigid or the deformed tissue |
//!
//! Each measurement is a plain struct fed with fields sample by sample (usable in any
//! stepper loop), with `save`/`restore` into a [`crate::io::Checkpoint`] so that a
//! resumed run measures bit for bit what an uninterrupted one does; the study layer
//! runs them as observers of every case ([`crate::study`]).

pub mod activation;
pub mod ecg;
pub mod tips;

pub use activation::ActivationTimes;
pub use ecg::{Placement, PseudoEcg};
pub use tips::{TipEvent, TipEventKind, TipRow, TipStatistics, TipTracker};
