"""The checked entry points the ROS services wrap: one analyser per robot, by name.

``make_analyzer`` builds the analyser of a robot description; ``evaluate_posture``,
``design_parameters``, ``evaluate_workspace`` and ``project_life`` answer the four services'
requests from a {robot name: analyser} map. Every bad input raises ``RequestError`` with a
message naming the problem.
"""
from __future__ import annotations

from ..core.errors import RequestError
from ..models.description import load_description
from .analyzer import Analyzer
from .delta_analyzer import DeltaAnalyzer
from .report import PostureReport

__all__ = ['make_analyzer', 'evaluate_posture', 'design_parameters', 'evaluate_workspace',
           'project_life']


def make_analyzer(robot: str, design: str = 'physical', counterweight_distances=None,
                  **options):
    """The analyser for a robot description (by name or path).

    ``options`` (error_signs, deterioration_method, wear_ratio_override) go to serial arms'
    ``Analyzer``. A ``kind: delta`` description gets a ``analysis.delta_analyzer.DeltaAnalyzer`` (which
    has no counterweights: ``counterweight_distances`` and ``options`` do not apply to it).
    """
    desc = load_description(robot)
    if getattr(desc, 'kind', '') == 'delta':
        return DeltaAnalyzer(desc, design)
    return Analyzer(robot, design, counterweight_distances, **options)


def evaluate_posture(analyzers: dict, robot: str, mechanism: str, position, velocity=(),
                     service_years: float = 0.0, torque_bound: str = '') -> PostureReport:
    """Checked single-posture evaluation (the /evaluate_posture service's core).

    ``analyzers`` maps robot names to analysers (``Analyzer`` for serial arms, or any object
    with the same ``report`` and ``design_parameters`` methods).
    """
    return _analyzer(analyzers, robot).report(mechanism, position, velocity, service_years,
                                              torque_bound)


def evaluate_workspace(analyzers: dict, robot: str, mechanism: str, service_years: float = 0.0,
                       torque_bound: str = '', lower=(), upper=(), samples=()):
    """Checked region evaluation (the /evaluate_workspace service's core): (Region, result)."""
    an = _analyzer(analyzers, robot)
    if not hasattr(an, 'workspace'):
        raise RequestError(f'workspace maps are not available for {robot}')
    return an.workspace(mechanism, service_years, torque_bound, lower, upper, samples)


def project_life(analyzers: dict, robot: str, mechanism: str, years: float):
    """Checked service-life projection (the /project_service_life service's core)."""
    an = _analyzer(analyzers, robot)
    if not hasattr(an, 'service_life'):
        raise RequestError(f'service-life projection is not available for {robot}')
    return an.service_life(mechanism, years)


def design_parameters(analyzers: dict, robot: str, mechanism: str) -> list:
    """(name, value, unit) of every design of ``mechanism`` (the /design_balancer core)."""
    return _analyzer(analyzers, robot).design_parameters(mechanism)


def _analyzer(analyzers, robot):
    if robot not in analyzers:
        raise RequestError(f'unknown robot {robot!r}: this analyser serves {", ".join(analyzers)}')
    return analyzers[robot]
