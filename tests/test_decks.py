"""Unit tests of the deck layer without LIGGGHTS: parameters, rendering, the base mesh, the CLI."""

from __future__ import annotations

import math
import re

import pytest

from collisio.cli.main import main
from collisio.decks.deck import (
    CONTACT_COLUMNS,
    TRAJ_COLUMNS,
    box_bounds,
    primes_above,
    record_region,
    render_deck,
    write_base_stl,
)
from collisio.decks.params import SiloParams
from collisio.decks.simulate import liggghts_command, parse_screen_line
from collisio.errors import ParameterError, SimulationError

SMALL = dict(outlet_width_d=3.0, silo_width_d=20.0, silo_height_d=40.0)


def test_defaults_follow_the_paper() -> None:
    p = SiloParams()
    assert (p.diameter, p.density, p.youngs_modulus, p.poisson_ratio, p.restitution) == (
        1e-3, 2500.0, 5e6, 0.45, 0.3)
    assert (p.friction, p.dt, p.silo_width_d, p.silo_height_d, p.depth_d) == (
        0.5, 1e-5, 50.0, 100.0, 1.1)
    assert p.settle_kinetic_energy == 1e-10 and p.clog_kinetic_energy == 1e-10
    assert p.removal_depth_d == 4.0
    assert p.record_steps == 20_000
    assert p.position_digits >= 12


def test_si_properties() -> None:
    p = SiloParams(**SMALL)
    assert p.outlet_width == pytest.approx(3e-3, rel=1e-15)
    assert p.silo_width == pytest.approx(20e-3, rel=1e-15)
    assert p.outlet_center_x == pytest.approx(10e-3, rel=1e-15)
    assert p.depth == pytest.approx(1.1e-3, rel=1e-15)
    assert p.base_z == 0.0
    assert p.mass == pytest.approx(2500.0 * math.pi * 1e-9 / 6.0, rel=1e-15)
    assert p.n_total == round(1.05 * 20 * 40 * 0.75) == 630
    assert sum(p.batches) == 630 and max(p.batches) <= p.max_batch_size


def test_hertz_contact_time_matches_domain_figure() -> None:
    # DOMAIN.md: ~2.0e-4 s at 0.1 m/s with the paper's material.
    assert SiloParams().contact_time(0.1) == pytest.approx(2.0e-4, rel=0.05)


@pytest.mark.parametrize(
    ("changes", "fragment"),
    [
        (dict(outlet_width_d=20.0), "outlet_width_d"),
        (dict(outlet_width_d=25.0), "outlet_width_d"),
        (dict(outlet_width_d=1.0), "wider than one grain"),
        (dict(friction=-0.1), "friction must be >= 0"),
        (dict(restitution=0.0), "restitution"),
        (dict(poisson_ratio=0.5), "poisson_ratio"),
        (dict(dt=1e-4), "Hertz contact"),
        (dict(dt=-1e-5), "dt"),
        (dict(depth_d=2.5), "quasi-2D"),
        (dict(position_digits=6), "significant digits"),
        (dict(record_steps=1234), "multiple of check_every"),
        (dict(flow_steps=1234), "multiple of check_every"),
        (dict(contacts=True, contact_steps=30_000), "contact_steps"),
        (dict(contact_steps=1000), "needs contacts=True"),
        (dict(n_particles=5000), "insertion slab"),
        (dict(n_particles=100.5), "n_particles"),
        (dict(fill_batch_size=0), "fill_batch_size"),
        (dict(fill_batch_steps=1000), "slab height"),
        (dict(fill_batch_size=10_000), "fit in the insertion slab"),
        (dict(arch_height_d=3.0), "wrap depth"),
        (dict(seed=0), "seed"),
        (dict(check_every=True), "check_every"),
        (dict(check_every=100, flow_steps=1000, record_steps=1000), ">= 2 ms"),
    ],
)
def test_bad_parameters_raise_one_line_parameter_error(changes: dict, fragment: str) -> None:
    with pytest.raises(ParameterError) as info:
        SiloParams(**{**SMALL, **changes})
    msg = str(info.value)
    assert fragment in msg
    assert "\n" not in msg


