"""Type stubs of cardiomech (the native module `cardiomech._native`, re-exported)."""

from os import PathLike
from typing import Any, Callable, Optional, Union

import numpy as np
import numpy.typing as npt

__version__: str

StrPath = Union[str, "PathLike[str]"]
Progress = Callable[[int, int], object]
FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
SweepAxis = Union[float, str, tuple[float, float, float]]

class Error(Exception):
    """Base class of every error cardiomech raises (the library's one-line message)."""

class ConfigError(Error):
    """A configuration that cannot be read or is invalid."""

class ParameterError(Error):
    """A parameter or array out of its admissible range or shape."""

class NumericalError(Error):
    """Blow-up, no Newton convergence, inverted element, solver failure."""

class FormatError(Error):
    """A file in the wrong format, corrupt, or of another configuration."""

class FileError(Error):
    """An operating-system I/O error on a file."""

class InternalError(Error):
    """A bug in cardiomech (a Rust panic, caught)."""

class Table:
    """A table of a Config: its keys (and sub-tables) as attributes, read and set."""

    def __getattr__(self, name: str) -> Any: ...
    def __setattr__(self, name: str, value: Any) -> None: ...
    def to_dict(self) -> dict[str, Any]: ...

class Config:
    """The configuration of a study (`cardiomech config --print-default`)."""

    electrics: Table
    ionic: Table
    coupling: Table
    activation: Table
    sac: Table
    mechanics: Table
    material: Table
    analysis: Table
    output: Table

    def __init__(self) -> None: ...
    @staticmethod
    def from_toml(path: StrPath) -> Config: ...
    @staticmethod
    def from_toml_str(text: str) -> Config: ...
    @staticmethod
    def from_dict(tables: dict[str, Any]) -> Config: ...
    def to_toml(self) -> str: ...
    def to_dict(self) -> dict[str, Any]: ...
    def validate(self) -> None: ...
    def copy(self) -> Config: ...
    def __getattr__(self, name: str) -> Any: ...
    def __setattr__(self, name: str, value: Any) -> None: ...

class Init:
    """An initial condition: the state at the end of the rigid pre-run."""

    @property
    def v(self) -> FloatArray: ...
    @property
    def w(self) -> FloatArray: ...
    @property
    def t(self) -> float: ...
    @property
    def summary(self) -> Optional[dict[str, Any]]: ...

class RunResult:
    """What `run` returns."""

    @property
    def summary(self) -> dict[str, Any]: ...
    @property
    def cmax(self) -> dict[str, npt.NDArray[Any]]: ...
    @property
    def v(self) -> FloatArray: ...
    @property
    def w(self) -> FloatArray: ...
    @property
    def displacement(self) -> FloatArray: ...
    @property
    def t(self) -> float: ...
    @property
    def out(self) -> Optional[str]: ...
    @property
    def origin(self) -> str: ...

class AnalysisResult:
    """What `analyze` returns."""

    @property
    def summary(self) -> dict[str, Any]: ...
    @property
    def cmax(self) -> dict[str, npt.NDArray[Any]]: ...

class Simulation:
    """A coupled case stepped from Python."""

    def __init__(
        self,
        config: Optional[Config] = None,
        *,
        beta: Optional[float] = None,
        gs: Optional[float] = None,
        init: Union[None, StrPath, Init] = None,
    ) -> None: ...
    def advance(self, duration: float, *, progress: Optional[Progress] = None) -> float: ...
    @property
    def t(self) -> float: ...
    @property
    def intervals(self) -> int: ...
    @property
    def v(self) -> FloatArray: ...
    @property
    def w(self) -> FloatArray: ...
    @property
    def states(self) -> FloatArray: ...
    @property
    def displacement(self) -> FloatArray: ...
    @property
    def J(self) -> FloatArray: ...
    @property
    def cmax(self) -> dict[str, npt.NDArray[Any]]: ...
    def analysis(self) -> dict[str, Any]: ...
    def checkpoint(self, path: StrPath) -> None: ...
    def restore(self, path: StrPath) -> None: ...

def init(config: Optional[Config] = None, *, out: Optional[StrPath] = None) -> Init: ...
def run(
    config: Optional[Config] = None,
    *,
    beta: Optional[float] = None,
    gs: Optional[float] = None,
    t_end: Optional[float] = None,
    out: Optional[StrPath] = None,
    init: Union[None, StrPath, Init] = None,
    fresh: bool = False,
    progress: Optional[Progress] = None,
) -> RunResult: ...
def analyze(frames: npt.ArrayLike, *, dt: float = 1.0, mean_removed: bool = False) -> AnalysisResult: ...
def cell(
    config: Optional[Config] = None,
    *,
    v0: float = 0.3,
    w0: float = 0.0,
    ic: float = 1.0,
    gs: float = 0.0,
    dt: float = 0.02,
    t_end: float = 100.0,
    scheme: str = "semi-implicit",
) -> dict[str, Any]: ...
def mech(v: npt.ArrayLike, beta: float, *, config: Optional[Config] = None) -> dict[str, Any]: ...
def sweep(
    beta: SweepAxis,
    gs: SweepAxis,
    *,
    out: StrPath,
    config: Optional[Config] = None,
    t_end: Optional[float] = None,
    jobs: Optional[int] = None,
    init: Optional[StrPath] = None,
    progress: Optional[Progress] = None,
) -> list[dict[str, Any]]: ...
