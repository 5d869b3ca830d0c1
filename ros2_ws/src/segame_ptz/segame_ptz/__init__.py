"""segame_ptz."""
