"""The time error of a compared quantity: every compared run rerun at a tighter tolerance.

A spec asks for it with the analysis option ``time_error = {factor = 0.1, groups = [...]}``
(``[study.options]``; the analyses that compare methods declare it as ``OPTION``). Each
simulation of the listed groups (default: every simulation group) then gets a *tight rerun*:
the same task with ``time.tolerance`` (``time.dt`` for explicit Euler) multiplied by
``factor``, labelled ``time_rerun = factor``. ``studies.results.Results`` keeps the reruns out of
``runs`` (the compared runs) and gives each run's own with ``rerun(run)``.

The time error of a quantity Q computed from runs is |Q(the runs) - Q(their tight reruns)|; of a
distance between a run and a reference it is the distance of each run to its own tight rerun,
summed (the triangle inequality bounds the change of the distance by it). Either difference is
divided by 1 - factor^SLOPE_MIN (``extrapolated``): the rerun keeps its own time error, which
with a global error proportional to tolerance^p is factor^p of the run's, and the least slope p
the tests allow the default scheme makes the division the largest.

A quantity whose time error is not below a third of its value is *time-dominated*: the number is
the time scheme's, not a method difference. ``verdict`` says which, ``fields`` gives the two
columns a quantity row carries (``time_error``, ``time_verdict``), and the gates
(``studies.gates``) fail on a row that is time-dominated or whose time error was asked for but
could not be measured.
"""

from __future__ import annotations

import copy
import math

from sphch import scene as scenes
from sphch.validation import Key

LABEL = "time_rerun"  # the label of a tight rerun: its factor
# the least slope of the default scheme's global error against its tolerance that the tests allow
# (docs/studies.md#time-error)
SLOPE_MIN = 0.8
RATIO = 3.0           # the time error must be below value / RATIO
RESOLVED, DOMINATED, NOT_MEASURED = "resolved", "time-dominated", "not measured"
SIMULATE = "studies.tasks.simulation:simulate"


def _check(v):
    if not v:
        return None
    if set(v) - {"factor", "groups"} or "factor" not in v:
        return "{factor = f, [groups = ['group', ...]]} with 0 < f < 1"
    f = v["factor"]
    if isinstance(f, bool) or not isinstance(f, (int, float)) or not 0 < f < 1:
        return f"a factor 0 < f < 1 (factor = {f!r})"
    if not isinstance(v.get("groups", []), list) or not all(isinstance(g, str) for g in v.get("groups", [])):
        return "groups: a list of group names"
    return None


OPTION = Key(dict, {}, "{factor = f, groups = [...]}: rerun every simulation of these groups (default all) at "
             "time.tolerance (explicit Euler: time.dt) times f, for the time error of each compared quantity "
             "(docs/studies.md#time-error); empty: no reruns", _check)


def tight_scene(scene: dict, factor: float) -> dict:
    """The resolved scene with its time error made ``factor`` times smaller: tolerance, or dt if explicit."""
    data = copy.deepcopy(scene)
    tm = data["time"]
    key = "dt" if tm["scheme"] == "explicit-euler" else "tolerance"
    # rounded to 12 digits, so that 1e-5 x 0.1 is 1e-6, not 1.0000000000000002e-06: a rerun that is
    # another run of the study (a ladder's next tolerance) has its key, and is computed once
    tm[key] = float(f"{tm[key] * factor:.12g}")
    return scenes.validate(data, "<time-error rerun>").data


def reruns(tasks, option: dict, group_names: list[str]) -> list:
    """The tight rerun of every simulation task of the option's groups (none when the option is empty)."""
    from .task import Task

    if not option:
        return []
    groups = option.get("groups") or group_names
    unknown = [g for g in groups if g not in group_names]
    if unknown:
        raise scenes.SceneError(f"study.options.time_error.groups name {unknown[0]!r}: allowed are group "
                                f"names: {', '.join(group_names)}")
    f = float(option["factor"])
    return [Task(t.func, dict(t.params, scene=tight_scene(t.params["scene"], f)), dict(t.labels, **{LABEL: f}),
                 t.priority) for t in tasks if t.func == SIMULATE and t.labels["group"] in groups]


def is_rerun(task) -> bool:
    return LABEL in task.labels


def extrapolated(difference, rerun):
    """The time error of a run from its ``difference`` to its tight ``rerun``: the difference is
    (1 - f^p) of the run's own time error (f the rerun's factor, p the slope of the global error
    against the tolerance), so it is divided by that at p = ``SLOPE_MIN``; a steeper slope makes the
    estimate larger than the true error, never smaller. An array divides element by element."""
    return difference / (1.0 - float(rerun.labels[LABEL]) ** SLOPE_MIN)


def pair_key(labels: dict) -> tuple:
    """What a run and its tight rerun share: every label but the rerun's."""
    return tuple(sorted((k, repr(v)) for k, v in labels.items() if k != LABEL))


def verdict(value: float, time_error: float) -> str:
    """RESOLVED if the time error is below |value| / RATIO, DOMINATED if not, NOT_MEASURED without a number."""
    if time_error == 0:  # no time stepping at all (an operator task): nothing for a time error to dominate
        return RESOLVED
    if not (math.isfinite(value) and math.isfinite(time_error)):
        return NOT_MEASURED
    return RESOLVED if time_error < abs(value) / RATIO else DOMINATED


def fields(value: float, time_error: float) -> dict:
    """The columns of a quantity row that carries a time error."""
    return {"time_error": float(time_error), "time_verdict": verdict(value, time_error)}


def blocking(verdicts) -> list[str]:
    """The verdicts that stop a gate from presenting its value as a method difference."""
    return [v for v in verdicts if v in (DOMINATED, NOT_MEASURED)]
