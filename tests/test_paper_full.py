"""The full reproduction (``tetherdyn paper``, the paper's grid and step, 20 simulated hours
per run): every number the paper states within its band but Fig. 2's marginal 0.0208 %
(docs/validation.md).  About a minute of CPU: marked ``slow`` (``make test-slow``); the
default run checks the coarse ``--quick`` reproduction (tests/test_paper.py)."""

from __future__ import annotations

import numpy as np
import pytest

from tetherdyn.paper import CHECK_IDS, run_paper
from tetherdyn.results import open_results

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    return run_paper(tmp_path_factory.mktemp("paper"), quick=False)


def test_every_paper_number_is_checked(report):
    assert [c.id for c in report.checks] == list(CHECK_IDS)
    assert not report.quick


def test_every_number_but_fig2_is_within_its_band(report):
    """29 of 30: Fig. 2's three steps differ by 0.0208 % of max |u| against the paper's
    0.02 % (a strict xfail of tests/test_fig2.py documents why)."""
    assert [c.id for c in report.missed] == ["F2"], [(c.id, c.ours) for c in report.missed]
    assert 0.02 < report.fig2_difference_pct < 0.025


def test_full_runs_are_on_the_papers_grid_and_step(report):
    for name in ("deploy", "retrieve"):
        ds = open_results(report.out_dir / f"{name}.nc")
        assert ds.attrs["dx_m"] == 250.0 and ds.attrs["dt_s"] == 0.0365
        assert ds.attrs["status"] == "completed"
        assert float(ds.time.values[-1]) == pytest.approx(72000.0, abs=0.0365)
        # Eq. (16) on the paper's grid, as the report states it: M(t) - M(0) = -k int l'^2
        m, dis = ds.mission_function.values, ds.mission_dissipation.values
        assert np.max(np.abs((m - m[0]) + dis)) / abs(dis[-1]) < 1e-3
