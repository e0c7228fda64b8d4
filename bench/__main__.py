"""Run every benchmark module and write reports/bench.json and reports/bench.html."""

from __future__ import annotations

import argparse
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
from studies import report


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
    page = report.ENV.get_template("bench.html.j2").render(
        title="sphch benchmarks", prov=report.header(), total_s=doc["total_s"],
        rows=[r for r in rows if "image" not in r], figures=[r for r in rows if "image" in r])
    atomic_write(out / "bench.html", page.encode())
    print(f"wrote {out / 'bench.html'} in {doc['total_s']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
