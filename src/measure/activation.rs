//! Local activation times of every node for every beat, and the conduction velocity
//! from their gradient, in the reference and the deformed configuration.
//!
//! **Activation time.** Beat `k` of a node is its `k`-th upward crossing of the level
//! (default `v = 0.5`), located by linear interpolation between samples
//! ([`ActivationTimes::record`]).
//!
//! **Conduction velocity.** Where the activation time `T(X)` of a beat is known at a
//! node and its four neighbours, and the neighbours were activated within `max_delay`
//! of each other (the same wave: no wave break or collision inside the stencil), the
//! propagation vector in the reference configuration is `Grad T / |Grad T|^2`
//! (`Grad T` by centred differences), its length the conduction velocity
//! `c_ref = 1 / |Grad T|` (length / time). On the deformed tissue, `grad_x T = F^-T
//! Grad T` ([`crate::transfer::Deformation`] at the node) and `c_def = 1 / |F^-T Grad
//! T|`: the speed in the spatial frame.

use std::path::Path;

use crate::constitutive::{Mat2, Vec2};
use crate::electrics::observables::upward_crossing;
use crate::error::{ensure_finite, ensure_positive, Error, Result};
use crate::grid::Grid;
use crate::io::Checkpoint;
use crate::transfer::Deformation;

/// The conduction velocity of a beat at every node (`NaN` where undefined) and the
/// unit propagation directions (reference configuration).
pub type VelocityField = (Vec<f64>, Vec<[f64; 2]>);

/// The activation times of every node, beat by beat, fed map by map (plan once).
#[derive(Clone, Debug, PartialEq)]
pub struct ActivationTimes {
    grid: Grid,
    level: f64,
    last: Option<f64>,
    previous: Vec<f64>,
    /// `beats[k][node]`: the time of the node's `k`-th activation (`NaN`: not yet).
    beats: Vec<Vec<f64>>,
    /// Activations of each node so far.
    counts: Vec<u32>,
    /// With [`ActivationTimes::with_gradients`]: `gradients[k][4 node..4 node + 4]`, the
    /// deformation gradient `(F11, F12, F21, F22)` at the node when it had its `k`-th
    /// activation (the sample's; `NaN`: not yet, or fed without one).
    gradients: Option<Vec<Vec<f64>>>,
}

impl ActivationTimes {
    /// No activations yet, for fields on `grid`, crossings of `level`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if `level` is not finite.
    pub fn try_new(grid: Grid, level: f64) -> Result<Self> {
        ensure_finite("activation level", level)?;
        Ok(Self {
            grid,
            level,
            last: None,
            previous: grid.zeros(),
            beats: Vec::new(),
            counts: vec![0; grid.len()],
            gradients: None,
        })
    }

    /// Also keeps the deformation gradient of every activation, for the speed in the
    /// deformed configuration ([`ActivationTimes::deformed_velocity`]): four more maps
    /// per beat.
    pub fn with_gradients(mut self) -> Self {
        self.gradients = Some(Vec::new());
        self
    }

    /// The grid of the maps.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// Feeds the potential map `v` at time `t`.
    ///
    /// # Errors
    /// [`Error::ShapeMismatch`] if `v` does not fit the grid; [`Error::InvalidParameter`]
    /// if `t` is not finite or does not increase.
    pub fn record(&mut self, t: f64, v: &[f64]) -> Result<()> {
        self.record_deformed(t, v, None)
    }

    /// [`ActivationTimes::record`] of a sample whose deformation gradient at the nodes
    /// is `deformation` (kept with each activation it sees, if
    /// [`ActivationTimes::with_gradients`]).
    ///
    /// # Errors
    /// As [`ActivationTimes::record`]; [`Error::ShapeMismatch`] for a deformation of
    /// another grid.
    pub fn record_deformed(
        &mut self,
        t: f64,
        v: &[f64],
        deformation: Option<&Deformation>,
    ) -> Result<()> {
        self.grid.check_len("potential map", v)?;
        if let Some(d) = deformation.filter(|d| d.grid() != &self.grid) {
            return Err(Error::ShapeMismatch {
                what: "deformation of the activation times",
                expected: format!("{:?}", self.grid),
                found: format!("{:?}", d.grid()),
            });
        }
        ensure_finite("sample time", t)?;
        if let Some(t0) = self.last {
            if t <= t0 {
                return Err(Error::InvalidParameter {
                    name: "sample time",
                    value: t,
                    reason: "must increase from sample to sample",
                });
            }
            for node in 0..v.len() {
                if let Some(s) = upward_crossing(self.previous[node], v[node], self.level) {
                    let beat = self.counts[node] as usize;
                    if beat == self.beats.len() {
                        self.beats.push(vec![f64::NAN; v.len()]);
                    }
                    self.beats[beat][node] = t0 + s * (t - t0);
                    self.counts[node] += 1;
                    if let Some(gradients) = &mut self.gradients {
                        if beat == gradients.len() {
                            gradients.push(vec![f64::NAN; 4 * v.len()]);
                        }
                        if let Some(d) = deformation {
                            let f = d.at(node);
                            gradients[beat][4 * node..4 * node + 4].copy_from_slice(&[
                                f[(0, 0)],
                                f[(0, 1)],
                                f[(1, 0)],
                                f[(1, 1)],
                            ]);
                        }
                    }
                }
            }
        }
        self.previous.copy_from_slice(v);
        self.last = Some(t);
        Ok(())
    }

