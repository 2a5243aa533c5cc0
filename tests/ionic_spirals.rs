//! Spiral waves of Fenton–Karma (MBR set), Bueno-Orovio (EPI and TNNP sets) and
//! Luo–Rudy 1991 on the rigid periodic tissue, started from a counter-rotating pair of
//! pinwheels ([`pinwheels`]), with the rotation period at three probes and the
//! wavelength of the final map (`docs/ionic.md` §9). Minutes of CPU: `#[ignore]`d, run
//! with
//!
//! ```text
//! cargo test --release --test ionic_spirals -- --ignored --nocapture
//! ```
//!
//! Tissue-scale units: the models are in ms, so `h` is in mm, `D` in mm^2/ms and `dt`
//! in ms: `D = 0.1 mm^2/ms` (Fenton–Karma's and Luo–Rudy's 1 cm^2/s) and
//! `0.1171 mm^2/ms` (Bueno-Orovio's 1.171 cm^2/s), `h = 0.5 mm` (coarse: the papers use
//! 0.25 mm and less), Rush–Larsen at `dt = 0.1 ms` (Luo–Rudy 1991: 0.05 ms).
//!
//! Where the pinwheels take their states from:
//! * Fenton–Karma MBR: a single cell's paced cycle of 500 ms (rest, a stimulus at 12 %
//!   of it, the action potential, recovery), the pair a quarter of the side apart
//!   (front at the phase fraction `q = 0.12`). Its action potential (160 ms) is short
//!   beside the cycle; the pattern breaks up.
//! * Bueno-Orovio and Luo–Rudy 1991: the pulse circulating on a 1D periodic ring
//!   ([`ring`]: the same tissue stepper on a strip of [`RING_ROWS`] rows) of 122 mm
//!   (Bueno-Orovio; period 292 ms for EPI, 259 ms for TNNP) and 160 mm (Luo–Rudy; 399
//!   ms), whose action potential has adapted to the ring's short cycle, so the pattern
//!   has an excitable gap; the pair half the side apart, its front at `q = 0.5` (on the
//!   segment between the centres; EPI) or `0.7` (TNNP, Luo–Rudy), so that the far field
//!   starts refractory, half (0.3 of) a cycle behind the front, and the first wave does
//!   not sweep the whole sheet at once.
//!
//! Outcomes (`docs/ionic.md` §9 has the numbers and what else was tried): EPI a stable
//! pair (one period at every probe, asserted to 2 %); TNNP on 240 mm sustained but
//! irregular; Luo–Rudy 1991 on 180 mm sustained, fragmenting, to the end of its 1.2 s
//! (only two upstrokes per probe in the measured part: persistence beyond it not
//! shown). Laid out from a single cell's long cycle (500–700 ms, a full-length action
//! potential, the pair a quarter of the side apart) the Bueno-Orovio and Luo–Rudy
//! activity died out within 400–800 ms.

use cardiomech::electrics::observables::{wavelengths, UpstrokeDetector};
use cardiomech::electrics::{NoSource, TissueState};
use cardiomech::io::{heat_map, HeatMapStyle, Lattice};
use cardiomech::ionic::cell::{CellRun, HeldStretch, Pacing};
use cardiomech::ionic::{BuenoOrovio, FentonKarma, IonicModel, Kernel, LuoRudy1991, Scheme};
use cardiomech::study::nearest_node;
use cardiomech::Grid;
use std::time::Instant;

/// The tissue: diffusivity `d` (mm^2/ms), spacing `h` (mm), Rush–Larsen time step `dt`
/// (ms), and the level of the upstrokes and wavelengths (`v` in the model's unit).
#[derive(Clone, Copy)]
struct Tissue {
    d: f64,
    h: f64,
    dt: f64,
    level: f64,
}

