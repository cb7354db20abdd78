"""Image files: the one reader and writer of the project's images (renders, photos, corrected outputs).

Reading (:func:`read_image`): OpenCV decodes PNG, JPEG, TIFF and the rest of
:data:`READ_EXTS`; OpenEXR goes through Mitsuba's own ``Bitmap``, the writer of
the renders' ``image.exr`` (OpenCV's wheels have no usable EXR codec).  A file
that is missing, not an image or cut short is a :class:`UsageError` of one
line: libjpeg decodes a truncated JPEG into a half-grey image and only warns
("Premature end of JPEG file"), so the decoders' messages on file descriptor 2
are captured, kept off the terminal and read: a premature end is refused.

Writing (:func:`check_writable`, :func:`write_image`): the extension is checked
against :data:`WRITE_DEPTHS` and the folder created before any work; data the
format cannot hold is converted to a depth it holds (:func:`to_depth`, with a
note saying so); a file is written under a temporary name and renamed, so no
half-written image is ever left under its own name.

It sits in ``scenes`` because the Mitsuba door is here (:func:`scenes.plugin.mitsuba_for_files`).
"""
from __future__ import annotations

import contextlib
import os
import re
import sys
import tempfile
import threading

import cv2
import numpy as np

from core.errors import UsageError
from scenes.plugin import mitsuba_for_files

#: extensions written and read back by :func:`write_image` / :func:`read_image`, and the dtypes each keeps
#: (the first is the deepest; other data is converted to it); every one is tested (tests/test_cli_review.py)
WRITE_DEPTHS = {
    ".png": ("uint16", "uint8"), ".tif": ("float32", "uint16", "uint8"), ".tiff": ("float32", "uint16", "uint8"),
    ".exr": ("float32",), ".jpg": ("uint8",), ".jpeg": ("uint8",), ".jpe": ("uint8",), ".bmp": ("uint8",),
    ".webp": ("uint8",), ".hdr": ("float32",), ".pic": ("float32",), ".pfm": ("float32",),
    ".ppm": ("uint16", "uint8"),
}
#: extensions read as still images (one image, or the members of a folder or glob); each is tested
READ_EXTS = tuple(WRITE_DEPTHS) + (".dib", ".pnm", ".pgm", ".jp2", ".sr", ".ras")
#: the formats in words, for the commands' help
FORMATS_TEXT = "PNG (8/16-bit), JPEG, TIFF (8/16-bit, float), OpenEXR (float), BMP, WebP, HDR, PFM, PNM, JPEG 2000"

_EXR_MAGIC = b"\x76\x2f\x31\x01"
_PREMATURE = re.compile(r"premature end", re.IGNORECASE)


def _ext(path) -> str:
    return os.path.splitext(os.fspath(path))[1].lower()


_FD2 = threading.Lock()     # one redirection of descriptor 2 at a time: threads reading images take turns


@contextlib.contextmanager
def _fd2_captured():
    """Capture what C libraries write to file descriptor 2 meanwhile (libjpeg's, libpng's, OpenCV's
    and Mitsuba's messages); yields a list that holds the text afterwards.  Descriptor 2 belongs to the
    process: what another thread writes to stderr meanwhile is captured too (and dropped)."""
    text = []
    with _FD2:
        try:
            sys.stderr.flush()
            saved = os.dup(2)
        except (OSError, ValueError):       # no descriptor 2: nothing to keep off it
            yield text
            return
        with tempfile.TemporaryFile() as tmp:
            os.dup2(tmp.fileno(), 2)
            try:
                yield text
            finally:
                os.dup2(saved, 2)
                os.close(saved)
                tmp.seek(0)
                text.append(tmp.read().decode("utf-8", "replace"))


_LOG_PREFIX = re.compile(r"^\[\s*(?:WARN|ERROR|INFO)[^\]]*\]\s*(?:global\s+\S+\s+)?")
_CV_ERROR = re.compile(r"error: \(-?\d+:[^)]*\)\s*(.*?)(?: in function .*)?$")


def _last_line(text: str) -> str:
    """The decoder's last message, without OpenCV's log prefix and source location."""
    lines = [ln.strip() for ln in text.strip().splitlines() if ln.strip()]
    if not lines:
        return ""
    ln = _LOG_PREFIX.sub("", lines[-1])
    m = _CV_ERROR.search(ln)
    return (m.group(1) if m else ln).strip()


def _read_exr(path):
    mi = mitsuba_for_files()
    with _fd2_captured():
        try:
            a = np.array(mi.Bitmap(path), copy=True)
        except RuntimeError as e:   # from the EXR library: truncated or damaged
            a, err = None, _last_line(str(e)) or type(e).__name__
    if a is None:
        raise UsageError(f"cannot read image {path}: not a readable OpenEXR file (truncated or damaged: "
                         f"{err})") from None
    if a.ndim == 3 and a.shape[2] == 1:
        a = a[..., 0]
    if a.ndim == 3 and a.shape[2] in (3, 4):          # Bitmap's RGB(A) -> the project's BGR(A)
        a = np.ascontiguousarray(a[..., [2, 1, 0, 3][:a.shape[2]]])
    return a.astype(np.float32, copy=False)


