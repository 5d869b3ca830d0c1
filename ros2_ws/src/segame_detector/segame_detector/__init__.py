"""The drone detector: a camera's video and pan state in, sightings (bearing, elevation in the map frame) out."""
