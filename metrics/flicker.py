"""Temporal metrics over a motion sequence, against the ground-truth sequence.

``frames_hat`` are the corrected frames ``ô_t`` of a motion (the camera moves
and the fisheye frames are corrected with one map, or the output view pans
over one fisheye image), ``frames_gt`` the ground-truth renders ``o_t`` of
the same views.  Both ``(T, h, w)`` or ``(T, h, w, c)`` floats in [0, 1].

Flicker index (Yang, Stein & Berger, US patent 8,755,613, the per-frame
ground-truth form)::

    excess    = mean_{t, p, channel} max(0, |ô_t(p) - ô_{t-1}(p)| - |o_t(p) - o_{t-1}(p)|)
    gt_change = mean_{t, p, channel} |o_t(p) - o_{t-1}(p)|
    ratio     = 1 + excess / gt_change

``excess`` counts only temporal change the truth does not have (aliasing
shimmer under minification, 1/32-px steps of fixed-point maps); it is 0 for
the ground truth itself, so the ratio normalises by the truth's own mean
frame-to-frame change: 1.0 = as steady as the true render, 1.1 = 10 % extra
change.

Blur-matched variant (:func:`flicker_index_matched`, this project's): the
same formula against the ground truth blurred by the Gaussian that best
matches the correction's static sharpness, so that blur is not counted as
flicker on hard-edged scenes.

tOF (Chu et al. 2020, TecoGAN, "temporal optical flow"): the mean over
frames and valid pixels of ``|F(ô_{t-1}, ô_t) - F(o_{t-1}, o_t)|`` (Euclidean
length, output pixels), F = Farneback dense flow (``cv2``).  A second opinion;
Farneback is not accurate at the sub-pixel motions flicker tests use.
"""
from __future__ import annotations

import cv2
import numpy as np


def as_frames(frames, name="frames") -> np.ndarray:
    """``frames`` as float64 ``(T, h, w, c)``; needs ``T >= 2``."""
    a = np.asarray(frames, dtype=np.float64)
    if a.ndim == 3:
        a = a[..., None]
    if a.ndim != 4:
        raise ValueError(f"{name} must be (T, h, w) or (T, h, w, c), got shape {np.shape(frames)}")
    if a.shape[0] < 2:
        raise ValueError(f"{name} needs at least 2 frames, got {a.shape[0]}")
    return a


def _pair_valid(a, b, valid):
    """``(T-1, h, w)`` mask of frame pairs valid in both sequences."""
    ok = np.all(np.isfinite(a), axis=3) & np.all(np.isfinite(b), axis=3)
    if valid is not None:
        v = np.asarray(valid, bool)
        if v.ndim == 2:
            v = np.broadcast_to(v, ok.shape)
        if v.shape != ok.shape:
            raise ValueError(f"valid must be (h, w) or (T, h, w) = {ok.shape}, got {v.shape}")
        ok = ok & v
    return ok[1:] & ok[:-1]


def flicker_index(frames_hat, frames_gt, valid=None) -> dict:
    """Flicker of a corrected sequence against its ground truth (module docstring).

    Parameters
    ----------
    frames_hat, frames_gt : ``(T, h, w[, c])`` sequences of the same views.
    valid : optional ``(h, w)`` or ``(T, h, w)`` mask; non-finite pixels are
        invalid too.  A frame difference counts where both frames are valid.

    Returns
    -------
    dict: ``excess``, ``gt_change``, ``hat_change`` (mean |ô_t - ô_{t-1}|),
    ``ratio`` (``1 + excess / gt_change``), ``n`` (frame-pixel pairs used).
    """
    a = as_frames(frames_hat, "frames_hat")
    b = as_frames(frames_gt, "frames_gt")
    if a.shape != b.shape:
        raise ValueError(f"sequences differ in shape: {a.shape} vs {b.shape}")
    ok = _pair_valid(a, b, valid)
    n = int(ok.sum())
    if n == 0:
        nan = float("nan")
        return {"excess": nan, "gt_change": nan, "hat_change": nan, "ratio": nan, "n": 0}
    m = ok[..., None]
    dh = np.where(m, np.abs(a[1:] - a[:-1]), 0.0)
    dg = np.where(m, np.abs(b[1:] - b[:-1]), 0.0)
    cnt = n * a.shape[3]
    excess = float(np.maximum(dh - dg, 0.0).sum() / cnt)
    gt_change = float(dg.sum() / cnt)
    ratio = 1.0 + excess / gt_change if gt_change > 0 else float("nan")
    return {"excess": excess, "gt_change": gt_change, "hat_change": float(dh.sum() / cnt),
            "ratio": ratio, "n": n}


