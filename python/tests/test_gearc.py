"""The Python package against the gearc command line: the same model and settings give
the same numbers; model errors carry their place; the Arrow and Parquet files read back
in pyarrow and pandas with every column and unit."""

import json
import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.feather as feather
import pyarrow.parquet as pq
import pytest

import gearc

ROOT = Path(__file__).resolve().parents[2]
MODEL = ROOT / "models" / "uofa_stage2.gear"
GEARC = os.environ.get("GEARC", str(ROOT / "target" / "debug" / "gearc"))
T_END = 0.02


def cli(*args, check=True):
    """Runs the gearc binary from the repository root."""
    p = subprocess.run([GEARC, *map(str, args)], cwd=ROOT, capture_output=True, text=True)
    if check:
        assert p.returncode == 0, p.stderr
    return p


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory):
    """`gearc simulate` of case 1 at 50 % crack, its folder."""
    out = tmp_path_factory.mktemp("cli") / "c1"
    cli("simulate", MODEL, "--case", "1", "--set", "crack=0.5", "--t-end", T_END,
        "--no-plots", "--quiet", "-o", out)
    return out


@pytest.fixture(scope="module")
def py_run():
    return gearc.load(MODEL, case="1", set={"crack": 0.5}).simulate(t_end=T_END)


def test_load_describes_the_model_with_units():
    model = gearc.load(MODEL, case="3", set={"crack": 0.25})
    assert model.case == "3"
    assert model.cases == [str(i) for i in range(1, 9)]
    assert len(model.bodies) == 7
    assert model.parameters.loc["crack", "value"] == 0.25
    assert model.parameters.loc["crack", "unit"] == "1"
    assert "x_signal" in [o["name"] for o in model.outputs]
    assert model.description["schema"] == gearc.SCHEMA
    assert all(m["teeth"][0] > 0 for m in model.meshes)


def test_a_model_error_raises_with_its_place(tmp_path):
    bad = tmp_path / "bad.gear"
    bad.write_text("param m = 2 kg\nbody b(mass = m, inertia = q, dofs = [x])\n")
    with pytest.raises(gearc.ModelError) as info:
        gearc.load(bad)
    e = info.value
    assert e.code.startswith("E0"), e.code
    assert e.file.endswith("bad.gear")
    assert e.line == 2
    assert e.column is not None and e.column > 1
    assert e.message
    cli_json = json.loads(cli("check", bad, "--json", check=False).stdout)
    assert cli_json["schema"] == gearc.SCHEMA
    assert cli_json["error"]["code"] == e.code
    assert (cli_json["error"]["line"], cli_json["error"]["column"]) == (e.line, e.column)


def test_an_unknown_case_is_a_model_error():
    with pytest.raises(gearc.ModelError) as info:
        gearc.load(MODEL, case="99")
    assert info.value.code == "E0111"


def test_simulate_equals_the_cli(cli_run, py_run):
    csv = pd.read_csv(cli_run / "outputs.csv")
    names = [c.split(" [")[0] for c in csv.columns]
    assert ["time"] + list(py_run.outputs.columns) == names
    np.testing.assert_array_equal(py_run.outputs.index.to_numpy(), csv.iloc[:, 0].to_numpy())
    for i, name in enumerate(names[1:], start=1):
        np.testing.assert_array_equal(py_run.outputs[name].to_numpy(), csv.iloc[:, i].to_numpy(),
                                      err_msg=name)
    summary = json.loads((cli_run / "summary.json").read_text())
    for ours, theirs in zip(py_run.summary["outputs"], summary["outputs"]):
        assert ours["name"] == theirs["name"]
        assert ours["indicators"] == theirs["indicators"]
        assert ours["fm_amplitude"] == theirs["fm_amplitude"]
    for key in ("t_end", "rate", "rtol", "atol", "case", "parameters", "mesh_frequency"):
        assert py_run.summary[key] == summary[key], key
    assert py_run.summary["stats"]["solver"] == summary["stats"]["solver"]


def test_units_are_in_the_frame_and_the_arrow_table(cli_run, py_run):
    units = py_run.outputs.attrs["units"]
    assert units["time"] == "s" and units["x_signal"] == "m"
    ours = py_run.to_arrow()
    theirs = feather.read_table(cli_run / "outputs.arrow")
    assert ours.schema.equals(theirs.schema, check_metadata=True)
    assert ours.equals(theirs)


