"""Spatial serial chains: z-aligned link frames (frames.py, joints.py) and one module per
algorithm (newton_euler, mass_matrix, energy, kinematics, coriolis), behind the API's
dynamics interface (dynamics.py)."""