/// The rigid tissue on `grid` (isotropic `D`, Rush–Larsen).
fn rigid(grid: Grid, tissue: Tissue) -> cardiomech::electrics::Tissue {
    cardiomech::electrics::Tissue {
        grid,
        conductivity: [tissue.d, tissue.d],
        dt: tissue.dt,
        scheme: Scheme::RushLarsen,
        kernel: Kernel::Auto,
    }
}

/// Rows of the ring's strip: the fewest a [`Grid`] allows (the strip stays uniform
/// along Y, so it is a 1D ring).
const RING_ROWS: usize = Grid::MIN_NODES;

/// One pulse circulating on a periodic ring: a row of the strip (`v` and the states),
/// the ring's length (mm), the position of the pulse's front (mm from node 0; the pulse
/// runs to +X) and its period (ms).
#[derive(Clone)]
struct Ring {
    length: f64,
    v: Vec<f64>,
    states: Vec<f64>,
    front: f64,
    period: f64,
}

impl Ring {
    /// The state at arc position `x` (mm, periodic), linear between the nodes.
    fn at(&self, x: f64, v: &mut f64, s: &mut [f64]) {
        let n = self.v.len();
        let ns = s.len();
        let u = (x / self.length).rem_euclid(1.0) * n as f64;
        let f = u - u.floor();
        let k0 = (u.floor() as usize) % n;
        let k1 = (k0 + 1) % n;
        *v = (1.0 - f) * self.v[k0] + f * self.v[k1];
        for (i, si) in s.iter_mut().enumerate() {
            *si = (1.0 - f) * self.states[k0 * ns + i] + f * self.states[k1 * ns + i];
        }
    }
}

/// Where the pulse on the row `v` (running to +X) has its front: the downward crossing
/// of `level` from `v[k]` to `v[k + 1]`, in mm from node 0.
fn front_of(v: &[f64], h: f64, level: f64) -> Option<f64> {
    let n = v.len();
    (0..n).find_map(|k| {
        let (a, b) = (v[k], v[(k + 1) % n]);
        (a >= level && b < level).then(|| (k as f64 + (a - level) / (a - b)) * h)
    })
}

/// A pulse on a ring of `lengths[0]` mm, laid out from a single cell's action potential
/// (stimulus `stimulus` for 1 ms) at the guessed speed `speed` (mm/ms: the node a
/// distance `s` behind the front takes the cell's state `s / speed` after its upstroke),
/// run three rotations; then resampled (by arc fraction, from the front) onto each next
/// length and run three rotations there. The period is the interval between the
/// upstrokes at node 0 after the first rotation. Returns the ring after each length
/// on which the pulse survived, up to the first on which it died.
fn ring<M: IonicModel + Clone>(
    model: &M,
    tissue: Tissue,
    stimulus: f64,
    speed: f64,
    lengths: &[f64],
) -> Vec<Ring> {
    let Tissue { h, dt, level, .. } = tissue;
    let ns = model.n_states();
    let (v0, s0) = model.resting_state();
    let n0 = (lengths[0] / h).round() as usize;
    let l0 = n0 as f64 * h;
    let trace = CellRun {
        dt,
        t_end: 20.0 + l0 / speed,
        scheme: Scheme::RushLarsen,
        stretch: HeldStretch::NONE,
    }
    .run_paced(model, v0, &s0, &Pacing::single(10.0, 1.0, stimulus))
    .unwrap();
    let k_up = (0..trace.len())
        .find(|&k| trace.v[k] >= level)
        .expect("the cell fires");
    let mut current = Ring {
        length: l0,
        v: vec![0.0; n0],
        states: vec![0.0; n0 * ns],
        front: 0.0,
        period: l0 / speed,
    };
    for i in 0..n0 {
        let behind = (-(i as f64) * h).rem_euclid(l0);
        let k = (k_up + (behind / speed / dt).round() as usize).min(trace.len() - 1);
        current.v[i] = trace.v[k];
        current.states[i * ns..(i + 1) * ns].copy_from_slice(&trace.states[k * ns..(k + 1) * ns]);
    }
    let mut rings = Vec::new();
    for &length in lengths {
        let n = (length / h).round() as usize;
        let length = n as f64 * h;
        let grid = Grid::try_new(n, RING_ROWS, h, [0.0, 0.0]).unwrap();
        let mut stepper = rigid(grid, tissue).stepper_with(model.clone()).unwrap();
        let mut state = TissueState::resting(&grid, model);
        let (mut v, mut s) = (0.0, vec![0.0; ns]);
        for i in 0..n {
            let x = current.front + i as f64 * h * current.length / length;
            current.at(x, &mut v, &mut s);
            for j in 0..RING_ROWS {
                let c = grid.idx(i, j);
                state.v_mut()[c] = v;
                state.states_mut()[c * ns..(c + 1) * ns].copy_from_slice(&s);
            }
        }
        let cycle = current.period * length / current.length;
        let t_end = 3.0 * cycle;
        let mut detector = UpstrokeDetector::try_new(level).unwrap();
        let steps = (1.0 / dt).round() as usize;
        while state.t() < t_end - 1e-9 {
            stepper.run(&mut state, steps, &NoSource).unwrap();
            if state.t() >= cycle {
                detector.push(state.t(), state.v()[0]).unwrap();
            }
        }
        let row = state.v()[..n].to_vec();
        let last = detector.upstrokes().last().copied();
        let alive = last.is_some_and(|t| t_end - t < 1.5 * cycle);
        let (Some(period), Some(front), true) =
            (detector.period(), front_of(&row, h, level), alive)
        else {
            println!("{}: ring of {length:.1} mm: the pulse died", model.name());
            break;
        };
        println!(
            "{}: ring of {length:.1} mm: period {period:.1} ms, speed {:.3} mm/ms",
            model.name(),
            length / period
        );
        current = Ring {
            length,
            front,
            v: row,
            states: state.states()[..n * ns].to_vec(),
            period,
        };
        rings.push(current.clone());
    }
    rings
}

