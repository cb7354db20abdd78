"""``calibrate`` says what it is doing: each step's name goes to the progress callback (the command shows it
on stderr, on a terminal only)."""
from __future__ import annotations

import io

from core import lens
from harness.cli.calibrate import progress_line
from solvers import pipeline
from tests.synth import synth_room


def test_the_steps_are_reported_in_order():
    m = lens.preset("equisolid", (256, 256), 185.0)
    steps = []
    pipeline.calibrate(synth_room(m, noise=2.0, seed=0).image, solver="equisolid+manhattan",
                       max_points_per_curve=40, progress=steps.append)
    want = ["image circle", "lines of 1 photo", "checkerboards", "fit equisolid+manhattan", "uncertainty"]
    assert [s for s in steps if s in want] == want, steps
    assert steps.index("fit equisolid+manhattan") < steps.index("uncertainty")


def test_no_progress_line_off_a_terminal(monkeypatch):
    monkeypatch.setattr("sys.stderr", io.StringIO())
    note, close = progress_line(True)
    assert note is None
    close()
