"""Test-suite configuration: the fast/slow split.

``pytest -m "not slow"`` runs the fast part (unit tests, numerics, the
conformance suite, one-line errors; under a minute once the kernel
specialisations are in numba's disk cache); ``pytest`` runs everything (CI).

A test is slow if it runs whole commands end to end (every packaged scenario,
bench, reproduce, sweeps and tunes that are killed and resumed): those are
listed here, by module and function, so the split lives in one place; a test
file may also mark its own tests ``@pytest.mark.slow``.
"""

from __future__ import annotations

import pytest

SLOW = {
    "test_bench.py": {"test_bench_quick"},
    "test_cli.py": {"test_every_packaged_scenario_runs", "test_failed_run_keeps_the_previous_results",
                    "test_good_rerun_replaces_the_folder_whole"},
    "test_figures.py": {"test_all_36_figures"},
    "test_physical.py": {"*"},
    "test_reproduce.py": {"*"},
    "test_sweep.py": {"test_killed_sweep_resumes_to_the_same_results",
                      "test_small_sweep_writes_results_and_map",
                      "test_monte_carlo_rows_hold_the_draws"},
    "test_tune.py": {"test_bad_input_is_one_line_and_exit_2",
                     "test_killed_tune_resumes_to_the_uninterrupted_result",
                     "test_run_takes_the_gains_file_and_reproduces_the_cost",
                     "test_tune_is_deterministic_in_its_seed", "test_nsga2_writes_the_front",
                     "test_tuned_c2_finding_is_measured"},
}


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: end-to-end runs of whole commands "
                                       "(deselect with -m 'not slow')")


def pytest_collection_modifyitems(config, items):
    for item in items:
        names = SLOW.get(item.path.name, ())
        if "*" in names or item.originalname in names:
            item.add_marker(pytest.mark.slow)
