"""The real LIGGGHTS on a tiny silo: the protocol's physics and the run folder's contents.

One run (~40k steps, 151 grains, a few seconds) is shared by the module.  The
dumps are parsed with a few lines of plain Python here on purpose: the real
reader lives in ``collisio.readers`` and must not be what validates the deck.
"""

from __future__ import annotations

import gzip
import importlib
import json
from pathlib import Path

import numpy as np
import pytest

from collisio.decks.params import SiloParams
from collisio.decks.simulate import Progress, simulate
from collisio.errors import SimulationError
from collisio.sidecar import load_sidecar, validate_sidecar

pytestmark = pytest.mark.liggghts

# the module, not the function that collisio.decks re-exports under the same name
simulate_module = importlib.import_module("collisio.decks.simulate")

TINY = SiloParams(
    outlet_width_d=4.0, silo_width_d=12.0, silo_height_d=24.0, fill_fraction=0.5,
    fill_slab_d=6.0, fill_batch_steps=2500, flow_steps=10_000, record_steps=1000,
    contacts=True, contact_steps=500, sparse_every=250, energy_every=50, check_every=500, seed=3,
)


def _frames(path: Path) -> list[tuple[int, list[list[str]]]]:
    """(step, rows) of a LAMMPS text dump, gzip or not; plain Python on purpose."""
    opener = gzip.open if path.suffix == ".gz" else open
    out: list[tuple[int, list[list[str]]]] = []
    mode = ""
    with opener(path, "rt") as fh:
        for line in fh:
            if line.startswith("ITEM: TIMESTEP"):
                mode = "step"
            elif line.startswith(("ITEM: ATOMS", "ITEM: ENTRIES")):
                mode = "data"
            elif line.startswith("ITEM:"):
                mode = "skip"
            elif mode == "step":
                out.append((int(line), []))
                mode = "skip"
            elif mode == "data":
                out[-1][1].append(line.split())
    return out


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory, liggghts_bin: str):
    out = tmp_path_factory.mktemp("tiny") / "run"
    reports: list[Progress] = []
    path = simulate(TINY, out, progress=reports.append, liggghts=liggghts_bin)
    info = json.loads(path.read_text())
    energy = np.loadtxt(out / "energy.txt", comments="#")
    return {"dir": out, "sidecar": path, "info": info, "energy": energy, "reports": reports}


def test_sidecar_is_complete(run) -> None:
    info = load_sidecar(run["sidecar"])
    validate_sidecar(info)
    g, m = info["geometry"], info["material"]
    assert g["outlet_width"] == pytest.approx(4e-3, rel=1e-15)
    assert g["outlet_center_x"] == pytest.approx(6e-3, rel=1e-15)
    assert g["base_z"] == 0.0 and g["removal_depth"] == pytest.approx(4e-3, rel=1e-15)
    assert g["periodic"] == [False, False, True]
    assert (m["youngs_modulus"], m["poisson_ratio"], m["restitution"], m["friction"]) == (
        5e6, 0.45, 0.3, 0.5)
    assert info["dt"] == 1e-5 and info["n_particles"] == TINY.n_total == 151
    assert "LIGGGHTS-PUBLIC 3.8" in info["liggghts"]["version"]
    assert info["liggghts"]["command"][-4:] == ["-in", "in.silo", "-log", "log.liggghts"]
    assert info["parameters"] == TINY.to_dict()
    for key in ("trajectory", "sparse", "contacts", "walls", "energy"):
        for name in info["dumps"][key]["files"]:
            assert (run["dir"] / name).is_file(), name  # relative to the run folder
    st = info["stages"]
    assert st["open_step"] == st["settle_step"]
    assert st["record_start_step"] == st["open_step"] + TINY.flow_steps
    assert st["record_end_step"] == st["record_start_step"] + TINY.record_steps
    assert not (run["dir"] / "screen.txt").exists()
    stages = info["timing"]["stages"]
    assert stages["record"]["steps"] == TINY.record_steps
    assert stages["flow"]["steps"] == TINY.flow_steps
    assert stages["fill"]["steps"] == len(TINY.batches) * TINY.fill_batch_steps
    cpu = [stages[k]["cpu_seconds"] for k in ("fill", "settle", "flow", "record")]
    assert all(c is not None and c >= 0 for c in cpu)
    assert sum(cpu) <= info["timing"]["cpu_seconds"] + 0.05


