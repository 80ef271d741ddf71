"""Tools around the package: speed benchmarks, soak tests, training sweeps and the generated doc blocks."""
