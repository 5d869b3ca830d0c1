"""segame_planner."""
