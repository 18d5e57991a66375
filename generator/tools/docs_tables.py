"""The generated blocks of README.md and docs/benchmarks.md, rendered from their sources.

Every figure a reader could otherwise copy by hand and let drift is rendered here instead:

* the command list and option table, from the argparse parser (generator/cli.py's parser());
* the Speed section's tables and figures, from docs/benchmarks.json (the tables of one
  `make bench` run, bench/run_bench.py's results.json "report"), which is also rendered whole
  into docs/benchmarks.md;
* the accuracy figures, from docs/accuracy/<name>_compare.json (what `robot-codegen compare`
  wrote for the paper's arm and the Panda), each rounded up, never down.

A block sits between `<!-- BEGIN GENERATED name ... -->` and `<!-- END GENERATED name -->`;
everything outside the markers is hand-written. `python -m generator.tools.docs_tables` (make docs)
rewrites the blocks, `--check` only reports stale ones; tests/system/test_readme.py fails on any.
It documents the command line's parser (generator/cli.py), which does not import it.
"""
from __future__ import annotations

import argparse
import json
import math
import re
import shutil
import sys
from datetime import datetime, timezone
from pathlib import Path

from ..cli import parser as cli_parser
from ..paths import CHECKOUT

ROOT = CHECKOUT
README = ROOT / "README.md"
BENCHMARKS_MD = ROOT / "docs" / "benchmarks.md"
BENCHMARKS_JSON = ROOT / "docs" / "benchmarks.json"
ACCURACY_DIR = ROOT / "docs" / "accuracy"
# The models whose compare output the README quotes, and how it names them.
ACCURACY_MODELS = {"planar7": "the paper's arm (`make compare LINKS=7`)",
                   "panda": "the Panda (`make compare MODEL=models/panda_overlay.toml`)"}


class DocsError(Exception):
    """A source the blocks are rendered from is missing or lacks what a block needs."""


# -- markers -------------------------------------------------------------------------------

def _markers(name: str) -> tuple[str, str]:
    return (f"<!-- BEGIN GENERATED {name}: do not edit, `make docs` rewrites it -->",
            f"<!-- END GENERATED {name} -->")


def replace_block(text: str, name: str, body: str) -> str:
    """`text` with the block `name` holding `body` (which must end with a newline)."""
    begin, end = _markers(name)
    pattern = re.compile(re.escape(begin) + r"\n.*?" + re.escape(end), re.S)
    if len(pattern.findall(text)) != 1:
        raise DocsError(f"expected one generated block {name!r} ({begin} ... {end})")
    return pattern.sub(lambda _: f"{begin}\n{body}{end}", text)


def block(text: str, name: str) -> str:
    begin, end = _markers(name)
    match = re.search(re.escape(begin) + r"\n(.*?)" + re.escape(end), text, re.S)
    if match is None:
        raise DocsError(f"no generated block {name!r}")
    return match.group(1)


def _table(headers, rows, align=None) -> str:
    align = align or ["---"] + ["---:"] * (len(headers) - 1)
    out = ["| " + " | ".join(headers) + " |", "| " + " | ".join(align) + " |"]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(out) + "\n"


# -- the command line ---------------------------------------------------------------------

