"""python -m wedge_env.training.diagram draws the README's coordinate diagram."""

from __future__ import annotations

from wedge_env.training.diagram import Args, main


def test_diagram_is_a_png(tmp_path):
    path = main(Args(out=tmp_path))
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
