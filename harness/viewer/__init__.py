"""The live viewer (``python -m harness view``): a local web page over the project's own correction.

* :mod:`.session` — everything the page shows, computed by the project's code:
  the input's frames (:class:`Source`), the view a request names
  (:func:`view_of`, through ``correction.view_at_scale``), the corrected
  frame of each method (``correction.correct``), the overlays (local scale
  from ``correction.magnification``, the view's footprint and the image
  circle from the lens, the stated uncertainty of a ``calibrate`` lens) and
  the measures (``metrics.mosaic``, ``metrics.flicker`` over a short pan).
  No lens math lives in the page.
* :mod:`.server` — the Starlette app on uvicorn: its own static page and one
  WebSocket; requests coalesce (the latest wins), work runs in threads.
* ``static/`` — the page (HTML, CSS, one script; no build step).
"""
