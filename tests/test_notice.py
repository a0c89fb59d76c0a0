"""`crh_opt.notice.waiting`: one line on stderr for long work, nothing for quick work."""

from __future__ import annotations

import threading

import pytest

from crh_opt import notice


def test_long_work_is_named_once_on_stderr_and_quick_work_is_silent(
        capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(notice, "_said", set())
    done = threading.Event()
    with notice.waiting("compiling the test kernels", after=0.01):
        done.wait(1.0)  # long enough for the timer to fire
    with notice.waiting("compiling the test kernels", after=0.01):
        done.wait(0.2)  # said already: not again
    with notice.waiting("something quick", after=5.0):
        pass
    out, err = capsys.readouterr()
    assert out == ""
    assert err.splitlines() == ["crh-opt: compiling the test kernels ..."]


def test_only_the_first_block_of_a_label_starts_a_timer(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The hot paths wrap every P_k: after the first block a label costs no thread."""
    monkeypatch.setattr(notice, "_said", set())
    started: list[float] = []
    real = threading.Timer

    def counting(interval: float, fn: object) -> threading.Timer:
        started.append(interval)
        return real(interval, fn)  # type: ignore[arg-type]

    monkeypatch.setattr(notice.threading, "Timer", counting)
    for _ in range(50):
        with notice.waiting("a kernel call", after=5.0):
            pass
    assert started == [5.0]
