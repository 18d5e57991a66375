"""The model input: the one validated model (chain.py) and the loaders that make it (planar TOML and
--links, URDF and xacro, MJCF, DH, overlays, example-robot-data paths), with the number rules and
the safe file reader."""
