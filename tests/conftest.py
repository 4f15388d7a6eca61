"""Shared pytest configuration.

Tests run on CPU in float64 unless they say otherwise. Plots are written with the Agg backend.
"""

import os

os.environ.setdefault("MPLBACKEND", "Agg")
