"""collisio.decks: the bundled LIGGGHTS 3.8 quasi-2D silo deck and :func:`simulate`.

``SiloParams`` holds and validates every deck parameter; ``render_deck`` turns
them into a LIGGGHTS input; ``simulate`` runs it and writes the run folder with
its ``run.json`` sidecar.  Nothing heavy is imported here.
"""

import warnings

from collisio.decks.deck import DeckFiles, render_deck, write_base_stl
from collisio.decks.params import SiloParams
from collisio.decks.simulate import Progress, is_finished, simulate

__all__ = ["DeckFiles", "Progress", "SiloParams", "is_finished", "render_deck", "simulate",
           "write_base_stl"]


def hertz_contact_time(params: SiloParams, speed: float = 0.1) -> float:
    """Deprecated: :meth:`SiloParams.contact_time` (one ``hertz_contact_time``, in
    :mod:`collisio.physics`, takes the material values)."""
    warnings.warn("collisio.decks.hertz_contact_time(params, speed) is now "
                  "params.contact_time(speed); the old name goes in the next release",
                  DeprecationWarning, stacklevel=2)
    return params.contact_time(speed)
