"""Scenes: one problem description, read from TOML and validated field by field.

A scene is the single input every method reads (docs/model.md; the keys: docs/scene-keys.md). Each key is
declared once in ``SCHEMA`` with its type, default, allowed range and a line of
documentation; loading checks every key against it (``sphch.validation``) and rejects a
bad value with a ``SceneError`` that names the key, the value and what is allowed. The table of
keys (``sphch keys``, docs/scene-keys.md) is generated from the same declaration.
"""

from __future__ import annotations

import ast
import copy
import hashlib
import json
import math
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .validation import (NUMBER, REQUIRED, Key, ValidationError, check_table, fail, in_range, is_number,
                         one_of)

# Scenes raise the shared validator's error; the scene-specific name stays for its callers.
SceneError = ValidationError

SIDES = ("left", "right", "bottom", "top")
BOUNDARY_KINDS = ("periodic", "free", "wall")
MAX_NODES = 4096**2


def _pair_positive(v):
    if len(v) != 2 or not all(is_number(x) and x > 0 and math.isfinite(x) for x in v):
        return "a list of two positive numbers [Lx, Ly]"
    return None


def _pair(v):
    if len(v) != 2 or not all(is_number(x) and math.isfinite(x) for x in v):
        return "a list of two numbers [x, y]"
    return None


def _outputs(v):
    if isinstance(v, bool):
        return "a count >= 1 of log-spaced times, or a list of times in (0, t_end]"
    if isinstance(v, int):
        return None if 1 <= v <= 10000 else "a count between 1 and 10000"
    if not v or not all(is_number(t) and t > 0 and math.isfinite(t) for t in v):
        return "a count >= 1 of log-spaced times, or a non-empty list of positive times"
    return None


