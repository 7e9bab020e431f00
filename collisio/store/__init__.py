"""collisio.store."""
