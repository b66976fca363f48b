"""gearc from Python: load a gearbox model, simulate it, sweep it, analyse it.

The numbers come from the same code as the ``gearc`` command line (a Rust extension
module, ``gearc._gearc``), so a run from Python equals ``gearc simulate`` with the same
model and settings. Quantities are SI (m, rad, s, Hz, N); units are in
``DataFrame.attrs["units"]`` and in every JSON document (schema ``gearc/1``,
docs/json.md).

    import gearc
    model = gearc.load("models/uofa_stage2.gear", case="1", set={"crack": 0.5})
    run = model.simulate(t_end=0.5)
    run.outputs["x_signal"].plot()
    print(run.summary["outputs"][0]["indicators"]["rms"])
"""

from __future__ import annotations

import json
import os
import tempfile
import warnings
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, Union

import numpy as np

__all__ = [
    "ModelError",
    "SimulationError",
    "Model",
    "Run",
    "load",
    "sweep",
    "SCHEMA",
]

SCHEMA = "gearc/1"
"""The name and version of the JSON schema every document carries (docs/json.md)."""

PathLike = Union[str, "os.PathLike[str]"]
Number = Union[int, float, str]


class ModelError(Exception):
    """A model the language or assembly rejects (what ``gearc check`` reports).

    Attributes: ``code`` (stable diagnostic code, e.g. ``"E0101"``), ``message``,
    ``file`` (as messages name it), ``line`` and ``column`` (1-based; ``None`` when
    the error has no place).
    """

    def __init__(
        self,
        code: str,
        message: str,
        file: Optional[str] = None,
        line: Optional[int] = None,
        column: Optional[int] = None,
    ) -> None:
        self.code = code
        self.message = message
        self.file = file
        self.line = line
        self.column = column
        place = ""
        if file is not None:
            place = f"{file}:{line}:{column}: " if line is not None else f"{file}: "
        super().__init__(f"{place}{code}: {message}")


class SimulationError(Exception):
    """A run that failed part-way (the solver, the runaway guard); ``run`` holds the
    output up to the failure, as ``gearc simulate`` writes it."""

    def __init__(self, message: str, run: "Run") -> None:
        self.message = message
        self.run = run
        super().__init__(message)


from . import _gearc  # noqa: E402  (the classes above are raised by the extension)


def _sets(values: Optional[Mapping[str, Number]]) -> List[tuple]:
    """``--set`` pairs from a mapping: numbers are SI, strings may carry a unit
    (``"0.05mm"``); floats are written exactly (``repr``)."""
    if not values:
        return []
    out = []
    for name, value in values.items():
        text = value if isinstance(value, str) else repr(float(value))
        out.append((str(name), text))
    return out


def _frame(columns: Sequence[tuple], index: str = "time"):
    """A DataFrame from (name, unit, float64 bytes) columns, indexed by ``index``;
    units in ``.attrs["units"]``."""
    import pandas as pd

    data = {name: np.frombuffer(raw, dtype="<f8") for name, _, raw in columns}
    units = {name: unit for name, unit, _ in columns}
    frame = pd.DataFrame(data)
    frame = frame.set_index(index)
    frame.attrs["units"] = units
    return frame


class Run:
    """One simulation: ``outputs`` (a DataFrame indexed by time in s, one column per
    model output; units in ``outputs.attrs["units"]``), ``summary`` (a dict, the
    content of ``summary.json`` but its file list) and ``error`` (``None``, or why the
    run stopped early)."""

    def __init__(self, summary: Dict[str, Any], columns: Sequence[tuple], error: Optional[str]):
        self.summary = summary
        self.error = error
        self._columns = list(columns)
        self.outputs = _frame(self._columns)

    @property
    def units(self) -> Dict[str, str]:
        """Each column's unit (``time`` in s)."""
        return dict(self.outputs.attrs["units"])

    def to_arrow(self):
        """The outputs as a pyarrow Table, the same fields as ``outputs.arrow``:
        ``time`` then every output, non-nullable float64, unit in each field's
        metadata under ``unit``."""
        import pyarrow as pa

        fields = [
            pa.field(name, pa.float64(), nullable=False, metadata={"unit": unit})
            for name, unit, _ in self._columns
        ]
        arrays = [pa.array(np.frombuffer(raw, dtype="<f8")) for _, _, raw in self._columns]
        return pa.Table.from_arrays(arrays, schema=pa.schema(fields))

    def __repr__(self) -> str:
        s = self.summary
        return (
            f"<gearc.Run {s.get('model')} case {s.get('case')}: {len(self.outputs)} samples, "
            f"{len(self.outputs.columns)} outputs{', failed' if self.error else ''}>"
        )


