"""collisio.events: contact kernels, collision events and the extraction pipeline.

Public API: :func:`extract` (frames -> store), :func:`run` (dump files -> store),
:class:`EventExtractor`, the kernels :func:`find_contacts` and
:func:`match_sorted`, and :class:`DataQualityWarning`.  Submodules import
numba lazily only in the sense that kernels compile on first call.
"""

from collisio.events.extractor import EventExtractor, ExtractorConfig
from collisio.events.guards import DataQualityWarning, hertz_contact_time
from collisio.events.kernels import find_contacts, match_sorted, pair_keys, split_keys
from collisio.events.pipeline import extract
from collisio.events.runner import run

__all__ = ["DataQualityWarning", "EventExtractor", "ExtractorConfig", "extract",
           "find_contacts", "hertz_contact_time", "match_sorted", "pair_keys", "run",
           "split_keys"]
