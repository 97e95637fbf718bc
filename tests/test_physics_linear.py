"""The sparse direct solves behind Newton: both backends give the same solution."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from cardiokin.physics import linear


def _system(n: int = 400) -> tuple[sp.csc_matrix, np.ndarray]:
    """A nonsymmetric, diagonally dominant sparse matrix (well conditioned) and a rhs."""
    rng = np.random.default_rng(7)
    a = sp.random(n, n, density=0.02, random_state=rng, format="csc")
    a = a + sp.diags(np.abs(a).sum(axis=1).A1 + 1.0)
    return sp.csc_matrix(a), rng.standard_normal(n)


@pytest.mark.parametrize("name", ["superlu", "pardiso"])
def test_backend_solves_to_round_off(monkeypatch: pytest.MonkeyPatch, name: str) -> None:
    if name == "pardiso" and linear._pardiso() is None:
        pytest.skip("pypardiso is not installed (optional: cardiokin[fast-solve])")
    monkeypatch.setenv(linear.BACKEND_VARIABLE, name)
    assert linear.backend() == name
    a, b = _system()
    x = linear.factorize(a).solve(b)
    # Diagonally dominant (condition number ~10): a direct solve leaves round-off only.
    assert np.linalg.norm(a @ x - b) <= 1e-12 * np.linalg.norm(b)


def test_singular_matrix_is_a_runtime_error(monkeypatch: pytest.MonkeyPatch) -> None:
    # SuperLU only: PARDISO perturbs zero pivots, so there a singular Jacobian shows as a
    # Newton iteration that does not converge (NewtonError with its history) instead.
    monkeypatch.setenv(linear.BACKEND_VARIABLE, "superlu")
    a = sp.csc_matrix(np.array([[1.0, 2.0], [2.0, 4.0]]))
    with pytest.raises(RuntimeError):
        linear.factorize(a)


def test_unknown_backend_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(linear.BACKEND_VARIABLE, "umfpack")
    with pytest.raises(ValueError, match="superlu"):
        linear.backend()


def test_a_replaced_pardiso_factorization_refuses_to_solve(monkeypatch: pytest.MonkeyPatch
                                                            ) -> None:
    if linear._pardiso() is None:
        pytest.skip("pypardiso is not installed (optional: cardiokin[fast-solve])")
    monkeypatch.setenv(linear.BACKEND_VARIABLE, "pardiso")
    a, b = _system()
    first = linear.factorize(a)
    second = linear.factorize(2.0 * a)
    # Solutions of a and 2a: well conditioned, so round-off only.
    np.testing.assert_allclose(second.solve(b), 0.5 * np.asarray(spsolve(a, b)), rtol=1e-10)
    with pytest.raises(RuntimeError, match="replaced"):
        first.solve(b)

