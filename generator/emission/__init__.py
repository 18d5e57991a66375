"""Emission: the C API registry, the C printer, the statement lists of the functions, rendering
through the templates and the all-or-nothing output writer."""