/// Where the pinwheels' states come from: a single cell's paced cycle (rest, a stimulus
/// of `stimulus` for 1 ms at 12 % of `cycle`, the action potential, recovery), the
/// phase fraction `q` taking the sample `q` of the way through it; or the pulse of a
/// [`ring`] (`lengths`, `speed`, `stimulus` as there), `q` taking the state
/// `(q - front) mod 1` of the ring's length behind its front.
#[derive(Clone, Copy)]
enum Source {
    Cell {
        cycle: f64,
        stimulus: f64,
    },
    Ring {
        lengths: &'static [f64],
        speed: f64,
        stimulus: f64,
    },
}

/// The pinwheel pair: the centres `separation` (a fraction of the side) apart on the
/// Y axis, and, for a ring, the phase fraction `front` of the front.
#[derive(Clone, Copy)]
struct Pair {
    separation: f64,
    front: f64,
}

/// A counter-rotating pair of pinwheels: every node takes the state `sample(q)` of the
/// phase fraction `q = ((theta_1 - theta_2) / 2 pi) mod 1` of its angles about the two
/// centres. The states of one phase lie on a circular arc through both centres (`q =
/// 1/2` the segment between them); far from the pair `q` is near 0 (1), so the seams
/// of the torus join compatible states.
fn pinwheels<M: IonicModel>(
    model: &M,
    grid: &Grid,
    separation: f64,
    sample: impl Fn(f64, &mut f64, &mut [f64]),
) -> TissueState {
    let half = 0.5 * separation * grid.extent()[0];
    let ns = model.n_states();
    let centres = [[0.0, half], [0.0, -half]];
    let mut state = TissueState::resting(grid, model);
    let (mut v, mut s) = (0.0, vec![0.0; ns]);
    for c in 0..grid.len() {
        let (i, j) = grid.ij(c);
        let [x, y] = grid.coords(i, j);
        let angle = |[cx, cy]: [f64; 2]| (y - cy).atan2(x - cx);
        let phase = (angle(centres[0]) - angle(centres[1])).rem_euclid(std::f64::consts::TAU);
        sample(phase / std::f64::consts::TAU, &mut v, &mut s);
        state.v_mut()[c] = v;
        state.states_mut()[c * ns..(c + 1) * ns].copy_from_slice(&s);
    }
    state
}

