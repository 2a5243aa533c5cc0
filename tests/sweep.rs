//! The (beta, Gs) sweep: range and shard parsing, the shard partition, resume after an
//! interruption (a point limit in the library and a real SIGKILL of the binary), stale
//! and corrupt records, shard merging and independence of the number of jobs.
//!
//! Every check compares sweeps with each other: a resumed, merged or differently
//! parallelised sweep must give the same `sweep.csv` (and the same summaries, bit for
//! bit) as one uninterrupted sweep. The grid is 40 x 40 (h = 2) with a short pre-run
//! and coupled runs of 40 time units, so a point costs a fraction of a second.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};

use cardiomech::study::Config;
use cardiomech::sweep::{
    self, store, ParamRange, PointState, RecomputeReason, Shard, Sweep, SweepEvent, SweepOptions,
    SweepPlan, MAX_RANGE_LEN,
};
use cardiomech::Error;

// ---------------------------------------------------------------- ranges and shards

#[test]
fn ranges_hold_clean_inclusive_values() {
    let beta: ParamRange = "0.05:0.45:0.05".parse().unwrap();
    assert_eq!(beta.len(), 9);
    let expected = [0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45];
    assert_eq!(beta.values(), expected);
    let gs: ParamRange = "0:0.5:0.05".parse().unwrap();
    assert_eq!(gs.len(), 11);
    let printed: Vec<String> = gs.values().iter().map(|v| v.to_string()).collect();
    assert_eq!(
        printed,
        ["0", "0.05", "0.1", "0.15", "0.2", "0.25", "0.3", "0.35", "0.4", "0.45", "0.5"]
    );
    // 0.1 * 3 is 0.30000000000000004 in floating point; the range holds 0.3
    assert_eq!("0:0.3:0.1".parse::<ParamRange>().unwrap().value(3), 0.3);
    assert_eq!(gs.to_string(), "0:0.5:0.05");
    assert_eq!(
        "1:3:1".parse::<ParamRange>().unwrap().values(),
        [1.0, 2.0, 3.0]
    );
    let single: ParamRange = "0.3".parse().unwrap();
    assert_eq!((single.len(), single.values()), (1, vec![0.3]));
    assert_eq!(single.to_string(), "0.3");
    assert_eq!("0.2:0.2:0.1".parse::<ParamRange>().unwrap().values(), [0.2]);
    // the text is the serialised form
    let json = serde_json::to_string(&beta).unwrap();
    assert_eq!(json, "\"0.05:0.45:0.05\"");
    assert_eq!(serde_json::from_str::<ParamRange>(&json).unwrap(), beta);
}

#[test]
fn bad_ranges_are_typed_errors() {
    for text in [
        "0.1:0.05:0.01", // stop < start
        "0:1:0",         // step 0
        "0:1:-0.1",      // negative step
        "0:0.5:0.3",     // not a whole number of steps
        "0:1:1e-5",      // 100001 values
        "nan",
        "0:inf:1",
        "0:1",
        "0:1:0.1:2",
        "a:b:c",
        "",
        // values that round to the same 12 decimals (one file name for several points)
        "1e-13:1e-12:1e-13",
        "0:5e-12:5e-13",
        "1:1.000000000001:1e-13",
        "1e-13", // a nonzero value that rounds to 0
        "-4e-14",
    ] {
        match text.parse::<ParamRange>() {
            Err(e @ Error::InvalidSpec { what: "range", .. }) => {
                // extreme numbers print short, never as a dozen zeros
                assert!(!e.to_string().contains("0.00000"), "`{text}`: {e}");
            }
            other => panic!("`{text}`: expected a range error, got {other:?}"),
        }
    }
    let last_allowed = format!("1:{}:1", MAX_RANGE_LEN);
    assert_eq!(
        last_allowed.parse::<ParamRange>().unwrap().len(),
        MAX_RANGE_LEN
    );
    assert!(format!("0:{}:1", MAX_RANGE_LEN)
        .parse::<ParamRange>()
        .is_err());
    assert!(ParamRange::single(f64::INFINITY).is_err());
    // the smallest steps a range keeps apart, and every point name distinct
    for text in ["0:1e-11:1e-12", "0.1:0.100000000005:1e-12", "1e-12"] {
        let range = text.parse::<ParamRange>().unwrap();
        let names: std::collections::BTreeSet<String> =
            range.values().iter().map(|v| v.to_string()).collect();
        assert_eq!(names.len(), range.len(), "{text}");
    }
}

