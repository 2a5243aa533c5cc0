//! Tip tracking against known truth: synthetic phase fields whose singularities are
//! known in closed form.

use cardiomech::electrics::observables::PhaseSingularities;
use cardiomech::grid::Grid;
use cardiomech::io::{Checkpoint, Metadata};
use cardiomech::measure::tips::fit_circle;
use cardiomech::measure::{TipEventKind, TipTracker};
use std::f64::consts::TAU;

const REF: [f64; 2] = PhaseSingularities::DEFAULT_REFERENCE;

/// `(v, w)` around the reference point with amplitude `tanh(|psi| / 3)` and phase
/// `arg psi`, for a complex field `psi(x, y) = (re, im)`.
fn maps(grid: &Grid, psi: impl Fn(f64, f64) -> (f64, f64)) -> (Vec<f64>, Vec<f64>) {
    let part = |cos: bool| {
        grid.sample(|x, y| {
            let (re, im) = psi(x, y);
            let r = re.hypot(im);
            let a = 0.4 * (r / 3.0).tanh() / r.max(1e-300);
            REF[usize::from(!cos)] + a * if cos { re } else { im }
        })
    };
    (part(true), part(false))
}

/// A rigidly rotating Archimedean spiral: phase `arg(z - c(t)) - Omega t - 2 pi |z - c| /
/// lambda`, its tip `c(t) = C + R (cos Omega t, sin Omega t)` on a circle.
fn rotating_spiral(
    grid: &Grid,
    t: f64,
    centre: [f64; 2],
    radius: f64,
    period: f64,
) -> (Vec<f64>, Vec<f64>) {
    let omega = TAU / period;
    let c = [
        centre[0] + radius * (omega * t).cos(),
        centre[1] + radius * (omega * t).sin(),
    ];
    maps(grid, |x, y| {
        let (dx, dy) = (x - c[0], y - c[1]);
        let rho = dx.hypot(dy);
        let theta = dy.atan2(dx) - omega * t - TAU * rho / 40.0;
        (rho * theta.cos(), rho * theta.sin())
    })
}

#[test]
fn a_rigidly_rotating_spiral_is_tracked_on_its_circle_with_its_period() {
    let grid = Grid::try_new(96, 96, 1.0, [-48.0, -48.0]).unwrap();
    let (centre, radius, period) = ([3.3, -2.7], 7.5, 37.0);
    let detector = PhaseSingularities::try_new(grid, REF).unwrap();
    let mut tracker = TipTracker::try_new(detector, 4.0).unwrap();
    let omega = TAU / period;
    // the spiral is not periodic: its phase jumps across the seams, where other
    // singularities come and go; the tip is the one born at the truth
    let mut worst: f64 = 0.0;
    let mut id = None;
    for k in 0..=200 {
        let t = k as f64;
        let (v, w) = rotating_spiral(&grid, t, centre, radius, period);
        tracker.track(t, &v, &w, None).unwrap();
        let truth = [
            centre[0] + radius * (omega * t).cos(),
            centre[1] + radius * (omega * t).sin(),
        ];
        let near = |r: &&cardiomech::measure::TipRow| {
            r.t == t && (r.position[0] - truth[0]).hypot(r.position[1] - truth[1]) < 1.0
        };
        let rows: Vec<_> = tracker.rows().iter().filter(near).collect();
        assert_eq!(rows.len(), 1, "t = {t}");
        let row = rows[0];
        assert_eq!(*id.get_or_insert(row.id), row.id, "the tip keeps its id");
        assert_eq!(
            row.charge, 1,
            "the phase increases counter-clockwise around it"
        );
        worst = worst.max((row.position[0] - truth[0]).hypot(row.position[1] - truth[1]));
    }
    let id = id.unwrap();
    let birth = |e: &&cardiomech::measure::TipEvent| e.ids.contains(&id);
    let events: Vec<_> = tracker.events().iter().filter(birth).collect();
    assert_eq!(events.len(), 1, "{events:?}");
    assert_eq!(events[0].kind, TipEventKind::Birth);
    // sub-grid location: far better than the plaquette centre (up to 0.71 h away)
    assert!(worst < 0.2, "largest tip error {worst} h");
    let stats = tracker
        .statistics()
        .into_iter()
        .find(|s| s.id == id)
        .unwrap();
    let c = stats.meander_centre.unwrap();
    assert!(
        (c[0] - centre[0]).hypot(c[1] - centre[1]) < grid.h(),
        "{c:?}"
    );
    assert!((stats.meander_radius.unwrap() - radius).abs() < grid.h());
    assert!(
        (stats.period.unwrap() / period - 1.0).abs() < 0.01,
        "{:?}",
        stats.period
    );
    assert!(stats.alive && stats.lifetime == 200.0);
    // 5.4 turns about a fixed centre: the drift is a fraction of R / lifetime
    let [vx, vy] = stats.drift_velocity.unwrap();
    assert!(vx.hypot(vy) < 2.0 * radius / 200.0, "{vx} {vy}");
}

