"""Seed ensembles (studies/ensemble.py): grouping by seed, the t-interval of a mean, bands, overlap.

The interval is checked against scipy.stats.t.interval (an independent implementation of the same
closed form) and against a hand value; the grouping against labels written out by hand.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy import stats

from studies import ensemble as ens


def _run(**labels):
    return SimpleNamespace(labels={"group": "g", "method": "fd", "scene": "s", **labels})


def test_the_interval_of_a_mean_is_students():
    v = [1.0, 2.0, 3.0]
    got = ens.interval(v)
    # mean 2, sample sd 1, t(0.975, 2) = 4.3027: half-width 4.3027 / sqrt 3
    assert got["mean"] == pytest.approx(2.0) and got["n"] == 3
    assert got["half"] == pytest.approx(4.302653 / math.sqrt(3), rel=1e-6)
    rng = np.random.default_rng(3)
    x = rng.normal(size=8)
    lo, hi = stats.t.interval(0.95, len(x) - 1, loc=x.mean(), scale=stats.sem(x))
    assert ens.interval(list(x))["half"] == pytest.approx((hi - lo) / 2, rel=1e-12)


def test_an_interval_ignores_missing_members_and_needs_two():
    got = ens.interval([1.0, math.nan, 3.0, None])
    assert got["n"] == 2 and got["mean"] == pytest.approx(2.0)
    one = ens.interval([5.0])
    assert one["mean"] == 5.0 and math.isnan(one["half"])


def test_runs_split_into_singles_and_ensembles_by_their_seed_labels():
    single = _run()
    a1, a2 = _run(**{"initial.seed": 2}), _run(**{"initial.seed": 1})
    b1 = _run(**{"initial.seed": 1, "sph.disorder": 0.05})
    c1 = _run(**{"initial.seed": 1}, group="h")
    singles, ensembles = ens.split([single, a1, b1, a2, c1])
    assert singles == [single]
    assert [len(e.runs) for e in ensembles] == [2, 1, 1]
    assert ensembles[0].runs == (a2, a1)  # in seed order
    assert ensembles[0].labels == {"group": "g", "method": "fd", "scene": "s"}
    assert ensembles[1].labels["sph.disorder"] == 0.05 and ensembles[2].labels["group"] == "h"


def test_a_band_is_the_interval_at_the_times_every_member_has():
    t = np.array([1.0, 2.0, 3.0])
    members = [(t, np.array([1.0, 2.0, 3.0])), (t, np.array([3.0, 4.0, 5.0])), (t[:2], np.array([2.0, 3.0]))]
    times, mean, lo, hi = ens.band(members)
    assert list(times) == [1.0, 2.0]
    assert list(mean) == pytest.approx([2.0, 3.0])
    assert list(hi - mean) == pytest.approx([4.302653 / math.sqrt(3)] * 2, rel=1e-6)
    assert list(mean - lo) == pytest.approx(list(hi - mean))


def test_overlap_is_at_most_one_exactly_when_the_intervals_meet():
    a = {"mean": 0.0, "half": 1.0}
    assert ens.overlap(a, {"mean": 1.5, "half": 0.5}) == pytest.approx(1.0)
    assert ens.overlap(a, {"mean": 1.4, "half": 0.5}) < 1.0
    assert ens.overlap(a, {"mean": -1.6, "half": 0.5}) > 1.0
    assert math.isnan(ens.overlap(a, {"mean": 0.0, "half": math.nan}))


def test_a_member_is_paired_with_the_reference_of_its_own_initial_field():
    """The same seed on another box draws another field: the large tier's 256^2 SPH seed 1 is not fd's 512^2 one."""
    from studies.analyses.coarsening import _noise

    def member(seed, size):
        return SimpleNamespace(scene={"initial": {"seed": seed}, "domain": {"size": size}})

    assert _noise(member(1, [256, 256])) == _noise(member(1, [256, 256]))
    assert _noise(member(1, [256, 256])) != _noise(member(1, [512, 512]))
    assert _noise(member(1, [256, 256])) != _noise(member(2, [256, 256]))


def test_two_ensembles_of_one_method_on_two_boxes_keep_apart():
    """The large tier has fd on 512^2 (against spectral) and on 256^2 (for fem and SPH): their statistics are
    kept under distinct names, or the second would overwrite the first's."""
    from studies.analyses.coarsening import _name, _several_boxes

    def ensemble(group, size):
        run = SimpleNamespace(method="fd", labels={"group": group, "method": "fd", "scene": "s", "initial.seed": 1},
                              scene={"domain": {"size": size}})
        return ens.Ensemble({"group": group, "method": "fd", "scene": "s"}, (run,))

    big, small = ensemble("ensemble", [512, 512]), ensemble("ensemble-fem-sph", [256, 256])
    assert _several_boxes([big, small]) and not _several_boxes([big, big])
    assert _name(big, True) != _name(small, True)
    assert _name(big) == "fd"
