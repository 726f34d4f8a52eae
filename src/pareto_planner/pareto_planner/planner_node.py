"""Node ``planner``: designs the reference (Eq. 23) and publishes it as a latched Path.

Publishes ``interface.REFERENCE_TOPIC`` (nav_msgs/Path, pose stamps = sample times on the
simulation clock, altitude in z), ``interface.REFERENCE_KNOTS_TOPIC`` (the same plan's
collocation knots y, v, a as trajectory_msgs/JointTrajectory, for laws with feed-forward; it
goes out first and carries the Path's issue stamp) and ``interface.DESIGN_METRICS_TOPIC``
(diagnostic_msgs/DiagnosticStatus with named values), all with ``interface.LATCHED_QOS``.
The controller the design is for is the parameter ``controller``, a SPEC
``law:name=value,...`` (``lqr_poles:p1=-20,p2=-200``, ``pid:kp=2160,ki=500,kd=118.8``).
Re-plans once after every accepted parameter change; a failed solve publishes metrics with
level ERROR and no Path.
"""
import sys

from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.msg import Path
from quad_sim.node_main import spin_node
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.node import Node
from rclpy.parameter import Parameter
from trajectory_msgs.msg import JointTrajectory

from pareto_planner.estimators import ESTIMATORS
from pareto_planner.planning import (
    DESIGN_KINDS,
    MAX_KNOTS,
    Planner,
    PlanSettings,
    design_metrics,
)
from quad_sim import interface

#: parameter name -> PlanSettings field
_FIELDS = {'mu': 'mu', 'controller': 'controller', 'lambda': 'lam', 'estimator': 'estimator',
           'knots': 'knots', 'horizon': 'horizon', 'target': 'target',
           'sample_rate': 'sample_rate', 'design': 'design', 'error_weight': 'error_weight'}


def _float_range(low: float, high: float) -> list:
    return [FloatingPointRange(from_value=low, to_value=high, step=0.0)]