SCHEMA: dict[str, dict[str, Key]] = {
    "domain": {
        "size": Key(list, REQUIRED, "domain size [Lx, Ly]", _pair_positive),
        "spacing": Key(NUMBER, 1.0, "node spacing L0 (grid step, particle spacing, mesh size)",
                       in_range(0, None, lo_open=True)),
        "boundary": Key((str, dict), "periodic",
                        "'periodic' | 'free' | 'wall', or a table {left, right, bottom, top}", None),
    },
    "wall": {
        "contact_angle": Key(NUMBER, None, "static contact angle in degrees, through the c = 1 phase "
                             "(required when a side is a wall)", in_range(0, 180)),
        "law": Key(str, "cubic", "wall free energy: 'cubic' f_w = -sigma cos(alpha)(3c^2 - 2c^3) or "
                   "'paper' dmu_w = -(gamma/2) c^2 cos(alpha) (seed eq. 25)", one_of("cubic", "paper")),
        "gamma": Key(NUMBER, 0.5, "gamma of the paper law", in_range(0, None)),
    },
    "free_energy": {
        "kind": Key(str, "regular_solution", "'regular_solution' (seed eq. 5) or 'double_well'",
                    one_of("regular_solution", "double_well")),
        "omega": Key(NUMBER, 1.0, "regular solution: interaction energy omega", in_range(0, None, lo_open=True)),
        "kT": Key(NUMBER, 0.21, "regular solution: temperature kT (the mixture separates for kT < omega/2; "
                  "kT >= omega/2 is a single stable phase)",
                  in_range(0, None, lo_open=True)),
        "rho": Key(NUMBER, 1.0, "double well: barrier scale rho", in_range(0, None, lo_open=True)),
        "c_alpha": Key(NUMBER, 0.0, "double well: first minimum", in_range(None, None)),
        "c_beta": Key(NUMBER, 1.0, "double well: second minimum (> c_alpha)", in_range(None, None)),
        "kappa": Key(NUMBER, 2.0, "gradient energy coefficient kappa in mu = f0' - kappa lap c",
                     in_range(0, None, lo_open=True)),
        "mobility": Key(NUMBER, 1.0, "mobility M", in_range(0, None, lo_open=True)),
    },
    "initial": {
        "kind": Key(str, "noise", "'noise', 'expression' or 'box'", one_of("noise", "expression", "box")),
        "c0": Key(NUMBER, 0.4, "noise: mean concentration, in (0, 1)", in_range(0, 1, True, True)),
        "amplitude": Key(NUMBER, 5e-4, "noise: half-width of the uniform fluctuation on the L0 lattice",
                         in_range(0, 0.5)),
        "seed": Key(int, 0, "noise: random seed", in_range(0, 2**63 - 1)),
        "lattice": Key(NUMBER, 1.0, "noise: spacing of the seeded lattice the noise is drawn on; the "
                       "field between lattice points is its cubic-spline interpolant, so every method "
                       "and every resolution sees the same continuous field", in_range(0, None, lo_open=True)),
        "expr": Key(str, "", "expression: numpy expression in x, y, Lx, Ly, pi", None),
        "inside": Key(NUMBER, 0.99, "box: concentration inside the rectangle", in_range(0, 1, True, True)),
        "outside": Key(NUMBER, 0.01, "box: concentration outside", in_range(0, 1, True, True)),
        "lower": Key(list, None, "box: lower-left corner [x, y] (default: a centred square of a third "
                     "of the domain, resting on the bottom side)", _pair),
        "upper": Key(list, None, "box: upper-right corner [x, y]", _pair),
        "edge": Key(NUMBER, 0.0, "box: length w of tanh edges, c ~ (1 + tanh(d/w))/2 at distance d "
                    "from an edge; 0 is the seed's sharp box (which no scheme can run at spacing "
                    "below ~L0/2: its jump drives c past 1)", in_range(0, None)),
    },
    "time": {
        "t_end": Key(NUMBER, 100.0, "end time", in_range(0, None, lo_open=True)),
        "scheme": Key(str, "implicit",
                      "'implicit' (the default: variable-step BDF2 with the whole chemical potential implicit, "
                      "Newton-GMRES preconditioned by the method's resolvent; chosen by the time-accuracy and "
                      "work-precision studies, docs/schemes.md), 'convex-splitting' (the same BDF2 with the concave "
                      "part implicit only as far as the step stays provably convex), 'semi-implicit' (linearly "
                      "stabilised BDF2, it lags on deep quenches), 'convex-splitting-euler' (first-order convex "
                      "splitting, energy decrease proven), 'semi-implicit-euler' (stabilised Euler) "
                      "or 'explicit-euler' (fixed dt, the seed's)",
                      one_of("implicit", "convex-splitting", "convex-splitting-euler", "semi-implicit",
                              "semi-implicit-euler", "explicit-euler")),
        "dt": Key(NUMBER, None, "explicit: the fixed step (default 0.001); semi-implicit: the first "
                  "step (default 0.01)", in_range(0, None, lo_open=True)),
        "tolerance": Key(NUMBER, None, "adaptive schemes: the local error allowed (default 2e-3 for implicit and convex-splitting, "
                         "1e-3 for the stabilised schemes; docs/schemes.md says how they were chosen). "
                         "implicit, convex-splitting: max|le| / max|c^{n+1} - c^n|, the error relative to the step's "
                         "own change, so the global error is proportional to it; semi-implicit: max|le| / "
                         "max|c - mean c| per step, by step doubling", in_range(0, 1, True, True)),
        "dt_max": Key(NUMBER, 1e9, "adaptive schemes: largest step", in_range(0, None, lo_open=True)),
        "dt_min": Key(NUMBER, 1e-9, "adaptive schemes: a step below this ends the run as diverged",
                      in_range(0, None, lo_open=True)),
        "stabilization": Key((str, int, float), "auto", "semi-implicit: S of the linear stabilisation; "
                             "'auto' = max f0'' over the binodal range and the range of c reached, for BDF2; half of it for Euler", None),
        "energy_check": Key(bool, True, "semi-implicit: reject (and halve) a step that raises the energy "
                            "(convex-splitting never rejects on energy: its energy rises are only counted, as "
                            "summary.json's energy_increases)", None),
        "lag_limit": Key(NUMBER, 0.0, "semi-implicit: a run whose stabilisation term's local error exceeds "
                         "this many tolerances ends as failed ('stabilisation lag'); 0: only recorded, as "
                         "summary.json's stabilisation_lag",
                         in_range(0, None)),
        "douglas_dupont": Key((str, int, float), 0.0, "convex-splitting: A of the Douglas-Dupont term "
                              "-A dt Lc (c^{n+1} - c^n) in mu; 'auto' = M L^2 / 16 with L the explicit "
                              "part's Lipschitz constant, the value under which BDF2 with a fully explicit "
                              "concave part decreases a modified energy; it limits the step to about "
                              "tolerance kappa / A, so the default is 0", None),
        "max_steps": Key(int, 0, "adaptive schemes: a budget of tried steps (accepted and rejected); a run "
                         "that spends it ends as failed at its t (0: no budget)", in_range(0, None)),
        "outputs": Key((int, list), 30, "a count of log-spaced output times in [t_end/1000, t_end], "
                       "or a list of times (time.t_end is always the last output)", _outputs),
        "allow_unstable": Key(bool, False, "explicit: allow dt above the stability limit (stability "
                              "studies); the run then ends as diverged", None),
    },
    "sph": {
        "kernel": Key(str, "quintic", "'quintic' (Morris 1997), 'wendland2' or 'wendland4'",
                      one_of("quintic", "wendland2", "wendland4")),
        "support_radius": Key(NUMBER, 3.1, "kernel support radius in units of the spacing "
                              "(the seed's 'h = 3.1 L0')", in_range(1.0, 10.0, lo_open=True)),
        "disorder": Key(NUMBER, 0.0, "each particle displaced uniformly by up to +-d L0 per axis",
                        in_range(0, 0.5, hi_open=True)),
        "seed": Key(int, 0, "seed of the disorder", in_range(0, 2**63 - 1)),
        "laplacian": Key(str, "brookshaw", "'brookshaw' (seed eq. 10: conserves mass, inconsistent under "
                         "disorder) or 'gmls2' / 'gmls4' (least squares exact for polynomials of degree 2 / 4: "
                         "consistent, does not conserve mass by itself); the biharmonic is nested from it",
                         one_of("brookshaw", "gmls2", "gmls4")),
        "solver": Key(str, "auto", "semi-implicit linear solver: 'cg' (conjugate gradients in the particle-"
                      "volume inner product, lattice FFT/DCT-preconditioned; Brookshaw only), 'krylov' (GMRES, "
                      "the same preconditioner), 'lu' (sparse LU, refactorised per dt; small problems), "
                      "'auto' ('cg' for Brookshaw, 'krylov' otherwise)",
                      one_of("auto", "cg", "krylov", "lu")),
    },
    "fd": {
        "stencil": Key(str, "5-point", "finite-difference Laplacian stencil", one_of("5-point")),
        "pypde_backend": Key(str, "auto", "fd-pypde: py-pde backend, 'auto' (py-pde's choice: numba), "
                             "'numba' or 'numpy' (no compilation; for short runs)",
                             one_of("auto", "numba", "numpy")),
        "pypde_tolerance": Key(NUMBER, 1e-4, "fd-pypde: py-pde's adaptive Euler tolerance, the absolute "
                               "max-norm local error per step (py-pde's own definition and default)",
                               in_range(0, 1, True, True)),
    },
    "fem": {
        "element": Key(str, "P1", "'P1' triangles or 'Q1' quadrilaterals", one_of("P1", "Q1")),
        "mass": Key(str, "lumped", "'lumped' or 'consistent' mass matrix", one_of("lumped", "consistent")),
    },
    "spectral": {
        "threads": Key(int, 1, "FFTW threads", in_range(1, 64)),
    },
    "output": {
        "sample_spacing": Key(NUMBER, None, "spacing of the grid fields and metrics are sampled to "
                              "(default: domain.spacing)", in_range(0, None, lo_open=True)),
    },
}