def _subcommands(parser: argparse.ArgumentParser, prefix: str = ""):
    """(name, help, subparser) of every command, an action group's actions after it."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help for a in action._choices_actions}
            for name, sub in action.choices.items():
                yield f"{prefix}{name}", helps.get(name, ""), sub
                yield from _subcommands(sub, f"{prefix}{name} ")


def _escape(text: str) -> str:
    """Markdown that shows the text as written: <name> is no HTML tag, * no emphasis."""
    return re.sub(r"([|<*])", r"\\\1", text)


def _help(action, prog: str) -> str:
    text = action.help or ""
    if "%(" in text:
        text = text % {**vars(action), "prog": prog}
    return _escape(text)


def _option_cell(action) -> str:
    option = " / ".join(action.option_strings)
    if action.nargs == 0:
        return f"`{option}`"
    if action.choices:
        value = "\\|".join(map(str, action.choices))
    else:
        value = action.metavar or action.dest.upper()
    if action.nargs in ("+", "*"):
        value += " ..."
    return f"`{option} {value}`"


def commands_table(parser: argparse.ArgumentParser) -> str:
    rows = [[f"`{name}`", _escape(text or "")] for name, text, _ in _subcommands(parser)]
    return _table(["command", "what it does"], rows, ["---", "---"])


def options_table(parser: argparse.ArgumentParser) -> str:
    """One row per option and meaning, with the commands that take it in that meaning."""
    rows: dict[tuple[str, str], list[str]] = {}
    for name, _, sub in _subcommands(parser):
        for action in sub._actions:
            if not action.option_strings or action.help == argparse.SUPPRESS:
                continue
            if isinstance(action, (argparse._HelpAction, argparse._VersionAction)):
                continue
            rows.setdefault((_option_cell(action), _help(action, sub.prog)), []).append(name)
    return _table(["option", "commands", "meaning"],
                  [[option, ", ".join(commands), text] for (option, text), commands in rows.items()],
                  ["---", "---", "---"])


# -- the benchmark -------------------------------------------------------------------------

def report_blocks(markdown: str) -> list[dict]:
    """A benchmark report (results.md) as data: headings, paragraphs and tables of cells.
    report_markdown() gives the text back byte for byte."""
    blocks = []
    for chunk in markdown.rstrip("\n").split("\n\n"):
        if chunk.startswith("#"):
            hashes, title = chunk.split(" ", 1)
            blocks.append({"heading": title, "level": len(hashes)})
        elif chunk.startswith("|"):
            lines = chunk.split("\n")
            cells = [line[2:-2].split(" | ") for line in lines]
            blocks.append({"headers": cells[0], "align": lines[1], "rows": cells[2:]})
        else:
            blocks.append({"text": chunk})
    return blocks


def report_markdown(blocks: list[dict]) -> str:
    out = []
    for b in blocks:
        if "heading" in b:
            out.append("#" * b["level"] + " " + b["heading"])
        elif "rows" in b:
            out.append("\n".join(["| " + " | ".join(b["headers"]) + " |", b["align"]]
                                 + ["| " + " | ".join(row) + " |" for row in b["rows"]]))
        else:
            out.append(b["text"])
    return "\n\n".join(out) + "\n"


class Bench:
    """Lookups into a benchmark report's tables, by heading and row key."""

    def __init__(self, data: dict):
        self.env = data["environment"]
        self.tables: dict[str, dict] = {}
        heading = None
        for b in data["report"]:
            if "heading" in b:
                heading = b["heading"]
            elif "rows" in b and heading not in self.tables:
                self.tables[heading] = b

    def table(self, start: str) -> dict:
        found = [t for h, t in self.tables.items() if h.startswith(start)]
        if not found:
            raise DocsError(f"the benchmark report has no table under a heading starting {start!r}: "
                            "the README's Speed section needs a full `make bench` run")
        return found[0]

    def row(self, start: str, match) -> list[str]:
        for row in self.table(start)["rows"]:
            if match(row):
                return row
        raise DocsError(f"a row is missing from the benchmark table {start!r}")

    def cell(self, start: str, column: str, **keys) -> str:
        """The cell in `column` of the row whose cells in the key columns equal the values;
        a column may be named by the start of its header."""
        headers = self.table(start)["headers"]
        index = {h: i for i, h in enumerate(headers)}
        row = self.row(start, lambda r: all(r[index[k]] == str(v) for k, v in keys.items()))
        return row[index[column] if column in index else
                   next(i for i, h in enumerate(headers) if h.startswith(column))]


FLAGS = ("-O2", "-O3 -march=native")
N7_ROWS = (("H(q)", "mass matrix vs CRBA"), ("C(q,qd)·qd", "C·qd vs RNEA(q, qd, 0)"), ("G(q)", "gravity"),
           ("inverse dynamics", "inverse dynamics vs RNEA"), ("forward dynamics", "forward dynamics vs ABA"),
           ("one RK4 step", "one RK4 step vs 4 ABA"),
           ("H, C·qd and G in one call", "H, C·qd, G in one call (`dynamics`) vs three calls"),
           ("paper case (1000 RK4 steps)", "paper case, 1000 steps (µs) vs Pinocchio"))
