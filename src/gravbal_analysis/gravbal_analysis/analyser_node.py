"""The analyser node: /evaluate_posture and /design_balancer over the analysis core.

Parameters (declared with defaults):
  robots (string[], ['puma560'])  robot description names or YAML paths to serve
  design (string, 'physical')     which balancer design the evaluations use: physical | thesis
  counterweight_distances (double[], [] = Table 5 of the data file)  wc_i, m
  output_dir (string, 'output')   where plots go (later services)

Every bad request gets success=false and a message; the node keeps serving.
"""
from __future__ import annotations

import sys

from rclpy.node import Node
from rcl_interfaces.msg import ParameterDescriptor, ParameterType

from gravbal_msgs.srv import DesignBalancer, EvaluatePosture

from .analysis import RequestError, design_parameters, evaluate_posture, make_analyzer
from .node_runtime import run_node

__all__ = ['AnalyserNode', 'main']


class AnalyserNode(Node):

    def __init__(self, **kwargs):
        super().__init__('analyser', **kwargs)
        self.declare_parameter('robots', ['puma560'])
        self.declare_parameter('design', 'physical')
        self.declare_parameter('counterweight_distances', [], ParameterDescriptor(
            type=ParameterType.PARAMETER_DOUBLE_ARRAY,
            description='wc_i (m) behind each balanced joint; empty = the data file (Table 5)'))
        self.declare_parameter('output_dir', 'output')
        self.design = design = self.get_parameter('design').value
        cwd = self.get_parameter('counterweight_distances').value
        self.analyzers = {}
        for name in self.get_parameter('robots').value:
            an = make_analyzer(name, design, cwd)
            self.analyzers[an.robot] = an
        self.create_service(EvaluatePosture, 'evaluate_posture', self.on_evaluate_posture)
        self.create_service(DesignBalancer, 'design_balancer', self.on_design_balancer)
        self.get_logger().info(f'serving {", ".join(self.analyzers)} (design: {design})')

    def on_evaluate_posture(self, req, resp):
        try:
            r = evaluate_posture(self.analyzers, req.robot, req.mechanism, req.position,
                                 req.velocity, req.service_years, req.torque_bound)
        except RequestError as exc:
            return self._fail(resp, str(exc))
        except Exception as exc:  # noqa: BLE001 - a request never kills the node
            self.get_logger().error(f'evaluate_posture failed: {exc!r}')
            return self._fail(resp, f'internal error: {exc}')
        resp.success, resp.message, resp.design, resp.singular = True, r.message, r.design, r.singular
        resp.acceleration_radius = r.acceleration_radius
        resp.acceleration_radius_as_built = r.acceleration_radius_as_built
        resp.acceleration_radius_unbalanced = r.acceleration_radius_unbalanced
        resp.maneuverability_ratio = r.maneuverability_ratio
        resp.deterioration_rate = r.deterioration_rate
        resp.gravity_torque = r.gravity_torque
        resp.residual_torque = r.residual_torque
        resp.compensation_torque = r.compensation_torque
        return resp

    def on_design_balancer(self, req, resp):
        try:
            params = design_parameters(self.analyzers, req.robot, req.mechanism)
        except RequestError as exc:
            return self._fail(resp, str(exc))
        except Exception as exc:  # noqa: BLE001 - a request never kills the node
            self.get_logger().error(f'design_balancer failed: {exc!r}')
            return self._fail(resp, f'internal error: {exc}')
        resp.success = True
        resp.message = (f'{len(params)} parameters; evaluations use the {self.design} design'
                        if params else 'no mechanism, nothing to size')
        resp.parameter_names = [p[0] for p in params]
        resp.parameter_values = [float(p[1]) for p in params]
        resp.parameter_units = [p[2] for p in params]
        return resp

    @staticmethod
    def _fail(resp, message):
        resp.success = False
        resp.message = message
        return resp


def main(args=None):
    return run_node(AnalyserNode, args)


if __name__ == '__main__':
    sys.exit(main())