/// The initial state of `source` and `pair` on `grid`.
fn start<M: IonicModel + Clone>(
    model: &M,
    grid: &Grid,
    tissue: Tissue,
    source: Source,
    pair: Pair,
) -> TissueState {
    let ns = model.n_states();
    match source {
        Source::Cell { cycle, stimulus } => {
            let (v0, s0) = model.resting_state();
            let trace = CellRun {
                dt: tissue.dt,
                t_end: cycle,
                scheme: Scheme::RushLarsen,
                stretch: HeldStretch::NONE,
            }
            .run_paced(model, v0, &s0, &Pacing::single(0.12 * cycle, 1.0, stimulus))
            .unwrap();
            pinwheels(model, grid, pair.separation, |q, v, s| {
                let k = (q * (trace.len() - 1) as f64).round() as usize;
                *v = trace.v[k];
                s.copy_from_slice(&trace.states[k * ns..(k + 1) * ns]);
            })
        }
        Source::Ring {
            lengths,
            speed,
            stimulus,
        } => {
            let rings = ring(model, tissue, stimulus, speed, lengths);
            assert_eq!(rings.len(), lengths.len(), "the ring's pulse died");
            let ring = &rings[rings.len() - 1];
            pinwheels(model, grid, pair.separation, |q, v, s| {
                let behind = (q - pair.front).rem_euclid(1.0) * ring.length;
                ring.at(ring.front - behind, v, s);
            })
        }
    }
}

struct Spiral {
    /// The period at each probe that saw at least two upstrokes (ms).
    periods: Vec<f64>,
    /// Their mean.
    period: Option<f64>,
    wavelength_x: Option<f64>,
    wavelength_y: Option<f64>,
}

/// Runs `model` on the `l x l` torus from `start` to `t_end` ms; the period at three
/// probes (`(l/4, l/4)`, `(-l/4, l/4)`, `(0, l/2 - 10)`) over the last 60 % of the run,
/// the wavelengths of the final map; pictures `spiral_<label>_start.png` and
/// `spiral_<label>.png` in Cargo's test temporary directory.
fn spiral<M: IonicModel + Clone>(
    label: &str,
    model: M,
    l: f64,
    tissue: Tissue,
    source: Source,
    pair: Pair,
    t_end: f64,
) -> Spiral {
    let Tissue { h, dt, level, .. } = tissue;
    let clock = Instant::now();
    let n = (l / h).round() as usize;
    let grid = Grid::try_new(n, n, h, [-l / 2.0, -l / 2.0]).unwrap();
    let mut stepper = rigid(grid, tissue).stepper_with(model.clone()).unwrap();
    let mut state = start(&model, &grid, tissue, source, pair);
    let half = l / 4.0;
    let probes: Vec<usize> = [[half, half], [-half, half], [0.0, l / 2.0 - 10.0]]
        .iter()
        .map(|&p| nearest_node(&grid, p))
        .collect();
    let mut detectors: Vec<UpstrokeDetector> = probes
        .iter()
        .map(|_| UpstrokeDetector::try_new(level).unwrap())
        .collect();
    let steps_per_sample = (1.0 / dt).round() as usize;
    let measure_from = 0.4 * t_end;
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"));
    let picture = |file: &str, v: &[f64]| {
        let path = dir.join(file);
        heat_map(&path, &Lattice::of_grid(&grid), v, &HeatMapStyle::default()).unwrap();
        path
    };
    picture(&format!("spiral_{label}_start.png"), state.v());
    let mut samples = 0usize;
    while state.t() < t_end - 1e-9 {
        stepper
            .run(&mut state, steps_per_sample, &NoSource)
            .unwrap();
        samples += 1;
        if samples.is_multiple_of(100) {
            let excited = state.v().iter().filter(|&&v| v >= level).count();
            println!(
                "{label}: t = {:.0} ms, {:.1} % of the nodes above the level, {:.0} s",
                state.t(),
                100.0 * excited as f64 / grid.len() as f64,
                clock.elapsed().as_secs_f64()
            );
        }
        if state.t() >= measure_from {
            for (detector, &c) in detectors.iter_mut().zip(&probes) {
                detector.push(state.t(), state.v()[c]).unwrap();
            }
        }
    }
    let path = picture(&format!("spiral_{label}.png"), state.v());
    println!(
        "{label}: the potential at t = {t_end} ms: {}",
        path.display()
    );
    let periods: Vec<f64> = detectors.iter().filter_map(|d| d.period()).collect();
    let wl = wavelengths(&grid, state.v(), level).unwrap();
    println!(
        "{label}: upstrokes at the probes {:.1?} ms",
        detectors.iter().map(|d| d.upstrokes()).collect::<Vec<_>>()
    );
    let s = Spiral {
        period: (!periods.is_empty()).then(|| periods.iter().sum::<f64>() / periods.len() as f64),
        periods,
        wavelength_x: wl.x,
        wavelength_y: wl.y,
    };
    println!(
        "{label}: periods at the probes {:.1?} ms, mean {:.1?} ms; wavelength along X {:.1?} \
         mm, along Y {:.1?} mm; wall time {:.0} s",
        s.periods,
        s.period,
        s.wavelength_x,
        s.wavelength_y,
        clock.elapsed().as_secs_f64()
    );
    s
}