def test_from_dict_rejects_unknown_names() -> None:
    with pytest.raises(ParameterError, match="unknown silo parameter.*outlet_widht"):
        SiloParams.from_dict({"outlet_widht": 3.0})
    p = SiloParams.from_dict({**SMALL, "friction": 0.25})
    assert p.friction == 0.25
    assert SiloParams.from_dict(p.to_dict()) == p


def test_primes_above() -> None:
    assert primes_above(10_000, 4) == [10007, 10009, 10037, 10039]
    assert primes_above(10, 1) == [10007]  # LIGGGHTS wants primes > 10000


def test_rendered_deck_is_complete_and_carries_the_physics() -> None:
    p = SiloParams(**SMALL, flow_steps=1000, record_steps=1000, contacts=True, contact_steps=500)
    text = render_deck(p)
    assert not re.search(r"@[A-Z_]+@", text)
    assert "pair_style      gran model hertz tangential history" in text
    assert "youngsModulus peratomtype 5000000.0" in text
    assert "poissonsRatio peratomtype 0.45" in text
    assert "coefficientRestitution peratomtypepair 1 0.3" in text
    assert "coefficientFriction peratomtypepair 1 0.5" in text
    assert "timestep        1e-05" in text
    assert "boundary        f f p" in text
    assert "density constant 2500.0 radius constant 0.0005" in text
    # the box reaches 4 d below the base; the walls sit at x = 0, W and y = 0, depth
    assert "region          box block -0.0005 0.0205 -0.0005 0.0016 -0.004 0.04" in text
    assert "xplane 0.0" in text and "xplane 0.02" in text
    assert "yplane 0.0" in text and "yplane 0.0011" in text
    # every batch of the fill is there, with distinct prime seeds
    seeds = re.findall(r"insert/pack seed (\d+)", text)
    assert len(seeds) == len(p.batches) and len(set(seeds)) == len(seeds)
    counts = [int(n) for n in re.findall(r"particles_in_region (\d+)", text)]
    assert counts == p.batches
    # the dump: every step, the region, sorted, >= 12 digits, the columns of the brief
    assert ("dump traj all custom 1 traj.dump " + " ".join(TRAJ_COLUMNS)) in text
    assert "dump_modify traj region recreg sort id format \"%d %d %.15g %.15g %.15g" in text
    assert "compute cpl cg pair/gran/local id pos force delta contactPoint" in text
    assert f"c_cpl[{len(CONTACT_COLUMNS)}]" in text
    assert "undump cont" in text and "store_force yes" in text
    # the clog check uses the threshold and the loop lengths add up
    assert text.count('if "${ke} < 1e-10"') == 3  # flow, record with contacts, record
    assert "variable flow_i loop 2" in text
    assert "variable recc_i loop 1" in text and "variable rec_i loop 1" in text


def test_no_contacts_deck_has_no_contact_compute() -> None:
    assert SiloParams().contacts is False  # on request only
    text = render_deck(SiloParams(**SMALL, flow_steps=0, record_steps=500))
    assert "pair/gran/local" not in text
    assert "dump cont" not in text
    assert "# stage flow: no steps" in text


def test_regions_and_box() -> None:
    p = SiloParams(**SMALL)
    (xlo, xhi), (ylo, yhi), (zlo, zhi) = record_region(p)
    assert (xlo, xhi) == pytest.approx((10e-3 - 3e-3, 10e-3 + 3e-3), abs=1e-15)
    assert (zlo, zhi) == pytest.approx((-2e-3, 4.5e-3), abs=1e-15)
    assert (ylo, yhi) == pytest.approx((0.0, 1.1e-3), abs=1e-15)
    box = box_bounds(p)
    assert box[2] == pytest.approx([-4e-3, 40e-3], abs=1e-15)


