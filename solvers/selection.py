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

The lowest criterion wins; with several photos of one camera the criterion
first asks the **held-out photos** (:func:`heldout_objective`, summed over
the leave-one-photo-out folds of :func:`leave_one_out`: the fit's own
objective on a photo the lens was not fitted to): only the families that
predict them as well as the best predictor (a paired difference within
:data:`HELDOUT_Z` standard errors, :func:`heldout_z`) stay in the choice.
A family that bends to one photo's extraction errors is so excluded (the
urban photos: the nine-parameter polynomial fits the three photos' lines
best, 0.307 px rms against 0.37-0.41, and predicts a held-out photo worst).  When the winner is not determined, and the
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
residual covers (:func:`within_residual`), and, when the chosen family is
not determined itself, from any such family at all: with extraction errors smooth
along each curve, the chi-square's ``N`` makes a family's tiny systematic
edge look decisive (a 256^2 equisolid room: equidistant fits 0.175 px rms,
the true equisolid family 0.186 px, chi2 407 "against" the truth, and the
two lenses differ by 4 px), so the choice between such families is not the
data's and their largest disagreement joins the stated uncertainty.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from core.errors import UsageError
from core.geometry import great_circle_residuals
from solvers.fit import usable_curves
from solvers.grid import board_residuals
from solvers.objective import Packed, pixel_scale, run_correlation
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
        ``structure_open`` (the valley without a family or prior is open),
        optionally ``heldout`` (the summed :func:`heldout_objective` of the
        leave-one-photo-out folds) and ``heldout_z`` (:func:`heldout_z` against
        the row with the lowest ``heldout``): with two or more such rows the
        best is the lowest BIC among the rows within :data:`HELDOUT_Z` of the
        lowest ``heldout`` (``predicts_as_well``), not among all;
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
        ``criterion`` (``"held-out photos"`` or ``"bic"``: what ``best`` is lowest in),
        ``alternatives`` (every family the lines cannot tell from the chosen
        one, chi2 credible or misfit :func:`within_residual`, that is
        determined or beside an undetermined chosen one; the
        caller takes their largest disagreement as the model uncertainty) and
        ``table`` (the rows with ``chi2``, ``bic``, ``determined``,
        ``indistinguishable`` added).  ``chosen`` is None when no candidate
        fitted.
    """
    table = [dict(r) for r in rows]
    ok = [i for i, r in enumerate(table) if not r.get("error") and r.get("rms_px") is not None]
    if not ok:
        return {"chosen": None, "best": None, "assumed": False, "alternative": None, "criterion": None,
                "table": table}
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
    cv = [i for i in ok if table[i].get("heldout") is not None]
    if len(cv) >= 2 and any(math.isfinite(float(table[i]["heldout"])) for i in cv):
        # the families that predict the held-out photos as well as the best one does; of them, the criterion's
        lead = min(cv, key=lambda i: (float(table[i]["heldout"]), i))
        tied = [i for i in cv if i == lead or float(table[i].get("heldout_z", math.inf)) <= HELDOUT_Z]
        for i in cv:
            table[i]["predicts_as_well"] = i in tied
        criterion, best = "held-out photos", min(tied, key=lambda i: (table[i]["bic"], i))
    else:
        criterion, best = "bic", min(ok, key=lambda i: (table[i]["bic"], i))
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
        # a family whose misfit the lines' own residual covers fits them as well, whatever N says: counted
        # when it is determined, or when the chosen one is not (then every such family is as good an estimate)
        alike = credible(rel, table[i]["k"] - c["k"]) or within_residual(table[i]["rms_px"], c["rms_px"])
        if alike and (table[i]["determined"] or not c["determined"]):
            table[i]["indistinguishable"] = True
            alts.append(i)
    for i, r in enumerate(table):
        r["chosen"] = i == chosen
    return {"chosen": chosen, "best": best, "assumed": assumed, "alternative": alt, "alternatives": alts,
            "criterion": criterion, "table": table}


def within_residual(rms, rms_ref) -> bool:
    """Whether a fit's misfit beyond another's, ``sqrt(rms^2 - rms_ref^2)``, is within ``rms_ref``: the
    lines' own (smooth, correlated) extraction error, which a smooth model difference cannot be told from
    however many points there are (as :func:`solvers.observability.family_miss` charges a miss)."""
    rms, rms_ref = float(rms), float(rms_ref)
    return math.sqrt(max(rms * rms - rms_ref * rms_ref, 0.0)) <= rms_ref


#: a held-out photo's points a lens cannot map at all, above this fraction, make its objective infinite
HELDOUT_INVALID_FRAC = 0.01


def leave_one_out(curves, boards, g):
    """The curves and boards of every photo but ``g`` (photos renumbered ``0..``), and those of ``g``.

    Parameters
    ----------
    curves : CurveSet
        Curves of several photos (``groups``).
    boards : list of solvers.grid.Board
    g : int
        The photo held out.

    Returns
    -------
    (train curves, train boards, held-out curves, held-out boards); the held-out ones keep group 0.
    """
    groups = np.asarray(curves.groups)
    keep = np.nonzero(groups != g)[0]
    held = np.nonzero(groups == g)[0]
    renum = {int(o): k for k, o in enumerate(sorted(set(groups[keep].tolist())))}
    train = curves.subset(keep)
    train.groups = np.array([renum[int(o)] for o in train.groups], int)
    test = curves.subset(held)
    test.groups = np.zeros(len(held), int)
    tb = [replace(b, group=renum[int(b.group)]) for b in boards if int(b.group) != g]
    hb = [replace(b, group=0) for b in boards if int(b.group) == g]
    return train, tb, test, hb


def heldout_objective(lens, curves, boards=(), max_points_per_curve=200):
    """The fit's own objective on a photo ``lens`` was not fitted to.

    Each curve the fit would use (:func:`solvers.fit.usable_curves`) gets
    its best great circle under the fixed lens (a
    free pole: the photo's structure is not assumed), its points' residuals
    in px across the curve (:func:`solvers.objective.pixel_scale`), their
    sum of squares divided by the residuals' correlation ``F``
    (:func:`solvers.objective.run_correlation`, as the fit weighs curves
    against corners); each board's corners, the board's pose fitted, add
    their squared residuals (px).

    Returns
    -------
    dict
        ``total``, ``lines``, ``boards`` (the two parts), ``lines_rms_px``,
        ``correlation``, ``n_points``, ``n_corners``, ``invalid_frac``;
        ``total`` is infinite when the lens cannot map more than
        :data:`HELDOUT_INVALID_FRAC` of the points.  The squared residuals
        themselves, for :func:`heldout_z`, under ``"_line_sq"`` (NaN where the
        lens maps no ray) and ``"_corner_sq"``: not for the diagnostics.
    """
    out = {"total": 0.0, "lines": 0.0, "boards": 0.0, "lines_rms_px": None, "correlation": 1.0,
           "n_points": 0, "n_corners": 0, "invalid_frac": 0.0,
           "_line_sq": np.zeros(0), "_corner_sq": np.zeros(0)}
    if curves is not None and len(curves):
        try:
            usable, _ = usable_curves(curves)
        except UsageError:  # too few usable curves in this photo: nothing to predict
            usable = []
        if usable:
            pk = Packed.from_curves(curves.subset(usable), max_points_per_curve)
            rays, ok = lens.rays(pk.u, pk.v)
            rays = np.where(ok[:, None], rays, 0.0)
            res, poles = great_circle_residuals(rays, pk.idx, pk.n_curves)
            res = res / pixel_scale(lens, pk, rays, poles)[pk.idx]
            F = run_correlation(res[ok], pk.idx[ok]) if np.any(ok) else 1.0
            sq = np.where(ok, res ** 2, np.nan)
            bad = float(np.mean(~ok))
            out.update(lines=float(np.nansum(sq) / F), correlation=float(F), n_points=int(np.count_nonzero(ok)),
                       lines_rms_px=float(np.sqrt(np.nanmean(sq))) if np.any(ok) else None,
                       invalid_frac=bad, _line_sq=sq)
            if bad > HELDOUT_INVALID_FRAC:
                out["lines"] = math.inf
    if boards:
        sq = np.concatenate([(r ** 2).ravel() for r, _ in board_residuals(lens, boards)])
        out.update(boards=float(np.sum(sq)), n_corners=int(sum(len(b.corners) for b in boards)), _corner_sq=sq)
    out["total"] = out["lines"] + out["boards"]
    return out


#: a family predicts the held-out photos worse than the best one only when the paired difference of
#: their held-out objectives exceeds this many standard errors
HELDOUT_Z = 2.0


def heldout_z(a, b):
    """How many standard errors photo predictions ``a`` are worse than ``b`` (paired, the same points).

    ``a``, ``b``: lists of :func:`heldout_objective` results, one per fold,
    of two lenses.  Per point the difference of the squared residuals; the
    curves' differences are ``F``-correlated (the larger of the two
    lenses' ``correlation``), the corners' independent:
    ``z = D / sqrt(V)``, ``D = sum d_line / F + sum d_corner``,
    ``V = sum (d_line - mean)^2 / F + sum (d_corner - mean)^2``.
    Infinite when ``a`` cannot map a photo that ``b`` can; 0 for no points.
    """
    D = V = 0.0
    for fa, fb in zip(a, b):
        if not math.isfinite(fa["total"]) or not math.isfinite(fb["total"]):
            if math.isfinite(fa["total"]) != math.isfinite(fb["total"]):
                return math.inf if not math.isfinite(fa["total"]) else -math.inf
            continue
        F = max(float(fa["correlation"]), float(fb["correlation"]), 1.0)
        d = fa["_line_sq"] - fb["_line_sq"]
        d = d[np.isfinite(d)]
        if d.size:
            D += float(np.sum(d)) / F
            V += float(np.sum((d - d.mean()) ** 2)) / F
        c = fa["_corner_sq"] - fb["_corner_sq"]
        if c.size:
            D += float(np.sum(c))
            V += float(np.sum((c - c.mean()) ** 2))
    if V <= 0.0:
        return 0.0 if D == 0.0 else math.copysign(math.inf, D)
    return D / math.sqrt(V)
