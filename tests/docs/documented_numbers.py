"""Which test checks which number written in README.md and docs/*.md.

``CHECKED`` maps ``(file, number as written)`` to the test (``path::function``) that
asserts it; :mod:`tests.docs.test_documented_numbers` fails if the number is no longer
in the file, if the test does not exist, or if the test's source does not mention the
number as written. ``SWEPT`` names passages (a file and the start of a Markdown bullet or
paragraph) in which *every* number must be in ``CHECKED`` or in ``DEFINITIONAL``, so that
a number added there without a test fails. Extend both as tests are written.
"""

from __future__ import annotations

_A = "docs/analysis-1dof.md"
_R = "README.md"
_NUM = "tests/onedof/test_analysis_paper_numbers.py"
_FIG = "tests/figures/test_analysis_1dof_numbers.py"
_RATES = "tests/onedof/test_digital_rate_claims.py"

CHECKED: dict[tuple[str, str], str] = {
    (_A, "4.75"): f"{_NUM}::test_transparency_bandwidths",
    (_A, "0.76"): f"{_NUM}::test_transparency_bandwidths",
    (_A, "5.8"): f"{_NUM}::test_transparency_bandwidths",
    (_A, "18"): f"{_NUM}::test_transparency_bandwidths",
    (_A, "0.745"): f"{_NUM}::test_transparency_bandwidths",
    (_A, "1 s"): f"{_NUM}::test_transparency_bandwidths",
    (_A, "7.96"): f"{_NUM}::test_proposed_violation_bands",
    (_A, "24.4"): f"{_NUM}::test_proposed_violation_bands",
    (_A, "1.48"): f"{_NUM}::test_worst_passive_termination_grows_and_hand_damping_removes_it",
    (_A, "1.79"): f"{_NUM}::test_worst_passive_termination_grows_and_hand_damping_removes_it",
    (_A, "240"): f"{_FIG}::test_gain_tradeoff_counts_and_bounds_as_documented",
    (_A, "80"): f"{_FIG}::test_gain_tradeoff_counts_and_bounds_as_documented",
    (_A, "300"): f"{_FIG}::test_gain_tradeoff_counts_and_bounds_as_documented",
    (_A, "161"): f"{_FIG}::test_gain_tradeoff_counts_and_bounds_as_documented",
    (_A, "0.756"): f"{_FIG}::test_gain_tradeoff_counts_and_bounds_as_documented",
    (_A, "0.917"): f"{_FIG}::test_gain_tradeoff_counts_and_bounds_as_documented",
    (_A, "11 258"): f"{_FIG}::test_gain_tradeoff_counts_and_bounds_as_documented",
    (_A, "5.27"): f"{_FIG}::test_slowest_stable_rates_equal_the_oracles_and_the_documented_values",
    (_A, "7.50"): f"{_FIG}::test_slowest_stable_rates_equal_the_oracles_and_the_documented_values",
    (_R, "10 %"): f"{_FIG}::test_no_searched_gain_set_is_absolutely_stable_within_10_percent",
    (_R, "5.3"): f"{_FIG}::test_slowest_stable_rates_equal_the_oracles_and_the_documented_values",
    (_R, "7.5"): f"{_FIG}::test_slowest_stable_rates_equal_the_oracles_and_the_documented_values",
    (_R, "1 s"): f"{_NUM}::test_transparency_bandwidths",
    (_R, "529"): _RATES + "::test_the_readme_dynamic_and_static_stiffness_of_fig3",
    (_R, "714"): _RATES + "::test_the_readme_dynamic_and_static_stiffness_of_fig3",
    (_R, "30 ms"): "tests/docs/test_documented_numbers.py::test_readme_quotes_the_runtime_defaults",
    (_R, "143"): "tests/cli/test_errors_and_outputs.py::test_sigterm_mid_simulation_leaves_nothing",
}

#: Numbers that define rather than report, per file: the dB band of the bandwidth
#: definition ("±3 dB"), a figure's number ("Fig. 3"), the paper's probe frequency
#: ("the paper's 0.5 Hz probe", its input, Sec. III).
DEFINITIONAL: frozenset[tuple[str, str]] = frozenset({
    (_A, "3"),
    (_R, "3"), (_R, "0.5"),
})

#: Passages in which every number must be checked: (file, start of the bullet/paragraph).
SWEPT: tuple[tuple[str, str], ...] = (
    (_A, "* **Transparency bandwidth (±3 dB)"),
    (_R, "* **Not quasi-static.**"),
    (_R, "* **The passivity claim fails.**"),
)
