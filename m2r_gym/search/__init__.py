"""Search over controllers and gaits: gain tuning (Optuna), gait search (CMA-ES) and the expert library."""
