"""The image circle of a fisheye image: the paper's tangent method and a robust fit.

* :func:`circle_tangent` is the paper's procedure (method.md, "Centre and
  radius of the image circle"): threshold the fisheye region, take its
  leftmost/rightmost columns and top/bottom rows (the four tangents), and read
  the centre and radius off them.  Integer tangents, so at best +-0.5 px, and
  biased wherever the rim of the disc is dark (the ``darkroom`` scene).
* :func:`circle_robust` finds sub-pixel rim edge points (gradient maxima
  along the gradient, gradient pointing into the disc), hypothesises circles
  from pairs of points and their normals (RANSAC, seeded), keeps the one with
  the most aligned inliers whose outside is dark, and refines it by geometric
  least squares.  Only the visible part of the rim is needed.
* :func:`image_circle` is the circle of real photographs too, as a
  measurement (:class:`ImageCircle`): grey or textured housings, soft
  vignetted rims, circles clipped by the frame, and full-frame images with no
  rim at all (detected and said, never guessed).

Both take a grey or colour image (uint8, uint16 or float) and return
``(cx, cy, R)`` in OpenCV pixel coordinates; they raise
:class:`core.errors.UsageError` when no image circle is found.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from scipy.optimize import least_squares
from scipy.special import ndtri

from core.errors import UsageError


def to_grey(image) -> np.ndarray:
    """The image as float32 grey in [0, 1] (BGR colour is averaged)."""
    im = np.asarray(image)
    if im.ndim == 3:
        im = im[..., :3].mean(axis=2) if im.shape[2] >= 3 else im[..., 0]
    if im.ndim != 2 or im.size == 0:
        raise UsageError(f"expected a 2-D grey or colour image, got shape {np.shape(image)}")
    if np.issubdtype(im.dtype, np.integer):
        return im.astype(np.float32) / float(np.iinfo(im.dtype).max)
    im = im.astype(np.float32)
    mx = float(np.nanmax(im)) if im.size else 1.0
    return im / mx if mx > 1.0 else im


# -- (a) the paper's tangents ------------------------------------------------------------------

def fisheye_mask(grey: np.ndarray, rel=0.15) -> np.ndarray:
    """Threshold the fisheye region: pixels brighter than ``dark + rel*(bright - dark)``.

    ``dark``/``bright`` are the 1st and 90th percentiles; small specks are
    removed by a 3x3 opening and only the largest connected region is kept.
    """
    dark, bright = np.percentile(grey, [1, 90])
    if bright - dark < 1e-3:
        raise UsageError("no image circle: the image has no contrast")
    m = (grey > dark + rel * (bright - dark)).astype(np.uint8)
    m = cv2.morphologyEx(m, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    n, lab, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
    if n < 2:
        raise UsageError("no image circle: nothing above the fisheye-region threshold")
    k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    return lab == k


def circle_tangent(image, rel=0.15):
    """The paper's image circle: centre and radius from the region's four tangents.

    Parameters
    ----------
    image : array
        Grey or colour fisheye image.
    rel : float
        Threshold of the fisheye region, as a fraction between the dark and
        bright levels (see :func:`fisheye_mask`).

    Returns
    -------
    (cx, cy, R) : floats
        Centre midway between the tangent columns/rows; R the mean of the half
        width and half height of the tangent box (pixel edges, so a disc whose
        columns span i..j has radius (j - i + 1) / 2).

    Raises
    ------
    UsageError
        If the region touches the image border (the circle is not inside the
        frame, so its tangents are not visible) or nothing is found.
    """
    g = to_grey(image)
    m = fisheye_mask(g, rel)
    cols = np.flatnonzero(m.any(axis=0))
    rows = np.flatnonzero(m.any(axis=1))
    h, w = m.shape
    i, j, t, b = cols[0], cols[-1], rows[0], rows[-1]
    if i == 0 or t == 0 or j == w - 1 or b == h - 1:
        raise UsageError("no image circle: the fisheye region touches the frame, its tangents are not visible")
    cx, cy = 0.5 * (i + j), 0.5 * (t + b)
    R = 0.25 * ((j - i + 1) + (b - t + 1))
    return float(cx), float(cy), float(R)


# -- (b) robust sub-pixel fit ------------------------------------------------------------------

def rim_points(grey: np.ndarray, sigma=1.0, min_grad=None):
    """Sub-pixel edge points with their unit gradient (pointing to brighter).

    Edge points are the non-maximum-suppressed gradient-magnitude pixels above
    ``min_grad`` (default: a fraction of the strongest edges), refined by a
    parabola through the magnitude along the quantised gradient direction.

    Returns
    -------
    pts : (N, 2) float64, normals : (N, 2) float64, mag : (N,) float64
    """
    g = cv2.GaussianBlur(grey, (0, 0), sigma) if sigma > 0 else grey
    gx = cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3) / 8.0
    gy = cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3) / 8.0
    mag = np.hypot(gx, gy)
    if min_grad is None:
        min_grad = 0.25 * float(np.percentile(mag, 99.5))
    h, w = mag.shape
    inner = mag > min_grad
    inner[[0, -1], :] = False
    inner[:, [0, -1]] = False
    y0, x0 = np.nonzero(inner)
    # quantised step along the gradient (cos and sin of its angle, rounded)
    m_sel = mag[y0, x0]
    dx = np.rint(gx[y0, x0] / m_sel).astype(np.int32)
    dy = np.rint(gy[y0, x0] / m_sel).astype(np.int32)
    m0 = mag[y0, x0]
    mp = mag[y0 + dy, x0 + dx]
    mn = mag[y0 - dy, x0 - dx]
    keep = (m0 >= mp) & (m0 > mn)
    y0, x0, dx, dy, m0, mp, mn = (a[keep] for a in (y0, x0, dx, dy, m0, mp, mn))
    den = mp - 2 * m0 + mn
    off = np.where(den < 0, 0.5 * (mn - mp) / np.where(den < 0, den, -1), 0.0)
    off = np.clip(off, -0.5, 0.5)
    step = np.hypot(dx, dy).astype(np.float64)
    gxs, gys = gx[y0, x0].astype(np.float64), gy[y0, x0].astype(np.float64)
    nrm = np.hypot(gxs, gys)
    nx, ny = gxs / nrm, gys / nrm
    # the parabola's offset is along the quantised step; project it on the true normal
    along = off * step
    ux, uy = dx / step, dy / step
    px = x0 + along * ux
    py = y0 + along * uy
    # move the point along the normal only (keep it on the gradient line through the pixel)
    proj = (px - x0) * nx + (py - y0) * ny
    px, py = x0 + proj * nx, y0 + proj * ny
    return np.stack([px, py], 1), np.stack([nx, ny], 1), m0.astype(np.float64)


def _circle_from_normals(p1, n1, p2, n2):
    """Centre where the two normal lines meet (least squares), radius = mean distance."""
    # p1 + s n1 = p2 + t n2
    A = np.stack([n1, -n2], axis=-1)  # (..., 2, 2)
    det = A[..., 0, 0] * A[..., 1, 1] - A[..., 0, 1] * A[..., 1, 0]
    rhs = p2 - p1
    s = (rhs[..., 0] * A[..., 1, 1] - rhs[..., 1] * A[..., 0, 1]) / np.where(np.abs(det) > 1e-9, det, np.nan)
    c = p1 + s[..., None] * n1
    r = 0.5 * (np.linalg.norm(p1 - c, axis=-1) + np.linalg.norm(p2 - c, axis=-1))
    return c, r, s


def _inliers(pts, nrm, c, r, tol, cos_tol):
    d = pts - c
    dist = np.linalg.norm(d, axis=1)
    radial = -(d / np.maximum(dist, 1e-9)[:, None])     # unit vector towards the centre
    align = np.sum(radial * nrm, axis=1)
    return (np.abs(dist - r) < tol) & (align > cos_tol)


def _scores(pts, nrm, cs, rs, tol, cos_tol, chunk=128):
    """Aligned-inlier count of each candidate circle (vectorised in chunks of candidates)."""
    out = np.empty(len(cs), int)
    for a in range(0, len(cs), chunk):
        c, r = cs[a:a + chunk], rs[a:a + chunk]
        dx = pts[None, :, 0] - c[:, None, 0]
        dy = pts[None, :, 1] - c[:, None, 1]
        dist = np.sqrt(dx * dx + dy * dy)
        align = -(dx * nrm[None, :, 0] + dy * nrm[None, :, 1]) / np.maximum(dist, 1e-9)
        out[a:a + chunk] = np.count_nonzero((np.abs(dist - r[:, None]) < tol) & (align > cos_tol), axis=1)
    return out


def _outside_dark(grey, c, r, dark_level, gap=3.0):
    """Fraction of the in-frame ring just outside the circle that is dark, and the ring's size."""
    h, w = grey.shape
    ang = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    out = []
    for dr in (gap, 2 * gap):
        x = c[0] + (r + dr) * np.cos(ang)
        y = c[1] + (r + dr) * np.sin(ang)
        ok = (x >= 0) & (y >= 0) & (x <= w - 1) & (y <= h - 1)
        v = grey[np.rint(y[ok]).astype(int), np.rint(x[ok]).astype(int)]
        out.append(v)
    v = np.concatenate(out)
    if v.size == 0:
        return 1.0, 0.0
    return float(np.mean(v <= dark_level)), v.size / (2 * 720)


