"""`cardiomech.Config` against the CLI's complete default configuration and the
library's parsing."""

from __future__ import annotations

import math
import subprocess
from pathlib import Path

import pytest

import cardiomech


def test_defaults_are_the_cli_defaults(cli: Path) -> None:
    printed = subprocess.run(
        [str(cli), "config", "--print-default"], check=True, capture_output=True, text=True
    ).stdout
    assert cardiomech.Config().to_toml() == printed


def test_toml_round_trip_and_attributes(tmp_path: Path) -> None:
    config = cardiomech.Config()
    config.coupling.t_end = 123.0
    config.material.passive.mu = 1500.0
    path = tmp_path / "c.toml"
    path.write_text(config.to_toml())
    back = cardiomech.Config.from_toml(path)
    assert back == config
    assert back.coupling.t_end == 123.0
    assert back.material.passive.mu == 1500.0
    assert back.to_dict()["coupling"]["t_end"] == 123.0
    assert cardiomech.Config.from_toml_str(config.to_toml()) == config


def test_from_dict_takes_defaults_for_missing_keys() -> None:
    config = cardiomech.Config.from_dict({"coupling": {"t_end": 50.0}, "sac": {"gs": 0.3}})
    assert config.coupling.t_end == 50.0
    assert config.sac.gs == 0.3
    assert config.tissue.grid.nx == cardiomech.Config().tissue.grid.nx


def test_model_choice_through_tables() -> None:
    config = cardiomech.Config()
    assert config.ionic.model == "aliev-panfilov"
    config.ionic = {"model": "mitchell-schaeffer"}
    config.material = {"kind": "holzapfel-ogden"}
    config.activation = {"kind": "saturating", "beta": 0.2, "gamma_max": 0.3}
    assert config.ionic.model == "mitchell-schaeffer"
    assert config.material.kind == "holzapfel-ogden"
    assert math.isclose(config.activation.beta, 0.2)
    assert "tau_close" in config.ionic.to_dict()


def test_unknown_and_mistyped_keys_are_refused_with_their_name() -> None:
    config = cardiomech.Config()
    with pytest.raises(cardiomech.ConfigError, match=r"\[coupling\] t_edn.*unknown field"):
        config.coupling.t_edn = 5.0
    with pytest.raises(cardiomech.ConfigError, match=r"\[coupling\] t_end"):
        config.coupling.t_end = "long"
    with pytest.raises(cardiomech.ConfigError, match=r"\[coupling\] is a table"):
        config.coupling = 3.0  # type: ignore[assignment]
    with pytest.raises(AttributeError, match=r"no \[tissue.grid\] nz"):
        _ = config.tissue.grid.nz
    with pytest.raises(cardiomech.ConfigError, match="moved to"):
        cardiomech.Config.from_dict({"coupling": {"beta": 0.2}})
    assert config == cardiomech.Config()


def test_invalid_values_and_files() -> None:
    with pytest.raises(cardiomech.ParameterError, match="`t_end` = -1"):
        cardiomech.Config.from_dict({"coupling": {"t_end": -1.0}})
    with pytest.raises(cardiomech.FileError, match="no-such.toml"):
        cardiomech.Config.from_toml("no-such.toml")
    config = cardiomech.Config()
    config.output.probes = [[1000.0, 0.0]]
    with pytest.raises(cardiomech.ParameterError, match=r"\[output\] probes"):
        config.validate()


def test_the_older_electrics_table_reads_and_sets_tissue_and_prerun() -> None:
    config = cardiomech.Config()
    assert config.electrics.grid.nx == config.tissue.grid.nx
    assert config.electrics.t_end == config.prerun.t_end
    config.electrics.t_end = 40.0
    config.electrics.grid.nx = 100
    config.electrics.protocol.break_time = 20.0
    assert config.prerun.t_end == 40.0
    assert config.tissue.grid.nx == 100
    assert config.prerun.protocol.break_time == 20.0
    assert set(config.electrics.to_dict()) == {
        "grid", "conductivity", "dt", "scheme", "kernel", "protocol", "t_end", "precision"
    }
    config.electrics = {"dt": 0.01}
    assert config.tissue.dt == 0.01 and config.prerun.t_end == 600.0
    with pytest.raises(cardiomech.ConfigError, match=r"no \[electrics\] mu"):
        config.electrics.mu = 3.0
    old = cardiomech.Config.from_toml_str("[electrics]\nt_end = 50.0\ndt = 0.01\n")
    assert old.prerun.t_end == 50.0 and old.tissue.dt == 0.01
