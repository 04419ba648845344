"""Test-suite settings: hypothesis draws the same examples on every run (``derandomize``),
so a run on a fresh machine is reproducible; ``HYPOTHESIS_PROFILE=explore`` draws new ones."""

from __future__ import annotations

import os

from hypothesis import settings

settings.register_profile("repeatable", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "repeatable"))
