"""The experiment figures say what they show: every axis has a label, and
two series that coincide (the same link messages for CV and AR in Fig.
4.4(b); the same estimates for l = 10 and l = 32 bitmaps at n = 10 in fm)
are both visible: the one drawn first is a wider band than the one on it."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from rmr.formation.experiments import figure_fig44, figure_fm, fm_job, hull_job  # noqa: E402


def coinciding_pairs(ax):
    """(under, over) for every two lines with the same data, in drawing order."""
    lines = sorted(ax.get_lines(), key=lambda ln: ln.get_zorder())
    for a, b in itertools.combinations(lines, 2):
        xa, ya = (np.asarray(v, float) for v in a.get_data())
        xb, yb = (np.asarray(v, float) for v in b.get_data())
        if len(xa) and xa.shape == xb.shape and np.allclose(xa, xb) and np.allclose(ya, yb):
            yield a, b


def assert_both_visible(ax):
    pairs = list(coinciding_pairs(ax))
    for under, over in pairs:
        assert under.get_zorder() < over.get_zorder(), (under.get_label(), over.get_label())
        assert under.get_linewidth() >= over.get_linewidth() + 3
        assert under.get_markersize() > over.get_markersize()
    return pairs


def test_fm_axes_are_labelled_and_the_n10_series_are_distinguishable():
    rows = [r for k in (1, 4, 16) for l in (10, 32) for r in fm_job((10, k, l, 40))]
    fig = figure_fm(rows)
    for ax in fig.axes:
        assert ax.get_ylabel() and ax.get_xlabel()
    pairs = [p for ax in fig.axes for p in assert_both_visible(ax)]
    labels = {(u.get_label(), o.get_label()) for u, o in pairs}
    assert ("n=10, l=32", "n=10, l=10") in labels          # they do coincide at n = 10


def test_fig44_panel_b_shows_cv_under_ar():
    rows = hull_job((10, 0)) + hull_job((20, 1))
    fig = figure_fig44(rows)
    for ax in fig.axes:
        assert ax.get_ylabel() and ax.get_xlabel()
    pairs = assert_both_visible(fig.axes[1])
    assert [(u.get_label(), o.get_label()) for u, o in pairs] == \
        [("CV: link messages", "AR: link messages")]
