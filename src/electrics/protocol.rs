//! Spiral-initiation protocols (SPEC §4) and the rigid pre-run.
//!
//! Both protocols start from rest and lay down, on the rigid tissue, an excited segment
//! (`v = 1`) of length 80 along X and thickness 4 along Y, and an adjacent refractory
//! segment (`w = w_r`) of length 80 and thickness 3 overlapping it by one row (paper
//! §4.3). Regions are half-open coordinate boxes `x_min <= X < x_max`,
//! `y_min <= Y < y_max` (nodes `X_i = x0 + i h`, `Y_j = y0 + j h`), so on the paper grid
//! the excited segment `[-40, 40) x [0, 4)` is 80 x 4 nodes and the refractory one
//! `[-40, 40) x [-2, 1)` is 80 x 3 nodes sharing the row `Y = 0`.
//!
//! * [`Protocol::Literal`]: exactly that. In this model the refractory backing decays
//!   in a few time units (`dw/dt = -(eps + mu1 w / mu2) w` at `v = 0`), the wave closes
//!   into a ring and the ring annihilates on the torus: no spiral (SPEC §4, §7).
//! * [`Protocol::BrokenWave`] (default): the same start, then at `t = 30` every node
//!   outside the keep box (`X < -40`, `X >= 40` or `Y < 2`) is reset to rest
//!   (`v = w = 0`). The two free ends of the remaining wave curl into a counter-rotating
//!   spiral pair, which persists.
//! * [`Protocol::Pinwheels`]: no segments; a counter-rotating pair of phase
//!   singularities laid out from one paced cycle of a single cell ([`Pinwheels`]), for
//!   models whose action potential is long against the domain (`docs/ionic.md` §9).
//!
//! The refractory variable is the model's [recovery state](IonicModel::recovery_state)
//! (Aliev–Panfilov's `w`; Mitchell–Schaeffer's gate `h`, refractory at `w_r = 0`);
//! models without one are rejected with [`Error::Config`].

use serde::{Deserialize, Serialize};

use super::tissue::{NoSource, TissueState, TissueStepper};
use crate::error::{ensure_finite, ensure_non_negative, ensure_positive, Error, Result, Short};
use crate::fd::DiffusionOperator;
use crate::grid::Grid;
use crate::ionic::cell::{CellRun, HeldStretch, Pacing};
use crate::ionic::{IonicModel, Scheme};
use crate::real::Real;

/// A half-open box `[x[0], x[1]) x [y[0], y[1])` in material coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Region {
    /// `[x_min, x_max)`.
    pub x: [f64; 2],
    /// `[y_min, y_max)`.
    pub y: [f64; 2],
}

impl Region {
    /// Whether the point `(x, y)` lies in the box.
    pub fn contains(&self, [x, y]: [f64; 2]) -> bool {
        self.x[0] <= x && x < self.x[1] && self.y[0] <= y && y < self.y[1]
    }

    /// Whether the box contains a node of `grid` (per axis, the first node at or after
    /// the lower bound must lie before the upper one; no loop over the nodes).
    fn meets(&self, grid: &Grid) -> bool {
        let ([x0, y0], h) = (grid.origin(), grid.h());
        let axis = |[low, high]: [f64; 2], origin: f64, n: usize, at: &dyn Fn(usize) -> f64| {
            let first = ((low - origin) / h).ceil().max(0.0);
            if !(first < n as f64) {
                return false;
            }
            // the rounding of the coordinates decides, as in `contains`
            let k = first as usize;
            [k.saturating_sub(1), k, (k + 1).min(n - 1)]
                .into_iter()
                .any(|k| low <= at(k) && at(k) < high)
        };
        let (nx, ny) = (grid.nx(), grid.ny());
        axis(self.x, x0, nx, &|i| grid.coords(i, 0)[0])
            && axis(self.y, y0, ny, &|j| grid.coords(0, j)[1])
    }

    fn validate(&self) -> Result<()> {
        for &c in self.x.iter().chain(&self.y) {
            if c.is_nan() {
                return Err(Error::Config("protocol region bound is NaN".into()));
            }
        }
        Ok(())
    }
}

/// The excited and refractory segments shared by both protocols.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Segments {
    /// Where `v = 1` is set.
    pub excited: Region,
    /// Where `w = w_r` is set (after the excited segment, so the overlap gets both).
    pub refractory: Region,
    /// Recovery value of the refractory segment.
    pub w_r: f64,
}

