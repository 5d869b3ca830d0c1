"""Fuses drone sightings from several cameras into 3-D tracks (docs/tracker.md)."""
