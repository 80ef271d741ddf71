"""Learning: loading trained agents, the SB3 and RLlib glue, and the gait student distilled from the experts."""