def test_grain_number_is_conserved_through_reintroduction(run) -> None:
    info, e = run["info"], run["energy"]
    fill_end = info["stages"]["fill_end_step"]
    assert set(e[e[:, 0] >= fill_end, 1].astype(int)) == {151}
    frames = _frames(run["dir"] / "sparse.dump.gz")
    assert len(frames) >= 40
    ids0 = {r[0] for r in frames[0][1]}
    assert len(ids0) == 151
    assert all({r[0] for r in rows} == ids0 for _, rows in frames)
    # Re-introduction happened: a grain seen below the base later falls from above the pile.
    pile_top = max(float(r[4]) for r in frames[0][1])
    below: set[str] = set()
    wrapped = set()
    for _, rows in frames:
        for r in rows:
            if r[0] in below and float(r[4]) > pile_top + 1e-3:
                wrapped.add(r[0])
        below |= {r[0] for r in rows if float(r[4]) < 0.0}
    assert below, "no grain left through the outlet"
    assert wrapped, "no grain was re-introduced at the top"


def test_exit_counter_equals_the_wraps_seen_in_the_sparse_dump(run) -> None:
    """``n_exited`` (minus the z image-flag sum) counts every re-introduction, exactly."""
    e, info = run["energy"], run["info"]
    assert info["dumps"]["energy"]["columns"][-1] == "n_exited"
    n_exit = dict(zip(e[:, 0].astype(int), e[:, 5].astype(int), strict=True))
    assert np.all(np.diff(e[:, 5]) >= 0)
    assert n_exit[info["stages"]["open_step"]] == 0
    frames = _frames(run["dir"] / "sparse.dump.gz")
    (_, _), (_, _), (zlo, zhi) = info["geometry"]["box"]
    height = zhi - zlo
    checked = 0
    for (s0, rows0), (s1, rows1) in zip(frames, frames[1:], strict=False):
        z0 = {r[0]: float(r[4]) for r in rows0}
        wraps = sum(float(r[4]) - z0[r[0]] > height / 2 for r in rows1)
        assert n_exit[s1] - n_exit[s0] == wraps, (s0, s1)
        checked += wraps
    assert checked >= 10


def test_grains_leave_only_after_the_outlet_opens(run) -> None:
    e, open_step = run["energy"], run["info"]["stages"]["open_step"]
    before, after = e[e[:, 0] <= open_step], e[e[:, 0] > open_step]
    assert len(before) > 100 and np.all(before[:, 4] == 0)
    assert np.count_nonzero(after[:, 4]) > 10


def test_grains_cross_the_base_only_through_the_outlet(run) -> None:
    """Every downward crossing of z = base_z between consecutive frames is inside the outlet."""
    g = run["info"]["geometry"]
    frames = _frames(run["dir"] / "traj.dump.gz")
    prev: dict[str, tuple[float, float]] = {}
    crossings = []
    for _, rows in frames:
        cur = {r[0]: (float(r[2]), float(r[4])) for r in rows}
        for pid, (x, z) in cur.items():
            if pid in prev and prev[pid][1] >= g["base_z"] > z:
                crossings.append(x)
        prev = cur
    assert len(crossings) >= 3
    offsets = np.abs(np.array(crossings) - g["outlet_center_x"])
    # a grain centre passes the hole only where the grain fits, |x - xc| < D/2 - r, give or
    # take the overlap of a contact with the outlet's edge (< 20 um)
    assert offsets.max() < g["outlet_width"] / 2 - 0.5e-3 + 2e-5


def test_settle_criterion_met_before_opening(run) -> None:
    e, st = run["energy"], run["info"]["stages"]
    at_open = e[e[:, 0] == st["open_step"]]
    assert at_open.shape[0] == 1
    assert at_open[0, 2] <= 1e-10
    assert st["settle_kinetic_energy"] <= 1e-10
    assert st["settle_kinetic_energy"] == pytest.approx(at_open[0, 2], rel=1e-5)
    # the fill really was granular motion that had to settle
    assert e[e[:, 0] <= st["fill_end_step"], 2].max() > 1e-6


