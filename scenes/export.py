"""Write the scenes as stand-alone Mitsuba XML files (``scenes/<name>.xml``).

The shipped files use the default camera and the equidistant 185 deg lens on a
1024^2 film, 64 spp, ``tent`` + ``stratified``.  Load one with::

    import harness, mitsuba as mi
    from scenes.plugin import register
    register()                      # fisheye sensor + linepattern texture
    scene = mi.load_file("scenes/room.xml")
    image = mi.render(scene, spp=64, seed=0)

The lit scenes (``office``, ``target``) render reproducibly with
``mi.load_file(path, optimize=False)`` (see :data:`scenes.geometry.LOAD_OPTIONS`).

Regenerate after changing a scene: ``python -m scenes.export``.
"""
from __future__ import annotations

import os
import sys

from core import lens as L
from scenes import render as R
from scenes.library import SCENES
from scenes.sensors import fisheye_sensor

HERE = os.path.dirname(os.path.abspath(__file__))


def scene_xml(name, lens=None, size=1024, spp=64, pose=None) -> str:
    """Mitsuba XML text of scene ``name`` seen through ``lens`` (default: equidistant 185 deg)."""
    lens = lens or L.preset("equidistant", image_size=(size, size), fov_deg=185.0)
    sc = R.resolve_scene(name, lens)
    settings = R.render_settings(spp, 0)
    return sc.to_xml(fisheye_sensor(lens, R.resolve_pose(sc, pose), settings))


def main(argv=None) -> int:
    out = (argv or sys.argv[1:] or [HERE])[0]
    for name in SCENES:
        path = os.path.join(out, f"{name}.xml")
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(scene_xml(name))
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
