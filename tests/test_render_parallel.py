"""One video drawn by several processes (festvis.render.parallel): the same bytes as by
one, whoever draws which frame, also when a helper dies on the way."""

from __future__ import annotations

import os

import numpy as np
import pytest

from festvis.render import RenderOptions, render_animation
from festvis.render import parallel as par
from festvis.render.video import EncoderSettings

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

ENCODER = EncoderSettings(threads=1)  # reproducible bytes
OPTIONS = RenderOptions(size=(160, 120))


@pytest.fixture(scope="module")
def model():
    from festvis.model import load_model

    return load_model()


def _alpha(model, n: int) -> np.ndarray:
    rng = np.random.default_rng(11)
    return np.asarray(model.viseme_alpha)[rng.integers(0, len(model.viseme_alpha), n)]


def _video(model, alpha, path, processes):
    render_animation(model, alpha, 25.0, path, options=OPTIONS, encoder=ENCODER, quiet=True,
                     processes=processes)
    return path.read_bytes()


def _count_helper_frames(monkeypatch, *, kill_after=None, draw_ahead: bool = False):
    """Odd chunks are left to the helpers (this process never claims them at their turn,
    nor, unless ``draw_ahead``, while it waits); count the frames that came from a helper
    and the chunks drawn ahead; optionally kill the helpers after some frames."""
    counts = {"helper": 0, "drawn_here": 0, "ahead": 0}
    claim, claim_next, frame = par._Team.claim_for_me, par._Team.claim_next, par._Team.frame

    def claim_for_me(self, chunk):
        return False if chunk % 2 else claim(self, chunk)

    def next_chunk(self):
        got = claim_next(self) if draw_ahead else -1
        counts["ahead"] += got >= 0
        return got

    def counted(self, k, chunk, timeout):
        if kill_after is not None and counts["helper"] == kill_after:
            for helper in self.helpers:
                helper.proc.kill()
                helper.proc.wait()
        got = frame(self, k, chunk, timeout)
        if got is not False:
            counts["helper" if got is not None else "drawn_here"] += 1
        return got

    monkeypatch.setattr(par._Team, "claim_for_me", claim_for_me)
    monkeypatch.setattr(par._Team, "claim_next", next_chunk)
    monkeypatch.setattr(par._Team, "frame", counted)
    return counts


def test_helpers_draw_the_same_bytes(model, tmp_path, monkeypatch):
    alpha = _alpha(model, 5 * par.CHUNK + 3)  # a short last chunk
    alone = _video(model, alpha, tmp_path / "one.mp4", processes=1)
    counts = _count_helper_frames(monkeypatch)
    together = _video(model, alpha, tmp_path / "two.mp4", processes=2)
    assert counts["helper"] >= 2 * par.CHUNK  # the helper drew the odd chunks at least
    assert counts["drawn_here"] == 0
    assert together == alone


def test_this_process_draws_ahead_while_it_waits(model, tmp_path, monkeypatch):
    """While a helper starts (about 1.5 s), this process draws the next chunks ahead
    instead of waiting; the frames still come in order."""
    alpha = _alpha(model, 6 * par.CHUNK)
    alone = _video(model, alpha, tmp_path / "one.mp4", processes=1)
    counts = _count_helper_frames(monkeypatch, draw_ahead=True)
    together = _video(model, alpha, tmp_path / "two.mp4", processes=2)
    assert counts["ahead"] >= 1
    assert together == alone


def test_a_helper_that_dies_leaves_its_frames_to_this_process(model, tmp_path, monkeypatch):
    alpha = _alpha(model, 4 * par.CHUNK)
    alone = _video(model, alpha, tmp_path / "one.mp4", processes=1)
    counts = _count_helper_frames(monkeypatch, kill_after=3)
    together = _video(model, alpha, tmp_path / "two.mp4", processes=2)
    assert counts["helper"] >= 3 and counts["drawn_here"] > 0
    assert together == alone


