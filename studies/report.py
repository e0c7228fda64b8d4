"""Self-contained HTML pages (jinja2): one per study, and the index linking them.

Every figure is inlined as a base64 PNG and the style sheet is in the page, so a page
needs nothing but itself; nothing links outside the report folder.
"""

from __future__ import annotations

import datetime
import json
import math
from pathlib import Path

import jinja2
import pandas as pd
from markupsafe import Markup

from sphch import provenance
from sphch.run import atomic_write

from .gates import bound_text, evidence
from .page import Page, anchor
from .spec import Study

TEMPLATES = Path(__file__).resolve().parent / "templates"
ENV = jinja2.Environment(loader=jinja2.FileSystemLoader(TEMPLATES), autoescape=True, undefined=jinja2.StrictUndefined,
                         trim_blocks=True, lstrip_blocks=True)


def header() -> dict:
    m = provenance.machine()
    return {"date": datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z"),
            "git": provenance.git_commit(), "source_hash": provenance.source_hash(),
            "machine": f"{m['node']} ({m['machine']}, {m['system']} {m['release']}, {m['cpus']} CPUs)",
            "versions": provenance.versions()}


def num(v) -> str:
    if isinstance(v, bool) or v is None:
        return "—" if v is None else str(v)
    if isinstance(v, (int, float)):
        return "—" if isinstance(v, float) and math.isnan(v) else f"{v:.4g}"
    return str(v)


COLLAPSE_ROWS = 12  # a table longer than this is folded, so that the page reads as text and figures


def html_table(df: pd.DataFrame, collapse: int | None = COLLAPSE_ROWS) -> Markup:
    """A DataFrame as an HTML table (pandas escapes the cells), folded in <details> past ``collapse`` rows."""
    if df is None or df.empty:
        return Markup("<p class='meta'>(no rows)</p>")
    table = df.to_html(index=False, na_rep="—", border=0, escape=True, float_format=lambda x: f"{x:.5g}")
    if collapse is not None and len(df) > collapse:
        return Markup(f"<details><summary>{len(df)} rows</summary>{table}</details>")
    return Markup(table)


def linked_conclusions(page: Page, gates: list[dict]) -> list[dict]:
    """Each conclusion with the anchor of its figure (if the page has it) and the gates on its quantities."""
    titles = {f.title for s in page.sections for f in s.figures}
    out = []
    for c in page.conclusions:
        out.append({"text": c.text, "scene": c.scene, "figure": c.figure if c.figure in titles else "",
                    "figure_id": anchor("fig", c.figure) if c.figure in titles else "",
                    "gates": [{"name": g["name"], "status": g["status"], "id": anchor("gate", g["name"])}
                              for g in gates if g["quantity"] in c.quantities and _agree(g["where"], c.labels)]})
    return out


def _agree(where: dict, labels) -> bool:
    """Whether a gate's row selection and a conclusion's labels can hold together: no shared key differs."""
    return all(where[k] == v for k, v in labels if k in where)


def paragraphs(text: str) -> list[str]:
    return [p.strip() for p in text.split("\n\n") if p.strip()]


def counts(statuses: list[str], order=("ok", "diverged", "failed", "pending")) -> dict:
    return {k: statuses.count(k) for k in order if statuses.count(k)}


