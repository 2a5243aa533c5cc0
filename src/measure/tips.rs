//! Spiral-tip tracking: the phase singularities of every sample
//! ([`PhaseSingularities`], to sub-grid accuracy) linked into trajectories with stable
//! ids, their births, deaths and collisions, and per tip its lifetime, rotation period,
//! meander radius and drift velocity.
//!
//! **Linking.** The tips of a sample are matched to the live tips of the previous one by
//! increasing periodic distance, tip by tip, among tips of the same charge no farther
//! apart than the link radius; a matched tip keeps its id. A live tip left unmatched has
//! died: if a live tip of the opposite charge died in the same sample within the link
//! radius, the two annihilated (one [`TipEventKind::Collision`]), otherwise it is a
//! [`TipEventKind::Death`]. A new tip left unmatched is born (a new id; the tips of the
//! first sample are born too).
//!
//! **Phase of a tip.** The phase `atan2(w - w*, v - v*)` of the bilinear interpolants at
//! one grid spacing from the tip along `+X`, unwrapped from sample to sample. As a
//! spiral turns once, the phase near its tip advances by `2 pi` whatever the tip's
//! motion (the winding number is one), so the **rotation period** is `2 pi / |omega|`,
//! `omega` the least-squares slope of the phase against time (once the tip has turned
//! at least once).
//!
//! **Meander.** The trajectory, unwrapped across the periodic seams, is fitted by a
//! circle (Kåsa's algebraic least squares: `x^2 + y^2 + D x + E y + F = 0`); the
//! **meander radius** is its radius. The **drift velocity** is the least-squares slope
//! of the position against time.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::electrics::observables::PhaseSingularities;
use crate::error::{ensure_positive, Error, Result};
use crate::grid::Grid;
use crate::io::Checkpoint;

/// One tip at one sample: a row of `tips.csv`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TipRow {
    /// Time of the sample.
    pub t: f64,
    /// The tip's id (stable along its trajectory).
    pub id: u64,
    /// Topological charge (`+1`: the phase increases counter-clockwise around it).
    pub charge: i32,
    /// Position in the reference configuration `[X, Y]`, inside the grid's period.
    pub position: [f64; 2],
    /// Position in the deformed configuration, `x = X + u(X)` (the reference position
    /// on a rigid tissue).
    pub deformed: [f64; 2],
    /// The tip's phase (radians, unwrapped along the trajectory).
    pub phase: f64,
}

/// What happened to tips at a sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TipEventKind {
    /// A tip appeared (no live tip of its charge within the link radius).
    Birth,
    /// A tip disappeared alone.
    Death,
    /// Two tips of opposite charges disappeared together, within the link radius of
    /// each other: they annihilated.
    Collision,
}

impl TipEventKind {
    /// The name written in `tip_events.csv`.
    pub fn label(self) -> &'static str {
        match self {
            TipEventKind::Birth => "birth",
            TipEventKind::Death => "death",
            TipEventKind::Collision => "collision",
        }
    }

    fn code(self) -> f64 {
        match self {
            TipEventKind::Birth => 0.0,
            TipEventKind::Death => 1.0,
            TipEventKind::Collision => 2.0,
        }
    }

    fn from_code(code: f64) -> Option<Self> {
        [Self::Birth, Self::Death, Self::Collision]
            .into_iter()
            .find(|k| k.code() == code)
    }
}

/// An event of `tip_events.csv`: births and deaths name one tip, collisions two.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TipEvent {
    /// Time of the sample at which it was seen (a death or collision: the first sample
    /// without the tips).
    pub t: f64,
    /// What happened.
    pub kind: TipEventKind,
    /// The tips concerned.
    pub ids: Vec<u64>,
}

