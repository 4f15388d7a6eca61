"""Frequency-domain buffeting, flutter analysis and response statistics."""
