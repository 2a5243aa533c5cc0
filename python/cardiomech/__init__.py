"""cardiomech from Python: cardiac electromechanics (Aliev-Panfilov spiral waves on a
contracting 2D tissue) and the FFT correlation analysis that classifies them.

Every function calls the same library functions as the ``cardiomech`` command of the
same name, so the numbers are the command's:

* :class:`Config`: the TOML configuration (defaults, a file, a dict), its tables and
  keys as attributes;
* :func:`init`: the rigid pre-run that makes the initial condition (``cardiomech init``);
* :func:`run`: one coupled case with its correlation analysis (``cardiomech run``);
* :class:`Simulation`: a coupled case advanced from Python, its fields as numpy arrays;
* :func:`analyze`, :func:`cell`, :func:`mech`, :func:`sweep`: the other commands.

Long calls release the GIL, stop on Ctrl-C between two mechanics intervals
(``KeyboardInterrupt``) and accept ``progress(done, total)`` callbacks. Errors are
:class:`Error` subclasses carrying the library's one-line message. See
``docs/python.md``.
"""

from ._native import (
    AnalysisResult,
    Config,
    ConfigError,
    Error,
    FileError,
    FormatError,
    Init,
    InternalError,
    NumericalError,
    ParameterError,
    RunResult,
    Simulation,
    Table,
    __version__,
    analyze,
    cell,
    init,
    mech,
    run,
    sweep,
)

__all__ = [
    "AnalysisResult",
    "Config",
    "ConfigError",
    "Error",
    "FileError",
    "FormatError",
    "Init",
    "InternalError",
    "NumericalError",
    "ParameterError",
    "RunResult",
    "Simulation",
    "Table",
    "__version__",
    "analyze",
    "cell",
    "init",
    "mech",
    "run",
    "sweep",
]
