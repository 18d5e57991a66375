"""The planar arm's description: what the user gives (the planar TOML, `--links N`, the
Python API's RobotModel and Link), validated, nothing derived; also the number and name rules
every model file shares.

A planar serial arm: n revolute joints about parallel z axes, D-H with alpha = 0 and
d = 0 (paper eq. 6), fixed base. Every number is SI. The description is immutable and
hashable. It is an input only: generator.model.planar_loader converts it, once, into the one model
(a ChainModel marked `plane`), which is what the generator, the engines and the files see.
"""
from __future__ import annotations

import dataclasses
import difflib
import hashlib
import json
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import ModelError
from .source_file import MAX_FILE_BYTES, read_text

# Above this, generation is refused unless the caller overrides the limit: the generated
# mass matrix alone grows as n^2 and a typo such as LINKS=70000 must not hang the machine.
MAX_LINKS = 200

# Every number in a model must lie within +-MAX_MAGNITUDE (SI units): far beyond any robot,
# and small enough that no derived constant overflows even single precision at MAX_LINKS.
MAX_MAGNITUDE = 1e9
# ... and be 0 or at least this in magnitude: the inverse of a subnormal (mass = 1e-310)
# overflows, and products of values within [1e-12, 1e9] stay well inside single precision.
MIN_MAGNITUDE = 1e-12

DEFAULT_LENGTH = 1.0
DEFAULT_MASS = 2.0
DEFAULT_GRAVITY = (0.0, -9.81, 0.0)

# A model's files are <name>.h, <name>.c, <name>_sim.c and <name>_selftest.{h,c}; a name
# must not make them shadow a C library header (a generated math.h breaks #include <math.h>),
# nor overwrite another model's files (planar7_sim.c is planar7's harness), nor the
# firmware image's own sources (generator/tools/firmware.py). Compared case-insensitively, for
# case-insensitive filesystems.
RESERVED_NAMES = frozenset("""
assert complex ctype errno fenv float inttypes iso646 limits locale math setjmp signal
stdalign stdarg stdatomic stdbit stdbool stdckdint stddef stdint stdio stdlib stdnoreturn
string tgmath threads time uchar wchar wctype
main startup fw_models
""".split())
RESERVED_SUFFIXES = {"_sim": "host harness", "_selftest": "self-test"}
# Every symbol and file name starts with the name: keep them readable and far below the
# filesystems' 255-byte file names.
MAX_NAME_LENGTH = 64

C_KEYWORDS = frozenset("""
auto break case char const continue default do double else enum extern float for goto if
inline int long register restrict return short signed sizeof static struct switch typedef
union unsigned void volatile while _Bool _Complex _Imaginary
""".split())


@dataclass(frozen=True)
class Link:
    """Link i and the joint that drives it (joint i, at the link's proximal end)."""
    length: float                  # a_i: joint i to joint i+1, m
    mass: float                    # m_i, kg
    com: float                     # centre of mass, m from joint i along the link
    inertia: float                 # about the centre of mass, z axis, kg m^2
    rotor_inertia: float = 0.0     # motor rotor inertia on the motor side, kg m^2
    gear_ratio: float = 1.0        # motor turns per joint turn; reflected inertia N^2 I_m
    viscous_friction: float = 0.0  # b: friction torque b qd, N m s/rad
    coulomb_friction: float = 0.0  # fc: friction torque fc sign(qd), N m
    coulomb_smoothing: float = 0.0 # eps > 0 replaces sign(qd) by tanh(qd / eps), rad/s
    # last, so that Link's positional order stays what it was
    com_y: float = 0.0             # centre of mass, m off the link's line (+y: 90 deg ahead of it)

    @property
    def armature(self) -> float:
        """Reflected rotor inertia N^2 I_m, added to H's diagonal (Pinocchio's 'armature')."""
        return self.gear_ratio ** 2 * self.rotor_inertia