def circle_robust(image, seed=0, *, iters=2000, tol=1.0, return_ellipse=False, min_radius_frac=0.25,
                  sigmas=(1.0, 3.0)):
    """Sub-pixel image circle from rim edge points, by RANSAC and geometric refinement.

    Parameters
    ----------
    image : array
        Grey or colour fisheye image.
    seed : int
        Seed of the RANSAC sampling.
    iters : int
        Number of two-point hypotheses.
    tol : float
        Inlier distance to the circle (px).
    return_ellipse : bool
        Also return ``cv2.fitEllipse`` of the inliers ((cx, cy), (2a, 2b), angle).
    min_radius_frac : float
        Smallest accepted radius as a fraction of min(w, h).
    sigmas : sequence of float
        Smoothing scales tried in turn (px): a sharp rendered rim is found at
        the first; the soft, vignetted rim of a real lens needs the larger.

    Returns
    -------
    (cx, cy, R) or ((cx, cy, R), ellipse)

    Raises
    ------
    UsageError
        When no circle with a dark outside and enough rim support is found.
    """
    g = to_grey(image)
    err = None
    noise = noise_sigma(g)
    # strict (the outside is the darkest level, within the noise: renders) and loose
    # (vignetted, compressed real photographs) at each scale; the circle with most rim inliers wins
    best = None
    for sg, strict in [(sg, st) for sg in sigmas for st in (True, False)]:
        try:
            res = _circle_robust_at(g, seed, iters, tol * max(1.0, sg / 2), min_radius_frac, sg, strict, noise)
        except UsageError as e:
            err = e
            continue
        # rank: rim inliers, favouring circles whose outside is truly black (a bright arc
        # in front of a dim wall passes the loose test but not this one)
        score = res[2].sum() * (0.2 + res[5])
        if best is None or score > best[0]:
            best = (score, res)
        if res[4] >= 0.7:       # most of the visible rim supports it: no need to look further
            break
    if best is None:
        raise err
    cc, rr, inl, pts, _, _ = best[1]
    out = (float(cc[0]), float(cc[1]), float(rr))
    if return_ellipse:
        return out, cv2.fitEllipse(pts[inl].astype(np.float32))
    return out