class PlannerNode(Node):
    """Plans the reference from its parameters and publishes it with its design metrics."""

    def __init__(self) -> None:
        super().__init__('planner')
        d = PlanSettings()
        self._declare('mu', d.mu, 'weight mu of the dynamic state error in Eq. (23), >= 0',
                      floating_point_range=_float_range(0.0, 1e12))
        self._declare('controller', d.controller,
                      'controller the design is for, law:name=value,... (e.g. '
                      'lqr_poles:p1=-20,p2=-200); its lambda and closed loop are used')
        self._declare('lambda', d.lam, 'equivalent first-order eigenvalue of Eq. (28); '
                      "0.0 = the controller law's (lqr_poles: the slower pole), else negative",
                      floating_point_range=_float_range(-1e6, 0.0))
        self._declare('estimator', d.estimator,
                      f'dynamic state error estimator: {" | ".join(ESTIMATORS)}')
        self._declare('knots', d.knots, 'number of collocation segments N (N+1 knots)',
                      integer_range=[IntegerRange(from_value=2, to_value=MAX_KNOTS, step=1)])
        self._declare('horizon', d.horizon, 'horizon T [s], > 0',
                      floating_point_range=_float_range(1e-3, 1e3))
        self._declare('target', d.target, 'final altitude y(T) [m], within the bounds [0, 5]',
                      floating_point_range=_float_range(0.0, 5.0))
        self._declare('sample_rate', d.sample_rate, 'reference sample rate [Hz] of the Path',
                      floating_point_range=_float_range(1.0, 1e5))
        self._declare('frame_id', interface.WORLD_FRAME, 'frame of the published Path')
        self._declare('design', d.design,
                      f'which reference to design: {" | ".join(DESIGN_KINDS)}')
        self._declare('error_weight', d.error_weight, 'weight of the actual error in the '
                      'closed_loop_optimal design, >= 0',
                      floating_point_range=_float_range(0.0, 1e12))
        self._settings = self._settings_with({})   # ValueError on bad start-up values
        self._frame_id = self.get_parameter('frame_id').value
        self._planner = Planner()
        self._plan_id = 0
        self._dirty = True
        self._knots_pub = self.create_publisher(JointTrajectory, interface.REFERENCE_KNOTS_TOPIC,
                                                interface.LATCHED_QOS)
        self._path_pub = self.create_publisher(Path, interface.REFERENCE_TOPIC,
                                               interface.LATCHED_QOS)
        self._metrics_pub = self.create_publisher(DiagnosticStatus,
                                                  interface.DESIGN_METRICS_TOPIC,
                                                  interface.LATCHED_QOS)
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._accepted)
        self._timer = self.create_timer(0.02, self._replan_if_needed)

    def _declare(self, name: str, default, description: str, **ranges) -> None:
        self.declare_parameter(name, default,
                               ParameterDescriptor(description=description, **ranges))

    def _settings_with(self, changes: dict) -> PlanSettings:
        values = {f: self.get_parameter(p).value for p, f in _FIELDS.items()}
        values.update(changes)
        return PlanSettings(**values)

    def _validate(self, params: list[Parameter]) -> SetParametersResult:
        changes = {_FIELDS[p.name]: p.value for p in params if p.name in _FIELDS}
        for p in params:
            if p.name == 'frame_id' and not str(p.value):
                return SetParametersResult(successful=False, reason='frame_id must not be empty')
        try:
            self._settings_with(changes)
        except (ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=f'{params[0].name}: {exc}')
        return SetParametersResult(successful=True)

    def _accepted(self, params: list[Parameter]) -> None:
        # Called once per parameter; the timer re-plans once for the whole request.
        self._dirty = True

    def _replan_if_needed(self) -> None:
        if not self._dirty:
            return
        self._dirty = False
        self._settings = self._settings_with({})
        self._frame_id = self.get_parameter('frame_id').value
        self._publish_plan()

    def _publish_plan(self) -> None:
        s = self._settings
        self._plan_id += 1
        values = {'plan_id': self._plan_id, 'design': s.design, 'estimator': s.estimator,
                  'lambda': s.problem.lam, 'law': s.law.name, 'controller': s.law.spec,
                  'controller_id': s.law.controller_id, 'knots': s.knots,
                  'horizon': s.problem.horizon, 'target': s.problem.target,
                  'sample_rate': s.sample_rate}
        try:
            plan = self._planner.plan(s)
        except (RuntimeError, ValueError, ArithmeticError) as exc:
            values.update(mu=s.mu, J_design='nan', E_design='nan', status='failed',
                          solver_path='none', reference_digest='')
            self._metrics_pub.publish(interface.status_message(
                'design_metrics', values, message=f'design failed: {exc}',
                level=DiagnosticStatus.ERROR))
            self.get_logger().error(f'plan {self._plan_id} failed: {exc}')
            return
        path = interface.reference_to_path(plan.t, plan.z)
        design = plan.design
        knots = interface.knots_to_trajectory(design.t, design.y, design.v, design.a,
                                              interface.path_issued_ns(path))
        path.header.frame_id = knots.header.frame_id = self._frame_id
        for pose in path.poses:
            pose.header.frame_id = self._frame_id
        values = design_metrics(design, s.law, self._plan_id, s.sample_rate)
        values['reference_digest'] = interface.path_digest(path)
        self._metrics_pub.publish(interface.status_message('design_metrics', values,
                                                           message='design ok'))
        self._knots_pub.publish(knots)
        self._path_pub.publish(path)
        self.get_logger().info(
            f'plan {self._plan_id}: {s.design} mu={design.mu} J={design.J:.6g} '
            f'E={design.E:.6g} {design.status} via {design.solver_path}, '
            f'{len(path.poses)} samples, digest {values["reference_digest"]}')


def main(args: list[str] | None = None) -> int:
    """Run the planner until Ctrl-C / SIGTERM (exit code 2: refused parameters)."""
    return spin_node(PlannerNode, args, 'planner')


if __name__ == '__main__':
    sys.exit(main())
