"""A study end to end: compute what is missing, then write each page whose inputs changed.

All studies of one call share one store and one cluster, so a run two studies need
(the same scene, method and code) is computed once. A page is rewritten only when
what it is made of changed: the spec, its runs' keys, the pending reasons, the
studies package (analyses, templates) or the git commit; otherwise the page, its
tables and its gates are left as they are, which keeps a rerun with nothing
changed to the cost of checking the store.
"""

from __future__ import annotations

import hashlib
import importlib
import traceback
from functools import cache
from pathlib import Path

from sphch import provenance

from . import gates as gate_eval
from . import report
from .page import Page, Section, quantities
from .results import Results
from .runner import Outcome, compute
from .spec import Study
from .store import Store
from .task import canonical

PACKAGE = Path(__file__).resolve().parent


@cache
def studies_hash() -> str:
    h = hashlib.sha256()
    for f in sorted([*PACKAGE.rglob("*.py"), *(PACKAGE / "templates").glob("*")]):
        h.update(f.relative_to(PACKAGE).as_posix().encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def page_digest(study: Study, outcome: Outcome) -> str:
    keys = [t.key for t in study.tasks]
    ident = {"spec": study.raw, "tier": study.tier, "keys": keys,
             "transient": {k: outcome.transient[k]["reason"] for k in keys if k in outcome.transient},
             "studies": studies_hash(), "git": provenance.git_commit()}
    return hashlib.sha256(canonical(ident).encode()).hexdigest()


def run(studies: list[Study], out: Path, *, scheduler: str | None = None, workers: int | None = None,
        progress: bool = True, log=print, stored_only: bool = False) -> list[dict]:
    out = Path(out)
    store = Store(out / "store")
    outcome = compute([t for s in studies for t in s.tasks], store, scheduler=scheduler, workers=workers,
                      progress=progress, log=log, stored_only=stored_only)
    metas = []
    for study in studies:
        digest = page_digest(study, outcome)
        meta = report.read_meta(out, study.name)
        if meta and meta.get("digest") == digest and (out / f"{study.name}.html").exists() \
                and (out / study.name / "gates.json").exists():
            log(f"{study.name}: unchanged, page kept")
        else:
            results = Results(study.tasks, store, outcome.transient)
            page = analyse(study, results)
            gates = gate_eval.evaluate(study.gates, page.quantities, study.tier)
            meta = report.write_study(out, study, page, gates, results.table(), digest)
            log(f"{study.name}: wrote {out / (study.name + '.html')}")
        log(f"  runs {meta['counts']}, gates {meta['gate_counts']}")
        metas.append(meta)
    log(f"index: {report.write_index(out)}")
    return metas


def analyse(study: Study, results: Results) -> Page:
    """The study's page; an analysis that raises gives a page saying so (and failing its gates)."""
    module = importlib.import_module(f"studies.analyses.{study.analysis}")
    try:
        return module.build(study, results)
    except Exception:  # an analysis bug must not take the other studies' pages with it
        tb = traceback.format_exc()
        return Page((Section("Analysis failed", f"The analysis '{study.analysis}' raised:\n\n{tb}"),),
                    quantities([]))
