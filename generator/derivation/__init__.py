"""Symbolic derivation: the arm's intermediates (arm.py) and one module per algorithm,
all writing small named expressions on a Tape; paper_formulation.py is the paper's method."""