def test_dump_holds_every_step_of_the_recorded_stretch(run) -> None:
    info = run["info"]
    d = info["dumps"]["trajectory"]
    frames = _frames(run["dir"] / d["files"][0])
    steps = [s for s, _ in frames]
    assert steps == list(range(d["first_step"], d["last_step"] + 1))
    assert len(steps) == TINY.record_steps + 1
    (xlo, xhi), _, (zlo, zhi) = d["region"]
    for _, rows in frames[::50]:
        ids = [int(r[0]) for r in rows]
        assert ids == sorted(ids) and rows
        for r in rows:
            x, z = float(r[2]), float(r[4])
            assert xlo <= x <= xhi and zlo <= z <= zhi
            assert len(r) == 15
    # >= 12 significant digits in the positions (not %g's 6)
    digits = [len(v.lstrip("-").split("e")[0].replace(".", "").lstrip("0"))
              for _, rows in frames[:20] for r in rows for v in r[2:5]]
    assert np.median(digits) >= 13


def test_contact_list_equals_the_overlaps_of_the_dumped_positions(run) -> None:
    """LIGGGHTS's own contacts vs a brute-force O(N^2) rebuild from the dumped positions."""
    traj = dict(_frames(run["dir"] / "traj.dump.gz"))
    contacts = _frames(run["dir"] / "contacts.dump.gz")
    c = run["info"]["dumps"]["contacts"]
    assert [s for s, _ in contacts] == list(range(c["first_step"], c["last_step"] + 1))
    n_pairs = 0
    for step, rows in contacts:
        a = np.array(traj[step], dtype=float)
        ids, x, rad = a[:, 0].astype(int), a[:, 2:5], a[:, 14]
        dist = np.sqrt(((x[:, None, :] - x[None, :, :]) ** 2).sum(-1))
        overlap = rad[:, None] + rad[None, :] - dist
        ii, jj = np.nonzero(np.triu(overlap > 0, 1))
        brute = {(ids[i], ids[j]): overlap[i, j] for i, j in zip(ii, jj, strict=True)}
        lig = {}
        for r in rows:
            i, j = sorted((int(float(r[6])), int(float(r[7]))))
            lig[(i, j)] = float(r[12])
        assert set(lig) == set(brute), step
        for key, delta in lig.items():
            assert delta == pytest.approx(brute[key], abs=1e-12)
        n_pairs += len(lig)
    assert n_pairs > 500
    assert c["rows"] == n_pairs


@pytest.mark.parametrize("key", ["sparse", "walls"])
def test_sparse_dumps_hold_every_grain_at_the_stated_steps(run, key) -> None:
    d = run["info"]["dumps"][key]
    frames = _frames(run["dir"] / d["files"][0])
    assert [s for s, _ in frames] == list(range(d["first_step"], d["last_step"] + 1,
                                                d["interval"]))
    assert d["first_step"] >= run["info"]["stages"]["open_step"]
    assert all(len(rows) == 151 and len(rows[0]) == len(d["columns"]) for _, rows in frames)
    if key == "walls":
        # grains touching the wall x = 0 are pushed in +x, those on x = W in -x (a grain
        # leaving the wall fast may feel a small attractive viscous force: Hertz damping
        # without LIGGGHTS's limitForce, as in the paper's model)
        f = np.array([r for _, rows in frames for r in rows], dtype=float)
        lo, hi = f[:, 4] != 0, f[:, 7] != 0
        assert lo.sum() > 20 and hi.sum() > 20
        assert np.mean(f[lo, 4] > 0) > 0.8 and np.mean(f[hi, 7] < 0) > 0.8
        assert f[lo, 4].sum() > 0 and f[hi, 7].sum() < 0
        assert np.all(f[lo, 1] < 0.5e-3 + 1e-5) and np.all(f[hi, 1] > 11.5e-3 - 1e-5)


def test_progress_reports_every_stage_in_order(run) -> None:
    reports: list[Progress] = run["reports"]
    stages = []
    for r in reports:
        if not stages or stages[-1] != r.stage:
            stages.append(r.stage)
    assert stages[0] in {"setup", "fill"}
    assert [s for s in stages if s != "setup"] == ["fill", "settle", "flow", "record", "done"]
    steps = [r.step for r in reports]
    assert steps == sorted(steps) and steps[-1] == run["info"]["stages"]["record_end_step"]


def test_clog_log_matches_sidecar(run) -> None:
    info = run["info"]
    lines = [ln for ln in (run["dir"] / "clogs.txt").read_text().splitlines()
             if not ln.startswith("#")]
    assert len(lines) == len(info["clogs"])
    for ln, clog in zip(lines, info["clogs"], strict=True):
        assert int(ln.split()[0]) == clog["detected_step"]
        assert clog["kinetic_energy"] < 1e-10