    /// The activation-time maps, one per beat (`NaN` where a node has not had it).
    pub fn beats(&self) -> &[Vec<f64>] {
        &self.beats
    }

    /// The speed of beat `beat` in the deformed configuration, `1 / |F^-T Grad T|` with
    /// each node's `F` of its activation, and the propagation directions (as
    /// [`conduction_velocity`]); `None` without [`ActivationTimes::with_gradients`] or
    /// past the last beat.
    pub fn deformed_velocity(&self, beat: usize, max_delay: f64) -> Option<Result<VelocityField>> {
        let (times, f) = (self.beats.get(beat)?, self.gradients.as_ref()?.get(beat)?);
        let at = |k: usize| Mat2::new(f[4 * k], f[4 * k + 1], f[4 * k + 2], f[4 * k + 3]);
        Some(velocity(&self.grid, times, Some(&at), max_delay))
    }

    /// The fraction of nodes activated at least once.
    pub fn activated_fraction(&self) -> f64 {
        self.counts.iter().filter(|&&c| c > 0).count() as f64 / self.counts.len() as f64
    }

    /// Adds the state to `chk` (arrays `activation_beats`, `activation_counts`,
    /// `activation_previous`, `activation_last`).
    pub fn save(&self, chk: Checkpoint) -> Checkpoint {
        let chk = chk
            .with_array(arrays::BEATS, self.beats.concat())
            .with_array(
                arrays::COUNTS,
                self.counts.iter().map(|&c| f64::from(c)).collect(),
            )
            .with_array(arrays::PREVIOUS, self.previous.clone())
            .with_array(arrays::LAST, self.last.into_iter().collect());
        match &self.gradients {
            Some(g) => chk.with_array(arrays::GRADIENTS, g.concat()),
            None => chk,
        }
    }

    /// Restores what [`ActivationTimes::save`] stored in `chk` (read from `path`).
    /// Nothing is changed on error.
    ///
    /// # Errors
    /// [`Error::Format`] for missing or inconsistent arrays.
    pub fn restore(&mut self, chk: &Checkpoint, path: &Path) -> Result<()> {
        let n = self.grid.len();
        let beats = chk.array(arrays::BEATS)?;
        let counts = chk.array_of_len(arrays::COUNTS, n)?;
        let previous = chk.array_of_len(arrays::PREVIOUS, n)?;
        let last = chk.array(arrays::LAST)?;
        let counts: Vec<u32> = counts
            .iter()
            .map(|&c| {
                (c >= 0.0 && c.fract() == 0.0 && c <= f64::from(u32::MAX)).then_some(c as u32)
            })
            .collect::<Option<_>>()
            .ok_or_else(|| Error::format(path, "damaged activation_counts"))?;
        let max = counts.iter().copied().max().unwrap_or(0) as usize;
        if beats.len() != max * n || last.len() > 1 {
            return Err(Error::format(path, "activation arrays do not fit together"));
        }
        let gradients = match &self.gradients {
            Some(_) => {
                let g = chk.array_of_len(arrays::GRADIENTS, 4 * max * n)?;
                Some(g.chunks(4 * n).map(<[f64]>::to_vec).collect())
            }
            None => None,
        };
        self.gradients = gradients;
        self.beats = beats.chunks(n).map(<[f64]>::to_vec).collect();
        self.counts = counts;
        self.previous = previous.to_vec();
        self.last = last.first().copied();
        Ok(())
    }
}

