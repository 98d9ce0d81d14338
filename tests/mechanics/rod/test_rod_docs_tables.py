"""The exact-vs-one-pass tables of docs/rod.md are what compare_one_pass computes."""

from pathlib import Path

import numpy as np
import pytest

from flexteleop.mechanics.rod import Rod, compare_one_pass

DOC = Path(__file__).resolve().parents[3] / "docs" / "rod.md"
K = [3e-4, 3e-4, 3e-4]


def _tables() -> list[np.ndarray]:
    tables, rows = [], []
    for line in DOC.read_text(encoding="utf-8").splitlines():
        if line.startswith("| 0.001 |") or (rows and line.startswith("| ") and "---" not in line):
            rows.append([float(c) for c in line.strip("|").split("|")])
        elif rows:
            tables.append(np.array(rows))
            rows = []
    return tables


@pytest.mark.parametrize("which", [0, 1])
def test_one_pass_tables_match_the_code(which):
    tables = _tables()
    assert len(tables) == 2 and all(t.shape == (7, 7) for t in tables)
    table = tables[which]
    rod, d = [(Rod.straight(0.05, K, 100), [1.0, 0.0, 0.0]),
              (Rod.constant_curvature(0.0427, K, [0.0, 7.5, 0.0], 100), [1.0, 0.0, -1.0])][which]
    alphas = table[:, 0]
    c = compare_one_pass(rod, d, alphas * 3e-4 / rod.length**2)
    computed = np.column_stack([alphas, c.force_magnitude, c.tip_deflection * 1e3,
                                c.tip_distance * 1e3, c.relative_error, c.one_pass_residual,
                                c.exact_iterations])
    np.testing.assert_allclose(computed[:, :6], table[:, :6], rtol=6e-3)
    assert np.all(np.abs(computed[:, 6] - table[:, 6]) <= 2)  # Newton counts
