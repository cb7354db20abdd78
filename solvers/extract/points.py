"""Stage 1 of the extraction: sub-pixel feature points, at most one per pixel.

:func:`ridge_points_multiscale` (Steger's Hessian ridge at a few scales, per
pixel the scale-normalised strongest: the point where the first derivative
across the line vanishes, accepted when it lies in its own pixel, the Hessian
is anisotropic (drops crossings) and both sides of it are alike (drops the
shoulders of step edges)) for thin dark or bright lines; :func:`edge_points`
(gradient maxima along the gradient, parabola refined) for step edges.
"""
from __future__ import annotations

import cv2
import numpy as np


def _blur(grey, sigma):
    return cv2.GaussianBlur(grey, (0, 0), sigma) if sigma > 0 else grey


def _derivs(g):
    k1 = np.array([[-0.5, 0.0, 0.5]], np.float32)
    k2 = np.array([[1.0, -2.0, 1.0]], np.float32)
    gx = cv2.filter2D(g, cv2.CV_32F, k1, borderType=cv2.BORDER_REPLICATE)
    gy = cv2.filter2D(g, cv2.CV_32F, k1.T, borderType=cv2.BORDER_REPLICATE)
    gxx = cv2.filter2D(g, cv2.CV_32F, k2, borderType=cv2.BORDER_REPLICATE)
    gyy = cv2.filter2D(g, cv2.CV_32F, k2.T, borderType=cv2.BORDER_REPLICATE)
    gxy = cv2.filter2D(gx, cv2.CV_32F, k1.T, borderType=cv2.BORDER_REPLICATE)
    return gx, gy, gxx, gyy, gxy


class Points:
    """Sub-pixel feature points, at most one per pixel.

    Attributes
    ----------
    xy : (N, 2) float64 sub-pixel positions
    pix : (N, 2) int pixel (x, y) each point belongs to
    tangent : (N, 2) float64 unit tangent
    strength : (N,) float64
    polarity : (N,) int  (+1 dark line / -1 bright line for ridges; 0 for edges,
        whose normal already carries the sign)
    normal : (N, 2) float64 (edges: towards brighter)
    """

    def __init__(self, xy, pix, tangent, strength, polarity, normal):
        self.xy, self.pix, self.tangent = xy, pix, tangent
        self.strength, self.polarity, self.normal = strength, polarity, normal

    def __len__(self):
        return len(self.xy)

    def take(self, m):
        return Points(self.xy[m], self.pix[m], self.tangent[m], self.strength[m], self.polarity[m], self.normal[m])


def ridge_points(grey, mask=None, sigma=1.5, rel=0.12, abs_min=2e-3, anis=0.5, sym=0.5) -> Points:
    """Steger ridge points of thin dark and bright lines.

    Parameters
    ----------
    grey : (h, w) float32 in [0, 1]
    mask : (h, w) bool or None
        Where points may lie (inside the image circle).
    sigma : float
        Gaussian scale (px); about line width / sqrt(3) or more.
    rel : float
        Strength threshold relative to the 99.5th percentile of |lambda|.
    abs_min : float
        Absolute floor of the strength threshold.
    anis : float
        Accept only where |lambda_2| < anis * |lambda_1| (rejects crossings).
    sym : float
        Accept only where the two sides (2 sigma + 1 px away) differ by less
        than ``sym`` times the centre's contrast (rejects step edges).
    """
    g = _blur(grey, sigma)
    gx, gy, gxx, gyy, gxy = _derivs(g)
    half_tr = cv2.addWeighted(gxx, 0.5, gyy, 0.5, 0.0)
    disc = cv2.magnitude(cv2.addWeighted(gxx, 0.5, gyy, -0.5, 0.0), gxy)
    # |lambda_1| = |half_tr| + disc (the eigenvalue of the trace's sign), |lambda_2| = | |half_tr| - disc |
    aht = np.abs(half_tr)
    s = aht + disc
    valid = np.ones_like(s, bool) if mask is None else mask
    sv = s[::2, ::2][valid[::2, ::2]]
    if sv.size == 0:
        return _empty_points()
    thr = max(abs_min, rel * float(np.percentile(sv, 99.5)))
    cand = (s > thr)
    cand &= valid
    cand &= np.abs(aht - disc) < anis * s
    yy, xx = np.nonzero(cand)
    a, b, c = gxx[yy, xx].astype(np.float64), gxy[yy, xx].astype(np.float64), gyy[yy, xx].astype(np.float64)
    sc = s[yy, xx].astype(np.float64)
    lam = np.where(half_tr[yy, xx] >= 0, sc, -sc)
    # eigenvector of lam: (b, lam - a) or (lam - c, b), whichever is longer
    v1 = np.stack([b, lam - a], 1)
    v2 = np.stack([lam - c, b], 1)
    n = np.where((np.hypot(*v1.T) >= np.hypot(*v2.T))[:, None], v1, v2)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)
    gn = gx[yy, xx] * n[:, 0] + gy[yy, xx] * n[:, 1]
    t = -gn / lam
    off = t[:, None] * n
    keep = (np.abs(off[:, 0]) <= 0.5) & (np.abs(off[:, 1]) <= 0.5)
    xy = np.stack([xx, yy], 1)[keep] + off[keep]
    nn = n[keep]
    # a line, not the shoulder of a step edge: both sides alike, the centre unlike them
    side = 2.0 * sigma + 1.0
    ic = _sample(g, xy)
    ip, im = _sample(g, xy + side * nn), _sample(g, xy - side * nn)
    line_like = np.abs(ip - im) < sym * np.abs(ic - 0.5 * (ip + im))
    xy, nn, kk = xy[line_like], nn[line_like], np.flatnonzero(keep)[line_like]
    tan = np.stack([-nn[:, 1], nn[:, 0]], 1)
    pol = np.sign(lam[kk]).astype(int)
    return Points(xy, np.stack([xx, yy], 1)[kk], tan, s[yy, xx][kk].astype(np.float64), pol, nn)


