//! Ionic models: the reaction part of the monodomain equation.
//!
//! An [`IonicModel`] is a *stateless description* (parameters, names of the state
//! variables, resting state), in the manner of openCARP's LIMPET and Myokit: the per-cell
//! state is owned by the caller as plain arrays, and the model advances a *batch* of
//! cells at once, so the same model runs in a single cell ([`crate::ionic::cell`]), on a
//! tissue row of a stepper, or anywhere else.
//!
//! # State layout
//!
//! For a batch of `n` cells the potential is `v: &[T]` (length `n`) and the other
//! state variables are `states: &mut [T]` of length `n * n_states()`, cell-major:
//! state `s` of cell `c` is `states[c * n_states() + s]`. A contiguous range of cells is
//! therefore a contiguous sub-slice of both arrays, which is what the row-parallel
//! stepper hands out.
//!
//! # Sign convention
//!
//! `dv/dt = f_v(v, s) + source`, where `f_v` is the model's reaction (the negative of
//! the ionic current) and `source` is whatever the caller adds per cell: the diffusion
//! term, a stimulus, minus the stretch-activated current. Sources are given per cell, so
//! new currents plug in without touching the model.
//!
//! # Precision
//!
//! [`IonicModel<T>`] is generic over the float type `T: Real` of the state arrays, with
//! `T = f64` as default: `impl IonicModel for MyModel` is an `f64` model, and a model
//! that also runs in `f32` (like [`AlievPanfilov<T>`], a type parameterised by its
//! precision) implements `IonicModel<T>` for its own `T`. Parameters, `dt` checks and
//! time stay `f64`.

use serde::{Deserialize, Serialize};

use crate::error::{ensure_positive, Error, Result};
use crate::real::Real;

pub mod aliev_panfilov;
pub mod appendix_a;
pub mod bueno_orovio;
pub mod cell;
mod division_free;
pub mod fenton_karma;
pub mod kernel;
pub mod luo_rudy_1991;
pub mod mitchell_schaeffer;
pub mod presets;

pub use aliev_panfilov::AlievPanfilov;
pub use bueno_orovio::BuenoOrovio;
pub use fenton_karma::FentonKarma;
pub use kernel::Kernel;
pub use luo_rudy_1991::LuoRudy1991;
pub use mitchell_schaeffer::MitchellSchaeffer;
pub use presets::Presets;

/// Largest `|v|` or `|state|` a run accepts: the potential of the normalised models
/// lives in about `[-0.3, 1.2]`, so a value beyond `1e3` (or a NaN) means the
/// integration diverged. Steppers report it as [`Error::BlowUp`].
pub const BLOW_UP_BOUND: f64 = 1e3;

/// Whether `|x| <= BLOW_UP_BOUND` (false for NaN): the one definition of the blow-up
/// bound, as a comparison of [`Real::abs_bits`] (branch-free; [`BoundCheck`] reduces it
/// over many values with an integer max).
#[inline(always)]
pub fn is_bounded<T: Real>(x: T) -> bool {
    x.abs_bits() <= bound_bits::<T>()
}

/// [`Real::abs_bits`] of [`BLOW_UP_BOUND`] in `T`.
#[inline(always)]
fn bound_bits<T: Real>() -> T::Bits {
    T::narrow(BLOW_UP_BOUND).abs_bits()
}

/// Whether `x` is NaN or beyond [`BLOW_UP_BOUND`] in magnitude (not [`is_bounded`]).
#[inline]
pub fn is_blow_up<T: Real>(x: T) -> bool {
    !is_bounded(x)
}

/// Time-integration scheme for the reaction step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Scheme {
    /// The paper's semi-implicit step (eqs. (29)–(30)): the cubic is implicit in its
    /// linear factor, the recovery equation implicit in `w`. Model-specific.
    SemiImplicit,
    /// Forward Euler on every variable, with the old values on the right-hand side.
    ExplicitEuler,
    /// Rush–Larsen (S. Rush and H. Larsen, IEEE Trans. Biomed. Eng. 25, 389–392,
    /// 1978): the exact exponential update `g' = inf + (g - inf) exp(-dt / tau)` of
    /// every gating variable ([`IonicModel::gates`]), with `inf` and `tau` frozen at the
    /// old state, and forward Euler for the potential and the other states
    /// ([`rush_larsen_step`]). For any model that declares gates.
    RushLarsen,
}