KIND_KEYS = {
    ("initial", "noise"): {"c0", "amplitude", "seed", "lattice"},
    ("initial", "expression"): {"expr"},
    ("initial", "box"): {"inside", "outside", "lower", "upper", "edge"},
    ("free_energy", "regular_solution"): {"omega", "kT"},
    ("free_energy", "double_well"): {"rho", "c_alpha", "c_beta"},
}


@dataclass(frozen=True)
class Scene:
    """A validated scene: ``data`` holds every section with every key resolved."""

    data: dict
    raw: dict
    source: str = "<dict>"

    def __getitem__(self, section: str) -> dict:
        return self.data[section]

    # -- geometry -----------------------------------------------------------
    @property
    def size(self) -> tuple[float, float]:
        return tuple(float(v) for v in self.data["domain"]["size"])

    @property
    def spacing(self) -> float:
        return float(self.data["domain"]["spacing"])

    @property
    def sample_spacing(self) -> float:
        return float(self.data["output"]["sample_spacing"])

    @property
    def boundary(self) -> dict[str, str]:
        return dict(self.data["domain"]["boundary"])

    @property
    def periodic(self) -> tuple[bool, bool]:
        b = self.boundary
        return b["left"] == "periodic", b["bottom"] == "periodic"

    @property
    def has_wall(self) -> bool:
        return "wall" in self.boundary.values()

    def shape(self, spacing: float | None = None) -> tuple[int, int]:
        """Cells (ny, nx) of a cell-centred grid of the given spacing."""
        h = self.spacing if spacing is None else spacing
        Lx, Ly = self.size
        return round(Ly / h), round(Lx / h)

    # -- identity -----------------------------------------------------------
    def to_toml(self) -> str:
        return to_toml(self.data)

    def digest(self) -> str:
        return hashlib.sha256(json.dumps(self.data, sort_keys=True).encode()).hexdigest()

    def with_overrides(self, overrides: dict[str, Any]) -> "Scene":
        """The scene with ``section.key`` values replaced, re-resolved from what the user gave."""
        raw = copy.deepcopy(self.raw)
        apply_overrides(raw, overrides)
        return validate(raw, self.source)


