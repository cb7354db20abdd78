"""Slow tier: the lens x solver table at sigma = 0.1 px (the full table: python -m reports.fit_table)."""
import pytest

from reports.fit_table import LENSES, fmt_row, run_table


@pytest.mark.slow
def test_well_posed_meets_the_team_goal_on_every_185_lens():
    """paper+manhattan, sigma = 0.1 px, 1024 px: mean <= 1 and p95 <= 3 arcmin for every preset lens.

    The paper's exact solver runs beside it; its error is printed, not thresholded.
    """
    rows = run_table(sigma=0.1, size=1024, lenses=LENSES, solvers=["paper", "paper+manhattan"], log=print)
    for r in rows:
        print(fmt_row(r))
    well = {r["lens"]: r for r in rows if r["solver"] == "paper+manhattan"}
    assert set(well) == set(LENSES)
    for ln, r in well.items():
        assert r["converged"], (ln, r["reason"])
        # measured mean / p95 (fit on 3/4 of the curves): equidistant 0.28 / 0.40, equisolid 0.17 / 0.31,
        # stereographic 0.16 / 0.26, kannala_brandt 0.17 / 0.28, ucm 0.12 / 0.20,
        # double_sphere 0.92 / 1.50, paper_poly 0.07 / 0.18, ocamcalib 0.47 / 0.81
        assert r["mean"] <= 1.0 and r["p95"] <= 3.0, (ln, r["mean"], r["p95"])
