"""Page builders, one module per kind of study; each defines ``OPTIONS`` (its [study.options]
keys, declared like scene keys) and ``build(study, results) -> studies.page.Page``.

Each also declares ``QUANTITIES``, the names of the quantity rows it can produce, so that a
gate on a name no analysis computes is refused when the spec loads. ``DECLARED`` holds the
declaration of the modules that do not carry it themselves (yet).
"""

from .common import HEALTH

DECLARED = {
    "stability": ("dt_ratio", "stable_at_every_step_tried", "survived", "silent_failure", "lagging_dynamics",
                  "binodal_gap", "binodal_mean_gap", "mass_drift"),
    "work_precision": ("field_error", "omega_error"),
}
