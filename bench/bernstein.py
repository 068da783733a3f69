"""Speed of the Bernstein library: ``python bench/bernstein.py``.

Writes ``bench/results/bernstein.json``: median, min and max seconds of
* evaluating a (10, 10) 3-component surface on a 200 x 200 grid,
* building the (12, 12) x (12, 12) product symbolically in CasADi (SX, then a
  ``casadi.Function``),
* ``surface_range`` of a (12, 12) surface with interior extremes to 1e-9.
"""

from __future__ import annotations

import sys
from pathlib import Path

import casadi as ca
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from harness import machine, timed, write_results

from rodplan.compiler import bernstein as bz


def wavy(m: int, n: int, seed: int = 7) -> np.ndarray:
    rng = np.random.default_rng(seed)
    x = np.linspace(0, 1, 40)
    f = rng.uniform(2, 6, 3)
    field = np.sin(f[0] * x[:, None]) * np.cos(f[1] * x[None, :]) + np.sin(f[2] * (x[:, None] + x))
    return bz.project_curve(x, bz.project_curve(x, field, m).T, n).T


def main() -> None:
    rng = np.random.default_rng(0)
    surface = rng.normal(size=(11, 11, 3))
    grid = np.linspace(0, 1, 200)

    def build_product():
        a, b = ca.SX.sym("a", 13, 13), ca.SX.sym("b", 13, 13)
        return ca.Function("product", [a, b], [bz.product_surface(a, b)])

    scalar = wavy(12, 12)
    result = bz.surface_range(scalar, 1e-9)
    cases = {
        "evaluate_10x10_3d_on_200x200": timed(lambda: bz.evaluate_surface(surface, grid, grid)),
        "casadi_product_12x12_build": timed(build_product),
        "surface_range_12x12_tol_1e-9": {
            **timed(lambda: bz.surface_range(scalar, 1e-9)),
            "patches": result.patches,
        },
    }
    path = write_results("bernstein", {"cases": cases})
    print(machine())
    for name, stats in cases.items():
        print(f"{name:34s} median {stats['median'] * 1e3:8.3f} ms "
              f"(min {stats['min'] * 1e3:.3f}, max {stats['max'] * 1e3:.3f})")
    print(f"written to {path}")


if __name__ == "__main__":
    main()
