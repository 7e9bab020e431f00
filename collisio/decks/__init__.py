"""collisio.decks: the bundled LIGGGHTS 3.8 quasi-2D silo deck and :func:`simulate`.

``SiloParams`` holds and validates every deck parameter; ``render_deck`` turns
them into a LIGGGHTS input; ``simulate`` runs it and writes the run folder with
its ``run.json`` sidecar.  Nothing heavy is imported here.
"""

from collisio.decks.deck import DeckFiles, render_deck, write_base_stl
from collisio.decks.params import SiloParams, hertz_contact_time
from collisio.decks.simulate import Progress, is_finished, simulate

__all__ = ["DeckFiles", "Progress", "SiloParams", "hertz_contact_time", "is_finished",
           "render_deck", "simulate", "write_base_stl"]