@dataclass(frozen=True)
class RobotModel:
    name: str
    links: tuple[Link, ...]
    gravity: tuple[float, float, float] = DEFAULT_GRAVITY
    source: str = field(default="", compare=False)   # where it came from, for messages only

    @property
    def n(self) -> int:
        return len(self.links)

    def to_dict(self) -> dict:
        """The model as model_from_dict reads it (a lateral offset as com = [x, y], none
        written when 0, so that an arm without one keeps its digest)."""
        return {
            "name": self.name,
            "gravity": list(self.gravity),
            "link": [_link_dict(l) for l in self.links],
        }

    def digest(self) -> str:
        """SHA-256 of the canonical model, so equal models stamp equal files."""
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()


def _link_dict(link: Link) -> dict:
    values = dataclasses.asdict(link)
    com_y = values.pop("com_y")
    if com_y:
        values["com"] = [link.com, com_y]
    return values


def uniform_rod(length: float = DEFAULT_LENGTH, mass: float = DEFAULT_MASS) -> Link:
    return Link(length=length, mass=mass, com=length / 2, inertia=mass * length**2 / 12)


def uniform_model(n: int, *, name: str | None = None, length: float = DEFAULT_LENGTH,
                  mass: float = DEFAULT_MASS, gravity=DEFAULT_GRAVITY,
                  max_links: int = MAX_LINKS) -> RobotModel:
    """The paper's arm: n identical uniform rods (default 1 m, 2 kg)."""
    check_link_count(n, max_links)
    return validate(RobotModel(name=name or f"planar{n}",
                               links=tuple(uniform_rod(length, mass) for _ in range(n)),
                               gravity=tuple(float(g) for g in gravity)))


def check_link_count(n, max_links: int = MAX_LINKS) -> int:
    if isinstance(n, bool) or not isinstance(n, int):
        raise ModelError(f"the link count must be a whole number >= 1, got {n!r}")
    if n < 1:
        raise ModelError(f"the link count must be at least 1 (e.g. LINKS=7), got {n}")
    if n > max_links:
        raise ModelError(f"{n} links is above the limit of {max_links}; "
                         f"raise the limit explicitly (--max-links) if you really mean it")
    return n


def parse_link_count(text: str, max_links: int = MAX_LINKS) -> int:
    """LINKS as typed by a user: '7' is fine; '', '1.5', 'abc', '0', '-1' are refused."""
    text = str(text).strip()
    if not re.fullmatch(r"[+-]?[0-9]+", text):      # ASCII only: int() also takes '٧'.
        raise ModelError(f"LINKS must be a whole number >= 1 (e.g. LINKS=7), got {text!r}")
    if len(text.lstrip("+-")) > 9:      # int() of a huge digit string is itself refused
        raise ModelError(f"LINKS={text} is above the limit of {max_links}; "
                         "raise the limit explicitly (--max-links) if you really mean it")
    return check_link_count(int(text), max_links)


def check_c_identifier(name) -> str:
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        raise ModelError(f"name {name!r} is not a valid C identifier "
                         "(letters, digits and '_', not starting with a digit)")
    if name in C_KEYWORDS:
        raise ModelError(f"name {name!r} is a C keyword; choose another, e.g. '{name}_arm'")
    if name.startswith("_"):
        raise ModelError(f"name {name!r} starts with '_', which C reserves; drop the underscore")
    if len(name) > MAX_NAME_LENGTH:
        raise ModelError(f"name {name[:20]}... is {len(name)} characters long; "
                         f"the limit is {MAX_NAME_LENGTH}")
    if name.lower() in RESERVED_NAMES:
        raise ModelError(f"name {name!r} would write {name}.h, which shadows or collides with a file "
                         f"of the C library or the firmware image; choose another, e.g. '{name}_arm'")
    for suffix, what in RESERVED_SUFFIXES.items():
        if name.lower().endswith(suffix):
            raise ModelError(f"name {name!r} ends in '{suffix}': its {name}.c would overwrite the "
                             f"{what} of a model named '{name[:-len(suffix)]}'; choose another")
    return name


_TOP_KEYS = {"name", "gravity", "link"}
# com_y is written as com = [x, y] in a file
_LINK_KEYS = {f.name for f in dataclasses.fields(Link)} - {"com_y"}


