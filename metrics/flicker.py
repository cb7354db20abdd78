"""Temporal metrics: the sub-pixel pan flicker measure, and the older
ground-truth-sequence diagnostics.

Sub-pixel pan flicker (:func:`subpixel_flicker`, the measure the report's
``flicker`` / ``flicker_ratio`` columns hold)
--------------------------------------------------------------------------

One static fisheye image, one output view in which a pan is an exact shift
(an equirect or cylindrical view with pitch = roll = 0: a change of yaw
moves every ray by the same number of output columns), panned by exactly
``1/N`` output pixel per frame, frames ``t = 0 .. N-1`` (``N`` odd, e.g.
15, so the steps never resonate with the 1/32-px grid of fixed-point maps).
Frame ``t`` samples, at output column ``u``, what frame 0 would sample at
``u + t/N``.  Interleaving the frames column-wise::

    G[v, u N + t] = ô_t[v, u]                       (exact, no interpolation)

gives one signal per row sampled every ``1/N`` output pixel.  If the
resampler produced, frame after frame, a properly sampled image moving
rigidly -- a picture band-limited to the output's Nyquist frequency of 0.5
cycles per output pixel -- ``G`` would be samples of one function with no
content above 0.5 cycles per pixel.  With ``D[v, k] = G[v, k+1] - G[v, k]``
the frame-to-frame differences along that signal (``ô_{t+1}[u] - ô_t[u]``,
and ``ô_0[u+1] - ô_{N-1}[u]`` across a whole pixel) and ``P(f)`` the power
spectrum of each row of ``D`` (Hann window; ``f`` in cycles per output
pixel, up to ``N/2``), summed over rows and channels::

    F = sqrt( sum_{f > 0.5} P(f) / sum_f P(f) )

the RMS share of the frame-to-frame change that no properly sampled image
moving rigidly could produce: 0 = temporally consistent, 1 = all change is
inconsistent.  Aliasing under minification (nearest and bilinear below 1x:
each frame samples detail beyond its Nyquist limit at a new phase), frames
that stay constant for a few steps and then jump (fixed-point maps, cv2's
table-driven ``lanczos4``) and nearest's blocks all put energy above 0.5;
a *static* blur does not (it only removes energy, so a blurrier result
scores at or below the sharp one).  No ground-truth render is needed.  A
whole-pixel pan carries no information (every method scores 0 exactly):
only the sub-pixel phases do.  The same measure applies to the
camera-motion form (the scene turns by ``1/N`` output pixel per frame, the
map stays fixed), provided the fisheye frames move smoothly themselves
(rendered with >= 16 x 16 samples per pixel, or band-limited edges).

The report's headline is ``F`` itself, beside the oracle resampler's ``F`` on
the same pan (``correction.oracle``: bilinear at ``n`` x the output
resolution, ``n = clip(4 / scale, 8, 16)``, low-passed at the output's Nyquist
by a Lanczos-2 windowed sinc), the floor: a method below it is blurrier, not
steadier.  Their ratio (1.0 = as steady as resampling can be without
blurring) is kept for scales below 1x.

Source: this project's design (issue 15 and the prototype it reports),
resting on the sampling theorem: a rigid sub-pixel motion turns the frames
of one view into one finer sampling of the moving picture (as multi-frame
super-resolution reads it, e.g. Tsai & Huang 1984), so whatever that finer
sampling holds above the output's Nyquist limit is what the output grid
cannot show steadily.

Ground-truth-sequence diagnostics (the report's ``flicker_excess*`` columns)
--------------------------------------------------------------------------

``frames_hat`` are the corrected frames ``ô_t`` of a motion (the camera moves
and the fisheye frames are corrected with one map, or the output view pans
over one fisheye image), ``frames_gt`` the ground-truth renders ``o_t`` of
the same views.  Both ``(T, h, w)`` or ``(T, h, w, c)`` floats in [0, 1].

Flicker index (Yang, Stein & Berger, US patent 8,755,613, the per-frame
ground-truth form)::

    excess    = mean_{t, p, channel} max(0, |ô_t(p) - ô_{t-1}(p)| - |o_t(p) - o_{t-1}(p)|)
    gt_change = mean_{t, p, channel} |o_t(p) - o_{t-1}(p)|
    ratio     = 1 + excess / gt_change

``excess`` counts temporal change the truth does not have, but it also
charges any difference in *where* the change happens: a correction that is
merely blurrier than the truth "flickers" on every hard edge (the truth
blurred by half a fisheye pixel scores 1.67 on the checkered room), and a
ground-truth sequence rendered with few samples per pixel flickers itself
(a hard edge moves in jumps), so the ratio normalises by an artefact.  It
charges blur; it is kept as a diagnostic only.

Blur-matched variant (:func:`flicker_index_matched`, this project's): the
same formula against the ground truth blurred by the Gaussian that best
matches the correction's static sharpness.

tOF (Chu et al. 2020, TecoGAN, "temporal optical flow"): the mean over
frames and valid pixels of ``|F(ô_{t-1}, ô_t) - F(o_{t-1}, o_t)|`` (Euclidean
length, output pixels), F = Farneback dense flow (``cv2``).  A second opinion;
Farneback is not accurate at the sub-pixel motions flicker tests use.
"""
from __future__ import annotations

