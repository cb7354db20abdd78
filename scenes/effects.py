"""Lens and sensor effects on a fisheye render, in image space after the render.

Every effect is off by default: :func:`effect_settings` with no arguments is
``{}`` and a render with ``{}`` is the render of old, bit for bit.  The
truth (lens, lines, ``valid`` mask) is never changed by an effect: it is the
lens's, and for chromatic aberration the green channel's.

Order of application (the order light meets them;
:func:`scenes.render._postprocess` runs them):

1. optics — ``blur``: a Gaussian PSF whose sigma (px) grows linearly in the
   field angle from ``blur[0]`` on the axis to ``blur[1]`` at ``theta_max``
   (:func:`field_blur`); ``chromatic``: lateral chromatic aberration, the red
   image scaled by ``1 + s`` and the blue by ``1 - s`` about the principal
   point (:func:`chromatic_aberration`);
2. vignetting (``render_settings(vignetting=a)``, of old);
3. ``housing`` — what lies outside the image circle: ``black`` (of old),
   ``grey`` (a lit grey barrel: a smooth azimuthal and radial gradient),
   ``bright`` (the same barrel at ``BRIGHT_HOUSING_LEVEL``) or
   ``textured`` (the grey barrel times seeded value noise and knurled rings);
   ``rim_width`` (px) the smoothstep over which the image falls off into
   the housing, centred on the image circle's radius; ``reflection`` the peak
   of a bright ring just outside the circle (:func:`housing`);
4. ``exposure`` — a gain on the linear image (highlights clip in step 6);
5. sensor noise — ``shot_noise``: Poisson in electrons, ``full_well``
   electrons at value 1; ``read_noise``: Gaussian, std in electrons
   (:func:`sensor_noise`, seeded by the render seed); then the old additive
   Gaussian ``noise`` of :func:`scenes.render.render_settings`;
6. clip to [0, 1];
7. ``bits`` — quantisation to 8 bits (16: the 16-bit PNG of old);
8. ``jpeg`` — JPEG at that quality (implies 8 bits); ``image.png`` then holds
   the decoded 8-bit pixels and ``image.jpg`` the encoded file.

``sensor_format`` is realised by the lens, not by the pixels
(:func:`format_lens`): ``circular`` the presets' circle (R = 0.96 min(W, H) / 2),
``tight`` R = 0.985 min(W, H) / 2 (the circle all but touching the four edges), ``overfill``
R = 1.04 min(W, H) / 2 (the circle crosses all four edges, the corners stay dark),
``cropped`` R = 0.6 H (748 x 480 -> R = 288, the urban photos' 290; the
circle is clipped top and bottom), ``fullframe`` R = 1.02 hypot(W, H) / 2 (the
frame's diagonal inside the circle).  A single size N means the format's
frame N wide: N x N, N x round(480 N / 748), N x round(2 N / 3).
"""
from __future__ import annotations

import math

import numpy as np

from core import lens as L
from core.errors import UsageError
from core.lens.base import fill_radius

HOUSINGS = ("black", "grey", "bright", "textured")
SENSOR_FORMATS = ("circular", "tight", "overfill", "cropped", "fullframe")
#: every effect's default (off); :func:`effect_settings` keeps only the entries that differ
DEFAULTS = {"housing": "black", "rim_width": 0.0, "reflection": 0.0, "sensor_format": "circular",
            "blur": None, "chromatic": 0.0, "exposure": 1.0, "shot_noise": False, "full_well": 1000.0,
            "read_noise": 0.0, "bits": 16, "jpeg": None}
