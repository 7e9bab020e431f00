"""Render the bundled LIGGGHTS silo deck and its base mesh from :class:`SiloParams`.

The template ``templates/silo.in`` holds ``@NAME@`` placeholders (LIGGGHTS
itself uses ``$``), which :func:`render_deck` replaces; every placeholder must be
filled, so a typo fails loudly instead of reaching LIGGGHTS.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from collisio.decks.params import SiloParams

__all__ = ["DeckFiles", "render_deck", "write_base_stl", "primes_above", "TRAJ_COLUMNS",
           "CONTACT_COLUMNS", "WALL_COLUMNS"]

#: Per-atom columns of the trajectory and sparse dumps, in order.
TRAJ_COLUMNS: tuple[str, ...] = ("id", "type", "x", "y", "z", "vx", "vy", "vz", "fx", "fy", "fz",
                                 "omegax", "omegay", "omegaz", "radius")
#: Columns of ``compute pair/gran/local id pos force delta contactPoint`` (LIGGGHTS's order).
CONTACT_COLUMNS: tuple[str, ...] = ("x_i", "y_i", "z_i", "x_j", "y_j", "z_j", "id_i", "id_j",
                                    "periodic_flag", "fx", "fy", "fz", "delta", "cp_x", "cp_y",
                                    "cp_z")
#: Columns of the wall-force dump: force of each grain on the walls x = 0 and x = W (N).
WALL_COLUMNS: tuple[str, ...] = ("id", "x", "y", "z", "f_force_wxlo[1]", "f_force_wxlo[2]",
                                 "f_force_wxlo[3]", "f_force_wxhi[1]", "f_force_wxhi[2]",
                                 "f_force_wxhi[3]")


@dataclass(frozen=True)
class DeckFiles:
    """File names (relative to the run folder) that the deck reads and writes."""

    deck: str = "in.silo"
    base_stl: str = "base.stl"
    log: str = "log.liggghts"
    energy: str = "energy.txt"
    clogs: str = "clogs.txt"
    trajectory: str = "traj.dump"
    sparse: str = "sparse.dump"
    walls: str = "walls.dump"
    contacts: str = "contacts.dump"


def primes_above(start: int, count: int) -> list[int]:
    """The first ``count`` primes greater than ``start`` (LIGGGHTS seeds must be primes > 1e4).

    Parameters
    ----------
    start : int
        Lower bound (exclusive).
    count : int
        How many primes.
    """
    out: list[int] = []
    n = max(start, 10_000) + 1
    while len(out) < count:
        if n > 1 and all(n % k for k in range(2, int(n**0.5) + 1)):
            out.append(n)
        n += 1
    return out


def _fmt(x: float) -> str:
    return repr(float(x))


def _region_bounds(p: SiloParams) -> dict[str, float]:
    d, xc, zb = p.diameter, p.outlet_center_x, p.base_z
    half = p.outlet_width / 2.0
    rec_x = half + p.record_margin_x_d * d
    cg_x = rec_x + 3.0 * d
    return {
        "REC_XLO": xc - rec_x, "REC_XHI": xc + rec_x,
        "REC_ZLO": zb - p.record_below_d * d, "REC_ZHI": zb + p.outlet_width + p.record_above_d * d,
        "CG_XLO": xc - cg_x, "CG_XHI": xc + cg_x,
        "CG_ZLO": zb - p.removal_depth_d * d,
        "CG_ZHI": zb + p.outlet_width + (p.record_above_d + 3.0) * d,
        "ARCH_XLO": xc - half, "ARCH_XHI": xc + half, "ARCH_ZLO": zb - 0.5 * d,
    }


def record_region(p: SiloParams) -> list[list[float]]:
    """The region dumped every step, ``[[xlo, xhi], [ylo, yhi], [zlo, zhi]]`` in m."""
    b = _region_bounds(p)
    return [[b["REC_XLO"], b["REC_XHI"]], [0.0, p.depth], [b["REC_ZLO"], b["REC_ZHI"]]]


def box_bounds(p: SiloParams) -> list[list[float]]:
    """Simulation box ``[[xlo, xhi], [ylo, yhi], [zlo, zhi]]`` in m (z periodic)."""
    d = p.diameter
    return [[-0.5 * d, p.silo_width + 0.5 * d], [-0.5 * d, p.depth + 0.5 * d],
            [p.base_z - p.removal_depth_d * d, p.base_z + p.silo_height]]


def _format(kind: str, p: SiloParams) -> str:
    pos, oth = f"%.{p.position_digits}g", f"%.{p.other_digits}g"
    if kind == "traj":
        return " ".join(["%d", "%d"] + [pos] * 3 + [oth] * 9 + [oth])
    if kind == "walls":
        return " ".join(["%d"] + [pos] * 3 + [oth] * 6)
    # contacts: positions, ids and flag (doubles in a local compute), force, overlap, point;
    # positions are in the trajectory at full precision, so the contact list keeps fewer.
    return " ".join([oth] * 6 + ["%.0f"] * 3 + [oth] * 3 + [oth] + [oth] * 3)


def _check_block(prefix: str, n_chunks: int, p: SiloParams, grow_cg: bool) -> str:
    """A LIGGGHTS loop of ``n_chunks`` runs of ``check_every`` steps with a clog check each.

    On a clog (translational Ek below the threshold) the grains whose centres
    lie over the outlet (``|x - xc| < D/2``, above ``base - 0.5 d``) and within
    ``arch_height_d`` of the lowest of them are mirrored to below the base:
    ``z -> base - d - (z - z_min)``.  The mirror keeps their mutual distances,
    so no new overlap is created, and lands them between ``base - d -
    arch_height`` and ``base - d``, above the wrap depth.
    """
    if n_chunks <= 0:
        return f"# stage {prefix}: no steps"
    d = p.diameter
    b = _region_bounds(p)
    grow = "group cg region cgrow\n" if grow_cg else ""
    return f"""variable {prefix}_i loop {n_chunks}
