"""learning layer of agents."""
