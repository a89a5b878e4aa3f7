"""The low-storage RK3 tableau of the fractional step, the one definition that the time stepper and the
control-volume force integrals both read (docs/architecture.md, "Time step").

Substep k (0, 1, 2) advances from t_{k-1} to t_k = t_{k-1} + 2 alpha_k dt with the explicit weights
gamma_k on N(u^{k-1}) and zeta_k on N(u^{k-2}); alpha_k = (gamma_k + zeta_k) / 2 weights the implicit
(Crank-Nicolson) viscous term and the pressure, so that the substeps add up to dt.

Source: Le & Moin (1991) J. Comput. Phys. 92:369-379; Kim, Kim & Choi (2001) J. Comput. Phys. 171:132-150.
"""
from __future__ import annotations

from typing import NamedTuple


class Substep(NamedTuple):
    """The coefficients of one substep, computed once: ``two_alpha`` = 2 alpha_k (the substep lasts
    ``two_alpha * dt``)."""

    k: int
    gamma: float
    zeta: float
    alpha: float
    two_alpha: float


class RK3Coefficients(NamedTuple):
    """Low-storage RK3 coefficients; substep k lasts 2 alpha_k dt, alpha_k = (gamma_k + zeta_k) / 2."""

    gamma: tuple[float, float, float]
    zeta: tuple[float, float, float]
    alpha: tuple[float, float, float]
    source: str

    @property
    def substeps(self) -> tuple[Substep, ...]:
        return tuple(Substep(k, g, z, a, 2.0 * a) for k, (g, z, a) in enumerate(zip(self.gamma, self.zeta, self.alpha)))


RK3_COEFFICIENTS = RK3Coefficients(
    gamma=(8.0 / 15.0, 5.0 / 12.0, 3.0 / 4.0),
    zeta=(0.0, -17.0 / 60.0, -5.0 / 12.0),
    alpha=(4.0 / 15.0, 1.0 / 15.0, 1.0 / 6.0),
    source="Le & Moin (1991) J. Comput. Phys. 92:369-379; Kim, Kim & Choi (2001) J. Comput. Phys. 171:132-150",
)

SUBSTEPS = RK3_COEFFICIENTS.substeps
N_SUBSTEPS = len(SUBSTEPS)
