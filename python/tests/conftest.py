"""Fixtures of the suite: the small configuration, a shared initial-condition cache,
and the Rust CLI (built once by cargo) as the independent reference."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

import cardiomech

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
SMALL = HERE / "small.toml"


@pytest.fixture(scope="session")
def small() -> cardiomech.Config:
    """The small configuration (40 x 40, 60 coupled intervals)."""
    return cardiomech.Config.from_toml(str(SMALL))


@pytest.fixture(scope="session")
def init_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A directory of cached initial conditions shared by the suite."""
    return tmp_path_factory.mktemp("init")


@pytest.fixture(scope="session")
def cli() -> Path:
    """The `cardiomech` executable (`CARDIOMECH_CLI`, else built by `cargo build
    --release` in the repository)."""
    given = os.environ.get("CARDIOMECH_CLI")
    if given:
        return Path(given)
    if shutil.which("cargo") is None:
        pytest.skip("cargo is not available to build the CLI")
    subprocess.run(
        ["cargo", "build", "--release", "--quiet", "--bin", "cardiomech"],
        cwd=ROOT,
        check=True,
    )
    return ROOT / "target" / "release" / "cardiomech"
