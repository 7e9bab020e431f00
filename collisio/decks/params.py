"""Validated parameters of the bundled quasi-2D silo deck.

Lengths that scale with the grain are given in grain diameters (suffix ``_d``);
everything else is SI.  The defaults follow R. Arevalo, PRE 105, 044901 (2022),
Sec. II: d = 1 mm, rho = 2500 kg/m^3, Hertz with tangential history,
Y = 5e6 Pa, nu = 0.45, e = 0.3, mu = 0.5, dt = 1e-5 s, W = 50 d, H = 100 d,
depth 1.1 d, Ek thresholds 1e-10 J, re-introduction 4 d below the base.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from collisio.errors import ParameterError
from collisio.physics import REFERENCE_SPEED, STANDARD_GRAVITY, hertz_contact_time

__all__ = ["FILL_REGIONS", "SiloParams", "parse_value"]

#: Where the filling batches are placed (see ``SiloParams.fill_region``).
FILL_REGIONS: tuple[str, ...] = ("slab", "silo")

_TRUE = ("true", "yes", "on", "1")
_FALSE = ("false", "no", "off", "0")


def _field_kind(annotation: str) -> tuple[str, bool]:
    """(``"float"``, ``"int"``, ``"bool"`` or ``"str"``, whether None is allowed) of a
    field's type."""
    parts = [p.strip() for p in str(annotation).split("|")]
    optional = "None" in parts
    kind = next(p for p in parts if p != "None")
    return kind, optional


def _type_error(name: str, kind: str, optional: bool, value: Any) -> ParameterError:
    what = {"float": "a finite number", "int": "an integer", "bool": "true or false",
            "str": "a word"}[kind]
    return ParameterError(
        f"parameter {name}={value!r}: must be {what}" + (" or none" if optional else "")
    )


def parse_value(name: str, text: str) -> Any:
    """The value of silo parameter `name` written as `text` (e.g. from ``--set``),
    checked against the field's type: ``float`` (finite), ``int``, ``bool``
    (``true/false``, ``yes/no``, ``on/off``, ``1/0``), ``none`` where allowed.

    Raises
    ------
    ParameterError
        In one line, for an unknown name or a value of the wrong type; the range
        is checked when the :class:`SiloParams` is built.
    """
    fields = {f.name: f for f in dataclasses.fields(SiloParams) if f.init}
    if name not in fields:
        raise ParameterError(f"unknown parameter {name!r}; known: {', '.join(sorted(fields))}")
    kind, optional = _field_kind(fields[name].type)
    raw = text.strip()
    low = raw.lower()
    if optional and low in ("none", "null"):
        return None
    if kind == "bool":
        if low in _TRUE:
            return True
        if low in _FALSE:
            return False
        raise _type_error(name, kind, optional, text)
    if kind == "str":  # a choice (e.g. fill_region): SiloParams checks it against its list
        return raw
    if kind == "int":
        try:
            return int(raw.replace("_", ""), 10)
        except ValueError:
            raise _type_error(name, kind, optional, text) from None
    try:
        v = float(raw)
    except ValueError:
        raise _type_error(name, kind, optional, text) from None
    if not math.isfinite(v):
        raise _type_error(name, kind, optional, text)
    return v