/// One rotating pair: every probe rotates, at one period (within 2 %).
fn assert_one_rotation(s: &Spiral) {
    assert_eq!(s.periods.len(), 3, "no sustained activity at every probe");
    let mean = s.period.unwrap();
    for p in &s.periods {
        assert!((p - mean).abs() < 0.02 * mean, "periods {:?}", s.periods);
    }
}

/// Sustained activity: every probe has at least two upstrokes in the measured part.
fn assert_sustained(s: &Spiral) {
    assert_eq!(s.periods.len(), 3, "no sustained activity at every probe");
}

/// The Fenton–Karma and Bueno-Orovio time step (ms).
const DT: f64 = 0.1;

#[test]
#[ignore = "minutes of CPU: a 400 x 400 spiral over 0.8 s of model time"]
fn fenton_karma_spiral_rotates() {
    let s = spiral(
        "fenton-karma-mbr",
        FentonKarma::MODIFIED_BEELER_REUTER,
        200.0,
        Tissue {
            d: 0.1,
            h: 0.5,
            dt: DT,
            level: 0.5,
        },
        Source::Cell {
            cycle: 500.0,
            stimulus: 0.4,
        },
        Pair {
            separation: 0.25,
            front: 0.12,
        },
        800.0,
    );
    assert!(s.period.is_some(), "no sustained activity");
}

/// Bueno-Orovio on the `l x l` torus for `t_end` ms: `D = 0.1171 mm^2/ms`, `h = 0.5
/// mm`, `dt = 0.1 ms`, level `u = 0.5`; a ring of 300 mm laid out at 0.6 mm/ms, then
/// 200 and 122 mm; the pair half the side apart, its front at the phase fraction
/// `front`.
fn bueno_orovio(label: &str, model: BuenoOrovio, l: f64, front: f64, t_end: f64) -> Spiral {
    spiral(
        label,
        model,
        l,
        Tissue {
            d: 0.1171,
            h: 0.5,
            dt: DT,
            level: 0.5,
        },
        Source::Ring {
            lengths: &[300.0, 200.0, 122.0],
            speed: 0.6,
            stimulus: 0.4,
        },
        Pair {
            separation: 0.5,
            front,
        },
        t_end,
    )
}

