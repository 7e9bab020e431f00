"""collisio.fits: the paper's fits with standard errors and goodness of fit.

Every fit takes plain arrays (numpy; xarray only in :func:`table_one`) and
returns a :class:`FitResult`.
"""

from collisio.fits.avalanche import AvalancheComparison, fit_avalanche_growth
from collisio.fits.avalanche_mle import fit_avalanche_growth_censored
from collisio.fits.least_squares import fit_curve
from collisio.fits.models import (
    beverloo_2d,
    broken_power_law,
    eq12,
    exit_velocity,
    fit_beverloo_2d,
    fit_eq12,
    fit_exit_velocity,
    fit_power_crossover,
)
from collisio.fits.result import FitResult
from collisio.fits.table import TABLE_ONE_ROWS, table_one
from collisio.fits.tails import fit_powerlaw_tail, powerlaw_pdf

__all__ = [
    "TABLE_ONE_ROWS",
    "AvalancheComparison",
    "FitResult",
    "beverloo_2d",
    "broken_power_law",
    "eq12",
    "exit_velocity",
    "fit_avalanche_growth",
    "fit_avalanche_growth_censored",
    "fit_beverloo_2d",
    "fit_curve",
    "fit_eq12",
    "fit_exit_velocity",
    "fit_power_crossover",
    "fit_powerlaw_tail",
    "powerlaw_pdf",
    "table_one",
]