#[test]
fn shards_parse_and_partition_the_points() {
    assert_eq!(
        "2/3".parse::<Shard>().unwrap(),
        Shard::try_new(2, 3).unwrap()
    );
    assert_eq!(Shard::try_new(2, 3).unwrap().to_string(), "2/3");
    for bad in ["0/3", "4/3", "1/0", "3", "a/b", "1/2/3", "-1/2", ""] {
        assert!(
            matches!(
                bad.parse::<Shard>(),
                Err(Error::InvalidSpec { what: "shard", .. })
            ),
            "{bad}"
        );
    }
    let plan = SweepPlan::new(
        Config::default(),
        "0.05:0.45:0.05".parse().unwrap(),
        "0:0.5:0.05".parse().unwrap(),
    );
    let all = plan.points();
    assert_eq!(all.len(), 99);
    assert!(all.windows(2).all(|w| (w[0].x, w[0].y) < (w[1].x, w[1].y)));
    for n in 1..=8 {
        let mut owner = vec![0; all.len()];
        let mut sizes = Vec::new();
        for k in 1..=n {
            let part = plan.shard_points(Shard::try_new(k, n).unwrap());
            sizes.push(part.len());
            for p in part {
                let index = all.iter().position(|q| *q == p).unwrap();
                owner[index] += 1;
            }
        }
        assert!(owner.iter().all(|&c| c == 1), "N = {n}: {owner:?}");
        let (lo, hi) = (sizes.iter().min().unwrap(), sizes.iter().max().unwrap());
        assert!(hi - lo <= 1, "N = {n}: balanced shards, {sizes:?}");
    }
}

// ---------------------------------------------------------------- sweeps

/// The shared small tissue with this file's coupling settings.
fn small_config() -> Config {
    let mut config = common::small_config();
    config.coupling.t_end = 40.0;
    config
}

const BETA: &str = "0.1:0.3:0.1";
const GS: &str = "0:0.4:0.2";

fn small_plan() -> SweepPlan {
    SweepPlan::new(small_config(), BETA.parse().unwrap(), GS.parse().unwrap())
}

/// A fresh directory for one test of this suite.
fn fresh_dir(name: &str) -> PathBuf {
    common::fresh_dir("sweep-tests", name)
}

/// The shared initial condition and the uninterrupted reference sweep (jobs 2).
struct Reference {
    init: PathBuf,
    dir: PathBuf,
    csv: String,
}

fn reference() -> &'static Reference {
    static REFERENCE: OnceLock<Reference> = OnceLock::new();
    REFERENCE.get_or_init(|| {
        let root = fresh_dir("reference");
        let (init, dir) = (root.join("init"), root.join("sweep"));
        let report = run(&dir, &init, options(2, 2, None), &|_| {});
        assert_eq!((report.computed, report.reused), (9, 0));
        assert!(report.failed.is_empty(), "{:?}", report.failed);
        let csv = read_csv(&dir);
        Reference { init, dir, csv }
    })
}

fn options(jobs: usize, threads: usize, max_points: Option<usize>) -> SweepOptions {
    SweepOptions {
        shard: Shard::ALL,
        jobs,
        threads,
        pictures: false,
        max_points,
    }
}

