"""Fuzz every file format festvis reads (issue 18): only FestvisError, memory bounded.

``FUZZ_EXAMPLES`` generated inputs per format (2,000 by default) through hypothesis,
derandomized so CI is repeatable; the address space is limited while they run, so an
input that makes a reader allocate without bound fails here instead of taking the
machine down. ``scripts/fuzz_formats.py`` runs the long version.
"""

from __future__ import annotations

import os
import random
import resource

import pytest
from fuzz_harness import consume, formats
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

EXAMPLES = int(os.environ.get("FUZZ_EXAMPLES", "2000"))
FORMATS = formats()
#: Headroom above what the test process already maps, in bytes.
MEMORY_HEADROOM = 2 * 1024**3


@pytest.fixture(scope="module")
def bounded_memory():
    with open("/proc/self/statm") as fh:
        used = int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    limit = used + MEMORY_HEADROOM
    if hard != resource.RLIM_INFINITY:
        limit = min(limit, hard)
    resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


@pytest.fixture
def work(tmp_path):
    """A scratch folder in memory where there is a tmpfs (the inputs are written there)."""
    import shutil
    import tempfile

    if os.path.isdir("/dev/shm") and os.access("/dev/shm", os.W_OK):
        d = tempfile.mkdtemp(prefix="festvis-fuzz-", dir="/dev/shm")
        yield __import__("pathlib").Path(d)
        shutil.rmtree(d, ignore_errors=True)
    else:
        yield tmp_path


@pytest.mark.parametrize("name", sorted(FORMATS))
def test_generated_inputs_give_only_festvis_errors(name, work, bounded_memory):
    fmt = FORMATS[name]
    outcomes = {"ok": 0, "refused": 0}

    @settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
              suppress_health_check=list(HealthCheck))
    @given(seed=st.integers(0, 2**64 - 1))
    def check(seed):
        # hypothesis picks the seed (repeatably); the generator's own PRNG does the rest,
        # which is far cheaper than drawing every choice through hypothesis
        outcomes[consume(fmt, fmt.generate(random.Random(seed)), work)] += 1

    check()
    assert sum(outcomes.values()) >= min(EXAMPLES, 2000)
    assert outcomes["refused"] > 0  # the generator does reach the errors
    if name != "model-npz":  # and, but for the model (every change breaks it), valid input
        assert outcomes["ok"] > 0