impl Default for Segments {
    /// The paper's segments on the paper grid (80 x 4 excited, 80 x 3 refractory,
    /// one row of overlap), `w_r = 1`.
    fn default() -> Self {
        Self {
            excited: Region {
                x: [-40.0, 40.0],
                y: [0.0, 4.0],
            },
            refractory: Region {
                x: [-40.0, 40.0],
                y: [-2.0, 1.0],
            },
            w_r: 1.0,
        }
    }
}

/// The paper's literal initial condition (no intervention).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Literal {
    /// The segments (TOML: a `segments` sub-table).
    pub segments: Segments,
}

/// The default broken-wave protocol of SPEC §4.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BrokenWave {
    /// The segments (TOML: a `segments` sub-table).
    pub segments: Segments,
    /// Time of the break (rounded to a whole number of steps).
    pub break_time: f64,
    /// At the break, nodes with `keep_x[0] <= X < keep_x[1]` and `Y >= keep_y_min` keep
    /// their state; all others are reset to rest.
    pub keep_x: [f64; 2],
    /// See `keep_x`.
    pub keep_y_min: f64,
}

impl Default for BrokenWave {
    fn default() -> Self {
        Self {
            segments: Segments::default(),
            break_time: 30.0,
            keep_x: [-40.0, 40.0],
            keep_y_min: 2.0,
        }
    }
}

/// A plane wave started along one edge (S1): an excited band `width` wide at the low
/// edge of the domain along `along` and, across the periodic seam behind it, a
/// refractory band of the same width (`w = w_r`), so that the wave travels one way,
/// towards increasing `along`. For conduction-velocity measurements
/// ([`crate::measure::activation`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlaneWave {
    /// Direction of travel: `"x"` or `"y"`.
    pub along: Direction,
    /// Width of the excited and refractory bands (length units).
    pub width: f64,
    /// Recovery value of the refractory band.
    pub w_r: f64,
}

/// A direction of the grid.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Direction {
    /// Along X.
    #[default]
    X,
    /// Along Y.
    Y,
}

impl Default for PlaneWave {
    fn default() -> Self {
        Self {
            along: Direction::X,
            width: 4.0,
            w_r: 1.0,
        }
    }
}

impl PlaneWave {
    /// The excited and refractory bands on `grid`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a width that is not positive or leaves no room
    /// for the wave (more than a quarter of the domain).
    pub fn segments(&self, grid: &Grid) -> Result<Segments> {
        let ([x0, y0], [lx, ly]) = (grid.origin(), grid.extent());
        let length = match self.along {
            Direction::X => lx,
            Direction::Y => ly,
        };
        crate::error::ensure_positive("plane-wave width", self.width)?;
        if self.width > 0.25 * length {
            return Err(Error::InvalidParameter {
                name: "plane-wave width",
                value: self.width,
                reason: "must be at most a quarter of the domain along the wave",
            });
        }
        let (w, pad) = (self.width, 1.0);
        // the bands span the whole domain across the wave (with a margin: regions are
        // half-open boxes of coordinates)
        let across = |lo: f64, l: f64| [lo - pad, lo + l + pad];
        let (excited, refractory) = match self.along {
            Direction::X => (
                Region {
                    x: [x0, x0 + w],
                    y: across(y0, ly),
                },
                Region {
                    x: [x0 + lx - w, x0 + lx],
                    y: across(y0, ly),
                },
            ),
            Direction::Y => (
                Region {
                    x: across(x0, lx),
                    y: [y0, y0 + w],
                },
                Region {
                    x: across(x0, lx),
                    y: [y0 + ly - w, y0 + ly],
                },
            ),
        };
        Ok(Segments {
            excited,
            refractory,
            w_r: self.w_r,
        })
    }
}

/// A counter-rotating pair of pinwheels laid out from one paced cycle of a single cell,
/// for models whose action potential is long against the domain (Fenton–Karma,
/// Bueno-Orovio, Luo–Rudy 1991; `docs/ionic.md`), where the segment protocols leave no
/// lasting spiral.
///
/// A single cell of the tissue's model, from rest, is stimulated once at `0.12 cycle`
/// (`stimulus` added to `dv/dt` for `duration`) and integrated over `[0, cycle]` with
/// the stepper's scheme and time step ([`CellRun::run_paced_in`]). Every node then
/// takes the cell's state at the time `cycle * phase / (2 pi)` (the nearest step), where
///
/// ```text
/// phase = (theta_1 - theta_2) mod 2 pi,   theta_k = atan2(Y - Y_k, X - X_c)
/// ```
///
/// is the difference of its angles about two centres at the domain's centre `X_c`,
/// `Y_k = Y_c +- separation L_y / 2`. Each centre is a phase singularity, the two turn
/// in opposite senses, and far from the pair the phase is near 0 (rest), so the
/// periodic seams join compatible states.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Pinwheels {
    /// Length of the cell's cycle the phases map onto (model time units): about the
    /// action potential plus the excitable gap wanted.
    pub cycle: f64,
    /// Stimulus amplitude (potential per time unit) of the cell's one pulse.
    pub stimulus: f64,
    /// Duration of the pulse (model time units).
    pub duration: f64,
    /// Distance of the two centres along Y, as a fraction of the domain's side `L_y`
    /// (in `(0, 1)`).
    pub separation: f64,
}