import cv2
import numpy as np
from scipy.fft import next_fast_len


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


#: the cut between what a properly sampled moving image can hold and what it cannot (cycles per output px)
NYQUIST = 0.5


def _scored_block(ok):
    """Rows (a boolean mask of one run of rows) and the column slice of the largest rectangle of
    ``ok (h, w)`` (most pixels; of equal ones, the tallest).

    With ``H[r, c]`` the run of valid pixels ending at row ``r`` in column ``c``, the largest
    rectangle of height ``k`` whose bottom row is ``r`` spans the longest run of columns with
    ``H[r] >= k``; the heights ``k`` are tried from the tallest down, each vectorised over the whole
    mask, until ``k w`` cannot beat the best (a fully valid mask: one pass).
    """
    ok = np.asarray(ok, bool)
    h, w = ok.shape
    rows = np.zeros(h, bool)
    if not ok.any():
        return rows, slice(0, 0)
    # H: valid pixels in a run ending at each pixel, going up
    idx = np.arange(1, h + 1)[:, None]
    last_bad = np.maximum.accumulate(np.where(ok, 0, idx), axis=0)
    H = np.where(ok, idx - last_bad, 0)
    cols = np.arange(1, w + 1)[None, :]
    best = (0, 0, 0, 0)          # area, bottom row, first column, height
    for k in range(int(H.max()), 0, -1):
        if k * w <= best[0]:
            break
        tall = H >= k
        start = np.maximum.accumulate(np.where(tall, 0, cols), axis=1)   # last column (1-based) not tall
        run = np.where(tall, cols - start, 0)                            # run of tall columns ending here
        r, c = (int(i) for i in np.unravel_index(int(np.argmax(run)), run.shape))
        area = int(run[r, c]) * k
        if area > best[0]:
            best = (area, r, c - int(run[r, c]) + 1, k)
    area, r, c0, k = best
    rows[r - k + 1:r + 1] = True
    return rows, slice(c0, c0 + area // k)


def subpixel_flicker(frames, valid=None, cutoff=NYQUIST) -> dict:
    """Flicker of a sub-pixel pan: the RMS share of inconsistent frame-to-frame change (module docstring).

    Parameters
    ----------
    frames : ``(N, h, w)`` or ``(N, h, w, c)`` floats
        Frame ``t`` is the output of a view shifted by exactly ``t / N``
        output pixel (towards +u: frame ``t``'s column ``u`` sees what frame
        0 sees at ``u + t / N``), ``t = 0 .. N-1``.
    valid : optional ``(h, w)`` or ``(N, h, w)`` bool mask
        Non-finite pixels are invalid too.  Scored: the largest rectangle
        valid in every frame (a view inside the image circle is scored
        whole; a disc-shaped valid region, its inscribed square); ``nan``
        when it is under 2 columns wide.
    cutoff : float
        The split, cycles per output pixel (0.5: the output's Nyquist limit).

    Returns
    -------
    dict
        ``F`` (the measure, in [0, 1]), ``high`` and ``total`` (the spectral
        energies above the cut and in all, summed over rows and channels;
        ``F = sqrt(high / total)``, ``nan`` when ``total`` is 0), ``steps``
        (``N``), ``rows`` and ``cols`` (the block scored).

    Notes
    -----
    Vectorised: one ``rfft`` (zero-padded to a fast length that puts the
    cut on a bin, which counts half to each side) over every row and
    channel of the ``(h, w N - 1)`` difference signal
    (``benchmarks/bench_flicker.py``: about 0.1 s for the sweep's largest
    pan, 256 x 128 RGB in 15 steps).  The Hann window's resolution is
    about ``2 / w`` cycles per pixel: a narrow view cannot tell content
    just below the cut from content just above it.
    """
    a = as_frames(frames)
    n_steps, h, w, c = a.shape
    ok = np.all(np.isfinite(a), axis=(0, 3))
    if valid is not None:
        v = np.asarray(valid, bool)
        if v.shape == (n_steps, h, w):
            v = v.all(axis=0)
        if v.shape != (h, w):
            raise ValueError(f"valid must be (h, w) or (N, h, w) = {(n_steps, h, w)}, got {v.shape}")
        ok &= v
    rows, sl = _scored_block(ok)
    nan = float("nan")
    out = {"F": nan, "high": nan, "total": nan, "steps": int(n_steps), "rows": int(rows.sum()),
           "cols": int(sl.stop - sl.start)}
    if out["cols"] < 2 or out["rows"] == 0:
        return out
    blk = a[:, rows, sl, :]                                   # (N, r, cw, c)
    r, cw = blk.shape[1], blk.shape[2]
    g = blk.transpose(1, 3, 2, 0).reshape(r, c, cw * n_steps)  # G[v, :, u N + t] = ô_t[v, u, :]
    d = np.diff(g, axis=2)
    d *= np.hanning(d.shape[2])
    # zero padding (the same energies) to a fast length that puts 0.5 cycles/px on a bin: bin k is at
    # k N / n_fft cycles per output pixel, and the bin on the cut counts half to each side
    n_fft = 2 * n_steps * next_fast_len(-(-d.shape[2] // (2 * n_steps)))
    spec = np.fft.rfft(d, n=n_fft, axis=2)
    p = (spec.real ** 2 + spec.imag ** 2).sum(axis=(0, 1))
    k_cut = cutoff * n_fft / n_steps
    k = np.arange(p.size)
    weight = np.where(np.isclose(k, k_cut), 0.5, (k > k_cut).astype(np.float64))
    high = float(p @ weight)
    total = float(p.sum())
    out.update(high=high, total=total, F=float(np.sqrt(high / total)) if total > 0 else nan)
    return out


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
    cache = {} if cache is None else cache
    best, best_err = 0.0, np.inf
    for s in sigmas:
        if s not in cache:
            cache[s] = _masked_blur(b[:1], ok[:1], s)[0]
        err = float(np.mean((cache[s][ok[0]] - a[0][ok[0]]) ** 2))
        if err < best_err:
            best, best_err = float(s), err
    out = flicker_index(a, _masked_blur(b, ok, best), ok)
    out["sigma"] = best
    return out


def _masked_blur(frames, ok, sigma):
    """``frames (T, h, w, c)`` blurred over their valid pixels ``ok (T, h, w)`` only: the blur of the
    frames with invalid pixels zeroed over the blur of the mask (a normalised convolution), so the
    truth keeps its level at the mask's edge; 0 where no valid pixel is near."""
    if sigma <= 0:
        return frames
    okf = ok[..., None].astype(np.float64)
    num = _blur(np.where(ok[..., None], frames, 0.0), sigma)
    den = _blur(okf, sigma)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 1e-12, num / np.where(den > 1e-12, den, 1.0), 0.0)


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


__all__ = ["MATCH_SIGMAS", "NYQUIST", "as_frames", "flicker_index", "flicker_index_matched", "optical_flows", "subpixel_flicker", "tof"]