UNSET = object()  # an override that removes a key, so that its default applies (--set KEY= )


def apply_overrides(raw: dict, overrides: dict[str, Any]) -> None:
    """Set ``section.key`` values in ``raw``; UNSET removes a key.

    An override of a ``kind`` first drops the keys ``raw`` holds for the other kinds of that
    section, so that a scene file written for one kind can be run as another; keys that the
    overrides themselves give are kept (and checked against the new kind).
    """
    for dotted, value in overrides.items():
        section, _, key = dotted.partition(".")
        if key == "kind" and isinstance(value, str) and (section, value) in KIND_KEYS \
                and isinstance(raw.get(section), dict):
            for k in _other_kinds_keys(section, value):
                raw[section].pop(k, None)
    for dotted, value in overrides.items():
        _set_dotted(raw, dotted, value)


def _set_dotted(raw: dict, dotted: str, value: Any) -> None:
    section, _, key = dotted.partition(".")
    if not key:
        raise SceneError(f"override '{dotted}': expected section.key=value, e.g. time.t_end=100")
    raw.setdefault(section, {})
    if not isinstance(raw[section], dict):
        raise SceneError(f"[{section}] must be a table")
    if value is UNSET:
        raw[section].pop(key, None)
    else:
        raw[section][key] = value


def parse_value(text: str) -> Any:
    """A --set value: a TOML literal (1e-3, true, [1, 2], "free"), else the bare string; nothing
    (``--set initial.lower=``) is UNSET: the key is removed and takes its default."""
    if not text:
        return UNSET
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def parse_overrides(items: list[str]) -> dict[str, Any]:
    out = {}
    for item in items:
        key, eq, value = item.partition("=")
        if not eq:
            raise SceneError(f"--set '{item}': expected section.key=value")
        out[key.strip()] = parse_value(value.strip())
    return out


