"""The mosaic index: blockiness locked to the source-pixel grid of a warp.

When a correction magnifies, each fisheye pixel covers a patch of about
``m x m`` output pixels, ``m = 1 / sqrt|det J|`` with ``J`` the Jacobian of
the map (output pixel -> fisheye pixel).  Nearest-neighbour resampling fills
each patch with one value: the "mosaic" of the paper.  The patches are
neither square nor of one size (``m`` varies over a fisheye-to-perspective
map, and the source grid is sheared and rotated in the output), so a fixed
8x8 grid, as in GBIM (Wu & Yuen 1997, *A generalized block-edge impairment
metric for video coding*, IEEE SPL 4(11)) or the spectral measure of Wang,
Bovik & Evans (2000), does not fit.

Here the blocks are taken from the map itself.  Every output pixel ``p`` has
a source cell ``c(p) = (round(x(p)), round(y(p)))``: the fisheye pixel whose
centre is nearest to where ``p`` samples.  Adjacent output pixels (horizontal
and vertical pairs) are *boundary pairs* when their cells differ and
*interior pairs* otherwise.  With ``D(p, q) = mean over channels |I(p) - I(q)|``
the index is the GBIM idea — differences across block edges against
differences elsewhere — in a bounded form::

    M = mean_{boundary pairs} D  /  mean_{all pairs} D

* ``M = 1`` when the image's changes do not care where the source grid is:
  the ground-truth render of the view (its edges fall anywhere), and any
  smooth interpolant (bilinear, bicubic: no jump at the cell edges).  The
  ground truth's own value, close to 1, is the *floor*.
* ``M = 1 / f_b`` (``f_b`` the fraction of boundary pairs, about ``1/m``) when
  all change sits on cell edges: nearest neighbour, whose interior pairs are
  exactly equal.  So nearest's index grows with the magnification.

Only pairs whose two pixels are valid and have magnification ``>=
min_magnification`` (default 1: blocks at least one output pixel across)
enter; below that no block can be seen and the index is ``nan``.  The
magnification is an input, computed by the caller from the map's Jacobian
(``correction.magnification`` is its one definition), so that scoring
needs nothing from the correction package.

The cell edges are those of nearest-neighbour sampling (half-integer source
coordinates).  A bilinear interpolant has kinks (gradient jumps) at integer
source coordinates instead; this first-difference index does not score
them.
"""
from __future__ import annotations

import numpy as np


def _split_map(source_map):
    """``(map_x, map_y)`` from a pair or an ``(h, w, 2)`` array."""
    if isinstance(source_map, (tuple, list)) and len(source_map) >= 2:
        return np.asarray(source_map[0], np.float64), np.asarray(source_map[1], np.float64)
    a = np.asarray(source_map, np.float64)
    if a.ndim == 3 and a.shape[2] == 2:
        return a[:, :, 0], a[:, :, 1]
    raise ValueError("source_map must be (map_x, map_y) or an (h, w, 2) array: the fisheye positions the "
                     "correction sampled, which place the blocks")


def mosaic_details(img, source_map, magnification, valid=None, *, min_magnification=1.0, min_pairs=50) -> dict:
    """The mosaic index with its ingredients (see the module docstring).

    Parameters
    ----------
    img : array ``(h, w)`` or ``(h, w, c)``, floats in [0, 1].
    source_map : ``(map_x, map_y)`` or an ``(h, w, 2)`` array
        Fisheye pixel coordinates sampled by each output pixel (they place
        the blocks).
    magnification : ``(h, w)`` array
        Local magnification of the map, output px per source px (the
        caller's: ``correction.magnification(lens, view)`` defines it; NaN
        pixels are left out).
    valid : optional ``(h, w)`` bool mask.
    min_magnification : pairs with a pixel below this magnification are left out.
    min_pairs : fewer eligible pairs (or no boundary / no interior pair) gives ``nan``.

    Returns
    -------
    dict with ``index`` (M), ``n_pairs``, ``boundary_fraction`` (f_b),
    ``ceiling`` (``1 / f_b``, the value of pure nearest neighbour) and
    ``median_magnification`` over the eligible pixels.
    """
    mx, my = _split_map(source_map)
    a = np.asarray(img, np.float64)
    if a.ndim == 2:
        a = a[:, :, None]
    if a.shape[:2] != mx.shape or mx.shape != my.shape:
        raise ValueError(f"image {a.shape[:2]} and map {mx.shape}/{my.shape} differ in size")
    mag = np.asarray(magnification, np.float64)
    if mag.shape != mx.shape:
        raise ValueError(f"magnification {mag.shape} and image {mx.shape} differ in size")

    ok = np.all(np.isfinite(a), axis=2) & np.isfinite(mx) & np.isfinite(my) & np.isfinite(mag)
    if valid is not None:
        v = np.asarray(valid, bool)
        if v.shape != mx.shape:
            raise ValueError(f"valid {v.shape} and map {mx.shape} differ in size")
        ok &= v
    ok &= mag >= min_magnification
    cx = np.floor(np.where(ok, mx, 0.0) + 0.5)
    cy = np.floor(np.where(ok, my, 0.0) + 0.5)

    diffs, bnd = [], []
    for sl0, sl1 in (((slice(None), slice(None, -1)), (slice(None), slice(1, None))),
                     ((slice(None, -1), slice(None)), (slice(1, None), slice(None)))):
        pair_ok = ok[sl0] & ok[sl1]
        d = np.mean(np.abs(a[sl0] - a[sl1]), axis=2)[pair_ok]
        b = ((cx[sl0] != cx[sl1]) | (cy[sl0] != cy[sl1]))[pair_ok]
        diffs.append(d)
        bnd.append(b)
    d = np.concatenate(diffs)
    b = np.concatenate(bnd)
    n = int(d.size)
    nb = int(b.sum())
    out = {"index": float("nan"), "n_pairs": n, "boundary_fraction": (nb / n) if n else float("nan"),
           "ceiling": (n / nb) if nb else float("nan"),
           "median_magnification": float(np.median(mag[ok])) if ok.any() else float("nan")}
    total = float(d.sum())
    if n < min_pairs or nb == 0 or nb == n or total <= 0.0:
        return out
    out["index"] = float((d[b].sum() / nb) / (total / n))
    return out


def mosaic_index(img, source_map, magnification, valid=None, *, min_magnification=1.0, min_pairs=50) -> float:
    """Mosaic index ``M = mean_boundary |dI| / mean_all |dI|`` (module docstring).

    1 = no preference for the source-pixel edges (the ground truth's floor is
    close to 1); nearest neighbour gives about the magnification.  ``nan``
    where nothing is magnified.  Arguments as :func:`mosaic_details`.
    """
    return mosaic_details(img, source_map, magnification, valid, min_magnification=min_magnification,
                          min_pairs=min_pairs)["index"]


__all__ = ["mosaic_index", "mosaic_details"]
