"""The checked entry points the ROS services wrap: one analyser per robot, by name.

``make_analyzer`` builds the analyser of a robot description; ``evaluate_posture``,
``design_parameters``, ``evaluate_workspace`` and ``project_life`` answer the four services'
requests from a {robot name: analyser} map. Every bad input raises ``RequestError`` with a
message naming the problem.
"""
from __future__ import annotations

from ..core.errors import RequestError, echo
from ..robots.loader import load_robot
from .analyzer import Analyzer
from .report import PostureReport

__all__ = ['make_analyzer', 'evaluate_posture', 'design_parameters', 'evaluate_workspace',
           'project_life']


def make_analyzer(robot: str, design: str = 'physical', counterweight_distances=None,
                  **options) -> Analyzer:
    """The analyser of a robot description (by name or path), any robot kind.

    ``counterweight_distances`` goes to the robots that take it (serial arms); ``options``
    (error_signs, deterioration_method, wear_ratio_override) to the ``Analyzer``."""
    return Analyzer(load_robot(robot, counterweight_distances=counterweight_distances), design,
                    **options)


def evaluate_posture(analyzers: dict, robot: str, mechanism: str, position, velocity=(),
                     service_years: float = 0.0, torque_bound: str = '') -> PostureReport:
    """Checked single-posture evaluation (the /evaluate_posture service's core); ``analyzers``
    maps robot names to analysers."""
    return _analyzer(analyzers, robot).report(mechanism, position, velocity, service_years,
                                              torque_bound)


def evaluate_workspace(analyzers: dict, robot: str, mechanism: str, service_years: float = 0.0,
                       torque_bound: str = '', lower=(), upper=(), samples=()):
    """Checked region evaluation (the /evaluate_workspace service's core): (Region, result)."""
    return _analyzer(analyzers, robot).workspace(mechanism, service_years, torque_bound, lower,
                                                 upper, samples)


def project_life(analyzers: dict, robot: str, mechanism: str, years: float):
    """Checked service-life projection (the /project_service_life service's core)."""
    return _analyzer(analyzers, robot).service_life(mechanism, years)


def design_parameters(analyzers: dict, robot: str, mechanism: str) -> list:
    """(name, value, unit) of every design of ``mechanism`` (the /design_balancer core)."""
    return _analyzer(analyzers, robot).design_parameters(mechanism)


def _analyzer(analyzers, robot):
    if robot not in analyzers:
        raise RequestError(f'unknown robot {echo(robot)}: this analyser serves '
                           f'{", ".join(analyzers)}')
    return analyzers[robot]