#[test]
fn tips_crossing_the_periodic_seam_keep_their_ids_and_their_drift() {
    let grid = Grid::try_new(64, 48, 1.0, [0.0, 0.0]).unwrap();
    let [lx, ly] = grid.extent();
    let detector = PhaseSingularities::try_new(grid, REF).unwrap();
    let mut tracker = TipTracker::try_new(detector, 3.0).unwrap();
    let speed = 0.7;
    for k in 0..60 {
        let t = k as f64;
        // (sin kx(x - a), sin ky(y - b)): a periodic quadruple of charges +-1 at
        // (a, b) + half periods, drifting along +X across the seam
        let a = 50.35 + speed * t; // never on a node line
        let (v, w) = maps(&grid, |x, y| {
            let re = (TAU * (x - a) / lx).sin();
            let im = (TAU * (y - 12.2) / ly).sin();
            (10.0 * re, 10.0 * im)
        });
        tracker.track(t, &v, &w, None).unwrap();
    }
    let stats = tracker.statistics();
    assert_eq!(stats.len(), 4, "{:?}", tracker.events());
    assert_eq!(stats.iter().map(|s| s.charge).sum::<i32>(), 0);
    for s in &stats {
        let [vx, vy] = s.drift_velocity.unwrap();
        assert!((vx - speed).abs() < 0.01 && vy.abs() < 0.01, "{vx} {vy}");
        assert!(s.alive && s.lifetime == 59.0);
    }
}

/// `psi = |z|^2 - d^2 + eps - 2 i d y`: zeros at `x = +-sqrt(d^2 - eps)`, `y = 0`, of
/// opposite charges, which meet and annihilate when `eps` reaches `d^2`.
fn annihilating_pair(grid: &Grid, eps: f64, d: f64) -> (Vec<f64>, Vec<f64>) {
    maps(grid, |x, y| (x * x + y * y - d * d + eps, -2.0 * d * y))
}