def noise_sigma(g):
    """Robust noise level: MAD of horizontal pixel differences / sqrt 2 (0 for a clean render)."""
    d = np.diff(g, axis=1).ravel()
    return float(1.4826 * np.median(np.abs(d - np.median(d))) / math.sqrt(2))


def _circle_robust_at(g, seed, iters, tol, min_radius_frac, sigma, strict=False, noise=0.0):
    """One scale of :func:`circle_robust`: returns (centre, radius, inlier mask, points).

    ``strict``: the outside of the circle is the image's darkest level within
    3 noise sigmas (a render, a clean sensor); otherwise within
    ``max(0.06, 10 %)`` of the range (a real photograph's vignetted rim).
    """
    h, w = g.shape
    gb = cv2.GaussianBlur(g, (0, 0), sigma)
    p1, p90 = np.percentile(gb, [1, 90])
    nb = noise * 0.28 / sigma        # noise left after the blur (1 / (2 sqrt(pi) sigma))
    strict_level = float(p1 + max(3.0 * nb, 0.004))
    if strict:
        dark_level = strict_level
    else:
        dark_level = float(p1 + max(0.06, 0.1 * (p90 - p1)))
    pts, nrm, mag = rim_points(gb, sigma=0, min_grad=1e-6)
    if strict:
        gx = cv2.Sobel(gb, cv2.CV_32F, 1, 0, ksize=3) / 8.0
        gy = cv2.Sobel(gb, cv2.CV_32F, 0, 1, ksize=3) / 8.0
        min_grad = max(5e-4, 4.0 * float(np.median(np.hypot(gx, gy)[::2, ::2])))
    else:
        min_grad = 0.02 / sigma
    sel = mag > min_grad
    pts, nrm, mag = pts[sel], nrm[sel], mag[sel]
    if len(pts) < 20:
        raise UsageError("no image circle: too few edge points")
    g = gb
    rng = np.random.default_rng(seed)
    rmin, rmax = min_radius_frac * min(w, h), 1.5 * math.hypot(w, h) / 2
    gap = 3.0 * sigma
    # rim candidates: the side the gradient points away from is dark (outside the disc)
    # and the other side is not
    q = np.rint(pts - gap * nrm).astype(int)
    qi = np.rint(pts + gap * nrm).astype(int)
    inside = ((q[:, 0] >= 0) & (q[:, 1] >= 0) & (q[:, 0] < w) & (q[:, 1] < h)
              & (qi[:, 0] >= 0) & (qi[:, 1] >= 0) & (qi[:, 0] < w) & (qi[:, 1] < h))
    dark_side = np.zeros(len(pts), bool)
    dark_side[inside] = ((g[q[inside, 1], q[inside, 0]] <= dark_level)
                         & (g[qi[inside, 1], qi[inside, 0]] > dark_level))
    pts, nrm, mag = pts[dark_side], nrm[dark_side], mag[dark_side]
    if len(pts) < 20:
        raise UsageError("no image circle: too few edges with a dark outer side")
    # hypotheses from pairs of points with their normals
    i = rng.integers(0, len(pts), iters)
    j = rng.integers(0, len(pts), iters)
    c, r, s = _circle_from_normals(pts[i], nrm[i], pts[j], nrm[j])
    d_ij = np.linalg.norm(pts[i] - pts[j], axis=1)
    r_i = np.linalg.norm(pts[i] - c, axis=1)
    r_j = np.linalg.norm(pts[j] - c, axis=1)
    ok = (np.isfinite(r) & (s > 0) & (r > rmin) & (r < rmax) & (np.abs(r_i - r_j) < 2 * tol)
          & (d_ij > 0.2 * rmin))
    cand = np.flatnonzero(ok)
    if cand.size == 0:
        raise UsageError("no image circle: no rim-like edges found")
    # score: aligned inliers (chunked to bound memory)
    scores = _scores(pts, nrm, c[cand], r[cand], tol, 0.95)
    best = None
    for k in cand[np.argsort(-scores)][:8]:
        cc, rr = c[k], r[k]
        inl = _inliers(pts, nrm, cc, rr, 2 * tol, 0.9)
        if inl.sum() < 20:
            continue
        cc, rr = _kasa(pts[inl])
        inl = _inliers(pts, nrm, cc, rr, tol, 0.9)
        if inl.sum() < 20:
            continue
        cc, rr = _kasa(pts[inl])
        frac_dark, frac_in = _outside_dark(g, cc, rr, dark_level, gap)
        inner_dark, _ = _outside_dark(g, cc, rr, dark_level, -gap)
        if 1.0 - inner_dark < 0.3:      # the inside of the rim must be mostly brighter
            continue
        # rim support: inliers per px of the circumference that lies inside the frame
        support = inl.sum() / (2 * np.pi * rr * max(frac_in, 1e-3))
        if frac_in < 0.2 or frac_dark < 0.8:
            continue
        if support < 0.15:
            continue
        if best is None or inl.sum() > best[2].sum():
            best = (cc, rr, inl, support)
    if best is None:
        raise UsageError("no image circle found (no edge circle with a dark outside)")
    cc, rr, inl, support = best
    cc, rr = _refine(pts[inl], cc, rr)
    inl = _inliers(pts, nrm, cc, rr, tol, 0.9)
    cc, rr = _refine(pts[inl], cc, rr)
    # how black the outside is: 1 when the ring outside is at the image's darkest level
    black, _ = _outside_dark(g, cc, rr, strict_level, gap)
    return cc, rr, inl, pts, support, black