impl Default for Pinwheels {
    /// The pair of `tests/ionic_spirals.rs` (Fenton–Karma MBR): a 500 ms cycle, `0.4 /ms`
    /// for 1 ms, centres a quarter of the side apart.
    fn default() -> Self {
        Self {
            cycle: 500.0,
            stimulus: 0.4,
            duration: 1.0,
            separation: 0.25,
        }
    }
}

impl Pinwheels {
    fn validate(&self) -> Result<()> {
        ensure_positive("cycle", self.cycle)?;
        ensure_finite("stimulus", self.stimulus)?;
        ensure_positive("duration", self.duration)?;
        let separation = ensure_positive("separation", self.separation)?;
        if separation >= 1.0 {
            return Err(Error::InvalidParameter {
                name: "separation",
                value: separation,
                reason: "the centres must lie inside the domain: a fraction of its side below 1",
            });
        }
        Ok(())
    }

    /// The pinwheel pair on `grid` for `model`, its cell integrated with `scheme` and
    /// step `dt`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a non-positive `cycle`, `duration` or
    /// `separation`, a `separation` of 1 or more, or a non-finite `stimulus`; those of
    /// [`CellRun::run_paced_in`].
    pub fn initial_state<T: Real, M: IonicModel<T> + ?Sized>(
        &self,
        grid: &Grid,
        model: &M,
        scheme: Scheme,
        dt: f64,
    ) -> Result<TissueState<T>> {
        self.validate()?;
        let (v0, s0) = model.resting_state();
        let s0: Vec<f64> = s0.iter().map(|x| x.widen()).collect();
        let cell = CellRun {
            dt,
            t_end: self.cycle,
            scheme,
            stretch: HeldStretch::NONE,
        };
        let pacing = Pacing::single(0.12 * self.cycle, self.duration, self.stimulus);
        let trace = cell.run_paced_in(model, v0.widen(), &s0, &pacing)?;
        let ([x0, y0], [lx, ly]) = (grid.origin(), grid.extent());
        let (xc, yc) = (x0 + lx / 2.0, y0 + ly / 2.0);
        let centres = [
            yc + self.separation * ly / 2.0,
            yc - self.separation * ly / 2.0,
        ];
        let ns = model.n_states();
        let last = trace.len() - 1;
        let mut state = TissueState::resting(grid, model);
        for c in 0..grid.len() {
            let (i, j) = grid.ij(c);
            let [x, y] = grid.coords(i, j);
            let angle = |yk: f64| (y - yk).atan2(x - xc);
            let phase = (angle(centres[0]) - angle(centres[1])).rem_euclid(std::f64::consts::TAU);
            let k = ((phase / std::f64::consts::TAU) * last as f64).round() as usize;
            state.v_mut()[c] = T::narrow(trace.v[k]);
            for (s, &x) in state.states_mut()[c * ns..(c + 1) * ns]
                .iter_mut()
                .zip(&trace.states[k * ns..(k + 1) * ns])
            {
                *s = T::narrow(x);
            }
        }
        Ok(state)
    }
}

/// An initiation protocol (TOML: `kind = "broken-wave"`, `"literal"`, `"plane-wave"` or
/// `"pinwheels"` plus the fields of the variant).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Protocol {
    /// The default: break the wave at `break_time` ([`BrokenWave`]).
    BrokenWave(BrokenWave),
    /// The paper's literal segments ([`Literal`]).
    Literal(Literal),
    /// A plane wave from one edge ([`PlaneWave`]).
    PlaneWave(PlaneWave),
    /// A pinwheel pair from a paced cell's cycle ([`Pinwheels`]).
    Pinwheels(Pinwheels),
}

impl Default for Protocol {
    fn default() -> Self {
        Protocol::BrokenWave(BrokenWave::default())
    }
}