class Model:
    """A loaded model: ``name``, ``case``, ``cases`` (every case the file declares),
    ``parameters`` (a DataFrame: value in SI, unit, doc), ``bodies``, ``meshes``,
    ``bearings``, ``outputs`` (lists of dicts) and ``description`` (the whole
    ``gearc check --json`` document)."""

    def __init__(self, path: PathLike, case: Optional[str], sets: List[tuple]):
        self.path = os.fspath(path)
        self.case_requested = case
        self._sets = sets
        text, warning_text = _gearc.describe(self.path, case, sets)
        if warning_text:
            warnings.warn(warning_text, stacklevel=3)
        self.description: Dict[str, Any] = json.loads(text)

    @property
    def name(self) -> str:
        """The model's name."""
        return self.description["model"]

    @property
    def case(self) -> Optional[str]:
        """The case in force (the one asked for, else the model's default case)."""
        return self.description["case"]

    @property
    def cases(self) -> List[str]:
        """Every case the model file declares, in order."""
        return list(self.description["cases"])

    @property
    def parameters(self):
        """Every parameter after the case and ``set`` overrides: a DataFrame indexed by
        name with columns ``value`` (SI), ``unit`` and ``doc``."""
        import pandas as pd

        frame = pd.DataFrame(self.description["parameters"], columns=["name", "value", "unit", "doc"])
        return frame.set_index("name")

    @property
    def bodies(self) -> List[Dict[str, Any]]:
        """The rigid bodies (name, frame, mass kg, inertia kg*m^2, dofs, ...)."""
        return self.description["bodies"]

    @property
    def meshes(self) -> List[Dict[str, Any]]:
        """The gear meshes (name, gears, teeth, module m, stiffness N/m summary, ...)."""
        return self.description["meshes"]

    @property
    def bearings(self) -> List[Dict[str, Any]]:
        """The supports (name, body, anchor, stiffness N/m, clearance m, ...)."""
        return self.description["bearings"]

    @property
    def outputs(self) -> List[Dict[str, Any]]:
        """The output signals (name, unit, primary, expression)."""
        return self.description["outputs"]

    def simulate(
        self,
        t_end: Optional[float] = None,
        rate: Optional[float] = None,
        rtol: Optional[float] = None,
        atol: Optional[float] = None,
        init: str = "equilibrium",
    ) -> Run:
        """Simulate the model as ``gearc simulate`` does and return the :class:`Run`.

        ``t_end`` (s), ``rate`` (Hz), ``rtol`` and ``atol``: each one given wins over
        the model's ``simulation(...)`` block, which wins over gearc's defaults (3 s,
        10 kHz, 1e-4, 1e-7). ``init``: ``"equilibrium"`` (static equilibrium, the
        default) or ``"zero"``. The GIL is released while it integrates; Ctrl-C stops
        the run and raises ``KeyboardInterrupt``. A run that fails part-way raises
        :class:`SimulationError` with the partial run attached.
        """
        summary, columns, error, warning_text = _gearc.simulate(
            self.path, self.case_requested, self._sets, t_end, rate, rtol, atol, init
        )
        if warning_text:
            warnings.warn(warning_text, stacklevel=2)
        run = Run(json.loads(summary), columns, error)
        if error is not None:
            raise SimulationError(error, run)
        return run

    def modes(self) -> Dict[str, Any]:
        """Natural modes about the static equilibrium, as ``gearc modes --json``: a
        dict with ``coordinates`` and ``modes`` (frequency Hz, damping ratio, type,
        strain energy per element); see docs/modes.md. ``modes_frame`` gives the
        table."""
        return json.loads(_gearc.modes(self.path, self.case_requested, self._sets))

    def modes_frame(self):
        """The modes as a DataFrame, one row per mode (its scalar fields)."""
        import pandas as pd

        rows = [
            {k: v for k, v in m.items() if not isinstance(v, (list, dict))}
            for m in self.modes()["modes"]
        ]
        return pd.DataFrame(rows)

    def stability(self) -> Dict[str, Any]:
        """Floquet stability over one mesh-stiffness period, as
        ``gearc stability --json`` (multipliers, exponents in 1/s, verdict)."""
        return json.loads(_gearc.stability(self.path, self.case_requested, self._sets))

    def __repr__(self) -> str:
        return (
            f"<gearc.Model {self.name} ({self.path}), case {self.case}: "
            f"{len(self.bodies)} bodies, {len(self.meshes)} meshes, {len(self.outputs)} outputs>"
        )


