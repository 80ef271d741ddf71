"""Evaluation: the protocol (held-out assemblies, seeds), agents, episodes, statistics and reports."""
