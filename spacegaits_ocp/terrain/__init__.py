"""Terrain: paths, areas, terrain files and their generators (seed 001, sections 3.2-3.5)."""
