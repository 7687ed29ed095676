"""evaluation layer of agents."""