def load(path: str | Path, overrides: dict[str, Any] | None = None) -> Scene:
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise SceneError(f"scene file not found: {path}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise SceneError(f"{path}: not valid TOML: {exc}") from None
    apply_overrides(raw, overrides or {})
    return validate(raw, str(path))


def validate(raw: Any, source: str = "<dict>") -> Scene:
    """Check every section and key of ``raw`` and resolve the defaults."""
    if not isinstance(raw, dict):
        raise SceneError(f"{source}: a scene is a table of sections")
    unknown = set(raw) - set(SCHEMA)
    if unknown:
        raise SceneError(f"unknown section [{sorted(unknown)[0]}]; allowed sections: {', '.join(SCHEMA)}")
    data = {section: check_table(section, keys, raw.get(section, {})) for section, keys in SCHEMA.items()}
    _resolve(data, raw)
    return Scene(data, copy.deepcopy(raw), source)


def _resolve(data: dict, raw: dict) -> None:
    """Cross-key rules: boundary tables, kind-specific keys, defaults that depend on others."""
    dom = data["domain"]
    Lx, Ly = (float(v) for v in dom["size"])
    h = float(dom["spacing"])
    for L, axis in ((Lx, "x"), (Ly, "y")):
        n = L / h
        if abs(n - round(n)) > 1e-9 * max(1.0, n) or round(n) < 4:
            fail("domain.spacing", h, f"a spacing that divides the domain size ({axis}: {L}) into a "
                  f"whole number of at least 4 cells")
    _at_most_max_nodes("domain.spacing", h, Lx, Ly)
    dom["size"] = [Lx, Ly]
    dom["spacing"] = h
    dom["boundary"] = _resolve_boundary(dom["boundary"])

    given_wall = raw.get("wall", {})
    has_wall = "wall" in dom["boundary"].values()
    if has_wall and "contact_angle" not in given_wall:
        raise SceneError("wall.contact_angle is required when a side of domain.boundary is 'wall' "
                         "(degrees, 0-180)")
    if not has_wall:
        if given_wall:
            raise SceneError(f"[wall] given but no side of domain.boundary is 'wall' "
                             f"(boundary = {dom['boundary']})")
        data["wall"] = {}
    else:
        data["wall"]["contact_angle"] = float(data["wall"]["contact_angle"])

    fe = data["free_energy"]
    _only_kind_keys("free_energy", fe["kind"], raw.get("free_energy", {}), data)
    if fe["kind"] == "double_well" and not fe["c_beta"] > fe["c_alpha"]:
        fail("free_energy.c_beta", fe["c_beta"], f"c_beta > c_alpha = {fe['c_alpha']}")
    for k, v in fe.items():
        if isinstance(v, int) and not isinstance(v, bool):
            fe[k] = float(v)

    ini = data["initial"]
    _only_kind_keys("initial", ini["kind"], raw.get("initial", {}), data)
    if ini["kind"] == "noise":
        ini["c0"] = float(ini["c0"])
        ini["amplitude"] = float(ini["amplitude"])
        ini["lattice"] = float(ini["lattice"])
        for L, axis in ((Lx, "x"), (Ly, "y")):
            if abs(L / ini["lattice"] - round(L / ini["lattice"])) > 1e-9 * max(1.0, L) or round(L / ini["lattice"]) < 2:
                fail("initial.lattice", ini["lattice"], f"a spacing that divides the domain size ({axis}: {L})")
        _at_most_max_nodes("initial.lattice", ini["lattice"], Lx, Ly)
        lo, hi = ini["c0"] - ini["amplitude"], ini["c0"] + ini["amplitude"]
        if not (0 < lo and hi < 1):
            fail("initial.amplitude", ini["amplitude"], f"c0 +- amplitude inside (0, 1) (c0 = {ini['c0']})")
    elif ini["kind"] == "expression":
        _check_expression(ini["expr"], Lx, Ly, fe["kind"])
    else:
        lower = ini["lower"] if ini["lower"] is not None else [Lx / 3, 0.0]
        upper = ini["upper"] if ini["upper"] is not None else [2 * Lx / 3, Ly / 3]
        ini["lower"] = [float(v) for v in lower]
        ini["upper"] = [float(v) for v in upper]
        if not (ini["lower"][0] < ini["upper"][0] and ini["lower"][1] < ini["upper"][1]):
            fail("initial.upper", ini["upper"], f"a corner above and right of initial.lower = {ini['lower']}")
        if not (ini["lower"][0] < Lx and ini["lower"][1] < Ly):
            fail("initial.lower", ini["lower"], f"a corner below and left of the domain's far corner "
                  f"[{Lx}, {Ly}], so that the box overlaps the domain")
        if not (ini["upper"][0] > 0 and ini["upper"][1] > 0):
            fail("initial.upper", ini["upper"], "a corner above and right of [0, 0], so that the box "
                  "overlaps the domain")
        ini["inside"], ini["outside"] = float(ini["inside"]), float(ini["outside"])
        ini["edge"] = float(ini["edge"])

    tm = data["time"]
    tm["t_end"] = float(tm["t_end"])
    if tm["dt"] is None:
        tm["dt"] = 0.001 if tm["scheme"] == "explicit-euler" else 0.01
    tm["dt"] = float(tm["dt"])
    if tm["dt"] > tm["t_end"]:
        fail("time.dt", tm["dt"], f"a step no longer than time.t_end = {tm['t_end']}")
    if tm["dt_min"] >= tm["dt_max"]:
        fail("time.dt_min", tm["dt_min"], f"less than time.dt_max = {tm['dt_max']}")
    if tm["tolerance"] is None:
        tm["tolerance"] = 1e-3 if tm["scheme"].startswith("semi-implicit") else 2e-3
    A = tm["douglas_dupont"]
    if isinstance(A, bool) or (isinstance(A, str) and A != "auto") or (
            not isinstance(A, str) and not (A >= 0 and math.isfinite(A))):
        fail("time.douglas_dupont", A, "'auto' or a number >= 0")
    S = tm["stabilization"]
    if isinstance(S, bool) or (isinstance(S, str) and S != "auto") or (
            not isinstance(S, str) and not (S >= 0 and math.isfinite(S))):
        fail("time.stabilization", S, "'auto' or a number >= 0")
    if isinstance(tm["outputs"], list):
        times = sorted({float(t) for t in tm["outputs"]})
        if times[-1] > tm["t_end"] * (1 + 1e-12):
            fail("time.outputs", tm["outputs"], f"times in (0, time.t_end = {tm['t_end']}] (raise "
                  f"time.t_end or drop the later outputs)")
        # a run always ends at t_end: it is the last output whether listed or not
        tm["outputs"] = [t for t in times if t < tm["t_end"] * (1 - 1e-12)] + [tm["t_end"]]
    for k in ("tolerance", "dt_max", "dt_min", "lag_limit"):
        tm[k] = float(tm[k])

    sph = data["sph"]
    sph["support_radius"] = float(sph["support_radius"])
    sph["disorder"] = float(sph["disorder"])
    out = data["output"]
    out["sample_spacing"] = float(out["sample_spacing"] if out["sample_spacing"] is not None else h)
    s = out["sample_spacing"]
    for L, axis in ((Lx, "x"), (Ly, "y")):
        if abs(L / s - round(L / s)) > 1e-9 * max(1.0, L / s) or round(L / s) < 4:
            fail("output.sample_spacing", s, f"a spacing that divides the domain size ({axis}: {L}) "
                  f"into a whole number of at least 4 cells")
    _at_most_max_nodes("output.sample_spacing", s, Lx, Ly)


def _at_most_max_nodes(field: str, h: float, Lx: float, Ly: float) -> None:
    """A grid of spacing h must fit in memory: at most MAX_NODES (4096^2) points."""
    nodes = (Lx / h) * (Ly / h)
    if nodes > MAX_NODES:
        fail(field, h, f"a spacing giving at most {MAX_NODES} = 4096^2 nodes on the domain {Lx} x {Ly} "
              f"(this one gives {nodes:.3g})")


def _other_kinds_keys(section: str, kind: str) -> set[str]:
    """The keys of ``section`` that belong to its other kinds only."""
    other = set().union(*(keys for (sec, k), keys in KIND_KEYS.items() if sec == section and k != kind))
    return other - KIND_KEYS[(section, kind)]


def _only_kind_keys(section: str, kind: str, given: dict, data: dict) -> None:
    own = KIND_KEYS[(section, kind)]
    other = _other_kinds_keys(section, kind)
    stray = sorted(set(given) & other)
    if stray:
        raise SceneError(f"{section}.{stray[0]} does not apply to {section}.kind = '{kind}' "
                         f"(its keys: {', '.join(sorted(own))}); remove it, or unset it with "
                         f"--set {section}.{stray[0]}=")
    for k in other:
        data[section].pop(k, None)


def _resolve_boundary(b: Any) -> dict[str, str]:
    if isinstance(b, str):
        if b not in BOUNDARY_KINDS:
            fail("domain.boundary", b, "'periodic', 'free', 'wall' or a table {left, right, bottom, top}")
        return {s: b for s in SIDES}
    if set(b) != set(SIDES):
        fail("domain.boundary", b, "a table with exactly the keys left, right, bottom, top")
    for side, kind in b.items():
        if kind not in BOUNDARY_KINDS:
            fail(f"domain.boundary.{side}", kind, "'periodic', 'free' or 'wall'")
    for a, c in (("left", "right"), ("bottom", "top")):
        if (b[a] == "periodic") != (b[c] == "periodic"):
            fail(f"domain.boundary.{a}", b[a], f"periodic on both {a} and {c} or on neither")
    return {s: b[s] for s in SIDES}


EXPR_NAMES = {
    name: getattr(np, name)
    for name in ("sin", "cos", "tan", "exp", "log", "sqrt", "tanh", "cosh", "sinh", "arctan", "arctan2",
                 "abs", "where", "minimum", "maximum", "clip", "heaviside", "hypot", "sign", "floor")
}


def compile_expression(expr: str) -> Callable:
    """A numpy expression in x, y, Lx, Ly, pi, checked to use only those names and numpy functions."""
    try:
        tree = ast.parse(expr, mode="eval")
    except SyntaxError as exc:
        raise SceneError(f"initial.expr = {expr!r}: not a Python expression ({exc.msg})") from None
    allowed = set(EXPR_NAMES) | {"x", "y", "Lx", "Ly", "pi"}
    for node in ast.walk(tree):
        if isinstance(node, ast.Name) and node.id not in allowed:
            raise SceneError(f"initial.expr = {expr!r}: unknown name '{node.id}'; allowed: "
                             f"{', '.join(sorted(allowed))}")
        if isinstance(node, (ast.Attribute, ast.Lambda, ast.Subscript, ast.Starred, ast.NamedExpr,
                             ast.ListComp, ast.GeneratorExp, ast.DictComp, ast.SetComp)):
            raise SceneError(f"initial.expr = {expr!r}: only arithmetic and the functions "
                             f"{', '.join(sorted(EXPR_NAMES))} are allowed")
        if isinstance(node, ast.Constant):
            v = node.value
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not abs(v) <= sys.float_info.max:
                raise SceneError(f"initial.expr = {expr!r}: allowed literals are finite numbers, not "
                                 f"{str(v)[:20]}")
            # literals become floats, so 9**9**9 overflows at once instead of computing a huge integer
            node.value = float(v)
    code = compile(tree, "<initial.expr>", "eval")

    def field(x, y, Lx, Ly):
        env = dict(EXPR_NAMES, x=x, y=y, Lx=Lx, Ly=Ly, pi=np.pi)
        with np.errstate(all="ignore"):
            return np.broadcast_to(np.asarray(eval(code, {"__builtins__": {}}, env), dtype=float),
                                   np.broadcast(x, y).shape)

    return field


def _check_expression(expr: str, Lx: float, Ly: float, kind: str) -> None:
    if not expr.strip():
        raise SceneError("initial.expr is required when initial.kind = 'expression'")
    f = compile_expression(expr)
    X, Y = np.meshgrid(np.linspace(0, Lx, 65), np.linspace(0, Ly, 65))
    try:
        v = f(X, Y, Lx, Ly)
    except Exception as exc:  # the user's expression may raise anything numpy raises
        raise SceneError(f"initial.expr = {expr!r}: cannot be evaluated ({type(exc).__name__}: {exc})") from None
    if not np.all(np.isfinite(v)):
        raise SceneError(f"initial.expr = {expr!r}: not finite everywhere in the domain")
    if not (v.min() > 0 and v.max() < 1):
        raise SceneError(f"initial.expr = {expr!r}: allowed are values inside (0, 1); "
                         f"it ranges over [{v.min():.4g}, {v.max():.4g}]")


def to_toml(data: dict) -> str:
    """Write a resolved scene back as TOML (the subset this schema uses)."""

    def lit(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, float):
            return repr(v) if math.isfinite(v) else ("inf" if v > 0 else "-inf")
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(lit(x) for x in v) + "]"
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {lit(x)}" for k, x in v.items()) + " }"
        return str(v)

    lines = []
    for section, keys in data.items():
        if not keys:
            continue
        lines.append(f"[{section}]")
        lines += [f"{k} = {lit(v)}" for k, v in keys.items() if v is not None]
        lines.append("")
    return "\n".join(lines)


def keys_markdown() -> str:
    """The table of scene keys for the README, generated from SCHEMA."""
    rows = ["| key | default | meaning |", "| --- | --- | --- |"]
    for section, keys in SCHEMA.items():
        for name, key in keys.items():
            default = "required" if key.default is REQUIRED else ("—" if key.default is None else repr(key.default))
            rows.append(f"| `{section}.{name}` | {default} | {key.doc} |")
    return "\n".join(rows)