fn run(
    dir: &Path,
    init: &Path,
    options: SweepOptions,
    events: &(dyn Fn(SweepEvent<'_>) + Sync),
) -> sweep::SweepReport {
    Sweep::new(small_plan(), dir)
        .run(init, &options, events)
        .unwrap()
}

fn read_csv(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("sweep.csv")).unwrap()
}

/// The summaries of a directory as JSON without the wall times.
fn physics(dir: &Path) -> Vec<serde_json::Value> {
    Sweep::new(small_plan(), dir)
        .finished()
        .unwrap()
        .into_iter()
        .map(|(_, record)| {
            let mut value = serde_json::to_value(&record.summary).unwrap();
            let map = value.as_object_mut().unwrap();
            map.remove("timings").unwrap();
            map.remove("seconds").unwrap();
            value
        })
        .collect()
}

#[test]
fn the_reference_sweep_writes_its_files() {
    let r = reference();
    let lines: Vec<&str> = r.csv.lines().collect();
    assert_eq!(
        lines[0],
        "beta,gs,classification,trend,mean_period,cycles,period_std,vanish_time,max_abs_j_minus_1,tips_final,tip_lifetime_min"
    );
    let keys: Vec<String> = lines[1..]
        .iter()
        .map(|l| l.split(',').take(2).collect::<Vec<_>>().join(","))
        .collect();
    assert_eq!(
        keys,
        [
            "0.1,0", "0.1,0.2", "0.1,0.4", "0.2,0", "0.2,0.2", "0.2,0.4", "0.3,0", "0.3,0.2",
            "0.3,0.4"
        ]
    );
    for name in [
        "sweep.json",
        "indicator_trend.png",
        "indicator_mean_period.png",
        "indicator_cycles.png",
        "indicator_period_std.png",
        "classification.png",
        "points/beta0.2_gs0.4.json",
        "cases/beta0.2_gs0.4/cmax.csv",
    ] {
        assert!(r.dir.join(name).is_file(), "{name}");
    }
    // a record holds the point's configuration and the crate version
    let record: store::PointRecord =
        serde_json::from_slice(&std::fs::read(r.dir.join("points/beta0.3_gs0.2.json")).unwrap())
            .unwrap();
    assert_eq!(record.version, env!("CARGO_PKG_VERSION"));
    let config: Config = toml::from_str(&record.config).unwrap();
    assert_eq!((config.beta(), config.gs()), (0.3, 0.2));
    // ... with the kernel resolved for the CPU that computed it
    assert_eq!(config.tissue, small_config().resolved().tissue);
    assert_eq!(config.prerun, small_config().resolved().prerun);
    assert_ne!(config.tissue.kernel, cardiomech::ionic::Kernel::Auto);
    // the contraction grows the area change with beta (a physical sanity check)
    let j_of = |beta: f64| {
        let row = lines[1..]
            .iter()
            .find(|l| l.starts_with(&format!("{beta},0,")))
            .unwrap();
        let column = lines[0].split(',').position(|c| c == "max_abs_j_minus_1");
        row.split(',')
            .nth(column.unwrap())
            .unwrap()
            .parse::<f64>()
            .unwrap()
    };
    // the tips columns: a stable pair at the end of every run of this small map
    let tips_final = lines[0].split(',').position(|c| c == "tips_final").unwrap();
    for row in &lines[1..] {
        let tips: usize = row.split(',').nth(tips_final).unwrap().parse().unwrap();
        assert!(
            tips.is_multiple_of(2),
            "charges of +-1 summing to 0 on the torus: {row}"
        );
    }
    assert!(0.0 < j_of(0.1) && j_of(0.1) < j_of(0.2) && j_of(0.2) < j_of(0.3));
    // 40 samples hold at most two turns of the spiral (period about 34 in this grid's
    // units) and are shorter than the vanishing window: no point is classified from
    // that little, each is vanishing or insufficient data, and the table says so
    for row in &lines[1..] {
        let class = row.split(',').nth(2).unwrap();
        assert!(["insufficient-data", "vanishing"].contains(&class), "{row}");
    }
    let finished = Sweep::open(&r.dir).unwrap().finished().unwrap();
    let results: Vec<_> = finished.iter().map(|(p, rec)| (*p, &rec.summary)).collect();
    let table = sweep::report::classification_table(&small_plan(), &results);
    assert!(table.contains("? insufficient data"), "{table}");
    // a rerun reuses everything and computes nothing
    let report = run(&r.dir, &r.init, options(2, 2, None), &|_| {});
    assert_eq!((report.computed, report.reused), (0, 9));
    assert_eq!(read_csv(&r.dir), r.csv);
}

/// A sweep asked to stop (`run_stoppable`, what the Python bindings do on Ctrl-C) stops
/// its points under way after their interval: none of them is recorded or reported as
/// failed, they count as remaining, and the rerun computes them to the same csv.
#[test]
fn a_stopped_sweep_leaves_its_points_under_way_for_the_rerun() {
    use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
    let r = reference();
    let dir = fresh_dir("stopped");
    let (intervals, stopped) = (AtomicU64::new(0), AtomicBool::new(false));
    let per_point = small_config().coupling.t_end as u64; // one interval per time unit
                                                          // stop in the middle of the second pair of points
    let events = |e: SweepEvent<'_>| {
        if let SweepEvent::Progress { intervals: n } = e {
            if intervals.fetch_add(n, Ordering::SeqCst) + n >= 2 * per_point + per_point / 2 {
                stopped.store(true, Ordering::SeqCst);
            }
        }
    };
    let first = Sweep::new(small_plan(), &dir)
        .run_stoppable(&r.init, &options(2, 2, None), &events, &|| {
            stopped.load(Ordering::SeqCst)
        })
        .unwrap();
    assert!(first.failed.is_empty(), "{:?}", first.failed);
    assert!(
        (1..9).contains(&first.computed) && first.computed + first.remaining == 9,
        "{} computed, {} remaining",
        first.computed,
        first.remaining
    );
    let records = std::fs::read_dir(dir.join(store::POINTS_DIR))
        .unwrap()
        .count();
    assert_eq!(
        records, first.computed,
        "only finished points have a record"
    );
    assert!(
        intervals.load(Ordering::SeqCst) < 9 * per_point,
        "the points under way stopped early"
    );
    let second = run(&dir, &r.init, options(2, 2, None), &|_| {});
    assert_eq!(
        (second.computed, second.reused),
        (first.remaining, first.computed)
    );
    assert_eq!(read_csv(&dir), r.csv);
}