SPATIAL_ROWS = (("mass_matrix", "mass matrix vs CRBA"), ("coriolis", "C·qd vs RNEA(q, qd, 0)"),
                ("gravity", "gravity"), ("inverse_dynamics", "inverse dynamics vs RNEA"),
                ("forward_dynamics", "forward dynamics vs ABA"), ("dynamics", "`dynamics` vs three calls"))


# issue 21's whole-body rows (bench/wholebody.py): the functions with targets, per robot
WHOLEBODY_ROBOTS = (("solo12_floating", "Solo12"), ("talos_floating", "TALOS"))
WHOLEBODY_ROWS = (("frame_jacobians", "frame Jacobians vs computeJointJacobians + getFrameJacobian", "0.25"),
                  ("centroidal_momentum_matrix", "A_G vs ccrba", "0.25"),
                  ("contact_dynamics", "contact dynamics, all active, vs constraintDynamics / KKT", "0.25"),
                  ("contact_dynamics, changing mask", "the same, a changing mask", "1.1 (vs all active)"))


# a report whose whole-body rows come from a run of their own says so in a paragraph starting so
WHOLEBODY_SOURCE = "The whole-body rows come from a run of their own"


def wholebody_section(B: "Bench", report: list[dict]) -> str:
    """The whole-body table: generated ns and ratio (median) per robot and flag set, and where
    they were measured if not in the run of the rest."""
    headers, rows = ["", "target"], []
    for _, label in WHOLEBODY_ROBOTS:
        for flags in FLAGS:
            headers += [f"{label} `{flags}`", "ratio"]
    for fn, readme, limit in WHOLEBODY_ROWS:
        row = [readme, f"≤ {limit}"]
        for robot, _ in WHOLEBODY_ROBOTS:
            for flags in FLAGS:
                k = {"function": fn, "flags": f"`{flags}`"}
                ratio = "mask / all active" if fn.endswith("mask") else "gen / faster pin"
                row += [B.cell(f"Whole body: {robot},", "generated", **k).split(" ")[0],
                        _median(B.cell(f"Whole body: {robot},", ratio, **k))]
        rows.append(row)
    note = next((b["text"] for b in report if b.get("text", "").startswith(WHOLEBODY_SOURCE)), None)
    return ("\nThe whole-body functions of issue 21 on Solo12 (four point feet) and TALOS full (two welded "
            "soles), both floating (ns per call; ratio to the faster Pinocchio build, and for the "
            "contact dynamics to the faster of its constraintDynamics and KKT forwardDynamics, median "
            "over the rounds; every row and the other whole-body functions in docs/benchmarks.md"
            + ")" + (f". {note}" if note else ".") + "\n\n" + _table(headers, rows))


def _median(ratio: str) -> str:
    return ratio.split(" ")[0]


def _ops(kinds: str) -> str:
    """'240 mul + 183 add + 7 div' -> '240 + 183 + 7 div'"""
    return kinds.replace(" mul", "").replace(" add", "")


def measured_on(env: dict) -> str:
    start, end = env["loadavg_start"][0], env["loadavg_end"][0]
    source = f" ({env['source']})" if env.get("source") else ""
    # a run before --calls (issue 19) timed the hot loop and says nothing
    calls = {"cold": " (each call alone with cold caches: a user's call)",
             "hot": " (back-to-back calls, warm caches: throughput-style)"}.get(env.get("calls"), "")
    return (f"one `make bench` run on {env['date']}: {env['cpu']}, {env['cores']} cores, timings"
            f"{calls} pinned to one core, load average (1 min) {start:.2f} at its start and {end:.2f} at its "
            f"end; {env['cc']}, Pinocchio {env['pinocchio']}, MuJoCo {env['mujoco']}{source}")


