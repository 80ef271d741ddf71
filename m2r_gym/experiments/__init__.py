"""Experiments: the main comparison (``m2r compare``), the benchmark card and the paper's experiments."""
