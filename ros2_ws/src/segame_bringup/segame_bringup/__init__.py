"""One supervisor for a facility: every node of one description file as its own process."""
