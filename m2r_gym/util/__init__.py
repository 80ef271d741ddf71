"""Helpers every layer may use: optional libraries, package data, timing and the Ray session."""
