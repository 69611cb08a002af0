"""Power-duration models: how long a rider can hold a power, and the reverse.

Omni-PD (Puchowicz, Baker and Clarke 2020, J. Sports Sci. 38(7), 801-813,
doi:10.1080/02640414.2020.1735609), the 2-parameter critical power model (Monod
and Scherrer 1965) and Morton's 3-parameter model (Morton 1996). Vectorised over
numpy arrays.
"""

from __future__ import annotations

import numpy as np

from ttpace.params.quantities import TCPMAX_S


def omni_pd_power(duration_s, cp_w, w_prime_j, pmax_w, a_w, tcpmax_s=TCPMAX_S):
    """Maximal mean power of the Omni-PD model [W].

    ``P(t) = W'/t · (1 − exp(−t (Pmax − CP)/W')) + CP``, minus ``A ln(t/T_CPmax)``
    for ``t > T_CPmax`` (the paper prints a plus sign in the exponent).

    Parameters
    ----------
    duration_s : array [s]
    cp_w : float [W]  critical power
    w_prime_j : float [J]  work capacity above CP
    pmax_w : float [W]  instantaneous maximal power, ``P(0)``
    a_w : float [W]  decline per e-fold of duration beyond ``tcpmax_s``
    """
    t = np.asarray(duration_s, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        short = w_prime_j / t * -np.expm1(-t * (pmax_w - cp_w) / w_prime_j) + cp_w
    short = np.where(t == 0, pmax_w, short)
    decline = np.where(t > tcpmax_s, a_w * np.log(np.maximum(t, tcpmax_s) / tcpmax_s), 0.0)
    return short - decline


def omni_pd_time_to_exhaustion(power_w, cp_w, w_prime_j, pmax_w, a_w, tcpmax_s=TCPMAX_S):
    """How long ``power_w`` can be held under Omni-PD [s]: the inverse of :func:`omni_pd_power`.

    Exact (root of ``P(t) = power``, found in log time by Chandrupatla's bracketing
    method, tolerances at the level of float rounding) for ``CP < P < Pmax``. Outside
    that range: ``P >= Pmax`` gives 0 (not even an instant), ``P <= CP`` gives
    ``inf`` (the fatigue model treats CP and below as sustainable), NaN gives NaN.

    Parameters
    ----------
    power_w : array [W]
    """
    p = np.asarray(power_w, dtype=float)
    out = np.full(p.shape, np.nan)
    out[p >= pmax_w] = 0.0
    out[p <= cp_w] = np.inf
    inside = (p > cp_w) & (p < pmax_w)
    if inside.any():
        target = p[inside]

        def excess(log_t, target):
            return omni_pd_power(np.exp(log_t), cp_w, w_prime_j, pmax_w, a_w, tcpmax_s) - target

        # P(1e-9 s) is within 1e-6 of Pmax; P(1e12 s) is at or below CP + 1e-8 W'/s: the root lies inside
        # for any power not pathologically close to the ends of the range.
        lo, hi = np.full(target.shape, np.log(1e-9)), np.full(target.shape, np.log(1e12))
        # Imported here: scipy.optimize (with scipy.spatial) costs a quarter of a second to import, and
        # the jobs that draw, tabulate or export import this module without inverting the curve.
        from scipy.optimize import elementwise

        res = elementwise.find_root(excess, (lo, hi), args=(target,),
                                    tolerances=dict(xatol=0.0, xrtol=4 * np.finfo(float).eps,
                                                    fatol=0.0, frtol=0.0))
        t = np.exp(res.x)
        # A power within rounding of Pmax or CP has no interior bracket: clamp to the limits.
        t = np.where(excess(lo, target) < 0, 0.0, t)
        t = np.where(excess(hi, target) > 0, np.inf, t)
        out[inside] = t
    return out


def cp2_power(duration_s, cp_w, w_prime_j):
    """2-parameter critical power model, ``P = CP + W'/t`` [W]."""
    return cp_w + w_prime_j / np.asarray(duration_s, dtype=float)


def morton3_power(duration_s, cp_w, w_prime_j, pmax_w):
    """Morton's 3-parameter model [W].

    ``t = W'/(P − CP) + W'/(CP − Pmax)``, solved for P:
    ``P = CP + W' / (t + W'/(Pmax − CP))``, so ``P(0) = Pmax``.
    """
    t = np.asarray(duration_s, dtype=float)
    return cp_w + w_prime_j / (t + w_prime_j / (pmax_w - cp_w))