def test_base_stl_has_the_outlet_hole(tmp_path) -> None:
    p = SiloParams(**SMALL)
    path = write_base_stl(p, tmp_path / "base.stl")
    text = path.read_text()
    vertices = [tuple(map(float, m)) for m in
                re.findall(r"vertex (\S+) (\S+) (\S+)", text)]
    assert text.count("facet normal 0 0 1") == 4 and len(vertices) == 12
    assert all(z == 0.0 for _, _, z in vertices)
    xs = sorted({x for x, _, _ in vertices})
    assert xs == pytest.approx([0.0, 8.5e-3, 11.5e-3, 20e-3], abs=1e-15)
    # no triangle covers a point of the outlet
    for k in range(4):
        tri = vertices[3 * k:3 * k + 3]
        lo, hi = min(v[0] for v in tri), max(v[0] for v in tri)
        assert hi <= 8.5e-3 + 1e-15 or lo >= 11.5e-3 - 1e-15


def test_liggghts_command_errors() -> None:
    with pytest.raises(SimulationError, match="not found on PATH"):
        liggghts_command(1, liggghts="no-such-liggghts-binary")
    with pytest.raises(ParameterError, match="MPI ranks"):
        liggghts_command(0)


def test_parse_screen_line() -> None:
    assert parse_screen_line("COLLISIO OPEN 60000\n") == ("marker", ["OPEN", "60000"])
    assert parse_screen_line("ERROR: Unknown command: foo (./src/input.cpp:252)") == (
        "error", ["ERROR: Unknown command: foo (./src/input.cpp:252)"])
    kind, fields = parse_screen_line("   61000      630  1.234e-06  2e-07  1.234e-06   3.5 ")
    assert kind == "thermo" and fields[:2] == ["61000", "630"]
    assert parse_screen_line("Step Atoms c_ket c_ker v_ke CPU") is None


def test_cli_bad_parameter_is_one_line_exit_2(tmp_path, capsys) -> None:
    rc = main(["simulate", str(tmp_path / "run"), "-D", "60", "-W", "50"])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("collisio: error: parameter outlet_width_d=60.0")
    assert err.count("\n") == 1


def test_cli_unknown_set_name(tmp_path, capsys) -> None:
    rc = main(["simulate", str(tmp_path / "run"), "--set", "bogus=1"])
    assert rc == 2
    assert "--set bogus: unknown parameter" in capsys.readouterr().err


def test_cli_missing_liggghts(tmp_path, capsys) -> None:
    rc = main(["-q", "simulate", str(tmp_path / "run"), "-D", "3", "-W", "20", "-H", "40",
               "--liggghts", "no-such-liggghts-binary"])
    assert rc == 2
    assert "LIGGGHTS executable 'no-such-liggghts-binary' not found" in capsys.readouterr().err


def test_gzip_is_reproducible_and_lossless(tmp_path) -> None:
    import gzip

    from collisio.decks.simulate import _gzip

    text = "".join(f"{i} 1 {i * 1e-3:.15g}\n" for i in range(5000)).encode()
    blobs = []
    for k in range(2):
        src = tmp_path / f"run{k}" / "traj.dump"
        src.parent.mkdir()
        src.write_bytes(text)
        out = _gzip(src)
        assert out.name == "traj.dump.gz" and not src.exists()
        assert gzip.decompress(out.read_bytes()) == text
        blobs.append(out.read_bytes())
    assert blobs[0] == blobs[1]


# ---------------------------------------------------------------- fill_region="silo"
def test_silo_fill_parameters_leave_the_slab_deck_unchanged() -> None:
    # the new parameters do nothing unless fill_region="silo": today's decks are byte-identical
    base = SiloParams(**SMALL)
    same = SiloParams(**SMALL, fill_region="slab", fill_gap_d=3.0, fill_pile_density=0.7)
    assert render_deck(same) == render_deck(base)
    assert "fillreg1" not in render_deck(base) and "fill_settle_" not in render_deck(base)
    assert [n for n, _ in base.fill_plan] == base.batches
    assert {lo for _, lo in base.fill_plan} == {SMALL["silo_height_d"] - base.fill_slab_d}


