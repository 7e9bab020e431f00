"""``np.searchsorted`` for the compiled kernels, without numba's ``arraymath`` module.

numba implements ``np.searchsorted`` in ``numba.np.arraymath``, which imports
``numba.np.linalg`` and ``scipy`` with it.  A cached kernel that calls it imports that
module when its machine code is loaded: about 0.13 s of every fresh process (127
modules), for the one kernel of each extraction that searches (the kinematic contact
step, the block kernel).  :func:`search_left` is the same search as a loop.
"""

from __future__ import annotations

from collisio.jit import njit

__all__ = ["search_left"]


@njit(cache=True, nogil=True, inline="always")
def search_left(a, v):  # pragma: no cover - compiled
    """``np.searchsorted(a, v)`` (``side="left"``) for a sorted 1-d array without NaN.

    Parameters
    ----------
    a : ndarray, shape (n,)
        Sorted in increasing order (ties allowed).
    v : scalar
        The value searched for.

    Returns
    -------
    int
        The first index ``k`` with ``a[k] >= v`` (``n`` when there is none).
    """
    lo = 0
    hi = a.shape[0]
    while lo < hi:
        mid = (lo + hi) >> 1
        if a[mid] < v:
            lo = mid + 1
        else:
            hi = mid
    return lo