#[test]
fn two_tips_driven_together_annihilate_as_one_collision() {
    let grid = Grid::try_new(80, 80, 1.0, [-40.3, -40.6]).unwrap();
    let detector = PhaseSingularities::try_new(grid, REF).unwrap();
    let mut tracker = TipTracker::try_new(detector, 4.0).unwrap();
    let d = 12.0_f64;
    let t_meet = 100.0;
    for k in 0..=130 {
        let t = k as f64;
        let (v, w) = annihilating_pair(&grid, d * d * t / t_meet, d);
        tracker.track(t, &v, &w, None).unwrap();
        let n = tracker.counts().last().unwrap()[1];
        let expected = if t < t_meet - 1.0 {
            2.0
        } else if t > t_meet + 1.0 {
            0.0
        } else {
            n
        };
        assert_eq!(n, expected, "t = {t}");
        if t < t_meet - 1.0 {
            // the tips are at x = +-d sqrt(1 - t / t_meet)
            let x = d * (1.0 - t / t_meet).sqrt();
            for row in tracker.rows().iter().filter(|r| r.t == t) {
                let truth = -x * f64::from(row.charge);
                assert!(
                    (row.position[0] - truth).abs() < 0.3 && row.position[1].abs() < 0.3,
                    "t = {t}: {:?} vs {truth}",
                    row.position
                );
            }
        }
    }
    let events = tracker.events();
    let births: Vec<_> = events
        .iter()
        .filter(|e| e.kind == TipEventKind::Birth)
        .collect();
    let collisions: Vec<_> = events
        .iter()
        .filter(|e| e.kind == TipEventKind::Collision)
        .collect();
    assert_eq!(births.len(), 2);
    assert!(births.iter().all(|e| e.t == 0.0));
    assert_eq!(collisions.len(), 1, "{events:?}");
    assert!(
        events.iter().all(|e| e.kind != TipEventKind::Death),
        "{events:?}"
    );
    assert_eq!(collisions[0].ids, vec![0, 1]);
    assert!((collisions[0].t - t_meet).abs() <= 1.0);
    // their charges are opposite
    let stats = tracker.statistics();
    assert_eq!(stats[0].charge, -stats[1].charge);
    assert!(stats.iter().all(|s| !s.alive));
}

#[test]
fn a_tip_too_far_to_link_dies_and_a_new_one_is_born() {
    let grid = Grid::try_new(64, 64, 1.0, [-32.0, -32.0]).unwrap();
    let detector = PhaseSingularities::try_new(grid, REF).unwrap();
    let mut tracker = TipTracker::try_new(detector, 2.0).unwrap();
    // a pair that jumps by 10 between two samples
    for (t, shift) in [(0.0, 0.0), (1.0, 10.0)] {
        let (v, w) = maps(&grid, |x, y| {
            let (ax, ay) = (x - (-8.2 + shift), y - 0.4);
            let (bx, by) = (x - (8.7 + shift), y - 0.4);
            (ax * bx + ay * by, ay * bx - ax * by)
        });
        tracker.track(t, &v, &w, None).unwrap();
    }
    let kinds: Vec<_> = tracker.events().iter().map(|e| (e.t, e.kind)).collect();
    // the old pair is 17 apart: not a collision, two deaths
    let deaths = kinds.iter().filter(|k| k.1 == TipEventKind::Death).count();
    let births = kinds
        .iter()
        .filter(|k| k.1 == TipEventKind::Birth && k.0 == 1.0)
        .count();
    assert_eq!((deaths, births), (2, 2), "{kinds:?}");
    assert!(tracker
        .track(1.0, &grid.zeros(), &grid.zeros(), None)
        .is_err());
}

