"""The curated public API: ``import quadsmc`` gives what a notebook needs, and
its runnable example runs."""

import doctest

import quadsmc


def test_public_api_example_runs():
    result = doctest.testmod(quadsmc, verbose=False)
    assert result.attempted >= 4 and result.failed == 0


def test_public_names():
    for name in quadsmc.__all__:
        assert getattr(quadsmc, name) is not None
    assert set(quadsmc.CONTROLLERS) >= {"openloop", "asmc", "smc", "asmc-physical"}
    sc = quadsmc.load_scenario("thesis-nominal", sets=["duration=0.01"])
    assert isinstance(sc, quadsmc.Scenario)
    (r,) = quadsmc.simulate(sc)
    assert isinstance(r, quadsmc.SimResult) and r.status == "finished"