fn recovery_index<T: Real, M: IonicModel<T> + ?Sized>(model: &M) -> Result<usize> {
    model.recovery_state().ok_or_else(|| {
        Error::Config(format!(
            "spiral protocols set a recovery variable, which model `{}` does not have",
            model.name()
        ))
    })
}

impl Protocol {
    /// Refuses segments that lay nothing down on `grid` (a region that misses every
    /// node: the pre-run would start from rest and report no spiral), naming the key.
    ///
    /// # Errors
    /// [`Error::Config`] naming `[prerun.protocol.segments.excited]` or `.refractory`.
    pub fn check_on(&self, grid: &Grid) -> Result<()> {
        match self {
            Protocol::BrokenWave(BrokenWave { segments, .. })
            | Protocol::Literal(Literal { segments }) => segments.check_on(grid),
            Protocol::PlaneWave(_) => Ok(()),
            Protocol::Pinwheels(p) => p.validate(),
        }
    }
}

impl Segments {
    fn check_on(&self, grid: &Grid) -> Result<()> {
        self.validate()?;
        let ([x0, y0], [lx, ly]) = (grid.origin(), grid.extent());
        for (key, region) in [("excited", &self.excited), ("refractory", &self.refractory)] {
            if !region.meets(grid) {
                return Err(Error::Config(format!(
                    "[prerun.protocol.segments.{key}] x = [{}, {}), y = [{}, {}) contains no node of the tissue [{}, {}) x [{}, {}): the pre-run would lay nothing down",
                    Short(region.x[0]),
                    Short(region.x[1]),
                    Short(region.y[0]),
                    Short(region.y[1]),
                    Short(x0),
                    Short(x0 + lx),
                    Short(y0),
                    Short(y0 + ly),
                )));
            }
        }
        Ok(())
    }

    fn validate(&self) -> Result<()> {
        self.excited.validate()?;
        self.refractory.validate()?;
        ensure_finite("w_r", self.w_r).map(|_| ())
    }

    /// Resting tissue with the excited and refractory segments laid down, `t = 0`.
    fn initial_state<T: Real, M: IonicModel<T> + ?Sized>(
        &self,
        grid: &Grid,
        model: &M,
    ) -> Result<TissueState<T>> {
        self.validate()?;
        let w = recovery_index(model)?;
        let ns = model.n_states();
        let mut state = TissueState::resting(grid, model);
        for (c, v) in state.v_mut().iter_mut().enumerate() {
            let (i, j) = grid.ij(c);
            if self.excited.contains(grid.coords(i, j)) {
                *v = T::one();
            }
        }
        for (c, s) in state.states_mut().chunks_exact_mut(ns).enumerate() {
            let (i, j) = grid.ij(c);
            if self.refractory.contains(grid.coords(i, j)) {
                s[w] = T::narrow(self.w_r);
            }
        }
        Ok(state)
    }
}

impl BrokenWave {
    /// Resets every node outside the keep box to the model's resting state.
    ///
    /// # Panics
    /// If `state` is not a state of `model` on `grid`: fewer than `grid.len()`
    /// potentials or `grid.len() * model.n_states()` states.
    pub fn apply_break<T: Real, M: IonicModel<T> + ?Sized>(
        &self,
        grid: &Grid,
        model: &M,
        state: &mut TissueState<T>,
    ) {
        let (v_rest, s_rest) = model.resting_state();
        let ns = model.n_states();
        let keep =
            |[x, y]: [f64; 2]| self.keep_x[0] <= x && x < self.keep_x[1] && y >= self.keep_y_min;
        for c in 0..grid.len() {
            let (i, j) = grid.ij(c);
            if !keep(grid.coords(i, j)) {
                state.v_mut()[c] = v_rest;
                state.states_mut()[c * ns..(c + 1) * ns].copy_from_slice(&s_rest);
            }
        }
    }
}

impl Protocol {
    /// The initial state (before any intervention) on `grid` of a segment protocol.
    ///
    /// # Errors
    /// [`Error::Config`] if a region bound is NaN or the model has no state `w`, and for
    /// [`Protocol::Pinwheels`], whose layout integrates a cell with the stepper's scheme
    /// and step ([`Protocol::initial_state_for`]); [`Error::InvalidParameter`] if `w_r`
    /// is not finite.
    pub fn initial_state<T: Real, M: IonicModel<T> + ?Sized>(
        &self,
        grid: &Grid,
        model: &M,
    ) -> Result<TissueState<T>> {
        self.segments(grid)?.initial_state(grid, model)
    }