def speed_section(data: dict) -> str:
    B = Bench(data)
    n7 = "n = 7, ns per call"
    rows = []
    for label, readme in N7_ROWS:
        row = [readme]
        for flags in FLAGS:
            k = {"function": label, "flags": f"`{flags}`"}
            row += [B.cell(n7, "generated", **k), B.cell(n7, "gen / worse pin", **k)]
        rows.append(row)
    paper = "paper case (1000 RK4 steps)"
    mujoco = [B.cell(n7, "MuJoCo", function=paper, flags=f"`{f}`").split(" ")[0] for f in FLAGS]
    rows.append([f"paper case vs MuJoCo's RK4 ({' / '.join(mujoco)} µs)", "",
                 B.cell(n7, "gen / MuJoCo", function=paper, flags="`-O2`"), "",
                 B.cell(n7, "gen / MuJoCo", function=paper, flags=f"`{FLAGS[1]}`")])
    out = [f"Measured in {measured_on(B.env)}. ns per call at n = 7; the ratio is generated ÷ the "
           "faster of the two Pinocchio builds, round by round: median (≤ worst round); full tables "
           "for n = 2–30, the floor of H, the LDLᵀ vs articulated-body crossover and generation "
           "times in [docs/benchmarks.md](docs/benchmarks.md), rendered from the same run "
           "([docs/benchmarks.json](docs/benchmarks.json)):\n\n",
           _table(["n = 7", "generated `-O2`", "ratio `-O2`", "generated `-O3 -march=native`",
                   "ratio `-O3 -march=native`"], rows)]

    floor, floor_ns = {}, {}
    for f in FLAGS:          # "mass matrix n=7 within 2x of its floor (46.6 ns)": value, and ns in the label
        row = B.row("Targets", lambda r: r[0].startswith("mass matrix n=7 within") and r[1] == f"`{f}`")
        floor[f], floor_ns[f] = row[2], re.search(r"\(([\d.]+) ns\)", row[0]).group(1)
    ahead = "ahead of Pinocchio, every function, every n ≤ 30 (largest gen / worse pin)"
    worst = max((B.cell("Targets", "measured", target=ahead, flags=f"`{f}`") for f in FLAGS),
                key=lambda s: float(s.split(" ")[0]))
    gen = "Generation: `robot-codegen generate --links N`"
    wall = {n: B.cell(gen, "wall s (end to end, median)", n=n) for n in (7, 30, 100)}
    out.append(
        f"\nThe mass matrix comes within {floor[FLAGS[0]]}× (-O2) / {floor[FLAGS[1]]}× (-O3 -march=native) "
        f"of its floor (its arithmetic alone plus its sin/cos alone: {floor_ns[FLAGS[0]]} ns at -O2, "
        f"{floor_ns[FLAGS[1]]} ns at -O3 -march=native). Up to 30 links every generated function stays "
        "ahead of the faster Pinocchio build at both flag sets (the largest ratio, median (≤ worst "
        f"round) and where: {worst}). Generation, end to end (Python start-up included): {wall[7]} s "
        f"for 7 links, {wall[30]} s for 30, {wall[100]} s for 100 (every function of "
        "the API, the derivatives and regressors included).\n")

    robots = (("panda", "Panda"), ("ur5", "UR5"))
    headers, rows = [""], []
    for _, label in robots:
        for flags in FLAGS:
            headers += [f"{label} `{flags}`", "ratio"]
    for fn, readme in SPATIAL_ROWS:
        row = [readme]
        for robot, _ in robots:
            for flags in FLAGS:
                k = {"function": fn, "flags": f"`{flags}`"}
                row += [B.cell(f"{robot} (", "generated", **k).split(" ")[0],
                        _median(B.cell(f"{robot} (", "gen / worse pin (worst round)", **k))]
        rows.append(row)
    out.append("\nThe spatial robots in the same run (ns per call; ratio to the faster Pinocchio build, "
               "median over the rounds; Pinocchio parses the same URDF):\n\n")
    out.append(_table(headers, rows))
    ops = {robot: [_ops(B.cell(f"{robot} (", "operations (+ sin/cos)", function=fn, flags="`-O2`"))
                   for fn in ("mass_matrix", "inverse_dynamics", "forward_dynamics")] for robot, _ in robots}
    urdf = "Generation from a URDF"
    urdf_s = {r: B.cell(urdf, "wall s (median)", robot=r) for r in
              ("panda (URDF)", "ur5 (URDF)", "random 30-joint chain (URDF + overlay)")}
    der = "Derivatives vs Pinocchio's analytic derivatives (header-only, same flags), ns/call, `-O2`"

    def d(model, short, what):
        return B.cell(der, f"{short} {what}", model=model)

    def derivs(model):
        return (f"dtau {d(model, 'dID', 'generated')} vs {d(model, 'dID', 'pin')} ({d(model, 'dID', 'ratio')}), "
                f"dqdd {d(model, 'dFD', 'generated')} vs {d(model, 'dFD', 'pin')} ({d(model, 'dFD', 'ratio')}), "
                f"`rk4_step_linearized` {d(model, 'RK4 lin', 'generated')} vs {d(model, 'RK4 lin', 'pin')} "
                f"({d(model, 'RK4 lin', 'ratio')})")
    out.append(
        f"\nOperations (mul + add): Panda H {ops['panda'][0]}, inverse dynamics {ops['panda'][1]}, forward "
        f"dynamics {ops['panda'][2]}; UR5 {ops['ur5'][0]}, {ops['ur5'][1]}, {ops['ur5'][2]}. Generation "
        f"from the URDF, end to end: Panda {urdf_s['panda (URDF)']} s, UR5 {urdf_s['ur5 (URDF)']} s, a random "
        f"30-joint chain {urdf_s['random 30-joint chain (URDF + overlay)']} s. The derivatives, against "
        "Pinocchio's analytic ones at -O2 (ns; the -O3 rows in docs/benchmarks.md): Panda "
        f"{derivs('panda')}; planar n = 7 {derivs('planar7')}.\n")
    out.append(wholebody_section(B, data["report"]))
    return "".join(out)


