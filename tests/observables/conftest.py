"""Hand-built event tables with exactly known observables."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

D = 4e-3  # outlet width (m)
XC = 0.025  # outlet centre (m)
DT = 1e-5  # s
d = 1e-3  # particle diameter (m)


def make_attrs(**extra):
    attrs = {
        "dt": DT,
        "dump_interval": 10,
        "precision": 15,
        "sample_every": 1,
        "first_step": 0,
        "last_step": 10000,
        "n_frames": 1001,
        "gravity": 9.81,
        "geometry": {"outlet_width": D, "outlet_center_x": XC, "base_z": 0.0,
                     "silo_width": 0.05, "depth": 1.1e-3},
        "material": {"diameter": d, "density": 2500.0, "friction": 0.5},
        "inputs": ["synthetic"],
    }
    attrs.update(extra)
    return attrs


def begin_table(rows):
    """rows: (step, i, j, cx, cz, flags)."""
    df = pd.DataFrame(rows, columns=["step", "i", "j", "cx", "cz", "flags"])
    df["time"] = df["step"] * DT
    df["cy"] = 0.5e-3
    df["overlap"] = 1e-7
    df["vn"] = 0.1
    return df.astype({"step": np.int64, "i": np.int64, "j": np.int64, "flags": np.int64})


def frames_table(first=0, last=10000, interval=10):
    steps = np.arange(first, last + 1, interval, dtype=np.int64)
    return pd.DataFrame({"step": steps, "time": steps * DT, "natoms": 100, "ncontacts": 0,
                         "kinetic_energy": 1e-6, "gap": 0})


def flow_table(rows):
    df = pd.DataFrame(rows, columns=["step", "kind", "source"])
    df["time"] = df["step"] * DT
    return df


@pytest.fixture
def scripted():
    """A run: frames every 10 steps over 0..10000, one clog [3000, 5000)."""
    inside = (XC, 1e-3)  # a contact point inside the D x D window
    outside = (XC + D, 1e-3)
    rows = [
        (100, 1, 2, *inside, 0),
        (150, 1, 3, *inside, 0),
        (150, 4, 5, *inside, 0),  # simultaneous with the previous one
        (400, 2, 3, *outside, 0),  # outside the window
        (3500, 1, 2, *inside, 0),  # in the clog
        (6000, 1, 4, *inside, 0),
        (7000, 6, 7, *inside, 2),  # flagged: a particle entered the dumped set
        (9000, 2, 5, *inside, 1),  # after a gap: counted
    ]
    tables = {
        "contact_begin": begin_table(rows),
        "frames": frames_table(),
        "flow": flow_table([(3000, "clog_start", "trajectory"),
                            (5000, "arch_removal", "sidecar"),
                            (5020, "clog_end", "trajectory")]),
    }
    return tables, make_attrs()
