"""README.md and docs/ against what they describe: the generated blocks equal what their sources
give now (the CLI's parser, docs/benchmarks.json, compare's JSON), the accuracy figures are not
below what compare measured, and the README's pointers and figures hold on this checkout."""
from __future__ import annotations

import json
import os
import re

import pytest

from generator.tools import docs_tables as D
from generator.cli import parser
from conftest import ROOT

README = (ROOT / "README.md").read_text()


def test_command_list_and_option_table_are_the_parsers():
    assert D.block(README, "commands") == D.commands_table(parser())
    assert D.block(README, "options") == D.options_table(parser())


def test_an_option_added_to_the_parser_makes_the_table_stale():
    p = parser()
    generate = next(a for a in p._actions if a.dest == "command").choices["generate"]
    generate.add_argument("--frobnicate", metavar="LEVEL", help="a new option")
    table = D.options_table(p)
    assert "| `--frobnicate LEVEL` | generate | a new option |" in table
    assert table != D.block(README, "options")


def test_every_command_and_option_of_the_issue_is_listed():
    commands, options = D.block(README, "commands"), D.block(README, "options")
    for command in ("equations", "excite", "identify", "firmware build", "reference-data", "bench"):
        assert f"| `{command}` |" in commands
    for option in ("--base", "--tip", "--gravity", "--max-file-bytes", "--build", "--csv"):
        assert f"| `{option} " in options
    # one description of --forward-dynamics auto, the parser's
    assert README.count("--forward-dynamics auto") <= 1
    assert len(re.findall(r"`--forward-dynamics ", README)) == 1


def test_speed_section_and_benchmarks_md_are_rendered_from_the_committed_run():
    data = json.loads(D.BENCHMARKS_JSON.read_text())
    assert D.block(README, "speed") == D.speed_section(data)
    assert D.block(D.BENCHMARKS_MD.read_text(), "benchmarks") == D.benchmarks_md(data)
    env = data["environment"]
    # the figures say where they were measured: machine and load
    assert f"load average (1 min) {env['loadavg_start'][0]:.2f}" in D.block(README, "speed")
    assert f"{env['cores']} cores" in D.block(README, "speed")


def test_timing_figures_are_stated_once():
    """The intro and the derivatives section point to the Speed section instead of repeating it."""
    outside = README
    for name in ("speed", "options"):
        outside = outside.replace(D.block(README, name), "")
    for stale in ("about 4.4 s", "in about 1.4 s", "13.9 s", "8.7 min", "3.7 min", "in 20 s", "2.1 s end to end"):
        # a figure of its own, not the tail of another (33.7 min is not the stale 3.7 min)
        assert not re.search(r"(?<![\d.])" + re.escape(stale), outside), stale


def test_report_blocks_give_the_report_back():
    text = D.report_markdown(json.loads(D.BENCHMARKS_JSON.read_text())["report"])
    assert D.report_markdown(D.report_blocks(text)) == text
    sample = "# T\n\nsome text\n\n| a | b |\n|---:|---:|\n| 1 |  |\n\n* a bullet\n"
    blocks = D.report_blocks(sample)
    assert blocks[2] == {"headers": ["a", "b"], "align": "|---:|---:|", "rows": [["1", ""]]}
    assert D.report_markdown(blocks) == sample


def test_make_bench_docs_adopts_a_runs_tables_not_its_raw_records(tmp_path):
    committed = json.loads(D.BENCHMARKS_JSON.read_text())
    env = {k: v for k, v in committed["environment"].items() if k not in ("date", "source")}
    env["eigen"] = "/home/someone/.venv/include/eigen3"
    results = tmp_path / "results.json"
    results.write_text(json.dumps({"environment": env, "records": [{"type": "time"}] * 3,
                                   "report": committed["report"]}))
    D.adopt_bench_results(results, tmp_path / "benchmarks.json")
    adopted = json.loads((tmp_path / "benchmarks.json").read_text())
    assert set(adopted) == {"environment", "report"} and adopted["report"] == committed["report"]
    assert "eigen" not in adopted["environment"]
    assert re.fullmatch(r"\d{4}-\d\d-\d\d", adopted["environment"]["date"])
    assert D.speed_section(adopted).startswith(f"Measured in one `make bench` run on {adopted['environment']['date']}")
    results.write_text(json.dumps({"environment": env, "records": []}))
    with pytest.raises(D.DocsError, match="no report"):
        D.adopt_bench_results(results, tmp_path / "benchmarks.json")


def test_a_partial_bench_run_cannot_render_the_speed_section():
    data = json.loads(D.BENCHMARKS_JSON.read_text())
    data["report"] = [b for b in data["report"] if not b.get("heading", "").startswith("panda")]
    with pytest.raises(D.DocsError, match="full `make bench`"):
        D.speed_section(data)