def benchmarks_md(data: dict) -> str:
    """The run's report, with where it was measured after its title."""
    report = data["report"]
    note = {"text": f"Measured in {measured_on(data['environment'])}; rendered from docs/benchmarks.json."}
    return report_markdown(report[:1] + [note] + report[1:])


def adopt_bench_results(results: Path, target: Path = BENCHMARKS_JSON) -> None:
    """docs/benchmarks.json from a run's results.json: its environment and tables, not its
    raw records (every timing of every round; build/bench keeps them)."""
    data = json.loads(results.read_text())
    if "report" not in data:
        raise DocsError(f"{results} has no report: it is from a bench/run_bench.py older than the docs blocks")
    env = dict(data["environment"])
    env.pop("eigen", None)          # a directory of the machine that ran it, not a fact about the run
    env.setdefault("date", datetime.fromtimestamp(results.stat().st_mtime, timezone.utc).strftime("%Y-%m-%d"))
    target.write_text(json.dumps({"environment": env, "report": data["report"]}, indent=1, ensure_ascii=False)
                      + "\n")


# -- accuracy ------------------------------------------------------------------------------

def ceil2(x: float) -> float:
    """x rounded up to two significant digits (a bound, never below the measurement)."""
    if x <= 0:
        return 0.0
    e = math.floor(math.log10(x)) - 1
    m = math.ceil(round(x / 10**e, 9))
    return float(f"{m}e{e}")


def _fmt(x: float) -> str:
    return "0" if x == 0 else f"{ceil2(x):.1e}"


# How the README groups compare's rows: forward dynamics and the derivatives are reported on
# their own (their error grows with cond(H)), every other per-state quantity as one maximum.
ENGINES = {"pinocchio": "Pinocchio", "mujoco": "MuJoCo"}
OWN_ROWS = {"FD": "forward dynamics", "dID": "inverse dynamics derivatives",
            "dFD": "forward dynamics derivatives"}


