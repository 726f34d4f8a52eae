"""CLI ``plan``: one design of Eq. (23) (or the closed-loop-optimal one) as JSON.

Example: ``plan --mu 100 --poles=-20,-200 --json`` or ``plan --mu 100 --controller
pid:kp=2160,ki=500,kd=118.8``. Keys: mu, J, E, status, solver_path, t, y, v, a, e (knot
values). Bad arguments exit with code 2 and a one-line reason.
"""
import argparse
import json
import math
import sys

from altitude_lqr.law_registry import parse_pole_pairs, poles_spec
from quad_sim.cli import OneLineParser

from pareto_planner.collocation import DesignInfeasible
from pareto_planner.estimators import ESTIMATORS
from pareto_planner.planning import DEFAULT_CONTROLLER, Planner, PlanSettings


def _real(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f'{text!r} is not finite')
    return value


def _pair(text: str) -> tuple[float, float]:
    try:
        pairs = parse_pole_pairs(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    if len(pairs) != 1:
        raise argparse.ArgumentTypeError(f'--poles takes one pair P1,P2, got {text!r}')
    return pairs[0]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``plan``."""
    p = OneLineParser(prog='plan', description='Design the reference of Eq. (23) by trapezoidal '
                'collocation (Shen & Tsuchiya) and print it.')
    p.add_argument('--mu', type=_real, required=True,
                   help='weight mu >= 0 of the dynamic state error in Eq. (23)')
    who = p.add_mutually_exclusive_group()
    who.add_argument('--controller', metavar='SPEC',
                     help='the controller the design is for, law:name=value,... (default '
                     f'{DEFAULT_CONTROLLER}); lambda defaults to its equivalent eigenvalue')
    who.add_argument('--poles', type=_pair, metavar='P1,P2',
                     help='shorthand for --controller lqr_poles:p1=P1,p2=P2, written with "=" '
                     'as they are negative: --poles=-20,-200 (lambda = the slower one)')
    p.add_argument('--lambda', dest='lam', type=_real, default=0.0,
                   help="equivalent first-order eigenvalue (< 0); 0 = the controller law's "
                   '(default)')
    p.add_argument('--estimator', default='eq29',
                   help=f'error estimator, one of {", ".join(ESTIMATORS)} (default eq29)')
    p.add_argument('--knots', type=int, default=60, help='collocation segments N, 2..1000 '
                   '(default 60)')
    p.add_argument('--horizon', type=_real, default=1.0, help='horizon T [s] > 0 (default 1)')
    p.add_argument('--target', type=_real, default=5.0,
                   help='final altitude y(T) [m] within [0, 5] (default 5)')
    p.add_argument('--closed-loop-optimal', action='store_true',
                   help='design the reference minimising the actual closed-loop cost of the '
                   'pole pair (1 kHz ZOH) instead of Eq. (23); --mu is then ignored unless '
                   '--error-weight is given')
    p.add_argument('--error-weight', type=_real, default=0.0,
                   help='with --closed-loop-optimal: weight of the actual error (default 0)')
    p.add_argument('--json', action='store_true', help='print one JSON object (keys mu, J, E, '
                   'status, solver_path, t, y, v, a, e)')
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        controller = (poles_spec(*args.poles) if args.poles
                      else args.controller or DEFAULT_CONTROLLER)
        settings = PlanSettings(mu=args.mu, controller=controller, lam=args.lam,
                                estimator=args.estimator, knots=args.knots,
                                horizon=args.horizon, target=args.target,
                                design='closed_loop_optimal' if args.closed_loop_optimal
                                else 'weighted_sum', error_weight=args.error_weight)
    except ValueError as exc:
        parser.error(str(exc))
    try:
        design = Planner().plan(settings).design
    except (DesignInfeasible, ValueError) as exc:
        print(f'plan: error: design failed: {exc}', file=sys.stderr)
        return 1
    if args.json:
        out = {'mu': design.mu, 'J': design.J, 'E': design.E, 'status': design.status,
               'solver_path': design.solver_path, 'kind': design.kind,
               'lambda': design.problem.lam, 'estimator': design.problem.estimator}
        for key in ('t', 'y', 'v', 'a', 'e'):
            out[key] = [float(x) for x in getattr(design, key)]
        print(json.dumps(out))
    else:
        print(f'{design.kind} mu={design.mu} J_design={design.J:.9g} E_design={design.E:.9g} '
              f'status={design.status} solver={design.solver_path} '
              f'(lambda={design.problem.lam}, {design.problem.knots} segments)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
