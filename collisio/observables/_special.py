"""The two special functions the observables need, without importing ``scipy`` on the way.

``scipy.special`` costs 0.15-0.3 s to import here (it pulls in ``scipy._lib``'s
array-API layer, which imports ``numpy.f2py``), more than the whole projection
of a stored run; the re-run of ``collisio analyze`` does without it:

- :func:`normal_cdf` is ``scipy.special.ndtr`` written with the C library's
  ``erf``/``erfc`` (``math.erf``, ``math.erfc``), the same split as Cephes'
  ``ndtr``; it agrees with ``ndtr`` to 1 ulp (2.3e-16 absolute);
- :func:`chi2_upper_quantile` is ``scipy.special.chdtri(k, 1 - p)``; the
  values at ``p = 0.99``, ``k = 1..64`` (the blocking test's thresholds, for
  series up to 2**64 samples) are tabulated as ``chdtri`` computes them (a test
  checks every entry against it bit for bit), other ``p`` or ``k`` call
  ``scipy.special`` (imported then).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

__all__ = ["chi2_upper_quantile", "normal_cdf"]

#: ``float(scipy.special.chdtri(k, 1.0 - 0.99))`` for ``k = 1 .. 64``, as ``repr`` prints it.
CHI2_QUANTILE_99 = (
    6.6348966010212145, 9.21034037197618, 11.344866730144373, 13.276704135987622,
    15.08627246938899, 16.811893829770927, 18.475306906582357, 20.090235029663233,
    21.665994333461924, 23.209251158954356, 24.724970311318277, 26.216967305535853,
    27.68824961045705, 29.141237740672796, 30.57791416689249, 31.999926908815176,
    33.40866360500461, 34.805305734705065, 36.19086912927004, 37.56623478662507,
    38.93217268351607, 40.289360437593864, 41.638398118858476, 42.97982013935165,
    44.31410489621915, 45.64168266628317, 46.962942124751436, 48.27823577031548,
    49.58788447289881, 50.89218131151707, 52.19139483319193, 53.48577183623535, 54.77553976011035,
    56.06090874778906, 57.3420734338592, 58.61921450168706, 59.89250004508689, 61.1620867636897,
    62.4281210161849, 63.690739751564465, 64.9500713352112, 66.20623628399322, 67.45934792232582,
    68.7095129693454, 69.95683206583814, 71.20140024831149, 72.44330737654823, 73.68263852010573,
    74.91947430847816, 76.1538912490127, 77.38596201613736, 78.6157557150025, 79.84333812225145,
    81.0687719062971, 82.29211682919967, 83.51342993198946, 84.73276570506393, 85.95017624510335,
    87.16571139978757, 88.37941890144937, 89.59134449068712, 90.80153203083871, 92.01002361413214,
    93.21685966023843,
)

_erf = np.frompyfunc(math.erf, 1, 1)
_erfc = np.frompyfunc(math.erfc, 1, 1)
_SQRT1_2 = math.sqrt(0.5)


def normal_cdf(x: np.ndarray) -> np.ndarray:
    """Standard normal CDF (as ``scipy.special.ndtr``, to 1 ulp), elementwise.

    ``0.5 + 0.5 erf(x / sqrt 2)`` for ``|x| < 1``, else ``0.5 erfc(|x| / sqrt 2)``
    or one minus it: the tails without cancellation.

    Parameters
    ----------
    x : ndarray, shape (n,)
        Points (1).

    Returns
    -------
    ndarray, shape (n,), float64
        NaN where ``x`` is NaN.
    """
    z = np.asarray(x, dtype=np.float64) * _SQRT1_2
    y = np.empty(z.shape)
    centre = np.abs(z) < _SQRT1_2
    y[centre] = 0.5 + 0.5 * _erf(z[centre]).astype(np.float64)
    tails = ~centre
    zt = z[tails]
    half = 0.5 * _erfc(np.abs(zt)).astype(np.float64)
    y[tails] = np.where(zt > 0, 1.0 - half, half)
    return y


@lru_cache(maxsize=256)
def chi2_upper_quantile(p: float, k: int) -> float:
    """The x with ``P(chi2_k <= x) = p``, i.e. ``scipy.stats.chi2.ppf(p, k)``.

    ``scipy.special.chdtri(k, 1 - p)``, the inverse of the chi-square survival
    function: from :data:`CHI2_QUANTILE_99` at ``p = 0.99``, ``k <= 64``.

    Parameters
    ----------
    p : float
        Probability, 0 < p < 1.
    k : int
        Degrees of freedom, >= 1.

    Returns
    -------
    float
        The quantile (1).
    """
    if not (0.0 < p < 1.0) or k < 1:
        raise ValueError(f"chi2_upper_quantile needs 0 < p < 1 and k >= 1, got {p}, {k}")
    if p == 0.99 and k <= len(CHI2_QUANTILE_99):
        return CHI2_QUANTILE_99[int(k) - 1]
    from scipy.special import chdtri

    return float(chdtri(k, 1.0 - p))