/// What a tip did over its life (`summary.json`, `tips`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TipStatistics {
    /// The tip's id.
    pub id: u64,
    /// Its charge.
    pub charge: i32,
    /// Time it was first seen.
    pub first_seen: f64,
    /// Time it was last seen.
    pub last_seen: f64,
    /// `last_seen - first_seen`.
    pub lifetime: f64,
    /// Whether it was still alive at the last sample.
    pub alive: bool,
    /// Mean rotation period from the tip's phase (`None`: less than one turn).
    pub period: Option<f64>,
    /// Radius of the circle fitted to the trajectory (`None`: fewer than 3 samples or
    /// a degenerate fit).
    pub meander_radius: Option<f64>,
    /// Centre of that circle (reference configuration, unwrapped from the first
    /// position, so possibly outside the grid's period).
    pub meander_centre: Option<[f64; 2]>,
    /// Least-squares velocity of the position (length / time; `None`: fewer than 2
    /// samples).
    pub drift_velocity: Option<[f64; 2]>,
}

/// A tip alive at the last sample.
#[derive(Clone, Copy, Debug, PartialEq)]
struct LiveTip {
    id: u64,
    charge: i32,
    position: [f64; 2],
    phase: f64,
}

/// Tracks spiral tips sample by sample (plan once: owns the detector).
#[derive(Clone, Debug)]
pub struct TipTracker {
    detector: PhaseSingularities,
    link_radius: f64,
    next_id: u64,
    live: Vec<LiveTip>,
    rows: Vec<TipRow>,
    events: Vec<TipEvent>,
    /// `(t, number of tips)` per sample.
    counts: Vec<[f64; 2]>,
}

impl TipTracker {
    /// A tracker of the phase singularities that `detector` finds, linked within
    /// `link_radius` (length units) from sample to sample.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if `link_radius` is not positive and finite.
    pub fn try_new(detector: PhaseSingularities, link_radius: f64) -> Result<Self> {
        ensure_positive("tip_link_radius", link_radius)?;
        Ok(Self {
            detector,
            link_radius,
            next_id: 0,
            live: Vec::new(),
            rows: Vec::new(),
            events: Vec::new(),
            counts: Vec::new(),
        })
    }

    /// The grid of the maps.
    pub fn grid(&self) -> &Grid {
        self.detector.grid()
    }

    /// Feeds the maps `(v, w)` at time `t`; `deform` maps a reference position to the
    /// deformed one (`None`: a rigid tissue).
    ///
    /// # Errors
    /// As [`PhaseSingularities::detect`]; [`Error::InvalidParameter`] if `t` does not
    /// increase.
    pub fn track(
        &mut self,
        t: f64,
        v: &[f64],
        w: &[f64],
        deform: Option<&dyn Fn([f64; 2]) -> [f64; 2]>,
    ) -> Result<()> {
        if let Some(&[last, _]) = self.counts.last() {
            if !(t > last) {
                return Err(Error::InvalidParameter {
                    name: "sample time",
                    value: t,
                    reason: "must increase from sample to sample",
                });
            }
        }
        let grid = *self.grid();
        let reference = self.detector.reference();
        let found: Vec<([f64; 2], i32)> = self
            .detector
            .detect(v, w)?
            .iter()
            .map(|tip| (tip.core, tip.charge))
            .collect();
        let links = self.link(&grid, &found);
        let mut next = Vec::with_capacity(found.len());
        for (k, &(position, charge)) in found.iter().enumerate() {
            let phase = tip_phase(&grid, v, w, reference, position);
            let tip = match links[k] {
                Some(p) => {
                    let old = self.live[p];
                    LiveTip {
                        position,
                        phase: old.phase + wrap(phase - old.phase),
                        ..old
                    }
                }
                None => {
                    let id = self.next_id;
                    self.next_id += 1;
                    self.events.push(TipEvent {
                        t,
                        kind: TipEventKind::Birth,
                        ids: vec![id],
                    });
                    LiveTip {
                        id,
                        charge,
                        position,
                        phase,
                    }
                }
            };
            self.rows.push(TipRow {
                t,
                id: tip.id,
                charge,
                position,
                deformed: deform.map_or(position, |d| d(position)),
                phase: tip.phase,
            });
            next.push(tip);
        }
        let dead: Vec<LiveTip> = (0..self.live.len())
            .filter(|p| !links.contains(&Some(*p)))
            .map(|p| self.live[p])
            .collect();
        self.record_deaths(&grid, t, &dead);
        self.live = next;
        self.counts.push([t, found.len() as f64]);
        Ok(())
    }

