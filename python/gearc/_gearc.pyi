"""Type stubs of the extension module gearc._gearc (python/src/lib.rs).

Plain values in, plain values out: JSON text of the gearc/1 schema (docs/json.md) and
columns as (name, unit, little-endian float64 bytes). The package `gearc` wraps these.
"""

from typing import List, Optional, Sequence, Tuple

Column = Tuple[str, str, bytes]

def describe(
    path: str, case: Optional[str] = None, sets: Sequence[Tuple[str, str]] = ...
) -> Tuple[str, str]:
    """The model's `check` document (JSON text) and its warnings (rendered text).
    Raises gearc.ModelError."""

def simulate(
    path: str,
    case: Optional[str] = None,
    sets: Sequence[Tuple[str, str]] = ...,
    t_end: Optional[float] = None,
    rate: Optional[float] = None,
    rtol: Optional[float] = None,
    atol: Optional[float] = None,
    init: str = "equilibrium",
) -> Tuple[str, List[Column], Optional[str], str]:
    """(summary JSON, columns with time first, the run's error or None, warnings).
    Raises gearc.ModelError, ValueError (settings), KeyboardInterrupt (Ctrl-C)."""

def modes(path: str, case: Optional[str] = None, sets: Sequence[Tuple[str, str]] = ...) -> str:
    """`gearc modes --json` (JSON text). Raises gearc.ModelError."""

def stability(
    path: str, case: Optional[str] = None, sets: Sequence[Tuple[str, str]] = ...
) -> str:
    """`gearc stability --json` (JSON text). Raises gearc.ModelError, ValueError."""

def sweep(path: str, args: Sequence[str], out: str, jobs: int = 0) -> str:
    """Runs `gearc sweep PATH ARGS -o OUT --jobs JOBS`; its counts, columns and units
    (JSON text). Raises gearc.ModelError, ValueError, OSError."""

def schema() -> str:
    """The JSON schema's name, "gearc/1"."""
