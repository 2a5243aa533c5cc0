//! # cardiomech
//!
//! Cardiac electromechanics on a periodic 2D tissue: Aliev–Panfilov excitation with a
//! stretch-activated current, diffusing in the deformed configuration, coupled to an
//! active-strain hyperelastic tissue solved quasi-statically, and the correlation
//! analysis that classifies spiral waves as stable, unstable or vanishing
//! (Nobile et al., "Spiral waves on a contractile tissue"; see `docs/`).
//!
//! ## Architecture
//!
//! | module | concept |
//! |---|---|
//! | [`grid`] | periodic grids and the field layout |
//! | [`fd`] | finite-difference operators (gradient, divergence, `Div(K Grad v)`) |
//! | [`ionic`] | the [`ionic::IonicModel`] trait, the Aliev–Panfilov model and its kernel variants |
//! | [`host`] | the machine: the CPU's identity (from which kernel variants are chosen), limits on threads and memory |
//! | [`real`] | the float types (`f64`, `f32`) of the rigid electrical path |
//! | [`electrics`] | the tissue stepper, the configured tissue and pre-run ([`electrics::Tissue`], [`electrics::Prerun`]), spiral initiation, observables |
//! | [`kinematics`] | `F = Fe Fo`, activation laws |
//! | [`constitutive`] | strain energies and the active-strain composition |
//! | [`mechanics`] | the periodic quasi-static solver |
//! | [`fibres`] | fibre fields: uniform or one direction per node |
//! | [`transfer`] | restriction and prolongation between the electrical and mechanics grids, the deformation at the electrical nodes |
//! | [`conduction`] | the diffusion tensor in the deformed configuration |
//! | [`sac`] | the stretch-activated current's formula (eq. (16)), for the cell and the tissue |
//! | [`coupled`] | the coupled stepper of any ionic model, strain energy, activation law and SAC, its observers |
//! | [`analysis`] | cross-correlation `Cmax(t)`, indicators, classification |
//! | [`measure`] | what researchers measure on a run: spiral tips over time, the pseudo-ECG, activation times and conduction velocity |
//! | [`study`] | configuration, the cached initial condition, one coupled case of any models (record, checkpoint, resume, outputs) |
//! | [`sweep`] | the `(beta, Gs)` stability map, or a sweep of any one or two configuration keys: resumable, parallel, sharded |
//! | [`io`] | NPY, checkpoints, pictures, VTK |
//! | [`error`] | the crate's [`Error`] and its checks |
//!
//! Fields are plain `Vec<f64>` in the layout documented in [`grid`].
//!
//! ## Quick start
//!
//! One of the paper's cases (β = 0.2, Gs = 0.3) from Rust, with every output of
//! `cardiomech run` and resume from its checkpoint:
//!
//! ```no_run
//! use cardiomech::study::{self, Config, Restart};
//!
//! let mut config = Config::default(); // or Config::from_toml_file("my.toml")?
//! config.set_beta(0.2)?;
//! config.set_gs(0.3);
//! let init = study::load_or_run_init(&config, "out/init".as_ref())?;
//! let out = std::path::Path::new("out/run_beta0.2_gs0.3");
//! let summary = study::run_case(&config, init, out, Restart::Resume, &mut |_| {})?;
//! println!("{}", summary.analysis.indicators.classification.label());
//! # Ok::<(), cardiomech::Error>(())
//! ```
//!
//! Models of your own run through the same [`study::Case`]: see `docs/extending.md`,
//! `examples/coupled_custom.rs` (an ionic model) and `examples/custom_energy.rs` (a
//! strain energy).
#![deny(missing_docs)]
// Negated comparisons (`!(x > 0.0)`) are used on purpose: they are true for NaN, which is
// how the crate rejects non-finite values in one test.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod analysis;
pub mod conduction;
pub mod constitutive;
pub mod coupled;
pub mod electrics;
pub mod error;
pub mod fd;
pub mod fibres;
pub mod grid;
pub mod host;
pub mod io;
pub mod ionic;
pub mod kinematics;
pub mod measure;
pub mod mechanics;
pub mod real;
pub mod sac;
pub mod study;
pub mod sweep;
pub mod transfer;

pub use error::{Error, Result};
pub use grid::Grid;
pub use real::Real;