def test_existing_run_is_not_overwritten(run) -> None:
    with pytest.raises(SimulationError, match="already holds a finished run"):
        simulate(TINY, run["dir"])


def test_liggghts_error_text_reaches_the_user(tmp_path, liggghts_bin, monkeypatch) -> None:
    real = simulate_module.render_deck

    def broken(p, files=None):
        return real(p, files).replace("fix integr all nve/sphere",
                                      "fix integr all nve/sphere_typo")

    monkeypatch.setattr(simulate_module, "render_deck", broken)
    with pytest.raises(SimulationError) as info:
        simulate(TINY, tmp_path / "bad", liggghts=liggghts_bin)
    msg = str(info.value)
    assert msg.startswith("LIGGGHTS failed: ERROR:")
    assert "Invalid fix style" in msg and "\n" not in msg
    assert (tmp_path / "bad" / "screen.txt").is_file()


def test_unsettled_packing_is_a_simulation_error(tmp_path, liggghts_bin) -> None:
    # one short settle chunk right after the last batch: the grains are still falling
    p = TINY.replace(fill_batch_steps=1500, settle_chunk_steps=100, settle_max_steps=100)
    with pytest.raises(SimulationError) as info:
        simulate(p, tmp_path / "unsettled", liggghts=liggghts_bin)
    msg = str(info.value)
    assert msg.startswith("the packing did not settle to Ek <= 1e-10 J")
    assert "raise settle_max_steps" in msg
    assert not (tmp_path / "unsettled" / "run.json").exists()


def test_cli_runs_the_deck_and_reports_one_line(run, tmp_path, liggghts_bin, capsys) -> None:
    from collisio.cli.main import main

    out = tmp_path / "cli"
    rc = main(["simulate", str(out), "-D", "4", "-W", "12", "-H", "24", "--flow-steps", "2000",
               "--record-steps", "500", "--contact-steps", "500", "--sparse-every", "500",
               "--seed", "3", "--liggghts", liggghts_bin,
               "--set", "fill_fraction=0.5", "--set", "fill_slab_d=6", "--set",
               "fill_batch_steps=2500"])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    info = load_sidecar(out)
    st = info["stages"]
    assert captured.out.strip() == (
        f"wrote {out / 'run.json'}: 151 grains, opened at step {st['open_step']}, recorded "
        f"steps {st['record_start_step']}..{st['record_end_step']}, {len(info['clogs'])} "
        f"clog(s), {info['timing']['seconds_per_step']:.2e} s/step")
    assert info["parameters"]["fill_slab_d"] == 6.0 and info["parameters"]["contacts"] is True
    # same seed, geometry and fill as TINY: the serial fill and settle repeat bit for bit
    tiny = run["info"]["stages"]
    assert st["open_step"] == tiny["open_step"]
    assert st["settle_kinetic_energy"] == tiny["settle_kinetic_energy"]


def test_silo_fill_places_and_settles_each_batch(tmp_path, liggghts_bin) -> None:
    """fill_region="silo": every batch at random over the empty silo, settled before the next."""
    p = TINY.replace(fill_region="silo", contacts=False, contact_steps=None, flow_steps=5000,
                     record_steps=500)
    plan = p.fill_plan
    assert len(plan) >= 2 and plan[0][1] == pytest.approx(1.5)  # batch 1 spans the silo
    out = tmp_path / "silo"
    info = load_sidecar(simulate(p, out, liggghts=liggghts_bin))
    assert info["n_particles"] == p.n_total == 151
    st = info["stages"]
    assert st["fill_batches"] == p.batches
    assert st["grains_after_batch"] == list(np.cumsum(p.batches))
    assert st["settle_kinetic_energy"] <= p.settle_kinetic_energy
    # each batch was settled (translational Ek <= 1e-10 J) when its marker was printed
    log = (out / "log.liggghts").read_text().splitlines()
    marks = [ln.split() for ln in log if ln.startswith("COLLISIO BATCH")]
    assert [int(m[2]) for m in marks] == list(range(1, len(plan) + 1))
    e = np.loadtxt(out / "energy.txt", comments="#")
    ke = dict(zip(e[:, 0].astype(int), e[:, 2], strict=True))
    for m in marks:
        assert ke[int(m[4])] <= p.settle_kinetic_energy, m
