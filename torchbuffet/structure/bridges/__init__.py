"""Bridge presets built from published geometry (e.g. the Qingzhou cable-stayed bridge)."""
