"""The lens family chosen by the data: the ``auto`` solver's rule.

Every candidate family is fitted to the same curves with the structure
constraints (:data:`CANDIDATES`), all with one principal point (the image
circle's where it was measured, its uncertainty joining each family's; fitted
by each on a full-frame image); :func:`choose` then picks one from what
each fit measured:

* **fit**: ``chi2 = N (rms^2 - rms_min^2) / (rms_min^2 F)``, the sum of
  squares above the best-fitting family's, in units of that family's residual
  variance, ``F`` the residuals' correlation (:func:`solvers.observability.residual_correlation`);
* **criterion**: ``BIC = chi2 + k ln(N / F)`` (``k`` the lens parameters,
  centre included; ``N / F`` independent residuals);
* **determined**: the family's own 2-sigma disc-mean uncertainty, statistical
  and along the valley *as that family can follow it*
  (:func:`solvers.observability.valley_probe` with ``family``), at most
  :data:`solvers.observability.MAX_SIGMA2_PX`.

The lowest criterion wins.  When the winner is not determined, and the
image's structure cannot see the valley at all whatever the family (its
orthogonal pairs leave it open: ``structure_open``, the valley probe without
a family and without a prior), a family's stiffness is the only thing left that fixes
the scale: the lowest-criterion determined family whose misfit is within
the lines' own residual (``sqrt(rms^2 - rms_best^2) <= rms_best``: a smooth
misfit is told from the extraction's smooth errors only above that, as in
:func:`solvers.observability.family_miss`) is then reported instead,
and the result says it rests on that family (``assumed``; the room seen
along its axes: the nine-parameter polynomial slides along the valley, a
one-parameter lens cannot).  Where the structure does close the valley
(real photos of tilted boards) an undetermined winner stays, flagged: a
stiffer family there only trades the statistical uncertainty for its own
model error, which the lines cannot bound.  Another family whose fit is credible against the chosen one
(:func:`solvers.observability.credible`, as in :func:`solvers.observability.second_opinion`)
is the second opinion: their difference is a model uncertainty.  So is
the difference from any *determined* family whose misfit the lines' own
residual covers (:func:`within_residual`): with extraction errors smooth
along each curve, the chi-square's ``N`` makes a family's tiny systematic
edge look decisive (a 256^2 equisolid room: equidistant fits 0.175 px rms,
the true equisolid family 0.186 px, chi2 407 "against" the truth, and the
two lenses differ by 4 px), so the choice between such families is not the
data's and their largest disagreement joins the stated uncertainty.
"""
from __future__ import annotations

import math

from solvers.observability import MAX_SIGMA2_PX, credible

#: the candidate solvers of ``auto``, stiffest first (a tie goes to the simpler family)
CANDIDATES = ("equidistant+manhattan", "equisolid+manhattan", "stereographic+manhattan", "ucm+manhattan",
              "kannala_brandt+manhattan", "paper+manhattan")


def choose(rows, bar_px=MAX_SIGMA2_PX):
    """Pick a family from the candidates' measurements.

    Parameters
    ----------
    rows : list of dict
        One per candidate: ``solver``, ``family``, ``k`` (parameters),
        ``n_points``, ``rms_px`` (residual RMS in its own pixel units),
        ``inflate`` (residual correlation), ``stat_px_2sigma``,
        ``valley_px_2sigma``, ``valley_open`` (the family's own valley),
        ``structure_open`` (the valley without a family or prior is open);
        a row with ``error`` did not fit.
    bar_px : float
        The determined bound on the 2-sigma disc-mean uncertainty (px).

    Returns
    -------
    dict
        ``chosen`` (index into ``rows``), ``best`` (the lowest criterion),
        ``assumed`` (the chosen family is not the best but the best is not
        determined), ``alternative`` (index of the credible second opinion or
        None: the lowest-criterion family whose chi2 is credible),
        ``alternatives`` (every determined family the lines cannot tell from
        the chosen one: chi2 credible or misfit :func:`within_residual`; the
        caller takes their largest disagreement as the model uncertainty) and
        ``table`` (the rows with ``chi2``, ``bic``, ``determined``,
        ``indistinguishable`` added).  ``chosen`` is None when no candidate
        fitted.
    """
    table = [dict(r) for r in rows]
    ok = [i for i, r in enumerate(table) if not r.get("error") and r.get("rms_px") is not None]
    if not ok:
        return {"chosen": None, "best": None, "assumed": False, "alternative": None, "table": table}
    ref = min(ok, key=lambda i: table[i]["rms_px"])
    s2 = max(float(table[ref]["rms_px"]) ** 2, 1e-30)
    F = max(float(table[ref].get("inflate") or 1.0), 1.0)
    for i in ok:
        r = table[i]
        n = max(int(r["n_points"]), 1)
        r["chi2"] = float(n * (float(r["rms_px"]) ** 2 - s2) / (s2 * F))
        r["bic"] = float(r["chi2"] + int(r["k"]) * math.log(max(n / F, 2.0)))
        unc = math.hypot(float(r.get("stat_px_2sigma") or 0.0), float(r.get("valley_px_2sigma") or 0.0))
        r["uncertainty_px_2sigma"] = unc
        r["determined"] = bool(math.isfinite(unc) and unc <= bar_px and not r.get("valley_open"))
    best = min(ok, key=lambda i: (table[i]["bic"], i))
    chosen, assumed = best, False
    if not table[best]["determined"] and table[best].get("structure_open"):
        rb = float(table[best]["rms_px"])
        det = [i for i in ok if table[i]["determined"] and within_residual(table[i]["rms_px"], rb)]
        if det:
            chosen, assumed = min(det, key=lambda i: (table[i]["bic"], i)), True
    c = table[chosen]
    alt, alts = None, []
    for i in sorted(ok, key=lambda i: (table[i]["bic"], i)):
        if i == chosen:
            continue
        rel = c["n_points"] * (table[i]["rms_px"] ** 2 - c["rms_px"] ** 2) / (max(c["rms_px"] ** 2, 1e-30) * F)
        if alt is None and credible(rel, table[i]["k"] - c["k"]):
            alt = i
        # a determined family whose misfit the lines' own residual covers fits them as well, whatever N says
        if table[i]["determined"] and (credible(rel, table[i]["k"] - c["k"])
                                       or within_residual(table[i]["rms_px"], c["rms_px"])):
            table[i]["indistinguishable"] = True
            alts.append(i)
    for i, r in enumerate(table):
        r["chosen"] = i == chosen
    return {"chosen": chosen, "best": best, "assumed": assumed, "alternative": alt, "alternatives": alts,
            "table": table}


def within_residual(rms, rms_ref) -> bool:
    """Whether a fit's misfit beyond another's, ``sqrt(rms^2 - rms_ref^2)``, is within ``rms_ref``: the
    lines' own (smooth, correlated) extraction error, which a smooth model difference cannot be told from
    however many points there are (as :func:`solvers.observability.family_miss` charges a miss)."""
    rms, rms_ref = float(rms), float(rms_ref)
    return math.sqrt(max(rms * rms - rms_ref * rms_ref, 0.0)) <= rms_ref
