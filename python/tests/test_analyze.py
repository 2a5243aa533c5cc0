"""`cardiomech.analyze` against a numpy FFT cross-correlation written from the definition
of `src/analysis/correlation.rs` (eqs. (32)-(33)) and against `cardiomech analyze`."""

from __future__ import annotations

import csv
import json
import subprocess
import tracemalloc
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest

import cardiomech

Array = npt.NDArray[np.float64]


def numpy_peak(reference: Array, frame: Array, mean_removed: bool) -> tuple[float, int, int]:
    """`Cmax = max_s sum_X r(X + s) f(X) / (|r| |f|)` and its arg-max `(s_x, s_y)`,
    wrapped to `(-n/2, n/2]`, by numpy's complex FFT."""
    r, f = reference, frame
    if mean_removed:
        r, f = r - r.mean(), f - f.mean()
    c = np.fft.ifft2(np.fft.fft2(r) * np.conj(np.fft.fft2(f))).real
    c /= np.linalg.norm(r) * np.linalg.norm(f)
    sy, sx = np.unravel_index(int(np.argmax(c)), c.shape)
    ny, nx = c.shape
    return float(c.max()), wrap(int(sx), nx), wrap(int(sy), ny)


def wrap(s: int, n: int) -> int:
    """A shift index in `[0, n)` wrapped to `(-n/2, n/2]`."""
    return s - n if s > n // 2 else s


def stack(count: int = 30, ny: int = 24, nx: int = 32, seed: int = 7) -> Array:
    """A random pattern drifting and fading, with noise: distinct maxima, no ties."""
    rng = np.random.default_rng(seed)
    base = rng.random((ny, nx)) + 0.5
    frames = [
        np.roll(base, (k // 3, -(k // 2)), axis=(0, 1)) * (1 - 0.01 * k)
        + 0.05 * rng.random((ny, nx))
        for k in range(count)
    ]
    return np.ascontiguousarray(frames, dtype=np.float64)


@pytest.mark.parametrize("mean_removed", [False, True])
def test_matches_numpy_fft_correlation(mean_removed: bool) -> None:
    frames = stack()
    result = cardiomech.analyze(frames, dt=0.5, mean_removed=mean_removed)
    cmax = result.cmax
    assert result.summary["correlation"] == ("mean-removed" if mean_removed else "paper")
    assert np.array_equal(cmax["t"], 0.5 * np.arange(len(frames)))
    for k, frame in enumerate(frames):
        c, sx, sy = numpy_peak(frames[0], frame, mean_removed)
        assert abs(cmax["cmax"][k] - c) < 1e-12, k
        assert (cmax["shift_x"][k], cmax["shift_y"][k]) == (sx, sy), k
    # the pattern moved: the shifts follow it
    assert cmax["shift_y"][-1] != 0 and cmax["shift_x"][-1] != 0


def test_identical_to_the_cli(cli: Path, tmp_path: Path) -> None:
    frames = stack(count=60, seed=3)
    np.save(tmp_path / "frames.npy", frames)
    subprocess.run(
        [str(cli), "analyze", str(tmp_path / "frames.npy"), "--out", str(tmp_path), "--dt", "2"],
        check=True,
        capture_output=True,
    )
    result = cardiomech.analyze(frames, dt=2.0)
    with open(tmp_path / "cmax.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(frames)
    for name in ["t", "cmax", "shift_x", "shift_y"]:
        column = np.array([float(row[name]) for row in rows])
        assert np.array_equal(result.cmax[name], column), name
    assert result.summary == json.loads((tmp_path / "summary.json").read_text())


def test_other_dtypes_and_orders_are_converted() -> None:
    frames = stack()
    expected = cardiomech.analyze(frames).cmax["cmax"]
    fortran = np.asfortranarray(frames)
    assert np.array_equal(cardiomech.analyze(fortran).cmax["cmax"], expected)
    as_list = frames.tolist()
    assert np.array_equal(cardiomech.analyze(as_list).cmax["cmax"], expected)
    single = frames.astype(np.float32)
    expected32 = cardiomech.analyze(single.astype(np.float64)).cmax["cmax"]
    assert np.array_equal(cardiomech.analyze(single).cmax["cmax"], expected32)


def test_c_contiguous_float64_is_not_copied() -> None:
    frames = stack(count=200, ny=64, nx=64)  # 6.5 MB
    tracemalloc.start()
    try:
        cardiomech.analyze(frames)
        _, contiguous_peak = tracemalloc.get_traced_memory()
        tracemalloc.reset_peak()
        cardiomech.analyze(np.asfortranarray(frames))
        _, converted_peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert contiguous_peak < frames.nbytes / 10
    assert converted_peak >= frames.nbytes  # the conversion is a copy: the probe sees it


def test_bad_stacks_are_refused() -> None:
    with pytest.raises(cardiomech.ParameterError, match=r"shape \(T, ny, nx\)"):
        cardiomech.analyze(np.zeros((4, 4)))
    frames = stack()
    frames[3, 2, 1] = np.nan
    with pytest.raises(cardiomech.ParameterError, match="non-finite"):
        cardiomech.analyze(frames)
    with pytest.raises(cardiomech.ParameterError, match="dt"):
        cardiomech.analyze(stack(), dt=0.0)
    with pytest.raises(cardiomech.ParameterError, match="uniform|amplitude|norm"):
        cardiomech.analyze(np.ones((3, 8, 8)))
    with pytest.raises(cardiomech.ParameterError, match="frames"):
        cardiomech.analyze(np.zeros((0, 8, 8)))
