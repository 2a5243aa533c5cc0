//! Processes that share folders (hardening class 5 and 6): a run or sweep refuses a
//! folder another process is writing into, naming that process; a run refuses a folder
//! holding another case's results unless `--force`; runs started together on a new
//! initial-condition cache (the later ones wait for the first's) all succeed from one
//! cache; stale temporaries of killed writers are removed.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output};
use std::time::{Duration, Instant};

use cardiomech::io::FolderLock;
use common::{fresh_dir, small_config};

fn cli(args: &[&str], config: &Path, out: &Path, init: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_cardiomech"));
    c.args(args)
        .arg("--config")
        .arg(config)
        .arg("--out")
        .arg(out)
        .arg("--init")
        .arg(init);
    c
}

fn write_config(dir: &Path, t_end: f64) -> PathBuf {
    let mut config = small_config();
    config.coupling.t_end = t_end;
    let file = dir.join("small.toml");
    std::fs::write(&file, config.to_toml()).unwrap();
    file
}

fn output(c: &mut Command) -> Output {
    c.output().unwrap()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Waits until the lock file of `dir` names `child` (it holds the folder), or fails.
fn wait_for_lock(dir: &Path, child: &mut Child) {
    let start = Instant::now();
    let pid = child.id().to_string();
    while std::fs::read_to_string(dir.join(FolderLock::FILE))
        .ok()
        .as_deref()
        != Some(&pid)
    {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the first process ended"
        );
        assert!(start.elapsed() < Duration::from_secs(60), "no lock taken");
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn a_second_run_or_sweep_on_a_busy_folder_is_refused_naming_the_first() {
    let dir = fresh_dir("concurrent", "busy");
    let config = write_config(&dir, 3000.0);
    let (out, init) = (dir.join("run"), dir.join("init"));
    let mut first = cli(&["run"], &config, &out, &init).spawn().unwrap();
    wait_for_lock(&out, &mut first);
    let pid = first.id();
    for args in [&["run"][..], &["run", "--fresh"], &["run", "--force"]] {
        let second = output(&mut cli(args, &config, &out, &init));
        assert!(!second.status.success());
        let err = stderr(&second);
        assert!(
            err.contains(&format!("is in use by process {pid}")) && err.lines().count() == 1,
            "{args:?}: {err}"
        );
    }
    first.kill().unwrap();
    first.wait().unwrap();

    // a sweep likewise (a 1 x 1 plane)
    let sweep_out = dir.join("sweep");
    let plane = ["sweep", "--beta", "0.1:0.1:0.1", "--gs", "0.1:0.1:0.1"];
    let mut first = cli(&plane, &config, &sweep_out, &init).spawn().unwrap();
    wait_for_lock(&sweep_out, &mut first);
    let second = output(&mut cli(&plane, &config, &sweep_out, &init));
    first.kill().unwrap();
    first.wait().unwrap();
    assert!(!second.status.success());
    assert!(
        stderr(&second).contains(&format!("is in use by process {}", first.id())),
        "{}",
        stderr(&second)
    );
}

#[test]
fn a_folder_of_another_case_is_refused_unless_forced() {
    let dir = fresh_dir("concurrent", "another_case");
    let config = write_config(&dir, 20.0);
    let (out, init) = (dir.join("run"), dir.join("init"));
    let done = output(&mut cli(&["run"], &config, &out, &init));
    assert!(done.status.success(), "{}", stderr(&done));
    let cmax = std::fs::read(out.join("cmax.csv")).unwrap();
    for flags in [&["--beta", "0.2"][..], &["--gs", "0.3", "--fresh"]] {
        let other = output(&mut cli(
            &[&["run"][..], flags].concat(),
            &config,
            &out,
            &init,
        ));
        assert!(!other.status.success(), "{flags:?}");
        let err = stderr(&other);
        assert!(
            err.contains("holds the results of another case")
                && err.contains("config.toml")
                && err.contains("--force"),
            "{err}"
        );
        assert_eq!(std::fs::read(out.join("cmax.csv")).unwrap(), cmax);
    }
    // the same case again is fine (it resumes the finished run), also when its
    // config.toml was written by an earlier version that lacked keys added since at
    // their defaults (here `[sac] reversal` and `[output] tip_delay`)
    let written = std::fs::read_to_string(out.join("config.toml")).unwrap();
    let older: String = written
        .lines()
        .filter(|l| !l.starts_with("reversal =") && !l.starts_with("tip_delay ="))
        .map(|l| format!("{l}\n"))
        .collect();
    assert!(older.len() < written.len());
    std::fs::write(out.join("config.toml"), older).unwrap();
    let same = output(&mut cli(&["run"], &config, &out, &init));
    assert!(same.status.success(), "{}", stderr(&same));
    assert_eq!(std::fs::read(out.join("cmax.csv")).unwrap(), cmax);
    assert_eq!(
        std::fs::read_to_string(out.join("config.toml")).unwrap(),
        written
    );
    let forced = output(&mut cli(
        &["run", "--beta", "0.2", "--force"],
        &config,
        &out,
        &init,
    ));
    assert!(forced.status.success(), "{}", stderr(&forced));
    assert_ne!(std::fs::read(out.join("cmax.csv")).unwrap(), cmax);
}

#[test]
fn runs_started_together_on_a_new_cache_share_one_cache() {
    let dir = fresh_dir("concurrent", "shared_cache");
    let config = write_config(&dir, 5.0);
    let init = dir.join("init");
    let children: Vec<Child> = ["a", "b", "c"]
        .iter()
        .map(|name| {
            cli(&["run"], &config, &dir.join(name), &init)
                .stdout(std::process::Stdio::piped())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    for child in children {
        let out = child.wait_with_output().unwrap();
        assert!(out.status.success(), "{}", stderr(&out));
    }
    // one cache, not one per process in by-config/, and every run from it
    assert!(init.join("state.chk").exists());
    assert!(!init.join("by-config").exists());
    let cmax = |name: &str| std::fs::read(dir.join(name).join("cmax.csv")).unwrap();
    assert_eq!(cmax("a"), cmax("b"));
    assert_eq!(cmax("a"), cmax("c"));
}

#[test]
fn a_run_removes_the_temporaries_a_killed_writer_left() {
    let dir = fresh_dir("concurrent", "stale");
    let config = write_config(&dir, 5.0);
    let (out, init) = (dir.join("run"), dir.join("init"));
    std::fs::create_dir_all(&out).unwrap();
    let stale = out.join("cmax.csv.999999.3.tmp");
    std::fs::write(&stale, b"half a file").unwrap();
    let done = output(&mut cli(&["run"], &config, &out, &init));
    assert!(done.status.success(), "{}", stderr(&done));
    assert!(!stale.exists());
    let left: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}
