"""Automatic extraction of the images of straight 3D lines from a fisheye image.

Pipeline (:func:`extract_curves`), vectorised except the loops over curves,
one module per stage:

1. **Points** (:mod:`.points`: :func:`ridge_points_multiscale`,
   :func:`edge_points`): sub-pixel centre lines of thin dark or bright lines
   (Steger's ridge at a few scales) or step edges.  ``mode="auto"`` runs a
   first pass of both at half resolution and keeps ridges unless edges give
   far more straight length (:func:`choose_mode`).
2. **Linking** (:mod:`.chains`: :func:`link_points`): neighbouring points into
   ordered chains, cut at branches and loops, ends next to junctions trimmed.
3. **Straightness** (:func:`split_curves`): with a lens guess every chain is
   mapped to rays and split, Douglas-Peucker style on the sphere, until each
   piece lies on one great circle within ``split_tol_px`` (as an angle).
4. **Merging** (:func:`merge_curves`): pieces of one line broken at crossings
   are joined end to end across short gaps.
5. **Second pass** (:mod:`.pipeline`): :func:`straighten_lens` (a
   two-parameter radial lens fitted to make the first pass's curves great
   circles) replaces the guess and steps 3-4 are redone with tight tolerances.
6. **Families** (:mod:`.families`: :func:`group_families`): curves grouped by
   the vanishing direction their great circles' poles are orthogonal to
   (sequential RANSAC; -1: none).

Short curves, closed curves and short curves in no family are dropped.  The
first lens guess (:func:`lens_guess`) is equidistant from the image circle and
a nominal FOV; :func:`refine_with_lens` redoes steps 3, 4 and 6 with a fitted
lens.  :func:`draw_curves` (:mod:`.drawing`) draws a curve set over its image.

The pipeline's entry points are attributes of this package
(``solvers.extract.extract_curves``), so that callers that go through the
package (``solvers.registry``) can be monkeypatched by tests.
"""
from solvers.extract.chains import (
           arc_length,
           great_circle,
           is_closed,
           link_points,
           merge_curves,
           pixel_rays,
           split_curves,
)
from solvers.extract.drawing import draw_curves
from solvers.extract.families import curve_poles, group_families
from solvers.extract.pipeline import (
           ExtractOptions,
           choose_mode,
           extract_curves,
           lens_guess,
           px_angle_deg,
           refine_with_lens,
           straighten_lens,
)
from solvers.extract.points import Points, edge_points, ridge_points, ridge_points_multiscale

__all__ = ["ExtractOptions", "Points", "arc_length", "choose_mode", "curve_poles", "draw_curves", "edge_points", "extract_curves",
           "great_circle", "group_families", "is_closed", "lens_guess", "link_points", "merge_curves",
           "pixel_rays", "px_angle_deg", "refine_with_lens", "ridge_points", "ridge_points_multiscale",
           "split_curves", "straighten_lens"]