def _sample(img, xy):
    """Bilinear samples of an image at (N, 2) points (clamped to the border)."""
    h, w = img.shape
    x = np.clip(xy[:, 0], 0, w - 1.000001)
    y = np.clip(xy[:, 1], 0, h - 1.000001)
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = x - x0, y - y0
    a, b = img[y0, x0], img[y0, x0 + 1]
    c, d = img[y0 + 1, x0], img[y0 + 1, x0 + 1]
    return (a * (1 - fx) + b * fx) * (1 - fy) + (c * (1 - fx) + d * fx) * fy


def ridge_points_multiscale(grey, mask=None, sigmas=(1.5, 3.0), gamma=0.75, **kw) -> Points:
    """Ridge points over several scales; per pixel the scale of largest sigma^(2 gamma) |lambda|.

    Thin and wide lines both need a scale of about their width (Steger: sigma
    >= width / (2 sqrt 3)); the scale-normalised strength (Lindeberg's gamma)
    picks it per pixel.
    """
    best = None
    for sg in sigmas:
        P = ridge_points(grey, mask, sg, **kw)
        P.strength = P.strength * sg ** (2 * gamma)
        P.scale = np.full(len(P), sg)
        if best is None:
            best = P
            continue
        allp = Points(np.r_[best.xy, P.xy], np.r_[best.pix, P.pix], np.r_[best.tangent, P.tangent],
                      np.r_[best.strength, P.strength], np.r_[best.polarity, P.polarity], np.r_[best.normal, P.normal])
        allp.scale = np.r_[best.scale, P.scale]
        # one point per pixel: the strongest
        key = allp.pix[:, 1].astype(np.int64) * grey.shape[1] + allp.pix[:, 0]
        order = np.lexsort((-allp.strength, key))
        first = np.ones(len(order), bool)
        first[1:] = key[order][1:] != key[order][:-1]
        sel = order[first]
        sc = allp.scale[sel]
        best = allp.take(sel)
        best.scale = sc
    return best


def edge_points(grey, mask=None, sigma=1.0, rel=0.15, abs_min=4e-3) -> Points:
    """Step-edge points: gradient maxima along the gradient, refined by a parabola."""
    g = _blur(grey, sigma)
    gx, gy, *_ = _derivs(g)
    mag = np.hypot(gx, gy)
    valid = np.ones_like(mag, bool) if mask is None else mask
    if not valid.any():
        return _empty_points()
    thr = max(abs_min, rel * float(np.percentile(mag[valid], 99.5)))
    cand = valid & (mag > thr)
    cand[0, :] = cand[-1, :] = False
    cand[:, 0] = cand[:, -1] = False
    yy, xx = np.nonzero(cand)
    ang = np.arctan2(gy[yy, xx], gx[yy, xx])
    dx = np.rint(np.cos(ang)).astype(int)
    dy = np.rint(np.sin(ang)).astype(int)
    m0 = mag[yy, xx]
    mp = mag[yy + dy, xx + dx]
    mn = mag[yy - dy, xx - dx]
    keep = (m0 >= mp) & (m0 > mn)
    yy, xx, dx, dy, m0, mp, mn = (a[keep] for a in (yy, xx, dx, dy, m0, mp, mn))
    den = (mp - 2 * m0 + mn).astype(np.float64)
    off = np.where(den < 0, 0.5 * (mn - mp) / np.where(den < 0, den, -1.0), 0.0)
    off = np.clip(off, -0.5, 0.5) * np.hypot(dx, dy)
    nx, ny = np.cos(ang[keep]), np.sin(ang[keep])
    # the parabola is sampled along the quantised step; its offset projected on the normal
    step_dot_n = (dx * nx + dy * ny) / np.hypot(dx, dy)
    along = off * step_dot_n
    xy = np.stack([xx + along * nx, yy + along * ny], 1)
    nrm = np.stack([nx, ny], 1)
    tan = np.stack([-ny, nx], 1)
    return Points(xy, np.stack([xx, yy], 1), tan, m0.astype(np.float64), np.zeros(len(xx), int), nrm)


def _empty_points():
    z2 = np.zeros((0, 2))
    return Points(z2, z2.astype(int), z2, np.zeros(0), np.zeros(0, int), z2)
