"""The reduced variant of every shipped study, with its gates: CI fails when accuracy regresses.

One `sphch study-all --reduced` (the ``reduced`` fixture of conftest, shared with
tests/test_figures.py) runs them all on one local cluster; its pages must show in a
browser without a broken image or a console error, and a second run with nothing changed
computes nothing and starts no cluster.
"""

from __future__ import annotations

import subprocess

from studies import spec as specs

from .conftest import SPHCH
from .test_report import browser_check, chromium, external_links  # noqa: F401 - chromium is a fixture


def test_every_reduced_study_passes_its_gates(reduced):
    out, got = reduced
    assert got.returncode == 0 and "gate(s) failed" not in got.stdout, got.stdout[-3000:]
    check = subprocess.run([*SPHCH, "check", str(out)], capture_output=True, text=True, timeout=120)
    assert check.returncode == 0, check.stdout
    assert "fail " not in check.stdout


def test_every_study_has_a_self_contained_page_linked_from_the_index(reduced):
    out, _ = reduced
    index = (out / "index.html").read_text()
    assert external_links(index) == []
    for p in specs.shipped():
        name = specs.load(p).name
        page = out / f"{name}.html"
        assert f'href="{name}.html"' in index and page.exists()
        html = page.read_text()
        assert external_links(html) == [] and "Analysis failed" not in html, name
        assert (out / name / "results.parquet").exists() and (out / name / "gates.json").exists()


def test_the_pages_show_in_a_browser_without_errors(reduced, chromium, tmp_path):  # noqa: F811
    out, _ = reduced
    for i, page in enumerate(sorted(out.glob("*.html"))):
        got = browser_check(chromium, page, tmp_path / f"profile{i}")
        assert got["broken"] == 0 and got["errors"] == [], (page.name, got)
        assert page.name == "index.html" or got["images"] >= 1, page.name


def test_a_rerun_with_nothing_changed_computes_nothing(reduced):
    out, first = reduced
    got = subprocess.run([*SPHCH, "study-all", "--reduced", "--out", str(out), "--no-progress"],
                         capture_output=True, text=True, timeout=300)
    assert got.returncode == first.returncode, got.stderr
    assert "computing 0" in got.stdout and "wrote" not in got.stdout, got.stdout


def test_the_study_loader_returns_each_written_studys_tables(reduced):
    import pyarrow.parquet as pq

    import studies

    out, _ = reduced
    for p in specs.shipped():
        name = specs.load(p).name
        got = studies.load(out, name)
        for table, frame in (("results", got.results), ("quantities", got.quantities)):
            stored = pq.read_table(out / name / f"{table}.parquet")
            assert list(frame.columns) == stored.column_names and len(frame) == stored.num_rows, (name, table)


def test_every_quantity_a_study_produced_is_declared_by_its_analysis(reduced):
    import studies

    out, _ = reduced
    for p in specs.shipped():
        study = specs.load(p)
        produced = set(studies.load(out, study.name).quantities["quantity"])
        assert produced <= specs.analysis_quantities(study.analysis), (study.name, produced)
