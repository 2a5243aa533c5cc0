"""`cardiomech.run` and `cardiomech.Simulation` against `cardiomech run` (its
`cmax.csv`, `summary.json` and checkpoint) on the small case; resume, interruption,
thread counts and bad input."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pytest

import cardiomech
from checkpoint import read
from conftest import SMALL

VOLATILE = {"timings", "seconds", "cpu"}


def stable(summary: dict[str, Any]) -> dict[str, Any]:
    """A summary without its wall times and CPU name."""
    return {k: v for k, v in summary.items() if k not in VOLATILE}


def cli_run(cli: Path, out: Path, init: Path, *extra: str) -> None:
    args = [str(cli), "run", "--config", str(SMALL), "--out", str(out), "--init", str(init)]
    subprocess.run([*args, *extra], check=True, capture_output=True)


def test_run_is_the_cli_run(
    cli: Path, small: cardiomech.Config, init_dir: Path, tmp_path: Path
) -> None:
    cli_run(cli, tmp_path / "cli", init_dir, "--beta", "0.2", "--gs", "0.3")
    result = cardiomech.run(small, beta=0.2, gs=0.3, out=tmp_path / "py", init=init_dir)
    cli_files = {p: (tmp_path / "cli" / p).read_bytes() for p in ["cmax.csv", "probes.csv"]}
    for name, content in cli_files.items():
        assert (tmp_path / "py" / name).read_bytes() == content, name
    cli_summary = json.loads((tmp_path / "cli" / "summary.json").read_text())
    assert stable(result.summary) == stable(cli_summary)
    assert result.summary["beta"] == 0.2 and result.summary["intervals"] == 60
    # the returned series and fields are those of the CLI's files
    rows = np.loadtxt(tmp_path / "cli" / "cmax.csv", delimiter=",", skiprows=1)
    assert np.array_equal(result.cmax["t"], rows[:, 0])
    assert np.array_equal(result.cmax["cmax"], rows[:, 1])
    assert np.array_equal(result.cmax["shift_x"], rows[:, 2])
    meta, arrays = read(tmp_path / "cli" / "checkpoint.chk")
    assert meta["step"] == 60 and meta["time"] == result.t
    assert np.array_equal(result.v.ravel(), arrays["v"])
    assert np.array_equal(result.w.ravel(), arrays["states"])
    assert np.array_equal(result.displacement.ravel(), arrays["displacement"])
    assert result.v.shape == (40, 40) and result.displacement.shape == (10, 10, 2)
    assert np.array_equal(result.J, np.load(tmp_path / "cli" / "J.npy"))
    assert np.array_equal(result.states[..., 0], np.load(tmp_path / "cli" / "w.npy"))


def test_without_out_nothing_is_written_and_the_numbers_are_the_same(
    small: cardiomech.Config, init_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    written = cardiomech.run(small, out=tmp_path / "out", init=init_dir)
    memory = cardiomech.run(small, init=init_dir)
    assert memory.out is None and sorted(os.listdir(tmp_path)) == ["out"]
    assert stable(memory.summary) == stable(written.summary)
    assert np.array_equal(memory.v, written.v)
    ic = cardiomech.init(small)
    assert ic.summary is None and ic.t == 60.0
    from_object = cardiomech.run(small, init=ic)
    assert np.array_equal(from_object.cmax["cmax"], memory.cmax["cmax"])


def test_interrupted_run_resumes_bitwise(
    small: cardiomech.Config, init_dir: Path, tmp_path: Path
) -> None:
    whole = cardiomech.run(small, out=tmp_path / "whole", init=init_dir)
    seen: list[tuple[int, int]] = []

    def stop_at_35(done: int, total: int) -> None:
        seen.append((done, total))
        if done == 35:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        cardiomech.run(small, out=tmp_path / "cut", init=init_dir, progress=stop_at_35)
    assert seen == [(k, 60) for k in range(1, 36)]
    # checkpointed where it stopped, not only at the last periodic checkpoint (30)
    assert read(tmp_path / "cut" / "checkpoint.chk")[0]["step"] == 35
    resumed = cardiomech.run(small, out=tmp_path / "cut", init=init_dir)
    assert resumed.origin == "resumed"
    for name in ["cmax.csv", "probes.csv"]:
        assert (tmp_path / "cut" / name).read_bytes() == (tmp_path / "whole" / name).read_bytes()
    assert stable(resumed.summary) == stable(whole.summary)
    fresh = cardiomech.run(small, out=tmp_path / "cut", init=init_dir, fresh=True)
    assert fresh.origin.startswith("discarded")


def test_simulation_steps_like_a_run(small: cardiomech.Config, init_dir: Path) -> None:
    whole = cardiomech.run(small, init=init_dir)
    sim = cardiomech.Simulation(small, init=init_dir)
    assert sim.t == 0.0 and np.array_equal(sim.J, np.ones((40, 40)))
    for _ in range(3):
        sim.advance(20.0)
    assert sim.intervals == 60 and sim.t == whole.t
    assert np.array_equal(sim.v, whole.v)
    assert np.array_equal(sim.w, whole.w)
    assert np.array_equal(sim.states[..., 0], whole.w)
    assert np.array_equal(sim.displacement, whole.displacement)
    for name in ["t", "cmax", "shift_x", "shift_y"]:
        assert np.array_equal(sim.cmax[name], whole.cmax[name]), name
    assert sim.analysis()["classification"] == whole.summary["classification"]
    assert np.array_equal(sim.J, whole.J) and np.array_equal(sim.states, whole.states)
    assert np.all(sim.J > 0) and np.abs(sim.J - 1).max() > 1e-4


def test_checkpoint_restore_is_bitwise(
    small: cardiomech.Config, init_dir: Path, tmp_path: Path
) -> None:
    straight = cardiomech.Simulation(small, init=init_dir)
    straight.advance(50.0)
    first = cardiomech.Simulation(small, init=init_dir)
    first.advance(20.0)
    first.checkpoint(tmp_path / "sim.chk")
    second = cardiomech.Simulation(small, init=init_dir)
    second.restore(tmp_path / "sim.chk")
    assert second.t == first.t and np.array_equal(second.v, first.v)
    second.advance(30.0)
    assert np.array_equal(second.v, straight.v)
    assert np.array_equal(second.displacement, straight.displacement)
    assert np.array_equal(second.cmax["cmax"], straight.cmax["cmax"])
    other = cardiomech.Simulation(small, beta=0.3, init=init_dir)
    with pytest.raises(cardiomech.FormatError, match="another configuration"):
        other.restore(tmp_path / "sim.chk")
    (tmp_path / "bad.chk").write_bytes(b"not a checkpoint")
    with pytest.raises(cardiomech.FormatError, match="bad.chk"):
        other.restore(tmp_path / "bad.chk")
    assert other.t == 0.0


def test_sigint_stops_between_intervals(small: cardiomech.Config, init_dir: Path) -> None:
    if threading.current_thread() is not threading.main_thread():
        pytest.skip("signals reach the main thread only")
    # Python's own handler, as in an interactive session (a background job starts with
    # SIGINT ignored, and Python leaves it so)
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        interrupted_then_continued(small, init_dir)
    finally:
        signal.signal(signal.SIGINT, previous)


def interrupter(calls: list[int], at: int = 5) -> Callable[[int, int], None]:
    """A progress callback that records the intervals done and sends this process a
    SIGINT at interval `at`."""

    def progress(done: int, total: int) -> None:
        calls.append(done)
        if done == at:
            os.kill(os.getpid(), signal.SIGINT)
            # the run goes on in a worker; the waiting caller sees the signal within
            # its poll (20 ms): give it that time, as a slower interval would
            time.sleep(0.2)

    return progress


def test_sigint_in_a_run_leaves_a_checkpoint_where_it_stopped(
    small: cardiomech.Config, init_dir: Path, tmp_path: Path
) -> None:
    if threading.current_thread() is not threading.main_thread():
        pytest.skip("signals reach the main thread only")
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    calls: list[int] = []
    try:
        with pytest.raises(KeyboardInterrupt):
            cardiomech.run(small, out=tmp_path / "cut", init=init_dir, progress=interrupter(calls))
    finally:
        signal.signal(signal.SIGINT, previous)
    stopped = read(tmp_path / "cut" / "checkpoint.chk")[0]["step"]
    assert 5 <= stopped < 60 and calls[-1] == stopped
    resumed = cardiomech.run(small, out=tmp_path / "cut", init=init_dir)
    whole = cardiomech.run(small, out=tmp_path / "whole", init=init_dir)
    assert resumed.origin == "resumed"
    for name in ["cmax.csv", "probes.csv"]:
        assert (tmp_path / "cut" / name).read_bytes() == (tmp_path / "whole" / name).read_bytes()


def interrupted_then_continued(small: cardiomech.Config, init_dir: Path) -> None:
    """SIGINT during `advance` raises KeyboardInterrupt after the interval under way;
    advancing the rest gives the uninterrupted state."""
    sim = cardiomech.Simulation(small, init=init_dir)
    calls: list[int] = []
    with pytest.raises(KeyboardInterrupt):
        sim.advance(60.0, progress=interrupter(calls))
    stopped = sim.intervals
    assert 5 <= stopped < 60 and calls[-1] == stopped
    sim.advance(float(60 - stopped))
    reference = cardiomech.Simulation(small, init=init_dir)
    reference.advance(60.0)
    assert np.array_equal(sim.v, reference.v)


SCRIPT = """
import hashlib, sys, numpy as np, cardiomech
config = cardiomech.Config.from_toml(sys.argv[1])
config.tissue.grid = {"nx": 64, "ny": 512, "h": 2.0, "origin": [-40.0, -40.0]}
config.coupling.t_end = 10.0
r = cardiomech.run(config, init=sys.argv[2])
digest = hashlib.sha256(r.v.tobytes() + r.cmax["cmax"].tobytes() + r.displacement.tobytes())
print(digest.hexdigest())
"""


def test_results_do_not_depend_on_the_thread_count(tmp_path: Path) -> None:
    digests = set()
    for threads in ["1", "2", "3"]:
        env = {**os.environ, "RAYON_NUM_THREADS": threads}
        done = subprocess.run(
            [sys.executable, "-c", SCRIPT, str(SMALL), str(tmp_path / "init")],
            check=True,
            capture_output=True,
            text=True,
            env=env,
        )
        digests.add(done.stdout.strip())
    assert len(digests) == 1


def test_bad_input_raises_named_errors(
    small: cardiomech.Config, init_dir: Path, tmp_path: Path
) -> None:
    with pytest.raises(cardiomech.ParameterError, match="beta"):
        cardiomech.run(small, beta=float("nan"), init=init_dir)
    with pytest.raises(cardiomech.ParameterError, match="t_end"):
        cardiomech.run(small, t_end=-5.0, init=init_dir)
    with pytest.raises(cardiomech.ParameterError, match="init"):
        cardiomech.run(small, init=3)  # type: ignore[arg-type]
    other = small.copy()
    other.prerun.t_end = 40.0
    with pytest.raises(cardiomech.ParameterError, match="other \\[tissue\\], \\[prerun\\]"):
        cardiomech.run(small, init=cardiomech.init(other))
    sim = cardiomech.Simulation(small, init=init_dir)
    with pytest.raises(cardiomech.ParameterError, match="duration"):
        sim.advance(-1.0)
    with pytest.raises(cardiomech.ParameterError, match="duration"):
        sim.advance(float("inf"))
    with pytest.raises(cardiomech.FileError):
        sim.checkpoint(tmp_path / "no" / "such" / "dir" / "x.chk")
    with pytest.raises(ValueError, match="progress"):
        sim.advance(2.0, progress=lambda done, total: (_ for _ in ()).throw(ValueError("progress")))
    assert sim.intervals == 1


def test_other_models_through_the_config_are_the_cli_ones(
    cli: Path, small: cardiomech.Config, tmp_path: Path
) -> None:
    config = small.copy()
    config.ionic = {"model": "mitchell-schaeffer"}
    config.material = {"kind": "holzapfel-ogden"}
    config.activation = {"kind": "saturating", "beta": 0.2, "gamma_max": 0.25}
    config.tissue.scheme = "explicit-euler"
    config.coupling.t_end = 20.0
    (tmp_path / "models.toml").write_text(config.to_toml())
    args = ["--config", str(tmp_path / "models.toml"), "--init", str(tmp_path / "init")]
    subprocess.run([str(cli), "run", "--out", str(tmp_path / "cli"), *args], check=True, capture_output=True)
    result = cardiomech.run(config, out=tmp_path / "py", init=tmp_path / "init")
    assert (tmp_path / "py" / "cmax.csv").read_bytes() == (tmp_path / "cli" / "cmax.csv").read_bytes()
    assert "kernel" not in result.summary and result.summary["intervals"] == 20
    assert read(tmp_path / "cli" / "checkpoint.chk")[0]["model"] == "mitchell-schaeffer"
