"""Sparse direct factorization of the Newton Jacobian.

SuperLU (scipy) is the default and always there. Where the optional `pypardiso` package is
installed (`pip install cardiokin[fast-solve]`), PARDISO factorizes instead: its
nested-dissection ordering leaves far less fill on the 3-D P2–P1 systems (measured on the
9.5k-unknown beam: 0.8 s against 2.2 s for SuperLU, and the gap widens with the mesh).
Both solve to round-off, so the choice changes time, not results (tested). PARDISO perturbs
zero pivots instead of refusing them: a singular Jacobian then shows as a Newton iteration
that does not converge (a NewtonError with its history) rather than at once.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.sparse.linalg import splu

__all__ = ["Factorization", "backend", "factorize"]

FloatArray = NDArray[np.float64]
#: The environment variable that picks a backend ("superlu" or "pardiso"); default: the
#: fastest installed.
BACKEND_VARIABLE = "CARDIOKIN_LINEAR_SOLVER"


class Factorization:
    """One factorized matrix: `solve(b)` any number of times."""

    def __init__(self, solve: Callable[[FloatArray], Any]) -> None:
        self._solve = solve

    def solve(self, b: FloatArray) -> FloatArray:
        return np.asarray(self._solve(np.ascontiguousarray(b)), dtype=np.float64)


class _Pardiso:
    """One PARDISO solver for the process: creating one looks the MKL library up on disk
    (0.28 s each, measured), more than a factorization of a small system. It holds one
    factorization at a time; an older Factorization refuses to solve once replaced."""

    def __init__(self, module: Any) -> None:
        self._solver = module.PyPardisoSolver()
        self._generation = 0

    def factorize(self, matrix: sp.spmatrix) -> Factorization:
        csr = sp.csr_matrix(matrix)
        self._solver.free_memory(everything=True)
        try:
            self._solver.factorize(csr)
        except Exception as exc:  # PyPardisoError: a zero pivot, as SuperLU's RuntimeError
            raise RuntimeError(f"PARDISO: {exc}") from exc
        self._generation += 1
        generation = self._generation

        def solve(b: FloatArray) -> Any:
            if generation != self._generation:
                raise RuntimeError("this PARDISO factorization was replaced by a newer one")
            return self._solver.solve(csr, b)

        return Factorization(solve)


_PARDISO: list[_Pardiso] = []


def _pardiso() -> Any | None:
    try:
        import pypardiso
    except ImportError:
        return None
    return pypardiso


def backend() -> str:
    """The backend `factorize` uses: "pardiso" or "superlu"."""
    wanted = os.environ.get(BACKEND_VARIABLE, "").strip().lower()
    if wanted == "superlu":
        return "superlu"
    if wanted not in ("", "pardiso"):
        raise ValueError(f"{BACKEND_VARIABLE} must be 'superlu' or 'pardiso', got {wanted!r}")
    return "pardiso" if _pardiso() is not None else "superlu"


def factorize(matrix: sp.spmatrix) -> Factorization:
    """LU of a square sparse matrix; RuntimeError if it is singular (as SuperLU says). With
    PARDISO the previous Factorization is released (Newton needs one at a time)."""
    if backend() == "pardiso":
        if not _PARDISO:
            _PARDISO.append(_Pardiso(_pardiso()))
        return _PARDISO[0].factorize(matrix)
    return Factorization(splu(sp.csc_matrix(matrix)).solve)
