//! The measurements of every case besides `Cmax` ([`crate::measure`]): the spiral tips
//! and the pseudo-ECG, as an observer that checkpoints what it holds, with their files
//! and their part of `summary.json`.

use std::collections::VecDeque;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::conduction::{DeformedConduction, FibreField};
use crate::coupled::{Observer, Sample};
use crate::electrics::observables::{PhaseSingularities, DEFAULT_LEVEL};
use crate::electrics::tissue::TissueState;
use crate::error::{Error, Result};
use crate::grid::Grid;
use crate::io::{self, Checkpoint, HeatMapStyle, Lattice};
use crate::measure::activation::{conduction_velocity, mean_velocity_along};
use crate::measure::ecg::EcgConfiguration;
use crate::measure::{
    ActivationTimes, Placement, PseudoEcg, TipEventKind, TipStatistics, TipTracker,
};
use crate::transfer::Transfer;

use super::Output;

/// The tips and ECG of a case, as `[output]` asks: each `None` when turned off (then it
/// costs nothing).
pub struct Measurements {
    tips: Option<Tips>,
    ecg: Option<Ecg>,
    activation: Option<Activation>,
}

/// The activation times and the fibres (for the speed along and across them).
#[derive(Clone)]
struct Activation {
    times: ActivationTimes,
    fibres: FibreField,
}

/// Largest difference of the activation times of two opposite neighbours at which the
/// conduction velocity is still computed (time units): a larger one is a wave break,
/// a collision or another beat inside the stencil.
pub const CV_MAX_DELAY: f64 = 5.0;

/// Angle (radians) within which a propagation direction counts as along (or across)
/// the fibre in [`ActivationSummary`].
pub const CV_ANGLE_TOLERANCE: f64 = 0.1;

/// What `summary.json` says of the activation (`activation`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ActivationSummary {
    /// Beats recorded (the most activations of one node).
    pub beats: usize,
    /// Fraction of the nodes activated at least once.
    pub activated_fraction: f64,
    /// Mean conduction velocity of the first beat over the nodes where it propagates
    /// along the fibre (within [`CV_ANGLE_TOLERANCE`]), reference configuration
    /// (`None`: no such node). For a plane wave along the fibres, its speed.
    pub cv_along_fibre: Option<f64>,
    /// Likewise across the fibre.
    pub cv_across_fibre: Option<f64>,
    /// [`ActivationSummary::cv_along_fibre`] in the deformed configuration (the speed
    /// in space, `1 / |F^-T Grad T|` with the `F` of each node's activation; along the
    /// reference fibre).
    pub cv_along_fibre_deformed: Option<f64>,
    /// Likewise across the fibre.
    pub cv_across_fibre_deformed: Option<f64>,
}

/// The tip tracker and the field it pairs with `v`.
#[derive(Clone)]
struct Tips {
    tracker: TipTracker,
    pair: TipPair,
}

/// The second variable of the tips' phase (`[output] tip_delay`).
#[derive(Clone)]
enum TipPair {
    /// The ionic state of this index.
    Recovery(usize),
    /// The potential `delay` samples earlier: the last `delay` samples' `v`, oldest
    /// first (fewer until `delay` samples have passed).
    DelayedV {
        delay: usize,
        /// Nodes of a map.
        nodes: usize,
        history: VecDeque<Vec<f64>>,
    },
}

/// The checkpoint array of [`TipPair::DelayedV`]'s history, the maps one after the
/// other.
const DELAYED_V: &str = "tips_delayed_v";

impl Tips {
    /// Tracks the tips of the sample at time `t` (from `t = tau` on with a delay), then
    /// remembers `v` for a delayed pair.
    fn track(
        &mut self,
        tissue: &TissueState,
        deform: Option<&dyn Fn([f64; 2]) -> [f64; 2]>,
    ) -> Result<()> {
        let (t, v) = (tissue.t(), tissue.v());
        match &mut self.pair {
            TipPair::Recovery(index) => {
                let w = recovery_field(tissue, *index);
                self.tracker.track(t, v, &w, deform)
            }
            TipPair::DelayedV { delay, history, .. } => {
                let mut buffer = Vec::new();
                if history.len() == *delay {
                    buffer = history.pop_front().expect("a delay is at least one sample");
                    self.tracker.track(t, v, &buffer, deform)?;
                }
                buffer.clear();
                buffer.extend_from_slice(v);
                history.push_back(buffer);
                Ok(())
            }
        }
    }

    fn save(&self, chk: Checkpoint) -> Checkpoint {
        let chk = self.tracker.save(chk);
        match &self.pair {
            TipPair::Recovery(_) => chk,
            TipPair::DelayedV { history, .. } => {
                chk.with_array(DELAYED_V, history.iter().flatten().copied().collect())
            }
        }
    }