def write_study(out: Path, study: Study, page: Page, gates: list[dict], runs: pd.DataFrame,
                digest: str) -> dict:
    """Write NAME.html and NAME/{results,quantities}.parquet, gates.json, page.json; return page.json."""
    folder = out / study.name
    statuses = ["pending" if p else s for s, p in zip(runs["status"], runs["pending"])]
    cost = _total(runs, "cpu_time_s")
    wall = _total(runs, "wall_time_s")
    shown_runs = runs[[c for c in ("group", "method", *_sweep_columns(study), "status_text", "wall_time_s",
                                   "cpu_time_s", "steps", "key") if c in runs.columns]].copy()
    shown_runs["key"] = shown_runs["key"].str[:12]
    for g in gates:
        g["bound_text"] = bound_text(g)
        g["where_text"] = ", ".join(f"{k} = {v}" for k, v in g["where"].items())
    prov = header()
    html = ENV.get_template("study.html.j2").render(
        title=study.display_title, study=_StudyView(study), prov=prov, gates=evidence(gates),
        invariants=[g for g in gates if g not in evidence(gates)], page=page,
        runs=shown_runs, counts=counts(statuses), cost_s=cost, wall_s=wall, store_rel="store",
        conclusions=linked_conclusions(page, gates), anchor=anchor, paragraphs=paragraphs, num=num,
        html_table=html_table)
    atomic_write(folder / "results.parquet", _parquet(runs))
    atomic_write(folder / "quantities.parquet", _parquet(page.quantities))
    atomic_write(folder / "gates.json", json.dumps(gates, indent=1, default=str).encode())
    atomic_write(out / f"{study.name}.html", html.encode())
    # invariants hold by construction: they are not evidence, but a failed one still fails the page
    gate_counts = counts([g["status"] for g in evidence(gates)], ("pass", "fail", "pending")) or {"none": 0}
    inv_counts = counts([g["status"] for g in gates if g not in evidence(gates)], ("pass", "fail", "pending"))
    if inv_counts.get("fail"):
        gate_counts["invariant fail"] = inv_counts["fail"]
    meta = {"name": study.name, "title": study.display_title, "summary": paragraphs(study.description)[0]
            if study.description else "", "counts": counts(statuses), "gate_counts": gate_counts,
            "gate_class": "fail" if {"fail", "invariant fail"} & set(gate_counts) else
            ("pending" if "pending" in gate_counts else "pass"),
            "invariant_counts": inv_counts, "cost_s": cost, "wall_s": wall, "estimate_s": study.estimate_s,
            "generated": prov["date"], "digest": digest,
            "reduced": study.reduced, "tier": study.tier, "conclusions": [c.text for c in page.conclusions],
            "scenes": sorted({t.labels["scene"] for t in study.tasks}),
            "per_cost": [{"scene": c["scene"], "text": c["text"], "figure_id": c["figure_id"]}
                         for c in linked_conclusions(page, gates) if c["scene"]]}
    atomic_write(folder / "page.json", json.dumps(meta, indent=1).encode())
    return meta


def write_index(out: Path) -> Path:
    pages = []
    for f in sorted(out.glob("*/page.json")):
        try:
            meta = json.loads(f.read_text())
        except (OSError, ValueError):
            continue
        if (out / f"{meta.get('name')}.html").exists():
            pages.append(meta)
    html = ENV.get_template("index.html.j2").render(title="sphch studies", prov=header(), pages=pages,
                                                    scenes=per_scene(pages), bench=(out / "bench.html").exists())
    atomic_write(out / "index.html", html.encode())
    return out / "index.html"


def per_scene(pages: list[dict]) -> list[dict]:
    """Every scene a study ran, with the sentences that rate its methods' accuracy against their cost.

    A scene no study rates says so and names the studies that ran it, so that a missing answer reads
    as missing, never as silence.
    """
    scenes = {}
    for p in pages:
        for name in p.get("scenes", []):
            scenes.setdefault(name, {"scene": name, "sentences": [], "studies": []})["studies"].append(p["title"])
        for c in p.get("per_cost", []):
            scenes.setdefault(c["scene"], {"scene": c["scene"], "sentences": [], "studies": []})["sentences"].append(
                {"text": c["text"], "href": f"{p['name']}.html" + (f"#{c['figure_id']}" if c["figure_id"] else ""),
                 "study": p["title"]})
    return sorted(scenes.values(), key=lambda s: (not s["sentences"], s["scene"]))


def read_meta(out: Path, name: str) -> dict | None:
    try:
        return json.loads((out / name / "page.json").read_text())
    except (OSError, ValueError):
        return None


class _StudyView:
    """What the template shows of a study."""

    def __init__(self, study: Study):
        self.name, self.display_title, self.description = study.name, study.display_title, study.description
        self.tier, self.estimate_s = study.tier, study.estimate_s
        self.source_name = Path(study.source).name


def _total(runs: pd.DataFrame, column: str) -> float:
    """Sum of a cost column over the distinct runs (a run two groups share is paid once)."""
    if column not in runs:
        return 0.0
    return float(runs.drop_duplicates("key")[column].fillna(0).sum())


def _sweep_columns(study: Study) -> list[str]:
    return sorted({k for t in study.tasks for k in t.labels if k not in ("group", "method", "scene")})


def _parquet(df: pd.DataFrame) -> bytes:
    import io

    buf = io.BytesIO()
    df.to_parquet(buf, index=False)
    return buf.getvalue()
