"""gearc from Python, in one page: run it (`python examples/python/quickstart.py` from
the repository root, after `bash scripts/python_install.sh`) or paste it into a notebook.

It loads the thesis model (models/uofa_stage2.gear: the second stage of the University
of Alberta planetary gearbox), simulates Case 1 with a healthy sun tooth and with a
50 % crack, plots the x_signal and its spectrum, runs a small crack sweep and plots a
trend. The figures go into out/quickstart/ (PNG).
"""

import os
import sys
from pathlib import Path

import matplotlib

if not os.environ.get("DISPLAY") and "ipykernel" not in sys.modules:
    matplotlib.use("Agg")  # headless: write files, open no window
import matplotlib.pyplot as plt
import numpy as np

import gearc

ROOT = Path(__file__).resolve().parents[2]
MODEL = ROOT / "models" / "uofa_stage2.gear"
OUT = ROOT / "out" / "quickstart"
T_END = float(os.environ.get("QUICKSTART_T_END", "0.5"))  # s; the thesis runs 3 s
OUT.mkdir(parents=True, exist_ok=True)

model = gearc.load(MODEL, case="1")
print(model)
print(model.parameters.loc[["crack", "crack_angle"]])

runs = {crack: gearc.load(MODEL, case="1", set={"crack": crack}).simulate(t_end=T_END)
        for crack in (0.0, 0.5)}
unit = runs[0.0].outputs.attrs["units"]["x_signal"]

fig, (ax_t, ax_f) = plt.subplots(2, 1, figsize=(9, 7))
for crack, run in runs.items():
    x = run.outputs["x_signal"]
    ax_t.plot(x.index, x.to_numpy(), lw=0.6, label=f"crack {crack:.0%}")
    rate = run.summary["rate"]
    window = np.hanning(len(x))
    amplitude = 2 * np.abs(np.fft.rfft((x.to_numpy() - x.mean()) * window)) / window.sum()
    freq = np.fft.rfftfreq(len(x), 1 / rate)
    ax_f.plot(freq, amplitude, lw=0.6, label=f"crack {crack:.0%}")
    s = next(o for o in run.summary["outputs"] if o["name"] == "x_signal")
    print(f"crack {crack:.0%}: RMS {s['indicators']['rms']:.4e} {unit}, "
          f"kurtosis {s['indicators']['kurtosis']:.3f}")
fm = runs[0.0].summary["mesh_frequency"]
ax_t.set(xlabel="time [s]", ylabel=f"x_signal [{unit}]", title="Case 1: x_signal")
ax_f.set(xlabel="frequency [Hz]", ylabel=f"amplitude [{unit}]", xlim=(0, 6.5 * fm),
         title=f"spectrum (Hann), f_m = {fm:.1f} Hz")
for ax in (ax_t, ax_f):
    ax.legend()
fig.tight_layout()
fig.savefig(OUT / "x_signal.png", dpi=120)

table = gearc.sweep(MODEL, params={"crack": [0, 0.1, 0.2, 0.3, 0.4, 0.5]}, cases=[1],
                    t_end=min(T_END, 0.3), out=OUT / "sweep")
print(table[["key", "status", "x_signal.rms", "x_signal.kurtosis"]])
fig, ax = plt.subplots(figsize=(6, 4))
ax.plot(table["crack"], table["x_signal.rms"], "o-")
ax.set(xlabel="crack level [1]", ylabel=f"RMS of x_signal [{table.attrs['units']['x_signal.rms']}]",
       title="Case 1: RMS against crack")
fig.tight_layout()
fig.savefig(OUT / "trend.png", dpi=120)
print(f"figures in {OUT}")
