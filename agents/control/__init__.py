"""control layer of agents."""