#[test]
fn a_sweep_stopped_by_the_point_limit_resumes_to_the_same_csv() {
    let r = reference();
    let dir = fresh_dir("limit");
    let first = run(&dir, &r.init, options(2, 2, Some(4)), &|_| {});
    assert_eq!((first.computed, first.remaining), (4, 5));
    // the partial csv has the four finished rows
    assert_eq!(read_csv(&dir).lines().count(), 1 + 4);
    let planned = Mutex::new(None);
    let second = run(&dir, &r.init, options(2, 2, None), &|e| {
        if let SweepEvent::Planned {
            to_compute,
            finished,
            ..
        } = e
        {
            *planned.lock().unwrap() = Some((to_compute, finished));
        }
    });
    assert_eq!((second.computed, second.reused), (5, 4));
    assert_eq!(planned.into_inner().unwrap(), Some((5, 4)));
    assert_eq!(read_csv(&dir), r.csv);
}

#[test]
fn a_sigkilled_sweep_leaves_no_corrupt_file_and_resumes_to_the_same_csv() {
    let r = reference();
    let dir = fresh_dir("sigkill");
    let config_file = dir.join("small.toml");
    std::fs::write(&config_file, small_config().to_toml()).unwrap();
    let out = dir.join("sweep");
    let command = || {
        let mut c = Command::new(env!("CARGO_BIN_EXE_cardiomech"));
        c.arg("sweep")
            .args(["--beta", BETA, "--gs", GS, "--jobs", "1"])
            .arg("--config")
            .arg(&config_file)
            .arg("--out")
            .arg(&out)
            .arg("--init")
            .arg(&r.init);
        c
    };
    let points = out.join("points");
    let count = || {
        std::fs::read_dir(&points).map_or(0, |d| {
            d.filter(|e| {
                let name = e.as_ref().unwrap().file_name();
                name.to_string_lossy().ends_with(".json")
            })
            .count()
        })
    };
    let mut child = command().spawn().unwrap();
    let deadline = Instant::now() + Duration::from_secs(60);
    while count() < 2 && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let done = count();
    assert!(
        (2..9).contains(&done),
        "killed with {done} of 9 points done"
    );
    // every record left behind is complete and usable
    let sweep = Sweep::new(small_plan(), &out);
    let states = sweep.states(&small_plan().points()).unwrap();
    let finished = states
        .iter()
        .filter(|(_, s)| matches!(s, PointState::Finished(_)))
        .count();
    assert_eq!(finished, done);
    assert!(states
        .iter()
        .all(|(_, s)| matches!(s, PointState::Finished(_) | PointState::Missing)));
    let status = command().output().unwrap();
    assert!(status.status.success(), "{status:?}");
    let stdout = String::from_utf8_lossy(&status.stdout);
    assert!(
        stdout.contains(&format!("{} computed, {done} reused", 9 - done)),
        "{stdout}"
    );
    assert_eq!(read_csv(&out), r.csv);
}