impl Scheme {
    /// Name used in the configuration and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Scheme::SemiImplicit => "semi-implicit",
            Scheme::ExplicitEuler => "explicit-euler",
            Scheme::RushLarsen => "rush-larsen",
        }
    }
}

impl std::fmt::Display for Scheme {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A cell model of cardiac excitation, evaluated on batches of cells whose state is in
/// the float type `T` (`f64` by default; see the module docs).
pub trait IonicModel<T: Real = f64>: Send + Sync {
    /// Short name (for messages and output metadata).
    fn name(&self) -> &str;

    /// Names of the state variables other than `v`, in storage order.
    fn state_names(&self) -> &[&'static str];

    /// Number of state variables other than `v`.
    fn n_states(&self) -> usize {
        self.state_names().len()
    }

    /// Resting potential and resting values of the other state variables.
    fn resting_state(&self) -> (T, Vec<T>);

    /// The index of the recovery (refractoriness) variable among the states, which the
    /// spiral-initiation protocols set in their refractory segment
    /// ([`crate::electrics::protocol`]); `None` if the model has none. The default is
    /// the state named `w`.
    fn recovery_state(&self) -> Option<usize> {
        self.state_names().iter().position(|&name| name == "w")
    }

    /// The smallest rise of `v` above rest that counts as an action potential in the
    /// measures of a trace ([`cell::Trace::action_potential_of`], the S1–S2
    /// restitution): [`cell::FIRING_AMPLITUDE`] (0.5, for the normalised potentials) by
    /// default; a dimensional model states its own.
    fn firing_amplitude(&self) -> f64 {
        cell::FIRING_AMPLITUDE
    }

    /// Reaction rates of one cell: returns `f_v(v, s)` (so that `dv/dt = f_v + source`)
    /// and writes `ds/dt` into `dstates` (length `n_states()`).
    ///
    /// # Panics
    /// The crate's models panic if `states` or `dstates` has fewer than `n_states()`
    /// values.
    fn rates(&self, v: T, states: &[T], dstates: &mut [T]) -> T;

    /// The gating variables among the states: their indices, strictly ascending (the
    /// default: none). A gate obeys `dg/dt = (inf(v, s) - g) / tau(v, s)` with `inf` and
    /// `tau` independent of `g` itself, which [`IonicModel::gate_inf_tau`] gives; a model
    /// with gates supports [`Scheme::RushLarsen`].
    fn gates(&self) -> &[usize] {
        &[]
    }

    /// Steady state and time constant of every gate of one cell at `(v, states)`:
    /// writes `(inf, tau)` of the `k`-th gate of [`IonicModel::gates`] into
    /// `inf_tau[k]` (`tau > 0`, in the model's time unit). Consistent with
    /// [`IonicModel::rates`]: `(inf - g) / tau` is the gate's rate. A model with the
    /// rates `alpha, beta` of `dg/dt = alpha (1 - g) - beta g` writes
    /// `(alpha / (alpha + beta), 1 / (alpha + beta))`. The default (no gates) writes
    /// nothing.
    ///
    /// # Panics
    /// The crate's models with gates may panic if `inf_tau` has fewer than
    /// `gates().len()` entries (Bueno-Orovio's if it has any other length).
    fn gate_inf_tau(&self, v: T, states: &[T], inf_tau: &mut [(T, T)]) {
        let _ = (v, states, inf_tau);
    }

    /// Whether [`IonicModel::step`] implements `scheme`. Steppers check this once, at
    /// construction. The default supports [`Scheme::ExplicitEuler`], and
    /// [`Scheme::RushLarsen`] exactly when the model has [gates](IonicModel::gates).
    fn supports(&self, scheme: Scheme) -> bool {
        match scheme {
            Scheme::ExplicitEuler => true,
            Scheme::RushLarsen => !self.gates().is_empty(),
            Scheme::SemiImplicit => false,
        }
    }

    /// Checks, once before a run, that `scheme` with time step `dt` (in `f64`, rounded
    /// to `T` by the steppers) is admissible: the
    /// model supports the scheme, `dt` is finite and positive, and for
    /// [`Scheme::RushLarsen`] the [gates](IonicModel::gates) are strictly ascending
    /// state indices. Models add their own conditions (e.g. a positive denominator of a
    /// semi-implicit step).
    ///
    /// # Errors
    /// [`Error::UnsupportedScheme`], [`Error::InvalidParameter`] or (bad gate indices)
    /// [`Error::Config`].
    fn check_step(&self, scheme: Scheme, dt: f64) -> Result<()> {
        if !self.supports(scheme) {
            return Err(Error::UnsupportedScheme {
                model: self.name().to_string(),
                scheme: scheme.to_string(),
            });
        }
        if scheme == Scheme::RushLarsen {
            let gates = self.gates();
            let ascending = gates.windows(2).all(|pair| pair[0] < pair[1]);
            if !ascending || gates.iter().any(|&g| g >= self.n_states()) {
                return Err(Error::Config(format!(
                    "model `{}` declares gates {gates:?}, which are not strictly ascending indices of its {} states",
                    self.name(),
                    self.n_states()
                )));
            }
        }
        ensure_positive("dt", dt).map(|_| ())
    }

    /// Advances a batch of cells by `dt`: reads `v` and `source` (length `n`), updates
    /// `states` (length `n * n_states()`) in place and writes the new potential into
    /// `v_new` (length `n`).
    ///
    /// The default implementation is [`rush_larsen_step`] for [`Scheme::RushLarsen`]
    /// and forward Euler ([`explicit_euler_step`]) otherwise, both through
    /// [`IonicModel::rates`]; models override it with faster batched kernels and other
    /// schemes. Callers must only pass a `scheme` for which [`IonicModel::supports`] is
    /// `true`.
    ///
    /// # Panics
    /// The default implementation panics if `states` has fewer than `n * n_states()`
    /// values, `n` the shortest of `v`, `source` and `v_new` (it steps `n` cells), and,
    /// in debug builds, if the model does not support `scheme`.
    fn step(
        &self,
        scheme: Scheme,
        dt: T,
        v: &[T],
        source: &[T],
        states: &mut [T],
        v_new: &mut [T],
    ) {
        debug_assert!(self.supports(scheme));
        match scheme {
            Scheme::RushLarsen => rush_larsen_step(self, dt, v, source, states, v_new),
            Scheme::ExplicitEuler | Scheme::SemiImplicit => {
                explicit_euler_step(self, dt, v, source, states, v_new)
            }
        }
    }

    /// [`IonicModel::step`], and whether every new `v` and state is within
    /// [`BLOW_UP_BOUND`] in magnitude (false for NaN): the tissue stepper's blow-up
    /// check. The default runs `step` and then checks the outputs; models with a batched
    /// kernel fuse the check into it, saving a pass over the row.
    ///
    /// # Panics
    /// As [`IonicModel::step`] (the default calls it).
    fn step_bounded(
        &self,
        scheme: Scheme,
        dt: T,
        v: &[T],
        source: &[T],
        states: &mut [T],
        v_new: &mut [T],
    ) -> bool {
        self.step(scheme, dt, v, source, states, v_new);
        all_bounded(v_new) && all_bounded(states)
    }

    /// [`IonicModel::step_bounded`], and meanwhile `work_out[i] = ` the `i`-th value of
    /// `work` for every `i < work_out.len()` (`work` must yield at least that many).
    ///
    /// `work` is independent per-cell work of the caller (the tissue stepper's diffusion
    /// terms of its next kernel call, [`crate::fd::FivePoint::interior`]): lazy values
    /// that read nothing this call writes. A kernel whose loops wait on long chains of
    /// dependent operations (divides, roots) may pull them inside its own loop, where
    /// they use execution ports the chains leave idle; the results are the same either
    /// way, bit for bit. The default steps and then writes the values (in a loop
    /// compiled like the kernels, [`drain_into`]); [`AlievPanfilov`]'s `divide` kernel
    /// interleaves them with its second pass.
    ///
    /// # Panics
    /// As [`IonicModel::step_bounded`]; if `work` yields fewer than `work_out.len()`
    /// values.
    #[allow(clippy::too_many_arguments)]
    fn step_bounded_interleaved<I: ExactSizeIterator<Item = T>>(
        &self,
        scheme: Scheme,
        dt: T,
        v: &[T],
        source: &[T],
        states: &mut [T],
        v_new: &mut [T],
        work: I,
        work_out: &mut [T],
    ) -> bool
    where
        Self: Sized,
    {
        step_then_drain(self, scheme, dt, v, source, states, v_new, work, work_out)
    }
}

/// The default [`IonicModel::step_bounded_interleaved`]: [`IonicModel::step_bounded`],
/// then [`drain_into`] (also the fallback of models that interleave only some kernels).
#[allow(clippy::too_many_arguments)]
pub fn step_then_drain<T: Real, M: IonicModel<T> + ?Sized, I: ExactSizeIterator<Item = T>>(
    model: &M,
    scheme: Scheme,
    dt: T,
    v: &[T],
    source: &[T],
    states: &mut [T],
    v_new: &mut [T],
    work: I,
    work_out: &mut [T],
) -> bool {
    let bounded = model.step_bounded(scheme, dt, v, source, states, v_new);
    drain_into(work, work_out);
    bounded
}

/// `out[i] = ` the `i`-th value of `values` for every `i < out.len()`, compiled for
/// the kernels' targets (so that the `mul_add`s of lazy values, a stencil's say, are
/// single instructions).
///
/// # Panics
/// If `values` yields fewer than `out.len()` values.
#[cardiomech_simd::dispatch]
pub fn drain_into<T: Real, I: ExactSizeIterator<Item = T>>(values: I, out: &mut [T]) {
    assert!(
        values.len() >= out.len(),
        "drain_into: {} values for {} cells",
        values.len(),
        out.len()
    );
    for (o, x) in out.iter_mut().zip(values) {
        *o = x;
    }
}

/// Whether every value satisfies `|x| <= BLOW_UP_BOUND` (false for NaN). Branch-free,
/// autovectorised ([`BoundCheck`]).
#[cardiomech_simd::dispatch]
pub fn all_bounded<T: Real>(values: &[T]) -> bool {
    let mut check = BoundCheck::new();
    for &x in values {
        check.add(x);
    }
    check.all_bounded()
}

/// [`is_bounded`] of many values, for the kernels' loops: the largest
/// [`Real::abs_bits`] seen, compared with the bound's once at the end (two integer
/// operations per value).
#[derive(Clone, Copy, Debug)]
pub struct BoundCheck<T: Real> {
    worst: T::Bits,
}

impl<T: Real> BoundCheck<T> {
    /// Nothing seen yet.
    #[inline(always)]
    pub fn new() -> Self {
        Self {
            worst: T::Bits::default(),
        }
    }