    /// For each found tip, the index of the live tip it continues (greedy by distance).
    fn link(&self, grid: &Grid, found: &[([f64; 2], i32)]) -> Vec<Option<usize>> {
        let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
        for (k, &(position, charge)) in found.iter().enumerate() {
            for (p, old) in self.live.iter().enumerate() {
                let d = distance(grid, position, old.position);
                if old.charge == charge && d <= self.link_radius {
                    pairs.push((d, k, p));
                }
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
        let mut links = vec![None; found.len()];
        let mut taken = vec![false; self.live.len()];
        for (_, k, p) in pairs {
            if links[k].is_none() && !taken[p] {
                links[k] = Some(p);
                taken[p] = true;
            }
        }
        links
    }

    /// Deaths and collisions of the live tips `dead` that were not seen at `t`.
    fn record_deaths(&mut self, grid: &Grid, t: f64, dead: &[LiveTip]) {
        let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
        for (a, p) in dead.iter().enumerate() {
            for (b, q) in dead.iter().enumerate().skip(a + 1) {
                let d = distance(grid, p.position, q.position);
                if p.charge == -q.charge && d <= self.link_radius {
                    pairs.push((d, a, b));
                }
            }
        }
        pairs.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)).then(x.2.cmp(&y.2)));
        let mut done = vec![false; dead.len()];
        let mut events = Vec::new();
        for (_, a, b) in pairs {
            if !done[a] && !done[b] {
                done[a] = true;
                done[b] = true;
                let mut ids = vec![dead[a].id, dead[b].id];
                ids.sort_unstable();
                events.push((ids[0], TipEventKind::Collision, ids));
            }
        }
        for (a, tip) in dead.iter().enumerate() {
            if !done[a] {
                events.push((tip.id, TipEventKind::Death, vec![tip.id]));
            }
        }
        events.sort_by_key(|e| e.0);
        self.events.extend(
            events
                .into_iter()
                .map(|(_, kind, ids)| TipEvent { t, kind, ids }),
        );
    }

    /// Every tip at every sample, in the order seen.
    pub fn rows(&self) -> &[TipRow] {
        &self.rows
    }

    /// Births, deaths and collisions, in the order seen.
    pub fn events(&self) -> &[TipEvent] {
        &self.events
    }

    /// `[t, number of tips]` at every sample.
    pub fn counts(&self) -> &[[f64; 2]] {
        &self.counts
    }

    /// The statistics of every tip seen, by id.
    pub fn statistics(&self) -> Vec<TipStatistics> {
        let grid = *self.grid();
        // by id, in increasing order; sized by the rows, not by the ids (a restored
        // checkpoint may hold any id below 2^53)
        let mut by_id: std::collections::BTreeMap<u64, Vec<&TipRow>> = Default::default();
        for row in &self.rows {
            by_id.entry(row.id).or_default().push(row);
        }
        by_id
            .values()
            .map(|rows| {
                let id = rows[0].id;
                statistics(&grid, rows, self.live.iter().any(|l| l.id == id))
            })
            .collect()
    }

    /// Adds the tracker's state to `chk` (the arrays of [`arrays`]): everything
    /// [`TipTracker::restore`] needs to continue bit for bit.
    pub fn save(&self, chk: Checkpoint) -> Checkpoint {
        let rows = self.rows.iter().flat_map(|r| {
            let ([x, y], [xd, yd]) = (r.position, r.deformed);
            [r.t, r.id as f64, f64::from(r.charge), x, y, xd, yd, r.phase]
        });
        let events = self.events.iter().flat_map(|e| {
            let second = e.ids.get(1).map_or(-1.0, |&id| id as f64);
            [e.t, e.kind.code(), e.ids[0] as f64, second]
        });
        let live = self.live.iter().flat_map(|l| {
            let [x, y] = l.position;
            [l.id as f64, f64::from(l.charge), x, y, l.phase]
        });
        chk.with_array(arrays::ROWS, rows.collect())
            .with_array(arrays::EVENTS, events.collect())
            .with_array(arrays::LIVE, live.collect())
            .with_array(arrays::COUNTS, self.counts.concat())
            .with_array(arrays::NEXT_ID, vec![self.next_id as f64])
    }

    /// Restores what [`TipTracker::save`] stored in `chk` (read from `path`, for
    /// messages). Nothing is changed on error.
    ///
    /// # Errors
    /// [`Error::Format`] for missing or damaged arrays.
    pub fn restore(&mut self, chk: &Checkpoint, path: &Path) -> Result<()> {
        let invalid =
            |name: &str| Error::format(path, format!("damaged tip-tracking array {name}"));
        let chunks = |name: &'static str, width: usize| -> Result<Vec<Vec<f64>>> {
            let data = chk.array(name)?;
            if !data.len().is_multiple_of(width) || data.iter().any(|x| !x.is_finite()) {
                return Err(invalid(name));
            }
            Ok(data.chunks(width).map(<[f64]>::to_vec).collect())
        };
        let id = |x: f64, name: &str| {
            (x >= 0.0 && x.fract() == 0.0 && x < 2f64.powi(53))
                .then_some(x as u64)
                .ok_or_else(|| invalid(name))
        };
        let charge = |x: f64, name: &str| {
            (x != 0.0 && x.fract() == 0.0 && x.abs() <= 4.0)
                .then_some(x as i32)
                .ok_or_else(|| invalid(name))
        };
        let next_id = match chk.array(arrays::NEXT_ID)? {
            [n] => id(*n, arrays::NEXT_ID)?,
            _ => return Err(invalid(arrays::NEXT_ID)),
        };
        let rows = chunks(arrays::ROWS, 8)?
            .into_iter()
            .map(|r| {
                Ok(TipRow {
                    t: r[0],
                    id: id(r[1], arrays::ROWS)?,
                    charge: charge(r[2], arrays::ROWS)?,
                    position: [r[3], r[4]],
                    deformed: [r[5], r[6]],
                    phase: r[7],
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let events = chunks(arrays::EVENTS, 4)?
            .into_iter()
            .map(|e| {
                let kind = TipEventKind::from_code(e[1]).ok_or_else(|| invalid(arrays::EVENTS))?;
                let mut ids = vec![id(e[2], arrays::EVENTS)?];
                if e[3] >= 0.0 {
                    ids.push(id(e[3], arrays::EVENTS)?);
                }
                Ok(TipEvent { t: e[0], kind, ids })
            })
            .collect::<Result<Vec<_>>>()?;
        let live = chunks(arrays::LIVE, 5)?
            .into_iter()
            .map(|l| {
                Ok(LiveTip {
                    id: id(l[0], arrays::LIVE)?,
                    charge: charge(l[1], arrays::LIVE)?,
                    position: [l[2], l[3]],
                    phase: l[4],
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let counts: Vec<[f64; 2]> = chunks(arrays::COUNTS, 2)?
            .into_iter()
            .map(|c| [c[0], c[1]])
            .collect();
        if rows.iter().any(|r| r.id >= next_id) || live.iter().any(|l| l.id >= next_id) {
            return Err(invalid(arrays::NEXT_ID));
        }
        self.next_id = next_id;
        self.live = live;
        self.rows = rows;
        self.events = events;
        self.counts = counts;
        Ok(())
    }
}

/// Names of the tracker's arrays in a checkpoint (`docs/outputs.md`).
pub mod arrays {
    /// Rows `[t, id, charge, x, y, x_deformed, y_deformed, phase]`.
    pub const ROWS: &str = "tips_rows";
    /// Events `[t, kind (0 birth, 1 death, 2 collision), id, second id or -1]`.
    pub const EVENTS: &str = "tips_events";
    /// Live tips `[id, charge, x, y, phase]`.
    pub const LIVE: &str = "tips_live";
    /// `[t, number of tips]` per sample.
    pub const COUNTS: &str = "tips_counts";
    /// The next id, `[n]`.
    pub const NEXT_ID: &str = "tips_next_id";
}

/// Periodic distance between two points.
fn distance(grid: &Grid, a: [f64; 2], b: [f64; 2]) -> f64 {
    let [dx, dy] = grid.minimal_image([a[0] - b[0], a[1] - b[1]]);
    dx.hypot(dy)
}

/// `a` wrapped to `[-pi, pi)`.
fn wrap(a: f64) -> f64 {
    use std::f64::consts::TAU;
    a - TAU * (a / TAU).round()
}

/// The phase of the bilinear interpolants one grid spacing from the tip along `+X`.
fn tip_phase(grid: &Grid, v: &[f64], w: &[f64], reference: [f64; 2], tip: [f64; 2]) -> f64 {
    let p = [tip[0] + grid.h(), tip[1]];
    let dv = grid.bilinear(p, |k| v[k]) - reference[0];
    let dw = grid.bilinear(p, |k| w[k]) - reference[1];
    dw.atan2(dv)
}

/// The statistics of one tip from its rows (in time order).
fn statistics(grid: &Grid, rows: &[&TipRow], alive: bool) -> TipStatistics {
    let (first, last) = (rows[0], rows[rows.len() - 1]);
    // the trajectory unwrapped across the periodic seams
    let mut path = Vec::with_capacity(rows.len());
    let mut at = first.position;
    for row in rows {
        let [dx, dy] = grid.minimal_image([row.position[0] - at[0], row.position[1] - at[1]]);
        at = [at[0] + dx, at[1] + dy];
        path.push(at);
    }
    let times: Vec<f64> = rows.iter().map(|r| r.t).collect();
    let phases: Vec<f64> = rows.iter().map(|r| r.phase).collect();
    let turned = (last.phase - first.phase).abs() >= std::f64::consts::TAU;
    let period = slope(&times, &phases)
        .filter(|_| turned)
        .map(|rate| std::f64::consts::TAU / rate.abs());
    let circle = fit_circle(&path);
    TipStatistics {
        id: first.id,
        charge: first.charge,
        first_seen: first.t,
        last_seen: last.t,
        lifetime: last.t - first.t,
        alive,
        period,
        meander_radius: circle.map(|c| c.1),
        meander_centre: circle.map(|c| c.0),
        drift_velocity: drift(&times, &path),
    }
}

/// Kåsa's circle through the points: least squares of `x^2 + y^2 + D x + E y + F`,
/// centred on the mean; `(centre, radius)`, `None` if degenerate.
pub fn fit_circle(points: &[[f64; 2]]) -> Option<([f64; 2], f64)> {
    if points.len() < 3 {
        return None;
    }
    let n = points.len() as f64;
    let mean = points
        .iter()
        .fold([0.0, 0.0], |m, p| [m[0] + p[0] / n, m[1] + p[1] / n]);
    // normal equations of (u, v, c) in u^2 + v^2 = 2 a u + 2 b v + c, centred coordinates
    let mut m = nalgebra::Matrix3::<f64>::zeros();
    let mut r = nalgebra::Vector3::<f64>::zeros();
    for p in points {
        let (u, v) = (p[0] - mean[0], p[1] - mean[1]);
        let row = nalgebra::Vector3::new(2.0 * u, 2.0 * v, 1.0);
        m += row * row.transpose();
        r += row * (u * u + v * v);
    }
    let s = m.lu().solve(&r)?;
    let radius2 = s[2] + s[0] * s[0] + s[1] * s[1];
    (radius2 > 0.0 && radius2.is_finite())
        .then(|| ([mean[0] + s[0], mean[1] + s[1]], radius2.sqrt()))
}

/// Least-squares slope of the positions against the times.
fn drift(times: &[f64], path: &[[f64; 2]]) -> Option<[f64; 2]> {
    let column = |c: usize| path.iter().map(|p| p[c]).collect::<Vec<_>>();
    Some([slope(times, &column(0))?, slope(times, &column(1))?])
}

/// Least-squares slope of `values` against `times` (`None`: fewer than 2 distinct
/// times).
fn slope(times: &[f64], values: &[f64]) -> Option<f64> {
    let n = times.len() as f64;
    let tm = times.iter().sum::<f64>() / n;
    let var: f64 = times.iter().map(|t| (t - tm).powi(2)).sum();
    if times.len() < 2 || var <= 0.0 {
        return None;
    }
    let vm = values.iter().sum::<f64>() / n;
    let cov: f64 = times
        .iter()
        .zip(values)
        .map(|(t, v)| (t - tm) * (v - vm))
        .sum();
    Some(cov / var)
}