def _kasa(p):
    """Algebraic (Kasa) circle fit: centre and radius."""
    A = np.column_stack([p[:, 0], p[:, 1], np.ones(len(p))])
    b = p[:, 0] ** 2 + p[:, 1] ** 2
    sol = np.linalg.lstsq(A, b, rcond=None)[0]
    c = 0.5 * sol[:2]
    return c, float(np.sqrt(max(sol[2] + c @ c, 0.0)))


def _refine(p, c, r):
    """Geometric least-squares circle (Huber loss) from start (c, r)."""
    def res(x):
        return np.hypot(p[:, 0] - x[0], p[:, 1] - x[1]) - x[2]
    sol = least_squares(res, [c[0], c[1], r], loss="huber", f_scale=0.5, method="trf")
    return sol.x[:2], float(sol.x[2])


# -- (c) the image circle of real photographs ----------------------------------------------------

#: a circle is trusted as a field stop only when at least this share of the rim directions in frame
#: show an edge on it ...
MIN_AGREEMENT = 0.5
#: ... at most this share show image content beyond it (a field stop has nothing outside) ...
MAX_OUTSIDE = 0.05
#: ... and at least this share of its circumference lies in the frame
MIN_ARC_IN_FRAME = 0.25


@dataclass
class ImageCircle:
    """The image circle as a measurement, with the evidence for it.

    Attributes
    ----------
    cx, cy, R : float
        Centre and radius (px, OpenCV convention); for a soft, vignetted rim
        the radius is where the rim ramp leaves the outside level.
    status : str
        ``'full'`` (the whole rim is in the frame), ``'clipped'`` (part of it
        lies outside the frame), ``'full-frame'`` (no rim in the image: the
        circle is the best hypothesis only, never a field stop).
    confident : bool
        Whether the evidence supports the circle (see :data:`MIN_AGREEMENT`,
        :data:`MAX_OUTSIDE`, :data:`MIN_ARC_IN_FRAME`).
    agreement : float
        Share of the rim directions in frame with an edge on the circle.
    outside : float
        Share of the rim directions in frame with image content beyond it.
    arc_in_frame : float
        Share of the circumference inside the frame.
    residual_px : float
        RMS radial distance of the supporting rim points to the circle.
    sigma_centre_px, sigma_radius_px : float
        Standard errors: the least-squares fit of the rim points, and half
        the difference between the circles through the rim ramps' feet and
        through their steepest points (a soft rim's location is a convention).
    rim_width_px : float
        Median width of the rim ramp (0 to 1 px for a sharp rendered rim).
    method : str
        ``'edge'`` (sub-pixel gradient edges, :func:`circle_robust`) or
        ``'profile'`` (the outermost radial edge of every direction).
    reason : str
        Why it is not confident ('' when it is).
    """

    cx: float
    cy: float
    R: float
    status: str
    confident: bool
    agreement: float
    outside: float
    arc_in_frame: float
    residual_px: float
    sigma_centre_px: float
    sigma_radius_px: float
    rim_width_px: float
    method: str
    reason: str = ""

    @property
    def circle(self):
        """``(cx, cy, R)``."""
        return (self.cx, self.cy, self.R)

    def to_dict(self) -> dict:
        return {k: (float(v) if isinstance(v, (float, np.floating)) else v) for k, v in self.__dict__.items()}


