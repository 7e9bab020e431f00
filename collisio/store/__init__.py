"""collisio.store: the append-only, resumable, crash-safe event store."""

from collisio.store.eventstore import MANIFEST, EventStore

__all__ = ["MANIFEST", "EventStore"]
