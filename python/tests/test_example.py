"""The example script runs on the small case and draws its figures."""

from __future__ import annotations

import runpy
import sys
from pathlib import Path

import pytest

from conftest import HERE, SMALL

EXAMPLE = HERE.parent / "examples" / "fig1.py"


def test_fig1_example_runs(tmp_path: Path, init_dir: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("matplotlib")
    args = ["--t-end", "20", "--config", str(SMALL), "--out", str(tmp_path), "--init", str(init_dir)]
    monkeypatch.setattr(sys, "argv", [str(EXAMPLE), *args])
    runpy.run_path(str(EXAMPLE), run_name="__main__")
    for name in ["python_cmax.png", "python_v_end.png", "cmax.csv", "summary.json"]:
        assert (tmp_path / name).stat().st_size > 0, name