def test_silo_fill_plan_climbs_with_the_pile() -> None:
    p = SiloParams(outlet_width_d=10.0, silo_width_d=50.0, silo_height_d=210.0,
                   n_particles=10_000, fill_region="silo")
    plan = p.fill_plan
    counts, bottoms = [n for n, _ in plan], [lo for _, lo in plan]
    assert sum(counts) == p.n_total == 10_000 and counts == p.batches
    assert bottoms[0] == pytest.approx(p.fill_gap_d)  # the first batch spans the whole silo
    assert all(b <= a for a, b in zip(bottoms[1:], bottoms[:-1], strict=True))
    assert max(bottoms) == pytest.approx(210.0 - p.fill_slab_d)  # never above the slab
    # each region lies fill_gap_d above the pile the earlier batches make at 0.95 / d^2
    placed = 0
    for n, lo in plan:
        assert lo == pytest.approx(min(placed / (0.95 * 50.0) + 1.5, 202.0))
        area = 49.0 * (210.0 - 0.5 - lo)
        assert n <= int(0.45 * area / (math.pi / 4.0))  # no batch over-packs its region
        placed += n
    # an explicit batch size is kept where it fits
    q = p.replace(fill_batch_size=1000)
    assert q.batches[:3] == [1000, 1000, 1000] and sum(q.batches) == 10_000


def test_silo_fill_deck_places_and_settles_every_batch() -> None:
    p = SiloParams(**SMALL, fill_region="silo", n_particles=300)
    text = render_deck(p)
    assert not re.search(r"@[A-Z_]+@", text)
    k = len(p.batches)
    assert k >= 2
    regions = re.findall(r"region (fillreg\d+) block 0.0 0.02 0.0 0.0011 (\S+) 0.0395 units box",
                         text)
    assert [r for r, _ in regions] == [f"fillreg{i}" for i in range(1, k + 1)]
    assert [float(z) for _, z in regions] == pytest.approx([lo * 1e-3 for _, lo in p.fill_plan])
    counts = [int(n) for n in re.findall(r"region fillreg\d+ particles_in_region (\d+)", text)]
    assert counts == p.batches
    # one settle loop per batch, unique labels, capped at 100,000 steps, before its marker
    for i in range(1, k + 1):
        assert text.count(f"label fill_settle_{i}\n") == 1
        assert text.count(f"label fill_settled_{i}\n") == 1
        assert f"variable fs{i} loop 100\n" in text
        assert text.index(f"label fill_settled_{i}") < text.index(f'"COLLISIO BATCH {i} {k} ')
    assert text.count('if "${ke} <= 1e-10" then "jump SELF fill_settled_') == k


@pytest.mark.parametrize(
    ("changes", "fragment"),
    [
        (dict(fill_region="box"), "fill_region"),
        (dict(fill_region="silo", fill_gap_d=0.1), "fill_gap_d"),
        (dict(fill_region="silo", fill_pile_density=2.0), "fill_pile_density"),
        (dict(fill_region="silo", n_particles=5000), "insertion slab"),
    ],
)
def test_bad_silo_fill_parameters(changes: dict, fragment: str) -> None:
    with pytest.raises(ParameterError, match=fragment):
        SiloParams(**{**SMALL, **changes})


def test_silo_fill_needs_no_fall_time_between_batches() -> None:
    # each batch settles before the next: the slab's fall-time check does not apply
    with pytest.raises(ParameterError, match="slab height"):
        SiloParams(**SMALL, fill_batch_steps=1000)
    assert SiloParams(**SMALL, fill_batch_steps=1000, fill_region="silo").fill_batch_steps == 1000
