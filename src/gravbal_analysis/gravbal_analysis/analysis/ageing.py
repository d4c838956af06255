"""Controller ageing: the joint angle error over the years of service (Cheng 2011 sec. 5, Table 1).

The thesis assumes the angular error of the (electronic) controllers grows exponentially to
0.1 deg at the 12-year horizon. Table 1's column is exactly 10^(-12/t) deg. gravbal writes it as

    e(t) = e_H * 10^(1 - H / t),   e(0) = 0,

with the horizon H (years) and the final error e_H (deg) as parameters. For H = 12 and
e_H = 0.1 deg this is 10^(-12/t): 1e-12 deg in year 1, 1e-6 in year 2, ..., 0.1 in year 12.
Every joint gets the same error ("the same age conditions of controllers", sec. 5).
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ['angular_error_deg']


def angular_error_deg(t, final_error_deg: float = 0.1, horizon_years: float = 12.0):
    """Joint angular error (deg) after t years of service; 0 at t = 0."""
    if type(t) is float and math.isfinite(t) and t >= 0.0:     # one request: plain floats
        return np.float64(final_error_deg * 10.0 ** (1.0 - horizon_years / t) if t > 0 else 0.0)
    t = np.asarray(t, float)
    if np.any(t < 0) or not np.all(np.isfinite(t)):
        raise ValueError(f'service time must be finite and >= 0, got {t}')
    with np.errstate(divide='ignore'):
        e = final_error_deg * 10.0 ** (1.0 - horizon_years / t)
    return np.where(t > 0, e, 0.0)