    /// The initial state (before any intervention) the protocol starts `stepper` from:
    /// [`Protocol::initial_state`] on its grid, or the [`Pinwheels`] of its model,
    /// scheme and time step.
    ///
    /// # Errors
    /// As [`Protocol::initial_state`] and [`Pinwheels::initial_state`].
    pub fn initial_state_for<T: Real, M: IonicModel<T>, D: DiffusionOperator<T>>(
        &self,
        stepper: &TissueStepper<M, D, T>,
    ) -> Result<TissueState<T>> {
        let (grid, model) = (stepper.grid(), stepper.model());
        match self {
            Protocol::Pinwheels(p) => p.initial_state(grid, model, stepper.scheme(), stepper.dt()),
            _ => self.initial_state(grid, model),
        }
    }

    /// The segments of the protocol on `grid`.
    ///
    /// # Errors
    /// As [`PlaneWave::segments`]; [`Error::Config`] for [`Protocol::Pinwheels`], which
    /// lays down none.
    pub fn segments(&self, grid: &Grid) -> Result<Segments> {
        match self {
            Protocol::BrokenWave(b) => Ok(b.segments),
            Protocol::Literal(l) => Ok(l.segments),
            Protocol::PlaneWave(p) => p.segments(grid),
            Protocol::Pinwheels(_) => Err(Error::Config(
                "[prerun.protocol] kind = \"pinwheels\" lays down no excited or refractory segments".into(),
            )),
        }
    }

    /// Runs the protocol on `stepper` from its initial state to `t_end` (rounded to a
    /// whole number of steps) and returns the state.
    ///
    /// # Errors
    /// Those of [`Protocol::initial_state`] and of the stepper;
    /// [`Error::InvalidParameter`] for a negative or non-finite `t_end` or break time.
    pub fn run<T: Real, M: IonicModel<T>, D: DiffusionOperator<T>>(
        &self,
        stepper: &mut TissueStepper<M, D, T>,
        t_end: f64,
    ) -> Result<TissueState<T>> {
        ensure_non_negative("t_end", t_end)?;
        let grid = *stepper.grid();
        let mut state = self.initial_state_for(stepper)?;
        let n_total = steps_to(t_end, stepper.dt());
        let break_at = match self {
            Protocol::BrokenWave(b) => {
                ensure_non_negative("break_time", b.break_time)?;
                Some((b, steps_to(b.break_time, stepper.dt()))).filter(|&(_, n)| n <= n_total)
            }
            Protocol::Literal(_) | Protocol::PlaneWave(_) | Protocol::Pinwheels(_) => None,
        };
        let n_before = break_at.map_or(n_total, |(_, n)| n);
        stepper.run(&mut state, n_before, &NoSource)?;
        if let Some((b, _)) = break_at {
            b.apply_break(&grid, stepper.model(), &mut state);
        }
        stepper.run(&mut state, n_total - n_before, &NoSource)?;
        Ok(state)
    }
}

/// Whole steps of length `dt` closest to `t`.
fn steps_to(t: f64, dt: f64) -> usize {
    (t / dt).round() as usize
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `Region::meets` against a loop over every node, on boxes whose bounds fall on,
    /// between and outside the nodes of grids with odd spacings and origins.
    #[test]
    fn a_region_meets_a_grid_exactly_when_it_contains_a_node() {
        let grids = [
            Grid::try_new(7, 5, 0.3, [-1.0, 2.0]).unwrap(),
            Grid::try_new(10, 10, 1.0, [-5.0, -5.0]).unwrap(),
            Grid::try_new(4, 9, 2.5, [0.1, -7.3]).unwrap(),
        ];
        let bounds: Vec<f64> = (-40..=40).map(|k| f64::from(k) * 0.35).collect();
        for grid in &grids {
            for (a, &x_low) in bounds.iter().enumerate().step_by(3) {
                for &x_high in &bounds[a..] {
                    for (b, &y_low) in bounds.iter().enumerate().step_by(7) {
                        for &y_high in bounds[b..].iter().step_by(5) {
                            let region = Region {
                                x: [x_low, x_high],
                                y: [y_low, y_high],
                            };
                            let brute = (0..grid.len())
                                .map(|c| grid.ij(c))
                                .any(|(i, j)| region.contains(grid.coords(i, j)));
                            assert_eq!(region.meets(grid), brute, "{region:?} on {grid:?}");
                        }
                    }
                }
            }
        }
    }
}
