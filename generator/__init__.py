"""Robot dynamics: sympy derivation, embeddable C99 generation."""

__version__ = "0.2.0"
