"""What a posture evaluation returns, and the checks every posture request shares.

``PostureReport`` is the core's answer to one /evaluate_posture request (every robot's analyser
fills it); ``maneuverability_ratio`` is Cheng 2011 eq. (31); ``check_request`` validates the
mechanism, torque bound and service years of a request.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..core.acceleration_radius import BOUNDS
from ..core.errors import RequestError, check_mechanism
from . import limits
from .limits import shown

__all__ = ['PostureReport', 'maneuverability_ratio', 'check_request']


@dataclass
class PostureReport:
    robot: str
    mechanism: str
    design: str
    bound: str
    acceleration_radius: float
    acceleration_radius_as_built: float
    acceleration_radius_unbalanced: float
    maneuverability_ratio: float
    deterioration_rate: float
    gravity_torque: list
    residual_torque: list
    compensation_torque: list
    singular: bool
    message: str
    angular_error_deg: float = 0.0
    length_error: list = field(default_factory=list)
    end_point_position: list = field(default_factory=list)   # m, base frame
    force: list = field(default_factory=list)      # N, a platform balancer's force, base frame
    payload: float = 0.0                           # kg held at the end point
    generalized_weight: list = field(default_factory=list)          # N, base frame (Mahjoub W)
    generalized_weight_residual: list = field(default_factory=list)  # N, of the residual
    force_radius: float = 0.0                      # N, with the mechanism (Mahjoub ch. 4)
    force_radius_unbalanced: float = 0.0           # N
    payload_capacity: float = 0.0                  # kg, besides the payload
    payload_capacity_unbalanced: float = 0.0       # kg
    elastic_displacement: list = field(default_factory=list)        # (6,) m, rad: eq. 23
    elastic_displacement_unbalanced: list = field(default_factory=list)   # (6,): eq. 22


def maneuverability_ratio(r_balanced, r_unbalanced):
    """Eq. 31: (r_g - r_o) / r_o; 0 where r_o = 0 (singular posture)."""
    r_balanced = np.asarray(r_balanced, float)
    r_unbalanced = np.asarray(r_unbalanced, float)
    with np.errstate(divide='ignore', invalid='ignore'):
        mr = (r_balanced - r_unbalanced) / r_unbalanced
    return np.where(r_unbalanced > 0.0, mr, 0.0)


def check_request(mechanism: str, mechanisms, service_years: float, torque_bound: str,
                  robot: str, service: str = 'EvaluatePosture') -> str:
    """Common checks of a posture or workspace request (mechanism, torque bound, service years
    within :mod:`.limits`); returns the torque bound to use."""
    check_mechanism(mechanism, mechanisms, robot)
    bound = torque_bound or 'ellipsoid'
    if bound not in BOUNDS:
        raise RequestError(f'unknown torque_bound {shown(torque_bound)}: use one of '
                           f'{", ".join(BOUNDS)}')
    limits.check_request(service, service_years=service_years)
    return bound