#: candidate Gaussian sigmas (output px) for :func:`flicker_index_matched`
MATCH_SIGMAS = (0.0, *(0.25 * 2 ** (k / 2) for k in range(13)))


def _blur(frames, sigma):
    if sigma <= 0:
        return frames
    return np.stack([cv2.GaussianBlur(f, (0, 0), sigma, borderType=cv2.BORDER_REFLECT).reshape(f.shape)
                     for f in frames])


def flicker_index_matched(frames_hat, frames_gt, valid=None, sigmas=MATCH_SIGMAS, cache=None) -> dict:
    """Flicker against the ground truth blurred to the correction's own sharpness.

    The excess formula charges any difference in *where* the change happens,
    so a correction that is merely blurrier than the truth (every method at
    magnification: the fisheye has no finer detail) "flickers" on hard edges
    even without any temporal artefact.  This variant first picks the
    Gaussian ``sigma`` (output px, from ``sigmas``) whose blur of the
    ground truth's first frame is closest (least squares over valid pixels)
    to the corrected first frame, then applies
    :func:`flicker_index` against the blurred truth.  A static blur then
    costs nothing; temporal steps, shimmer and aliasing still do.  Returns
    the same dict plus ``sigma``.  ``cache``: an optional dict reused across
    calls with the *same* ground truth and mask (blurred first frames by sigma).
    """
    a = as_frames(frames_hat, "frames_hat")
    b = as_frames(frames_gt, "frames_gt")
    if a.shape != b.shape:
        raise ValueError(f"sequences differ in shape: {a.shape} vs {b.shape}")
    ok = np.all(np.isfinite(a), axis=3) & np.all(np.isfinite(b), axis=3)
    if valid is not None:
        v = np.asarray(valid, bool)
        ok &= np.broadcast_to(v, ok.shape) if v.ndim == 2 else v
    if not ok.any():
        return {**flicker_index(a, b, ok), "sigma": float("nan")}
    b0 = np.where(ok[..., None], b, 0.0)
    cache = {} if cache is None else cache
    best, best_err = 0.0, np.inf
    for s in sigmas:
        if s not in cache:
            cache[s] = _blur(b0[:1], s)[0]
        err = float(np.mean((cache[s][ok[0]] - a[0][ok[0]]) ** 2))
        if err < best_err:
            best, best_err = float(s), err
    out = flicker_index(a, _blur(b0, best), ok)
    out["sigma"] = best
    return out


def _grey_u8(frame):
    g = frame.mean(axis=2) if frame.shape[2] != 3 else frame @ np.array([0.299, 0.587, 0.114])
    return np.clip(np.nan_to_num(g) * 255.0 + 0.5, 0, 255).astype(np.uint8)


def optical_flows(frames) -> np.ndarray:
    """Farneback flows between consecutive frames, ``(T-1, h, w, 2)`` in px."""
    a = as_frames(frames)
    g = [_grey_u8(f) for f in a]
    win = int(max(5, min(15, min(a.shape[1:3]) // 4)))
    return np.stack([cv2.calcOpticalFlowFarneback(g[t - 1], g[t], None, 0.5, 3, win, 3, 5, 1.2, 0)
                     for t in range(1, len(g))])


def tof(frames_hat, frames_gt, valid=None) -> dict:
    """tOF (TecoGAN): mean |flow(ô) - flow(o)| over frames and valid pixels, px.

    Returns ``dict(tof=..., gt_flow=...)`` with ``gt_flow`` the truth's mean
    flow length (so ``tof / gt_flow`` is a relative error).
    """
    a = as_frames(frames_hat, "frames_hat")
    b = as_frames(frames_gt, "frames_gt")
    if a.shape != b.shape:
        raise ValueError(f"sequences differ in shape: {a.shape} vs {b.shape}")
    ok = _pair_valid(a, b, valid)
    if not ok.any():
        return {"tof": float("nan"), "gt_flow": float("nan")}
    fa, fb = optical_flows(a), optical_flows(b)
    return {"tof": float(np.mean(np.linalg.norm(fa - fb, axis=3)[ok])),
            "gt_flow": float(np.mean(np.linalg.norm(fb, axis=3)[ok]))}


__all__ = ["flicker_index", "flicker_index_matched", "MATCH_SIGMAS", "tof", "optical_flows", "as_frames"]