KEYS = tuple(DEFAULTS)
#: the grey barrel's mean level (linear radiance) next to the image circle
HOUSING_LEVEL = 0.3
#: the bright housing's (a white or lit barrel, brighter than most of the scene)
BRIGHT_HOUSING_LEVEL = 0.75
#: tight: the circle 1.5 % of the half side inside each frame edge; overfill: 4 % beyond each
TIGHT_R_PER_HALF_SIDE = 0.985
OVERFILL_R_PER_HALF_SIDE = 1.04
CROPPED_R_PER_HEIGHT = 0.6
CROPPED_ASPECT = (748, 480)
FULLFRAME_R_PER_HALF_DIAGONAL = 1.02
FULLFRAME_ASPECT = (3, 2)
FORMAT_RULES = {"circular": "R = 0.96 min(W, H) / 2 (the presets')", "tight": "R = 0.985 min(W, H) / 2",
                "overfill": "R = 1.04 min(W, H) / 2", "cropped": "R = 0.6 H",
                "fullframe": "R = 1.02 hypot(W, H) / 2"}
#: seed offsets of the effects' random streams (the old Gaussian noise uses seed + 7919)
HOUSING_SEED, NOISE_SEED = 7927, 7933
#: blur levels are at most this far apart in sigma (px)
BLUR_STEP = 0.25


# ---------------------------------------------------------------------------
# settings
# ---------------------------------------------------------------------------
def _num(name, v, lo, hi, lo_open=False):
    if isinstance(v, bool):
        raise UsageError(f"{name} must be a number, got {v!r}")
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise UsageError(f"{name} must be a number, got {v!r}") from None
    if not math.isfinite(x) or x < lo or x > hi or (lo_open and x == lo):
        rng = f"({lo:g}, {hi:g}]" if lo_open else f"[{lo:g}, {hi:g}]"
        raise UsageError(f"{name} must be in {rng}, got {v!r}")
    return x


def parse_blur(v):
    """``[sigma_centre, sigma_rim]`` (px) from ``"S"``, ``"S,S_RIM"``, a number or a list of 1 or 2;
    None when both are 0."""
    if v is None:
        return None
    if isinstance(v, str):
        parts = [p.strip() for p in v.split(",")]
    elif isinstance(v, (list, tuple)):
        parts = list(v)
    else:
        parts = [v]
    if len(parts) not in (1, 2):
        raise UsageError(f"blur must be PX or PX,PX_AT_RIM (1 or 2 numbers), got {v!r}")
    s = [_num("blur", p, 0.0, 20.0) for p in parts]
    s = s * 2 if len(s) == 1 else s
    return None if s == [0.0, 0.0] else s


def effect_settings(**kw) -> dict:
    """Validated effects (UsageError on a bad value or an unknown name), only those not at their default.

    Keys: see :data:`DEFAULTS` and the module docstring.  ``{}`` means every effect off.
    """
    unknown = set(kw) - set(KEYS)
    if unknown:
        raise UsageError(f"unknown effect(s) {', '.join(sorted(unknown))}; valid: {', '.join(KEYS)}")
    e = dict(DEFAULTS)
    e.update({k: v for k, v in kw.items() if v is not None})
    if e["housing"] not in HOUSINGS:
        raise UsageError(f"unknown housing {e['housing']!r}; valid: {', '.join(HOUSINGS)}")
    if e["sensor_format"] not in SENSOR_FORMATS:
        raise UsageError(f"unknown sensor format {e['sensor_format']!r}; valid: {', '.join(SENSOR_FORMATS)}")
    e["rim_width"] = _num("rim width (px)", e["rim_width"], 0.0, 1e4)
    e["reflection"] = _num("reflection", e["reflection"], 0.0, 10.0)
    e["blur"] = parse_blur(e["blur"])
    e["chromatic"] = _num("chromatic scale", e["chromatic"], -0.05, 0.05)
    e["exposure"] = _num("exposure", e["exposure"], 0.0, 1e3, lo_open=True)
    if not isinstance(e["shot_noise"], bool):
        raise UsageError(f"shot_noise must be true or false, got {e['shot_noise']!r}")
    e["full_well"] = _num("full well (electrons)", e["full_well"], 0.0, 1e7, lo_open=True)
    e["read_noise"] = _num("read noise (electrons)", e["read_noise"], 0.0, 1e5)
    if isinstance(e["bits"], bool) or e["bits"] not in (8, 16):
        raise UsageError(f"bits must be 8 or 16, got {e['bits']!r}")
    if e["jpeg"] is not None:
        q = e["jpeg"]
        if isinstance(q, bool) or not isinstance(q, (int, float)) or q != int(q) or not (1 <= q <= 100):
            raise UsageError(f"jpeg quality must be an integer in 1..100, got {q!r}")
        e["jpeg"] = int(q)
    e["bits"] = int(e["bits"])
    return {k: v for k, v in e.items() if v != DEFAULTS[k]}


