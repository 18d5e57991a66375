"""Spatial kinematic trees with a fixed base (a serial chain the case parents[i] = i - 1):
z-aligned link frames (frames.py, joints.py; topology in derivation/tree.py) and one module
per algorithm (newton_euler, mass_matrix, energy, kinematics, coriolis), behind the API's
dynamics interface (dynamics.py)."""
