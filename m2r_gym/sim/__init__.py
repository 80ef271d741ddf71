"""Simulation: an assembly's MuJoCo model, the plant's physical effects, the hardware presets, rendering."""
