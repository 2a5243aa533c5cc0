//! File formats: NPY arrays, checkpoints, pictures.

pub mod npy;