label {prefix}_loop
{grow}run {p.check_every}
if "${{ke}} < {_fmt(p.clog_kinetic_energy)}" then "jump SELF {prefix}_clog"
label {prefix}_next
next {prefix}_i
jump SELF {prefix}_loop
jump SELF {prefix}_done
label {prefix}_clog
group inspan region span
variable zmin equal bound(inspan,zmin)
variable zcut equal ${{zmin}}+{_fmt(p.arch_height_d * d)}
region archreg block {_fmt(b["ARCH_XLO"])} {_fmt(b["ARCH_XHI"])} INF INF \
    {_fmt(b["ARCH_ZLO"])} ${{zcut}} units box
group arch region archreg
variable nmove equal count(arch)
variable znew atom "{_fmt(p.base_z - d)} - z + v_zmin"
print "COLLISIO CLOG ${{stp}} ${{ke}} ${{nmove}} ${{zmin}}"
print "${{stp}} ${{ke}} ${{nmove}} ${{zmin}}" append {{clogs}} screen no
set group arch z v_znew
group arch delete
group inspan delete
region archreg delete
jump SELF {prefix}_next
label {prefix}_done"""


#: Most steps a batch of ``fill_region="silo"`` is given to settle before the next one is
#: inserted anyway (the pile as a whole settles once more before the outlet opens).
FILL_SETTLE_MAX_STEPS = 100_000


def _fill_settle_chunks(p: SiloParams) -> int:
    return max(1, min(p.settle_max_steps, FILL_SETTLE_MAX_STEPS) // p.settle_chunk_steps)


def render_deck(p: SiloParams, files: DeckFiles | None = None) -> str:
    """The complete LIGGGHTS input for ``p``.

    Parameters
    ----------
    p : SiloParams
        Validated parameters.
    files : DeckFiles, optional
        Names of the files the deck reads and writes.

    Returns
    -------
    str
        The deck text; no ``@NAME@`` placeholder is left.
    """
    f = files or DeckFiles()
    d, r = p.diameter, p.radius
    template = resources.files("collisio.decks").joinpath("templates/silo.in").read_text()
    box = box_bounds(p)
    seeds = primes_above(10_000 + 1000 * p.seed, 2 + len(p.batches))
    lid_gap = 0.05 * d

    fill_lines = []
    top = p.base_z + p.silo_height
    for k, (nb, lo_d) in enumerate(p.fill_plan):
        v, dv = p.fill_speed, p.fill_speed / 2.0
        region, settle = "fillreg", ""
        if p.fill_region == "silo":
            # the paper's fill: this batch at random over the empty silo above the pile,
            # then settled before the next one (Sec. II.B)
            region = f"fillreg{k + 1}"
            fill_lines.append(
                f"region {region} block {_fmt(0.0)} {_fmt(p.silo_width)} {_fmt(0.0)} "
                f"{_fmt(p.depth)} {_fmt(p.base_z + lo_d * d)} {_fmt(top - 0.5 * d)} units box")
            settle = (
                f"variable fs{k + 1} loop {_fill_settle_chunks(p)}\n"
                f"label fill_settle_{k + 1}\n"
                f"run {p.settle_chunk_steps}\n"
                f'if "${{ke}} <= {_fmt(p.settle_kinetic_energy)}" then '
                f'"jump SELF fill_settled_{k + 1}"\n'
                f"next fs{k + 1}\n"
                f"jump SELF fill_settle_{k + 1}\n"
                f"label fill_settled_{k + 1}\n")
        fill_lines.append(
            f"fix ins all insert/pack seed {seeds[2 + k]} distributiontemplate pdd "
            f"insert_every once overlapcheck yes all_in yes maxattempt 1000 "
            f"vel uniform 0.0 0.0 {_fmt(-v)} {_fmt(dv)} 0.0 {_fmt(dv)} "
            f"region {region} particles_in_region {nb}\n"
            f"run {p.fill_batch_steps}\n"
            f"unfix ins\n"
            f"{settle}"
            f'print "COLLISIO BATCH {k + 1} {len(p.batches)} ${{stp}} ${{nat}}"'
        )

    if p.contacts:
        contact_compute = "compute cpl cg pair/gran/local id pos force delta contactPoint"
        cols = " ".join(f"c_cpl[{i}]" for i in range(1, len(CONTACT_COLUMNS) + 1))
        contact_dump = (f"dump cont all local 1 {f.contacts} {cols}\n"
                        f"dump_modify cont format \"{_format('contacts', p)}\"")
    else:
        contact_compute = "# no contact list requested"
        contact_dump = "# no contact dump requested"

    sparse = (
        f"dump sparse all custom {p.sparse_every} {f.sparse} {' '.join(TRAJ_COLUMNS)}\n"
        f"dump_modify sparse sort id format \"{_format('traj', p)}\"\n"
        f"dump walls all custom {p.sparse_every} {f.walls} {' '.join(WALL_COLUMNS)}\n"
        f"dump_modify walls sort id format \"{_format('walls', p)}\""
    )

    flow_loop = _check_block("flow", p.flow_steps // p.check_every, p, grow_cg=False)
    n_rec = p.record_steps // p.check_every
    if p.contacts:
        n_cont = (p.contact_steps or p.record_steps) // p.check_every
        record_loop = _check_block("recc", n_cont, p, grow_cg=True)
        record_loop += "\nundump cont\nprint \"COLLISIO CONTACTS_END ${stp}\"\n"
        record_loop += _check_block("rec", n_rec - n_cont, p, grow_cg=False)
    else:
        record_loop = _check_block("rec", n_rec, p, grow_cg=False)

    values: dict[str, str] = {
        "CHECK_EVERY": str(p.check_every), "BASE_Z": _fmt(p.base_z),
        "BOX_XLO": _fmt(box[0][0]), "BOX_XHI": _fmt(box[0][1]),
        "BOX_YLO": _fmt(box[1][0]), "BOX_YHI": _fmt(box[1][1]),
        "BOX_ZLO": _fmt(box[2][0]), "BOX_ZHI": _fmt(box[2][1]),
        "SKIN": _fmt(p.skin_d * d),
        "YOUNG": _fmt(p.youngs_modulus), "POISSON": _fmt(p.poisson_ratio),
        "RESTITUTION": _fmt(p.restitution), "FRICTION": _fmt(p.friction),
        "DT": _fmt(p.dt), "GRAVITY": _fmt(p.gravity),
        "WALL_XLO": _fmt(0.0), "WALL_XHI": _fmt(p.silo_width),
        "WALL_YLO": _fmt(0.0), "WALL_YHI": _fmt(p.depth),
        "BASE_STL": f.base_stl,
        "LID_GAP": _fmt(lid_gap), "LID_Z": _fmt(p.base_z - lid_gap),
        "SEED_TEMPLATE": str(seeds[0]), "SEED_DIST": str(seeds[1]),
        "DENSITY": _fmt(p.density), "RADIUS": _fmt(r),
        "CONTACT_COMPUTE": contact_compute,
        "THERMO_EVERY": str(p.thermo_every), "ENERGY_EVERY": str(p.energy_every),
        "ENERGY_FILE": f.energy, "CLOG_FILE": f.clogs,
        "FILL_XLO": _fmt(0.0), "FILL_XHI": _fmt(p.silo_width),
        "FILL_ZLO": _fmt(top - p.fill_slab_d * d), "FILL_ZHI": _fmt(top - 0.5 * d),
        "FILL_BATCHES": "\n".join(fill_lines),
        "SETTLE_CHUNKS": str(max(1, p.settle_max_steps // p.settle_chunk_steps)),
        "SETTLE_CHUNK": str(p.settle_chunk_steps),
        "SETTLE_KE": _fmt(p.settle_kinetic_energy),
        "SPARSE_DUMPS": sparse,
        "FLOW_LOOP": flow_loop.replace("{clogs}", f.clogs),
        "RECORD_LOOP": record_loop.replace("{clogs}", f.clogs),
        "TRAJ_FILE": f.trajectory, "TRAJ_FORMAT": _format("traj", p),
        "CONTACT_DUMP": contact_dump,
    }
    values.update({k: _fmt(v) for k, v in _region_bounds(p).items()})

    def sub(m: re.Match[str]) -> str:
        return values[m.group(1)]

    text = re.sub(r"@([A-Z_]+)@", sub, template)
    left = re.findall(r"@[A-Z_]+@", text)
    if left:  # pragma: no cover - a template bug, not a user error
        raise RuntimeError(f"unfilled deck placeholders: {sorted(set(left))}")
    return text


def write_base_stl(p: SiloParams, path: str | Path) -> Path:
    """Write the base with its outlet as an ASCII STL (two rectangles, four triangles).

    The base lies in the plane ``z = base_z`` and spans ``0 <= x <= W``,
    ``0 <= y <= depth`` minus the outlet ``|x - W/2| < D/2``.  Units: m.
    """
    path = Path(path)
    zb, dep = p.base_z, p.depth
    x0, x1 = p.outlet_center_x - p.outlet_width / 2.0, p.outlet_center_x + p.outlet_width / 2.0
    rects = [(0.0, x0), (x1, p.silo_width)]
    lines = ["solid base"]
    for a, b in rects:
        quads = [((a, 0.0), (b, 0.0), (b, dep)), ((a, 0.0), (b, dep), (a, dep))]
        for tri in quads:
            lines.append("  facet normal 0 0 1")
            lines.append("    outer loop")
            for x, y in tri:
                lines.append(f"      vertex {x!r} {y!r} {zb!r}")
            lines.append("    endloop")
            lines.append("  endfacet")
    lines.append("endsolid base")
    path.write_text("\n".join(lines) + "\n")
    return path