def radial_profiles(grey, centre, *, n_dir=720, sigma=2.0, step=0.5):
    """Smoothed grey values along ``n_dir`` rays from ``centre`` to the frame.

    Returns
    -------
    phi : (n_dir,) ray angles; r : (n_r,) radii (px); values : (n_dir, n_r);
    slope : (n_dir, n_r) d value / d r (0 outside the frame); inside : (n_dir, n_r) bool.
    """
    h, w = grey.shape
    gs = cv2.GaussianBlur(grey, (0, 0), sigma) if sigma > 0 else grey
    cx, cy = centre
    phi = np.linspace(0.0, 2 * np.pi, int(n_dir), endpoint=False)
    rmax = math.hypot(max(cx, w - 1 - cx, 1.0), max(cy, h - 1 - cy, 1.0))
    r = np.arange(0.0, rmax + step, step)
    X = (cx + np.cos(phi)[:, None] * r).astype(np.float32)
    Y = (cy + np.sin(phi)[:, None] * r).astype(np.float32)
    inside = (X >= 0) & (Y >= 0) & (X <= w - 1) & (Y <= h - 1)
    values = cv2.remap(gs, X, Y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    slope = np.gradient(values, step, axis=1)
    slope[~inside] = 0.0
    return phi, r, values, slope, inside


def _last_true(mask, upto=None):
    """Index of the last True of each row (restricted to columns ``< upto`` per row), -1 if none."""
    col = np.arange(mask.shape[1])[None, :]
    if upto is not None:
        mask = mask & (col < np.asarray(upto)[:, None])
    return np.where(mask, col, -1).max(axis=1)


#: where a rim ramp "is": this fraction of the way from the outside level to the inside extreme
FOOT = 0.12


def outermost_edges(grey, centre, *, sigma=2.0, step=0.5, k_noise=6.0, min_step=0.04, foot=None, window_px=20.0):
    """The outermost radial edge of either sign along every ray from ``centre``.

    An edge is a run of samples whose slope exceeds ``k_noise`` times the
    slope noise (from :func:`noise_sigma`) with one sign and whose step across
    +-4 px exceeds ``min_step`` of the image's 1-99 % range.  Its position is
    where the ramp leaves the outside level (``foot`` of the way from the
    outside level to the extreme value within ``window_px`` inside): a
    vignetted rim's gradient maximum moves with the brightness inside it, its
    foot does not.

    Returns
    -------
    dict with ``phi``, ``r``, ``radius`` (n_dir,) (the foot; NaN where no
    edge), ``peak_radius`` (the ramp's steepest sample), ``width`` (n_dir,)
    ramp width (px), ``peaks`` (n_dir, n_r) bool (every significant slope
    maximum along each ray), ``inside``, ``values``, ``min_contrast``, ``centre``.
    """
    foot = FOOT if foot is None else foot
    phi, r, v, d, inside = radial_profiles(grey, centre, sigma=sigma, step=step)
    n_r = len(r)
    lo, hi = np.percentile(v[inside], [1, 99]) if inside.any() else (0.0, 1.0)
    # slope noise of Gaussian-smoothed white noise; a clean render still has 1e-3 of its range
    noise = max(noise_sigma(grey) / (2 * math.sqrt(math.pi) * max(sigma, 0.5) ** 1.5), 1e-3 * (hi - lo))
    k4 = max(1, int(round(4.0 / step)))
    vp = np.pad(v, ((0, 0), (k4, k4)), mode="edge")
    contrast = np.abs(vp[:, 2 * k4:] - vp[:, :-2 * k4])
    a = np.abs(d)
    strong = (a > k_noise * noise) & inside
    edge = strong & (contrast > min_step * max(hi - lo, 1e-6))
    peaks = edge.copy()
    peaks[:, 1:-1] &= (a[:, 1:-1] >= a[:, :-2]) & (a[:, 1:-1] >= a[:, 2:])
    peaks[:, [0, -1]] = False
    # content: an edge with twice the step of the weakest edge counted (a lit barrel's smooth fall-off
    # next to the rim makes slope maxima with just above one)
    content = peaks & (contrast > 2.0 * min_step * max(hi - lo, 1e-6))
    rows = np.arange(len(phi))
    i = _last_true(edge)
    has = i >= 0
    ii = np.where(has, i, 0)
    sgn = np.sign(d[rows, ii])
    same = strong & (np.sign(d) == sgn[:, None])
    j = _last_true(~same, upto=ii) + 1                       # first sample of the run ending at i
    last_in = _last_true(inside)
    out_v = v[rows, np.minimum(ii + k4, last_in)]
    col = np.arange(n_r)[None, :]
    win = (col >= (j - int(round(window_px / step)))[:, None]) & (col <= ii[:, None])
    ext = np.where(sgn < 0, np.where(win, v, -np.inf).max(1), np.where(win, v, np.inf).min(1))
    radius, ok = _ramp_crossing(r, v, out_v + foot * (ext - out_v), ext, j, ii, has, step)
    width = np.where(ok, (ii - j + 1) * step, np.nan)
    run = (col >= j[:, None]) & (col <= ii[:, None])
    peak_radius = np.where(ok, r[np.argmax(np.where(run, a, -1.0), axis=1)], np.nan)
    return {"phi": phi, "r": r, "radius": radius, "peak_radius": peak_radius, "width": width, "peaks": peaks, "content": content,
            "inside": inside,
            "values": v, "min_contrast": min_step * max(hi - lo, 1e-6), "centre": tuple(map(float, centre))}


def _normal_quantile(p):
    """The standard normal distribution's ``p`` quantile."""
    return float(ndtri(p))


def _ramp_crossing(r, v, level, inner_v, j, ii, has, step):
    """Radius where each profile's ramp (samples ``j .. ii``) last crosses ``level`` going outwards
    from the ``inner_v`` side, linearly interpolated; ``(radius, ok)``, NaN where it does not cross."""
    rows = np.arange(len(v))
    col = np.arange(v.shape[1])[None, :]
    inner = np.sign(inner_v - level)[:, None] * (v - level[:, None]) > 0
    q = _last_true(inner & (col >= j[:, None]) & (col < ii[:, None]))
    ok = has & (q >= 0)
    qq = np.where(ok, q, 0)
    e0 = v[rows, qq] - level
    e1 = v[rows, np.minimum(qq + 1, v.shape[1] - 1)] - level
    frac = np.where(np.abs(e0 - e1) > 1e-12, e0 / np.where(np.abs(e0 - e1) > 1e-12, e0 - e1, 1.0), 0.5)
    return np.where(ok, r[qq] + step * np.clip(frac, 0.0, 1.0), np.nan), ok


def _ray_circle(centre, phi, c, R):
    """Distance along each ray from ``centre`` to the (outer) crossing of circle ``(c, R)``."""
    u = np.stack([np.cos(phi), np.sin(phi)], 1)
    q = np.asarray(centre, float) - np.asarray(c, float)
    b = u @ q
    disc = b * b - (q @ q - R * R)
    return -b + np.sqrt(np.maximum(disc, 0.0)), disc > 0


def _running_counts(E):
    """Running counts of ``E``'s peaks and content along each ray, ``(n_dir, n_r + 1)`` each (cached in E)."""
    if "_counts" not in E:
        z = np.zeros((len(E["phi"]), 1), np.int32)
        E["_counts"] = tuple(np.concatenate([z, np.cumsum(E[k], axis=1, dtype=np.int32)], 1)
                             for k in ("peaks", "content"))
    return E["_counts"]


def _circle_evidence(E, c, R, size, tol):
    """Support and contradiction of circle ``(c, R)`` by the radial edges ``E``."""
    w, h = size
    phi, r, c0 = E["phi"], E["r"], E["centre"]
    t, hit = _ray_circle(c0, phi, c, R)
    X, Y = c0[0] + np.cos(phi) * t, c0[1] + np.sin(phi) * t
    m = 3.0
    in_frame = hit & (X >= m) & (Y >= m) & (X <= w - 1 - m) & (Y <= h - 1 - m)
    rows = np.arange(len(phi))
    # peaks with |r - t| < tol and content with r > t + 2 tol, counted from running sums along each ray
    cs_p, cs_c = _running_counts(E)
    lo, hi = np.searchsorted(r, t - tol, side="right"), np.searchsorted(r, t + tol, side="left")
    near_peak = cs_p[rows, hi] > cs_p[rows, np.minimum(lo, hi)]
    on = in_frame & (near_peak | (np.abs(E["radius"] - t) < tol))
    beyond = in_frame & (cs_c[:, -1] > cs_c[rows, np.searchsorted(r, t + 2 * tol, side="right")])
    # a direction can show the rim only where the image just inside it differs from the outside
    k_in = np.clip(np.searchsorted(r, t - 3 * tol), 0, len(r) - 1)
    k_out = np.clip(np.searchsorted(r, t + 3 * tol), 0, len(r) - 1)
    visible = in_frame & (np.abs(E["values"][rows, k_in] - E["values"][rows, k_out]) > E["min_contrast"])
    visible |= on
    n = max(int(visible.sum()), 1)
    m_in = max(int(in_frame.sum()), 1)
    return {"on": on, "beyond": beyond, "in_frame": in_frame, "visible": visible, "t": t, "n": n,
            "agreement": float(on.sum() / n), "outside": float(beyond.sum() / m_in),
            "visible_share": float(visible.sum() / m_in), "score": float(on.sum() - 4.0 * beyond.sum())}


def _arc_in_frame(c, R, size, n=720):
    w, h = size
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    x, y = c[0] + R * np.cos(a), c[1] + R * np.sin(a)
    return float(np.mean((x >= 0) & (y >= 0) & (x <= w - 1) & (y <= h - 1)))


def _fit_points(P):
    """Algebraic (Kasa) circle through points and the standard errors of centre and radius."""
    A = np.c_[2 * P, np.ones(len(P))]
    b = (P ** 2).sum(1)
    sol, *_ = np.linalg.lstsq(A, b, rcond=None)
    c = sol[:2]
    R = math.sqrt(max(sol[2] + c @ c, 1e-9))
    res = np.hypot(P[:, 0] - c[0], P[:, 1] - c[1]) - R
    # Jacobian of the geometric residual w.r.t. (cx, cy, R)
    q = P - c
    n = q / np.maximum(np.hypot(q[:, 0], q[:, 1]), 1e-12)[:, None]
    J = np.c_[-n, -np.ones(len(P))]
    s2 = float(res @ res) / max(len(P) - 3, 1)
    try:
        cov = s2 * np.linalg.inv(J.T @ J)
        sig = np.sqrt(np.maximum(np.diag(cov), 0.0))
    except np.linalg.LinAlgError:
        sig = np.full(3, np.inf)
    return c, R, float(np.sqrt(np.mean(res ** 2))), float(math.hypot(sig[0], sig[1])), float(sig[2])


def image_circle(image, seed=0, *, iters=2000, tol=None) -> ImageCircle:
    """The image circle of a fisheye image, rendered or photographed, as a measurement.

    Hypotheses come from the sub-pixel edge fit (:func:`circle_robust`, exact
    on a sharp rim with a black outside) and from a RANSAC fit to the
    outermost radial edge of every direction (grey or textured housings, soft
    vignetted rims, circles clipped by the frame: only directions whose rim
    falls inside the frame vote).  A hypothesis is scored by the directions
    that show an edge on it minus four times those with image content beyond
    it; the best is refined by least squares on its supporting rim points and
    judged (:class:`ImageCircle`).  A full-frame image (no rim) comes back with
    ``status='full-frame'`` and ``confident=False``; nothing is raised.
    """
    g = to_grey(image)
    h, w = g.shape
    size = (w, h)
    sigma = max(1.5, min(w, h) / 300.0)
    tol = max(2.0, sigma) if tol is None else float(tol)
    rng = np.random.default_rng(seed)
    hyps = []
    try:
        cx, cy, R = circle_robust(g, seed=seed)
        hyps.append(((cx, cy), R, "edge"))
    except UsageError:
        pass
    centre = ((w - 1) / 2.0, (h - 1) / 2.0)
    best = None
    for rnd in range(2):                         # profiles from the frame centre, then from the best circle
        E = outermost_edges(g, centre, sigma=sigma)
        rad = E["radius"]
        ok = np.isfinite(rad)
        P = np.stack([centre[0] + np.cos(E["phi"]) * rad, centre[1] + np.sin(E["phi"]) * rad], 1)
        cands = list(hyps) if rnd == 0 else [best[0]]
        idx = np.nonzero(ok)[0]
        if len(idx) >= 3:
            cands += [(c, R, "profile") for c, R in _ransac_circles(P[idx], rng, iters, tol, min(w, h))]
        scored = []
        for c, R, method in cands:
            ev = _circle_evidence(E, c, R, size, tol)
            if method == "profile":
                sel = ok & ev["in_frame"] & (np.abs(rad - ev["t"]) < tol)
                if sel.sum() >= 10:
                    c, R, *_ = _fit_points(P[sel])
                    ev = _circle_evidence(E, c, R, size, tol)
            scored.append((ev["score"], (tuple(map(float, c)), float(R), method), ev))
        if not scored:
            break
        scored.sort(key=lambda z: -z[0])
        best = (scored[0][1], scored[0][2], E, P, ok)
        centre = best[0][0]
    if best is None:
        return ImageCircle(centre[0], centre[1], 0.5 * math.hypot(w, h), "full-frame", False, 0.0, 0.0, 0.0,
                           float("nan"), float("inf"), float("inf"), float("nan"), "none",
                           "no rim edge in the image")
    (c, R, method), ev, E, P, ok = best
    # the supporting rim points: the ramp's foot on the circle, or (a sharp rim smoothed wider than the
    # tolerance) its steepest point
    sel = ok & ev["on"] & ((np.abs(E["radius"] - ev["t"]) < tol) | (np.abs(E["peak_radius"] - ev["t"]) < tol))
    if sel.sum() >= 10:
        cf, Rf, resid, s_c, s_r = _fit_points(P[sel])
        if method == "profile":
            # the profiles' smoothing moves a step's foot outwards by z sigma (z the normal quantile of
            # 1 - FOOT): the rim's own foot lies that much further in
            c, R = cf, Rf - _normal_quantile(1.0 - FOOT) * sigma
        # where a soft rim "is" depends on the convention (its foot or its steepest point): the two
        # circles' difference is a systematic error of either, added to the statistical one
        rp = E["peak_radius"][sel]
        Pp = np.stack([E["centre"][0] + np.cos(E["phi"][sel]) * rp, E["centre"][1] + np.sin(E["phi"][sel]) * rp], 1)
        cp, Rp, *_ = _fit_points(Pp)
        s_c = math.hypot(s_c, 0.5 * math.hypot(cp[0] - cf[0], cp[1] - cf[1]))
        s_r = math.hypot(s_r, 0.5 * abs(Rp - Rf))
    else:
        resid, s_c, s_r = float("nan"), float("inf"), float("inf")
    arc = _arc_in_frame(c, R, size)
    width = float(np.nanmedian(E["width"][sel])) if sel.any() else float("nan")
    inside_frame = 0 <= c[0] <= w - 1 and 0 <= c[1] <= h - 1
    # the supporting points must surround the centre: at least 3 of 8 octants seen from it
    ang = np.arctan2(P[sel, 1] - c[1], P[sel, 0] - c[0]) if sel.any() else np.zeros(0)
    octants = len(np.unique(np.floor((ang + np.pi) / (np.pi / 4)).astype(int) % 8))
    why = []
    if octants < 3:
        why.append(f"its rim points lie in only {octants} of 8 octants around it")
    if ev["agreement"] < MIN_AGREEMENT:
        why.append(f"only {100 * ev['agreement']:.0f} % of the rim directions in frame show an edge on it")
    if ev["outside"] > MAX_OUTSIDE:
        why.append(f"image content beyond it in {100 * ev['outside']:.0f} % of the directions")
    if arc < MIN_ARC_IN_FRAME:
        why.append(f"only {100 * arc:.0f} % of it lies in the frame")
    if not inside_frame:
        why.append("its centre lies outside the frame")
    confident = not why
    status = ("full" if arc >= 0.999 else "clipped") if confident else "full-frame"
    return ImageCircle(float(c[0]), float(c[1]), float(R), status, confident, ev["agreement"], ev["outside"], arc,
                       resid, s_c, s_r, width, method, "; ".join(why))


def _ransac_circles(P, rng, iters, tol, min_side, keep=20):
    """The ``keep`` circles through three of the points ``P`` with the most points within ``tol``."""
    s = rng.integers(0, len(P), size=(int(iters), 3))
    a, b, c = P[s[:, 0]], P[s[:, 1]], P[s[:, 2]]
    ab, ac = 2 * (b - a), 2 * (c - a)
    rb = (b * b).sum(1) - (a * a).sum(1)
    rc = (c * c).sum(1) - (a * a).sum(1)
    det = ab[:, 0] * ac[:, 1] - ab[:, 1] * ac[:, 0]
    good = np.abs(det) > 1e-6
    dd = np.where(good, det, 1.0)
    cx = (rb * ac[:, 1] - ab[:, 1] * rc) / dd
    cy = (ab[:, 0] * rc - rb * ac[:, 0]) / dd
    R = np.hypot(a[:, 0] - cx, a[:, 1] - cy)
    good &= (R > 0.2 * min_side) & (R < 4.0 * min_side)
    count = np.full(len(cx), -1)
    for k in range(0, len(cx), 256):
        sl = slice(k, k + 256)
        dist = np.abs(np.hypot(P[None, :, 0] - cx[sl, None], P[None, :, 1] - cy[sl, None]) - R[sl, None])
        count[sl] = np.where(good[sl], (dist < tol).sum(1), -1)
    order = np.argsort(-count)[:keep]
    return [((cx[i], cy[i]), R[i]) for i in order if count[i] >= 3]