def read_image(path) -> np.ndarray:
    """The image in ``path`` as OpenCV would give it: BGR(A) or grey, its own depth (EXR: float32).

    Raises
    ------
    UsageError
        One line: no such file; not an image of :data:`READ_EXTS`; cut short (a truncated JPEG, PNG,
        EXR, ...), with the decoder's own message; the decoders' output never reaches stderr.
    """
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise UsageError(f"cannot read image {path}: no such file")
    try:
        with open(path, "rb") as fh:
            magic = fh.read(4)
    except OSError as e:
        raise UsageError(f"cannot read image {path}: {e.strerror}") from None
    if not magic:
        raise UsageError(f"cannot read image {path}: the file is empty")
    if magic == _EXR_MAGIC:
        return _read_exr(path)
    with _fd2_captured() as said:
        img = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    said = said[0] if said else ""
    if img is None or img.size == 0:
        why = _last_line(said)
        raise UsageError(f"cannot read image {path}: not an image OpenCV can decode"
                         + (f", or truncated or damaged: {why}" if why else ""))
    if _PREMATURE.search(said):
        raise UsageError(f"cannot read image {path}: the file ends early (truncated: {_last_line(said)})")
    return img


# -- writing ----------------------------------------------------------------------------------


def extensions_text() -> str:
    """The writable extensions, for messages."""
    return " ".join(WRITE_DEPTHS)


def check_writable(path, what="--out", create=True) -> None:
    """Refuse an output before any work: an extension :func:`write_image` cannot write, or a folder
    that cannot be made or written; the folder is created when ``create`` (a first pass over several
    outputs checks them all with ``create=False``, so that a refusal leaves nothing behind)."""
    path = os.fspath(path)
    ext = _ext(path)
    if ext not in WRITE_DEPTHS:
        raise UsageError(f"{what} {path}: cannot write images with extension {ext or '(none)'!r}; "
                         f"image extensions: {extensions_text()}")
    make_folder(os.path.dirname(path) or ".", what, path, create)


def make_folder(folder, what="--out", path=None, create=True) -> None:
    """Create ``folder`` (and its parents) if missing; one line saying which part is in the way otherwise
    (a file, a folder without write permission).  ``create=False`` checks without creating."""
    folder = os.path.abspath(os.fspath(folder))
    name = f"{what} {path if path is not None else folder}"
    top = folder
    while not os.path.exists(top):                 # the nearest part that exists decides
        top = os.path.dirname(top)
    if not os.path.isdir(top):
        raise UsageError(f"{name}: {top} exists and is not a folder")
    if not os.access(top, os.W_OK | os.X_OK):
        raise UsageError(f"{name}: folder {top} is not writable")
    if create:
        try:
            os.makedirs(folder, exist_ok=True)
        except OSError as e:
            raise UsageError(f"{name}: cannot create folder {folder}: {e.strerror}") from None


def to_depth(img, depths) -> tuple[np.ndarray, str | None]:
    """``img`` in a dtype of ``depths`` (names, deepest first): unchanged if it has one, else converted to
    the first, integers scaled by their range (uint16 -> uint8: /257 rounded), floats clipped to [0, 1].
    Returns the array and a note naming the conversion (None when unchanged)."""
    a = np.asarray(img)
    have = a.dtype.name
    if have in depths:
        return a, None
    want = np.dtype(depths[0])
    if a.dtype.kind not in "uif":
        raise UsageError(f"cannot write {have} images")
    if a.dtype.kind in "ui":
        full = float(np.iinfo(a.dtype).max)
        if want.kind == "f":
            out = (a.astype(np.float32) / np.float32(full))
        elif a.dtype.kind == "u":
            out = cv2.convertScaleAbs(a, alpha=np.iinfo(want).max / full) if want == np.uint8 else \
                np.round(a.astype(np.float64) * (np.iinfo(want).max / full)).astype(want)
        else:
            out = np.round(np.clip(a.astype(np.float64), 0, None) * (np.iinfo(want).max / full)).astype(want)
    else:
        if want.kind == "f":
            out = a.astype(want)
        else:
            out = np.round(np.clip(np.nan_to_num(a, nan=0.0), 0.0, 1.0) * float(np.iinfo(want).max)).astype(want)
    clip = " (clipped to [0, 1])" if a.dtype.kind == "f" else ""
    return out, f"{have} data{clip} written as {want.name}, the deepest it holds"


def write_image(path, img) -> str | None:
    """Write ``img`` (BGR(A) or grey) to ``path`` in the format of its extension, converted with
    :func:`to_depth` where the format needs it; atomically (a temporary name, then renamed).
    Returns the conversion note, or None."""
    path = os.fspath(path)
    check_writable(path)
    ext = _ext(path)
    a, note = to_depth(img, WRITE_DEPTHS[ext])
    folder, base = os.path.split(path)
    tmp = os.path.join(folder, f".{base}.part{os.getpid()}{ext}")
    try:
        if ext == ".exr":
            _write_exr(tmp, a)
        else:
            err = ""
            with _fd2_captured() as said:
                try:
                    ok = cv2.imwrite(tmp, a)
                except cv2.error as e:
                    ok, err = False, str(e)
            if not ok:
                why = _last_line(err or (said[0] if said else ""))
                raise UsageError(f"cannot write {path}: {a.shape[2] if a.ndim == 3 else 1}-channel {a.dtype.name} "
                                 f"data to {ext}" + (f" ({why})" if why else ""))
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return note


def _write_exr(path, a):
    mi = mitsuba_for_files()
    if a.ndim == 3 and a.shape[2] in (3, 4):
        a = a[..., [2, 1, 0, 3][:a.shape[2]]]
    try:
        mi.Bitmap(np.ascontiguousarray(a, dtype=np.float32)).write(path)
    except Exception as e:
        raise UsageError(f"cannot write {path}: {_last_line(str(e)) or type(e).__name__}") from None
