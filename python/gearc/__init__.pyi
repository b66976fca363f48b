"""Type stubs of the gearc package (see gearc/__init__.py for the docstrings)."""

import os
from typing import Any, Dict, List, Mapping, Optional, Sequence, Union

import pandas
import pyarrow

PathLike = Union[str, os.PathLike[str]]
Number = Union[int, float, str]

SCHEMA: str

class ModelError(Exception):
    code: str
    message: str
    file: Optional[str]
    line: Optional[int]
    column: Optional[int]
    def __init__(
        self,
        code: str,
        message: str,
        file: Optional[str] = ...,
        line: Optional[int] = ...,
        column: Optional[int] = ...,
    ) -> None: ...

class SimulationError(Exception):
    message: str
    run: Run
    def __init__(self, message: str, run: Run) -> None: ...

class Run:
    summary: Dict[str, Any]
    error: Optional[str]
    outputs: pandas.DataFrame
    @property
    def units(self) -> Dict[str, str]: ...
    def to_arrow(self) -> pyarrow.Table: ...

class Model:
    path: str
    description: Dict[str, Any]
    @property
    def name(self) -> str: ...
    @property
    def case(self) -> Optional[str]: ...
    @property
    def cases(self) -> List[str]: ...
    @property
    def parameters(self) -> pandas.DataFrame: ...
    @property
    def bodies(self) -> List[Dict[str, Any]]: ...
    @property
    def meshes(self) -> List[Dict[str, Any]]: ...
    @property
    def bearings(self) -> List[Dict[str, Any]]: ...
    @property
    def outputs(self) -> List[Dict[str, Any]]: ...
    def simulate(
        self,
        t_end: Optional[float] = ...,
        rate: Optional[float] = ...,
        rtol: Optional[float] = ...,
        atol: Optional[float] = ...,
        init: str = ...,
    ) -> Run: ...
    def modes(self) -> Dict[str, Any]: ...
    def modes_frame(self) -> pandas.DataFrame: ...
    def stability(self) -> Dict[str, Any]: ...

def load(
    path: PathLike, case: Optional[str] = ..., set: Optional[Mapping[str, Number]] = ...
) -> Model: ...
def sweep(
    path: PathLike,
    params: Optional[Mapping[str, Any]] = ...,
    cases: Optional[Sequence[Any]] = ...,
    jobs: Optional[int] = ...,
    out: Optional[PathLike] = ...,
    set: Optional[Mapping[str, Number]] = ...,
    outputs: Optional[Sequence[str]] = ...,
    t_end: Optional[float] = ...,
    rate: Optional[float] = ...,
    rtol: Optional[float] = ...,
    atol: Optional[float] = ...,
) -> pandas.DataFrame: ...
