"""collisio.readers."""
