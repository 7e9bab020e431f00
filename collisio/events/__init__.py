"""collisio.events."""
