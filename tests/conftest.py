"""Fixtures of the system tests: a private ROS domain and the graph's processes."""
import os

from analysis.graph.flight_client import FlightClient
from analysis.graph.graph_launch import GraphProcesses, reserve_domain
import pytest
import rclpy


@pytest.fixture
def ros_domain():
    """A reserved ROS domain id; this test process itself uses it too (for rclpy probes)."""
    with reserve_domain() as reservation:
        saved = {k: os.environ.get(k) for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')}
        os.environ.update({k: v for k, v in reservation.env({}).items()
                           if k.startswith('ROS_')})
        yield reservation
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


@pytest.fixture
def graph(ros_domain, tmp_path):
    """Start installed executables in separate processes; all are stopped after the test."""
    processes = GraphProcesses(ros_domain.env(), tmp_path / 'logs')
    yield processes
    processes.stop()


@pytest.fixture
def client(ros_domain):
    """A FlightClient node of this test process on the test's domain (rclpy up and down)."""
    rclpy.init()
    node = FlightClient('test_flight_client')
    yield node
    node.close()
    rclpy.try_shutdown()