    /// Sees `x`.
    #[inline(always)]
    pub fn add(&mut self, x: T) {
        self.worst = self.worst.max(x.abs_bits());
    }

    /// Whether every value seen [`is_bounded`].
    #[inline(always)]
    pub fn all_bounded(&self) -> bool {
        self.worst <= bound_bits::<T>()
    }
}

impl<T: Real> Default for BoundCheck<T> {
    fn default() -> Self {
        Self::new()
    }
}

/// The per-cell scratch of the generic steps: on the stack for up to `STACK` entries
/// (no allocation per row and step), on the heap beyond.
struct Scratch<X: Copy, const STACK: usize> {
    stack: [X; STACK],
    heap: Vec<X>,
}

impl<X: Copy, const STACK: usize> Scratch<X, STACK> {
    fn new(fill: X) -> Self {
        Self {
            stack: [fill; STACK],
            heap: Vec::new(),
        }
    }

    fn slice(&mut self, len: usize, fill: X) -> &mut [X] {
        if len <= STACK {
            &mut self.stack[..len]
        } else {
            self.heap.resize(len, fill);
            &mut self.heap
        }
    }
}

/// States up to which the scratch of the generic steps lives on the stack.
const STACK_STATES: usize = 16;

/// Forward Euler for any model, through its [`IonicModel::rates`]:
/// `v' = v + dt (f_v + source)`, `s' = s + dt ds/dt`.
///
/// # Panics
/// If `states` has fewer than `n * model.n_states()` values, `n` the shortest of
/// `v`, `source` and `v_new` (the number of cells stepped).
pub fn explicit_euler_step<T: Real, M: IonicModel<T> + ?Sized>(
    model: &M,
    dt: T,
    v: &[T],
    source: &[T],
    states: &mut [T],
    v_new: &mut [T],
) {
    let ns = model.n_states();
    let mut scratch = Scratch::<T, STACK_STATES>::new(T::zero());
    let ds = scratch.slice(ns, T::zero());
    for (c, ((&vc, &src), vn)) in v.iter().zip(source).zip(v_new.iter_mut()).enumerate() {
        let s = &mut states[c * ns..(c + 1) * ns];
        let fv = model.rates(vc, s, ds);
        *vn = vc + dt * (fv + src);
        for (si, &dsi) in s.iter_mut().zip(ds.iter()) {
            *si += dt * dsi;
        }
    }
}

/// Rush–Larsen for any model with [gates](IonicModel::gates) ([`Scheme::RushLarsen`]):
/// every gate `g` with `(inf, tau)` from [`IonicModel::gate_inf_tau`] at the old state
/// takes the exact solution of `dg/dt = (inf - g) / tau` over the step,
///
/// ```text
/// g' = inf + (g - inf) exp(-dt / tau),
/// ```
///
/// and the potential and the other states take forward Euler through
/// [`IonicModel::rates`], `v' = v + dt (f_v + source)`, `s' = s + dt ds/dt`. First
/// order in `dt` like forward Euler, but stable for any `dt / tau` in the gates, and
/// each gate stays between its old value and `inf` (so in `[0, 1]` when both are).
/// The one home of the formula.
///
/// # Panics
/// If `states` has fewer than `n * model.n_states()` values, `n` the shortest of
/// `v`, `source` and `v_new` (the number of cells stepped).
pub fn rush_larsen_step<T: Real, M: IonicModel<T> + ?Sized>(
    model: &M,
    dt: T,
    v: &[T],
    source: &[T],
    states: &mut [T],
    v_new: &mut [T],
) {
    let ns = model.n_states();
    let gates = model.gates();
    let (mut rates, mut gate_scratch, mut decay_scratch) = (
        Scratch::<T, STACK_STATES>::new(T::zero()),
        Scratch::<(T, T), STACK_STATES>::new((T::zero(), T::one())),
        Scratch::<Decay<T>, STACK_STATES>::new(Decay::unset()),
    );
    let ds = rates.slice(ns, T::zero());
    let inf_tau = gate_scratch.slice(gates.len(), (T::zero(), T::one()));
    let decays = decay_scratch.slice(gates.len(), Decay::unset());
    for (c, ((&vc, &src), vn)) in v.iter().zip(source).zip(v_new.iter_mut()).enumerate() {
        let s = &mut states[c * ns..(c + 1) * ns];
        let fv = model.rates(vc, s, ds);
        model.gate_inf_tau(vc, s, inf_tau);
        *vn = vc + dt * (fv + src);
        let mut next_gate = gates
            .iter()
            .zip(inf_tau.iter().zip(decays.iter_mut()))
            .peekable();
        for (k, (si, &dsi)) in s.iter_mut().zip(ds.iter()).enumerate() {
            match next_gate.next_if(|(&g, _)| g == k) {
                Some((_, (&(inf, tau), decay))) => *si = inf + (*si - inf) * decay.at(dt, tau),
                None => *si += dt * dsi,
            }
        }
    }
}

/// `exp(-dt / tau)` of one gate, remembered for the last `tau` asked: the time
/// constants of the piecewise-constant gates (Mitchell–Schaeffer, Fenton–Karma, the `v`
/// and `s` gates of Bueno-Orovio) repeat from cell to cell, and then the exponential is
/// not evaluated again. The same value either way, bit for bit.
#[derive(Clone, Copy)]
struct Decay<T> {
    tau: T,
    factor: T,
}

impl<T: Real> Decay<T> {
    /// Remembers nothing: its `tau` is NaN, unequal to every `tau` asked, so the first
    /// [`Decay::at`] computes the exponential.
    fn unset() -> Self {
        Self {
            tau: T::nan(),
            factor: T::nan(),
        }
    }