/// Names of the activation arrays in a checkpoint.
pub mod arrays {
    /// The beats' maps, concatenated.
    pub const BEATS: &str = "activation_beats";
    /// Activations per node.
    pub const COUNTS: &str = "activation_counts";
    /// The last map fed.
    pub const PREVIOUS: &str = "activation_previous";
    /// Its time (empty before the first map).
    pub const LAST: &str = "activation_last";
    /// The deformation gradients of the activations, beat by beat (with
    /// [`super::ActivationTimes::with_gradients`]).
    pub const GRADIENTS: &str = "activation_gradients";
}

/// The conduction velocity of one beat at every node (`NaN` where it is not defined:
/// a neighbour not activated, or activated more than `max_delay` apart from the
/// opposite one, or a flat `T`).
///
/// With `deformation`, the speed in the deformed configuration `1 / |F^-T Grad T|`;
/// without, the reference one `1 / |Grad T|`. Also returns the propagation
/// directions (unit vectors of `Grad T`, reference configuration) for
/// [`mean_velocity_along`].
///
/// # Errors
/// [`Error::ShapeMismatch`] for a map or deformation of another grid;
/// [`Error::InvalidParameter`] for a non-positive `max_delay`.
pub fn conduction_velocity(
    grid: &Grid,
    times: &[f64],
    deformation: Option<&Deformation>,
    max_delay: f64,
) -> Result<VelocityField> {
    if let Some(d) = deformation {
        if d.grid() != grid {
            return Err(Error::ShapeMismatch {
                what: "deformation of the conduction velocity",
                expected: format!("{grid:?}"),
                found: format!("{:?}", d.grid()),
            });
        }
    }
    let at = deformation.map(|d| move |k: usize| d.at(k));
    velocity(
        grid,
        times,
        at.as_ref().map(|f| f as &dyn Fn(usize) -> Mat2),
        max_delay,
    )
}

/// [`conduction_velocity`] with the deformation gradient of node `k` given by `f(k)`.
fn velocity(
    grid: &Grid,
    times: &[f64],
    f: Option<&dyn Fn(usize) -> Mat2>,
    max_delay: f64,
) -> Result<VelocityField> {
    grid.check_len("activation map", times)?;
    ensure_positive("max_delay", max_delay)?;
    let mut speed = vec![f64::NAN; grid.len()];
    let mut direction = vec![[f64::NAN; 2]; grid.len()];
    for j in 0..grid.ny() {
        let (jm, jp) = grid.neighbours_y(j);
        for i in 0..grid.nx() {
            let (im, ip) = grid.neighbours_x(i);
            let k = grid.idx(i, j);
            let [l, r, b, t] = [
                grid.idx(im, j),
                grid.idx(ip, j),
                grid.idx(i, jm),
                grid.idx(i, jp),
            ]
            .map(|n| times[n]);
            let (dx, dy) = (r - l, t - b);
            let known = [l, r, b, t, times[k]].iter().all(|x| x.is_finite());
            if !known || dx.abs() > max_delay || dy.abs() > max_delay {
                continue;
            }
            let grad = Vec2::new(dx, dy) / (2.0 * grid.h());
            let norm = grad.norm();
            if norm == 0.0 {
                continue;
            }
            direction[k] = [grad.x / norm, grad.y / norm];
            let spatial = match f {
                Some(f) => spatial_gradient(&f(k), &grad),
                None => grad,
            };
            speed[k] = 1.0 / spatial.norm();
        }
    }
    Ok((speed, direction))
}

/// `F^-T g`.
fn spatial_gradient(f: &Mat2, g: &Vec2) -> Vec2 {
    let j = f.determinant();
    // F^-T = adj(F)^T / J, adj(F)^T = [[F22, -F21], [-F12, F11]]
    Vec2::new(
        f[(1, 1)] * g.x - f[(1, 0)] * g.y,
        -f[(0, 1)] * g.x + f[(0, 0)] * g.y,
    ) / j
}

/// The mean of `speed` over the nodes whose propagation direction lies within
/// `tolerance` radians of the line of the unit vector `axis(node)` (either sense; e.g.
/// the node's fibre); `None` if there is none.
pub fn mean_velocity_along(
    speed: &[f64],
    direction: &[[f64; 2]],
    axis: impl Fn(usize) -> [f64; 2],
    tolerance: f64,
) -> Option<f64> {
    let cos = tolerance.cos();
    let (sum, n) = speed
        .iter()
        .zip(direction)
        .enumerate()
        .filter(|(k, (s, d))| {
            let a = axis(*k);
            s.is_finite() && (d[0] * a[0] + d[1] * a[1]).abs() >= cos
        })
        .fold((0.0, 0usize), |(sum, n), (_, (s, _))| (sum + s, n + 1));
    (n > 0).then(|| sum / n as f64)
}