    /// Restores what [`Tips::save`] stored; nothing is changed on error.
    fn restore(&mut self, chk: &Checkpoint, path: &Path) -> Result<()> {
        let mut pair = self.pair.clone();
        if let TipPair::DelayedV {
            delay,
            nodes,
            history,
        } = &mut pair
        {
            let (delay, nodes) = (*delay, *nodes);
            let data = chk.array(DELAYED_V)?;
            if !data.len().is_multiple_of(nodes)
                || data.len() > delay * nodes
                || data.iter().any(|x| !x.is_finite())
            {
                return Err(Error::format(path, format!("damaged array {DELAYED_V}")));
            }
            *history = data.chunks(nodes).map(<[f64]>::to_vec).collect();
        }
        let mut tracker = self.tracker.clone();
        tracker.restore(chk, path)?;
        (self.tracker, self.pair) = (tracker, pair);
        Ok(())
    }
}

/// The pseudo-ECG, its cadence and configuration, and the prolongation of the
/// displacement to the electrical nodes.
#[derive(Clone)]
struct Ecg {
    ecg: PseudoEcg,
    every: u64,
    configuration: EcgConfiguration,
    fine: FineDisplacement,
    u_fine: Vec<f64>,
}

/// What `summary.json` says of the tips (`tips`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TipsSummary {
    /// Tips at the last sample.
    pub final_count: usize,
    /// Most tips at one sample.
    pub max_count: usize,
    /// The shortest lifetime among the tips alive at the last sample (`None`: none
    /// alive); a run whose tips all live from start to end has `t_end` here.
    pub lifetime_min: Option<f64>,
    /// Tips born (the tips of the first sample included).
    pub births: usize,
    /// Tips that died alone.
    pub deaths: usize,
    /// Annihilations of two tips of opposite charges.
    pub collisions: usize,
    /// Per tip: lifetime, rotation period, meander radius, drift velocity.
    pub tracks: Vec<TipStatistics>,
}

impl Measurements {
    /// The measurements `output` asks for on the electrical `grid` with the mechanics
    /// on `mechanics_grid`, sampled every `mechanics_dt`: tips of `v` and the ionic state
    /// `recovery` (or `v` delayed by `[output] tip_delay`), the ECG with the
    /// conductivity and fibres of `conduction`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for invalid `[output]` keys; tips asked for a model
    /// without a recovery state and without a delay.
    pub fn new(
        output: &Output,
        grid: &Grid,
        mechanics_grid: &Grid,
        recovery: Option<usize>,
        conduction: &DeformedConduction,
        mechanics_dt: f64,
    ) -> Result<Self> {
        let tips = if output.tips {
            let pair = match output.tip_delay_intervals(mechanics_dt)? {
                0 => TipPair::Recovery(recovery.ok_or_else(|| {
                    Error::Config(
                        "[output] tips = true needs an ionic model with a recovery state, or a tip_delay (or set tips = false)"
                            .into(),
                    )
                })?),
                delay => TipPair::DelayedV {
                    delay,
                    nodes: grid.len(),
                    history: VecDeque::with_capacity(delay),
                },
            };
            let detector = PhaseSingularities::try_new(*grid, output.tip_reference)?;
            Some(Tips {
                tracker: TipTracker::try_new(detector, output.tip_link_radius)?,
                pair,
            })
        } else {
            None
        };
        let ecg = if output.electrodes.is_empty() {
            None
        } else {
            Some(Ecg {
                ecg: PseudoEcg::try_new(
                    *grid,
                    output.electrodes.clone(),
                    *conduction.conductivity(),
                    conduction.fibres().clone(),
                )?,
                every: output.ecg_every,
                configuration: output.ecg_configuration,
                fine: FineDisplacement::new(grid, mechanics_grid)?,
                u_fine: vec![0.0; 2 * grid.len()],
            })
        };
        let activation = output.activation.then(|| -> Result<Activation> {
            Ok(Activation {
                times: ActivationTimes::try_new(*grid, DEFAULT_LEVEL)?.with_gradients(),
                fibres: conduction.fibres().clone(),
            })
        });
        Ok(Self {
            tips,
            ecg,
            activation: activation.transpose()?,
        })
    }

