"""The host-only vector shim <name>_simd.c (templates/simd/): every generated function f as
<name>_f_simd(count, ...), which evaluates `count` states W at a time, W lanes of a GCC/Clang
vector type (`__attribute__((vector_size))`), W = 2, 4 or 8 doubles (4, 8 or 16 floats).

Inside, structure of arrays: the vector twin of f (static <name>_simd_f) is f's own statement
list (c_functions.py) printed by VectorCPrinter with the real type replaced by the vector type
<name>_simd_real, so every lane performs the scalar code's operations in the same order (the
kernels of templates/kernels.j2 and the sin/cos prologue of templates/trig.j2 are rendered
with that type too). Outside, the API's array-of-states layout of the batch shim (batch.py):
state k's q is q[k * nq ...], its qd qd[k * n ...] (n = nv, the degrees of freedom, which
the kernels' loops run over); each group of W states is gathered into the lanes, and the lanes
are scattered back. A last group of fewer than W states is padded with copies of its last
state, whose results are not stored.

Per-lane status, no lane touching another: the scalar function returns at its first failure
(parameters or inputs not finite, a pivot of H not positive, outputs not finite); the vector
twin computes every lane to the end (IEEE arithmetic: a failed lane's infinities and NaNs stay
in its lane), records each failure as a lane mask and gives each lane the status the scalar
code returns for it. A failed lane's outputs are not written. The inline sin/cos decides per
lane, as the scalar code decides per state: a lane with an angle of a block out of the
polynomial's range takes libm's values for that block.

Three places reach the scalar code's results by other, cheaper operations, exactly: the
finiteness checks sum x - x over a lane's inputs (outputs), +0 while all are finite and NaN
from the first that is not, one comparison at the end instead of a mask per value; the
inline sin/cos takes its quadrant k mod 4 from the two low bits of the rounded k + shift
(k + 2^51 in its mantissa, 2^22 in float) and picks +-sr or +-cr by bit masks, which is what
the scalar products with even_part, odd_part in {-1, +0, 1} give, + 0 turning -0 into +0 as
there (simd.c.j2); and a whole group of W states is gathered (scattered) as one vector
constructor per value, the group's states being contiguous. Measured on the planar 7-link
arm at -O3 -march=native (gcc 12.2, AMD EPYC with AVX-512, 8 lanes): forward dynamics from
19.7 to 17.0 ns a state (the status by mask algebra too), the scalar loop's 87.6: 5.1x.

With the scalar code's operations in the same order, each lane is bit for bit the scalar
function's result wherever the compiler evaluates both as written: IEEE double or single
arithmetic without contraction into FMA (gcc -std=c99, the build's flags, turns it off;
otherwise -ffp-contract=off), no -ffast-math. tests/generated/test_simd.py checks it. One
exception, measured with gcc 12.2: where FMA is enabled (-mfma, -march=native on x86-64)
its SLP vectoriser fuses a few a*b +- c pairs of the *scalar* code into vfmaddsub /
vfmsubadd even under -ffp-contract=off; the vector code is unchanged by -mfma, and the two
then agree to rounding (1e-13 relative in the test), not bit for bit.

A model with quaternions in q (q of nq entries, the rest of nv): as source.c.j2's functions,
a status twin checks q's nq entries finite, then each quaternion's length
|sqrt(x x + y y + z z + w w) - 1| <= the tolerance (a lane mask, NOT_UNIT_QUATERNION after
NOT_FINITE and before NOT_POSITIVE_DEFINITE), and every twin reading q reads a copy with each
quaternion divided by that length: the scalar unit_quaternions and unit_configuration
restated on the vector type (simd.c.j2), the same operations in the same order, so a lane's
normalised q is the scalar one bit for bit.

The shim needs GCC or Clang for the vector path and no flags beyond the build's (-std=c99
-pedantic clean: the one statement expression, <vector>_LANEWISE, is __extension__). Vectors
wider than the target's are split by the compiler into the target's: build with
-march=native (or -mavx2, -mavx512f) for the native width (library.default_lanes).

Other compilers (no __GNUC__) get the same entry points as loops over the scalar functions.
The simd templates live in templates/simd/, outside the templates' digest (options.py globs
the top level): the shim changes nothing of the firmware set, whose generation stamp stays
the serial generation's; the shim's banner records its lane count instead.
"""
from __future__ import annotations

import sympy as sp
from sympy.printing.precedence import PRECEDENCE

from ..derivation.arrays import ArrayElement
from .c_printer import CText, DynamicsCPrinter
from .options import templates_digest
from .render import GeneratedFiles, configuration_context, environment, params_checks, stamp_context
from .statements import Guard, Return

# Lanes a vector may have, by precision: 16, 32 or 64 bytes (SSE2/NEON, AVX2, AVX-512).
LANES = {"double": (2, 4, 8), "float": (4, 8, 16)}
VECTOR_BYTES = (16, 32, 64)
_REAL_BYTES = {"double": 8, "float": 4}
TEMPLATE = "simd/simd.c.j2"
FUNCTIONS_TEMPLATE = "simd/simd_functions.j2"


def simd_file_name(prefix: str) -> str:
    return f"{prefix}_simd.c"


def lanes_for(precision: str, vector_bytes: int) -> int:
    """The lane count of a `vector_bytes` vector of the precision's reals."""
    if vector_bytes not in VECTOR_BYTES:
        raise ValueError(f"a vector has {', '.join(map(str, VECTOR_BYTES))} bytes, got {vector_bytes}")
    return vector_bytes // _REAL_BYTES[precision]


