"""Shared fixtures."""

from __future__ import annotations

import pytest
import torch


@pytest.fixture
def one_torch_thread():
    """Tiny tensors on a shared 2-core machine: extra OpenMP threads only spin (10-60x slower)."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


# Property tests draw the same examples on every run and machine (a test result must not depend
# on the run): hypothesis' derandomized profile. `HYPOTHESIS_PROFILE=explore pytest ...` draws
# fresh random examples to look for new counterexamples.
import os  # noqa: E402

from hypothesis import settings  # noqa: E402

settings.register_profile("ci", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