#[test]
fn the_tracker_resumes_from_a_checkpoint_bit_for_bit() {
    let grid = Grid::try_new(64, 64, 1.0, [-32.0, -32.0]).unwrap();
    let new = || TipTracker::try_new(PhaseSingularities::try_new(grid, REF).unwrap(), 4.0).unwrap();
    let frame = |k: usize| annihilating_pair(&grid, 100.0 * k as f64 / 40.0, 10.0);
    let mut whole = new();
    for k in 0..50 {
        let (v, w) = frame(k);
        whole.track(k as f64, &v, &w, None).unwrap();
    }
    let mut first = new();
    for k in 0..25 {
        let (v, w) = frame(k);
        first.track(k as f64, &v, &w, None).unwrap();
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tips.chk");
    first
        .save(Checkpoint::new(Metadata::new("test", grid, 0.0, 0)))
        .write(&path)
        .unwrap();
    let mut resumed = new();
    resumed
        .restore(&Checkpoint::read(&path).unwrap(), &path)
        .unwrap();
    for k in 25..50 {
        let (v, w) = frame(k);
        resumed.track(k as f64, &v, &w, None).unwrap();
    }
    assert_eq!(resumed.rows(), whole.rows());
    assert_eq!(resumed.events(), whole.events());
    assert_eq!(resumed.counts(), whole.counts());
    assert_eq!(resumed.statistics(), whole.statistics());
    // a damaged array is refused with the file's name
    let broken =
        Checkpoint::new(Metadata::new("test", grid, 0.0, 0)).with_array("tips_rows", vec![1.0; 7]);
    let err = new().restore(&broken, &path).unwrap_err().to_string();
    assert!(err.contains("tips"), "{err}");
}

/// A checkpoint may hold ids up to 2^53: the statistics are sized by the rows, so a
/// large id is not an allocation of that size (it was: an abort).
#[test]
fn restored_tips_with_a_huge_id_give_their_statistics() {
    let grid = Grid::try_new(64, 64, 1.0, [-32.0, -32.0]).unwrap();
    let id = 2f64.powi(52);
    let chk = Checkpoint::new(Metadata::new("test", grid, 0.0, 0))
        .with_array("tips_next_id", vec![id + 1.0])
        .with_array("tips_rows", vec![0.0, id, 1.0, 0.5, 0.5, 0.5, 0.5, 0.0])
        .with_array("tips_events", vec![0.0, 0.0, id, -1.0])
        .with_array("tips_live", vec![])
        .with_array("tips_counts", vec![0.0, 1.0]);
    let mut tracker =
        TipTracker::try_new(PhaseSingularities::try_new(grid, REF).unwrap(), 4.0).unwrap();
    tracker
        .restore(&chk, std::path::Path::new("tips.chk"))
        .unwrap();
    let stats = tracker.statistics();
    assert_eq!(stats.len(), 1);
    assert_eq!(stats[0].id, id as u64);
}

#[test]
fn kasa_fit_recovers_a_circle_from_an_arc() {
    let pts: Vec<[f64; 2]> = (0..20)
        .map(|k| {
            let a = 0.1 * k as f64;
            [5.0 + 3.0 * a.cos(), -2.0 + 3.0 * a.sin()]
        })
        .collect();
    let (c, r) = fit_circle(&pts).unwrap();
    assert!((c[0] - 5.0).abs() < 1e-9 && (c[1] + 2.0).abs() < 1e-9 && (r - 3.0).abs() < 1e-9);
    assert!(fit_circle(&pts[..2]).is_none());
}

/// The time-delay pair `(v(t), v(t - tau))` of a spiral rotating rigidly about a fixed
/// centre with `Omega tau = pi / 2`: `v(t - tau)` is `v` a quarter turn later in phase,
/// so the pair is `(cos phi, -sin phi)` around the reference, and its one singularity
/// is the centre, of charge -1 (the phase turns the other way).
#[test]
fn the_delayed_potential_of_a_rotating_spiral_has_its_tip_at_the_centre() {
    let grid = Grid::try_new(96, 96, 1.0, [-48.0, -48.0]).unwrap();
    let (centre, period) = ([3.3, -2.7], 36.0);
    let reference = [REF[0], REF[0]];
    let detector = PhaseSingularities::try_new(grid, reference).unwrap();
    let mut tracker = TipTracker::try_new(detector, 4.0).unwrap();
    let tau = period / 4.0;
    let v = |t: f64| rotating_spiral(&grid, t, centre, 0.0, period).0;
    for k in 0..40 {
        let t = tau + k as f64;
        tracker.track(t, &v(t), &v(t - tau), None).unwrap();
        let near: Vec<_> = tracker
            .rows()
            .iter()
            .filter(|r| {
                r.t == t && (r.position[0] - centre[0]).hypot(r.position[1] - centre[1]) < 1.0
            })
            .collect();
        assert_eq!(near.len(), 1, "t = {t}");
        let tip = near[0];
        assert_eq!(tip.charge, -1);
        let error = (tip.position[0] - centre[0]).hypot(tip.position[1] - centre[1]);
        assert!(error < 0.2, "t = {t}: {error} h from the centre");
    }
}
