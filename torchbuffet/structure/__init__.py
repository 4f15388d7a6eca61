"""Structural models: 3-D frame FE, initial equilibrium, prestressed modes and modal reduction."""