def test_accuracy_block_is_rendered_from_compares_json():
    assert D.block(README, "accuracy") == D.accuracy_section(D.load_compares())


@pytest.mark.parametrize("x, bound", [(8.433784496317496e-14, 8.5e-14), (1.8204699039021406e-13, 1.9e-13),
                                      (9.79e-15, 9.8e-15), (1e-15, 1e-15), (9.99e-16, 1e-15), (0.0, 0.0)])
def test_figures_are_rounded_up(x, bound):
    assert D.ceil2(x) == bound and D.ceil2(x) >= x


def _readme_tables(text):
    """{model: {row label: {engine: value}}} of the accuracy block."""
    out, model, headers = {}, None, None
    for line in text.splitlines():
        for name, label in D.ACCURACY_MODELS.items():
            if line.lower().startswith(label.lower()):
                model, out[name] = name, {}
        if line.startswith("|  |"):
            headers = [c.strip() for c in line.strip("|").split("|")][1:]
        elif line.startswith("| ") and not line.startswith("| ---"):
            cells = [c.strip() for c in line.strip("|").split("|")]
            out[model][cells[0]] = dict(zip(headers, cells[1:]))
    return out


def _assert_readme_bounds(name, data):
    rows = _readme_tables(D.block(README, "accuracy"))[name]
    for r in data["rows"]:
        engine = D.ENGINES[r["engine"]]
        if r["quantity"] == "traj_qd":
            continue
        if r["quantity"] == "traj_q":
            label, value = next(k for k in rows if "trajectory" in k), r["max_abs"]
        elif r["quantity"] in D.OWN_ROWS:
            label, value = D.OWN_ROWS[r["quantity"]], r["max_rel"]
        else:
            label, value = next(k for k in rows if f"`{r['label']}`" in k), r["max_rel"]
        assert float(rows[label][engine]) >= value, (name, r["label"], r["engine"], value)


def test_readme_accuracy_figures_are_not_below_what_compare_measured():
    for name, data in D.load_compares().items():
        _assert_readme_bounds(name, data)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(D.ACCURACY_MODELS))
def test_compare_run_now_measures_no_more_than_the_readme_says(name, tmp_path):
    """The same comparison as docs/accuracy/ holds, run again on this checkout's code and engines
    (built at -O0, 13 s less gcc for the Panda than -O2: without -ffast-math every level performs
    the same IEEE operations, so the errors measured are the same)."""
    from generator.verification.compare import compare
    from generator.model.loaders import load_any_model
    from generator.model.planar import uniform_model
    committed = D.load_compares()[name]
    model = uniform_model(7) if name == "planar7" else load_any_model(ROOT / "models" / "panda_overlay.toml")
    assert model.name == name
    report = compare(model, states=committed["states"], seed=committed["seed"], build_dir=tmp_path,
                     extra_flags=("-O0",))
    _assert_readme_bounds(name, report.to_dict())


def test_no_pointer_leaves_the_repository():
    for path in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        text = path.read_text()
        assert "../shared" not in text and "shared/paper.md" not in text, path
        for target in re.findall(r"\]\(([^)#\s]+)", text):
            if "://" in target:
                continue
            resolved = (path.parent / target).resolve()
            assert resolved.is_relative_to(ROOT) and resolved.exists(), (path.name, target)
    errata = (ROOT / "docs" / "paper_errata.md").read_text()
    assert "Machine Building & Automation*, 2021, no. 4, pp. 115–117 and 124" in errata
    for erratum in ("Eq. (2)", "Eq. (10)", "(0, 0, −g, 0)", "D53", "D42", "D263"):
        assert erratum in errata


def test_the_venv_is_explained_before_the_first_command_that_needs_it():
    first = min(m.start() for m in re.finditer(r"^ {4}(robot-codegen|python) ", README, re.M))
    assert README.index(". .venv/bin/activate") < first
    assert "`python examples/" not in README


def test_make_robots_disk_figure_is_what_example_robot_data_takes():
    from generator.model.planar import ModelError
    from generator.model.robots import erd_robots_dir
    try:
        share = erd_robots_dir().parent
    except ModelError:
        pytest.skip("example-robot-data is not installed")
    total = sum(f.stat().st_size for f in share.rglob("*") if f.is_file() and not f.is_symlink())
    stated = float(re.search(r"make robots .*\(([\d.]+) MB\)", README).group(1))
    # du counts blocks, not bytes: within 15 %
    assert abs(stated * 1e6 / total - 1) < 0.15 or abs(stated * 2**20 / total - 1) < 0.15, total


def test_make_docs_check_passes_on_this_checkout(capsys):
    assert D.main(["--check"]) == 0, capsys.readouterr().err
