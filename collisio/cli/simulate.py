"""``collisio simulate``: run the bundled LIGGGHTS silo deck (thin over :func:`simulate`)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import click

from collisio.errors import ParameterError


def _parse_set(values: tuple[str, ...]) -> dict[str, Any]:
    """``--set NAME=VALUE`` items, each checked against its field's type."""
    from collisio.decks.params import parse_value

    out: dict[str, Any] = {}
    for item in values:
        if "=" not in item:
            raise ParameterError(f"--set {item!r}: expected NAME=VALUE, e.g. "
                                 "--set check_every=1000")
        name, raw = item.split("=", 1)
        try:
            out[name.strip()] = parse_value(name.strip(), raw)
        except ParameterError as exc:
            raise ParameterError(f"--set {name.strip()}: {exc}") from None
    return out


@click.command("simulate")
@click.argument("out_dir", type=click.Path(file_okay=False, path_type=Path))
@click.option("-D", "--outlet", "outlet", type=float, default=5.0, show_default=True,
              help="Outlet width D in grain diameters.")
@click.option("--mu", type=float, default=0.5, show_default=True, help="Friction coefficient.")
@click.option("--dt", type=float, default=1e-5, show_default=True, help="Time step (s).")
@click.option("-W", "--width", type=float, default=50.0, show_default=True,
              help="Silo width W in d.")
@click.option("-H", "--height", type=float, default=100.0, show_default=True,
              help="Silo height H in d.")
@click.option("--depth", type=float, default=1.1, show_default=True, help="Depth in d.")
@click.option("-N", "--particles", type=int, default=None,
              help="Grains to insert (default: fill about 75 % of H).")
@click.option("--flow-steps", type=int, default=300_000, show_default=True,
              help="Discharge steps before the recording.")
@click.option("--record-steps", type=int, default=20_000, show_default=True,
              help="Recorded steps (every step dumped near the outlet).")
@click.option("--sparse-every", type=int, default=10_000, show_default=True,
              help="Interval of the whole-silo and wall-force dumps (steps).")
@click.option("--contacts/--no-contacts", default=False, show_default=True,
              help="Also dump LIGGGHTS's contact list (compute pair/gran/local).")
@click.option("--contact-steps", type=int, default=None,
              help="Dump contacts only for the first this many recorded steps "
                   "(implies --contacts).")
@click.option("--seed", type=int, default=1, show_default=True, help="Insertion seed.")
@click.option("--set", "extra", multiple=True, metavar="NAME=VALUE",
              help="Any other SiloParams field, e.g. --set check_every=1000 (repeatable).")
@click.option("--np", "nprocs", type=int, default=1, show_default=True,
              help="MPI ranks (1: serial).")
@click.option("--no-compress", is_flag=True, help="Keep the dumps as plain text.")
@click.option("--force", is_flag=True, help="Overwrite a finished run in OUT_DIR.")
@click.option("--liggghts", default="liggghts", show_default=True, help="LIGGGHTS executable.")
@click.pass_context
def command(ctx: click.Context, out_dir: Path, outlet: float, mu: float, dt: float,
            width: float, height: float, depth: float, particles: int | None, flow_steps: int,
            record_steps: int, sparse_every: int, contacts: bool, contact_steps: int | None,
            seed: int, extra: tuple[str, ...], nprocs: int, no_compress: bool, force: bool,
            liggghts: str) -> None:
    """Run the paper's quasi-2D silo with LIGGGHTS into OUT_DIR and write OUT_DIR/run.json."""
    from collisio.decks.params import SiloParams
    from collisio.decks.simulate import simulate

    values: dict[str, Any] = dict(
        outlet_width_d=outlet, friction=mu, dt=dt, silo_width_d=width, silo_height_d=height,
        depth_d=depth, n_particles=particles, flow_steps=flow_steps, record_steps=record_steps,
        sparse_every=sparse_every, contacts=contacts or contact_steps is not None,
        contact_steps=contact_steps, seed=seed)
    values.update(_parse_set(extra))
    params = SiloParams.from_dict(values)
    quiet = bool((ctx.obj or {}).get("quiet"))

    bar = None
    if not quiet:
        from tqdm import tqdm

        bar = tqdm(total=1, unit="step", unit_scale=True, dynamic_ncols=True,
                   desc="setup", leave=True)

    def progress(rep: Any) -> None:
        if bar is None:
            return
        bar.total = max(rep.total_steps, rep.step)
        if rep.stage != bar.desc:
            bar.set_description(rep.stage, refresh=False)
        bar.update(rep.step - bar.n)

    try:
        path = simulate(params, out_dir, np=nprocs, progress=progress,
                        compress=not no_compress, overwrite=force, liggghts=liggghts)
    finally:
        if bar is not None:
            bar.close()
    info = json.loads(path.read_text())
    if not quiet:
        st = info["stages"]
        click.echo(f"wrote {path}: {info['n_particles']} grains, opened at step "
                   f"{st['open_step']}, recorded steps {st['record_start_step']}.."
                   f"{st['record_end_step']}, {len(info['clogs'])} clog(s), "
                   f"{info['timing']['seconds_per_step']:.2e} s/step")
