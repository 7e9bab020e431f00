"""collisio.fits."""
