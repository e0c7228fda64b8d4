"""``sphch``: run a scene, plot a run, compare runs, print facts and keys; studies as plugins.

Exit codes: 0 ok; 1 a run that ended diverged or failed; 2 bad input (the message
names the key, the value and what is allowed).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from importlib.metadata import entry_points
from pathlib import Path

from . import observables, scene as scenes
from .methods import MethodError, available
from .run import check_request, explicit_limit, read_summary, simulate, write_result
from .thermo import FreeEnergy, summary as thermo_summary


def _scene_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", help="scene TOML file")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override a scene key (repeatable), e.g. --set time.t_end=100; an empty value "
                        "(--set initial.lower=) unsets the key, so that its default applies")


def _load(args) -> scenes.Scene:
    return scenes.load(args.scene, scenes.parse_overrides(args.set))


def cmd_info(args) -> int:
    sc = _load(args)
    fe = FreeEnergy.from_scene(sc)
    c0 = sc["initial"].get("c0")
    out = {"scene": args.scene, "thermodynamics": thermo_summary(fe, c0), "explicit_dt_limit": {}}
    for name, m in sorted(available().items()):
        if m.supports(sc) is None:
            out["explicit_dt_limit"][name] = {"lap_bound": m.lap_bound(sc), "dt_max": explicit_limit(sc, m)}
        else:
            out["explicit_dt_limit"][name] = {"unsupported": m.supports(sc)}
    print(json.dumps(out, indent=2))
    return 0


class UsageError(ValueError):
    """A command-line argument that cannot be used (exit 2)."""


def _check_path(out: Path, allowed: str, *, is_dir: bool) -> None:
    """--out must not run into a file where a folder is needed, nor be a folder where a file is."""
    for p in (out, *out.parents) if is_dir else out.parents:
        if p.exists() and not p.is_dir():
            raise UsageError(f"--out {str(out)!r}: {str(p)!r} is a file; allowed is {allowed}")
    if not is_dir and out.is_dir():
        raise UsageError(f"--out {str(out)!r} is a directory; allowed is {allowed}")


def _check_out(out: Path, scene: scenes.Scene, method: str, force: bool) -> None:
    """A result directory that can be written: not a file, and not another run's unless forced."""
    _check_path(out, "a directory (new, or holding a run of the same settings)", is_dir=True)
    previous = read_summary(out)
    if previous is None or force:
        return
    differs = [what for what, old, new in (("method", previous.get("method"), method),
                                           ("resolved scene", previous.get("scene_digest"), scene.digest()))
               if old != new]
    if differs:
        raise UsageError(f"--out {str(out)!r} holds a run with another {' and '.join(differs)} "
                         f"(method {previous.get('method')!r}); allowed is a new directory or one holding "
                         f"a run of the same scene and method; --force overwrites it")


def cmd_run(args) -> int:
    sc = _load(args)
    check_request(sc, args.method)
    window = tuple(args.window) if args.window else None
    if window is not None and not (0 <= window[0] < window[1] and all(map(math.isfinite, window))):
        raise UsageError(f"--window {window[0]:g} {window[1]:g}: allowed is 0 <= T0 < T1, finite")
    out = Path(args.out or f"runs/{Path(args.scene).stem}-{args.method}")
    _check_out(out, sc, args.method, args.force)
    summary, fields = simulate(sc, args.method, progress=True, window=window)
    write_result(out, summary, fields)
    status = summary["status"] + (f" at t = {summary['t_fail']:.6g}: {summary['reason']}"
                                  if summary["status"] == "diverged" else
                                  (f": {summary['reason']}" if summary["status"] == "failed" else ""))
    print(f"{args.method}: {status}")
    print(f"  steps {summary['steps']} (rejected {summary['rejected_steps']}), wall time "
          f"{summary['wall_time_s']:.2f} s, mass drift {summary['mass_drift']:.2e}, "
          f"energy increases {summary['energy_increases']}")
    for key in observables.FITS:
        fit = summary.get(key)  # measured only where the scene coarsens (sphch.observables)
        if fit and not math.isnan(fit["exponent"]):
            print(f"  {key}: {fit['exponent']:.4f}  95% CI [{fit['ci_low']:.4f}, {fit['ci_high']:.4f}] "
                  f"over t in [{fit['window'][0]:g}, {fit['window'][1]:g}] ({fit['n_points']} points)")
    for side, angles in summary.get("contact_angle", {}).items():
        print(f"  contact angle ({side} wall) at t = {summary['times'][-1]:g}: {angles[-1]:.2f} degrees"
              if angles else f"  contact angle ({side} wall): no output")
    print(f"  written to {out}/summary.json, {out}/fields.npz")
    return 0 if summary["status"] == "ok" else 1


def cmd_plot(args) -> int:
    from .dataset import ResultError
    from .plot import plot_run

    out = Path(args.out) if args.out else Path(args.run) / "plot.html"
    _check_path(out, "an HTML file to write", is_dir=False)
    try:
        path = plot_run(Path(args.run), out)
    except ResultError as exc:
        raise UsageError(f"RUN {exc}") from None
    print(f"written {path}")
    return 0


def cmd_compare(args) -> int:
    from .compare import CompareError, compare_runs
    from .dataset import ResultError

    out = Path(args.out or "compare.html")
    _check_path(out, "an HTML file to write", is_dir=False)
    try:
        path = compare_runs([Path(r) for r in args.runs], Path(args.reference) if args.reference else None, out)
    except (ResultError, CompareError) as exc:
        raise UsageError(str(exc)) from None
    print(f"written {path}")
    return 0


def cmd_keys(args) -> int:
    print(scenes.keys_markdown())
    return 0


def cmd_methods(args) -> int:
    for name, m in sorted(available().items()):
        print(f"{name:10s} {m.description}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="sphch", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("run", help="run a scene with one method")
    _scene_args(p)
    p.add_argument("--method", default="sph", help="method name (sphch methods)")
    p.add_argument("--out", help="result directory (default runs/SCENE-METHOD)")
    p.add_argument("--window", nargs=2, type=float, metavar=("T0", "T1"),
                   help="fit window of the coarsening exponent (default [t_end/60, t_end])")
    p.add_argument("--force", action="store_true",
                   help="overwrite a result directory that holds a run of other settings")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("plot", help="one run on a self-contained HTML page")
    p.add_argument("run", help="a result directory of sphch run")
    p.add_argument("--out", help="the page to write (default RUN/plot.html)")
    p.set_defaults(func=cmd_plot)

    p = sub.add_parser("compare", help="runs against a reference on a self-contained HTML page")
    p.add_argument("runs", nargs="+", metavar="RUN", help="result directories of sphch run")
    p.add_argument("--reference", metavar="RUN", help="the run compared against (default: the first)")
    p.add_argument("--out", help="the page to write (default compare.html)")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("info", help="thermodynamic facts and explicit stability limits, as JSON")
    _scene_args(p)
    p.set_defaults(func=cmd_info)

    sub.add_parser("keys", help="the table of scene keys").set_defaults(func=cmd_keys)
    sub.add_parser("methods", help="the installed methods").set_defaults(func=cmd_methods)

    for ep in entry_points(group="sphch.commands"):
        try:
            register = ep.load()
        except ImportError as exc:
            print(f"sphch: warning: commands of {ep.value} unavailable: {exc}", file=sys.stderr)
            continue
        register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (scenes.SceneError, MethodError, UsageError) as exc:
        print(f"sphch: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
