"""collisio.observables."""
