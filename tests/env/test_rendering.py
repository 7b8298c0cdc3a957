"""The HUD's numbers and scale, and the text overlay keyboard play draws."""

from __future__ import annotations

import numpy as np
import pytest

from wedge_env.rendering import HUD_HEIGHT, _number, _scale_bar_m, overlay_text


@pytest.mark.parametrize(("value", "spec", "text"),
                         [(-0.0, "+5.1f", " +0.0"), (-0.04, "6.1f", "   0.0"),
                          (-0.06, "+5.1f", " -0.1"), (12.34, "+5.1f", "+12.3")])  # fmt: skip
def test_a_number_that_rounds_to_zero_has_no_sign(value, spec, text):
    assert _number(value, spec) == text


def test_the_metre_scale_is_a_round_length_that_fits():
    assert _scale_bar_m(40.0) == 2.0  # 5 m would be 200 px
    assert _scale_bar_m(10.0) == 10.0
    assert _scale_bar_m(500.0) == 1.0  # nothing fits: the shortest


def test_the_overlay_draws_on_a_copy_in_the_top_left_of_the_slope_view():
    pytest.importorskip("pygame")
    frame = np.full((600, 600, 3), 255, dtype=np.uint8)
    out = overlay_text(frame, [("a", "turn left"), ("Esc", "quit")])
    assert (frame == 255).all() and out.shape == frame.shape and out.dtype == np.uint8
    changed = np.argwhere((out != frame).any(axis=2))
    assert changed[:, 0].min() >= HUD_HEIGHT and changed[:, 1].max() < 300
