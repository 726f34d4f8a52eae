#!/usr/bin/env python3
"""Fly the constant-velocity 5 m ramp through the live graph and print its actual cost/error.

Reserves a private ROS domain, starts the installed ``sim`` and ``controller`` executables as
separate processes, publishes the reference y_ref = 5 t over 1 s sampled at 1 kHz, flies one
lockstep flight and prints the actual cost and actual dynamic state error (experiment spec)
next to the offline closed-loop simulator's numbers for the same reference and poles.
Needs an installed workspace (``source install/setup.bash``). Exits non-zero if the flight
fails.
"""
import argparse
import math
import os
import sys
import tempfile

import numpy as np


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """Parse and check the command line; exits 2 with a one-line reason on bad input."""
    parser = argparse.ArgumentParser(
        description='Fly the constant-velocity 5 m ramp (y_ref = 5 t, 1 s, 1 kHz) through the '
                    'live sim + controller graph in lockstep and print its actual cost and '
                    'error, with the offline simulator\'s numbers for comparison.')
    parser.add_argument('--poles', default='-20,-200', metavar='P1,P2',
                        help='closed-loop eigenvalue pair of the altitude loop, written with '
                             '"=": --poles=-20,-200 (real, negative; the default)')
    parser.add_argument('--height', type=float, default=5.0,
                        help='ramp height reached at t = 1 s [m] (default 5)')
    parser.add_argument('--timeout', type=float, default=60.0,
                        help='wall seconds to wait for the flight (default 60)')
    args = parser.parse_args(argv)
    from altitude_lqr.law_registry import parse_pole_pairs
    try:
        pairs = parse_pole_pairs(args.poles)
        if len(pairs) != 1:
            raise ValueError(f'one pair P1,P2 expected, got {args.poles!r}')
    except ValueError as exc:
        parser.error(f'--poles: {exc}')
    args.poles = pairs[0]
    if not (math.isfinite(args.height) and args.height > 0):
        parser.error(f'--height must be finite and > 0, got {args.height}')
    if not (math.isfinite(args.timeout) and args.timeout > 0):
        parser.error(f'--timeout must be finite and > 0, got {args.timeout}')
    return args


def main(argv: list[str] | None = None) -> int:
    """Fly the ramp; return 0 on a complete flight, 1 otherwise."""
    args = parse_args(argv)
    from analysis.graph.graph_launch import GraphProcesses, reserve_domain

    from altitude_lqr import control_laws, gains
    from quad_sim import closed_loop, plant, tracking

    t = np.arange(1001) * plant.DT
    ramp = args.height * t
    p1, p2 = args.poles
    law = gains.gains_from_poles(p1, p2)
    offline = closed_loop.simulate(ramp, lambda s, r: control_laws.rotor_thrusts(s, r, law))

    with reserve_domain() as domain:
        os.environ.update({k: v for k, v in domain.env({}).items() if k.startswith('ROS_')})
        logs = tempfile.mkdtemp(prefix='ramp_flight_logs_')
        with GraphProcesses(domain.env(), logs) as graph:
            graph.start('sim', 'quad_sim', 'sim')
            graph.start('controller', 'altitude_lqr', 'controller',
                        ros_args=['-p', f'lqr_poles.p1:={p1!r}', '-p', f'lqr_poles.p2:={p2!r}'])
            from analysis.graph.flight_client import FlightClient
            import rclpy
            rclpy.init()
            client = FlightClient('ramp_flight')
            try:
                client.wait_for_graph()
                digest = client.publish_reference(t, ramp)
                client.wait_controller(digest, p1=p1, p2=p2)
                rec = client.fly(timeout=args.timeout)
            except (TimeoutError, RuntimeError) as exc:
                print(f'ramp_flight: flight failed: {exc} (process logs in {logs})',
                      file=sys.stderr)
                return 1
            finally:
                client.close()
                rclpy.try_shutdown()
    end = rec.end
    if end['status'] != 'ok' or rec.state.shape[0] != int(end['steps']) + 1:
        print(f'ramp_flight: flight ended with status {end["status"]} after {end["steps"]} '
              f'steps, {rec.state.shape[0]} states recorded (process logs in {logs})',
              file=sys.stderr)
        return 1
    steps = int(end['steps'])
    if rec.thrust.shape[0] < steps or np.any(rec.thrust_ns[:steps] != rec.state_ns[:steps]):
        print(f'ramp_flight: recorded {rec.thrust.shape[0]} commands whose stamps do not match '
              f'the {steps} states (process logs in {logs})', file=sys.stderr)
        return 1
    # the flown accelerations: the plant's, under the thrusts the sim applied (Eqs. 7-9)
    acc = plant.accelerations(rec.state[:steps], rec.thrust[:steps, 0], rec.thrust[:steps, 1])
    cost = float(tracking.actual_cost(acc, plant.DT))
    error = float(tracking.actual_error(ramp, rec.state[:, plant.Y], plant.DT))
    off_cost, off_error = float(offline.cost[0]), float(offline.error[0])
    print(f'constant-velocity ramp to {args.height:g} m in 1 s, poles [{p1:g}, {p2:g}] '
          f'(k1 = {law.k1:.6g}, k2 = {law.k2:.6g}), lockstep flight {end["flight_id"]}: '
          f'{end["commands_used"]} commands used, {end["stale_commands"]} stale, '
          f'{end["rejected_commands"]} rejected, {float(end["duration"]):.3f} s wall')
    print(f'{"":14s} {"actual cost":>22s} {"actual error":>22s}')
    print(f'{"graph":14s} {cost:22.15g} {error:22.15g}')
    print(f'{"offline":14s} {off_cost:22.15g} {off_error:22.15g}')
    print(f'{"|difference|":14s} {abs(cost - off_cost):22.3g} {abs(error - off_error):22.3g}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
