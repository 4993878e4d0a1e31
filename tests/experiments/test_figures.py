"""The report's figures from figure data (no physics)."""

from __future__ import annotations

import matplotlib.axes
import numpy as np
import synthetic

from naogait.experiments import figures


def test_filmstrip_takes_frames_at_12_hz_from_the_event(tmp_path):
    # Frame k of the synthetic video has grey level 7k mod 256: the strip's frames tell which
    # video frames were taken (30 fps, from 0.1 s before the event, every 1/12 s).
    (tmp_path / "v.mp4").write_bytes(synthetic.tiny_mp4(3.0))
    picked = []
    real_imshow = None

    def spy(self, frame, *args, **kwargs):
        picked.append(float(np.mean(frame)))
        return real_imshow(self, frame, *args, **kwargs)

    real_imshow = matplotlib.axes.Axes.imshow
    matplotlib.axes.Axes.imshow = spy
    try:
        made = figures.filmstrip({"video": "v.mp4", "event": 1.0}, tmp_path / "s.png", tmp_path,
                                 "strip")  # fmt: skip
    finally:
        matplotlib.axes.Axes.imshow = real_imshow
    assert made is not None and made.exists()
    # A trial that fell (and stopped) before the event has no frames to show.
    assert figures.filmstrip({"video": "v.mp4", "event": 10.0}, tmp_path / "late.png",
                             tmp_path, "strip") is None  # fmt: skip
    expected = [(7 * round((0.9 + k / 12.0) * 30)) % 256 for k in range(figures.FILMSTRIP_FRAMES)]
    np.testing.assert_allclose(picked, expected, atol=3)
