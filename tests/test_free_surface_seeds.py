"""The free-surface page's layers fraction over seeds (studies/analyses/free_surface.py): its exact
interval and the gap between two methods' intervals, against the closed forms of the Clopper-Pearson
bounds at 0 of n and n of n, (alpha/2)^(1/n) and 1 - (alpha/2)^(1/n)."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from studies.analyses import free_surface as fs


def _runs(method: str, layers: int, n: int):
    return [SimpleNamespace(method=method, labels={"group": "seeds", "initial.seed": s + 1},
                            scene={"initial": {"c0": 0.4}}, shape="layers" if s < layers else "disc")
            for s in range(n)]


def _apart(monkeypatch, fd: tuple[int, int], sph: tuple[int, int]) -> float:
    monkeypatch.setattr(fs, "final_shape", lambda r: r.shape)
    monkeypatch.setattr(fs, "unfinished", lambda r: "")
    monkeypatch.setattr(fs, "_final_grid", lambda *a: ("", []))
    rows = []
    fs._seed_section(_runs("fd", *fd) + _runs("sph", *sph), {"reference": "fd"}, rows)
    return next(r["value"] for r in rows if r["quantity"] == "layers_fraction_apart")


def test_the_gap_between_two_methods_intervals_is_the_clopper_pearson_closed_form(monkeypatch):
    # 0 of 8 against 8 of 8: [0, 1 - 0.025^(1/8)] and [0.025^(1/8), 1] are 0.262 apart: the gate fails
    assert _apart(monkeypatch, (0, 8), (8, 8)) == pytest.approx(2 * 0.025 ** (1 / 8) - 1, rel=1e-9)
    # 0 of 4 against 4 of 4 overlap by 0.204: over 4 seeds no outcome fails the gate (it is full-tier only)
    assert _apart(monkeypatch, (0, 4), (4, 4)) == pytest.approx(2 * 0.025 ** (1 / 4) - 1, rel=1e-9)
    assert _apart(monkeypatch, (1, 6), (0, 7)) < 0
