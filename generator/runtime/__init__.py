"""Runtime: compiling generated C with the host compiler, loading it with ctypes, the Python API."""
