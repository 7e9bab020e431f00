"""collisio.cli."""
