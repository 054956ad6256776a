"""hfmc's integrators against scipy on the Arenstorf orbit (one period).

Dormand–Prince must use as many right-hand-side evaluations as scipy's RK45 (within 10 %)
with an equal (to 1e-4 relative: the same method, sums in another order) or better final
error; Bogacki–Shampine as many as scipy's RK23 (within 2 %) with the same final error (to
1 %); Adams (ode113's method) no more than scipy's LSODA,
with an equal or better final error.
"""

from __future__ import annotations

import numpy as np
import pytest

import hfmc

scipy_integrate = pytest.importorskip("scipy.integrate")

MU = 0.012277471
MU2 = 1.0 - MU
Y0 = np.array([0.994, 0.0, 0.0, -2.00158510637908252240537862224])
T = 17.0652165601579625588917206249


def arenstorf(t: float, y: np.ndarray) -> np.ndarray:
    y1, y2, y3, y4 = y
    d1 = ((y1 + MU) ** 2 + y2**2) ** 1.5
    d2 = ((y1 - MU2) ** 2 + y2**2) ** 1.5
    return np.array(
        [
            y3,
            y4,
            y1 + 2 * y4 - MU2 * (y1 + MU) / d1 - MU * (y1 - MU2) / d2,
            y2 - 2 * y3 - MU2 * y2 / d1 - MU * y2 / d2,
        ]
    )


def final_error(y_end: np.ndarray) -> float:
    return float(np.linalg.norm(y_end - Y0))


@pytest.mark.parametrize("tol", [1e-6, 1e-9])
def test_dormand_prince_matches_scipy_rk45(tol: float) -> None:
    ours = hfmc.solve_ivp(arenstorf, (0.0, T), Y0, method="rk45", rtol=tol, atol=tol)
    ref = scipy_integrate.solve_ivp(arenstorf, (0.0, T), Y0, method="RK45", rtol=tol, atol=tol)
    e_ours, e_ref = final_error(ours["y"][:, -1]), final_error(ref.y[:, -1])
    print(f"rk45 tol={tol}: hfmc {ours['nfev']} evals, error {e_ours:.2e}; scipy {ref.nfev}, {e_ref:.2e}")
    assert abs(ours["nfev"] - ref.nfev) <= 0.1 * ref.nfev
    # the same method and step-size control: the errors agree to a few digits; only the
    # order of floating-point sums differs, so "equal" is equal to 1e-4 relative
    assert e_ours <= e_ref * (1 + 1e-4)


@pytest.mark.parametrize("tol", [1e-6, 1e-8])
def test_bogacki_shampine_matches_scipy_rk23(tol: float) -> None:
    ours = hfmc.solve_ivp(arenstorf, (0.0, T), Y0, method="rk23", rtol=tol, atol=tol)
    ref = scipy_integrate.solve_ivp(arenstorf, (0.0, T), Y0, method="RK23", rtol=tol, atol=tol)
    e_ours, e_ref = final_error(ours["y"][:, -1]), final_error(ref.y[:, -1])
    print(f"rk23 tol={tol}: hfmc {ours['nfev']} evals, error {e_ours:.2e}; scipy {ref.nfev}, {e_ref:.2e}")
    assert abs(ours["nfev"] - ref.nfev) <= 0.02 * ref.nfev
    assert abs(e_ours - e_ref) <= 0.01 * e_ref


@pytest.mark.parametrize("tol", [1e-6, 1e-9])
def test_adams_needs_no_more_evaluations_than_lsoda(tol: float) -> None:
    ours = hfmc.solve_ivp(arenstorf, (0.0, T), Y0, method="adams", rtol=tol, atol=tol)
    ref = scipy_integrate.solve_ivp(arenstorf, (0.0, T), Y0, method="LSODA", rtol=tol, atol=tol)
    e_ours, e_ref = final_error(ours["y"][:, -1]), final_error(ref.y[:, -1])
    print(f"adams tol={tol}: hfmc {ours['nfev']} evals, error {e_ours:.2e}; LSODA {ref.nfev}, {e_ref:.2e}")
    assert ours["nfev"] <= ref.nfev
    assert e_ours <= e_ref


def test_outputs_and_errors() -> None:
    t = np.linspace(0.0, 2.0, 21)
    r = hfmc.solve_ivp(lambda t, y: -y, (0.0, 2.0), [1.0, 2.0], method="adams", rtol=1e-10, atol=1e-12, t_eval=t)
    assert r["y"].shape == (2, 21)
    np.testing.assert_allclose(r["y"][0], np.exp(-t), rtol=1e-8)
    with pytest.raises(hfmc.InputError):
        hfmc.solve_ivp(lambda t, y: -y, (0.0, 1.0), [1.0], method="euler")
    with pytest.raises(hfmc.InputError):
        hfmc.solve_ivp(lambda t, y: [1.0, 2.0], (0.0, 1.0), [1.0])
    with pytest.raises(ValueError):
        hfmc.solve_ivp(lambda t, y: -y, (0.0, 1.0), [np.nan])

    class Boom(Exception):
        pass

    def bad(t: float, y: np.ndarray) -> np.ndarray:
        raise Boom("from the right-hand side")

    with pytest.raises(Boom):
        hfmc.solve_ivp(bad, (0.0, 1.0), [1.0])
    with pytest.raises(hfmc.SolverError):
        hfmc.solve_ivp(lambda t, y: y * y, (0.0, 2.0), [1.0], method="rk45", max_steps=100000)
