"""The analyser node: /evaluate_posture, /design_balancer, /evaluate_workspace and
/project_service_life over the analysis core.

Parameters (declared with defaults):
  robots (string[], ['puma560', 'delta'])  robot description names, YAML or URDF paths, or
      topics ('/robot_description', '/topic:options.yaml') whose URDFs to serve; one that
      cannot be loaded is logged and the others are served
  design (string, 'physical')     which balancer design the evaluations use: physical | thesis
  counterweight_distances (double[], [] = Table 5 of the data file)  wc_i, m
  output_dir (string, 'output')   where /evaluate_workspace writes its plot_path PNGs
  error_signs (string, 'positive')  sign of each kinematic error: positive | negative | worst
  deterioration_method (string, 'exact')  exact | first_order (Cheng eqs. 39-49)
  counterweight_wear_ratio, parallelogram_wear_ratio (double[], [] = model)  wear ratio per
      wearing link (a2, d4) against the unbalanced arm, overriding the joint-force model
  service_introspection (string, 'contents')  requests and replies on <service>/_service_event
      (what the recorder and rosbag2 record): contents | metadata | off

Every bad request gets success=false and a message; the node keeps serving.
"""
from __future__ import annotations

import functools
import sys

from rclpy.node import Node
from rcl_interfaces.msg import ParameterDescriptor, ParameterType

from gravbal_msgs.srv import (DesignBalancer, EvaluatePosture, EvaluateWorkspace,
                              ProjectServiceLife)

from ..analysis.requests import (balanced_joints, design_parameters, evaluate_posture,
                                 evaluate_workspace, make_analyzer, project_life)
from ..core.errors import RequestError
from ..analysis.workspace import plot_maps, resolve_plot_path
from .robot_description import serve_robots
from .runtime import run_node
from .service_events import enable_service_introspection

__all__ = ['AnalyserNode', 'main']


def _answers(name: str):
    """Service callback wrapper: the wrapped function fills the reply; a RequestError becomes
    success=false with its message, anything else is logged and answered as an internal error,
    so that a request never kills the node."""
    def wrap(fill):
        @functools.wraps(fill)
        def callback(self, req, resp):
            try:
                fill(self, req, resp)
            except RequestError as exc:
                return self._fail(resp, str(exc))
            except Exception as exc:  # noqa: BLE001
                self.get_logger().error(f'{name} failed: {exc!r}')
                return self._fail(resp, f'internal error: {exc}')
            resp.success = True
            return resp
        return callback
    return wrap