def full(effects: dict) -> dict:
    """Every effect's value (the defaults filled in)."""
    return {**DEFAULTS, **(effects or {})}


# ---------------------------------------------------------------------------
# sensor formats (realised by the lens)
# ---------------------------------------------------------------------------
def format_size(size, sensor_format="circular"):
    """``(W, H)``: a pair as given, a single N as the format's frame N wide."""
    if isinstance(size, (tuple, list)):
        return int(size[0]), int(size[1])
    n = int(size)
    if sensor_format == "cropped":
        return n, max(1, round(n * CROPPED_ASPECT[1] / CROPPED_ASPECT[0]))
    if sensor_format == "fullframe":
        return n, max(1, round(n * FULLFRAME_ASPECT[1] / FULLFRAME_ASPECT[0]))
    return n, n


def format_radius(image_size, sensor_format) -> float:
    """The image circle's radius (px) of ``sensor_format`` on a ``(W, H)`` frame."""
    w, h = image_size
    if sensor_format == "cropped":
        return CROPPED_R_PER_HEIGHT * h
    if sensor_format == "tight":
        return TIGHT_R_PER_HALF_SIDE * min(w, h) / 2.0
    if sensor_format == "overfill":
        return OVERFILL_R_PER_HALF_SIDE * min(w, h) / 2.0
    if sensor_format == "fullframe":
        return FULLFRAME_R_PER_HALF_DIAGONAL * math.hypot(w, h) / 2.0
    if sensor_format == "circular":
        return fill_radius(image_size)
    raise UsageError(f"unknown sensor format {sensor_format!r}; valid: {', '.join(SENSOR_FORMATS)}")


def format_lens(model: str, size, fov_deg: float, sensor_format="circular"):
    """The preset lens of ``model`` for ``sensor_format`` (``circular``: exactly :func:`core.lens.preset`)."""
    wh = format_size(size, sensor_format)
    if sensor_format == "circular":
        return L.preset(model, image_size=wh, fov_deg=fov_deg)
    return L.MODELS[model].preset(wh, fov_deg, None, R=format_radius(wh, sensor_format))


def check_format(lens, sensor_format):
    """UsageError unless ``lens``'s image circle is ``sensor_format``'s (cropped / fullframe)."""
    if sensor_format == "circular":
        return
    want = format_radius(lens.image_size, sensor_format)
    got = lens.image_circle()[2]
    if abs(got - want) > 1e-6 * want:
        raise UsageError(f"the lens's image circle (R = {got:.3f} px) is not the {sensor_format} format's "
                         f"{FORMAT_RULES[sensor_format]} = {want:.3f} px; build it with scenes.effects.format_lens")


# ---------------------------------------------------------------------------
# per-pixel geometry
# ---------------------------------------------------------------------------
def field_angle(rays, theta_max) -> np.ndarray:
    """Field angle (rad) of every pixel's truth ray; ``theta_max`` where a pixel has none."""
    th = np.arctan2(np.hypot(rays[..., 0], rays[..., 1]), rays[..., 2]).astype(np.float64)
    return np.where(np.isfinite(th), np.minimum(th, theta_max), theta_max)


def radius_azimuth(shape, centre):
    """Distance (px) and azimuth (rad, atan2(y, x)) of every pixel centre from ``centre``."""
    h, w = shape[:2]
    y, x = np.mgrid[0:h, 0:w].astype(np.float64)
    dx, dy = x - centre[0], y - centre[1]
    return np.hypot(dx, dy), np.arctan2(dy, dx)