def accuracy_rows(data: dict) -> list[tuple[str, dict[str, float | None]]]:
    """[(what, {engine: max error or None})]: compare's maximum relative errors grouped."""
    engines = data["engines"]
    rest = {e: 0.0 for e in engines}
    own = {q: {e: None for e in engines} for q in OWN_ROWS}
    traj = {e: None for e in engines}
    for r in data["rows"]:
        q, e = r["quantity"], r["engine"]
        if q == "traj_q":
            traj[e] = r["max_abs"]
        elif q.startswith("traj_"):
            continue
        elif q in own:
            own[q][e] = r["max_rel"]
        else:
            rest[e] = max(rest[e], r["max_rel"])
    others = list(dict.fromkeys(r["label"] for r in data["rows"]
                                if r["quantity"] not in OWN_ROWS and not r["quantity"].startswith("traj_")))
    rows = [(f"every other quantity ({', '.join(f'`{o}`' for o in others)})", rest)]
    rows += [(OWN_ROWS[q], own[q]) for q in OWN_ROWS]
    if any(v is not None for v in traj.values()):
        rows.append(("the simulated case: q over the whole trajectory (rad, absolute)", traj))
    return rows


def accuracy_section(compares: dict[str, dict]) -> str:
    out = ["Max relative error per state against each engine, as `compare` measured it (its "
           "definition: compare's output and generator/verification/compare.py), rounded up to two digits:\n"]
    for name, label in ACCURACY_MODELS.items():
        data = compares[name]
        engines = data["engines"]
        versions = data.get("versions", {})
        out.append(f"\n{label[0].upper()}{label[1:]}, {data['states']} random states (seed {data['seed']}), "
                   + ", ".join(f"{ENGINES.get(e, e)} {versions.get(e, '?')}" for e in engines) + ":\n\n")
        rows = [[what] + ["–" if v[e] is None else _fmt(v[e]) for e in engines]
                for what, v in accuracy_rows(data)]
        out.append(_table(["", *(ENGINES.get(e, e) for e in engines)], rows))
    return "".join(out)


def load_compares(directory: Path = ACCURACY_DIR) -> dict[str, dict]:
    compares = {}
    for name in ACCURACY_MODELS:
        path = directory / f"{name}_compare.json"
        if not path.is_file():
            raise DocsError(f"{path} is missing: run `make docs-accuracy`")
        compares[name] = json.loads(path.read_text())
    return compares


# -- all blocks ----------------------------------------------------------------------------

def rendered(parser: argparse.ArgumentParser) -> dict[Path, dict[str, str]]:
    """{file: {block: text}} for every generated block."""
    bench = json.loads(BENCHMARKS_JSON.read_text())
    return {README: {"commands": commands_table(parser), "options": options_table(parser),
                     "speed": speed_section(bench), "accuracy": accuracy_section(load_compares())},
            BENCHMARKS_MD: {"benchmarks": benchmarks_md(bench)}}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m generator.tools.docs_tables", description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="report stale blocks (exit 1) instead of writing")
    ap.add_argument("--bench-results", type=Path, metavar="JSON",
                    help="first make docs/benchmarks.json from this run's results.json (build/bench/results.json)")
    ap.add_argument("--compare", type=Path, nargs="+", default=[], metavar="JSON",
                    help="first copy these compare outputs (build/<name>_compare.json) into docs/accuracy/")
    args = ap.parse_args(argv)
    try:
        if args.bench_results:
            adopt_bench_results(args.bench_results)
        for path in args.compare:
            name = json.loads(path.read_text()).get("model")
            if name is None:
                raise DocsError(f"{path} is not an output of robot-codegen compare (it names no model)")
            if name not in ACCURACY_MODELS:
                raise DocsError(f"{path} is a comparison of {name}; the README quotes {', '.join(ACCURACY_MODELS)}")
            ACCURACY_DIR.mkdir(exist_ok=True)
            shutil.copyfile(path, ACCURACY_DIR / f"{name}_compare.json")
        stale = []
        for path, blocks in rendered(cli_parser()).items():
            text = path.read_text()
            new = text
            for name, body in blocks.items():
                new = replace_block(new, name, body)
            if new != text:
                stale.append(path.name)
                if not args.check:
                    path.write_text(new)
    except (DocsError, OSError, KeyError, ValueError) as exc:
        print(f"docs: error: {exc}", file=sys.stderr)
        return 2
    if args.check and stale:
        print(f"docs: stale generated blocks in {', '.join(stale)}: run `make docs`", file=sys.stderr)
        return 1
    print(f"docs: {'rewrote ' + ', '.join(stale) if stale else 'every generated block is current'}",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