    /// Measures the initial condition (at rest mechanically: the reference
    /// configuration), as the first sample.
    ///
    /// # Errors
    /// As the measurements' `track` and `record`.
    pub fn start(&mut self, tissue: &TissueState) -> Result<()> {
        if let Some(tips) = &mut self.tips {
            tips.track(tissue, None)?;
        }
        if let Some(e) = &mut self.ecg {
            e.ecg.record(tissue.t(), tissue.v(), Placement::Reference)?;
        }
        if let Some(a) = &mut self.activation {
            a.times.record(tissue.t(), tissue.v())?;
        }
        Ok(())
    }

    /// The tip tracker, if tips are tracked.
    pub fn tips(&self) -> Option<&TipTracker> {
        self.tips.as_ref().map(|t| &t.tracker)
    }

    /// The pseudo-ECG, if taken.
    pub fn ecg(&self) -> Option<&PseudoEcg> {
        self.ecg.as_ref().map(|e| &e.ecg)
    }

    /// The activation times, if recorded.
    pub fn activation(&self) -> Option<&ActivationTimes> {
        self.activation.as_ref().map(|a| &a.times)
    }

    /// What `summary.json` says of the activation (`None`: not recorded).
    ///
    /// # Errors
    /// As [`conduction_velocity`].
    pub fn activation_summary(&self) -> Result<Option<ActivationSummary>> {
        let Some(a) = &self.activation else {
            return Ok(None);
        };
        let (times, fibres) = (&a.times, &a.fibres);
        let fibre = |k: usize| {
            let n = fibres.at(k);
            [n.x, n.y]
        };
        let normal = |k: usize| {
            let [x, y] = fibre(k);
            [-y, x]
        };
        let along_and_across = |(speed, direction): (Vec<f64>, Vec<[f64; 2]>)| {
            (
                mean_velocity_along(&speed, &direction, fibre, CV_ANGLE_TOLERANCE),
                mean_velocity_along(&speed, &direction, normal, CV_ANGLE_TOLERANCE),
            )
        };
        let reference = match times.beats().first() {
            Some(first) => Some(conduction_velocity(
                times.grid(),
                first,
                None,
                CV_MAX_DELAY,
            )?),
            None => None,
        };
        let (along, across) = reference.map_or((None, None), along_and_across);
        let deformed = times.deformed_velocity(0, CV_MAX_DELAY).transpose()?;
        let (along_deformed, across_deformed) = deformed.map_or((None, None), along_and_across);
        Ok(Some(ActivationSummary {
            beats: times.beats().len(),
            activated_fraction: times.activated_fraction(),
            cv_along_fibre: along,
            cv_across_fibre: across,
            cv_along_fibre_deformed: along_deformed,
            cv_across_fibre_deformed: across_deformed,
        }))
    }

    /// What `summary.json` says of the tips (`None`: not tracked).
    pub fn tips_summary(&self) -> Option<TipsSummary> {
        let tracker = self.tips()?;
        let tracks = tracker.statistics();
        let count = |kind| tracker.events().iter().filter(|e| e.kind == kind).count();
        Some(TipsSummary {
            final_count: tracker.counts().last().map_or(0, |c| c[1] as usize),
            max_count: tracker
                .counts()
                .iter()
                .map(|c| c[1] as usize)
                .max()
                .unwrap_or(0),
            lifetime_min: tracks
                .iter()
                .filter(|s| s.alive)
                .map(|s| s.lifetime)
                .min_by(f64::total_cmp),
            births: count(TipEventKind::Birth),
            deaths: count(TipEventKind::Death),
            collisions: count(TipEventKind::Collision),
            tracks,
        })
    }

    /// Adds the measurements' state to `chk`.
    pub fn save(&self, chk: Checkpoint) -> Checkpoint {
        let chk = match &self.tips {
            Some(t) => t.save(chk),
            None => chk,
        };
        let chk = match &self.ecg {
            Some(e) => e.ecg.save(chk),
            None => chk,
        };
        match &self.activation {
            Some(a) => a.times.save(chk),
            None => chk,
        }
    }

    /// The measurements with the state [`Measurements::save`] stored in `chk` (read
    /// from `path`); `self` is not changed.
    ///
    /// # Errors
    /// [`Error::Format`] for missing or damaged arrays.
    pub fn restored(&self, chk: &Checkpoint, path: &Path) -> Result<Self> {
        let mut tips = self.tips.clone();
        if let Some(t) = &mut tips {
            t.restore(chk, path)?;
        }
        let mut ecg = self.ecg.clone();
        if let Some(e) = &mut ecg {
            e.ecg.restore(chk, path)?;
        }
        let mut activation = self.activation.clone();
        if let Some(a) = &mut activation {
            a.times.restore(chk, path)?;
        }
        Ok(Self {
            tips,
            ecg,
            activation,
        })
    }