#[test]
fn stale_and_corrupt_records_are_recomputed() {
    let r = reference();
    let dir = fresh_dir("stale");
    copy_points(&r.dir, &dir);
    let plan = small_plan();
    let points = plan.points();
    let (stale, corrupt) = (points[1], points[5]);
    // a record computed with another configuration
    let stale_path = store::point_path(&dir, &plan, &stale);
    let mut record: store::PointRecord =
        serde_json::from_slice(&std::fs::read(&stale_path).unwrap()).unwrap();
    let mut other = plan.point_config(&stale).unwrap();
    other.analysis.thresholds.prominence = 0.3;
    record.config = other.to_toml();
    std::fs::write(&stale_path, serde_json::to_vec(&record).unwrap()).unwrap();
    // a truncated record
    let corrupt_path = store::point_path(&dir, &plan, &corrupt);
    let bytes = std::fs::read(&corrupt_path).unwrap();
    std::fs::write(&corrupt_path, &bytes[..bytes.len() / 2]).unwrap();
    let reasons = Mutex::new(Vec::new());
    let report = run(&dir, &r.init, options(2, 2, None), &|e| {
        if let SweepEvent::Recompute { point, reason } = e {
            reasons.lock().unwrap().push((point, reason));
        }
    });
    assert_eq!((report.computed, report.reused), (2, 7));
    let reasons = reasons.into_inner().unwrap();
    assert_eq!(reasons.len(), 2);
    assert_eq!(reasons[0], (stale, RecomputeReason::Stale));
    assert_eq!(reasons[1].0, corrupt);
    assert!(matches!(reasons[1].1, RecomputeReason::Corrupt(_)));
    assert_eq!(read_csv(&dir), r.csv);
    assert!(matches!(
        store::point_state(&dir, &plan, &stale).unwrap(),
        PointState::Finished(_)
    ));
}

/// Copies the plan and records of a sweep directory.
fn copy_points(from: &Path, to: &Path) {
    std::fs::create_dir_all(to.join("points")).unwrap();
    std::fs::copy(from.join("sweep.json"), to.join("sweep.json")).unwrap();
    for entry in std::fs::read_dir(from.join("points")).unwrap() {
        let path = entry.unwrap().path();
        std::fs::copy(&path, to.join("points").join(path.file_name().unwrap())).unwrap();
    }
}

