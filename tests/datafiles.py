"""Named paths of the bundled fixtures (MDAnalysis style): import them, never hard-code paths.

Every fixture is a REAL LIGGGHTS 3.8 run of the bundled deck made by
``collisio simulate``; ``fixtures/README.md`` gives the exact command of each.
Both runs: W = 20 d, H = 40 d, depth 1.1 d, d = 1 mm, mu = 0.5, dt = 1e-5 s,
630 grains, serial.  The trajectory dump holds EVERY step of the recorded
stretch for the grains inside the record region ``|x - W/2| < D/2 + 1.5 d``,
``base_z - 2 d <= z <= base_z + D + 1.5 d`` (``run.json`` has the exact bounds),
positions at ``%.15g``, other floats at ``%.10g``, sorted by id.
"""

from __future__ import annotations

from pathlib import Path

FIXTURES = Path(__file__).resolve().parent.parent / "fixtures"

# --------------------------------------------------------------- D = 3 d, clogs
#: Run folder of the D = 3 d run whose recorded stretch holds a clog and its arch removal.
D3_CLOG_RUN = FIXTURES / "silo_D3_clog"
#: Its sidecar (geometry, dt, dump intervals, stages, the clog log with the removal step).
D3_CLOG_SIDECAR = D3_CLOG_RUN / "run.json"
#: Every-step region dump, steps 157500..166000 (8501 frames): the outlet region at rest
#: (the previous removal, at step 152000, did not restart the flow), the clog detected at
#: step 162000, the arch (4 grains) removed between 162000 and 162001, and the flow resuming
#: (grains leave through the outlet until the end).
D3_CLOG_TRAJ = D3_CLOG_RUN / "traj.dump.gz"
#: LIGGGHTS's own contact list (dump local of compute pair/gran/local), steps
#: 157500..159000 (1501 frames), filtered to the pairs whose two grains are
#: both in the trajectory frame of that step.
D3_CLOG_CONTACTS = D3_CLOG_RUN / "contacts.dump.gz"
#: Whole-silo dump every 10000 steps from the opening (step 58000) to the end (630 grains).
D3_CLOG_SPARSE = D3_CLOG_RUN / "sparse.dump.gz"
#: Force of the side walls on each grain (f_force_wxlo/wxhi, N), every 10000 steps.
D3_CLOG_WALLS = D3_CLOG_RUN / "walls.dump.gz"
#: Kinetic-energy series: step natoms ke_translational ke_rotational n_below_base, every 100.
D3_CLOG_ENERGY = D3_CLOG_RUN / "energy.txt"
#: Clog log written by the deck: detected_step ke_translational n_moved z_lowest_in_outlet.
D3_CLOG_LOG = D3_CLOG_RUN / "clogs.txt"

# --------------------------------------------------------------- D = 6 d, flows
#: Run folder of the D = 6 d run that flows without clogging.
D6_FLOW_RUN = FIXTURES / "silo_D6_flow"
#: Its sidecar.
D6_FLOW_SIDECAR = D6_FLOW_RUN / "run.json"
#: Every-step region dump, steps 119000..120500 (1501 frames), steady discharge.
D6_FLOW_TRAJ = D6_FLOW_RUN / "traj.dump.gz"
#: LIGGGHTS's own contact list, steps 119000..119500 (501 frames), filtered as for D = 3 d.
D6_FLOW_CONTACTS = D6_FLOW_RUN / "contacts.dump.gz"
#: Whole-silo dump every 10000 steps from the opening (step 59000) to the end.
D6_FLOW_SPARSE = D6_FLOW_RUN / "sparse.dump.gz"
#: Side-wall forces on each grain, every 10000 steps.
D6_FLOW_WALLS = D6_FLOW_RUN / "walls.dump.gz"
#: Kinetic-energy series, every 100 steps.
D6_FLOW_ENERGY = D6_FLOW_RUN / "energy.txt"
#: Clog log (header only: this run never clogs).
D6_FLOW_LOG = D6_FLOW_RUN / "clogs.txt"

#: All fixture runs by name.
RUNS: dict[str, Path] = {"D3_clog": D3_CLOG_RUN, "D6_flow": D6_FLOW_RUN}

# ------------------------------------------------------------ LAMMPS-made dumps
#: Small dumps written by LAMMPS 2025.7.22 (PyPI ``lammps[mpi]``, serial) from
#: ``fixtures/lammps_features/in.features``, one per dump feature: ``si_units_time``
#: (ITEM: UNITS si and ITEM: TIME), ``element`` (a text column), ``scaled`` (xs.. and xsu..
#: with ix iy iz), ``unwrapped`` (xu.. with image flags), ``logsteps`` (logfreq(1,9,10)),
#: ``one_frame``, ``triclinic`` (tilt xy = 3 mm), ``general`` (BOX BOUNDS abc origin),
#: ``real`` (units real, argon) and ``lj`` (units lj).  Rerunning the deck gives the same bytes.
LAMMPS_FEATURES = FIXTURES / "lammps_features"
#: The deck of the LAMMPS vibrated bed (pair granular + pair tracker); run at test time.
LAMMPS_BED_DECK = FIXTURES / "lammps_bed" / "in.bed"
