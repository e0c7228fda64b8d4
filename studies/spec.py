"""Study specifications: TOML files validated as strictly as scenes, expanded into tasks.

A spec has four parts (see ``studies/specs/*.toml`` and ``sphch study --help``):

- ``[study]``: name, title, description (with the cost estimate), the analysis that
  builds its page (a module of ``studies.analyses``) and that analysis' options;
- ``[[runs]]``: groups of runs; each names a scene, methods, a task function, fixed
  scene overrides (``set``), task parameters (``params``) and a ``sweep`` of scene
  keys ("section.key") or task parameters ("params.name") over lists of values,
  expanded as their Cartesian product, and a ``zip`` of lists of one length taken together
  (a parameter that moves with another, e.g. a support radius growing with the resolution);
- ``[[gates]]``: expectations on the quantities the analysis computes;
- ``[reduced]``: the small variant ``make test`` runs: overrides for every group,
  replacement sweep lists, groups to drop, analysis options, and per group
  (``[reduced.runs.NAME]``) its own methods, overrides, sweep and zip lists;
- ``[large]``: the large tier ``make study-full`` runs (big boxes, on a cluster), in the same form.

A spec loads as one *tier*: ``reduced``, ``full`` (the spec as written: ``make study``) or
``large``; the two variant sections are applied on top of the full spec.

Every key is declared once below with ``sphch.scene.Key`` and checked by the same
``check_table`` as scene keys; each run's scene is built and validated when the
spec loads, so a bad value anywhere is reported with the key that holds it before
anything runs.
"""

from __future__ import annotations

import copy
import importlib
import itertools
import json
import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sphch import methods as method_registry
from sphch import scene as scenes
from sphch.scene import SceneError
from sphch.validation import REQUIRED, Key, check_table, in_range, one_of

from . import time_error
from .task import Task, resolve

SPECS = Path(__file__).resolve().parent / "specs"
SCENES = Path(__file__).resolve().parent / "scenes"
SIMULATE = "studies.tasks.simulation:simulate"
ANALYSES = ("coarsening", "free_surface", "contact_angle", "wall_box", "convergence", "work_precision",
            "stability", "time_accuracy")


class SpecError(SceneError):
    """A study specification value that is missing, of the wrong type or out of range."""


def _name(v):
    return None if re.fullmatch(r"[a-z0-9][a-z0-9-]*", v) else "lower-case letters, digits and '-'"


def _methods(v):
    known = method_registry.names()
    if not isinstance(v, list) or not v or not all(isinstance(m, str) and m in known for m in v):
        return "a non-empty list of registered methods: " + ", ".join(known)
    if len(set(v)) != len(v):
        return "a list without repeats"
    return None


def _sweep(v):
    for k, values in v.items():
        if not isinstance(values, list) or not values:
            return f"a table of non-empty lists of values ('{k}' is not one)"
    return None


def _zip(v):
    if why := _sweep(v):
        return why
    lengths = {len(values) for values in v.values()}
    if len(lengths) > 1:
        return "lists of one length, taken together ('" + "', '".join(f"{k}' has {len(x)}" for k, x in v.items()) + ")"
    return None


def _dotted(v):
    for k in v:
        section, _, key = k.partition(".")
        if section == "params" and key:
            continue
        if section not in scenes.SCHEMA or key.partition(".")[0] not in scenes.SCHEMA[section]:
            return f"'section.key' scene keys or 'params.name' ('{k}' is neither)"
    return None


def _both(*checks):
    def check(v):
        return next((why for c in checks if (why := c(v))), None)

    return check


VARIANTS = ("reduced", "large")  # the sections applied on top of the full spec, one per tier
TIERS = ("reduced", "full", "large")


def _tier_list(v):
    ok = v and len(set(v)) == len(v) and all(isinstance(t, str) and t in TIERS for t in v)
    return None if ok else f"a non-empty list of distinct tiers among {', '.join(TIERS)}"


def _mode(v):
    return one_of(*TIERS, "both")(v) if isinstance(v, str) else _tier_list(v)


def gate_tiers(mode) -> tuple[str, ...]:
    """The tiers a gate's ``mode`` names ('both' is every tier)."""
    return TIERS if mode == "both" else (mode,) if isinstance(mode, str) else tuple(mode)


TOP = {"study", "runs", "gates", *VARIANTS}