#[test]
fn two_shards_merged_give_the_full_sweep() {
    let r = reference();
    let root = fresh_dir("shards");
    let shard_dir = |k: usize| root.join(format!("shard{k}"));
    for k in 1..=2 {
        let report = run(
            &shard_dir(k),
            &r.init,
            SweepOptions {
                shard: Shard::try_new(k, 2).unwrap(),
                ..options(2, 2, None)
            },
            &|_| {},
        );
        assert_eq!(report.computed, [5, 4][k - 1]);
        assert_eq!(read_csv(&shard_dir(k)).lines().count(), 1 + report.computed);
    }
    // one shard alone: the other's points are reported missing
    let partial = sweep::merge(&[shard_dir(1)], &root.join("partial")).unwrap();
    assert_eq!(partial.found, 5);
    let missing: Vec<_> = partial.missing.iter().map(|(p, _)| *p).collect();
    assert_eq!(
        missing,
        small_plan().shard_points(Shard::try_new(2, 2).unwrap())
    );
    // both: the full sweep
    let merged = root.join("merged");
    let report = sweep::merge(&[shard_dir(1), shard_dir(2)], &merged).unwrap();
    assert_eq!((report.found, report.missing.len()), (9, 0));
    assert_eq!(read_csv(&merged), r.csv);
    assert_eq!(physics(&merged), physics(&r.dir));
    // sweeps of different plans are not merged
    let other = root.join("other");
    std::fs::create_dir_all(&other).unwrap();
    let mut plan = small_plan();
    plan.config.coupling.t_end = 20.0;
    store::write_plan(&other, &plan).unwrap();
    assert!(matches!(
        sweep::merge(&[shard_dir(1), other.clone()], &root.join("bad")),
        Err(Error::Config(_))
    ));
    assert!(sweep::merge(&[root.join("no-such-sweep")], &root.join("bad")).is_err());
    // nor merged into a directory that holds another plan's sweep: it is left untouched
    let before = std::fs::read(other.join("sweep.json")).unwrap();
    match sweep::merge(&[shard_dir(1), shard_dir(2)], &other) {
        Err(Error::Config(m)) => assert!(m.contains("holds another sweep"), "{m}"),
        r => panic!("expected a refusal, got {r:?}"),
    }
    assert_eq!(std::fs::read(other.join("sweep.json")).unwrap(), before);
    assert!(!other.join("points").exists());
    // merging again into the merged directory (the same plan) is fine
    assert_eq!(
        sweep::merge(&[shard_dir(1), shard_dir(2)], &merged)
            .unwrap()
            .found,
        9
    );
}

#[test]
fn results_are_bitwise_independent_of_the_number_of_jobs() {
    let r = reference();
    let dir = fresh_dir("jobs1");
    // one job with two threads per point against the reference's two jobs of one thread
    let report = run(&dir, &r.init, options(1, 2, None), &|_| {});
    assert_eq!(report.computed, 9);
    assert_eq!(physics(&dir), physics(&r.dir));
    assert_eq!(read_csv(&dir), r.csv);
}

#[test]
fn invalid_options_are_errors() {
    let r = reference();
    let sweep = Sweep::new(small_plan(), fresh_dir("invalid"));
    for (jobs, threads) in [(0, 1), (1, 0)] {
        let result = sweep.run(&r.init, &options(jobs, threads, None), &|_| {});
        assert!(matches!(result, Err(Error::InvalidParameter { .. })));
    }
}

// ------------------------------------------------------- sweeps over other keys

/// `ionic.eps` (a key of the pre-run: each value has its own initial condition) by
/// `sac.gs`, on the small tissue.
fn key_plan() -> SweepPlan {
    let axes = vec![
        "ionic.eps=0.002:0.004:0.002".parse().unwrap(),
        "sac.gs=0:0.2:0.2".parse().unwrap(),
    ];
    SweepPlan::over(small_config(), axes).unwrap()
}

/// The physics of a summary (its JSON without the wall times).
fn physics_of(summary: &cardiomech::study::RunSummary) -> serde_json::Value {
    let mut value = serde_json::to_value(summary).unwrap();
    let map = value.as_object_mut().unwrap();
    map.remove("timings").unwrap();
    map.remove("seconds").unwrap();
    value
}