    /// Writes the files of the measurements into `out`: `tips.csv`, `tip_events.csv`
    /// and `tips.png` (the trajectories over the final `v`), `ecg.csv` and `ecg.png`,
    /// `activation.npy`, `cv.npy` and `cv_deformed.npy` (beats x ny x nx, `NaN` where
    /// undefined; the speed in the reference and in the deformed configuration) and `activation.png` (the first beat).
    ///
    /// # Errors
    /// I/O and drawing errors.
    pub fn write(&self, out: &Path, grid: &Grid, v_end: &[f64]) -> Result<()> {
        if let Some(tracker) = self.tips() {
            write_tips(out, grid, tracker, v_end)?;
        }
        if let Some(ecg) = self.ecg() {
            write_ecg(out, ecg)?;
        }
        if let Some(times) = self.activation() {
            write_activation(out, times)?;
        }
        Ok(())
    }
}

impl Observer for Measurements {
    fn observe(&mut self, sample: &Sample<'_>) -> Result<()> {
        let tissue = &sample.state.tissue;
        if let Some(tips) = &mut self.tips {
            let (coarse, u) = (sample.mechanics_grid, &sample.state.displacement);
            let deform = |p: [f64; 2]| {
                let at = |c: usize| coarse.bilinear(p, |k| u[2 * k + c]);
                [p[0] + at(0), p[1] + at(1)]
            };
            tips.track(tissue, Some(&deform))?;
        }
        if let Some(a) = &mut self.activation {
            a.times
                .record_deformed(tissue.t(), tissue.v(), Some(sample.deformation))?;
        }
        if let Some(e) = &mut self.ecg {
            if sample.state.intervals.is_multiple_of(e.every) {
                let placement = match e.configuration {
                    EcgConfiguration::Reference => Placement::Reference,
                    EcgConfiguration::Deformed => {
                        e.fine.prolong(&sample.state.displacement, &mut e.u_fine)?;
                        Placement::Deformed {
                            deformation: sample.deformation,
                            displacement: &e.u_fine,
                        }
                    }
                };
                e.ecg.record(tissue.t(), tissue.v(), placement)?;
            }
        }
        Ok(())
    }
}

/// The ionic state `index` of every node: the states themselves for a one-state model
/// (no copy on the hot path), gathered otherwise.
fn recovery_field(tissue: &TissueState, index: usize) -> std::borrow::Cow<'_, [f64]> {
    if tissue.n_states() == 1 {
        std::borrow::Cow::Borrowed(tissue.states())
    } else {
        std::borrow::Cow::Owned(tissue.state_field(index))
    }
}

/// Prolongs an interleaved displacement from the mechanics grid to the electrical one
/// (plan once: owns the transfer and a buffer).
#[derive(Clone)]
pub(super) struct FineDisplacement {
    transfer: Transfer,
    component: Vec<f64>,
    component_fine: Vec<f64>,
}

impl FineDisplacement {
    /// The prolongation from `mechanics_grid` to `grid`.
    ///
    /// # Errors
    /// Grids that are not a coarsening of each other.
    pub(super) fn new(grid: &Grid, mechanics_grid: &Grid) -> Result<Self> {
        let transfer = Transfer::with_defaults(*grid, grid.nx() / mechanics_grid.nx())?;
        Ok(Self {
            transfer,
            component: mechanics_grid.zeros(),
            component_fine: grid.zeros(),
        })
    }

    /// `fine` (interleaved, electrical grid) from `coarse` (interleaved, mechanics grid).
    ///
    /// # Errors
    /// Fields that do not fit the grids.
    pub(super) fn prolong(&mut self, coarse: &[f64], fine: &mut [f64]) -> Result<()> {
        crate::error::ensure_counts([
            (
                "mechanics displacement",
                2 * self.transfer.coarse().len(),
                coarse.len(),
            ),
            (
                "prolonged displacement",
                2 * self.transfer.fine().len(),
                fine.len(),
            ),
        ])?;
        for c in 0..2 {
            self.component.clear();
            self.component
                .extend(coarse.chunks_exact(2).map(|node| node[c]));
            self.transfer
                .prolong(&self.component, &mut self.component_fine)?;
            for (node, &src) in fine.chunks_exact_mut(2).zip(&self.component_fine) {
                node[c] = src;
            }
        }
        Ok(())
    }
}

