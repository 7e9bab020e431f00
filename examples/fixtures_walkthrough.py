# %% [markdown]
# # collisio from Python: the bundled fixtures, step by step
#
# A notebook-style script (cells marked ``# %%``; open it in Jupyter/VS Code as a
# notebook, or run it: ``python examples/fixtures_walkthrough.py [OUT_DIR]``).
# It uses the library API only, on the two real LIGGGHTS runs in ``fixtures/``:
#
# 1. look at a dump, 2. extract its collision events into an event store,
# 3. project observables (and again with another window, without re-reading the
# dumps), 4. stack the two runs and fit Table I, 5. draw the Figs. 4-7 analogues.
#
# Units are SI everywhere; the figures show D in particle diameters d.

# %%
from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from collisio.observables import Window, analyze, combine, summary
from collisio.readers import open_dump
from collisio.report.fitcurves import format_table1, table1_rows
from collisio.report.plots import save_figures
from collisio.report.summary import format_summary_table
from collisio.store import EventStore
from collisio.workflows import extraction

REPO = Path(__file__).resolve().parents[1]
RUNS = {"D = 3 d (clogs)": REPO / "fixtures" / "silo_D3_clog",
        "D = 6 d (flows)": REPO / "fixtures" / "silo_D6_flow"}
OUT = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="collisio-"))
OUT.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## 1. A dump: lazy, indexable, in timestep order

# %%
traj = open_dump(RUNS["D = 6 d (flows)"] / "traj.dump.gz")
first = traj[0]
print(f"{len(traj)} frames, steps {traj.steps[0]}..{traj.steps[-1]} every {traj.step_interval}, "
      f"{traj.precision} significant digits, {first.natoms} grains in the first frame")
print("columns:", " ".join(traj.columns))

# %% [markdown]
# ## 2. Events: every collision of every frame, into a resumable store
#
# Geometry, material and dt come from each run's ``run.json``.  Running this cell
# again processes no frame twice (the store resumes where it stopped).

# %%
stores = {}
for label, run in RUNS.items():
    store_dir = OUT / run.name / "events"
    result = extraction.run([run / "traj.dump.gz"], store_dir)
    stores[label] = store_dir
    print(f"{label}: {result['frames']} frames extracted, {result['skipped']} already stored")

# %% [markdown]
# ## 3. Observables of one run, and the same events seen through another window

# %%
with EventStore.open(stores["D = 6 d (flows)"]) as st:
    ds = analyze(st)  # the paper's D x D window on the outlet
    tall = analyze(st, window=Window(height=2 * 6e-3))  # 2D high: replays the events only
print(format_summary_table(summary(ds)))
print(f"collisions: {int(ds['collisions_in_window'])} in the D x D window, "
      f"{int(tall['collisions_in_window'])} in a D x 2D window")
ds.to_netcdf(OUT / "silo_D6_flow.nc")  # plain xarray.open_dataset reads it back

# %% [markdown]
# ## 4. Stack the runs along D, μ, dt and fit Table I
#
# With two outlet widths Eq. 12 (three parameters) cannot be fitted: the rows
# say so instead of extrapolating.  A campaign over the paper's grid fills them.

# %%
runs = []
for store_dir in stores.values():
    with EventStore.open(store_dir) as st:
        runs.append(analyze(st))
sweep = combine(runs)
table = sweep[["gamma_per_s", "phi", "gamma_star_per_s_mm2"]].squeeze().to_dataframe()
print(table[["gamma_per_s", "phi", "gamma_star_per_s_mm2"]])
print(format_table1(table1_rows(sweep)))

# %% [markdown]
# ## 5. Figures 4-7 (PNG; pass ``formats=("pdf",)`` for vector files)

# %%
for path in save_figures(sweep, OUT / "figures", dpi=80):
    print("wrote", path)
