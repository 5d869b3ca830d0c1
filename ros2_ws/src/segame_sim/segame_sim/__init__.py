"""segame_sim."""
