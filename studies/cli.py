"""``sphch study``, ``sphch study-all`` and ``sphch check``: registered as plugin commands of ``sphch``.

Imports of the runner, pandas and dask happen inside the commands, so ``sphch run``
does not pay for them.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from .spec import SpecError


def _workers(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"--workers {text!r}: allowed is a whole number >= 1")
    return n


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="reports", help="report folder (default: reports)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="dask scheduler to use instead of a local cluster")
    p.add_argument("--workers", type=_workers, help="local cluster size (default: one per CPU, 1 thread each)")
    tier = p.add_mutually_exclusive_group()
    tier.add_argument("--reduced", action="store_const", const="reduced", dest="tier",
                      help="the specs' reduced variants (what `make test` runs); same as --tier reduced")
    tier.add_argument("--tier", choices=("reduced", "full", "large"), default="full",
                      help="which variant of the specs: reduced (make test), full (the specs as written, make "
                           "study; the default) or large (big boxes and ensembles, make study-full)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--stored-only", action="store_true",
                   help="compute nothing: write the pages from the runs the store holds, the rest pending (a "
                        "look at a long study, e.g. the large tier, while it runs)")


def cmd_study(args) -> int:
    from . import build, spec

    studies = [spec.load(s, tier=args.tier) for s in args.specs]
    _check_distinct(studies)
    build.run(studies, Path(args.out), scheduler=args.scheduler, workers=args.workers,
              progress=not args.no_progress, stored_only=args.stored_only)
    return _report_failed(Path(args.out), [s.name for s in studies])


def _report_failed(out: Path, names: list[str]) -> int:
    """Print every failed gate of these studies last, where a CI log shows it; 1 if there is one."""
    failed = []
    for name in names:
        for g in json.loads((out / name / "gates.json").read_text()):
            if g["status"] == "fail":
                failed.append(f"  {_gate_line(name, g)}")
    if failed:
        print(f"{len(failed)} gate(s) failed:", *failed, sep="\n")
        return 1
    return 0


def _gate_line(study: str, g: dict) -> str:
    """One gate as both commands print it: a failed one also says where its bound comes from."""
    line = (f"{study}: {g['name']} ({g.get('kind', 'accuracy')}) = {_value(g)} ({g.get('bound_text', '')})"
            f"{'  [' + g['note'] + ']' if g['note'] else ''}")
    return line + (f"  bound: {g['basis']}" if g["status"] == "fail" and g.get("basis") else "")


def _value(g: dict) -> str:
    v = g["value"]
    return "—" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.4g}"


def cmd_study_all(args) -> int:
    from . import spec

    # the large tier is what a spec's [large] says; a spec without one has nothing more to show there
    args.specs = [str(p) for p in spec.shipped() if args.tier != "large" or spec.has_section(p, "large")]
    return cmd_study(args)


def _check_distinct(studies) -> None:
    names = [s.name for s in studies]
    for n in names:
        if names.count(n) > 1:
            raise SpecError(f"study.name = {n!r}: two specs of this call have it; allowed are distinct names")


def cmd_check(args) -> int:
    """Exit 1 if a gate of any study under DIR failed; print every gate."""
    root = Path(args.dir)
    files = [root / "gates.json"] if (root / "gates.json").exists() else sorted(root.glob("*/gates.json"))
    if not files:
        raise SpecError(f"check {root}: no study results here (expected DIR/NAME/gates.json, written by "
                        f"`sphch study`)")
    failed = 0
    for f in files:
        try:
            gates = json.loads(f.read_text())
        except (OSError, ValueError) as exc:
            print(f"{f.parent.name}: unreadable {f.name} ({exc}): counted as a failure")
            failed += 1
            continue
        for g in gates:
            failed += g["status"] == "fail"
            print(f"{g['status']:>7s}  {_gate_line(f.parent.name, g)}")
    print(f"{failed} gate(s) failed" if failed else "all gates passed or pending")
    return 1 if failed else 0


def register(subparsers) -> None:
    p = subparsers.add_parser("study", help="run study specs and write their report pages")
    p.add_argument("specs", nargs="+", metavar="SPEC", help="a spec file, or the name of a shipped spec")
    _common(p)
    p.set_defaults(func=cmd_study)

    p = subparsers.add_parser("study-all", help="every shipped study, and reports/index.html")
    _common(p)
    p.set_defaults(func=cmd_study_all)

    p = subparsers.add_parser("check", help="exit 1 if a gate failed in a report folder")
    p.add_argument("dir", help="report folder (or one study's folder)")
    p.set_defaults(func=cmd_check)