STUDY = {
    "name": Key(str, REQUIRED, "page name (reports/NAME.html)", _name),
    "title": Key(str, REQUIRED, "page title", None),
    "description": Key(str, "", "what the study shows, and its cost estimate", None),
    "analysis": Key(str, REQUIRED, "the page builder, a module of studies.analyses", one_of(*ANALYSES)),
    "estimate_s": Key((int, float), REQUIRED, "estimated cold cost in core-seconds with every method present",
                      in_range(0, None)),
    "options": Key(dict, {}, "options of the analysis (its OPTIONS)", None),
}
RUNS = {
    "name": Key(str, REQUIRED, "group name, the 'group' label of its runs", _name),
    "scene": Key(str, REQUIRED, "a scene of studies/scenes (without .toml) or a path relative to the spec", None),
    "methods": Key(list, REQUIRED, "methods to run", _methods),
    "task": Key(str, SIMULATE, "task function, 'module:name'", None),
    "set": Key(dict, {}, "scene overrides {'section.key' = value}", _dotted),
    "params": Key(dict, {}, "task parameters", None),
    "sweep": Key(dict, {}, "'section.key' or 'params.name' = [values]: all combinations", _both(_sweep, _dotted)),
    "zip": Key(dict, {}, "'section.key' or 'params.name' = [values], lists of one length taken together (the i-th "
               "of each at once), one more sweep dimension: a parameter that moves with another",
               _both(_zip, _dotted)),
    "tiers": Key(list, list(TIERS), "the tiers that run this group (default every tier; a variant may still drop "
                 "it): ['large'] for a group only make study-full runs", _tier_list),
    "priority": Key((int, float), 0, "added to the runner's log10 cost estimate of these runs, so a group the "
                    "estimate underrates starts early instead of leaving one worker busy at the end; order only",
                    in_range(-10, 10)),
}
GATE = {
    "name": Key(str, REQUIRED, "what the gate checks, in words", None),
    "kind": Key(str, REQUIRED, "'accuracy' (the value measures how right the answer is, and a bug can move it) "
                "or 'invariant' (a property the code enforces by construction, e.g. mass projected back or "
                "energy rises rejected: shown apart, not counted as evidence)", one_of("accuracy", "invariant")),
    "quantity": Key(str, REQUIRED, "a quantity the analysis computes (see the page's quantities table)", None),
    "where": Key(dict, {}, "labels the quantity's rows must have, e.g. {method = 'fd'}", None),
    "reduce": Key(str, "max", "how the selected values combine: 'max', 'min', 'mean', 'only' (exactly one) "
                  "or 'worst' (every row must pass)", one_of("max", "min", "mean", "only", "worst")),
    "op": Key(str, REQUIRED, "'<=', '>=' or 'within' (|value - bound| <= tol)", one_of("<=", ">=", "within")),
    "bound": Key((int, float), REQUIRED, "the bound", in_range(None, None)),
    "tol": Key((int, float), None, "the half-width of 'within'", in_range(0, None)),
    "mode": Key((str, list), "both", "the tier the gate applies to ('full', 'reduced', 'large', or 'both': every "
                "tier), or a list of tiers, e.g. ['full', 'large']", _mode),
    "basis": Key(str, None, "where the bound comes from, shown under the gate's name: the value measured, with "
                 "its spread and the commit it was measured at, or the closed form or invariant it holds to", None),
}
REDUCED = {
    "set": Key(dict, {}, "scene overrides applied to every group after its own", _dotted),
    "params": Key(dict, {}, "task parameters replaced in every group that has them", None),
    "sweep": Key(dict, {}, "sweep lists replacing those of the same key in every group",
                 _both(_sweep, _dotted)),
    "drop": Key(list, [], "groups left out of the variant", None),
    "runs": Key(dict, {}, "per group: {NAME = {methods, set, sweep}}, applied after the keys above", None),
    "options": Key(dict, {}, "analysis options replaced in the variant", None),
    "estimate_s": Key((int, float), None, "estimated cold cost of the variant in core-seconds (without it its pages "
                      "give none: the full tier's would mislead)", in_range(0, None)),
}
REDUCED_RUN = {
    "methods": Key(list, None, "the methods the group runs in the variant", _methods),
    "set": Key(dict, {}, "scene overrides of this group", _dotted),
    "sweep": Key(dict, {}, "sweep lists of this group replaced", _both(_sweep, _dotted)),
    "zip": Key(dict, {}, "zip lists of this group replaced (all of them, of one length)", _both(_zip, _dotted)),
}


@dataclass(frozen=True)
class Gate:
    name: str
    kind: str
    quantity: str
    where: dict
    reduce: str
    op: str
    bound: float
    tol: float | None
    mode: tuple[str, ...]   # the tiers it applies to
    basis: str | None = None  # where the bound comes from (GATE["basis"])


