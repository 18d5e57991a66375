"""Verification: the reference engines (Pinocchio, MuJoCo), compare, the stored reference data,
the generated self-test, the paper's case and the project's one error measure."""
