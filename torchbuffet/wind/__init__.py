"""Turbulent wind fields: mean profiles, spectra, coherence, covariance, AR and SRM generators."""
