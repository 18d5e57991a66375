"""`equations`: the printed closed forms, parsed back with sympy, are exactly the paper's
formulation (its U-matrix/trace method, generator/derivation/paper_formulation.py) and the
textbook two-link arm; each entry is collected (one line per cos/sin); above the readable
size it refuses in one sentence."""
from __future__ import annotations

import re

import pytest
import sympy as sp
from sympy.parsing.latex import parse_latex

from generator.cli import main
from generator.derivation import paper_formulation as pf
from generator.tools.equations import MAX_READABLE_LINKS
from generator.tools.fourier import equal, fourier, is_zero
from conftest import ROOT


def run(capsys, *argv):
    code = main(["equations", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def parse_markdown(text: str) -> dict[str, sp.Expr]:
    """{entry name: expression} from the fenced blocks: 'NAME = first line' and its '+ ...' lines."""
    entries: dict[str, list[str]] = {}
    for block in re.findall(r"```text\n(.*?)```", text, re.S):
        name = None
        for line in block.splitlines():
            head = re.match(r"(\w+) = (.*)", line)
            if head:
                name = head.group(1)
                entries[name] = [head.group(2)]
            else:
                entries[name].append(line.strip())
    return {name: sp.sympify(" ".join(lines)) for name, lines in entries.items()}


def parse_latex_output(text: str) -> dict[str, sp.Expr]:
    """{entry name: expression} from the align* blocks, parsed by sympy's LaTeX parser."""
    entries: dict[str, list[str]] = {}
    for block in re.findall(r"\\begin\{align\*\}\n(.*?)\n\\end\{align\*\}", text, re.S):
        name = None
        for row in block.split(" \\\\\n"):
            head = re.match(r"([A-Z])_\{(\d+)\} &= (.*)", row, re.S)
            if head:
                name = head.group(1) + "_" + head.group(2)
                entries[name] = [head.group(3)]
            else:
                entries[name].append(row.removeprefix("&\\quad "))
    plain = lambda s: sp.Symbol(re.sub(r"_\{(\w+)\}", r"\1", s.name))
    out = {}
    for name, rows in entries.items():
        expr = parse_latex(" ".join(rows))
        out[name] = expr.xreplace({s: plain(s) for s in expr.free_symbols})
    return out


def paper_reference(n: int, rods: bool) -> dict[str, sp.Expr]:
    """Every H_ik (i >= k), D_ikm (k >= m) and G_i by the paper's trace formulation."""
    L, M, C, I, (gx, gy, _) = pf.symbolic_link_parameters(n)
    if rods:
        C, I = [a / 2 for a in L], [m * a ** 2 / 12 for m, a in zip(M, L)]
    H, D3, G = pf.paper_terms(n, L, M, C, I, (gx, gy, 0), pf.joint_symbols(n), "sympy")
    ref = {f"H_{i + 1}{k + 1}": H[i][k] for i in range(n) for k in range(i + 1)}
    ref |= {f"D_{i + 1}{k + 1}{m + 1}": D3[i][k][m] for i in range(n) for k in range(n) for m in range(k + 1)}
    return ref | {f"G_{i + 1}": G[i] for i in range(n)}


def with_angles(expr, q):
    """The printed q1.. as the given joint-angle symbols (sympify makes plain symbols)."""
    return expr.xreplace({sp.Symbol(qi.name): qi for qi in q})


def assert_equal_to_paper(printed: dict, n: int, rods: bool):
    q = pf.joint_symbols(n)
    printed = {name: with_angles(e, q) for name, e in printed.items()}
    reference = paper_reference(n, rods)
    assert set(printed) <= set(reference)
    for name, want in reference.items():
        if name in printed:
            assert equal(printed[name], want, q), name
        else:   # only vanishing Christoffel coefficients may be left out
            assert name.startswith("D_") and is_zero(want, q), name
    assert sum(name.startswith("H_") for name in printed) == n * (n + 1) // 2
    assert sum(name.startswith("G_") for name in printed) == n


@pytest.mark.parametrize("n", range(1, MAX_READABLE_LINKS + 1))
def test_markdown_is_the_paper_formulation(capsys, n):
    code, out, err = run(capsys, "--links", str(n))
    assert code == 0 and err == ""
    assert_equal_to_paper(parse_markdown(out), n, rods=False)


@pytest.mark.parametrize("n", [1, 2, 3])
def test_latex_is_the_paper_formulation(capsys, n):
    code, out, _ = run(capsys, "--links", str(n), "--format", "latex")
    assert code == 0
    assert_equal_to_paper(parse_latex_output(out), n, rods=False)


@pytest.mark.parametrize("fmt", ["markdown", "latex"])
def test_uniform_rods_are_the_paper_case(capsys, fmt):
    code, out, _ = run(capsys, "--links", "3", "--rods", "--format", fmt)
    assert code == 0
    printed = parse_markdown(out) if fmt == "markdown" else parse_latex_output(out)
    assert_equal_to_paper(printed, 3, rods=True)
    assert not {"c1", "I1"} & {s.name for e in printed.values() for s in e.free_symbols}


def test_two_link_textbook_closed_form(capsys):
    """Spong's two-link arm: H, the Christoffel symbols and G, written out by hand."""
    _, out, _ = run(capsys, "--links", "2")
    printed = parse_markdown(out)
    a1, m1, m2, c1, c2, I1, I2, gx, gy, q1, q2 = sp.symbols("a1 m1 m2 c1 c2 I1 I2 gx gy q1 q2")
    h = -m2 * a1 * c2 * sp.sin(q2)          # the one non-zero Christoffel value, up to sign
    want = {
        "H_11": I1 + I2 + m1 * c1**2 + m2 * (a1**2 + c2**2 + 2 * a1 * c2 * sp.cos(q2)),
        "H_21": I2 + m2 * (c2**2 + a1 * c2 * sp.cos(q2)),
        "H_22": I2 + m2 * c2**2,
        "D_121": h, "D_122": h, "D_211": -h,
        # V = -m1 g.p1 - m2 g.p2, G = dV/dq
        "G_1": sp.diff(-m1 * c1 * (gx * sp.cos(q1) + gy * sp.sin(q1))
                       - m2 * (gx * (a1 * sp.cos(q1) + c2 * sp.cos(q1 + q2))
                               + gy * (a1 * sp.sin(q1) + c2 * sp.sin(q1 + q2))), q1),
        "G_2": sp.diff(-m2 * (gx * c2 * sp.cos(q1 + q2) + gy * c2 * sp.sin(q1 + q2)), q2),
    }
    assert set(printed) == set(want)
    for name, expr in want.items():
        assert equal(printed[name], expr, [q1, q2]), name


def test_entries_are_collected(capsys):
    """One line per distinct cos/sin of a sum of angles, each line one trig factor."""
    _, out, _ = run(capsys, "--links", "3")
    q = pf.joint_symbols(3)
    for block in re.findall(r"```text\n(.*?)```", out, re.S):
        for entry in re.split(r"\n(?=\w)", block.strip()):
            lines = [line.split(" = ", 1)[-1].strip().lstrip("+- ") for line in entry.splitlines()]
            factors = []
            for line in lines:
                trig = sp.sympify(line).atoms(sp.sin, sp.cos)
                assert len(trig) <= 1, line
                factors.append(trig.pop() if trig else 1)
            assert len(set(factors)) == len(factors), entry
            series = fourier(with_angles(sp.Add(*map(sp.sympify, lines)), q), q)
            assert len({(kind, K) for kind, K, _ in series}) == len(lines), entry


def test_refuses_above_the_readable_size(capsys):
    code, out, err = run(capsys, "--links", str(MAX_READABLE_LINKS + 1))
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and f"stops at {MAX_READABLE_LINKS} links" in err and "readable" in err
    for bad in ("0", "abc", "1.5"):
        code, out, err = run(capsys, "--links", bad)
        assert code == 2 and out == "" and err.count("\n") == 1


def test_readme_example_is_the_output(capsys):
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    section = readme.split("## The closed forms, for readers of the paper", 1)[1]
    example = re.search(r"\n\n((?:    H_21 = .*\n)(?:         .*\n)+)", section).group(1)
    _, out, _ = run(capsys, "--links", "3", "--rods")
    assert "\n".join(line[4:] for line in example.splitlines()) + "\n" in out