def check_lanes(precision: str, lanes: int) -> int:
    if lanes not in LANES[precision]:
        raise ValueError(f"--lanes must be one of {', '.join(map(str, LANES[precision]))} in {precision} "
                         f"precision, got {lanes!r}")
    return lanes


def has_simd_templates(options) -> bool:
    """A --templates directory copied before the shim existed has no templates/simd/: its
    libraries are built without one (the batch shim serves the Python API alone)."""
    return (options.template_dir / TEMPLATE).is_file()


class VectorCPrinter(DynamicsCPrinter):
    """The statements of a generated function on vectors of W states (structure of arrays): the
    scalar printer's expressions unchanged (the operators act lane-wise, a scalar operand
    is broadcast), values that read no per-state input (constants, a runtime build's p->
    fields) broadcast where they are assigned, calls lane-wise (<vector>_LANEWISE, the C
    library's function on each lane), a guard a lane mask, the return value stored."""

    def __init__(self, precision: str, vector: str):
        super().__init__(precision)
        self.vector, self.VECTOR = vector, vector.upper()

    @staticmethod
    def is_vector(expr) -> bool:
        """Whether `expr` reads a per-state value: everything but constants and p-> fields."""
        return any(not (isinstance(s, ArrayElement) and s.struct) for s in sp.sympify(expr).free_symbols)

    def broadcast(self, text: str) -> CText:
        return CText(f"{self.VECTOR}_SPLAT({text})")

    def value(self, expr) -> str:
        text = self.print_expression(expr)
        return text if self.is_vector(expr) else self.broadcast(text)

    def _lanewise(self, function: str, arg) -> str:
        text = self._print(arg)
        return f"{self.VECTOR}_LANEWISE({function}, {text if self.is_vector(arg) else self.broadcast(text)})"

    def _math(self, name: str) -> str:
        return name + ("f" if self.precision == "float" else "")

    def _print_sin(self, expr):        # --trig libm (the inline kernel is the prologue's)
        return self._lanewise(self._math("sin"), expr.args[0])

    def _print_cos(self, expr):
        return self._lanewise(self._math("cos"), expr.args[0])

    def _print_tanh(self, expr):
        return self._lanewise(self._math("tanh"), expr.args[0])

    def _print_Abs(self, expr):
        return self._lanewise(self._math("fabs"), expr.args[0])

    def _print_sign(self, expr):
        return self._lanewise(f"{self.vector}_sign", expr.args[0])

    def _print_Pow(self, expr):
        base, exp = expr.args
        if exp == sp.S.Half:
            return self._lanewise(self._math("sqrt"), base)
        if (exp.is_Integer and 2 <= exp <= 4) or exp == -1:
            return super()._print_Pow(expr)
        raise NotImplementedError(f"no lane-wise C for the power {exp} (the scalar code would call pow)")

    def _print_Piecewise(self, expr):
        """cond ? a : b with scalar conditions (a runtime build's p-> fields); both values of the
        vector type."""
        *pieces, (last, always) = expr.args
        if always is not sp.true:
            raise ValueError("a Piecewise needs a final True condition")
        text = self._branch(last)
        for value, condition in reversed(pieces):
            if self.is_vector(condition):
                raise NotImplementedError("a Piecewise whose condition reads a per-state value")
            text = f"(({self._print(condition)}) ? {self._branch(value)} : {text})"
        return text

    def _branch(self, value) -> str:
        text = self.parenthesize(value, PRECEDENCE["Atom"])
        return text if self.is_vector(value) else self.broadcast(text)

    def statement(self, node, prefix: str) -> CText:
        if isinstance(node, Return):
            return CText(f"    *value = {self.value(node.value)};")
        if isinstance(node, Guard):
            # !(pivot > threshold), as the scalar guard: a NaN pivot fails too
            pivot, threshold = (self.value(x) for x in (node.pivot, node.threshold))
            return CText(f"    not_positive_definite |= ~({pivot} > {threshold});")
        return super().statement(node, prefix)

def render_simd(generated: GeneratedFiles, lanes: int) -> dict[str, str]:
    """{file name: text} of the vector shim of `generated` with `lanes` lanes."""
    model, options = generated.model, generated.options
    check_lanes(options.precision, lanes)
    prefix, vector = model.name, f"{model.name}_simd"
    filename = simd_file_name(prefix)
    env = environment(options)
    printer = VectorCPrinter(options.precision, vector)
    # the same templates' loops and prologue, on the vector type: the body environment's
    # `prefix` is the vector namespace (<vector>_real is the vector type, <VECTOR>_NDOF is n)
    env.filters["c"] = printer.value
    env.filters["statement"] = printer.statement
    env.filters["literal"] = lambda v: printer.broadcast(printer.literal(v))
    common = dict(model=model, **configuration_context(model), functions=generated.functions, precision=options.precision,
                  trig=options.trig, runtime_params=options.runtime_params, lanes=lanes,
                  params_checks=params_checks(model, options), model_prefix=prefix,
                  MODEL_PREFIX=prefix.upper(), vector=vector, VECTOR=vector.upper())
    bodies = env.get_template(FUNCTIONS_TEMPLATE).render(common, prefix=vector, PREFIX=vector.upper())
    text = environment(options).get_template(TEMPLATE).render(
        common, prefix=prefix, PREFIX=prefix.upper(), **stamp_context(model, options),
        filename=filename, bodies=CText(bodies),
        what=f"vector batches of the dynamics functions, {lanes} {options.precision} lanes, "
             f"simd templates {templates_digest(options.template_dir / 'simd')} (host-only)")
    return {filename: text}
