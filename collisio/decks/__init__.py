"""collisio.decks."""
