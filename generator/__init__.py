"""Planar serial-robot dynamics: sympy derivation, embeddable C99 generation."""

__version__ = "0.1.0"