# ---------------------------------------------------------------------------
# optics
# ---------------------------------------------------------------------------
def _gauss(img, sigma):
    import cv2
    if sigma <= 0:
        return img.astype(np.float32, copy=True)
    return cv2.GaussianBlur(img, (0, 0), sigmaX=float(sigma), sigmaY=float(sigma), borderType=cv2.BORDER_REFLECT)


def field_blur(img, theta, theta_max, sigma_centre, sigma_rim):
    """Gaussian blur whose sigma (px) is ``sigma_centre + (sigma_rim - sigma_centre) theta / theta_max``.

    A stack of uniform blurs at most :data:`BLUR_STEP` px apart blended per pixel
    (linear weights in sigma): a loop over a few levels, never over pixels.
    """
    img = np.asarray(img, np.float32)
    sig = sigma_centre + (sigma_rim - sigma_centre) * np.clip(theta / theta_max, 0.0, 1.0)
    lo, hi = min(sigma_centre, sigma_rim), max(sigma_centre, sigma_rim)
    n = max(2, math.ceil((hi - lo) / BLUR_STEP) + 1)
    levels = np.linspace(lo, hi, n)
    pos = (sig - lo) / (levels[1] - levels[0]) if hi > lo else np.zeros_like(sig)
    out = np.zeros_like(img)
    for k, s in enumerate(levels):
        wgt = np.clip(1.0 - np.abs(pos - k), 0.0, 1.0).astype(np.float32)
        if np.any(wgt > 0):
            b = _gauss(img, s)
            out += (wgt[..., None] if img.ndim == 3 else wgt) * b
    return out


def chromatic_aberration(img, centre, scale):
    """Lateral chromatic aberration: the red image scaled by ``1 + scale``, the blue by ``1 - scale``
    about ``centre`` (bilinear resampling); green (the truth's channel) unchanged."""
    import cv2
    img = np.asarray(img, np.float32)
    h, w = img.shape[:2]
    y, x = np.mgrid[0:h, 0:w].astype(np.float32)
    out = img.copy()
    for c, s in ((0, 1.0 + scale), (2, 1.0 - scale)):
        mx = (centre[0] + (x - centre[0]) / s).astype(np.float32)
        my = (centre[1] + (y - centre[1]) / s).astype(np.float32)
        out[..., c] = cv2.remap(img[..., c], mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                                borderValue=0.0)
    return out


