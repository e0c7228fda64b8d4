"""Page builders, one module per kind of study; each defines ``OPTIONS`` (its [study.options]
keys, declared like scene keys) and ``build(study, results) -> studies.page.Page``."""