def _unknown_key(key: str, valid: set[str], where: str) -> ModelError:
    close = difflib.get_close_matches(key, sorted(valid), n=1)
    hint = f"; did you mean '{close[0]}'?" if close else f"; valid keys: {', '.join(sorted(valid))}"
    return ModelError(f"unknown key '{key}' {where}{hint}")


# A number written as text (URDF attributes, command-line values): ASCII decimal notation.
# float() alone would also take '1_000', Arabic-Indic or full-width digits and spaces inside.
_DECIMAL = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|[+-]?(?:inf|infinity|nan)",
                      re.IGNORECASE)


def parse_decimal(text: str) -> float:
    """The float `text` writes in ASCII decimal notation (surrounding blanks allowed), else
    ValueError; 'inf' and 'nan' parse, for the callers' finiteness checks to name them."""
    if not isinstance(text, str) or not _DECIMAL.fullmatch(text.strip()):
        raise ValueError(f"{text!r} is not a number")
    return float(text)


def number_from_text(text: str, what: str) -> float:
    """A model value written as text: parse_decimal, then the rule of _number."""
    try:
        return _number(parse_decimal(text), what)
    except ValueError as exc:
        if isinstance(exc, ModelError):
            raise
        raise ModelError(f"{what} = {text!r} is not a number") from None