@dataclass(frozen=True)
class SiloParams:
    """Every parameter of the silo deck; validated on construction.

    Attributes
    ----------
    outlet_width_d : float
        Outlet width D in grain diameters (paper: 3 .. 15).
    friction : float
        Coulomb friction coefficient mu, grain-grain and grain-wall (paper: 0.25, 0.5, 0.75).
    dt : float
        Time step in s (paper: 1e-5, check at 5e-6).
    silo_width_d, silo_height_d, depth_d : float
        Silo width W, height H (base to the top of the box) and depth, in d.
    diameter : float
        Grain diameter d in m.
    density, youngs_modulus, poisson_ratio, restitution : float
        rho (kg/m^3), Y (Pa), nu, e.
    gravity : float
        g in m/s^2, along -z.
    n_particles : int or None
        Grains to insert; None fills to about ``fill_fraction`` of H.
    fill_fraction : float
        Used only when ``n_particles`` is None: target pile height / H.
    fill_batch_size : int or None
        Grains per filling batch; None chooses an area fraction of 0.3 of the
        insertion slab (``fill_slab_d`` tall, at the top of the box).
    fill_slab_d : float
        Height of the insertion slab in d.
    fill_batch_steps : int
        Steps run after each batch is inserted (the slab must empty in that time).
    fill_speed : float
        Mean downward speed of inserted grains, m/s; each component also gets a
        uniform random part of +-``fill_speed``/2 (x, z).
    fill_region : {"slab", "silo"}
        Where each batch is placed.  ``"slab"`` (default): the ``fill_slab_d``
        slab at the top of the box, ``fill_batch_steps`` between batches.
        ``"silo"``: the paper's wording (Sec. II.B, "particles are randomly
        placed inside the silo and given random velocities ... creation and
        settlement ... in several batches"): each batch at random over the whole
        empty part of the silo, from ``fill_gap_d`` above the expected pile top
        (``fill_pile_density`` grains per d^2) to the top (never less than the
        slab), then run ``fill_batch_steps`` and settle to
        ``settle_kinetic_energy`` (at most 100,000 steps) before the next batch.  Batches hold
        ``fill_batch_size`` grains, or by default an area fraction of 0.3 of
        their region (:attr:`batches`).
    fill_gap_d : float
        ``fill_region="silo"`` only: gap between the expected pile top and the
        bottom of a batch's region, in d.
    fill_pile_density : float
        ``fill_region="silo"`` only: grains per d^2 of the settled pile used to
        place each region above it (a looser guess than the pile's ~1.05 keeps
        the region clear of settled grains, which insert/pack would count).
    settle_kinetic_energy : float
        Translational Ek threshold (J) the packing must reach before the outlet opens.
    settle_chunk_steps, settle_max_steps : int
        Ek is checked every ``settle_chunk_steps``; give up after ``settle_max_steps``.
    flow_steps : int
        Steps of discharge before the recording starts (reaching a steady state).
    record_steps : int
        Steps of the recorded stretch; every step is dumped in the record region.
    check_every : int
        Ek is checked for a clog every this many steps during flow and record.
        ``check_every * dt`` must be at least 2 ms: a single grain displaced at
        a removal, falling freely from rest, carries more than 1e-10 J only after
        1.3 ms, and must not be mistaken for a persisting clog.
    clog_kinetic_energy : float
        Translational Ek (J) below which the flow counts as clogged.  Rotational
        Ek is left out of both criteria: a rattler resting against a front/back
        wall spins about y without resistance and keeps 1e-10..1e-9 J for seconds.
    arch_height_d : float
        On a clog, the grains whose centre lies over the outlet (``|x - W/2| <
        D/2``, above ``base - 0.5 d``) and less than this above the lowest of them
        are mirrored below the base, ``z -> base - d - (z - z_lowest)``.
    removal_depth_d : float
        Depth below the base at which a grain wraps to the top (paper: 4 d).
    sparse_every : int
        Interval (steps) of the sparse whole-silo dump and of the wall-force dump.
    energy_every : int
        Interval (steps) of the kinetic-energy series.
    thermo_every : int
        Interval (steps) of LIGGGHTS's thermo lines (the progress source).
    record_margin_x_d, record_below_d, record_above_d : float
        The record region: ``|x - W/2| < D/2 + margin_x``, ``base_z - below <=
        z <= base_z + D + above`` (in d).
    contacts : bool
        Also dump LIGGGHTS's own contact list (compute pair/gran/local) during
        the recording (off by default: it is a validation aid, and big).
    contact_steps : int or None
        Dump contacts for the first this many steps of the recorded stretch
        (a multiple of ``check_every``); None means the whole stretch.
    position_digits, other_digits : int
        Significant digits printed for positions (>= 12) and for the other floats.
    seed : int
        Seed of the random insertion (any positive integer; mapped to primes).
    skin_d : float
        Neighbour-list skin in d.
    """

    outlet_width_d: float = 5.0
    friction: float = 0.5
    dt: float = 1e-5
    silo_width_d: float = 50.0
    silo_height_d: float = 100.0
    depth_d: float = 1.1
    diameter: float = 1e-3
    density: float = 2500.0
    youngs_modulus: float = 5e6
    poisson_ratio: float = 0.45
    restitution: float = 0.3
    gravity: float = STANDARD_GRAVITY
    n_particles: int | None = None
    fill_fraction: float = 0.75
    fill_batch_size: int | None = None
    fill_slab_d: float = 8.0
    fill_batch_steps: int = 4000
    fill_speed: float = 0.5
    fill_region: str = "slab"
    fill_gap_d: float = 1.5
    fill_pile_density: float = 0.95
    settle_kinetic_energy: float = 1e-10
    settle_chunk_steps: int = 1000
    settle_max_steps: int = 1_000_000
    flow_steps: int = 300_000
    record_steps: int = 20_000
    check_every: int = 500
    clog_kinetic_energy: float = 1e-10
    arch_height_d: float = 1.0
    removal_depth_d: float = 4.0
    sparse_every: int = 10_000
    energy_every: int = 100
    thermo_every: int = 1000
    record_margin_x_d: float = 1.5
    record_below_d: float = 2.0
    record_above_d: float = 1.5
    contacts: bool = False
    contact_steps: int | None = None
    position_digits: int = 15
    other_digits: int = 10
    seed: int = 1
    skin_d: float = 0.2

    def __post_init__(self) -> None:
        self._validate()

    # ------------------------------------------------------------------ validation
    def _fail(self, name: str, value: Any, why: str) -> None:
        raise ParameterError(f"parameter {name}={value!r}: {why}")

    def _check_types(self) -> None:
        """Every field has its annotated type (a wrong type is a ParameterError, not a
        TypeError deep in a check or a text that reaches the deck)."""
        for f in dataclasses.fields(self):
            if not f.init:
                continue
            kind, optional = _field_kind(f.type)
            v = getattr(self, f.name)
            if v is None and optional:
                continue
            ok = {
                "bool": isinstance(v, bool),
                "int": isinstance(v, int) and not isinstance(v, bool),
                "float": isinstance(v, int | float) and not isinstance(v, bool)
                and math.isfinite(v),
                "str": isinstance(v, str),
            }[kind]
            if not ok:
                raise _type_error(f.name, kind, optional, v)

    def _validate(self) -> None:  # noqa: C901 - a flat list of checks reads best
        self._check_types()
        pos_float = ("silo_width_d", "silo_height_d", "depth_d", "diameter", "density",
                     "youngs_modulus", "dt", "gravity", "settle_kinetic_energy",
                     "clog_kinetic_energy", "fill_slab_d", "arch_height_d", "removal_depth_d",
                     "skin_d", "outlet_width_d")
        for name in pos_float:
            v = getattr(self, name)
            if not isinstance(v, int | float) or isinstance(v, bool) or not math.isfinite(v) \
                    or v <= 0:
                self._fail(name, v, "must be a finite number > 0")
        pos_int = ("fill_batch_steps", "settle_chunk_steps", "settle_max_steps", "record_steps",
                   "check_every", "sparse_every", "energy_every", "thermo_every", "seed")
        for name in pos_int:
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v <= 0:
                self._fail(name, v, "must be an integer > 0")
        for name in ("n_particles", "fill_batch_size"):
            v = getattr(self, name)
            if v is not None and (not isinstance(v, int) or isinstance(v, bool) or v < 1):
                self._fail(name, v, "must be an integer >= 1 or None")
        if not isinstance(self.flow_steps, int) or isinstance(self.flow_steps, bool) \
                or self.flow_steps < 0:
            self._fail("flow_steps", self.flow_steps, "must be an integer >= 0")
        if not math.isfinite(self.friction) or self.friction < 0:
            self._fail("friction", self.friction, "friction must be >= 0 (paper: 0.25-0.75)")
        if not 0.0 < self.restitution <= 1.0:
            self._fail("restitution", self.restitution, "must lie in (0, 1]")
        if not -1.0 < self.poisson_ratio < 0.5:
            self._fail("poisson_ratio", self.poisson_ratio, "must lie in (-1, 0.5)")
        if self.outlet_width_d <= 1.0:
            self._fail("outlet_width_d", self.outlet_width_d,
                       "the outlet must be wider than one grain (D/d > 1)")
        if self.outlet_width_d >= self.silo_width_d - 2.0:
            self._fail("outlet_width_d", self.outlet_width_d,
                       f"D must be < W - 2 d = {self.silo_width_d - 2.0:g} d; widen the silo "
                       "(silo_width_d) or shrink the outlet")
        if not 1.0 < self.depth_d < 2.0:
            self._fail("depth_d", self.depth_d, "a quasi-2D cell needs 1 < depth/d < 2 "
                       "(paper: 1.1)")
        if self.position_digits < 12 or self.position_digits > 17:
            self._fail("position_digits", self.position_digits,
                       "positions need 12..17 significant digits (%g's 6 fakes collisions)")
        if not 6 <= self.other_digits <= 17:
            self._fail("other_digits", self.other_digits, "must lie in 6..17")
        if self.check_every * self.dt < 2e-3:
            self._fail("check_every", self.check_every,
                       f"check_every * dt must be >= 2 ms (now {self.check_every * self.dt:g} s) "
                       "so that a grain just displaced below the base is not read as a clog")
        if self.record_steps % self.check_every:
            self._fail("record_steps", self.record_steps,
                       f"must be a multiple of check_every={self.check_every}")
        if self.flow_steps % self.check_every:
            self._fail("flow_steps", self.flow_steps,
                       f"must be a multiple of check_every={self.check_every}")
        if self.contact_steps is not None:
            if not self.contacts:
                self._fail("contact_steps", self.contact_steps, "needs contacts=True")
            if (not isinstance(self.contact_steps, int) or self.contact_steps <= 0
                    or self.contact_steps > self.record_steps
                    or self.contact_steps % self.check_every):
                self._fail("contact_steps", self.contact_steps,
                           f"must be a multiple of check_every={self.check_every} in "
                           f"(0, record_steps={self.record_steps}] or None")
        if self.removal_depth_d < self.record_below_d + 0.5 or self.removal_depth_d < 2.0:
            self._fail("removal_depth_d", self.removal_depth_d,
                       "must be >= 2 d and exceed record_below_d + 0.5 d")
        if self.arch_height_d > self.removal_depth_d - 1.5:
            self._fail("arch_height_d", self.arch_height_d,
                       "must be <= removal_depth_d - 1.5 (displaced grains must land above "
                       "the wrap depth)")
        for name in ("record_margin_x_d", "record_below_d", "record_above_d"):
            if getattr(self, name) < 0:
                self._fail(name, getattr(self, name), "must be >= 0")
        if self.outlet_width_d / 2 + self.record_margin_x_d > self.silo_width_d / 2:
            self._fail("record_margin_x_d", self.record_margin_x_d,
                       "the record region is wider than the silo")
        if self.fill_region not in FILL_REGIONS:
            self._fail("fill_region", self.fill_region, f"must be one of {FILL_REGIONS}")
        if not isinstance(self.fill_gap_d, int | float) or isinstance(self.fill_gap_d, bool) \
                or not math.isfinite(self.fill_gap_d) or self.fill_gap_d < 0.5:
            self._fail("fill_gap_d", self.fill_gap_d, "must be a number >= 0.5 (d)")
        if not isinstance(self.fill_pile_density, int | float) \
                or isinstance(self.fill_pile_density, bool) \
                or not 0.5 <= self.fill_pile_density <= 1.15:
            self._fail("fill_pile_density", self.fill_pile_density,
                       "must lie in [0.5, 1.15] grains per d^2 (a settled monolayer: ~1.05)")
        if self.fill_speed < 0:
            self._fail("fill_speed", self.fill_speed, "must be >= 0")
        if not 0.05 <= self.fill_fraction <= 0.9:
            self._fail("fill_fraction", self.fill_fraction, "must lie in [0.05, 0.9]")
        n = self.n_total
        if n < 1:
            self._fail("n_particles", self.n_particles, "must be >= 1")
        # ~1.05 grains per d^2 in a random monolayer: the pile must stay below the slab.
        pile_d = n / (1.05 * self.silo_width_d)
        if pile_d > self.silo_height_d - self.fill_slab_d - 2.0:
            self._fail("n_particles", n,
                       f"the pile (~{pile_d:.0f} d) would reach the insertion slab; raise "
                       f"silo_height_d (now {self.silo_height_d:g}) or insert fewer grains")
        t = self.fill_batch_steps * self.dt
        if self.fill_region == "silo":
            t = math.inf  # every batch settles before the next is inserted
        fallen = self.fill_speed * t + 0.5 * self.gravity * t * t
        if fallen < (self.fill_slab_d + 1.0) * self.diameter:
            # insert/pack tops the slab up to the batch size: grains still in it would be counted
            self._fail("fill_batch_steps", self.fill_batch_steps,
                       f"a batch falls only {fallen / self.diameter:.1f} d in that time, less than "
                       f"the slab height + 1 d ({self.fill_slab_d + 1.0:g} d); raise "
                       "fill_batch_steps or fill_speed")
        if self.fill_region == "slab" and self.batch_size > self.max_batch_size:
            self._fail("fill_batch_size", self.fill_batch_size,
                       f"at most {self.max_batch_size} grains fit in the insertion slab")
        t_c = self.contact_time(1.0)
        if self.dt > t_c / 8.0:
            self._fail("dt", self.dt, f"must resolve the Hertz contact (t_c at 1 m/s = "
                       f"{t_c:.2e} s); use dt <= t_c/8")

    # ------------------------------------------------------------------ derived, SI
    def contact_time(self, speed: float = REFERENCE_SPEED) -> float:
        """Hertz contact time of two grains colliding head-on at ``speed`` m/s, s.

        :func:`collisio.physics.hertz_contact_time` of this deck's material.
        """
        return hertz_contact_time(self.diameter, self.density, self.youngs_modulus,
                                  self.poisson_ratio, speed=speed)

    @property
    def radius(self) -> float:
        """Grain radius in m."""
        return self.diameter / 2.0

    @property
    def outlet_width(self) -> float:
        """D in m."""
        return self.outlet_width_d * self.diameter

    @property
    def silo_width(self) -> float:
        """W in m."""
        return self.silo_width_d * self.diameter

    @property
    def silo_height(self) -> float:
        """H in m (base to the top of the periodic box)."""
        return self.silo_height_d * self.diameter

    @property
    def depth(self) -> float:
        """Cell depth in m."""
        return self.depth_d * self.diameter

    @property
    def outlet_center_x(self) -> float:
        """x of the outlet centre in m (W/2)."""
        return self.silo_width / 2.0

    @property
    def base_z(self) -> float:
        """z of the base in m (0)."""
        return 0.0

    @property
    def mass(self) -> float:
        """Grain mass in kg."""
        return self.density * math.pi * self.diameter**3 / 6.0

    @property
    def max_batch_size(self) -> int:
        """Most grains one batch may insert (area fraction 0.45 of the slab)."""
        slab_area = (self.silo_width_d - 1.0) * (self.fill_slab_d - 1.0)
        return max(1, int(0.45 * slab_area / (math.pi / 4.0)))

    @property
    def batch_size(self) -> int:
        """Grains per filling batch."""
        if self.fill_batch_size is not None:
            return int(self.fill_batch_size)
        slab_area = (self.silo_width_d - 1.0) * (self.fill_slab_d - 1.0)
        return max(1, min(self.n_total, int(0.3 * slab_area / (math.pi / 4.0))))

    @property
    def n_total(self) -> int:
        """Grains inserted in total (requested)."""
        if self.n_particles is not None:
            return int(self.n_particles)
        return max(1, int(round(1.05 * self.silo_width_d * self.silo_height_d
                                * self.fill_fraction)))

    @property
    def batches(self) -> list[int]:
        """Grains in each filling batch, in order."""
        if self.fill_region == "silo":
            return [n for n, _ in self.fill_plan]
        return self._slab_batches()

    @property
    def fill_plan(self) -> list[tuple[int, float]]:
        """Each batch as (grains, bottom of its region in d above the base).

        ``fill_region="slab"``: every region is the top slab.  ``"silo"``: the
        region of a batch starts ``fill_gap_d`` above the pile the earlier
        batches make at ``fill_pile_density`` grains per d^2 (but at most
        ``fill_slab_d`` below the top) and ends 0.5 d below the top; it holds
        ``fill_batch_size`` grains or an area fraction of 0.3, at most 0.45.
        """
        top = self.silo_height_d
        slab_lo = top - self.fill_slab_d
        if self.fill_region == "slab":
            return [(n, slab_lo) for n in self._slab_batches()]
        plan: list[tuple[int, float]] = []
        placed = 0
        while placed < self.n_total:
            pile = placed / (self.fill_pile_density * self.silo_width_d)
            lo = min(pile + self.fill_gap_d, slab_lo)
            area = (self.silo_width_d - 1.0) * (top - 0.5 - lo)
            cap = max(1, int(0.45 * area / (math.pi / 4.0)))
            want = (self.fill_batch_size if self.fill_batch_size is not None
                    else max(1, int(0.3 * area / (math.pi / 4.0))))
            nb = min(want, cap, self.n_total - placed)
            plan.append((nb, lo))
            placed += nb
        return plan

    def _slab_batches(self) -> list[int]:
        n, b = self.n_total, self.batch_size
        out = [b] * (n // b)
        if n % b:
            out.append(n % b)
        return out

    def to_dict(self) -> dict[str, Any]:
        """All parameters as a JSON-friendly dict (the sidecar's ``parameters``)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.init}

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> SiloParams:
        """Build from a dict, rejecting unknown names with a :class:`ParameterError`."""
        known = {f.name for f in dataclasses.fields(cls) if f.init}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ParameterError(f"unknown silo parameter(s): {', '.join(unknown)}; known: "
                                 f"{', '.join(sorted(known))}")
        return cls(**values)

    def replace(self, **changes: Any) -> SiloParams:
        """A validated copy with some parameters changed."""
        return dataclasses.replace(self, **changes)