#[test]
fn a_sweep_over_other_keys_names_them_and_runs_each_point_from_its_own_pre_run() {
    let root = fresh_dir("over");
    let (init, dir) = (root.join("init"), root.join("sweep"));
    let plan = key_plan();
    let report = Sweep::new(plan.clone(), &dir)
        .run(&init, &options(2, 2, None), &|_| {})
        .unwrap();
    assert_eq!((report.computed, report.failed.len()), (4, 0));
    let csv = read_csv(&dir);
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        format!("ionic.eps,sac.gs,{}", sweep::report::CSV_COLUMNS)
    );
    let firsts: Vec<String> = lines
        .map(|l| l.split(',').take(2).collect::<Vec<_>>().join(","))
        .collect();
    assert_eq!(firsts, ["0.002,0", "0.002,0.2", "0.004,0", "0.004,0.2"]);
    assert!(dir.join("points/ionic.eps0.004_sac.gs0.2.json").exists());
    // two pre-runs, one per value of eps, in the cache
    assert!(init.join("state.chk").exists());
    assert_eq!(
        std::fs::read_dir(init.join("by-config")).unwrap().count(),
        1
    );
    // every point is the run of its own configuration from its own initial condition
    let finished = Sweep::new(plan.clone(), &dir).finished().unwrap();
    for (point, record) in &finished {
        let config = plan.point_config(point).unwrap();
        let eps: sweep::SweepKey = "ionic.eps".parse().unwrap();
        assert_eq!(eps.get(&config).unwrap(), point.x);
        assert_eq!(config.gs(), point.y.unwrap());
        let state = cardiomech::study::load_or_run_init(&config, &root.join("own")).unwrap();
        let simulation = cardiomech::study::simulate(
            &config,
            state,
            cardiomech::study::SimulateOptions::default(),
            &mut |_, _| {},
        )
        .unwrap();
        assert_eq!(
            physics_of(&record.summary),
            physics_of(simulation.summary())
        );
    }
    // the plan file reads back, and a rerun reuses every point
    assert_eq!(store::read_plan(&dir).unwrap(), plan);
    let again = Sweep::open(&dir)
        .unwrap()
        .run(&init, &options(2, 2, None), &|_| {})
        .unwrap();
    assert_eq!((again.computed, again.reused), (0, 4));
    assert_eq!(read_csv(&dir), csv);
}

#[test]
fn the_paper_sweep_keeps_its_header_names_and_plan_file() {
    let plan = small_plan();
    assert!(sweep::report::csv(&plan, &[]).starts_with("beta,gs,classification,"));
    let point = plan.points()[4];
    assert_eq!(plan.point_name(&point), "beta0.2_gs0.2");
    // --over beta=... --over gs=... is the same plan
    let over = SweepPlan::over(
        small_config(),
        vec![
            format!("beta={BETA}").parse().unwrap(),
            format!("gs={GS}").parse().unwrap(),
        ],
    )
    .unwrap();
    assert_eq!(over, plan);
    let dir = fresh_dir("paper-plan");
    store::write_plan(&dir, &plan).unwrap();
    let text = std::fs::read_to_string(dir.join("sweep.json")).unwrap();
    assert!(text.contains("\"beta\": \"0.1:0.3:0.1\""), "{text}");
    assert!(!text.contains("axes"), "{text}");
}

#[test]
fn bad_sweep_keys_are_refused_naming_them() {
    let over = |axes: &[&str]| {
        SweepPlan::over(
            small_config(),
            axes.iter().map(|a| a.parse().unwrap()).collect(),
        )
        .unwrap_err()
        .to_string()
    };
    for (axes, expected) in [
        (&["ionic.foo=1:2:1"][..], "`ionic.foo` is not a key"),
        (&["ionic.model=1:2:1"], "`ionic.model` is a string"),
        (
            &["coupling.mechanics_interval=10:15:2.5"],
            "whole numbers, not 12.5",
        ),
        (&["ionic.eps=-1:1:1"], "`ionic.eps` = -1"),
        (&["sac.gs=0:1:1", "sac.gs=0:1:1"], "swept twice"),
        (
            &["sac.gs=0:1:1", "ionic.k=1:2:1", "ionic.eps=1:2:1"],
            "one or two keys",
        ),
        (&[], "one or two keys"),
    ] {
        let message = over(axes);
        assert!(message.contains(expected), "{axes:?}: {message}");
        assert_eq!(message.lines().count(), 1, "{message}");
    }
    for (text, expected) in [
        ("ionic.eps", "KEY=start"),
        ("=1:2:1", "configuration key"),
        ("a..b=1", "configuration key"),
    ] {
        let message = text.parse::<sweep::SweepAxis>().unwrap_err().to_string();
        assert!(message.contains(expected), "{text}: {message}");
    }
}

