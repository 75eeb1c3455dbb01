"""Finite-element pantograph-catenary reference model (paper Eq. 1), validated against EN 50318."""
