"""Regression suite: the CI-size runs' headline numbers against
``regression.json``.

Each case is the run the scene tests already make (``conftest.py``), so
this costs no simulation of its own.  A quantity fails when it moved
further from its reference value than its tolerance, which is set from
how far the quantity moves between a serial run, 2 OpenMP threads and 2
MPI ranks (``benchmarks/results/regression_scatter.json``) with a floor
at what the quantity resolves (its reason is beside it in the file).  A
change that moves a number on purpose updates the file
(``python tests/regression.py --update``) and says why in its commit.
"""
import pytest

from regression import compare, headline, load_reference

#: case -> the shared fixture that runs it
FIXTURES = {"column": "settled", "wall_active": "active",
            "wall_passive": "passive", "fault_extension": "extension",
            "fault_contraction": "contraction", "slope_steep": "steep",
            "slope_cohesive": "cohesive"}


def summary_of(case, request):
    value = request.getfixturevalue(FIXTURES[case])
    if isinstance(value, dict):
        return value
    return value[1] if isinstance(value[1], dict) else value[0]


@pytest.mark.parametrize("case", [
    pytest.param(c, marks=pytest.mark.shares(FIXTURES[c]))
    for c in sorted(FIXTURES)])
def test_headline_numbers_hold(case, request):
    reference = load_reference()
    values = headline(case, summary_of(case, request))
    bad = compare(case, values, reference)
    assert not bad, "\n".join(bad)


def test_every_reference_has_a_tolerance_and_a_reason():
    ref = load_reference()
    assert set(ref) >= set(FIXTURES)
    for case in FIXTURES:
        for q, r in ref[case]["quantities"].items():
            assert r.get("tol") is not None and r["tol"] >= 0, (case, q)
            assert r.get("why"), (case, q)


def test_a_value_moved_by_twice_its_tolerance_fails():
    """The comparison can fail: every reference value moved by twice its
    tolerance, either way, one at a time, is reported, and by name."""
    ref = load_reference()
    for case in FIXTURES:
        qs = ref[case]["quantities"]
        values = {q: r["value"] for q, r in qs.items()}
        assert compare(case, values, ref) == []
        for q, r in qs.items():
            if r["value"] is None:
                continue
            limit = r["tol"] * abs(r["value"]) if r.get("relative") \
                else r["tol"]
            for sign in (-1.0, 1.0):
                moved = dict(values)
                # (a quantity held exactly, such as a step count: one more)
                step = 2.0 * limit if limit > 0 else 1.0
                moved[q] = r["value"] + sign * step
                bad = compare(case, moved, ref)
                assert len(bad) == 1 and ("%s.%s:" % (case, q)) in bad[0], \
                    (case, q, bad)