    /// `exp(-dt / tau)`.
    #[inline]
    fn at(&mut self, dt: T, tau: T) -> T {
        if tau != self.tau {
            *self = Self {
                tau,
                factor: (-dt / tau).exp(),
            };
        }
        self.factor
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `is_bounded` and `BoundCheck` of a set of values are `|x| <= BLOW_UP_BOUND` of
    /// each, in floating point (false for NaN), at the bound, just beyond it, at the
    /// special values and over a sweep of magnitudes and signs.
    fn check_agrees<T: Real>(up: impl Fn(T) -> T, down: impl Fn(T) -> T) {
        let b = T::narrow(BLOW_UP_BOUND);
        let is_bounded = |x: T| {
            let bounded = x.abs() <= b;
            assert_eq!(super::is_bounded(x), bounded, "{x:?}");
            bounded
        };
        let mut values = vec![
            T::zero(),
            -T::zero(),
            b,
            -b,
            up(b),
            -up(b),
            down(b),
            T::narrow(f64::NAN),
            T::narrow(-f64::NAN),
            T::narrow(f64::INFINITY),
            T::narrow(f64::NEG_INFINITY),
            T::narrow(1e-310),
        ];
        values.extend(
            (-40..40).map(|e| T::narrow(1.7f64.powi(e) * if e % 2 == 0 { 1.0 } else { -1.0 })),
        );
        for &x in &values {
            let mut one = BoundCheck::new();
            one.add(x);
            assert_eq!(one.all_bounded(), is_bounded(x), "{x:?}");
            for &y in &values {
                let mut two = BoundCheck::new();
                two.add(x);
                two.add(y);
                assert_eq!(
                    two.all_bounded(),
                    is_bounded(x) && is_bounded(y),
                    "{x:?} {y:?}"
                );
            }
        }
        assert_eq!(all_bounded(&values), values.iter().all(|&x| is_bounded(x)));
        assert!(BoundCheck::<T>::new().all_bounded());
    }

    #[test]
    fn the_bound_check_is_is_bounded_of_every_value() {
        check_agrees::<f64>(
            |x| f64::from_bits(x.to_bits() + 1),
            |x| f64::from_bits(x.to_bits() - 1),
        );
        check_agrees::<f32>(
            |x| f32::from_bits(x.to_bits() + 1),
            |x| f32::from_bits(x.to_bits() - 1),
        );
    }

    /// Two gates and one plain state; the first gate's `tau` switches between two
    /// values with `v` (piecewise constant, as in Fenton–Karma), the second's varies
    /// continuously (as in Luo–Rudy 1991).
    struct Gated;

    impl IonicModel for Gated {
        fn name(&self) -> &str {
            "gated"
        }
        fn state_names(&self) -> &[&'static str] {
            &["a", "b", "c"]
        }
        fn resting_state(&self) -> (f64, Vec<f64>) {
            (0.0, vec![1.0, 0.0, 0.5])
        }
        fn rates(&self, v: f64, s: &[f64], ds: &mut [f64]) -> f64 {
            ds.copy_from_slice(&[f64::NAN, f64::NAN, v - s[2]]);
            -v * s[0]
        }
        fn gates(&self) -> &[usize] {
            &[0, 1]
        }
        fn gate_inf_tau(&self, v: f64, _s: &[f64], inf_tau: &mut [(f64, f64)]) {
            inf_tau[0] = if v > 0.5 { (0.0, 3.0) } else { (1.0, 40.0) };
            inf_tau[1] = (v, 1.0 + v * v);
        }
    }

    /// The remembered decay factors give, bit for bit, the formula evaluated afresh in
    /// every cell.
    #[test]
    fn rush_larsen_with_remembered_decays_is_the_formula_of_every_cell() {
        let n = 64;
        let v: Vec<f64> = (0..n).map(|c| ((c * 37) % 11) as f64 / 10.0).collect();
        let source: Vec<f64> = (0..n).map(|c| 0.01 * c as f64).collect();
        let mut states: Vec<f64> = (0..3 * n).map(|k| ((k * 13) % 7) as f64 / 7.0).collect();
        let mut expected = states.clone();
        let mut v_new = vec![0.0; n];
        let dt = 0.1;
        rush_larsen_step(&Gated, dt, &v, &source, &mut states, &mut v_new);
        for c in 0..n {
            let s = &mut expected[3 * c..3 * c + 3];
            let mut inf_tau = [(0.0, 0.0); 2];
            Gated.gate_inf_tau(v[c], s, &mut inf_tau);
            let fv = -v[c] * s[0];
            assert_eq!(v_new[c], v[c] + dt * (fv + source[c]));
            s[2] += dt * (v[c] - s[2]);
            for (g, (inf, tau)) in inf_tau.into_iter().enumerate() {
                s[g] = inf + (s[g] - inf) * (-dt / tau).exp();
            }
        }
        assert_eq!(states, expected);
    }
}
