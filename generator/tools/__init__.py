"""Tools built on the generated code: firmware images, identification, the closed-form equations,
plots and the README's generated tables."""