@dataclass(frozen=True)
class Study:
    name: str
    title: str
    description: str
    analysis: str
    estimate_s: float | None  # the tier's own (None: a variant that gives none)
    options: dict
    tasks: tuple[Task, ...]
    gates: tuple[Gate, ...]
    tier: str
    source: str
    raw: dict

    @property
    def reduced(self) -> bool:
        return self.tier == "reduced"

    @property
    def display_title(self) -> str:
        return self.title + ("" if self.tier == "full" else f" ({self.tier})")


def find(spec: str) -> Path:
    """A spec by path, or by name among the shipped specs."""
    p = Path(spec)
    if p.suffix == ".toml" or p.exists():
        return p
    return SPECS / f"{spec.replace('-', '_')}.toml"


def shipped() -> list[Path]:
    return sorted(SPECS.glob("*.toml"))


def has_section(path: Path, section: str) -> bool:
    return section in tomllib.loads(Path(path).read_text())


def load(spec: str | Path, reduced: bool = False, tier: str | None = None) -> Study:
    path = find(str(spec))
    try:
        raw = tomllib.loads(path.read_text())
    except FileNotFoundError:
        known = ", ".join(p.stem.replace("_", "-") for p in shipped())
        raise SpecError(f"study spec not found: {path} (shipped: {known})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise SpecError(f"{path}: not valid TOML: {exc}") from None
    return validate(raw, path, reduced, tier)


def validate(raw: Any, path: Path, reduced: bool = False, tier: str | None = None) -> Study:
    """The spec as one tier (``tier``; default 'reduced' if ``reduced``, else 'full')."""
    tier = tier or ("reduced" if reduced else "full")
    if tier not in TIERS:
        raise SpecError(f"tier {tier!r}: allowed are {', '.join(TIERS)}")
    if not isinstance(raw, dict):
        raise SpecError(f"{path}: a study spec is a table")
    unknown = sorted(set(raw) - TOP)
    if unknown:
        raise SpecError(f"unknown section [{unknown[0]}]; allowed: [study], [[runs]], [[gates]], [reduced], [large]")
    study = check_table("study", STUDY, raw.get("study", {}))
    variants = {v: check_table(v, REDUCED, raw.get(v, {})) for v in VARIANTS}
    runs = _tables(raw, "runs")
    if not runs:
        raise SpecError("runs: a spec needs at least one [[runs]] group")
    groups = [check_table(f"runs[{i}]", RUNS, g) for i, g in enumerate(runs)]
    names = [g["name"] for g in groups]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise SpecError(f"runs.name = {dup!r}: allowed are distinct group names")
    for v, var in variants.items():
        for d in [*var["drop"], *var["runs"]]:
            if d not in names:
                raise SpecError(f"{v}.drop / {v}.runs name {d!r}: allowed are group names: {', '.join(names)}")
        var["runs"] = {g: check_table(f"{v}.runs.{g}", REDUCED_RUN, x) for g, x in var["runs"].items()}
    red = variants.get(tier)
    gates = tuple(_gate(i, g) for i, g in enumerate(_tables(raw, "gates")))
    known = analysis_quantities(study["analysis"])
    for i, g in enumerate(gates):
        if g.quantity not in known:
            raise SpecError(f"gates[{i}].quantity = {g.quantity!r}: allowed are the quantities analysis "
                            f"{study['analysis']!r} computes: {', '.join(sorted(known))}")
    options = _options(study["analysis"], dict(study["options"], **(red["options"] if red else {})))
    tasks = []
    for i, g in enumerate(groups):
        if tier not in g["tiers"] or (red and g["name"] in red["drop"]):
            continue
        tasks += _expand(f"runs[{i}]", g, red, path)
    if not tasks:
        raise SpecError(f"{tier}.drop: the {tier} variant leaves no runs")
    try:
        tasks += time_error.reruns(tasks, options.get("time_error", {}), names)
    except SceneError as exc:
        raise SpecError(str(exc)) from None
    return Study(study["name"], study["title"], study["description"], study["analysis"],
                 _estimate(study, red), options, tuple(tasks), gates, tier, str(path), raw)


def _estimate(study: dict, variant: dict | None) -> float | None:
    got = study["estimate_s"] if variant is None else variant["estimate_s"]
    return None if got is None else float(got)


def _tables(raw: dict, name: str) -> list:
    v = raw.get(name, [])
    if not isinstance(v, list) or not all(isinstance(t, dict) for t in v):
        raise SpecError(f"{name}: expected an array of tables, [[{name}]]")
    return v


def _gate(i: int, raw: dict) -> Gate:
    g = check_table(f"gates[{i}]", GATE, raw)
    if g["op"] == "within" and g["tol"] is None:
        raise SpecError(f"gates[{i}].tol is required when op = 'within'")
    if not all(isinstance(v, (str, int, float, bool)) for v in g["where"].values()):
        raise SpecError(f"gates[{i}].where = {g['where']!r}: allowed are labels with scalar values")
    return Gate(g["name"], g["kind"], g["quantity"], g["where"], g["reduce"], g["op"], float(g["bound"]),
                None if g["tol"] is None else float(g["tol"]), gate_tiers(g["mode"]), g["basis"])


def analysis_quantities(analysis: str) -> frozenset:
    """The quantity names an analysis can produce (its QUANTITIES, or the registry's entry for it)."""
    from .analyses import DECLARED

    module = importlib.import_module(f"studies.analyses.{analysis}")
    return frozenset(getattr(module, "QUANTITIES", None) or DECLARED[analysis])


def _options(analysis: str, options: dict) -> dict:
    module = importlib.import_module(f"studies.analyses.{analysis}")
    return check_table("study.options", module.OPTIONS, options)


def _scene_path(ref: str, spec_path: Path) -> Path:
    if ref.endswith(".toml"):
        p = Path(ref)
        return p if p.is_absolute() else spec_path.parent / p
    return SCENES / f"{ref}.toml"


def _expand(where: str, g: dict, red: dict | None, spec_path: Path) -> list[Task]:
    fn = resolve(g["task"])
    own = red["runs"].get(g["name"], {"methods": None, "set": {}, "sweep": {}, "zip": {}}) if red else None
    methods = (own["methods"] or g["methods"]) if red else g["methods"]
    overrides = dict(g["set"], **(dict(red["set"], **own["set"]) if red else {}))
    params = dict(g["params"])
    sweep = dict(g["sweep"])
    if red:
        params.update({k: v for k, v in red["params"].items() if k in fn.params})
        sweep.update({k: v for k, v in red["sweep"].items() if k in sweep})
        sweep.update({k: v for k, v in own["sweep"].items() if k in sweep})
    zipped = dict(own["zip"] or g["zip"]) if red else dict(g["zip"])
    if set(zipped) != set(g["zip"]):
        raise SpecError(f"{where}.zip: the variant's zip lists name {sorted(zipped)}, the group's {sorted(g['zip'])}")
    both = set(zipped) & set(sweep)
    if both:
        raise SpecError(f"{where}: {sorted(both)[0]!r} is in both sweep and zip; allowed is one of them")
    if zipped:
        sweep["zip"] = [dict(zip(zipped, point)) for point in zip(*zipped.values())]
    try:
        base = scenes.load(_scene_path(g["scene"], spec_path))
    except SceneError as exc:
        raise SpecError(f"{where}.scene = {g['scene']!r}: {exc}") from None
    tasks = []
    for point in itertools.product(*sweep.values()) if sweep else [()]:
        coords = dict(zip(sweep, point))
        coords = dict({k: v for k, v in coords.items() if k != "zip"}, **coords.get("zip", {}))
        scene_keys = dict(overrides, **{k: v for k, v in coords.items() if not k.startswith("params.")})
        task_params = dict(params, **{k[7:]: v for k, v in coords.items() if k.startswith("params.")})
        label = f"{where} (group {g['name']!r}{', ' if coords else ''}" + \
            ", ".join(f"{k} = {v!r}" for k, v in coords.items()) + ")"
        try:
            sc = base.with_overrides(copy.deepcopy(scene_keys))
            checked = check_table(f"{where}.params", fn.params, task_params)
        except SceneError as exc:
            raise SpecError(f"{label}: {exc}") from None
        for m in methods:
            try:
                method = method_registry.get(m)
            except method_registry.MethodError:
                method = None  # not loadable here: the run is shown as pending, not refused
            why = method.supports(sc) if method is not None else None
            if why:
                raise SpecError(f"{label}.methods: {m!r} cannot run this scene: {why}")
            labels = {"group": g["name"], "method": m, "scene": g["scene"],
                      **{k: _label_value(v) for k, v in coords.items()}}
            tasks.append(Task(g["task"], {"scene": sc.data, "method": m, **checked}, labels, g["priority"]))
    return tasks


def _label_value(v: Any) -> Any:
    """Sweep values as table labels: finite scalars as they are, anything else as JSON text."""
    if isinstance(v, bool) or isinstance(v, str) or (isinstance(v, (int, float)) and math.isfinite(v)):
        return v
    return json.dumps(v)