/// A stable pair: one period at every probe.
#[test]
#[ignore = "minutes of CPU: a 400 x 400 spiral pair over 2 s of model time"]
fn bueno_orovio_epi_spiral_rotates() {
    assert_one_rotation(&bueno_orovio(
        "bueno-orovio-epi",
        BuenoOrovio::EPI,
        200.0,
        0.5,
        2000.0,
    ));
}

/// Sustained but irregular (a meandering pair and fragments; the probes' periods
/// differ), on 240 mm with the front at `q = 0.7`. On 200 mm (ring of 122 mm with the
/// front at 0.5 or 0.7, ring of 105 mm with 0.5) the pair's tips met and the activity
/// died out by 600–900 ms.
#[test]
#[ignore = "minutes of CPU: a 480 x 480 spiral pair over 1.5 s of model time"]
fn bueno_orovio_tnnp_spiral_persists() {
    assert_sustained(&bueno_orovio(
        "bueno-orovio-tnnp",
        BuenoOrovio::TNNP,
        240.0,
        0.7,
        1500.0,
    ));
}

/// Luo–Rudy 1991 (mV, ms): `D = 0.1 mm^2/ms`, `h = 0.5 mm`, Rush–Larsen at `dt = 0.05`
/// ms, level -40 mV, on a 180 mm torus for 1200 ms; a ring of 200 mm laid out at 0.4
/// mm/ms, then 160 mm; the pair half the side apart, its front at `q = 0.7`. Sustained
/// and fragmenting to the end, but each probe sees only two upstrokes in the measured
/// part (one interval): asserted is only that; no lasting spiral is shown. From the
/// ring of 130 mm (front at 0.5 or 0.7) no front was left by 400 ms, or the sheet was
/// at rest by 700 ms.
#[test]
#[ignore = "tens of minutes of CPU: a 360 x 360 Luo-Rudy spiral pair over 1.2 s"]
fn luo_rudy_1991_spiral_persists() {
    let s = spiral(
        "luo-rudy-1991",
        LuoRudy1991::default(),
        180.0,
        Tissue {
            d: 0.1,
            h: 0.5,
            dt: 0.05,
            level: -40.0,
        },
        Source::Ring {
            lengths: &[200.0, 160.0],
            speed: 0.4,
            stimulus: 50.0,
        },
        Pair {
            separation: 0.5,
            front: 0.7,
        },
        1200.0,
    );
    assert_sustained(&s);
}

/// The shortest ring that carries a pulse, per model: rings of `300 x 0.88^k` mm
/// (`k = 0, 1, ...`), each from the last, three rotations each (as [`ring`]), on the
/// tissues of the spiral tests, except Luo–Rudy 1991 at `dt = 0.04 ms` (at 0.05 its
/// pulse died on the step from 204.5 to 180 mm). Prints the period and speed on each
/// length; asserts only that the pulse survives the first few.
#[test]
#[ignore = "a few minutes of CPU (Luo-Rudy 1991 most of it)"]
fn rings_shorten_to_their_shortest_cycle() {
    let lengths: Vec<f64> = (0..14).map(|k| 300.0 * 0.88f64.powi(k)).collect();
    let bueno_orovio = Tissue {
        d: 0.1171,
        h: 0.5,
        dt: DT,
        level: 0.5,
    };
    let last = |rings: &[Ring]| {
        let r = rings.last().unwrap();
        println!("shortest: {:.1} mm, period {:.1} ms", r.length, r.period);
        assert!(rings.len() >= 4);
    };
    last(&ring(&BuenoOrovio::EPI, bueno_orovio, 0.4, 0.6, &lengths));
    last(&ring(&BuenoOrovio::TNNP, bueno_orovio, 0.4, 0.6, &lengths));
    let luo_rudy = Tissue {
        d: 0.1,
        h: 0.5,
        dt: 0.04,
        level: -40.0,
    };
    last(&ring(
        &LuoRudy1991::default(),
        luo_rudy,
        50.0,
        0.5,
        &lengths,
    ));
}
