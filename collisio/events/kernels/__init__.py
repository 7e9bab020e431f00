"""numba kernels: contact search with a cell list, and a sorted-merge diff of contact sets.

Both kernels take arrays and return arrays.  They are decorated with
``@njit(cache=True, nogil=True)`` and therefore compile on their first call (never at
import); the compiled code is cached on disk beside this module.  The public
wrappers (:func:`find_contacts`, :func:`match_sorted`) validate their input and
carry the documentation; the ``_*_kernel`` functions are the compiled tier.

A contact is a pair of spheres with ``|x_i - x_j| < r_i + r_j``; along a
periodic axis the displacement is the minimum image.  Pairs are identified by
an int64 *key* ``id_i * 2**32 + id_j`` with ``id_i < id_j``, so that sorting by
key is sorting by ``(id_i, id_j)``.

The cell grid is chosen per frame from the data: cells at least one cut-off
wide, so an axis along which the particles (or a periodic box) span less than
two cut-offs gets a single cell layer.  A quasi-2D silo slab (1.1 d deep) thus
gets a 2D grid, searched by :func:`_layer_search` (a half stencil of two strips
per particle: the forward part of its own, and three cells of the next row);
other grids use the 3D half stencil of :func:`_strip_search`.  Both give the
same pairs, in the same order, as the brute-force twin in the tests.

Per frame, :func:`_contacts_kernel` runs: one scan (finiteness, extent,
largest radius); the binning (which counts the cells as it goes); a stable
counting sort into cell order that scatters each particle's wrapped
coordinates and search radius into one interleaved array; the half-stencil
search, which writes every candidate branch-free as a packed int64 row pair
and its squared distance; and a counting sort by the first row that
insertion-sorts each pair into its row's bucket as it places it and forms the
overlap.  The hot loops index with unsigned integers, for which numba emits
no negative-index wrap-around code (about a tenth of the search).  Measured
here and slower (so not used): a full-stencil search in row order that emits
the pairs in ``(i, j)`` order with no sort (twice the candidates, 1.4x the
time), fixed-count masked candidate slots, and one loop over both strips of a
particle.

The kernels are split by job: :mod:`.search` (the cell-list contact search and
the contact geometry), :mod:`.diff` (the sorted merges of one frame's pairs with
the open contacts), :mod:`.tolerances` (the rounding bounds of printed
positions), :mod:`.keys` (int64 pair keys), :mod:`.kinematic` (the kinematic ``%g``
correction's bounds, thresholds and begin steps) and :mod:`.kinmerge` (its contact step
fused into one pass).
"""

from __future__ import annotations

from collisio.events.kernels.diff import match_sorted, take_pairs, update_contacts
from collisio.events.kernels.keys import KEY_SHIFT, pair_keys, row_pair_keys, split_keys
from collisio.events.kernels.search import (
    ContactWorkspace,
    begin_columns,
    contact_geometry,
    find_contacts,
)
from collisio.events.kernels.tolerances import near_tolerance, pair_tolerance_kernel

__all__ = ["KEY_SHIFT", "ContactWorkspace", "begin_columns", "contact_geometry", "find_contacts",
           "match_sorted", "near_tolerance", "pair_keys", "pair_tolerance_kernel",
           "row_pair_keys", "split_keys", "take_pairs", "update_contacts"]