def _number(value, what: str, *, residue_is_zero: bool = False) -> float:
    """The one rule for every number of a model, whichever file or option gives it: a real
    number (not a bool), finite, within +-MAX_MAGNITUDE, and 0 or at least MIN_MAGNITUDE in
    magnitude (a subnormal mass would become 0.0F in a float build). With residue_is_zero
    (URDF attributes: exporters write rounding residues such as 5.55e-17 or -7.46e-34 for 0,
    12 of example-robot-data's files do) a value below MIN_MAGNITUDE is read as 0 instead of
    refused, so that the double and the float build describe the same robot."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ModelError(f"{what} must be a number, got {value!r}")
    try:
        value = float(value)
    except OverflowError:            # an integer of hundreds of digits
        raise ModelError(f"{what} = {str(value)[:12]}... is beyond +-{MAX_MAGNITUDE:g}; "
                         "give it in SI units (m, kg, s)") from None
    if not math.isfinite(value):
        raise ModelError(f"{what} must be a finite number, got {value!r}")
    if abs(value) > MAX_MAGNITUDE:
        raise ModelError(f"{what} = {value!r} is beyond +-{MAX_MAGNITUDE:g}; give it in SI units (m, kg, s)")
    if 0 < abs(value) < MIN_MAGNITUDE:
        if residue_is_zero:
            return 0.0
        raise ModelError(f"{what} = {value!r} is below {MIN_MAGNITUDE:g} in magnitude; give 0 "
                         "if it is meant to vanish, or the value in SI units (m, kg, s)")
    return value


def gravity_vector(value) -> tuple[float, float, float]:
    """The one gravity rule of every model: three numbers, each by the number rule, m/s^2."""
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        shown = list(value) if isinstance(value, tuple) else value
        raise ModelError(f"gravity must be a list of 3 numbers [gx, gy, gz], got {shown!r}")
    return tuple(_number(g, "every gravity component") for g in value)


def validate(model: RobotModel) -> RobotModel:
    """Physical sanity; raises ModelError naming the offending value."""
    check_c_identifier(model.name)
    if model.n < 1:
        raise ModelError("a model needs at least one [[link]]")
    gravity_vector(model.gravity)
    for i, link in enumerate(model.links, start=1):
        where = f"link {i}"
        if _number(link.length, f"{where} length") <= 0:
            raise ModelError(f"{where} length must be > 0 m, got {link.length!r}")
        if _number(link.mass, f"{where} mass") <= 0:
            raise ModelError(f"{where} mass must be > 0 kg, got {link.mass!r}")
        _number(link.com, f"{where} com")
        _number(link.com_y, f"{where} com y (lateral offset)")
        for key in ("inertia", "rotor_inertia", "viscous_friction", "coulomb_friction",
                    "coulomb_smoothing"):
            if _number(getattr(link, key), f"{where} {key}") < 0:
                raise ModelError(f"{where} {key} must be >= 0, got {getattr(link, key)!r}")
        if _number(link.gear_ratio, f"{where} gear_ratio") == 0:
            raise ModelError(f"{where} gear_ratio must be non-zero, got {link.gear_ratio!r}")
    last = model.links[-1]
    if last.inertia == 0 and last.com == 0 and last.com_y == 0:
        # The last joint would then move nothing: H(q) is singular for every q.
        raise ModelError(f"link {model.n} has com = 0 and inertia = 0, so its joint moves nothing "
                         "and the mass matrix is singular; give it a positive inertia or a non-zero com")
    return model


def model_from_dict(data: dict, *, source: str = "", max_links: int = MAX_LINKS) -> RobotModel:
    """Build and validate a model from parsed TOML (or any dict of the same shape)."""
    if not isinstance(data, dict):
        raise ModelError("a model must be a table of keys")
    for key in data:
        if key not in _TOP_KEYS:
            raise _unknown_key(key, _TOP_KEYS, "at the top level")
    if "name" not in data:
        raise ModelError("missing required key 'name' (the C prefix, e.g. name = \"arm3\")")
    name = check_c_identifier(data["name"])
    gravity = gravity_vector(data.get("gravity", list(DEFAULT_GRAVITY)))
    raw_links = data.get("link")
    if raw_links is None:
        raise ModelError("missing required [[link]] tables: give one per link, each with length and mass")
    if not isinstance(raw_links, list) or not all(isinstance(l, dict) for l in raw_links):
        raise ModelError("'link' must be an array of tables: write each link as [[link]]")
    check_link_count(len(raw_links) if raw_links else 0, max_links)
    links = []
    for i, raw in enumerate(raw_links, start=1):
        where = f"in link {i}"
        for key in raw:
            if key not in _LINK_KEYS:
                raise _unknown_key(key, _LINK_KEYS, where)
        for key in ("length", "mass"):
            if key not in raw:
                raise ModelError(f"missing required key '{key}' {where}")
        length = _number(raw["length"], f"link {i} length")
        mass = _number(raw["mass"], f"link {i} mass")
        values = {key: _number(raw[key], f"link {i} {key}") for key in raw if key != "com"}
        if "com" in raw:
            values["com"], values["com_y"] = _com(raw["com"], i)
        values.setdefault("com", length / 2)
        values.setdefault("inertia", mass * length**2 / 12)
        links.append(Link(**values))
    return validate(RobotModel(name=name, links=tuple(links), gravity=gravity, source=source))


def _com(value, i: int) -> tuple[float, float]:
    """A link's com: x along the link, or [x, y] with the lateral offset y."""
    if not isinstance(value, list):
        return _number(value, f"link {i} com"), 0.0
    if len(value) != 2:
        raise ModelError(f"link {i} com must be a number (along the link) or a list [x, y] of 2 "
                         f"numbers (y: off the link's line), got a list of {len(value)}")
    return _number(value[0], f"link {i} com x"), _number(value[1], f"link {i} com y")


def parse_toml(text: str, path) -> dict:
    """The TOML text of the model file `path`; every failure is a ModelError naming it."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"model file {str(path)!r} is not valid TOML: {exc}") from None
    except ValueError as exc:        # an integer beyond Python's 4300 digits for int()
        raise ModelError(f"model file {str(path)!r} cannot be read as TOML: {exc}") from None
    except RecursionError:           # tomllib recurses once per nested array or table
        raise ModelError(f"model file {str(path)!r} nests arrays or tables too deeply "
                         "for a model") from None


def load_model(path: str | Path, *, max_links: int = MAX_LINKS, max_bytes: int = MAX_FILE_BYTES) -> RobotModel:
    """Read a TOML model file; every failure is a ModelError with the file named.

    The file is read by generator.model.source_file (a regular file of at most `max_bytes`, UTF-8
    with an optional byte order mark)."""
    path = Path(path)
    data = parse_toml(read_text(path, max_bytes=max_bytes), path)
    try:
        return model_from_dict(data, source=str(path), max_links=max_links)
    except ModelError as exc:
        raise ModelError(f"{path}: {exc}") from None