#[test]
fn the_cli_sweeps_one_key_and_refuses_over_with_beta() {
    let root = fresh_dir("cli-over");
    let config = root.join("small.toml");
    std::fs::write(&config, small_config().to_toml()).unwrap();
    let sweep = |extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_cardiomech"))
            .arg("sweep")
            .args(["--config", config.to_str().unwrap(), "--t-end", "20"])
            .args(["--init", root.join("init").to_str().unwrap()])
            .args(["--out", root.join("sweep").to_str().unwrap()])
            .args(extra)
            .output()
            .unwrap()
    };
    let out = sweep(&["--over", "sac.gs=0:0.2:0.2"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = String::from_utf8(out.stdout).unwrap();
    assert!(table.contains("sac.gs     0 0.2"), "{table}");
    let csv = read_csv(&root.join("sweep"));
    assert!(csv.starts_with("sac.gs,classification,"), "{csv}");
    assert_eq!(csv.lines().count(), 3, "{csv}");
    let out = sweep(&["--over", "sac.gs=0:0.2:0.2", "--beta", "0.1"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        stderr.contains("--over") && stderr.contains("--beta"),
        "{stderr}"
    );
}

#[test]
fn a_plan_file_whose_values_the_configuration_refuses_is_a_format_error() {
    let dir = fresh_dir("refused-plan");
    let config = Config::from_toml_str(
        "[activation]\nkind = \"normalised\"\nbeta = 0.2\nv_rest = 0.0\nv_peak = 1.0\n",
    )
    .unwrap();
    let file = serde_json::json!({
        "version": "0.1.0",
        "beta": "0.5:1.5:0.5",
        "gs": "0",
        "config": config.to_toml(),
    });
    std::fs::write(dir.join("sweep.json"), file.to_string()).unwrap();
    let message = store::read_plan(&dir).unwrap_err().to_string();
    assert!(
        message.contains("sweep.json") && message.contains("beta"),
        "{message}"
    );
    // and a merge of it is that error, not a panic
    let out = fresh_dir("refused-merge");
    let message = sweep::merge(&[dir], &out).unwrap_err().to_string();
    assert!(message.contains("beta"), "{message}");
}

#[test]
fn a_sweep_with_pictures_writes_each_case_as_run_does_with_the_same_record() {
    let r = reference();
    let dir = fresh_dir("pictures");
    let options = SweepOptions {
        pictures: true,
        ..options(1, 2, Some(1))
    };
    let report = run(&dir, &r.init, options, &|_| {});
    assert_eq!(report.computed, 1);
    let case = dir.join("cases/beta0.1_gs0");
    for name in [
        "cmax.csv",
        "probes.csv",
        "v_end.png",
        "fields_end.vts",
        "tips.csv",
        "ecg.csv",
    ] {
        assert!(case.join(name).is_file(), "{name}");
    }
    // the ECG computed for the pictures changes nothing the point records
    let (with, without) = (physics(&dir), physics(&r.dir));
    assert_eq!(with.len(), 1);
    assert_eq!(with[0], without[0]);
    assert_eq!(
        std::fs::read(case.join("cmax.csv")).unwrap(),
        std::fs::read(r.dir.join("cases/beta0.1_gs0/cmax.csv")).unwrap()
    );
}