/// `tips.csv`, `tip_events.csv`, `tips.png`.
fn write_tips(out: &Path, grid: &Grid, tracker: &TipTracker, v_end: &[f64]) -> Result<()> {
    let mut text = String::from("t,id,charge,x,y,x_deformed,y_deformed,phase\n");
    for r in tracker.rows() {
        let ([x, y], [xd, yd]) = (r.position, r.deformed);
        text.push_str(&format!(
            "{},{},{},{x},{y},{xd},{yd},{}\n",
            r.t, r.id, r.charge, r.phase
        ));
    }
    io::write_atomic(out.join("tips.csv"), text.as_bytes())?;
    let mut text = String::from("t,kind,ids\n");
    for e in tracker.events() {
        let ids: Vec<String> = e.ids.iter().map(u64::to_string).collect();
        text.push_str(&format!("{},{},{}\n", e.t, e.kind.label(), ids.join(" ")));
    }
    io::write_atomic(out.join("tip_events.csv"), text.as_bytes())?;
    let style = HeatMapStyle {
        overlay: trajectory_segments(grid, tracker),
        ..HeatMapStyle::titled("tip trajectories (white: +1, black: -1) over the final v")
    };
    io::heat_map(out.join("tips.png"), &Lattice::of_grid(grid), v_end, &style)
}

/// The trajectories as segments between consecutive samples of each tip, white for
/// charge `+1`, black for `-1`; no segment across a periodic seam.
fn trajectory_segments(grid: &Grid, tracker: &TipTracker) -> Vec<(io::Segment, io::Rgb)> {
    let mut last: std::collections::HashMap<u64, [f64; 2]> = Default::default();
    let mut segments = Vec::new();
    let half = grid.extent().map(|l| 0.5 * l);
    for r in tracker.rows() {
        if let Some(p) = last.insert(r.id, r.position) {
            let q = r.position;
            if (q[0] - p[0]).abs() < half[0] && (q[1] - p[1]).abs() < half[1] {
                let color = if r.charge > 0 { [255; 3] } else { [0; 3] };
                segments.push(([p, q], color));
            }
        }
    }
    segments
}

/// `ecg.csv` (`t, phi_0, phi_1, ...`) and `ecg.png`.
fn write_ecg(out: &Path, ecg: &PseudoEcg) -> Result<()> {
    let mut text = String::from("t");
    for k in 0..ecg.electrodes().len() {
        text.push_str(&format!(",phi{k}"));
    }
    text.push('\n');
    for row in ecg.rows() {
        let line: Vec<String> = row.iter().map(f64::to_string).collect();
        text.push_str(&line.join(","));
        text.push('\n');
    }
    io::write_atomic(out.join("ecg.csv"), text.as_bytes())?;
    let t: Vec<f64> = ecg.rows().iter().map(|r| r[0]).collect();
    let columns: Vec<Vec<f64>> = (0..ecg.electrodes().len())
        .map(|k| ecg.rows().iter().map(|r| r[k + 1]).collect())
        .collect();
    let labels: Vec<String> = ecg
        .electrodes()
        .iter()
        .map(|e| format!("electrode ({}, {}, {})", e[0], e[1], e[2]))
        .collect();
    let series: Vec<io::Series> = labels
        .iter()
        .zip(&columns)
        .map(|(label, phi)| io::Series::new(label, &t, phi))
        .collect();
    io::line_plot(
        out.join("ecg.png"),
        &series,
        &io::LinePlotStyle {
            labels: io::Labels::new("pseudo-ECG", "t", "phi"),
            ..Default::default()
        },
    )
}

/// `activation.npy`, `cv.npy` (reference configuration), `cv_deformed.npy` (deformed)
/// and `activation.png`.
fn write_activation(out: &Path, times: &ActivationTimes) -> Result<()> {
    let grid = *times.grid();
    let shape = [times.beats().len(), grid.ny(), grid.nx()];
    io::npy::write(out.join("activation.npy"), &shape, &times.beats().concat())?;
    let speeds = times
        .beats()
        .iter()
        .map(|beat| conduction_velocity(&grid, beat, None, CV_MAX_DELAY).map(|c| c.0))
        .collect::<Result<Vec<_>>>()?;
    io::npy::write(out.join("cv.npy"), &shape, &speeds.concat())?;
    let deformed = (0..times.beats().len())
        .filter_map(|beat| times.deformed_velocity(beat, CV_MAX_DELAY))
        .map(|c| c.map(|c| c.0))
        .collect::<Result<Vec<_>>>()?;
    io::npy::write(out.join("cv_deformed.npy"), &shape, &deformed.concat())?;
    match times.beats().first() {
        Some(first) => io::heat_map(
            out.join("activation.png"),
            &Lattice::of_grid(&grid),
            first,
            &HeatMapStyle {
                value_label: Some("time".into()),
                ..HeatMapStyle::titled("activation time of the first beat (grey: none)")
            },
        ),
        None => Ok(()),
    }
}
