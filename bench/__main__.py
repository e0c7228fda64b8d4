"""Run every benchmark module and write reports/bench.json and reports/bench.html."""

from __future__ import annotations

import argparse
import html
import importlib
import json
import pkgutil
import sys
import time
import traceback
from pathlib import Path

import bench
from sphch import provenance
from sphch.run import atomic_write


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench")
    ap.add_argument("--out", default="reports")
    ap.add_argument("--only", nargs="*", help="module names (e.g. bench_spectral)")
    args = ap.parse_args(argv)
    names = sorted(m.name for m in pkgutil.iter_modules(bench.__path__) if m.name.startswith("bench_"))
    if args.only:
        names = [n for n in names if n in args.only]
    rows, t0 = [], time.perf_counter()
    for name in names:
        print(f"== {name}", flush=True)
        t = time.perf_counter()
        try:
            got = importlib.import_module(f"bench.{name}").run()
        except Exception:  # one broken benchmark must not hide the others
            traceback.print_exc()
            got = [{"group": name, "name": "error", "value": float("nan"), "unit": "",
                    "note": traceback.format_exc(limit=2).splitlines()[-1]}]
        for r in got:
            r.setdefault("note", "")
            if "image" not in r:
                print(f"  {r['group']:>12s} | {r['name']:<55s} {r['value']:>12.5g} {r['unit']:<8s} {r['note']}")
        rows += got
        print(f"   ({time.perf_counter() - t:.1f} s)", flush=True)
    out = Path(args.out)
    doc = {"rows": [{k: v for k, v in r.items() if k != "image"} for r in rows], "versions": provenance.versions(), "machine": provenance.machine(),
           "git": provenance.git_commit(), "total_s": time.perf_counter() - t0}
    atomic_write(out / "bench.json", json.dumps(doc, indent=1).encode())
    table = [r for r in rows if "image" not in r]
    body = "".join(f"<tr><td>{html.escape(r['group'])}</td><td>{html.escape(r['name'])}</td>"
                   f"<td style='text-align:right'>{r['value']:.5g}</td><td>{html.escape(r['unit'])}</td>"
                   f"<td>{html.escape(r['note'])}</td></tr>" for r in table)
    figures = "".join(f"<figure><img alt='{html.escape(r['name'])}' src='data:image/png;base64,{r['image']}'>"
                      f"<figcaption>{html.escape(r['name'])}</figcaption></figure>" for r in rows if "image" in r)
    page = (f"<!doctype html><html><head><meta charset='utf-8'><title>sphch benchmarks</title></head><body>"
            f"<h1>sphch benchmarks</h1><p>git {html.escape(doc['git'])}, {html.escape(json.dumps(doc['machine']))}, "
            f"total {doc['total_s']:.0f} s</p>{figures}<table border='1' cellpadding='3'><tr><th>group</th><th>what</th>"
            f"<th>value</th><th>unit</th><th>note</th></tr>{body}</table></body></html>")
    atomic_write(out / "bench.html", page.encode())
    print(f"wrote {out / 'bench.html'} in {doc['total_s']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