def load(
    path: PathLike,
    case: Optional[str] = None,
    set: Optional[Mapping[str, Number]] = None,  # noqa: A002  (the CLI's --set)
) -> Model:
    """Load and check a model file, as ``gearc check`` does, and return a :class:`Model`.

    ``case``: a case the file declares (default: its default case, if any). ``set``:
    parameter overrides ``{"crack": 0.5, "sun_bearing.clearance": "0.05mm"}``; plain
    numbers are SI. A model the language or assembly rejects raises
    :class:`ModelError` with ``code``, ``message``, ``file``, ``line`` and ``column``.

    >>> model = gearc.load("models/uofa_stage2.gear", case="1", set={"crack": 0.5})
    >>> model.parameters.loc["crack", "value"]
    0.5
    """
    return Model(path, None if case is None else str(case), _sets(set))


def _param_arg(name: str, values: Any) -> str:
    """A ``--param`` argument: a range string as given (``"0:0.1:0.5"``), else a list
    of values."""
    if isinstance(values, str):
        return f"{name}={values}"
    if np.isscalar(values):
        values = [values]
    text = ",".join(v if isinstance(v, str) else repr(float(v)) for v in values)
    return f"{name}={text}"


def sweep(
    path: PathLike,
    params: Optional[Mapping[str, Any]] = None,
    cases: Optional[Sequence[Any]] = None,
    jobs: Optional[int] = None,
    out: Optional[PathLike] = None,
    set: Optional[Mapping[str, Number]] = None,  # noqa: A002
    outputs: Optional[Sequence[str]] = None,
    t_end: Optional[float] = None,
    rate: Optional[float] = None,
    rtol: Optional[float] = None,
    atol: Optional[float] = None,
):
    """Run a parameter sweep as ``gearc sweep`` does and return its results table.

    ``params``: ``{"crack": [0, 0.25, 0.5]}`` or ``{"crack": "0:0.05:0.5"}`` (an
    inclusive range). ``cases``: e.g. ``[1, 3, 8]`` (default: the model's default
    case). ``jobs``: workers (default: one per core). ``out``: the sweep's folder; a
    sweep into a folder that holds part of the same sweep runs only what is missing
    (resumable, like the CLI). Without ``out`` a temporary folder is used and removed.
    ``t_end`` (s), ``rate`` (Hz), ``rtol``, ``atol`` as in :meth:`Model.simulate`.

    Returns a DataFrame, one row per run (the ``results.parquet`` the sweep writes:
    key, case, parameters, settings, status as a category, error, steps, wall time,
    and ``<output>.<indicator>`` columns); units in ``.attrs["units"]``; the sweep's
    counts in ``.attrs["sweep"]``.
    """
    args: List[str] = []
    for name, values in (params or {}).items():
        args += ["--param", _param_arg(name, values)]
    if cases:
        args += ["--cases", ",".join(str(c) for c in cases)]
    for name, value in _sets(set):
        args += ["--set", f"{name}={value}"]
    if outputs:
        args += ["--outputs", ",".join(outputs)]
    for flag, value in (("--t-end", t_end), ("--rate", rate)):
        if value is not None:
            args += [flag, repr(float(value))]
    for flag, value in (("--rtol", rtol), ("--atol", atol)):
        if value is not None:
            args += [flag, repr(float(value))]
    if out is None:
        with tempfile.TemporaryDirectory(prefix="gearc-sweep-") as tmp:
            return _sweep_into(path, args, Path(tmp), jobs)
    return _sweep_into(path, args, Path(out), jobs)


def _sweep_into(path: PathLike, args: List[str], out: Path, jobs: Optional[int]):
    import pandas as pd

    report = json.loads(_gearc.sweep(os.fspath(path), args, os.fspath(out), jobs or 0))
    table = out / "results.parquet"
    if table.exists():
        frame = pd.read_parquet(table)
    else:
        frame = pd.DataFrame(columns=report["columns"])
    frame.attrs["units"] = dict(report["units"])
    frame.attrs["sweep"] = {k: report[k] for k in ("total", "skipped", "completed", "failed")}
    return frame