# ---------------------------------------------------------------------------
# housing
# ---------------------------------------------------------------------------
def rim_mask(r, R, width):
    """Weight of the scene image: 1 inside, 0 outside, a smoothstep over ``max(width, 1)`` px centred on R."""
    t = np.clip((R - r) / max(float(width), 1.0) + 0.5, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def value_noise(shape, cell_px, rng, octaves=4):
    """Seeded smooth noise in about [-1, 1]: random grids of cell ``cell_px``, ``cell_px / 2``, ...
    upsampled bicubically and summed with weights 1/2^k."""
    import cv2
    h, w = shape[:2]
    acc = np.zeros((h, w), np.float32)
    norm = 0.0
    for k in range(octaves):
        c = max(2.0, cell_px / 2 ** k)
        gh, gw = math.ceil(h / c) + 2, math.ceil(w / c) + 2
        g = rng.uniform(-1.0, 1.0, (gh, gw)).astype(np.float32)
        acc += cv2.resize(g, (round(gw * c), round(gh * c)), interpolation=cv2.INTER_CUBIC)[:h, :w] / 2 ** k
        norm += 1.0 / 2 ** k
    return acc / norm


def housing_image(shape, centre, R, kind, seed):
    """The housing's radiance ``(H, W)``: 0 (black), a lit grey barrel (grey), the same barrel at
    ``BRIGHT_HOUSING_LEVEL`` (bright: brighter than most of the scene next to the rim), or grey x
    texture (textured).

    grey: ``HOUSING_LEVEL (1 + 0.4 cos(phi - phi0)) exp(-(r - R) / R)``, ``phi0`` seeded;
    textured: that times ``1 + 0.35 n + 0.15 cos(2 pi (r - R) / p)`` with ``n`` seeded value
    noise (cells R / 6) and rings of period ``p = max(3, R / 25)`` px.
    """
    h, w = shape[:2]
    if kind == "black":
        return np.zeros((h, w), np.float32)
    rng = np.random.default_rng(seed + HOUSING_SEED)
    phi0 = rng.uniform(0.0, 2 * np.pi)
    r, phi = radius_azimuth(shape, centre)
    level = BRIGHT_HOUSING_LEVEL if kind == "bright" else HOUSING_LEVEL
    out = level * (1.0 + 0.4 * np.cos(phi - phi0)) * np.exp(-np.maximum(r - R, 0.0) / R)
    if kind == "textured":
        n = value_noise(shape, R / 6.0, rng)
        rings = np.cos(2 * np.pi * (r - R) / max(3.0, R / 25.0))
        out = out * np.clip(1.0 + 0.35 * n + 0.15 * rings, 0.0, None)
    return out.astype(np.float32)


def reflection_ring(shape, centre, R, rim_width, amplitude, seed):
    """A bright arc just outside the circle: ``A exp(-d^2 / 2 s^2) ((1 + cos(phi - phi1)) / 2)^2`` at
    ``R + max(rim_width / 2, 1) + 2 s`` with ``s = max(1, R / 100)`` px, ``phi1`` seeded."""
    rng = np.random.default_rng(seed + HOUSING_SEED + 1)
    phi1 = rng.uniform(0.0, 2 * np.pi)
    r, phi = radius_azimuth(shape, centre)
    s = max(1.0, R / 100.0)
    d = r - (R + max(rim_width / 2.0, 1.0) + 2 * s)
    return (amplitude * np.exp(-0.5 * (d / s) ** 2) * (0.5 + 0.5 * np.cos(phi - phi1)) ** 2).astype(np.float32)


def housing(img, centre, R, kind, rim_width, reflection, seed):
    """The scene image blended into the housing across the rim, plus the reflection ring."""
    if kind == "black" and rim_width <= 0 and reflection <= 0:
        return img
    r, _ = radius_azimuth(img.shape, centre)
    m = rim_mask(r, R, rim_width).astype(np.float32)
    out = img * m[..., None] if rim_width > 0 else img.copy()
    hous = housing_image(img.shape, centre, R, kind, seed)
    if reflection > 0:
        hous = hous + reflection_ring(img.shape, centre, R, rim_width, reflection, seed)
    return out + ((1.0 - m) * hous)[..., None]


# ---------------------------------------------------------------------------
# sensor
# ---------------------------------------------------------------------------
def sensor_noise(img, full_well, shot, read_noise, seed):
    """Poisson shot noise (``full_well`` electrons at value 1) and Gaussian read noise (electrons)."""
    rng = np.random.default_rng(seed + NOISE_SEED)
    e = np.maximum(img, 0.0).astype(np.float64) * full_well
    if shot:
        e = rng.poisson(e).astype(np.float64)
    if read_noise > 0:
        e = e + rng.normal(0.0, read_noise, e.shape)
    return (e / full_well).astype(np.float32)


def quantise(img, bits):
    q = float(2 ** bits - 1)
    return (np.round(np.clip(img, 0.0, 1.0) * q) / q).astype(np.float32)


def jpeg_roundtrip(img, quality):
    """``(decoded float RGB in [0, 1], encoded bytes)`` of the 8-bit image at JPEG ``quality``."""
    import cv2
    u8 = np.round(np.clip(img, 0.0, 1.0) * 255.0).astype(np.uint8)
    ok, buf = cv2.imencode(".jpg", np.ascontiguousarray(u8[..., ::-1]), [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise OSError("JPEG encoding failed")
    dec = cv2.imdecode(buf, cv2.IMREAD_COLOR)[..., ::-1]
    return (dec.astype(np.float32) / 255.0), buf.tobytes()


# ---------------------------------------------------------------------------
# the stages scenes.render._postprocess runs around vignetting and the old noise
# ---------------------------------------------------------------------------
def optics(img, rays, lens, effects):
    """Stage 1: field-dependent blur, then chromatic aberration."""
    e = full(effects)
    out = img
    if e["blur"] is not None:
        out = field_blur(out, field_angle(rays, lens.theta_max), lens.theta_max, *e["blur"])
    if e["chromatic"]:
        out = chromatic_aberration(out, lens.principal_point, e["chromatic"])
    return out


def front(img, lens, effects, seed):
    """Stages 3-5: housing, exposure, shot and read noise."""
    e = full(effects)
    R = lens.image_circle()[2]
    out = housing(img, lens.principal_point, R, e["housing"], e["rim_width"], e["reflection"], seed)
    if e["exposure"] != 1.0:
        out = out * np.float32(e["exposure"])
    if e["shot_noise"] or e["read_noise"] > 0:
        out = sensor_noise(out, e["full_well"], e["shot_noise"], e["read_noise"], seed)
    return out


def back(img, effects):
    """Stages 6-8: clip, quantise, JPEG.  Returns ``(image, png_bits, jpeg_bytes or None)``."""
    e = full(effects)
    out = np.clip(img, 0.0, 1.0).astype(np.float32)
    if e["jpeg"] is not None:
        dec, buf = jpeg_roundtrip(out, e["jpeg"])
        return dec, 8, buf
    if e["bits"] == 8:
        return quantise(out, 8), 8, None
    return out, 16, None


def describe(effects, lens, settings) -> dict:
    """``truth.json["render"]["effects"]``: every effect's value, the order applied, and what the files hold."""
    e = full(effects)
    order = [name for name, on in (
        ("blur", e["blur"] is not None), ("chromatic", bool(e["chromatic"])),
        ("vignetting", settings["vignetting"] > 0),
        ("housing", e["housing"] != "black" or e["rim_width"] > 0 or e["reflection"] > 0),
        ("exposure", e["exposure"] != 1.0), ("shot_noise", e["shot_noise"]), ("read_noise", e["read_noise"] > 0),
        ("noise", settings["noise"] > 0), ("clip", True), ("quantise", e["bits"] == 8 or e["jpeg"] is not None),
        ("jpeg", e["jpeg"] is not None)) if on]
    R = lens.image_circle()[2]
    d = {"params": e, "order": order,
         "sensor_format": {"name": e["sensor_format"], "rule": FORMAT_RULES[e["sensor_format"]],
                           "circle_radius_px": float(R), "image_size": list(lens.image_size)},
         "png_bits": 8 if (e["bits"] == 8 or e["jpeg"] is not None) else 16,
         "seeds": {"housing": settings["seed"] + HOUSING_SEED, "sensor_noise": settings["seed"] + NOISE_SEED}}
    if e["housing"] != "black":
        d["housing_level"] = BRIGHT_HOUSING_LEVEL if e["housing"] == "bright" else HOUSING_LEVEL
    if e["blur"] is not None:
        d["blur_sigma_px"] = {"centre": e["blur"][0], "rim": e["blur"][1], "law": "linear in theta / theta_max"}
    if e["chromatic"]:
        d["truth_channel"] = "green (red scaled by 1 + chromatic, blue by 1 - chromatic about the principal point)"
    if e["jpeg"] is not None:
        d["image_png"] = f"the decoded 8-bit pixels of image.jpg (JPEG quality {e['jpeg']})"
    elif d["png_bits"] == 8:
        d["image_png"] = "8-bit quantised pixels"
    d["image_exr"] = "the same pixels as image.png, as float" if d["png_bits"] == 8 else \
        "the float image after every effect, before the 16-bit quantisation"
    return d