def test_how_many_helpers(monkeypatch):
    assert par.helper_count(10_000, processes=1) == 0
    assert par.helper_count(10, processes=3) == 2
    assert 0.0 <= par.idle_cores(0.05) <= (os.cpu_count() or 1) + 1e-9
    monkeypatch.setattr(par, "idle_cores", lambda: 1.9)
    assert par.helper_count(par.MIN_FRAMES - 1) == 0  # a short video: this process alone
    assert par.helper_count(par.MIN_FRAMES) == 1  # two idle cores: one helper
    monkeypatch.setattr(par, "idle_cores", lambda: 1.3)
    assert par.helper_count(par.MIN_FRAMES) == 0  # the other core is busy
    monkeypatch.setattr(par, "idle_cores", lambda: 15.8)
    assert par.helper_count(par.MIN_FRAMES) == par.MAX_HELPERS


def test_helper_error_is_a_warning_and_the_frames_still_come(model, tmp_path, monkeypatch):
    """A helper that cannot draw (here: a job it cannot read) reports one line; this
    process draws everything itself."""
    alpha = _alpha(model, 2 * par.CHUNK)
    alone = _video(model, alpha, tmp_path / "one.mp4", processes=1)
    publish = par.SharedFrames.publish

    def junk(self, job):
        length = publish(self, job)
        os.pwrite(self.fd, b"junk", self.job_offset)  # not a pickle
        return length

    monkeypatch.setattr(par.SharedFrames, "publish", junk)
    _count_helper_frames(monkeypatch)
    with pytest.warns(RuntimeWarning, match="render helper 0 failed"):
        together = _video(model, alpha, tmp_path / "two.mp4", processes=2)
    assert together == alone


def test_idle_cores_counts_the_others_work_not_this_process():
    """Between two looks, 150 of 200 ticks were busy, all of them this process's own: both
    cores are idle for a helper; 100 of them another's: one is."""
    then = (0.0, 0, 0, 0.0)
    assert par.idle_between(then, (1.0, 50, 200, 150.0), 2) == pytest.approx(2.0)
    assert par.idle_between(then, (1.0, 50, 200, 50.0), 2) == pytest.approx(1.0)
    assert par.idle_between(then, (1.0, 0, 200, 0.0), 2) == pytest.approx(0.0)
    assert par.idle_between(then, (1.0, 0, 0, 0.0), 2) == 0.0


def test_idle_cores_looks_back_instead_of_sleeping():
    """A look taken at least ``sample_s`` before (at import, or the last call) is used:
    no sleep, which kept both cores idle at the start of every long video."""
    import time

    par.idle_cores(0.05)  # now a recent look exists
    # 0.1 s of this process's own work (by the clock: its CPU time, other threads' too,
    # may run faster than that), which does not count as busy
    end = time.perf_counter() + 0.1
    while time.perf_counter() < end:
        pass
    start = time.perf_counter()
    idle = par.idle_cores(0.05)
    assert time.perf_counter() - start < 0.04
    assert 0.0 <= idle <= (os.cpu_count() or 1) + 1e-9


def test_helpers_start_before_the_job_and_stop_if_it_fails(model, tmp_path, monkeypatch):
    """The helpers are started before the job is made (their start overlaps it); a job
    that cannot be made leaves no helper behind."""
    from festvis.errors import UsageError
    from festvis.render import animate

    teams = []
    start = animate.start_helpers
    monkeypatch.setattr(animate, "start_helpers", lambda *a: teams.append(start(*a)) or teams[-1])

    def no_job(*args):
        assert teams and all(h.proc.poll() is None for h in teams[0].helpers)  # started
        raise UsageError("no job")

    monkeypatch.setattr(animate, "_frame_job", no_job)
    with pytest.raises(UsageError, match="no job"):
        _video(model, _alpha(model, 2 * par.CHUNK), tmp_path / "x.mp4", processes=2)
    assert all(h.proc.returncode is not None for h in teams[0].helpers)  # reaped
    assert not (tmp_path / "x.mp4").exists()
