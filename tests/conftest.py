"""Test-suite configuration: the fast/slow split.

``pytest -m "not slow"`` runs the fast part (unit tests, numerics, the
conformance suite, one-line errors; under a minute once the kernel
specialisations are in numba's disk cache); ``pytest`` runs everything (CI).

A test is slow if it runs whole commands end to end (every packaged scenario,
bench, reproduce, sweeps and tunes that are killed and resumed, several
processes of the console script in a row): those are
listed here, by module and function, so the split lives in one place; a test
file may also mark its own tests ``@pytest.mark.slow``.
"""

from __future__ import annotations

import pytest

SLOW = {
    "test_bench.py": {"test_bench_quick"},
    "test_cli.py": {"test_every_packaged_scenario_runs", "test_failed_run_keeps_the_previous_results",
                    "test_good_rerun_replaces_the_folder_whole"},
    "test_figures.py": {"test_all_36_figures", "test_missing_physical_mode_and_scenarios"},
    "test_inputs.py": {"test_user_text_in_errors_is_quoted_as_given"},
    "test_outputs.py": {"test_out_above_the_default_runs_is_refused",
                        "test_sweep_keeps_a_users_file_and_resumes",
                        "test_stale_temporaries_of_a_dead_process_are_removed",
                        "test_second_tune_with_another_seed_fails_and_the_first_stays_whole",
                        "test_sweep_default_output_stays_under_quadsmc_out",
                        "test_a_user_file_where_a_result_would_go_is_refused",
                        "test_user_files_in_a_run_folder_survive_reruns",
                        "test_second_writer_fails_at_once_and_nothing_is_lost",
                        "test_scenario_name_cannot_send_the_default_output_elsewhere"},
    "test_tune_checkpoint.py": {"test_written_gains_are_never_worse_than_the_start",
                                "test_a_planted_pickle_checkpoint_runs_nothing"},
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
