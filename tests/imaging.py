"""Checks that a rendered figure is a real picture."""

from __future__ import annotations

from pathlib import Path

import matplotlib.image
import numpy as np


def assert_real_png(path: Path, min_size: int = 200) -> None:
    """``path`` decodes as an image of at least ``min_size`` pixels a side with visible
    content: several distinct colours, not a blank canvas."""
    assert path.is_file(), f"{path} was not written"
    image = matplotlib.image.imread(path)
    assert image.ndim == 3 and min(image.shape[:2]) >= min_size, image.shape
    pixels = image[..., :3].reshape(-1, 3)
    assert np.unique(np.round(pixels, 2), axis=0).shape[0] > 10, f"{path} is nearly blank"
    assert np.mean(np.any(pixels < 0.9, axis=1)) > 0.01, f"{path} has almost no ink"
