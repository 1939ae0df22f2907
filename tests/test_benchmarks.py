"""The benchmarks' own yardsticks measure what they say they measure.

``benchmarks/lockstep.py`` is the machine's ceiling for a parallel
speed-up (a lock-step job with no overhead); its rate is only a ceiling if
every run does the same, full amount of arithmetic on one thread and on
two.  Each item follows ``v <- a v + b`` for ``K`` = (warm-up + timed
steps) x (multiply-adds per step) iterations, whose closed form is ``c +
(v0 - c) a^K`` with ``c = b / (1 - a)``; the program's checksum (the sum of
all items) must match it to rounding, which one iteration more or less
per item would miss by five times the tolerance.
"""
import math
import os
import subprocess
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "benchmarks"))

import lockstep  # noqa: E402


def _checksum_expected(n, iterations):
    a, b = 0.999999, 1e-6            # the constants of lockstep.c
    c = b / (1.0 - a)
    v0_sum = sum(1.0 + 1e-9 * i for i in range(n))
    return n * c + a ** iterations * (v0_sum - n * c)


@pytest.fixture(scope="module")
def exe():
    try:
        return lockstep.build()
    except RuntimeError as e:           # no C compiler: nothing to measure
        pytest.skip(str(e))


@pytest.mark.parametrize("threads", [1, 2])
def test_lockstep_does_all_its_work_on_any_thread_count(exe, threads,
                                                        monkeypatch):
    monkeypatch.setenv("OMP_NUM_THREADS", str(threads))
    steps, warmup = 5, 1
    res = lockstep.run(scale=1, steps=steps, warmup=warmup, exe=exe)
    n = res["particles"]["total"]
    assert n == lockstep.particles(1) == 5408
    assert res["threads"] == threads
    assert res["loops_per_step"] == len(lockstep.WORK) == 15
    k = (steps + warmup) * sum(lockstep.WORK)
    expected = _checksum_expected(n, k)
    one_iteration = abs(_checksum_expected(n, k + 1) - expected)
    assert one_iteration > 1e-8
    assert abs(res["checksum"] - expected) < 0.2 * one_iteration
    # the rates count what was timed: the timed steps only
    assert res["particle_steps_per_s"] == pytest.approx(
        n * steps / res["timed_s"])
    assert res["step_ms"]["p50"] <= res["step_ms"]["max"]


def test_lockstep_gives_the_same_numbers_on_one_thread_and_two(exe):
    out = []
    for threads in (1, 2):
        env = dict(os.environ, OMP_NUM_THREADS=str(threads))
        p = subprocess.run([exe, "1000", "3", "0", "50,7"], env=env,
                           capture_output=True, text=True, check=True)
        out.append(p.stdout.split('"checksum": ')[1].strip(" }\n"))
    assert out[0] == out[1]            # each item computed alike, bitwise
    assert math.isfinite(float(out[0]))


def test_lockstep_refuses_bad_arguments(exe):
    p = subprocess.run([exe, "0", "3", "0", "5"], capture_output=True,
                       text=True)
    assert p.returncode == 2 and "bad arguments" in p.stderr