def test_run_files_read_back_in_pyarrow_and_pandas(cli_run):
    arrow = feather.read_table(cli_run / "outputs.arrow")
    parquet = pq.read_table(cli_run / "outputs.parquet")
    assert parquet.schema.names == arrow.schema.names
    for a, p in zip(arrow.schema, parquet.schema):
        assert p.type == pa.float64() and a.type == pa.float64()
        assert p.metadata[b"unit"] == a.metadata[b"unit"] != b""
    assert parquet.equals(arrow)
    frame = pd.read_parquet(cli_run / "outputs.parquet")
    assert list(frame.columns) == arrow.schema.names
    assert len(frame) == round(T_END * 10_000) + 1


def check_results_table(path, reader):
    table = reader(path)
    schema = table.schema
    names = schema.names
    for c in ("key", "case", "crack", "rtol", "status", "error", "steps", "wall_time",
              "x_signal.rms", "x_signal.kurtosis", "x_signal.fm_amp"):
        assert c in names, (c, names)
    unit = lambda c: schema.field(c).metadata[b"unit"].decode()
    assert schema.field("key").type == pa.string()
    assert schema.field("case").type == pa.string()
    assert schema.field("error").type == pa.string()
    assert pa.types.is_dictionary(schema.field("status").type)
    assert schema.field("x_signal.rms").type == pa.float64()
    assert unit("x_signal.rms") == "m"
    assert unit("x_signal.kurtosis") == "1"
    assert unit("crack") == "1"
    assert unit("t_end") == "s"
    return table


def test_sweep_returns_the_table_and_resumes(tmp_path):
    out = tmp_path / "sweep"
    frame = gearc.sweep(MODEL, params={"crack": [0, 0.5]}, cases=[1], t_end=T_END, out=out, jobs=2)
    assert frame.attrs["sweep"] == {"total": 2, "skipped": 0, "completed": 2, "failed": 0}
    assert list(frame["status"].astype(str)) == ["ok", "ok"]
    assert isinstance(frame["status"].dtype, pd.CategoricalDtype)
    assert list(frame["case"]) == ["1", "1"]
    assert frame["error"].isna().all()
    assert frame.attrs["units"]["x_signal.rms"] == "m"
    arrow = check_results_table(out / "results.arrow", feather.read_table)
    parquet = check_results_table(out / "results.parquet", pq.read_table)
    # The same table in both formats. The gear condition indicators are NaN here (a
    # record shorter than one carrier revolution), and NaN != NaN for Table.equals, so
    # the values are compared with NaN positions matching.
    assert parquet.schema.equals(arrow.schema)
    pd.testing.assert_frame_equal(parquet.to_pandas(), arrow.to_pandas())
    assert parquet.column("x_signal.fm4").to_pandas().isna().all()
    again = gearc.sweep(MODEL, params={"crack": [0, 0.5]}, cases=[1], t_end=T_END, out=out)
    assert again.attrs["sweep"]["skipped"] == 2 and again.attrs["sweep"]["completed"] == 0
    pd.testing.assert_frame_equal(again, frame)


def test_sweep_equals_the_cli(tmp_path):
    ours = gearc.sweep(MODEL, params={"crack": [0.25]}, cases=[1, 3], t_end=T_END)
    out = tmp_path / "cli"
    cli("sweep", MODEL, "--param", "crack=0.25", "--cases", "1,3", "--t-end", T_END, "-o", out,
        "--quiet")
    theirs = pd.read_parquet(out / "results.parquet")
    assert list(ours.columns) == list(theirs.columns)
    # Rows are in the order the runs finished: compare them by key.
    ours = ours.sort_values("key", ignore_index=True)
    theirs = theirs.sort_values("key", ignore_index=True)
    assert list(ours["key"]) == list(theirs["key"])
    measured = [c for c in ours.columns if "." in c] + ["steps"]
    pd.testing.assert_frame_equal(ours[measured], theirs[measured])


def test_modes_equal_the_cli():
    ours = gearc.load(MODEL).modes()
    theirs = json.loads(cli("modes", MODEL, "--json", "-o", ROOT / "target" / "py-modes").stdout)
    assert ours == theirs
    assert ours["schema"] == gearc.SCHEMA
    frame = gearc.load(MODEL).modes_frame()
    assert len(frame) == len(ours["modes"]) > 0


def test_ctrl_c_stops_a_run_cleanly():
    model = gearc.load(MODEL)
    timer = threading.Timer(1.0, lambda: os.kill(os.getpid(), signal.SIGINT))
    started = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        model.simulate(t_end=30.0)
    elapsed = time.monotonic() - started
    timer.cancel()
    # A 30 s run takes minutes; the interrupt stops it between two solver steps.
    assert elapsed < 10.0, elapsed
    # The package still works afterwards.
    assert len(model.simulate(t_end=0.001).outputs) == 11


def test_help_documents_the_api():
    assert "ModelError" in gearc.load.__doc__
    assert "GIL" in gearc.Model.simulate.__doc__
    assert "resumable" in gearc.sweep.__doc__