class AnalyserNode(Node):

    def __init__(self, **kwargs):
        super().__init__('analyser', **kwargs)
        self.declare_parameter('robots', ['puma560', 'delta'])
        self.declare_parameter('design', 'physical')
        self.declare_parameter('counterweight_distances', [], ParameterDescriptor(
            type=ParameterType.PARAMETER_DOUBLE_ARRAY,
            description='wc_i (m) behind each balanced joint; empty = the data file (Table 5)'))
        self.declare_parameter('output_dir', 'output')
        self.declare_parameter('error_signs', 'positive')
        self.declare_parameter('deterioration_method', 'exact')
        for mech in ('counterweight', 'parallelogram'):
            self.declare_parameter(f'{mech}_wear_ratio', [], ParameterDescriptor(
                type=ParameterType.PARAMETER_DOUBLE_ARRAY,
                description=f'{mech} wear ratio per wearing link; empty = the joint-force model'))
        self.design = design = self.get_parameter('design').value
        self.output_dir = self.get_parameter('output_dir').value
        cwd = self.get_parameter('counterweight_distances').value
        options = dict(
            error_signs=self.get_parameter('error_signs').value,
            deterioration_method=self.get_parameter('deterioration_method').value,
            wear_ratio_override={m: self.get_parameter(f'{m}_wear_ratio').value
                                 for m in ('counterweight', 'parallelogram')})
        self.analyzers = serve_robots(self, self.get_parameter('robots').value,
                                      lambda r: make_analyzer(r, design, cwd, **options))
        self.create_service(EvaluatePosture, 'evaluate_posture', self.on_evaluate_posture)
        self.create_service(DesignBalancer, 'design_balancer', self.on_design_balancer)
        self.create_service(EvaluateWorkspace, 'evaluate_workspace', self.on_evaluate_workspace)
        self.create_service(ProjectServiceLife, 'project_service_life', self.on_project_service_life)
        enable_service_introspection(self)   # parameter service_introspection (recorder, rosbag2)
        self.get_logger().info(f'serving {", ".join(self.analyzers)} (design: {design})')

    @_answers('evaluate_posture')
    def on_evaluate_posture(self, req, resp):
        r = evaluate_posture(self.analyzers, req.robot, req.mechanism, req.position,
                             req.velocity, req.service_years, req.torque_bound)
        resp.message, resp.design, resp.singular = r.message, r.design, r.singular
        resp.acceleration_radius = r.acceleration_radius
        resp.acceleration_radius_as_built = r.acceleration_radius_as_built
        resp.acceleration_radius_unbalanced = r.acceleration_radius_unbalanced
        resp.maneuverability_ratio = r.maneuverability_ratio
        resp.deterioration_rate = r.deterioration_rate
        resp.gravity_torque = r.gravity_torque
        resp.residual_torque = r.residual_torque
        resp.compensation_torque = r.compensation_torque
        resp.angular_error_deg = r.angular_error_deg
        resp.length_error = r.length_error
        resp.end_point_position = r.end_point_position

    @_answers('design_balancer')
    def on_design_balancer(self, req, resp):
        params = design_parameters(self.analyzers, req.robot, req.mechanism)
        resp.message = (f'{len(params)} parameters; evaluations use the {self.design} design'
                        if params else 'no mechanism, nothing to size')
        resp.parameter_names = [p[0] for p in params]
        resp.parameter_values = [float(p[1]) for p in params]
        resp.parameter_units = [p[2] for p in params]
        resp.balanced_joints, notes = balanced_joints(self.analyzers, req.robot, req.mechanism)
        resp.message += ''.join(f'; {n}' for n in notes)

    @_answers('evaluate_workspace')
    def on_evaluate_workspace(self, req, resp):
        plot = resolve_plot_path(self.output_dir, req.plot_path) if req.plot_path else None
        region, r = evaluate_workspace(self.analyzers, req.robot, req.mechanism,
                                       req.service_years, req.torque_bound, req.lower,
                                       req.upper, req.samples)
        resp.message = f'{region.size} postures over {", ".join(region.axes)}'
        if plot is not None:
            maps = {'r_o (m/s^2)': r['r_o'], 'r_i (m/s^2)': r['r_i'], 'MR_p': r['mr']}
            if req.service_years > 0:
                maps[f'DR_p after {req.service_years:g} years'] = r['dr']
            plot_maps(plot, region, maps, f'{req.robot} {req.mechanism}: MR_w = '
                      f'{r["mr_w"]:+.4f}, DR_w = {100 * r["dr_w"]:.4f} %')
            resp.message += f'; map written to {plot}'
        resp.maneuverability_ratio_mean = r['mr_w']
        resp.deterioration_rate_mean = r['dr_w']
        resp.acceleration_radius = r['r_e'].tolist()
        resp.acceleration_radius_unbalanced = r['r_o'].tolist()
        resp.shape = list(region.shape)

    @_answers('project_service_life')
    def on_project_service_life(self, req, resp):
        life = project_life(self.analyzers, req.robot, req.mechanism, req.years)
        resp.message = (f'{life.design} design, wear ratios {[round(x, 3) for x in life.wear_ratios]};'
                        f' {life.delivery_verdict}')
        resp.year = life.years
        resp.angular_error_deg = life.angular_error_deg
        resp.wearing_links = life.wearing_links
        resp.length_error = [e for row in life.length_error for e in row]
        resp.deterioration_rate_mean = life.deterioration_rate_mean
        resp.acceptable = life.acceptable
        resp.failure_year = float(life.failure_year)
        resp.failure_reason = life.failure_reason
        resp.maintenance_interval_years = life.maintenance_interval_years

    @staticmethod
    def _fail(resp, message):
        resp.success = False
        resp.message = message
        return resp


def main(args=None):
    return run_node(AnalyserNode, args)


if __name__ == '__main__':
    sys.exit(main())
